"""Checks of a recording.mf4 with asammdf (the independent reader), against the same run's
samples.csv, can.log and python cantools' decoding of can.log with the DBC. Used by
tests/recording and, in the VM, by tests/socketcan/mf4_check.py."""

import struct

import numpy as np
from asammdf import MDF

from mcap_oracle import candump_lines

STATE_GROUP = "rig-sim state"
# The unit each column must carry (written here from docs/scenarios.md, not read from rig-sim).
UNITS = {"sim_time_s": "s", "wall_time_ns": "ns", "laser_y_m": "m", "roller_speed_m_s": "m/s",
         "roller_setpoint_m_s": "m/s", "roller_angle_rad": "rad", "gimbal_xi_rad": "rad",
         "rotor_rad_s": "rad/s", "y_m": "m", "psi_rad": "rad", "xi_rad": "rad",
         "y_dot_m_s": "m/s", "psi_dot_rad_s": "rad/s", "xi_dot_rad_s": "rad/s"}
INTEGER = {"sequence", "wall_time_ns", "encoder_count", "laser_counts", "flags", "overruns",
           "encoder_index_count"}


def groups(mdf):
    """{acquisition name: group index}."""
    return {g.channel_group.acq_name: i for i, g in enumerate(mdf.groups)}


def state_group(mdf):
    return groups(mdf)[STATE_GROUP]


def bits(x):
    return struct.pack("<d", float(x))


def check_state(mdf, rows, exact_count=True):
    """Every state channel equals samples.csv's column to the bit (integers exactly, of an
    integer type), with its unit and a description; sim_time_s is the group's time master.
    Without exact_count the file may hold fewer samples than the CSV (a killed run): compared
    where both have them."""
    g = state_group(mdf)
    names = list(rows[0])
    master = mdf.get_master(g)
    if exact_count:
        assert len(master) == len(rows), (len(master), len(rows))
    n = min(len(master), len(rows))
    assert n > 0
    for name in names:
        ch = mdf.get(name, group=g)
        assert len(ch.samples) == len(master), name
        ch.samples, ch.timestamps = ch.samples[:n], ch.timestamps[:n]
        assert ch.comment, f"{name} has no description"
        assert ch.unit == UNITS.get(name, ""), (name, ch.unit)
        col = [r[name] for r in rows[:n]]
        if name in INTEGER:
            assert ch.samples.dtype.kind in "iu", (name, ch.samples.dtype)
            want = np.array([int(v) for v in col], dtype=ch.samples.dtype)
            bad = np.flatnonzero(ch.samples != want)
            assert bad.size == 0, (name, bad[:5], ch.samples[bad[:5]], want[bad[:5]])
        else:
            got = ch.samples.astype("<f8").tobytes()
            want = np.array([float(v) for v in col], dtype="<f8").tobytes()
            if got != want:
                a = np.frombuffer(got, "<u8")
                b = np.frombuffer(want, "<u8")
                i = int(np.flatnonzero(a != b)[0])
                raise AssertionError(f"{name}: row {i} is {ch.samples[i]!r}, samples.csv {col[i]}")
        # The time base: the master's values are sim_time_s's.
        assert np.array_equal(ch.timestamps, master[:n]), name
    return n


def frames(mdf):
    """(time_s, id, extended, fd, data bytes, direction T/R, dlc) of each frame of the bus logging."""
    g = next(i for i, grp in enumerate(mdf.groups)
             if grp.channel_group.acq_source and grp.channel_group.acq_source.bus_type == 2)
    get = lambda n: mdf.get(f"CAN_DataFrame.{n}", group=g).samples  # noqa: E731
    t = mdf.get_master(g)
    ids, ide, length, data = get("ID"), get("IDE"), get("DataLength"), get("DataBytes")
    direction, edl, dlc = get("Dir"), get("EDL"), get("DLC")
    out = []
    for i in range(len(t)):
        n = int(length[i])
        out.append((float(t[i]), int(ids[i]) & 0x1FFFFFFF, bool(ide[i]), bool(edl[i]),
                    bytes(data[i][:n]), "T" if int(direction[i]) else "R", int(dlc[i])))
    return out


def check_frames(mdf, can_log, epoch_us=0):
    """Every frame of the bus logging is can.log's line of the same index: time (can.log holds
    it to the µs), ID, format, data and direction."""
    got, lines = frames(mdf), candump_lines(can_log)
    assert len(got) == len(lines), (len(got), len(lines))
    for i, ((t, ident, ext, fd, data, d, dlc), (t_us, _, l_id, l_ext, l_fd, l_data, l_dir)) in \
            enumerate(zip(got, lines)):
        assert (ident, ext, fd, data, d) == (l_id, l_ext, l_fd, l_data, l_dir), (i, got[i], lines[i])
        assert epoch_us + round(t * 1e6) == t_us, (i, t, t_us)
        assert dlc == (len(data) if len(data) <= 8 else
                       {12: 9, 16: 10, 20: 11, 24: 12, 32: 13, 48: 14, 64: 15}[len(data)])
    return len(got)
