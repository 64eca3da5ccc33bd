#!/usr/bin/env python3
"""An independent check of the frames rig-sim sends with a device's own DBC and mapping.

Reads the DBC with python cantools, the mapping (TOML) with tomllib, and a recording (a
candump log of the frames, `T` = sent by the daemon, and the samples of the same run as CSV).
Every sent frame is decoded by cantools and each bound signal compared with the sample of
its tick, converted with this file's own unit table and rounded as the DBC says: equal
within the signal's resolution (clipped to its range; counters wrap). Rolling counters must
step by one per message, checksums (CRC-8 SAE J1850, XOR: plain Python, the client kit's
rigsim.can) must
match, multiplexed messages must carry a mapped page. Optionally `--bus` is a candump log
of the real bus: its frames must be the recording's sent frames, in order per ID; where
candump (`-d`) wrote that it lost frames of its own, those missing there are its, no more
than it counted, and a frame missing anywhere else is the rig's. `--every N`
checks every Nth frame of each message (the counters then step by N).
Exit 1 on any mismatch. Nothing here reads rig-sim's Rust source."""

import argparse
import bisect
import csv
import json
import math
import re
import sys
import tomllib

import cantools
# The client kit's CRC-8 and XOR (plain Python from the published algorithm, not rig-sim's
# Rust), checked against the catalogue's check value here.
from rigsim.can import crc8_sae_j1850, xor8

# Value in the signal's unit of 1 SI unit (docs/dbc.md's table).
UNITS = {
    "m": 1.0, "mm": 1e3, "um": 1e6, "rad": 1.0, "deg": 180.0 / math.pi, "rad/s": 1.0,
    "rpm": 60.0 / (2.0 * math.pi), "m/s": 1.0, "km/h": 3.6, "s": 1.0, "ms": 1e3,
}
# Quantities with a dimension (the rest are counts and flags, carried as they are).
DIMENSIONED = {
    "roller.speed", "roller.setpoint", "roller.angle", "laser.y", "gimbal.xi", "rotor.speed",
    "sim.time", "true.y", "true.psi", "true.xi", "true.y-rate", "true.psi-rate", "true.xi-rate",
}
WRAPPING = {"encoder.count", "encoder.index-count", "sim.tick", "counter"}
FLAG_BITS = {"gimbal.clamp": 0, "rotor.driven": 1, "laser.out-of-range": 2}
COLUMNS = {
    "encoder.count": "encoder_count", "roller.speed": "roller_speed_m_s",
    "roller.setpoint": "roller_setpoint_m_s", "roller.angle": "roller_angle_rad",
    "laser.y": "laser_y_m", "gimbal.xi": "gimbal_xi_rad", "rotor.speed": "rotor_rad_s",
    "sim.time": "sim_time_s", "sim.tick": "sequence", "status.flags": "flags",
    "true.y": "y_m", "true.psi": "psi_rad", "true.xi": "xi_rad", "true.y-rate": "y_dot_m_s",
    "true.psi-rate": "psi_dot_rad_s", "true.xi-rate": "xi_dot_rad_s",
}


assert crc8_sae_j1850(b"123456789") == 0x4B


def parse_log(path):
    """The frames of a candump log, each with its line number last; a `DROPCOUNT:` line
    (`candump -d`: frames candump itself lost) and any other line that is no frame are left
    out (see `capture_drops`)."""
    frames = []
    for n, line in enumerate(open(path)):
        parts = line.split()
        if len(parts) < 3 or not parts[0].startswith("("):
            continue
        t = float(parts[0].strip("()"))
        ident, data = parts[2].split("#", 1)
        fd = data.startswith("#")
        if fd:
            data = data[2:]
        direction = parts[3] if len(parts) > 3 else "T"
        frames.append((round(t * 1e6), int(ident, 16), len(ident) == 8, fd, bytes.fromhex(data), direction, n))
    return frames


def capture_drops(path):
    """Where candump said it lost frames of its own (`candump -d`'s DROPCOUNT lines, written
    before the first frame it read after the loss), as (line number, frames lost)."""
    drops = []
    for n, line in enumerate(open(path)):
        m = re.match(r"DROPCOUNT: dropped (\d+) CAN frames? on", line)
        if m:
            drops.append((n, int(m.group(1))))
    return drops


