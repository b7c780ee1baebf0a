#!/usr/bin/env python3
"""An SNS-Toolbox 1.5.2 network imported with `snsgrasp.from_sns_toolbox`:
(1) its outputs against SNS-Toolbox's own numpy simulation at several time
steps (max |difference| in mV: first order in dt, the forward- vs
backward-Euler difference), (2) the speed of stepping it here against
SNS-Toolbox's backends (per step, medians of --rounds interleaved rounds).

    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python bench/snstoolbox_import.py

needs sns-toolbox==1.5.2 and `pip install ./python` in the same venv. The
network is the one of python/tests/test_sns_toolbox.py (6 neurons, individual
and matrix connections, 4 inputs, 5 outputs). Prints one JSON object.
"""

import argparse
import json
import sys
import time
from pathlib import Path
from statistics import median

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python" / "tests"))
from test_sns_toolbox import example_network, inputs, run_both  # noqa: E402

import snsgrasp  # noqa: E402


def time_theirs(net, backend, x):
    model = net.compile(dt=0.01, backend=backend)
    if backend == "numpy":
        xs = list(x)
    else:
        import torch

        xs = [torch.as_tensor(r, dtype=torch.float32) for r in x]
    for r in xs[:200]:
        model(r)
    t0 = time.perf_counter()
    for r in xs:
        model(r)
    return (time.perf_counter() - t0) / len(xs)


def time_ours(net, x):
    ours = snsgrasp.from_sns_toolbox(net, dt_ms=0.01, match_backend=True)
    sim = ours.simulator()
    step = sim.step
    for r in x[:200]:
        step(r)
    t0 = time.perf_counter()
    for r in x:
        step(r)
    per_call = (time.perf_counter() - t0) / len(x)
    t0 = time.perf_counter()
    ours.simulate(x)
    bulk = (time.perf_counter() - t0) / len(x)
    return per_call, bulk


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--backends", default="numpy,torch")  # sparse: 6.7 ms per step here, add it by hand
    a = ap.parse_args()
    net = example_network()
    accuracy = {}
    for dt in (0.02, 0.01, 0.005, 0.0025):
        o, t, _ = run_both(net, dt, 60.0)
        accuracy[str(dt)] = float(np.abs(o - t).max())
    x = inputs(a.steps, 0.01)
    backends = a.backends.split(",")
    rounds = []
    for r in range(a.rounds):
        row = {b: time_theirs(net, b, x) for b in backends}
        row["snsgrasp_step"], row["snsgrasp_simulate"] = time_ours(net, x)
        rounds.append(row)
        print(f"round {r + 1}/{a.rounds}", file=sys.stderr)
    med = {k: median(r[k] for r in rounds) for k in rounds[0]}
    fastest = min(backends, key=lambda b: med[b])
    res = {
        "max_abs_diff_mv_by_dt_ms": accuracy,
        "seconds_per_step_median": med,
        "fastest_sns_toolbox_backend": fastest,
        "ratio_fastest_over_snsgrasp_step": median(r[fastest] / r["snsgrasp_step"] for r in rounds),
        "ratio_fastest_over_snsgrasp_simulate": median(r[fastest] / r["snsgrasp_simulate"] for r in rounds),
        "rounds": a.rounds,
        "steps": a.steps,
    }
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
