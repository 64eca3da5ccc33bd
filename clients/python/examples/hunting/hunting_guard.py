"""A hunting protection firmware: the device under test of rigsim.testing's worked example.

It watches the laser's lateral displacement y of the wheelset, keeps the RMS of y over a
sliding window (0.5 s), and when that exceeds a threshold (1 mm) it commands the roller down
(speed setpoint 0), as the instability detection of a running gear does on a real vehicle
(hunting is a limit cycle of a few millimetres; a kick or the track's noise stays below it).
Readings the laser marks out of range (a dropout, beyond its range) are skipped: they neither
fill nor empty the window.

Run against a daemon (wall clock or lockstep) over iceoryx2:

    rig-sim run --no-can --speed 3.4 --kick-y 0.0005 --instance guard &
    python3 hunting_guard.py --instance guard

Its test suite, test_hunting_guard.py, runs it against held lockstep rigs (docs/testing.md).
"""

import argparse
import math
import os
from collections import deque

#: The window and the threshold; HUNTING_GUARD_THRESHOLD_M overrides the threshold (the
#: example's broken build: a threshold hunting never reaches).
WINDOW_S = 0.5
THRESHOLD_M = float(os.environ.get("HUNTING_GUARD_THRESHOLD_M", "1.0e-3"))


class HuntingGuard:
    """The detector: :meth:`feed` one reading at a time; ``tripped_at`` is the time of the
    trip (None until then)."""

    def __init__(self, rate_hz, window_s=WINDOW_S, threshold_m=THRESHOLD_M):
        if not (rate_hz > 0 and window_s > 0 and threshold_m > 0):
            raise ValueError("rate_hz, window_s and threshold_m must be positive")
        self.threshold_m = threshold_m
        self._n = max(1, round(window_s * rate_hz))
        self._squares = deque()
        self._sum = 0.0
        self.tripped_at = None

    @property
    def rms_m(self):
        return math.sqrt(max(self._sum, 0.0) / len(self._squares)) if self._squares else 0.0

    def feed(self, t_s, y_m, valid=True):
        """One reading; returns True at the reading that trips the guard."""
        if self.tripped_at is not None or not valid or not math.isfinite(y_m):
            return False
        self._squares.append(y_m * y_m)
        self._sum += y_m * y_m
        if len(self._squares) > self._n:
            self._sum -= self._squares.popleft()
        if len(self._squares) == self._n and self.rms_m > self.threshold_m:
            self.tripped_at = t_s
            return True
        return False


def protect(samples, guard, command_stop):
    """Feeds a batch of samples (a numpy array of rigsim.SAMPLE_DTYPE) to the guard and calls
    ``command_stop()`` at the trip; returns the sample that tripped it, or None."""
    from rigsim.payloads import LASER_OUT_OF_RANGE
    for s in samples:
        valid = not (int(s["flags"]) & LASER_OUT_OF_RANGE)
        if guard.feed(float(s["sim_time_s"]), float(s["laser_y_m"]), valid):
            command_stop()
            return s
    return None


def main():
    import rigsim
    from rigsim import payloads as p
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instance", default="default")
    parser.add_argument("--rate", type=float, default=1000.0, help="the daemon's loop rate, Hz")
    parser.add_argument("--timeout", type=float, default=5.0,
                        help="seconds without a sample before giving up")
    args = parser.parse_args()
    guard = HuntingGuard(args.rate)
    with rigsim.Rig(args.instance, timeout=args.timeout) as rig:
        def stop():
            rig.command(p.SET_SPEED, 0.0)
        while guard.tripped_at is None:
            batch = rig.batch()
            if len(batch) == 0:
                if rig.latest(timeout=args.timeout) is None:
                    raise SystemExit("hunting_guard: the daemon stopped publishing")
                continue
            protect(batch, guard, stop)
        print(f"hunting_guard: tripped at t = {guard.tripped_at:.3f} s "
              f"(RMS {guard.rms_m * 1e3:.2f} mm): roller commanded to 0 m/s")


if __name__ == "__main__":
    main()