def binding(entry):
    if isinstance(entry, str):
        return entry, None
    return entry["quantity"], entry.get("factor")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dbc", required=True)
    ap.add_argument("--map", required=True)
    ap.add_argument("--samples", required=True)
    ap.add_argument("--log", required=True)
    ap.add_argument("--bus")
    ap.add_argument("--min-frames", type=int, default=10)
    ap.add_argument("--every", type=int, default=1,
                    help="check every Nth frame of each message (counters then step by N)")
    ap.add_argument("--counter-gaps", action="append", default=[],
                    help="a message whose frames a bus fault held back: its counter may jump")
    a = ap.parse_args()

    db = cantools.database.load_file(a.dbc)
    mapping = tomllib.load(open(a.map, "rb"))
    sent = mapping.get("send", {})
    rows = list(csv.DictReader(open(a.samples)))
    by_time = {round(float(r["sim_time_s"]) * 1e6): r for r in rows}
    log = [f for f in parse_log(a.log) if f[5] == "T"]
    problems = []
    checked = {}
    last_counter = {}
    worst = {}
    seen_rejected = {}

    index = {}
    for t_us, ident, ext, fd, data, _, _ in log:
        m = db.get_message_by_frame_id(ident)
        index[m.name] = index.get(m.name, -1) + 1
        if index[m.name] % a.every:
            continue
        if m.name not in sent:
            problems.append(f"{m.name}: sent but not mapped")
            continue
        if m.is_extended_frame != ext or len(data) != m.length:
            problems.append(f"{m.name}: extended {ext} length {len(data)} against the DBC's {m.is_extended_frame} {m.length}")
            continue
        row = by_time.get(t_us)
        if row is None:
            problems.append(f"{m.name} at {t_us} us: no sample of that time")
            continue
        raw = m.decode(data, decode_choices=False, scaling=False)
        # Physical values from the raw ones, as the DBC defines them (float signals carry
        # the value itself).
        decoded = {}
        for k, v in raw.items():
            sig = m.get_signal_by_name(k)
            decoded[k] = v if sig.is_float else v * sig.scale + sig.offset
        checked[m.name] = checked.get(m.name, 0) + 1
        entries = {k: v for k, v in sent[m.name].items() if "-" not in k}
        for sig_name, entry in entries.items():
            q, factor = binding(entry)
            s = m.get_signal_by_name(sig_name)
            if sig_name not in decoded:
                continue  # another multiplexor page
            got = decoded[sig_name]
            if q == "counter":
                key = m.name
                if (key in last_counter and m.name not in a.counter_gaps
                        and raw[sig_name] != (last_counter[key] + a.every) % (1 << s.length)):
                    problems.append(f"{m.name}.{sig_name}: counter {raw[sig_name]} after {last_counter[key]}")
                last_counter[key] = raw[sig_name]
                continue
            if q.startswith("checksum."):
                byte = s.start // 8  # an 8-bit byte-aligned signal: its byte either way
                others = data[:byte] + data[byte + 1:]
                want = crc8_sae_j1850(others) if q == "checksum.crc8-sae-j1850" else xor8(others)
                if raw[sig_name] != want:
                    problems.append(f"{m.name}.{sig_name}: checksum {raw[sig_name]:#04x}, computed {want:#04x}")
                continue
            if q == "status.overruns":
                # Lockstep (the suites' runs): the rig's software sees no overrun.
                if got != 0:
                    problems.append(f"{m.name}.{sig_name}: {got} overruns in a lockstep run")
                continue
            if q == "status.rejected":
                last = seen_rejected.get(m.name, 0)
                if got < last:
                    problems.append(f"{m.name}.{sig_name}: rejected count fell from {last} to {got}")
                seen_rejected[m.name] = got
                continue
            if q == "status.can-dropped":
                if got not in (0, 1):
                    problems.append(f"{m.name}.{sig_name}: {got} is no flag")
                continue
            if q in FLAG_BITS:
                si = float((int(row["flags"]) >> FLAG_BITS[q]) & 1)
            else:
                si = float(row[COLUMNS[q]])
            if q == "roller.angle":
                si = math.fmod(si, 2.0 * math.pi) % (2.0 * math.pi)  # within one revolution
            k = factor if factor is not None else (UNITS[s.unit] if q in DIMENSIONED else 1.0)
            v = si * k
            if q in WRAPPING:
                want_raw = round((v - s.offset) / s.scale) % (1 << s.length)
                if raw[sig_name] != want_raw:
                    problems.append(f"{m.name}.{sig_name} at {t_us} us: raw {raw[sig_name]}, expected {want_raw}")
                continue
            if s.is_float:
                tol = abs(v) * (1.2e-7 if s.length == 32 else 1e-15) + 1e-300
            else:
                lo, hi = s.minimum, s.maximum
                if lo is not None and hi is not None and lo < hi:
                    v = min(max(v, lo), hi)
                tol = abs(s.scale) / 2 * (1 + 1e-9) + 1e-12 * abs(v)
            err = abs(got - v)
            worst[f"{m.name}.{sig_name}"] = max(worst.get(f"{m.name}.{sig_name}", 0.0), err / tol if tol else 0.0)
            if err > tol:
                problems.append(f"{m.name}.{sig_name} at {t_us} us: {got} {s.unit}, expected {v} (+- {tol})")
        if m.is_multiplexed():
            mux = [s for s in m.signals if s.is_multiplexer][0]
            if raw[mux.name] not in {k2 for s2 in m.signals for k2 in (s2.multiplexer_ids or [])}:
                problems.append(f"{m.name}: multiplexor {raw[mux.name]}")

    for name in sent:
        if checked.get(name, 0) < a.min_frames:
            problems.append(f"{name}: only {checked.get(name, 0)} frames checked")
    capture_lost = 0
    if a.bus:
        drops = capture_drops(a.bus)
        problems += _bus_problems(parse_log(a.bus), drops, log)
        capture_lost = sum(k for _, k in drops)
    print(json.dumps({"frames": checked, "rejected_seen": seen_rejected, "worst_error_over_tolerance": worst, "problems": problems[:20],
                      "capture_lost": capture_lost,
                      "problem_count": len(problems)}, indent=1))
    sys.exit(1 if problems else 0)


