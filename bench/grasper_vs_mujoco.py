#!/usr/bin/env python3
"""Interleaved rounds of `snsgrasp bench grasper` and bench/mujoco_pick_place.py.

Each round runs, in an order rotated from round to round, `snsgrasp bench
grasper --trials T` of each binary given to --snsgrasp (comma-separated,
e.g. a build of main and of a branch), and bench/mujoco_pick_place.py
--trials T with MuJoCo's default settings and with --sleep. It prints each
round's seconds per trial, then one JSON object with the medians over the
rounds and the ratios of the medians (MuJoCo / snsgrasp: above 1 means
snsgrasp is faster), per snsgrasp binary.
Usage: python3 bench/grasper_vs_mujoco.py --snsgrasp target/release/snsgrasp \
           --python /work/venv-mujoco/bin/python [--rounds 5] [--trials 5]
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
    result = json.loads(line)
    if not result.get("all_placed", True):
        sys.exit(f"{' '.join(cmd)}: a trial did not place the box")
    return result["seconds_per_trial"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--snsgrasp", default="target/release/snsgrasp",
                    help="snsgrasp binaries, comma-separated")
    ap.add_argument("--python", default=sys.executable, help="a Python with mujoco installed")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds")
    ap.add_argument("--trials", type=int, default=5, help="trials per run (median reported)")
    a = ap.parse_args()
    script = os.path.join(HERE, "mujoco_pick_place.py")
    runs = {}
    for exe in a.snsgrasp.split(","):
        runs[exe] = [exe, "bench", "grasper", "--trials", str(a.trials)]
    runs["mujoco"] = [a.python, script, "--trials", str(a.trials)]
    runs["mujoco_sleep"] = [a.python, script, "--trials", str(a.trials), "--sleep"]
    times = {name: [] for name in runs}
    names = list(runs)
    for i in range(a.rounds):
        order = names[i % len(names):] + names[:i % len(names)]
        for name in order:
            times[name].append(run(runs[name]))
        print(f"round {i + 1}: " + ", ".join(f"{n} {times[n][-1] * 1e3:.1f} ms" for n in names),
              flush=True)
    med = {n: statistics.median(t) for n, t in times.items()}
    out = {"rounds": a.rounds, "trials": a.trials, "median_s": med, "ratios": {}}
    for exe in a.snsgrasp.split(","):
        out["ratios"][exe] = {"mujoco_over_snsgrasp": med["mujoco"] / med[exe],
                              "mujoco_sleep_over_snsgrasp": med["mujoco_sleep"] / med[exe]}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
