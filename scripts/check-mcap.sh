#!/usr/bin/env bash
# Runs the book case and checks its files with third-party readers: the
# `.rrd` with `rerun rrd verify` of the SDK that writes it (0.36.3) and of
# the newest rerun-sdk the package registry serves (asked with `pip index
# versions rerun-sdk`; 0.46.1 on 2026-12-18); the `.mcap` with the Python
# mcap reader and ROS 2 decoder, and with rerun's own MCAP converter of
# both versions; a sweep's `.mcap` and a study's `.mcap` likewise. Installs
# the readers into virtual environments under target/ the first time.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${GEARBOUNCE_CHECK_VENV:-target/check-venv}
latest=$(python3 -m pip index versions rerun-sdk 2>/dev/null | sed -n 's/^rerun-sdk (\(.*\))$/\1/p' | head -1)
latest=${GEARBOUNCE_NEWEST_RERUN:-${latest:-0.46.1}}
newest=${GEARBOUNCE_CHECK_VENV_NEWEST:-target/check-venv-$latest}
echo "rerun-sdk versions checked: 0.36.3 (writes the files) and $latest (the newest served)"
if [ ! -x "$venv/bin/rerun" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q rerun-sdk==0.36.3 mcap mcap-ros2-support
fi
if [ ! -x "$newest/bin/rerun" ]; then
  python3 -m venv "$newest"
  "$newest/bin/pip" install -q "rerun-sdk==$latest"
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
./target/release/gearbounce run configs/smith-helical.toml --rrd "$out/book.rrd" --mcap "$out/book.mcap" --csv "$out/book.csv" >/dev/null
./target/release/gearbounce run configs/smith-helical.toml --set mesh.backlash_m=100e-6 --set run.mean_load_n=500 --set run.mesh_frequency_hz=1150 --rrd "$out/back.rrd" --no-mcap >/dev/null
./target/release/gearbounce sweep configs/smith-helical.toml --loads 3000,6000 --from 600 --to 1000 --step 100 --rrd "$out/map.rrd" --no-mcap >/dev/null
./target/release/gearbounce study configs/studies/relief-harris.toml --out "$out/study" >/dev/null
./target/release/gearbounce runup configs/runup.toml --from 400 --to 1400 --seconds 2 --rrd "$out/runup.rrd" --csv "$out/runup.csv" >/dev/null
./target/release/gearbounce orders "$out/runup.csv" --pinion-teeth 37 --rrd "$out/orders.rrd" >/dev/null
./target/release/gearbounce run configs/pitch-errors.toml --rrd "$out/teeth.rrd" --no-mcap >/dev/null
./target/release/gearbounce tour --out "$out/tour" >/dev/null
for rrd in book back map study/study runup orders teeth tour/tour; do
  for v in "$venv" "$newest"; do
    echo "rerun $("$v/bin/rerun" --version 2>/dev/null | head -1 | awk '{print $2}') rrd verify $rrd.rrd"
    "$v/bin/rerun" rrd verify "$out/$rrd.rrd"
  done
done
"$venv/bin/python" scripts/check_mcap.py "$out/book.mcap" "$out/book.csv" "$venv/bin/rerun"
echo "rerun $latest mcap convert book.mcap"
"$newest/bin/rerun" mcap convert "$out/book.mcap" -o "$out/book-from-mcap.rrd"
"$newest/bin/rerun" rrd verify "$out/book-from-mcap.rrd"
./target/release/gearbounce sweep configs/smith-helical.toml --direction both --start previous --loads 3000,6000 --from 500 --to 1500 --step 100 --no-rrd --mcap "$out/sweep.mcap" --csv "$out/sweep.csv" >/dev/null
"$venv/bin/python" scripts/check_sweep_mcap.py "$out/sweep.mcap" "$out/sweep.csv"
"$venv/bin/python" - "$out/study/study.mcap" "$out/study/designs.csv" <<'PY'
import csv, json, sys
from mcap.reader import make_reader
designs = {}
summary = None
with open(sys.argv[1], "rb") as f:
    for schema, channel, message in make_reader(f).iter_messages():
        text = message.data[8:].split(b"\0")[0].decode()
        if channel.topic == "/study/design":
            d = json.loads(text)
            designs[d["design"]] = d
        elif channel.topic == "/gearbounce/summary":
            summary = json.loads(text)
rows = list(csv.DictReader(open(sys.argv[2])))
assert summary is not None and summary["kind"] == "study", "no study summary"
assert len(designs) == len(rows), (len(designs), len(rows))
for r in rows:
    d = designs[int(r["design"])]
    assert (str(d["rank"]) if d["rank"] is not None else "") == r["rank"], (d, r)
    assert d["metrics"]["worst_dynamic_factor"] == float(r["worst_dynamic_factor"]), (d, r)
print(f"study mcap: {len(designs)} designs decoded, ranks and metrics equal designs.csv")
PY
# The run-up's order maps, decoded by the ROS 2 decoder, have the shape its
# summary's axes say.
"$venv/bin/python" - "$out/runup.mcap" <<'PY'
import json, sys
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
arrays, summary = {}, None
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, ros in reader.iter_decoded_messages():
        if channel.topic.startswith("/orders/"):
            arrays[channel.topic] = ros
        elif channel.topic == "/gearbounce/summary":
            summary = json.loads(ros.data)
orders = summary["summary"]["runup"]["orders"]
windows = len(orders["speeds_hz"])
assert windows > 10, windows
for s in orders["signals"]:
    for array, axis in (("order_map", "orders"), ("waterfall", "frequencies_hz")):
        a = arrays[f"/orders/{s['name']}/{array}"]
        dims = [(d.label, d.size) for d in a.layout.dim]
        assert dims[0] == ("window", windows) and dims[1][1] == len(orders[axis]), (array, dims)
        assert len(a.data) == windows * len(orders[axis])
        assert max(a.data) > 0 and min(a.data) >= 0
print(f"run-up mcap: {len(arrays)} order arrays of {windows} windows decoded, shapes as the summary says")
PY