def _bus_problems(bus, drops, log):
    """The bus capture against the recording's sent frames, per ID. The capture may start
    after the first frames and end before the last. Where candump lost frames of its own, the
    frames the capture misses must be no more than it counted, and each gap must lie where it
    said so (a DROPCOUNT line between the captured frames around it): a frame gone anywhere
    else is the rig's."""
    lost = sum(k for _, k in drops)
    drop_lines = [n for n, _ in drops]
    problems, missing = [], 0
    for ident in sorted({f[1] for f in log}):
        mine = [f[4] for f in log if f[1] == ident]
        seen = [f[4] for f in bus if f[1] == ident]
        lines = [f[6] for f in bus if f[1] == ident]
        what = f"{ident:#x}: the bus's {len(seen)} frames are not a run of the {len(mine)} recorded"
        if not lost:
            if not seen or not _contiguous(seen, mine):
                problems.append(f"{what} ({_first_difference(seen, mine)}; candump lost none of its own)")
            continue
        gaps = _gaps(seen, mine) if seen else None
        if gaps is None:
            problems.append(f"{what} ({_first_difference(seen, mine)}; candump lost {lost} of its own)")
            continue
        for before, after, k in gaps:
            missing += k
            at = bisect.bisect_right(drop_lines, lines[before])
            if at == len(drop_lines) or drop_lines[at] >= lines[after]:
                problems.append(f"{what}: {k} missing between the capture's lines {lines[before] + 1} and "
                                f"{lines[after] + 1}, where candump counted no loss of its own")
    if missing > lost:
        problems.append(f"the bus misses {missing} recorded frames between captured ones, candump counted {lost} lost")
    return problems


def _gaps(seen, mine):
    """The capture aligned with the recording as a subsequence (earliest match first): each
    run of recorded frames missing between two captured ones as (the captured frame at or
    after which it may begin, the captured frame after it, frames missing), or None when the
    capture is no subsequence. Payloads repeat (at rest every counter period), and the
    earliest alignment puts a gap as late as it can be: it may begin as far back as the
    captured frames before it could equally be the recorded ones that many later. A gap that
    may lie before the first captured frame is the capture's late start, not counted."""
    matched, i = [], 0
    for f in seen:
        while i < len(mine) and mine[i] != f:
            i += 1
        if i == len(mine):
            return None
        matched.append(i)
        i += 1
    gaps = []
    for j in range(len(seen) - 1):
        k = matched[j + 1] - matched[j] - 1
        if k == 0:
            continue
        start = j
        while start >= 0 and seen[start] == mine[matched[start] + k]:
            start -= 1
            if start >= 0 and matched[start + 1] != matched[start] + 1:
                break
        if start >= 0:
            gaps.append((start, j + 1, k))
    return gaps


def _contiguous(seen, mine):
    """Whether the capture is a run of the recording: at some frame where both agree (a
    payload repeats, at rest every counter period: try every place the first one occurs)."""
    return any(mine[i:i + len(seen)] == seen for i, f in enumerate(mine) if f == seen[0])


def _first_difference(seen, mine):
    """Where the capture first leaves the recording, aligned at their first common frame."""
    starts = [i for i, f in enumerate(mine) if f == seen[0]] if seen else []
    if not starts:
        return "the first captured frame is not in the recording"
    i = starts[0]
    for k, f in enumerate(seen):
        if i + k >= len(mine) or mine[i + k] != f:
            got = f.hex()
            want = mine[i + k].hex() if i + k < len(mine) else "nothing"
            return f"captured frame {k} is {got}, recorded frame {i + k} is {want}"
    return "no difference"


if __name__ == "__main__":
    main()
