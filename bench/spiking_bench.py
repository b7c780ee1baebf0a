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

from bench_common import SplitMix64, add_network_args, bench_sns, brian2_time_network_run, brian2_wall_seconds

DT = 1e-4  # s, lab::bench::SPIKING_DT
R = 20.0  # mV per unit of h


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


def save_net(net, path):
    """The generated network as .npz, so the baselines' interpreters load it
    instead of drawing 16 M pairs in Python again every round."""
    pre, post, g, e = (np.array(c) for c in zip(*net["syn"]))
    np.savez(path + ".tmp.npz", h0=net["h0"], pre=pre.astype(np.int64), post=post.astype(np.int64), g=g, e=e)
    os.replace(path + ".tmp.npz", path)


def load_net(path):
    """The network of `save_net`: h0, n and the synapses as arrays (pre, post, g, e)."""
    z = np.load(path)
    return dict(h0=z["h0"], n=len(z["h0"]), arrays=(z["pre"], z["post"], z["g"], z["e"]))


def toml(net):
    out = []
    for i, h in enumerate(float(v) for v in net["h0"]):
        out.append(f'[[neuron]]\nname = "n{i}"\ntau = 0.005\nbias = 0.5\ninit = {h!r}\n'
                   "spike = { theta0 = 0.05, tau_theta = 0.005, m = -1.0, floor = 0.0 }\n")
    for j, i, g, e in zip(*(c.tolist() for c in net["arrays"])):
        out.append(f'[[spiking_synapse]]\nfrom = "n{j}"\nto = "n{i}"\ng_max = {g!r}\ne = {e!r}\ntau_s = 0.001\n')
    return "\n".join(out)


# ---------------------------------------------------------------- SNS-Toolbox


def snstb_model(net, backend):
    from sns_toolbox.connections import SpikingMatrixConnection
    from sns_toolbox.networks import Network
    from sns_toolbox.neurons import SpikingNeuron

    n = net["n"]
    pre, post, gs, es = net["arrays"]
    g, e = np.zeros((n, n)), np.zeros((n, n))
    g[post, pre], e[post, pre] = gs, es * R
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
    """Runs in the SNS-Toolbox interpreter. Timing: steps/s per backend
    (after a warm-up of steps/10). With --count K instead: each backend's
    spike count over the first K steps from the initial state (JSON)."""
    import torch

    net = load_net(a.net)
    out = dict(torch_threads=torch.get_num_threads())
    for backend in a.backends.split(","):
        model = snstb_model(net, backend)
        if a.count:
            out[backend + "_spikes"] = float(sum(float(np.asarray(model()).sum()) for _ in range(a.count)))
            continue
        for _ in range(max(1, a.steps // 10)):
            model()
        t0 = time.perf_counter()
        for _ in range(a.steps):
            model()
        out[backend] = a.steps / (time.perf_counter() - t0)
    print(json.dumps(out))


# ---------------------------------------------------------------- Brian2


def brian2_model(b2, net, count):
    """The engine's spiking step as Brian2 code; with `count`, a per-neuron
    spike counter `c` (only in the check's project, not in the timed one)."""
    n = net["n"]
    G = b2.NeuronGroup(n, "h : 1\ntheta : 1\nq : 1\nWq : 1\nVq : 1\ns : 1" + ("\nc : 1" if count else ""))
    G.h = net["h0"]
    G.theta = 0.05
    order = np.argsort(net["arrays"][0], kind="stable")  # grouped by presynaptic neuron, as brian2_bench.py
    pre, post, g, e = (c[order] for c in net["arrays"])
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
    ] + (["c += s"] if count else [])), when="end", order=0)
    return G, S


