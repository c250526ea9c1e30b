"""Independent checks of a gearbounce MCAP file with third-party readers.

1. The Python `mcap` reader with the ROS 2 decoder (`mcap-ros2-support`)
   decodes every message; the contact-force values equal the CSV trace.
2. `rerun mcap convert` turns it into an .rrd in which the contact force is
   a plottable Scalars series (not a raw blob).

Usage: python scripts/check_mcap.py FILE.mcap TRACE.csv RERUN_EXECUTABLE
"""

import csv
import subprocess
import sys
import tempfile
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main() -> int:
    mcap_path, csv_path, rerun = sys.argv[1], sys.argv[2], sys.argv[3]
    decoded = 0
    force = []
    logs = 0
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, ros in reader.iter_decoded_messages():
            decoded += 1
            if channel.topic == "/mesh/contact_force_n":
                force.append(ros.data[0])
            if channel.topic == "/events/loss_of_contact" and ros.level == 30:
                logs += 1
        summary = reader.get_summary()
    total = sum(summary.statistics.channel_message_counts.values())
    assert decoded == total, f"decoded {decoded} of {total} messages"
    with open(csv_path) as f:
        trace = [float(r["contact_force_n"]) for r in csv.DictReader(f)]
    assert force == trace, "contact force differs from the CSV trace"
    print(f"python mcap: decoded all {decoded} messages; force equals CSV ({len(force)} steps); {logs} loss-of-contact log entries")

    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "converted.rrd"
        subprocess.run([rerun, "mcap", "convert", mcap_path, "-o", str(out)], check=True, capture_output=True)
        printed = subprocess.run([rerun, "rrd", "print", "-v", str(out)], check=True, capture_output=True, text=True).stdout
    lines = [l for l in printed.splitlines() if "/mesh/contact_force_n" in l and "Scalars:scalars" in l]
    assert lines, "contact force is not a Scalars series after rerun mcap convert"
    print("rerun mcap convert: /mesh/contact_force_n is a Scalars series")
    print("2 passed, 0 failed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
