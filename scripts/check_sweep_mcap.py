"""Independent check of a gearbounce sweep MCAP with the Python `mcap`
reader and its ROS 2 decoder: every SweepPoint message decodes, and its
fields equal the sweep's CSV.

Usage: python scripts/check_sweep_mcap.py SWEEP.mcap SWEEP.csv
"""

import csv
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main() -> int:
    mcap_path, csv_path = sys.argv[1], sys.argv[2]
    with open(csv_path, newline="") as f:
        rows = {
            (float(r["mesh_frequency_hz"]), float(r["mean_load_n"]), r["direction"]): r
            for r in csv.DictReader(f)
        }
    seen = 0
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, p in reader.iter_decoded_messages():
            if schema.name != "gearbounce_msgs/msg/SweepPoint":
                continue
            r = rows[(p.mesh_frequency_hz, p.mean_load_n, p.direction)]
            assert p.max_contact_force_n == float(r["max_contact_force_n"]), channel.topic
            assert p.dynamic_factor == float(r["dynamic_factor"])
            assert p.loss_of_contact_events == int(r["loss_of_contact_events"])
            assert p.settled == (r["settled"] == "true")
            assert message.log_time == round(p.mesh_frequency_hz * 1e9)
            seen += 1
    assert seen == len(rows), f"{seen} points decoded, {len(rows)} in the CSV"
    print(f"python mcap: decoded {seen} sweep points; fields equal the CSV")
    return 0


if __name__ == "__main__":
    sys.exit(main())
