"""Two or more snsgrasp builds on the engine benchmark (`snsgrasp bench
sns`, the non-spiking random network), interleaved: in each round every
build runs every case once, the order of the builds rotated each round.
Prints one JSON line per round (stderr) and one JSON object per case with
the medians and the ratios of each build to the first (above 1: faster
than the first), and the 1-minute load average over the rounds.

    python3 bench/engine_ab.py --snsgrasp OLD/snsgrasp,NEW/snsgrasp --rounds 7 \\
        --cases 60:200000:1,4000:500:1,4000:500:0

`--cases neurons:steps:threads` (threads 0: the default, one per 2^17
synapses); density 0.1 and seed 1 as `bench sns`'s defaults. Needs only
Python 3 (no numpy).
"""

import argparse
import json
import os
import statistics
import sys

from bench_common import add_network_args, bench_sns


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--snsgrasp", required=True, help="comma-separated binaries; ratios are to the first")
    ap.add_argument("--cases", default="60:200000:1,4000:500:1,4000:500:0", help="neurons:steps:threads,...")
    add_network_args(ap, rounds=7)
    a = ap.parse_args()
    exes = a.snsgrasp.split(",")
    cases = [tuple(int(v) for v in c.split(":")) for c in a.cases.split(",")]
    rows = {(c, e): [] for c in cases for e in range(len(exes))}
    loads = []
    for r in range(a.rounds):
        loads.append(os.getloadavg()[0])
        for c in cases:
            for k in range(len(exes)):
                e = (k + r) % len(exes)
                res = bench_sns(exes[e], c[0], a.density, c[1], a.seed, c[2])
                rows[(c, e)].append(res["steps_per_s"])
        last = {":".join(map(str, c)) + f"/build{e}": v[-1] for (c, e), v in rows.items()}
        print(json.dumps(dict(round=r + 1, load=loads[-1], **last)), file=sys.stderr, flush=True)
    for c in cases:
        med = [statistics.median(rows[(c, e)]) for e in range(len(exes))]
        ratios = [[x / y for x, y in zip(rows[(c, e)], rows[(c, 0)])] for e in range(len(exes))]
        print(json.dumps(dict(neurons=c[0], steps=c[1], threads=c[2], rounds=a.rounds, builds=exes,
                              steps_per_s=med, ratio_to_first=[m / med[0] for m in med],
                              ratio_of_rounds_to_first=[statistics.median(x) for x in ratios],
                              load_1min=[min(loads), max(loads)], all=[rows[(c, e)] for e in range(len(exes))])),
              flush=True)


if __name__ == "__main__":
    sys.exit(main())
