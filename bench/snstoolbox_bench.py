#!/usr/bin/env python3
"""Speed benchmark of SNS-Toolbox 1.5.2 (the Python reference) on a random
non-spiking network, for comparison with the Rust simulator.

Run it with the interpreter of a virtual environment that holds
``sns-toolbox==1.5.2`` (it pulls in numpy and torch), e.g.

    /work/venv-snstb/bin/python bench/snstoolbox_bench.py \
        --neurons 1000 --density 0.1 --steps 2000 --repeats 5 \
        --backends numpy,torch,sparse --seed 1

It prints ONE JSON object per backend on stdout; progress goes to stderr.

The network
-----------
N non-spiking neurons (SNS-Toolbox defaults: C_m = 5 nF, G_m = 1 uS,
E_rest = 0 mV, no bias).  Every ordered pair (pre i != post j) gets a
non-spiking chemical (conductance) synapse with probability D, drawn with
``numpy.random.default_rng(seed)``.  Each synapse is one of four types
(excitatory/inhibitory, different max conductance and relative reversal
potential; e_lo = 0 mV, e_hi = 20 mV, the SNS-Toolbox defaults).  Max
conductances are divided by the mean in-degree D*(N-1) so the network's
activity stays bounded at every size (this does not change the cost of a
step).  All neurons start at rest (``--v0 random``: seeded uniform in
[0, 20] mV, so synapses are active from the first step).  The first
``--inputs`` neurons (default 3) receive a constant external current; those neurons are the network's outputs (``--outputs
all`` makes every neuron an output instead).

How it is built (``--build``)
-----------------------------
* ``matrix`` (default): the public population / matrix-connection API.
  The neurons are two populations, ``in`` (the input neurons) and ``rest``
  (the others); the synapses are four ``NonSpikingMatrixConnection``
  objects (in->in, in->rest, rest->in, rest->rest) whose max-conductance /
  reversal-potential matrices hold the sampled synapses (0 S where a pair
  has no synapse, which contributes exactly zero current).  This builds
  the 4000-neuron, 10 %-dense network (1.6 M synapses) in seconds.
* ``individual``: one ``add_neuron`` per neuron and one ``add_connection``
  of a ``NonSpikingSynapse`` type object per synapse.  It is the literal
  per-synapse API, usable for small networks (it costs two deep copies per
  synapse, and the sparse compiler densifies/re-sparsifies the whole N x N
  matrix for every synapse, so it does not scale to 1.6 M synapses).
  ``--validate`` builds both ways and checks that they simulate the same.

Either way the compiled model is the same: SNS-Toolbox's numpy and torch
backends always store and update dense N x N synapse matrices, so their
per-step cost depends on N, not on D.

Timing
------
Build time and compile time (``net.compile(backend=..., dt=...)``) are
measured separately and are not part of the step timing.  For each repeat
the model is ``reset()`` (outside the timer), then ``--steps`` calls of
``model(x)`` are timed with ``time.perf_counter``; ``seconds`` is the
median over repeats; ``cpu_seconds`` is the median process CPU time (all
threads) of a repeat, and ``loadavg_1min_before_after`` shows how busy the
shared machine was.  ``--warmup`` untimed steps run once before the
repeats.  Torch runs on the CPU.
"""

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

# Imported once here (it imports torch) so that build_seconds excludes it.
from sns_toolbox.networks import Network
from sns_toolbox.neurons import NonSpikingNeuron
from sns_toolbox.connections import NonSpikingMatrixConnection, NonSpikingSynapse

TOOL = "sns-toolbox 1.5.2"

# (name, base max conductance [uS], relative reversal potential [mV])
SYNAPSE_TYPES = [
    ("exc_strong", 2.0, 134.0),
    ("exc_weak", 1.0, 40.0),
    ("inh_shunt", 1.0, -40.0),
    ("inh_strong", 0.5, -100.0),
]
E_LO = 0.0
E_HI = 20.0


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def sample_synapses(n, density, seed):
    """Return (mask, type_idx): mask[post, pre] is True where a synapse exists."""
    rng = np.random.default_rng(seed)
    mask = rng.random((n, n)) < density
    np.fill_diagonal(mask, False)
    type_idx = rng.integers(0, len(SYNAPSE_TYPES), size=(n, n))
    return mask, type_idx


def synapse_params(n, density):
    scale = 1.0 / max(1.0, density * (n - 1))
    g = np.array([t[1] for t in SYNAPSE_TYPES]) * scale
    e = np.array([t[2] for t in SYNAPSE_TYPES])
    return g, e


def initial_voltages(n, seed, v0):
    """None (every neuron at rest, 0 mV) or seeded uniform [E_LO, E_HI] mV."""
    if v0 == "rest":
        return None
    return np.random.default_rng(seed + 1000003).uniform(E_LO, E_HI, size=n)


