#!/usr/bin/env python3
"""Speed of the snsgrasp Python package against the Rust it wraps, as ratios
measured in one window, interleaved, medians of --rounds rounds.

    python bench/python_speed.py --rounds 7

needs `pip install ./python` and the release binary (target/release/snsgrasp).
Prints one JSON object:
- sim_step: per-call time of `Simulator.step(x)` (a float64 array in, the
  outputs out) on the modulated pick-and-place controller, the Rust
  `Network::step` of the same network (timed in Rust), and their difference,
  the per-call overhead;
- simulate: `Network.simulate` of 100,000 steps of the 60-neuron random
  network (density 0.1, seed 1; recording y every step) against
  `snsgrasp bench sns --neurons 60 --steps 100000`, which does not record
  (simulate_norecord: the same call with record=(), which records nothing;
  simulate_first: the first call of a fresh process, whose 48 MB recording
  is new memory, not a buffer reused from an earlier call);
- env_step: `GraspEnv.step` against the Rust `Env::step` (timed in Rust) with
  the same fixed command.
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from statistics import median

import numpy as np

import snsgrasp
from snsgrasp import _core

REPO = Path(__file__).resolve().parents[1]


def sim_step(n_calls):
    net = snsgrasp.controller_network("modulated")
    x = np.linspace(0.1, 0.9, len(net.input_names))
    sim = net.simulator()
    step = sim.step
    for _ in range(1000):
        step(x)
    t0 = time.perf_counter()
    for _ in range(n_calls):
        step(x)
    py = (time.perf_counter() - t0) / n_calls
    rust = _core.rust_step_seconds(net, list(x), n_calls)
    return py, rust


def simulate(exe):
    net = snsgrasp.random_network(60, 0.1, 1)
    nin = len(net.input_names)
    x = np.tile((np.arange(nin) % 5) * 0.2, (100_000, 1))
    t0 = time.perf_counter()
    y = net.simulate(x)
    py = time.perf_counter() - t0
    del y
    t0 = time.perf_counter()
    net.simulate(x, record=())
    bare = time.perf_counter() - t0
    out = subprocess.run(
        [exe, "bench", "sns", "--neurons", "60", "--density", "0.1", "--steps", "100000", "--seed", "1"],
        capture_output=True, text=True, check=True,
    )
    rust = json.loads(out.stdout)["seconds"]
    return (py, rust), (bare, rust)


FIRST = """
import time, numpy as np, snsgrasp
net = snsgrasp.random_network(60, 0.1, 1)
x = np.tile((np.arange(len(net.input_names)) % 5) * 0.2, (100_000, 1))
t0 = time.perf_counter()
y = net.simulate(x)
print(time.perf_counter() - t0)
"""


def simulate_first(exe):
    out = subprocess.run([sys.executable, "-c", FIRST], capture_output=True, text=True, check=True)
    py = float(out.stdout)
    out = subprocess.run(
        [exe, "bench", "sns", "--neurons", "60", "--density", "0.1", "--steps", "100000", "--seed", "1"],
        capture_output=True, text=True, check=True,
    )
    return py, json.loads(out.stdout)["seconds"]


def env_step(n):
    env = snsgrasp.GraspEnv(mass_kg=0.5)
    env.reset(seed=0)
    a = np.array([0.05, 0.05, -0.2, 0.01])
    t0 = time.perf_counter()
    for _ in range(n):
        env.step(a)
    py = (time.perf_counter() - t0) / n
    rust = _core.rust_env_step_seconds(json.dumps(env.params), list(a), n)
    return py, rust


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--calls", type=int, default=200_000)
    ap.add_argument("--env-steps", type=int, default=2000)
    ap.add_argument("--cli", default=os.environ.get("SNSGRASP_BIN", str(REPO / "target/release/snsgrasp")))
    a = ap.parse_args()
    rows = {"sim_step": [], "simulate": [], "simulate_norecord": [], "simulate_first": [], "env_step": []}
    for r in range(a.rounds):
        rows["sim_step"].append(sim_step(a.calls))
        rec, bare = simulate(a.cli)
        rows["simulate"].append(rec)
        rows["simulate_norecord"].append(bare)
        rows["simulate_first"].append(simulate_first(a.cli))
        rows["env_step"].append(env_step(a.env_steps))
        print(f"round {r + 1}/{a.rounds}", file=sys.stderr)
    res = {}
    for k, v in rows.items():
        py = median(p for p, _ in v)
        rust = median(q for _, q in v)
        ratio = median(p / q for p, q in v)
        res[k] = {"python_s": py, "rust_s": rust, "ratio_median": ratio}
    res["sim_step"]["overhead_s_median"] = median(p - q for p, q in rows["sim_step"])
    res["env_step"]["overhead_s_median"] = median(p - q for p, q in rows["env_step"])
    res["rounds"] = a.rounds
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
