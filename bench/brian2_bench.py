"""Brian2 in C++ standalone mode against `snsgrasp bench sns` on the same
random network (`sns::bench::random_spec`, reproduced here bit for bit:
SplitMix64, the same draws in the same order, the modulated neurons too).

The Brian2 model is the engine's discrete step, not an ODE: every variable
is a parameter; summed variables give `W y`, `V y` and the delayed
modulatory input `u = Wm y_{t-d}` (the last d - 1 outputs of the
modulatory sources in a second group, shifted each step), and one
`run_regularly` at the end of each step applies
`h = (tau h + dt num) / (tau + dt g)`, `a = (tau_m a + dt u) / (tau_m + dt c)`
and `y = (1 + k a)^alpha clip(h, 0, 1)` (README, "The model (as
implemented)"). Left out: the engine's flush of subnormal h and a to +0.

First a check: a network's trace (60 neurons by default) against
`snsgrasp simulate` of the same network written as TOML (and, with
--generator-python, that TOML against `snsgrasp.random_network(...)`).
Then rounds, interleaved: one run of the compiled Brian2 binary (steps
timed inside it with a monotonic wall clock around the network run, after a
warm-up run of steps/10; compile time reported separately), then
`bench sns` of each --snsgrasp binary with --threads 1 and with its default
threads. Prints one JSON object for the check and one per size with
medians and ratios (snsgrasp steps/s over Brian2 steps/s).

    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE prlimit --as=6000000000 -- \
        ~/venv-brian2/bin/python bench/brian2_bench.py \
        --snsgrasp target/release/snsgrasp --sizes 60:1000000,4000:300 --rounds 5
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tomllib

import numpy as np

from bench_common import SplitMix64, add_network_args, bench_sns, brian2_time_network_run, brian2_wall_seconds

DT = 1.0 / 240.0  # lab::bench::sns_step compiles with this step


def random_spec(n, density, seed):
    """`sns::bench::random_spec`: neurons (tau, bias, k, alpha), synapses
    (pre, post, w, v), modulatory (pre, post), inputs (index, post)."""
    rng = SplitMix64(seed)
    neurons = []
    for i in range(n):
        tau = rng.uniform(0.02, 0.2)
        bias = rng.uniform(-0.2, 0.5)
        k, alpha = (2.0, 1 if i % 40 == 19 else -1) if i % 20 == 19 else (0.0, 1)
        neurons.append((tau, bias, k, alpha))
    syn, mods, inputs = [], [], []
    for i in range(n):
        for j in range(n):
            if i != j and rng.next_f64() < density:
                g = rng.uniform(0.0, 0.5)
                e = rng.uniform(-1.0, 2.0)
                syn.append((j, i, g * e, g))
        if i % 20 == 19:
            mods.append((i - 1, i))
        if i % 10 == 0:
            inputs.append((i // 10, i))
    return dict(neurons=neurons, syn=syn, mods=mods, inputs=inputs, tau_m=0.5, delay=0.05, beta=0.1)


def inputs_x(net):
    """The constant inputs `bench sns` steps with: x_m = (m % 5) * 0.2."""
    return [(m % 5) * 0.2 for m in range(len(net["inputs"]))]


def toml(net):
    out = [f"dt = {DT!r}", "", "[modulation]", f"tau_m = {net['tau_m']!r}", f"delay = {net['delay']!r}",
           f"beta = {net['beta']!r}", ""]
    for i, (tau, bias, k, alpha) in enumerate(net["neurons"]):
        out += ["[[neuron]]", f'name = "n{i}"', f"tau = {tau!r}", f"bias = {bias!r}"]
        if k > 0:
            out += [f"k = {k!r}", f"alpha = {alpha}"]
        out.append("")
    for fr, to, w, v in net["syn"]:
        out += ["[[synapse]]", f'from = "n{fr}"', f'to = "n{to}"', f"w = {w!r}", f"v = {v!r}", ""]
    for fr, to in net["mods"]:
        out += ["[[modulatory]]", f'from = "n{fr}"', f'to = "n{to}"', ""]
    for m, to in net["inputs"]:
        out += ["[[input]]", f'name = "x{m}"', f'to = "n{to}"', "gain = 1.0", ""]
    return "\n".join(out)


def canon(text):
    """A network TOML as comparable lists, the defaults filled in."""
    t = tomllib.loads(text)
    fill = dict(neuron=dict(init=0.0, k=0.0, alpha=1), synapse=dict(v=0.0), modulatory=dict(weight=1.0),
                input=dict(gain=1.0))
    return dict(dt=t["dt"], modulation=t["modulation"],
                **{key: [d | item for item in t.get(key, [])] for key, d in fill.items()})


def build_brian(net, steps, directory, threads, record=False, unmodulated=False, order="pre"):
    """Compile the network into a standalone project; returns (device, monitor, compile seconds).
    The synapses in `order`: "pre" grouped by presynaptic neuron (the order
    of Brian2's own `connect(p=...)`; 2-2.6 times faster at 4000 neurons:
    consecutive `+=` go to different targets), "post" as generated (the
    engine's rows)."""
    import brian2 as b2

    b2.device.reinit()
    b2.device.activate()
    b2.start_scope()
    b2.set_device("cpp_standalone", directory=directory, build_on_run=False)
    b2.prefs.devices.cpp_standalone.openmp_threads = threads
    b2.defaultclock.dt = DT * b2.second
    n = len(net["neurons"])
    eqs = [f"{v} : 1 (constant)" for v in ("tau", "b", "I", "k", "up")] + [f"{v} : 1" for v in "h a y Wy Vy u".split()]
    G = b2.NeuronGroup(n, "\n".join(eqs))
    tau, bias, k, alpha = (np.array(c, dtype=float) for c in zip(*net["neurons"]))
    G.tau, G.b, G.k, G.up = tau, bias, k, (alpha > 0).astype(float)
    I = np.zeros(n)
    for (m, to), x in zip(net["inputs"], inputs_x(net)):
        I[to] += x
    G.I = I
    syn = sorted(net["syn"], key=lambda e: e[0]) if order == "pre" else net["syn"]  # stable: rows stay sorted
    pre, post, w, v = (np.array(c) for c in zip(*syn))
    S = b2.Synapses(G, G, "w : 1 (constant)\nv : 1 (constant)\n"
                    "Wy_post = w * y_pre : 1 (summed)\nVy_post = v * y_pre : 1 (summed)")
    S.connect(i=pre.astype(int), j=post.astype(int))
    S.w, S.v = w, v
    if net["mods"] and not unmodulated:
        # u = Wm y_{t-d}: the modulatory sources' last d - 1 outputs in a group H
        # (yd_i = y_{t-1-i} at the start of step t), shifted at the end of each step.
        d = max(1, int(np.floor(net["delay"] / DT + 0.5)))
        src = sorted({fr for fr, _ in net["mods"]})
        slot = {fr: s for s, fr in enumerate(src)}
        mto = [to for _, to in net["mods"]]
        if d == 1:
            M = b2.Synapses(G, G, "u_post = y_pre : 1 (summed)")
            M.connect(i=[fr for fr, _ in net["mods"]], j=mto)
        else:
            hist = [f"yd{i}" for i in range(1, d)]
            H = b2.NeuronGroup(len(src), "\n".join(f"{v} : 1" for v in ["yin"] + hist))
            In = b2.Synapses(G, H, "yin_post = y_pre : 1 (summed)")
            In.connect(i=src, j=list(range(len(src))))
            M = b2.Synapses(H, G, f"u_post = {hist[-1]}_pre : 1 (summed)")
            M.connect(i=[slot[fr] for fr, _ in net["mods"]], j=mto)
            H.run_regularly("\n".join([f"{hist[i]} = {hist[i - 1]}" for i in range(d - 2, 0, -1)] + ["yd1 = yin"]),
                            when="end", order=0)
    G.run_regularly("\n".join([
        "h = (tau * h + DT * (b + Wy + I)) / (tau + DT * (1 + Vy))",
        "a = (tau_m * a + DT * u) / (tau_m + DT * (beta + (1 - beta) * u))",
        "f = 1 + k * a",
        "y = clip(h, 0, 1) * (up * f + (1 - up) / f)",
    ]), when="end", order=0)
    ns = dict(DT=DT, tau_m=net["tau_m"], beta=net["beta"])
    mon = b2.StateMonitor(G, "y", record=True, when="end", order=1) if record else None
    if not record:
        b2.run(max(1, steps // 10) * DT * b2.second, namespace=ns)  # warm-up, as bench sns
        brian2_time_network_run(b2)
    b2.run(steps * DT * b2.second, namespace=ns)
    t0 = time.perf_counter()
    b2.device.build(directory=directory, compile=True, run=False)
    return b2.device, mon, time.perf_counter() - t0


def brian_seconds(device, directory):
    device.run(directory=directory, with_output=False)
    return brian2_wall_seconds(directory)


def check(exe, tmp, n, density, seed, steps, generator_python, order):
    """Max |y_brian2 - y_snsgrasp| over `steps` steps of the network (and the
    largest modulation activity a the engine reached, to show Eqs 7-11 act)."""
    net = random_spec(n, density, seed)
    text = toml(net)
    same = None
    if generator_python:
        code = f"import snsgrasp; print(snsgrasp.random_network({n}, {density}, {seed}).to_toml())"
        ref = subprocess.run([generator_python, "-c", code], capture_output=True, text=True, check=True).stdout
        same = canon(text) == canon(ref)
    open(os.path.join(tmp, "net.toml"), "w").write(text)
    x = inputs_x(net)
    with open(os.path.join(tmp, "in.csv"), "w") as f:
        f.write(",".join(f"x{m}" for m in range(len(x))) + "\n")
        f.write(("\n".join([",".join(repr(v) for v in x)] * steps)) + "\n")
    sim = {}
    for rec in ("y", "a"):
        subprocess.run([exe, "simulate", os.path.join(tmp, "net.toml"), "--input", os.path.join(tmp, "in.csv"), "--out",
                        os.path.join(tmp, "sim.csv"), "--record", rec], check=True, stderr=subprocess.DEVNULL)
        sim[rec] = np.loadtxt(os.path.join(tmp, "sim.csv"), delimiter=",", skiprows=1)[:, 1:]
    directory = os.path.join(tmp, "check")
    device, mon, _ = build_brian(net, steps, directory, 0, record=True, order=order)
    device.run(directory=directory, with_output=False)
    yb = np.asarray(mon.y).T
    mod = [to for _, to in net["mods"]]
    return dict(check_neurons=n, check_steps=steps, check_max_abs_diff=float(np.abs(yb - sim["y"]).max()),
                check_max_abs_diff_modulated=float(np.abs(yb[:, mod] - sim["y"][:, mod]).max()),
                check_max_a_engine=float(sim["a"].max()), generator_identical=same)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--snsgrasp", required=True, help="comma-separated binaries; the first is the headline")
    ap.add_argument("--sizes", default="60:1000000,4000:300", help="neurons:steps,...")
    add_network_args(ap, rounds=5)
    ap.add_argument("--check-neurons", type=int, default=60)
    ap.add_argument("--check-steps", type=int, default=2000)
    ap.add_argument("--generator-python", help="a python with the snsgrasp package, to compare the generated network")
    ap.add_argument("--unmodulated", action="store_true",
                    help="time Brian2 without the modulation (a bound: snsgrasp still steps it)")
    ap.add_argument("--synapse-order", choices=["pre", "post"], default="pre",
                    help="Brian2's synapse order: grouped by presynaptic or by postsynaptic neuron (as generated)")
    ap.add_argument("--openmp-threads", type=int, default=0, help="Brian2 openmp_threads (0: no OpenMP, one thread)")
    a = ap.parse_args()
    exes = a.snsgrasp.split(",")
    tmp = tempfile.mkdtemp(prefix="brian2_bench_")
    chk = check(exes[0], tmp, a.check_neurons, a.density, a.seed, a.check_steps, a.generator_python, a.synapse_order)
    print(json.dumps(chk), flush=True)
    for size in a.sizes.split(","):
        n, steps = (int(s) for s in size.split(":"))
        net = random_spec(n, a.density, a.seed)
        directory = os.path.join(tmp, f"n{n}")
        device, _, compile_s = build_brian(net, steps, directory, a.openmp_threads, unmodulated=a.unmodulated,
                                           order=a.synapse_order)
        brian, sns = [], {(e, t): [] for e in exes for t in (1, 0)}
        threads_used = {}
        for _ in range(a.rounds):
            brian.append(steps / brian_seconds(device, directory))
            for e, t in sns:
                r = bench_sns(e, n, a.density, steps, a.seed, t)
                sns[(e, t)].append(r["steps_per_s"])
                threads_used[(e, t)] = r["threads"]
                assert r["synapses"] == len(net["syn"]), (r["synapses"], len(net["syn"]))
        med = float(np.median(brian))
        res = dict(neurons=n, density=a.density, synapses=len(net["syn"]), steps=steps, rounds=a.rounds,
                   brian2_openmp_threads=a.openmp_threads, brian2_unmodulated=a.unmodulated,
                   brian2_synapse_order=a.synapse_order, brian2_compile_s=compile_s, brian2_steps_per_s=med,
                   brian2_all=brian)
        for (e, t), v in sns.items():
            key = f"{os.path.basename(e)}_threads{threads_used[(e, t)]}" + ("_default" if t == 0 else "")
            res[key + "_steps_per_s"] = float(np.median(v))
            res[key + "_ratio"] = float(np.median(v)) / med
            res[key + "_ratio_of_rounds"] = float(np.median(np.array(v) / np.array(brian)))
        print(json.dumps(res), flush=True)


if __name__ == "__main__":
    sys.exit(main())
