"""Spiking networks: snsgrasp against SNS-Toolbox 1.5.2 (numpy, torch) and
Brian2 (C++ standalone), interleaved.

The network is `sns::bench::random_spiking_spec(n, density, seed)`
(reproduced here: SplitMix64, the same draws), SNS-Toolbox's spiking
benchmark read with R = 20 mV: n spiking neurons (C_m 5 nF, G_m 1 uS, bias
10 nA, theta_0 1 mV, tau_theta 5 ms, m = -1, floor and reset 0 mV), each
ordered pair connected with probability `density` by a spiking synapse
(g_max ~ U(0, 1) / (n density) uS, E ~ U(-40, 194) mV, tau_s 1 ms, no
delay), dt = 0.1 ms.

- SNS-Toolbox: one population and one SpikingMatrixConnection (its
  compiler needs the `conductance_increment` key the class does not set;
  the script sets it to max_conductance, the documented default).
- Brian2: the engine's discrete step (docs/model.md, "Spiking neurons and
  synapses") with every variable a parameter: `run_regularly` at the start
  (threshold, decayed trace q per presynaptic neuron), summed variables
  `w q`, `v q`, and `run_regularly` at the end (membrane, spike, reset,
  jump). No flush of subnormals.
- snsgrasp: `snsgrasp bench sns --spiking` (one thread and default threads).

Run it with any python that has numpy; it starts the two baselines in
their own interpreters (bench/README.md):

    python bench/spiking_bench.py --snsgrasp target/release/snsgrasp \\
        --snstb-python /work/venv-snstb/bin/python --brian2-python /work/venv-brian2/bin/python \\
        --sizes 60:2000:20000,4000:20:300 --rounds 3

`--sizes n:snstb_steps:steps`: SNS-Toolbox steps fewer (it is slow at 4000).
Prints one JSON object for the check (60 neurons: the spike counts of the
three over 2000 steps) and one per size with the medians of the rounds.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

DT = 1e-4  # s, lab::bench::SPIKING_DT
MASK = (1 << 64) - 1
R = 20.0  # mV per unit of h


class SplitMix64:
    def __init__(self, seed):
        self.s = seed & MASK

    def next_u64(self):
        self.s = (self.s + 0x9E3779B97F4A7C15) & MASK
        z = self.s
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        return z ^ (z >> 31)

    def next_f64(self):
        return (self.next_u64() >> 11) * (1.0 / (1 << 53))

    def uniform(self, lo, hi):
        return lo + (hi - lo) * self.next_f64()


def random_spiking_spec(n, density, seed):
    """h_0 per neuron; synapses (pre, post, g_max, e) in the engine's units."""
    rng = SplitMix64(seed)
    h0 = [rng.uniform(0.0, 0.05) for _ in range(n)]
    scale = 1.0 / (n * max(density, sys.float_info.min))
    syn = []
    for i in range(n):
        for j in range(n):
            if i != j and rng.next_f64() < density:
                g = rng.uniform(0.0, 1.0) * scale
                e = rng.uniform(-2.0, 9.7)
                syn.append((j, i, g, e))
    return dict(h0=np.array(h0), syn=syn, n=n)


def toml(net):
    out = []
    for i, h in enumerate(float(v) for v in net["h0"]):
        out.append(f'[[neuron]]\nname = "n{i}"\ntau = 0.005\nbias = 0.5\ninit = {h!r}\n'
                   "spike = { theta0 = 0.05, tau_theta = 0.005, m = -1.0, floor = 0.0 }\n")
    for j, i, g, e in net["syn"]:
        out.append(f'[[spiking_synapse]]\nfrom = "n{j}"\nto = "n{i}"\ng_max = {g!r}\ne = {e!r}\ntau_s = 0.001\n')
    return "\n".join(out)


# ---------------------------------------------------------------- SNS-Toolbox


def snstb_model(net, backend):
    from sns_toolbox.connections import SpikingMatrixConnection
    from sns_toolbox.networks import Network
    from sns_toolbox.neurons import SpikingNeuron

    n = net["n"]
    g, e = np.zeros((n, n)), np.zeros((n, n))
    for j, i, gg, ee in net["syn"]:
        g[i, j], e[i, j] = gg, ee * R
    neuron = SpikingNeuron(membrane_capacitance=5.0, membrane_conductance=1.0, bias=0.5 * R,
                           threshold_initial_value=0.05 * R, threshold_time_constant=5.0,
                           threshold_proportionality_constant=-1.0, threshold_floor=0.0, reset_potential=0.0)
    conn = SpikingMatrixConnection(g, e, np.ones((n, n)), np.zeros((n, n)))
    if backend == "numpy":
        conn.params["conductance_increment"] = g
    else:
        import torch

        conn.params["conductance_increment"] = torch.as_tensor(g, dtype=torch.float32)
    sn = Network()
    sn.add_population(neuron, shape=[n], name="pop", initial_value=net["h0"] * R)
    sn.add_connection(conn, "pop", "pop")
    sn.add_output("pop", spiking=True)
    return sn.compile(dt=DT * 1000.0, backend=backend)


