"""Shared by supervision_check.py and reaction_check.py: the candump log's frames and the
checks' tally."""


def candump_frames(path):
    """(kernel timestamp s, ID, payload) of each frame of a `candump -L` log, in order."""
    frames = []
    for line in open(path):
        parts = line.split()
        if len(parts) >= 3 and "#" in parts[2]:
            ident, data = parts[2].split("#", 1)
            frames.append((float(parts[0].strip("()")), int(ident, 16), bytes.fromhex(data)))
    return frames


class Checks:
    """Prints each check as ok or FAIL; `done` exits non-zero naming how many failed."""

    def __init__(self, name):
        self.name, self.failures = name, []

    def __call__(self, ok, what):
        print(("ok   " if ok else "FAIL ") + what)
        if not ok:
            self.failures.append(what)

    def done(self):
        if self.failures:
            raise SystemExit(f"{self.name}: {len(self.failures)} failed")
        print(f"{self.name}: all passed")
