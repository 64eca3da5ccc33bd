"""candump's captures of the bus (`candump -d -L`, tests/socketcan/lib.sh's dump_start), as the
SocketCAN suite's checks read them.

A capture can lose frames of its own: candump's socket buffer (`-r`) overflows when a loaded
machine keeps candump from reading. With `-d` candump says so, in a line of its log
(`DROPCOUNT: dropped N CAN frames on 'vcan0' socket (total drops M)`, written before the
first frame read after the loss). So a frame missing from a capture that counted that many
drops is the capture's, not the rig's, and a check comparing the bus with the rig's own
record tells the two apart (`against`) instead of failing the rig for candump's loss.
"""
import re

SENTINEL = "7FE#"  # lib.sh's readiness frames, not the daemon's
DROPCOUNT = re.compile(r"^DROPCOUNT: dropped (\d+) CAN frames? on '[^']*' socket \(total drops (\d+)\)")


class Capture:
    """The frames of one capture, in order, and the frames candump itself lost."""

    def __init__(self, lines, dropped):
        self.lines = lines  # (kernel timestamp s, interface, ID#DATA text)
        self.dropped = dropped

    @property
    def texts(self):
        return [f for _, _, f in self.lines]


def read(path):
    """A `candump -L` capture without the sentinels; `dropped` is candump's own count."""
    lines, dropped = [], 0
    for line in open(path):
        m = DROPCOUNT.match(line)
        if m:
            dropped += int(m.group(1))
            continue
        parts = line.split()
        if len(parts) < 3 or not parts[0].startswith("(") or "#" not in parts[2]:
            continue
        if parts[2].startswith(SENTINEL):
            continue
        lines.append((float(parts[0].strip("()")), parts[1], parts[2]))
    return Capture(lines, dropped)


def is_subsequence(seen, recorded):
    """Whether `seen` is `recorded` with some frames left out, the rest in order."""
    it = iter(recorded)
    return all(any(f == r for r in it) for f in seen)


def first_difference(seen, recorded):
    i = next((i for i, (a, b) in enumerate(zip(seen, recorded)) if a != b), None)
    if i is None:
        return "none" if len(seen) == len(recorded) else f"at {min(len(seen), len(recorded))} (one ends)"
    return f"at {i}: bus {seen[max(0, i - 2):i + 3]}, recorded {recorded[max(0, i - 2):i + 3]}"


def against(capture, recorded):
    """Judges a capture against the frames the rig recorded as sent: ("ok", text) when it saw
    them all in order; ("capture", text) when it misses exactly the frames candump counted as
    lost and has the rest in order (nothing the rig can be blamed for, nor cleared of);
    ("fail", text) otherwise."""
    seen = capture.texts
    if seen == recorded:
        return "ok", f"{len(seen)} frames, in order"
    missing = len(recorded) - len(seen)
    if capture.dropped and missing == capture.dropped and is_subsequence(seen, recorded):
        return "capture", (f"candump lost {capture.dropped} frame(s) of its own (its socket buffer "
                           f"overflowed; -d counted them): the other {len(seen)} are the "
                           f"recording's, in order")
    return "fail", (f"{len(seen)} frames against {len(recorded)} recorded, candump counted "
                    f"{capture.dropped} lost; first difference {first_difference(seen, recorded)}")