def build_matrix(n, density, seed, n_inputs, outputs, v0="rest"):

    mask, type_idx = sample_synapses(n, density, seed)
    g_t, e_t = synapse_params(n, density)
    g_all = np.where(mask, g_t[type_idx], 0.0)
    e_all = np.where(mask, e_t[type_idx], 0.0)
    del type_idx

    neuron = NonSpikingNeuron()
    net = Network(name="bench")
    v = initial_voltages(n, seed, v0)
    net.add_population(neuron, [n_inputs], name="in",
                       initial_value=None if v is None else v[:n_inputs])
    net.add_population(neuron, [n - n_inputs], name="rest",
                       initial_value=None if v is None else v[n_inputs:])
    blocks = {"in": slice(0, n_inputs), "rest": slice(n_inputs, n)}
    for src in ("in", "rest"):
        for dst in ("in", "rest"):
            rs, cs = blocks[dst], blocks[src]
            g = np.ascontiguousarray(g_all[rs, cs])
            e = np.ascontiguousarray(e_all[rs, cs])
            conn = NonSpikingMatrixConnection(
                max_conductance=g,
                reversal_potential=e,
                e_lo=np.full(g.shape, E_LO),
                e_hi=np.full(g.shape, E_HI),
                name=f"{src}->{dst}",
            )
            net.add_connection(conn, src, dst)
    net.add_input("in", size=n_inputs, name="I")
    net.add_output("in", name="Vin")
    if outputs == "all":
        net.add_output("rest", name="Vrest")
    return net, int(mask.sum())


def build_individual(n, density, seed, n_inputs, outputs, v0="rest"):

    mask, type_idx = sample_synapses(n, density, seed)
    g_t, e_t = synapse_params(n, density)
    types = [
        NonSpikingSynapse(max_conductance=float(g_t[k]), reversal_potential=float(e_t[k]),
                          e_lo=E_LO, e_hi=E_HI, name=SYNAPSE_TYPES[k][0])
        for k in range(len(SYNAPSE_TYPES))
    ]
    neuron = NonSpikingNeuron()
    net = Network(name="bench")
    v = initial_voltages(n, seed, v0)
    for i in range(n):
        net.add_neuron(neuron, name=f"n{i}", initial_value=None if v is None else float(v[i]))
    posts, pres = np.nonzero(mask)
    for post, pre in zip(posts.tolist(), pres.tolist()):
        net.add_connection(types[type_idx[post, pre]], pre, post)
    for i in range(n_inputs):
        net.add_input(i, name=f"I{i}")
    n_out = n if outputs == "all" else n_inputs
    for i in range(n_out):
        net.add_output(i, name=f"V{i}")
    return net, int(mask.sum())


def input_vector(backend, n_inputs):
    vals = np.linspace(5.0, 15.0, n_inputs)  # nA
    if backend == "numpy":
        return vals
    import torch
    return torch.tensor(vals, dtype=torch.float32, device="cpu")


def voltages(model):
    v = model.V
    if hasattr(v, "to_dense"):
        v = v.to_dense()
    if hasattr(v, "cpu"):
        v = v.cpu().numpy()
    return np.asarray(v, dtype=np.float64)


def run_steps(model, x, steps):
    for _ in range(steps):
        model(x)


def bench_backend(net, backend, args, n, n_syn, build_s, build_kind):
    extra = {}
    if backend in ("torch", "sparse"):
        import torch
        if args.torch_threads:
            torch.set_num_threads(args.torch_threads)
        extra["torch_threads"] = torch.get_num_threads()
        extra["torch_interop_threads"] = torch.get_num_interop_threads()
        extra["torch_version"] = torch.__version__
        extra["dtype"] = str(torch.get_default_dtype()).replace("torch.", "")
    else:
        extra["dtype"] = "float64"

    t0 = time.perf_counter()
    model = net.compile(backend=backend, dt=args.dt, device="cpu")
    compile_s = time.perf_counter() - t0
    log(f"[{backend}] N={n} compiled in {compile_s:.2f} s")

    x = input_vector(backend, args.inputs)
    model.reset()
    t0 = time.perf_counter()
    run_steps(model, x, args.warmup)
    warm_s = time.perf_counter() - t0
    if args.warmup:
        log(f"[{backend}] warmup {args.warmup} steps: {warm_s:.3f} s "
            f"({args.warmup / warm_s:.1f} steps/s)")

    times, cpu_times = [], []
    load_before = os.getloadavg()
    for r in range(args.repeats):
        model.reset()
        c0 = time.process_time()
        t0 = time.perf_counter()
        run_steps(model, x, args.steps)
        dt_wall = time.perf_counter() - t0
        cpu_times.append(time.process_time() - c0)
        times.append(dt_wall)
        log(f"[{backend}] repeat {r + 1}/{args.repeats}: {dt_wall:.3f} s "
            f"({args.steps / dt_wall:.1f} steps/s)")
    v = voltages(model)
    med = statistics.median(times)
    rec = {
        "tool": TOOL,
        "backend": backend,
        "neurons": n,
        "density": args.density,
        "synapses": n_syn,
        "steps": args.steps,
        "repeats": args.repeats,
        "seconds": med,
        "steps_per_s": args.steps / med,
        "neuron_updates_per_s": n * args.steps / med,
        "synapse_updates_per_s": n_syn * args.steps / med,
        "seconds_all": times,
        "cpu_seconds": statistics.median(cpu_times),
        "cpu_seconds_all": cpu_times,
        "loadavg_1min_before_after": [load_before[0], os.getloadavg()[0]],
        "compile_seconds": compile_s,
        "build_seconds": build_s,
        "build": build_kind,
        "dt_ms": args.dt,
        "inputs": args.inputs,
        "outputs": args.outputs,
        "seed": args.seed,
        "v0": args.v0,
        "final_v_mean_mV": float(v.mean()),
        "final_v_max_mV": float(v.max()),
        "numpy_version": np.__version__,
        "python": platform.python_version(),
        "openblas_env": {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE",
                                                        "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")},
    }
    rec.update(extra)
    return rec


