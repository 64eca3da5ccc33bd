"""The Python test suites' helpers: the daemon's binaries, a daemon in lockstep at real-time
pace (its own --instance and a --duration, ready on its readiness line), and a pytest
fixture that stops every daemon a test started. Imported by the suites' conftest.py."""

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
READY = "rig-sim: publishing on iceoryx2 service"


def binary(name):
    d = os.environ.get("RIG_SIM_BIN")
    path = Path(d) / name if d else REPO / "target" / "release" / name
    if not path.exists():
        pytest.fail(f"{path} does not exist: build with `cargo build --release` first")
    return str(path)


class Daemon:
    """`rig-sim run` with its own instance and a duration; ready once it says it publishes."""

    def __init__(self, instance, duration_s, *extra, rate_hz=None):
        args = [
            binary("rig-sim"),
            "run",
            "--instance",
            instance,
            "--duration",
            str(duration_s),
            "--clock",
            "virtual",
            "--time-scale",
            "1",
            "--no-can",
            *extra,
        ]
        if rate_hz is not None:
            args += ["--rate", str(rate_hz)]
        self.instance = instance
        self.proc = subprocess.Popen(args, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.log = []
        deadline = time.monotonic() + 60
        for line in self.proc.stderr:
            self.log.append(line)
            if line.startswith(READY):
                break
            if time.monotonic() > deadline:
                break
        if not any(line.startswith(READY) for line in self.log):
            self.proc.kill()
            pytest.fail("the daemon did not get ready:\n" + "".join(self.log))

    def finish(self, timeout=120):
        """Stops it (SIGINT: its report is written on that exit too) and checks its exit."""
        self.proc.send_signal(signal.SIGINT)
        out, err = self.proc.communicate(timeout=timeout)
        self.log.append(err)
        assert self.proc.returncode == 0, "".join(self.log)
        return out, "".join(self.log)

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


@pytest.fixture
def daemon(request):
    started = []

    def start(duration_s, *extra, rate_hz=None):
        name = f"py-{request.node.name[:24]}-{os.getpid()}".replace("_", "-")
        d = Daemon(name, duration_s, *extra, rate_hz=rate_hz)
        started.append(d)
        return d

    yield start
    for d in started:
        d.kill()
