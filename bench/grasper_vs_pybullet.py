#!/usr/bin/env python3
"""Interleaved rounds of `snsgrasp bench grasper` and bench/pybullet_pick_place.py.

Each round runs both (alternating which goes first) with --trials T, then
prints the per-round seconds per trial and the ratio of the medians
(PyBullet / snsgrasp: above 1 means snsgrasp is faster).
Usage: python3 bench/grasper_vs_pybullet.py --snsgrasp target/release/snsgrasp \
           [--python /work/venv-bench/bin/python] [--rounds 5] [--trials 5]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def run(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    line = next(l for l in out.splitlines() if l.startswith("{"))
    return json.loads(line)["seconds_per_trial"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--snsgrasp", default="target/release/snsgrasp")
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--trials", type=int, default=5)
    a = ap.parse_args()
    ours = [a.snsgrasp, "bench", "grasper", "--trials", str(a.trials)]
    theirs = [a.python, os.path.join(HERE, "pybullet_pick_place.py"), "--trials", str(a.trials)]
    rs, pb = [], []
    for i in range(a.rounds):
        pair = [(ours, rs), (theirs, pb)]
        for cmd, acc in pair if i % 2 == 0 else pair[::-1]:
            acc.append(run(cmd))
        print(f"round {i + 1}: snsgrasp {rs[-1] * 1e3:.1f} ms, pybullet {pb[-1] * 1e3:.1f} ms",
              flush=True)
    m_rs, m_pb = statistics.median(rs), statistics.median(pb)
    print(json.dumps({"snsgrasp_s": m_rs, "pybullet_s": m_pb, "ratio": m_pb / m_rs,
                      "rounds": a.rounds, "trials": a.trials}))


if __name__ == "__main__":
    main()
