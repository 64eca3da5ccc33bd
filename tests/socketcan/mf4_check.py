#!/usr/bin/env python3
"""A recording made with `--record-format ...,mf4` on vcan0, read by asammdf: every state
channel equals samples.csv to the bit with its unit, every frame of the bus logging its
can.log line (time, ID, format, data, direction), the counts the report's; and asammdf's
`extract_bus_logging` with the DBC gives, for every message, the signal values python cantools
decodes from can.log (the independent decoder), frame by frame, at the same times.

  tests/socketcan/mf4_check.py REC_DIR REPORT_JSON DBC
"""
import json
import sys
from collections import defaultdict
from pathlib import Path

import cantools
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "pyhelpers"))

from mcap_oracle import candump_lines, samples_csv  # noqa: E402
from mf4_oracle import MDF, check_frames, check_state  # noqa: E402


def cantools_signals(dbc, can_log):
    """{(id, extended): (times s, {signal: scaled values}, {signal: raw integers})} of every
    can.log frame cantools decodes."""
    out = defaultdict(lambda: ([], defaultdict(list), defaultdict(list)))
    for t_us, _, ident, extended, _, data, _ in candump_lines(can_log):
        try:
            m = dbc.get_message_by_frame_id(ident | (0x80000000 if extended else 0))
        except KeyError:
            continue
        values = m.decode(data, decode_choices=False, scaling=True, allow_truncated=True)
        raw = m.decode(data, decode_choices=False, scaling=False, allow_truncated=True)
        times, signals, raws = out[(ident, extended)]
        times.append(t_us / 1e6)
        for k, v in values.items():
            signals[k].append(float(v))
            raws[k].append(int(raw[k]))
    return out


def main():
    rec, report, dbc_path = Path(sys.argv[1]), json.loads(Path(sys.argv[2]).read_text()), sys.argv[3]
    mdf = MDF(rec / "recording.mf4")
    assert mdf.version == "4.10" and mdf.identification.file_identification == b"MDF     "
    samples = check_state(mdf, samples_csv(rec / "samples.csv"))
    frames = check_frames(mdf, rec / "can.log")
    assert (samples, frames) == (report["record"]["samples"], report["record"]["frames"]), report["record"]

    dbc = cantools.database.load_file(dbc_path)
    want = cantools_signals(dbc, rec / "can.log")
    extracted = mdf.extract_bus_logging({"CAN": [(dbc_path, 0)]})
    seen, compared = set(), 0
    for i, group in enumerate(extracted.groups):
        ident = int(group.channel_group.acq_name.split("ID=")[1].split()[0], 16)
        extended = "EXT=True" in group.channel_group.acq_name
        times, signals, raws = want[(ident, extended)]
        seen.add((ident, extended))
        master = extracted.get_master(i)
        assert len(master) == len(times), (hex(ident), len(master), len(times))
        assert np.allclose(master, times, rtol=0, atol=0.5e-6), hex(ident)
        for ch in group.channels[1:]:
            # The raw integers exactly; the physical values (a signal with a value table gives
            # its text there) within a millionth of the signal's scale step.
            raw = extracted.get(ch.name, group=i, raw=True).samples
            assert raw.dtype.kind in "iu" and np.array_equal(raw, raws[ch.name]), (hex(ident), ch.name)
            got = extracted.get(ch.name, group=i).samples
            if got.dtype.kind in "iuf":
                scale = dbc.get_message_by_frame_id(ident).get_signal_by_name(ch.name).scale
                diff = np.abs(got.astype(float) - np.array(signals[ch.name]))
                assert diff.max(initial=0) <= 1e-6 * abs(scale), (hex(ident), ch.name, diff.max())
            compared += len(got)
    assert seen == set(want), f"cantools decoded {sorted(want)}, asammdf extracted {sorted(seen)}"
    received = sum(1 for line in candump_lines(rec / "can.log") if line[6] == "R")
    print(f"mf4_check: {samples} state samples equal samples.csv, {frames} frames ({received} "
          f"received) equal can.log; extract_bus_logging: {len(seen)} messages, {compared} "
          f"signal values equal cantools'")


if __name__ == "__main__":
    main()
