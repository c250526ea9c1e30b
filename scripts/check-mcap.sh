#!/usr/bin/env bash
# Runs the book case and checks its MCAP with third-party readers (Python
# mcap + ROS 2 decoder, and rerun's own MCAP converter). Installs them into
# a virtual environment under target/ the first time.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${GEARBOUNCE_CHECK_VENV:-target/check-venv}
if [ ! -x "$venv/bin/rerun" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q rerun-sdk==0.36.3 mcap mcap-ros2-support
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
./target/release/gearbounce run configs/smith-helical.toml --rrd "$out/book.rrd" --mcap "$out/book.mcap" --csv "$out/book.csv" >/dev/null
"$venv/bin/rerun" rrd verify "$out/book.rrd"
"$venv/bin/python" scripts/check_mcap.py "$out/book.mcap" "$out/book.csv" "$venv/bin/rerun"
./target/release/gearbounce sweep configs/smith-helical.toml --direction both --start previous --loads 3000,6000 --from 500 --to 1500 --step 100 --no-rrd --mcap "$out/sweep.mcap" --csv "$out/sweep.csv" >/dev/null
"$venv/bin/python" scripts/check_sweep_mcap.py "$out/sweep.mcap" "$out/sweep.csv"
