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


def cantools_frames(dbc, can_log):
    """{(id, extended): [(time s, {signal: scaled value}, {signal: raw value})]} of every
    can.log frame cantools decodes (a multiplexed frame gives its multiplexor and its page's
    signals)."""
    out = defaultdict(list)
    for t_us, _, ident, extended, _, data, _ in candump_lines(can_log):
        try:
            m = dbc.get_message_by_frame_id(ident)
        except KeyError:
            continue
        if m.is_extended_frame != extended:
            continue
        # A frame shorter than its message (which rig-sim refuses: wrong DLC) is decoded as
        # the recording's DataBytes hold it: 64 bytes, zero after DataLength.
        if len(data) < m.length:
            data = data + bytes(m.length - len(data))
        try:
            values = m.decode(data, decode_choices=False, scaling=True, allow_truncated=True)
            raw = m.decode(data, decode_choices=False, scaling=False, allow_truncated=True)
        except cantools.database.errors.DecodeError:
            # A multiplexor value the DBC has no page for (a test's bad frame): asammdf still
            # gives its multiplexor and unmultiplexed signals, cantools nothing.
            out[(ident, extended)].append((t_us / 1e6, None, None))
            continue
        out[(ident, extended)].append((t_us / 1e6, values, raw))
    return out


def main():
    rec, report, dbc_path = Path(sys.argv[1]), json.loads(Path(sys.argv[2]).read_text()), sys.argv[3]
    mdf = MDF(rec / "recording.mf4")
    assert mdf.version == "4.10" and mdf.identification.file_identification == b"MDF     "
    samples = check_state(mdf, samples_csv(rec / "samples.csv"))
    n_frames = check_frames(mdf, rec / "can.log")
    assert (samples, n_frames) == (report["record"]["samples"], report["record"]["frames"]), report["record"]

    dbc = cantools.database.load_file(dbc_path)
    want = cantools_frames(dbc, rec / "can.log")
    extracted = mdf.extract_bus_logging({"CAN": [(dbc_path, 0)]})
    seen, compared = set(), 0
    for i, group in enumerate(extracted.groups):
        ident = int(group.channel_group.acq_name.split("ID=")[1].split()[0], 16)
        extended = "EXT=True" in group.channel_group.acq_name
        message = dbc.get_message_by_frame_id(ident)
        names = [ch.name for ch in group.channels[1:]]
        # The frames that carry this group's signals (a multiplexed message: a group per page,
        # and one for the multiplexor, as asammdf extracts them).
        frames = [f for f in want[(ident, extended)] if f[1] is None or set(names) <= set(f[1])]
        seen.add((ident, extended))
        master = extracted.get_master(i)
        if len(master) != len(frames):
            # The undecodable frames are in asammdf's multiplexor group only.
            frames = [f for f in frames if f[1] is not None]
        assert len(master) == len(frames), (hex(ident), names, len(master), len(frames))
        assert np.allclose(master, [f[0] for f in frames], rtol=0, atol=0.5e-6), hex(ident)
        decoded = np.array([f[1] is not None for f in frames])
        frames = [f for f in frames if f[1] is not None]
        for name in names:
            signal = message.get_signal_by_name(name)
            # The raw values exactly (integers of an integer type; an IEEE float signal's
            # float); the physical values (a signal with a value table gives its text there)
            # within a millionth of the signal's scale step.
            raw = extracted.get(name, group=i, raw=True).samples[decoded]
            assert raw.dtype.kind in ("f" if signal.is_float else "iu"), (hex(ident), name, raw.dtype)
            assert np.array_equal(raw, [f[2][name] for f in frames]), (hex(ident), name)
            got = extracted.get(name, group=i).samples[decoded]
            if got.dtype.kind in "iuf":
                diff = np.abs(got.astype(float) - np.array([float(f[1][name]) for f in frames]))
                assert diff.max(initial=0) <= 1e-6 * abs(signal.scale), (hex(ident), name, diff.max())
            compared += len(got)
    assert seen == set(want), f"cantools decoded {sorted(want)}, asammdf extracted {sorted(seen)}"
    received = sum(1 for line in candump_lines(rec / "can.log") if line[6] == "R")
    print(f"mf4_check: {samples} state samples equal samples.csv, {n_frames} frames ({received} "
          f"received) equal can.log; extract_bus_logging: {len(seen)} messages, {compared} "
          f"signal values equal cantools'")


if __name__ == "__main__":
    main()
