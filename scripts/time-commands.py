#!/usr/bin/env python3
"""Times whole commands side by side, interleaved, so that a machine whose
speed drifts (a shared VM) slows every variant alike.

Each round runs every command once, in a shuffled order; after all rounds
it prints, per command, the median, the quartiles and the fastest run, in
milliseconds.

Usage:
  scripts/time-commands.py [--runs N] [--warmup K] LABEL 'COMMAND' [LABEL 'COMMAND' ...]

Example (the 100,000-step recording figures):
  B=target/release/gearbounce; C="run configs/smith-helical.toml --set run.meshes=4000"
  scripts/time-commands.py --runs 9 \
    none "$B $C --no-rrd --no-mcap" \
    rrd  "$B $C --rrd /tmp/t.rrd --no-mcap" \
    mcap "$B $C --no-rrd --mcap /tmp/t.mcap"
"""

import argparse
import random
import shlex
import statistics
import subprocess
import sys
import time


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=9, help="timed rounds (default 9)")
    parser.add_argument("--warmup", type=int, default=1, help="untimed rounds first (default 1)")
    parser.add_argument("pairs", nargs="+", help="LABEL COMMAND pairs")
    args = parser.parse_args()
    if len(args.pairs) % 2:
        parser.error("give LABEL COMMAND pairs")
    commands = [(args.pairs[i], shlex.split(args.pairs[i + 1])) for i in range(0, len(args.pairs), 2)]
    times = {label: [] for label, _ in commands}
    for round_no in range(args.warmup + args.runs):
        order = list(commands)
        random.shuffle(order)
        for label, argv in order:
            start = time.perf_counter()
            done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            elapsed = time.perf_counter() - start
            if done.returncode != 0:
                sys.stderr.write(f"{label}: exit {done.returncode}\n{done.stderr.decode()}\n")
                return 1
            if round_no >= args.warmup:
                times[label].append(elapsed * 1e3)
    width = max(len(label) for label, _ in commands)
    print(f"{'command':<{width}}  median ms  (q1 – q3)          fastest  runs")
    for label, _ in commands:
        t = sorted(times[label])
        q = statistics.quantiles(t, n=4) if len(t) > 1 else [t[0]] * 3
        print(f"{label:<{width}}  {q[1]:9.2f}  ({q[0]:8.2f} – {q[2]:8.2f})  {t[0]:8.2f}  {len(t)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
