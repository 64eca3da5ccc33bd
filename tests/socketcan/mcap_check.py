#!/usr/bin/env python3
"""A recording made with `--record-format csv,mcap` on vcan0, read by the `mcap` Python
library: every CAN message equals its can.log line (time, bus, ID, format, data, direction),
every state message its samples.csv row, the counts the report's, every message its schema.

  tests/socketcan/mcap_check.py REC_DIR REPORT_JSON [BUS_LOG]

With BUS_LOG (candump's capture of vcan0 during a run of the same frames, the independent
witness): the sent CAN messages, in order, are the frames the bus carried.
"""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "pyhelpers"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import capture  # noqa: E402

from mcap_oracle import (CAN, STATE, candump_lines, check_can, check_schema,  # noqa: E402
                         check_state, read, samples_csv)


def frame_text(m):
    """candump's text of a frame: ID#DATA (ID##0DATA for CAN FD)."""
    ident = f"{m['id']:08X}" if m["extended"] else f"{m['id']:03X}"
    data = bytes(m["data"]).hex().upper()
    return f"{ident}##0{data}" if m["fd"] else f"{ident}#{data}"


def main():
    rec, report = Path(sys.argv[1]), json.loads(Path(sys.argv[2]).read_text())
    summary, messages, schemas = read(rec / "recording.mcap")
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts[STATE] == report["record"]["samples"], (counts, report["record"])
    assert counts[CAN] == report["record"]["frames"] > 0, (counts, report["record"])
    for _, m, _ in messages[CAN]:
        check_schema(schemas[CAN], m)
    check_can(messages[CAN], candump_lines(rec / "can.log"))
    check_state(messages[STATE], samples_csv(rec / "samples.csv"), schemas[STATE])
    if len(sys.argv) > 3:
        sent = [frame_text(m) for _, m, _ in messages[CAN] if m["direction"] == "sent"]
        verdict, text = capture.against(capture.read(sys.argv[3]), sent)
        assert verdict != "fail", f"the MCAP file's sent frames against the bus: {text}"
        if verdict == "capture":
            print(f"mcap_check: skip the bus against the MCAP file's {len(sent)} sent frames: {text}")
        else:
            print(f"mcap_check: the {len(sent)} sent frames are the frames candump saw on the bus")
    directions = {m["direction"] for _, m, _ in messages[CAN]}
    print(f"mcap_check: {counts[CAN]} CAN messages ({', '.join(sorted(directions))}) and "
          f"{counts[STATE]} state messages equal can.log and samples.csv")


if __name__ == "__main__":
    main()
