"""The memory case of `snsgrasp gradient`: a random network of 4000 neurons
(~10 synapses each, 20 % with conductances, 10 modulated neurons, 4 inputs x
50 links) and one sequence of 10,000 steps with 8 targets (batch 1). Writes
DIR/net.toml and DIR/data.csv; then measure the peak RSS with

    python3 bench/train_memory.py --out /tmp/mem
    /usr/bin/time -v target/release/snsgrasp gradient /tmp/mem/net.toml --data /tmp/mem/data.csv \\
        --learn 'synapse.*.w,neuron.*.bias,neuron.*.k' > /tmp/mem/grad.json

("Maximum resident set size"; the limit is 2 GB). Plain Python, no packages.
"""

import argparse
import os
import random


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--neurons", type=int, default=4000)
    ap.add_argument("--steps", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    random.seed(a.seed)
    n, nin = a.neurons, 4
    os.makedirs(a.out, exist_ok=True)
    out = ["dt = 0.01", "", "[modulation]", "tau_m = 0.2", "delay = 0.05", "beta = 0.3", ""]
    mod = set(range(0, n, max(1, n // 10)))
    for i in range(n):
        out += ["[[neuron]]", f'name = "n{i}"', f"tau = {random.uniform(0.02, 0.2)!r}",
                f"bias = {random.uniform(0, 0.5)!r}"]
        if i in mod:
            out += [f"k = {random.uniform(1, 3)!r}", f"alpha = {1 if i % 800 == 0 else -1}"]
        out.append("")
    for to in range(n):
        for fr in random.sample(range(n), 10):
            if fr != to:
                v = random.uniform(0.1, 0.5) if random.random() < 0.2 else 0.0
                out += ["[[synapse]]", f'from = "n{fr}"', f'to = "n{to}"', f"w = {random.gauss(0, 0.3)!r}",
                        f"v = {v!r}", ""]
    for to in sorted(mod):
        out += ["[[modulatory]]", f'from = "n{(to + 7) % n}"', f'to = "n{to}"', ""]
    for m in range(nin):
        for to in random.sample(range(n), 50):
            out += ["[[input]]", f'name = "x{m}"', f'to = "n{to}"', f"gain = {random.uniform(0.3, 1.0)!r}", ""]
    with open(os.path.join(a.out, "net.toml"), "w") as f:
        f.write("\n".join(out))
    targets = list(range(0, n, max(1, n // 8)))
    with open(os.path.join(a.out, "data.csv"), "w") as f:
        f.write(",".join(["sequence"] + [f"x{m}" for m in range(nin)] + [f"y:n{i}" for i in targets]) + "\n")
        xs = [random.random() for _ in range(nin)]
        for t in range(a.steps):
            if t % 50 == 0:
                xs = [random.random() for _ in range(nin)]
            f.write(",".join(["0"] + [repr(v) for v in xs] + [repr(random.random()) for _ in targets]) + "\n")


if __name__ == "__main__":
    main()