def snstb_part(a):
    """Runs in the SNS-Toolbox interpreter: steps/s per backend (JSON)."""
    net = random_spiking_spec(a.n, a.density, a.seed)
    out = {}
    for backend in a.backends.split(","):
        model = snstb_model(net, backend)
        for _ in range(max(1, a.steps // 10)):
            model()
        t0 = time.perf_counter()
        spikes = 0.0
        for _ in range(a.steps):
            spikes += float(np.asarray(model()).sum())
        out[backend] = a.steps / (time.perf_counter() - t0)
        out[backend + "_spikes"] = spikes
    if a.count:
        model = snstb_model(net, "numpy")
        out["count"] = float(sum(np.asarray(model()).sum() for _ in range(a.count)))
    print(json.dumps(out))


# ---------------------------------------------------------------- Brian2


def brian2_part(a):
    """Runs in the Brian2 interpreter: builds the standalone project in
    `a.dir` (steps `a.steps`, after a warm-up of steps/10) and prints its
    compile time (JSON)."""
    import brian2 as b2

    net = random_spiking_spec(a.n, a.density, a.seed)
    b2.set_device("cpp_standalone", directory=a.dir, build_on_run=False)
    b2.prefs.devices.cpp_standalone.openmp_threads = 0
    b2.defaultclock.dt = DT * b2.second
    n = net["n"]
    G = b2.NeuronGroup(n, "h : 1\ntheta : 1\nq : 1\nWq : 1\nVq : 1\ns : 1")
    G.h = net["h0"]
    G.theta = 0.05
    pre, post, g, e = (np.array(c) for c in zip(*sorted(net["syn"], key=lambda s: s[0])))
    S = b2.Synapses(G, G, "w : 1 (constant)\nv : 1 (constant)\n"
                    "Wq_post = w * q_pre : 1 (summed)\nVq_post = v * q_pre : 1 (summed)")
    S.connect(i=pre.astype(int), j=post.astype(int))
    S.w, S.v = g * e, g
    keep, gain = 0.005 / (0.005 + DT), DT / (0.005 + DT)
    G.run_regularly(f"theta = {keep!r} * theta + {gain!r} * (0.05 - h)\nq = q * {0.001 / (0.001 + DT)!r}",
                    when="start", order=0)
    G.run_regularly("\n".join([
        f"h = (0.005 * h + {DT!r} * (0.5 + Wq)) / (0.005 + {DT!r} * (1 + Vq))",
        "s = int(h > theta)",
        "h = h * (1 - s)",
        "theta = s * clip(theta, 0, inf) + (1 - s) * theta",
        "q = s * 1.0 + (1 - s) * q",
    ]), when="end", order=0)
    b2.run(max(1, a.steps // 10) * DT * b2.second)
    b2.device.insert_code("before_network_run", "timespec _t0, _t1; clock_gettime(CLOCK_MONOTONIC, &_t0);")
    b2.device.insert_code("after_network_run", "clock_gettime(CLOCK_MONOTONIC, &_t1);"
                          ' { std::ofstream _f("wall.txt"); _f.precision(17);'
                          " _f << (_t1.tv_sec - _t0.tv_sec) + 1e-9 * (_t1.tv_nsec - _t0.tv_nsec); }")
    b2.run(a.steps * DT * b2.second)
    t0 = time.perf_counter()
    b2.device.build(directory=a.dir, compile=True, run=False)
    res = dict(compile_s=time.perf_counter() - t0)
    print(json.dumps(res))


def brian2_seconds(directory):
    subprocess.run(["./main"], cwd=directory, check=True, stdout=subprocess.DEVNULL)
    return float(open(os.path.join(directory, "wall.txt")).read())


# ---------------------------------------------------------------- driver


def sns_bench(exe, n, density, steps, seed, threads):
    out = subprocess.run([exe, "bench", "sns", "--spiking", "--neurons", str(n), "--density", str(density),
                          "--steps", str(steps), "--seed", str(seed), "--threads", str(threads)],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def part(python, *args):
    out = subprocess.run([python, os.path.abspath(__file__), *args], capture_output=True, text=True, check=True,
                         env={k: v for k, v in os.environ.items() if not k.startswith("OPENBLAS_")})
    return json.loads(out.stdout.strip().splitlines()[-1])


def check(a, tmp):
    """Spike counts of snsgrasp and SNS-Toolbox (numpy) over 2000 steps of the 60-neuron network."""
    n, steps = 60, 2000
    net = random_spiking_spec(n, a.density, a.seed)
    path = os.path.join(tmp, "net.toml")
    open(path, "w").write(toml(net))
    sim = os.path.join(tmp, "s.csv")
    subprocess.run([a.snsgrasp, "simulate", path, "--dt", repr(DT), "--steps", str(steps), "--record", "s",
                    "--out", sim], check=True)
    ours = float(np.loadtxt(sim, delimiter=",", skiprows=1)[:, 1:].sum())
    theirs = part(a.snstb_python, "--part", "snstb", "--n", str(n), "--density", str(a.density), "--seed",
                  str(a.seed), "--steps", "1", "--backends", "numpy", "--count", str(steps))["count"]
    return dict(check_neurons=n, check_steps=steps, snsgrasp_spikes=ours, sns_toolbox_numpy_spikes=theirs,
                synapses=len(net["syn"]))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--part", choices=["snstb", "brian2"])
    ap.add_argument("--n", type=int)
    ap.add_argument("--steps", type=int)
    ap.add_argument("--count", type=int, default=0)
    ap.add_argument("--dir")
    ap.add_argument("--backends", default="numpy,torch")
    ap.add_argument("--snsgrasp")
    ap.add_argument("--snstb-python")
    ap.add_argument("--brian2-python")
    ap.add_argument("--sizes", default="60:2000:20000,4000:20:300")
    ap.add_argument("--density", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    if a.part == "snstb":
        return snstb_part(a)
    if a.part == "brian2":
        return brian2_part(a)
    tmp = tempfile.mkdtemp(prefix="spiking_bench_")
    print(json.dumps(check(a, tmp)), flush=True)
    for size in a.sizes.split(","):
        n, tb_steps, steps = (int(s) for s in size.split(":"))
        net = random_spiking_spec(n, a.density, a.seed)
        d = os.path.join(tmp, f"brian{n}")
        comp = part(a.brian2_python, "--part", "brian2", "--n", str(n), "--density", str(a.density), "--seed",
                    str(a.seed), "--steps", str(steps), "--dir", d)
        rows = {k: [] for k in ("numpy", "torch", "brian2", "sns1", "sns")}
        for _ in range(a.rounds):
            tb = part(a.snstb_python, "--part", "snstb", "--n", str(n), "--density", str(a.density), "--seed",
                      str(a.seed), "--steps", str(tb_steps))
            rows["numpy"].append(tb["numpy"])
            rows["torch"].append(tb["torch"])
            rows["brian2"].append(steps / brian2_seconds(d))
            r1 = sns_bench(a.snsgrasp, n, a.density, steps, a.seed, 1)
            r0 = sns_bench(a.snsgrasp, n, a.density, steps, a.seed, 0)
            assert r1["synapses"] == len(net["syn"]), (r1["synapses"], len(net["syn"]))
            rows["sns1"].append(r1["steps_per_s"])
            rows["sns"].append(r0["steps_per_s"])
            threads = r0["threads"]
        med = {k: float(np.median(v)) for k, v in rows.items()}
        res = dict(neurons=n, density=a.density, synapses=len(net["syn"]), rounds=a.rounds,
                   sns_toolbox_steps=tb_steps, steps=steps, brian2_compile_s=comp["compile_s"],
                   sns_toolbox_numpy_steps_per_s=med["numpy"], sns_toolbox_torch_steps_per_s=med["torch"],
                   brian2_steps_per_s=med["brian2"], snsgrasp_threads1_steps_per_s=med["sns1"],
                   snsgrasp_default_threads=threads, snsgrasp_default_steps_per_s=med["sns"],
                   ratio_threads1_vs_best_sns_toolbox=med["sns1"] / max(med["numpy"], med["torch"]),
                   ratio_threads1_vs_brian2=med["sns1"] / med["brian2"],
                   all=rows)
        print(json.dumps(res), flush=True)


if __name__ == "__main__":
    sys.exit(main())