def brian2_part(a):
    """Runs in the Brian2 interpreter. Timing: builds the standalone project
    in `a.dir` (steps `a.steps`, after a warm-up of steps/10) and prints its
    compile time. With --count K: builds, runs K steps and prints the spike
    count (JSON)."""
    import brian2 as b2

    net = load_net(a.net)
    b2.set_device("cpp_standalone", directory=a.dir, build_on_run=False)
    b2.prefs.devices.cpp_standalone.openmp_threads = 0
    b2.defaultclock.dt = DT * b2.second
    G, _ = brian2_model(b2, net, a.count > 0)
    if a.count:
        b2.run(a.count * DT * b2.second)
        b2.device.build(directory=a.dir, compile=True, run=True, with_output=False)
        print(json.dumps(dict(brian2_spikes=float(np.sum(G.c[:])))))
        return
    b2.run(max(1, a.steps // 10) * DT * b2.second)
    brian2_time_network_run(b2)
    b2.run(a.steps * DT * b2.second)
    t0 = time.perf_counter()
    b2.device.build(directory=a.dir, compile=True, run=False)
    print(json.dumps(dict(compile_s=time.perf_counter() - t0)))


def brian2_seconds(directory):
    subprocess.run(["./main"], cwd=directory, check=True, stdout=subprocess.DEVNULL)
    return brian2_wall_seconds(directory)


# ---------------------------------------------------------------- driver


def part(python, *args):
    out = subprocess.run([python, os.path.abspath(__file__), *args], capture_output=True, text=True, check=True,
                         env={k: v for k, v in os.environ.items() if not k.startswith("OPENBLAS_")})
    return json.loads(out.stdout.strip().splitlines()[-1])


def check(a, net, npz, steps, tmp):
    """Spike counts over the first `steps` steps of the network: snsgrasp
    (`simulate` of it written as TOML), Brian2 (the same discrete step,
    so equal but for -ffast-math rounding), SNS-Toolbox numpy and torch
    (forward Euler, torch in float32; 0.6 % more spikes over 2000 steps of
    60 neurons, 7.7 % over the first 20 of 4000, whose neurons fire
    nearly in step, so a shift of the first spikes counts for all)."""
    n = net["n"]
    path = npz[:-len(".npz")] + ".toml"
    if not os.path.exists(path):
        with open(path + ".tmp", "w") as f:
            f.write(toml(net))
        os.replace(path + ".tmp", path)
    sim = os.path.join(tmp, f"s{n}.csv")
    subprocess.run([a.snsgrasp, "simulate", path, "--dt", repr(DT), "--steps", str(steps), "--record", "s",
                    "--out", sim], check=True)
    ours = float(np.loadtxt(sim, delimiter=",", skiprows=1, ndmin=2)[:, 1:].sum())
    res = dict(check_neurons=n, check_steps=steps, snsgrasp_spikes=ours)
    res.update(part(a.brian2_python, "--part", "brian2", "--net", npz, "--count", str(steps),
                    "--dir", os.path.join(tmp, f"brian_count{n}")))
    tb = part(a.snstb_python, "--part", "snstb", "--net", npz, "--backends", a.backends, "--count", str(steps))
    res.update({f"sns_toolbox_{k}": v for k, v in tb.items() if k.endswith("_spikes")})
    for k in list(res):
        if k.endswith("_spikes") and k != "snsgrasp_spikes":
            res[k.replace("_spikes", "_rel_diff")] = res[k] / ours - 1.0
    return res


def one_round(a, r, n, tb_steps, steps, npz, d, rows, net):
    """One interleaved round; the order of the four runs rotates with `r`."""
    def snstb():
        tb = part(a.snstb_python, "--part", "snstb", "--net", npz, "--steps", str(tb_steps), "--backends", a.backends)
        for b in a.backends.split(","):
            rows[b].append(tb[b])

    def brian():
        rows["brian2"].append(steps / brian2_seconds(d))

    def ours(threads, key):
        res = bench_sns(a.snsgrasp, n, a.density, steps, a.seed, threads, spiking=True)
        assert res["synapses"] == net["synapses"], (res["synapses"], net["synapses"])
        rows[key].append(res["steps_per_s"])
        rows["threads"] = res["threads"] if threads == 0 else rows.get("threads", 0)

    runs = [snstb, brian, lambda: ours(1, "sns1"), lambda: ours(0, "sns")]
    rows["load"].append(os.getloadavg()[0])
    for f in runs[r % 4:] + runs[:r % 4]:
        f()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--part", choices=["snstb", "brian2"], help="internal: run one side in its interpreter")
    ap.add_argument("--net", help="internal: the network's .npz")
    ap.add_argument("--steps", type=int, help="internal: steps timed")
    ap.add_argument("--count", type=int, default=0, help="internal: count spikes over this many steps instead")
    ap.add_argument("--dir", help="internal: Brian2's project folder")
    ap.add_argument("--backends", default="numpy,torch", help="SNS-Toolbox backends, comma-separated")
    ap.add_argument("--snsgrasp", help="the snsgrasp binary")
    ap.add_argument("--snstb-python", help="a python with sns-toolbox==1.5.2 (and torch)")
    ap.add_argument("--brian2-python", help="a python with brian2")
    ap.add_argument("--sizes", default="60:2000:20000,4000:20:300",
                    help="n:snstb_steps:steps[:check_steps],...; check_steps defaults to snstb_steps")
    add_network_args(ap, rounds=5)
    ap.add_argument("--cache", help="a folder to keep the generated networks in (4000 neurons take minutes)")
    a = ap.parse_args()
    if a.part == "snstb":
        return snstb_part(a)
    if a.part == "brian2":
        return brian2_part(a)
    tmp = tempfile.mkdtemp(prefix="spiking_bench_")
    for size in a.sizes.split(","):
        n, tb_steps, steps, *rest = (int(s) for s in size.split(":"))
        npz = os.path.join(a.cache or tmp, f"spiking_net_{n}_{a.density!r}_{a.seed}.npz")
        if not os.path.exists(npz):
            save_net(random_spiking_spec(n, a.density, a.seed), npz)
        net = load_net(npz)
        net["synapses"] = len(net["arrays"][0])
        print(json.dumps(check(a, net, npz, rest[0] if rest else tb_steps, tmp)), flush=True)
        d = os.path.join(tmp, f"brian{n}")
        comp = part(a.brian2_python, "--part", "brian2", "--net", npz, "--steps", str(steps), "--dir", d)
        rows = {k: [] for k in a.backends.split(",") + ["brian2", "sns1", "sns", "load"]}
        for r in range(a.rounds):
            one_round(a, r, n, tb_steps, steps, npz, d, rows, net)
            print(json.dumps(dict(neurons=n, round=r + 1, **{k: v[-1] for k, v in rows.items() if k != "threads"})),
                  file=sys.stderr, flush=True)
        threads = rows.pop("threads")
        med = {k: float(np.median(v)) for k, v in rows.items()}
        best = max(a.backends.split(","), key=lambda b: med[b])
        res = dict(neurons=n, density=a.density, synapses=net["synapses"], rounds=a.rounds,
                   sns_toolbox_steps=tb_steps, steps=steps, brian2_compile_s=comp["compile_s"],
                   **{f"sns_toolbox_{b}_steps_per_s": med[b] for b in a.backends.split(",")},
                   sns_toolbox_fastest=best, brian2_steps_per_s=med["brian2"],
                   snsgrasp_threads1_steps_per_s=med["sns1"], snsgrasp_default_threads=threads,
                   snsgrasp_default_steps_per_s=med["sns"],
                   ratio_threads1_vs_best_sns_toolbox=med["sns1"] / med[best],
                   ratio_threads1_vs_brian2=med["sns1"] / med["brian2"],
                   ratio_default_vs_brian2=med["sns"] / med["brian2"],
                   **{f"{k}_of_rounds": float(np.median(np.array(rows[x]) / np.array(rows[y])))
                      for k, x, y in (("ratio_threads1_vs_best_sns_toolbox", "sns1", best),
                                      ("ratio_threads1_vs_brian2", "sns1", "brian2"),
                                      ("ratio_default_vs_brian2", "sns", "brian2"))},
                   load_1min=[min(rows["load"]), max(rows["load"])], all=rows)
        print(json.dumps(res), flush=True)


if __name__ == "__main__":
    sys.exit(main())
