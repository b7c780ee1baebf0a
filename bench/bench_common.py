"""Shared by the comparison scripts of bench/ (brian2_bench.py,
spiking_bench.py): the generator of the engine's random networks, the
wall clock compiled into Brian2's standalone projects, and the runs of
`snsgrasp bench sns`.

Each script imports it from its own folder (Python puts a script's folder
first on sys.path), so it works from any interpreter that has numpy.
"""

import json
import os
import subprocess

MASK = (1 << 64) - 1


class SplitMix64:
    """`sns::bench::SplitMix64`: the same stream for the same seed, so the
    networks generated here equal the engine's draw for draw."""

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


WALL_FILE = "wall.txt"


def brian2_time_network_run(b2):
    """Compile a monotonic wall clock around the next network run of the
    standalone project into it; `brian2_wall_seconds` reads the result.
    Call it after the warm-up run and before the timed one."""
    b2.device.insert_code("before_network_run", "timespec _t0, _t1; clock_gettime(CLOCK_MONOTONIC, &_t0);")
    b2.device.insert_code("after_network_run", "clock_gettime(CLOCK_MONOTONIC, &_t1);"
                          f' {{ std::ofstream _f("{WALL_FILE}"); _f.precision(17);'
                          " _f << (_t1.tv_sec - _t0.tv_sec) + 1e-9 * (_t1.tv_nsec - _t0.tv_nsec); }")


def brian2_wall_seconds(directory):
    """Seconds of the timed network run of the project last run in `directory`."""
    with open(os.path.join(directory, WALL_FILE)) as f:
        return float(f.read())


def add_network_args(ap, rounds):
    """The options every script shares: the random network's density and
    seed (`bench sns`'s defaults) and the number of interleaved rounds."""
    ap.add_argument("--density", type=float, default=0.1, help="connection probability of each ordered pair")
    ap.add_argument("--seed", type=int, default=1, help="seed of the random network")
    ap.add_argument("--rounds", type=int, default=rounds, help="interleaved rounds")


def bench_sns(exe, n, density, steps, seed, threads, spiking=False):
    """One `snsgrasp bench sns` run of the random network; its JSON object."""
    cmd = [exe, "bench", "sns", "--neurons", str(n), "--density", str(density), "--steps", str(steps),
           "--seed", str(seed), "--threads", str(threads)]
    out = subprocess.run(cmd + (["--spiking"] if spiking else []), capture_output=True, text=True, check=True)
    return json.loads(out.stdout)
