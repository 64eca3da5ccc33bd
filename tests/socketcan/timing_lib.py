"""Shared by supervision_check.py and reaction_check.py: the candump log's frames and the
checks' tally."""
import capture


def candump_frames(path):
    """(kernel timestamp s, ID, payload) of each frame of a `candump -L` log, in order, and
    how many frames candump lost of its own (`-d`)."""
    cap = capture.read(path)
    frames = []
    for t, _, text in cap.lines:
        ident, data = text.split("#", 1)
        frames.append((t, int(ident, 16), bytes.fromhex(data.lstrip("#")[1:] if data.startswith("#") else data)))
    return frames, cap.dropped


class Checks:
    """Prints each check as ok or FAIL; `done` exits non-zero naming how many failed."""

    def __init__(self, name):
        self.name, self.failures, self.skipped = name, [], []
        # Frames candump lost of its own: checks against its capture cannot be made.
        self.capture_lost = 0

    def __call__(self, ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            self.failures.append(what)

    def skip(self, what, why):
        print(f"skip {what}: {why}")
        self.skipped.append(what)

    def by_capture(self, ok, what):
        """A check against candump's capture: skipped, with the reason, where candump lost
        frames of its own (neither the rig's fault nor its clearance)."""
        if self.capture_lost:
            self.skip(what, f"candump lost {self.capture_lost} frame(s) of its own (its socket "
                            f"buffer overflowed; -d counted them)")
        else:
            self(ok, what)

    def done(self):
        if self.failures:
            raise SystemExit(f"{self.name}: {len(self.failures)} failed")
        print(f"{self.name}: all passed ({len(self.skipped)} skipped)")
