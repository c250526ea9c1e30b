#!/usr/bin/env python3
"""The book sweep (50..2000 Hz by 50 at 3 kN, book phase) timed as whole
commands against the book's program in GNU Octave, interleaved in rounds so
that both see the same machine state.

    scripts/bench-book-sweep.py [--rounds 6] [--runs 40] [--octave-dir DIR]

Each round runs Octave once (``smith_sweep(3000, FILE)`` from
``../shared/reference/smith_sweep.m``, if Octave is installed), then
``gearbounce sweep`` ``--runs`` times with each set of outputs: none, the CSV
(what the Octave script writes), and the default ``.rrd`` and ``.mcap``.
Prints each round's Octave time and gearbounce medians, then the ratios of
the medians over all rounds. Needs a release build (``cargo build
--release``).
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BINARY = os.path.join(ROOT, "target", "release", "gearbounce")
CONFIG = os.path.join(ROOT, "configs", "smith-helical.toml")
LISTING = os.path.join(ROOT, "..", "shared", "reference", "smith_sweep.m")
SWEEP = [
    "sweep", CONFIG, "--set", "run.phase=book", "--loads", "3000",
    "--from", "50", "--to", "2000", "--step", "50",
]


def timed(cmd, cwd):
    start = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--octave-dir", help="folder holding smith_sweep.m "
                    "(default: a copy of ../shared/reference/smith_sweep.m)")
    args = ap.parse_args()
    if not os.access(BINARY, os.X_OK):
        sys.exit(f"{BINARY} not found: run cargo build --release first")
    work = tempfile.mkdtemp(prefix="gearbounce-bench-")
    try:
        octave = shutil.which("octave")
        octave_dir = args.octave_dir or work
        if octave and not args.octave_dir:
            if os.path.exists(LISTING):
                shutil.copy(LISTING, work)
            else:
                print(f"no {LISTING}: Octave skipped")
                octave = None
        variants = {
            "none": SWEEP + ["--no-rrd", "--no-mcap"],
            "csv": SWEEP + ["--no-rrd", "--no-mcap", "--csv",
                            os.path.join(work, "g.csv")],
            "rrd+mcap": SWEEP + ["--rrd", os.path.join(work, "g.rrd")],
        }
        octave_s = []
        medians = {name: [] for name in variants}
        for r in range(args.rounds):
            line = f"round {r + 1}:"
            if octave:
                t = timed([octave, "--no-gui", "-q", "--eval",
                           "smith_sweep(3000, 'o.csv')"], octave_dir)
                octave_s.append(t)
                line += f" octave {t:.3f} s"
            for name, cmd in variants.items():
                ts = [timed([BINARY] + cmd, work) for _ in range(args.runs)]
                medians[name].append(statistics.median(ts))
                line += f"  {name} {1e3 * medians[name][-1]:.2f} ms"
            print(line, flush=True)
        for name, ms in medians.items():
            summary = (f"{name}: median of round medians "
                       f"{1e3 * statistics.median(ms):.2f} ms "
                       f"(range {1e3 * min(ms):.2f}-{1e3 * max(ms):.2f})")
            if octave_s:
                ratio = statistics.median(octave_s) / statistics.median(ms)
                summary += f", {ratio:.0f}x faster than Octave"
            print(summary)
        if octave_s:
            print(f"octave: median {statistics.median(octave_s):.3f} s "
                  f"(range {min(octave_s):.3f}-{max(octave_s):.3f})")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