def validate(args, n):
    """Build the network both ways and check the numpy (and torch) simulations agree."""
    net_m, syn_m = build_matrix(n, args.density, args.seed, args.inputs, "all", args.v0)
    net_i, syn_i = build_individual(n, args.density, args.seed, args.inputs, "all", args.v0)
    assert syn_m == syn_i, (syn_m, syn_i)
    for backend in ("numpy", "torch"):
        outs = []
        for net in (net_m, net_i):
            model = net.compile(backend=backend, dt=args.dt)
            x = input_vector(backend, args.inputs)
            for _ in range(200):
                y = model(x)
            outs.append(np.asarray(y.cpu().numpy() if hasattr(y, "cpu") else y, dtype=np.float64))
        diff = float(np.max(np.abs(outs[0] - outs[1])))
        log(f"[validate] {backend}: N={n} synapses={syn_m} max |V_matrix - V_individual| "
            f"after 200 steps = {diff:.3g} mV (V range {outs[0].min():.3f}..{outs[0].max():.3f})")
        if diff > 1e-6 * max(1.0, float(np.abs(outs[0]).max())):
            raise SystemExit("validation failed")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--neurons", type=int, required=True)
    p.add_argument("--density", type=float, default=0.1)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--backends", default="numpy,torch,sparse")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--dt", type=float, default=0.1, help="time step in ms (default 0.1)")
    p.add_argument("--inputs", type=int, default=3, help="neurons that get an external current")
    p.add_argument("--outputs", choices=["inputs", "all"], default="inputs",
                   help="which neurons are network outputs (all adds an N x N output matmul per step)")
    p.add_argument("--v0", choices=["rest", "random"], default="rest",
                   help="initial membrane voltages: all at rest (0 mV), or seeded uniform in [0, 20] mV "
                        "(an active network from step 0; only the sparse backend's cost depends on activity)")
    p.add_argument("--build", choices=["matrix", "individual"], default="matrix")
    p.add_argument("--warmup", type=int, default=20, help="untimed steps before the repeats")
    p.add_argument("--torch-threads", type=int, default=0, help="torch.set_num_threads (0 = torch default)")
    p.add_argument("--steps-sparse", type=int, default=0,
                   help="steps per repeat for the sparse backend only (0 = --steps)")
    p.add_argument("--validate", action="store_true",
                   help="first check that the matrix and per-synapse builds simulate identically")
    args = p.parse_args()

    n = args.neurons
    if not 0 < args.inputs < n:
        raise SystemExit("--inputs must be between 1 and neurons-1")
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    for b in backends:
        if b not in ("numpy", "torch", "sparse"):
            raise SystemExit(f"unknown backend {b}")

    if args.validate:
        validate(args, n)

    builder = build_matrix if args.build == "matrix" else build_individual
    t0 = time.perf_counter()
    net, n_syn = builder(n, args.density, args.seed, args.inputs, args.outputs, args.v0)
    build_s = time.perf_counter() - t0
    log(f"built {args.build} network: {n} neurons, {n_syn} synapses in {build_s:.2f} s")

    steps = args.steps
    for b in backends:
        args.steps = args.steps_sparse if (b == "sparse" and args.steps_sparse) else steps
        rec = bench_backend(net, b, args, n, n_syn, build_s, args.build)
        print(json.dumps(rec), flush=True)
    args.steps = steps


if __name__ == "__main__":
    main()
