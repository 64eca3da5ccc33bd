"""rigsim.testing: a pytest plugin that gives each test its own held lockstep rig.

Installed with the kit (entry point ``pytest11``), it adds:

- the ``rig`` fixture: a ``rig-sim run --clock virtual --time-scale 0 --hold`` daemon of the
  test's own (a unique ``--instance``, a ``--duration``, a recording and a JSON report in the
  test's temporary directory), held at t = 0 until the test steps it; the daemon is stopped
  when the test ends;
- the ``rig_can`` fixture: the same rig on a SocketCAN interface, with a python-can bus
  beside it for a device under test that speaks CAN (skipped where the interface is absent);
- the marker ``@pytest.mark.rig(config=None, speed=0.0, gimbal=None, scenario=None,
  kick_y=0.0, duration=3600.0, rate=None, args=(), can="vcan0")`` choosing the rig's setup;
- ``--rig-sim PATH`` (the daemon binary; default ``rig-sim`` on PATH) and ``--rig-budget
  LIST`` (``rig-sim run --budget``: a test whose run breaks a budget fails);
- on a failed test, sections with the daemon's report, its last samples and the recording's
  path.

The handle the fixture gives (:class:`HeldRig`) steps the rig (``step``, ``advance``,
``until``), reads what the steps published (``samples``, ``latest``) and acts on the rig
through the control service, so an action takes effect before the next tick
(``set_speed``, ``lock``, ``release``, ``kick``, ``fault``, ``ctl``). docs/testing.md
describes it with an example.
"""

import collections
import itertools
import json
import math
import os
import shutil
import signal
import subprocess
import threading
import time
import uuid

import numpy as np
import pytest

from .errors import RigSimError
from .ipc import Rig, number, sample_dict, whole
from .payloads import SAMPLE_DTYPE, StateSample

#: How long a daemon may take from its start to being held at t = 0.
START_TIMEOUT_S = 20.0
#: How long a stopped daemon may take to write its report and exit.
STOP_TIMEOUT_S = 20.0
#: Samples kept for :attr:`HeldRig.samples` and the failure report.
KEPT_SAMPLES = 100_000
#: The line the daemon prints once it is held at t = 0, its ports and control service up.
HELD_LINE = "rig-sim: held at t = 0"

_counter = itertools.count()


def pytest_addoption(parser):
    group = parser.getgroup("rigsim", "rig-sim held lockstep rigs (rigsim.testing)")
    group.addoption("--rig-sim", metavar="PATH", default=None,
                    help="the rig-sim binary (default: rig-sim on PATH)")
    group.addoption("--rig-budget", metavar="LIST", default=None,
                    help="rig-sim run --budget for every rig: a test whose run breaks one fails")


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "rig(config=None, speed=0.0, gimbal=None, scenario=None, kick_y=0.0, duration=3600.0, "
        "rate=None, args=(), can='vcan0'): the setup of the test's rig-sim daemon (rigsim.testing)",
    )


def binary(config):
    """The rig-sim binary of this pytest run: ``--rig-sim PATH``, else rig-sim on PATH."""
    path = config.getoption("--rig-sim") or shutil.which("rig-sim")
    if not path:
        raise pytest.UsageError("rigsim.testing: no rig-sim on PATH; give --rig-sim PATH")
    if not os.access(path, os.X_OK):
        raise pytest.UsageError(f"rigsim.testing: --rig-sim {path}: not an executable file")
    return path


def _instance():
    # Unique across processes (pytest-xdist workers) and tests: the pid, a count, a random tail.
    return f"pt{os.getpid()}-{next(_counter)}-{uuid.uuid4().hex[:8]}"


class HeldRig:
    """A test's own rig-sim daemon in held lockstep (the ``rig`` fixture's value).

    Attributes: ``instance``, ``dir`` (its temporary directory), ``recording`` (the
    ``--record`` directory), ``report_path``, ``kit`` (the :class:`rigsim.Rig` of its
    services), ``tick`` and ``sim_time_s`` (where its clock stands), ``rate_hz``.
    """

    def __init__(self, binary, directory, options, budget=None, can=None):
        self.instance = _instance()
        self.dir = directory
        self.recording = directory / "recording"
        self.report_path = directory / "report.json"
        self.can = can
        self.tick, self.sim_time_s = 0, 0.0
        self.report = None
        self.exit_code = None
        # Arrays of samples, one per step, the oldest dropped beyond KEPT_SAMPLES.
        self._history = collections.deque()
        self._kept = 0
        self._stderr = []
        args = [binary, "run", "--clock", "virtual", "--time-scale", "0", "--hold",
                "--instance", self.instance,
                "--duration", repr(number("duration", options.get("duration", 3600.0), 0)),
                "--record", str(self.recording), "--report-json", str(self.report_path)]
        args += ["--can", can] if can else ["--no-can"]
        if options.get("config"):
            args += ["--config", str(options["config"])]
        if options.get("scenario"):
            args += ["--scenario", str(options["scenario"])]
        if options.get("speed"):
            args += ["--speed", repr(number("speed", options["speed"], 0))]
        if options.get("kick_y"):
            args += ["--kick-y", repr(number("kick_y", options["kick_y"]))]
        if options.get("gimbal"):
            if options["gimbal"] not in ("locked", "free"):
                raise RigSimError(f"gimbal = {options['gimbal']!r}: 'locked' or 'free'")
            args += ["--gimbal", options["gimbal"]]
        if options.get("rate"):
            args += ["--rate", repr(number("rate", options["rate"], 0))]
        if budget:
            args += ["--budget", budget]
        args += [str(a) for a in options.get("args", ())]
        self.command_line = args
        self._process = subprocess.Popen(args, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                         text=True)
        self._seen_held = False
        self._event = threading.Event()
        self._reader = threading.Thread(target=self._read_stderr, daemon=True)
        self._reader.start()
        try:
            self._event.wait(START_TIMEOUT_S)
            if not self._seen_held:
                self.stop()
                raise RigSimError(
                    f"rig-sim did not come up held within {START_TIMEOUT_S} s "
                    f"(exit {self.exit_code}): {' '.join(args)}\n{self.stderr}"
                )
            self.kit = Rig(self.instance, timeout=5.0)
            self.rate_hz = 1.0 / self._step_s()
        except BaseException:
            # Never leave a held daemon behind: it would wait for a step forever.
            self.stop()
            raise

    def _read_stderr(self):
        for line in self._process.stderr:
            self._stderr.append(line)
            if line.startswith(HELD_LINE):
                self._seen_held = True
                self._event.set()
        # The end of its stderr: the daemon has exited.
        self._event.set()

    def _step_s(self):
        for line in self._stderr:
            if line.startswith("rig-sim: ") and " Hz, step in " in line:
                return 1.0 / float(line.split()[1])
        raise RigSimError(f"rig-sim's start-up lines do not name its rate:\n{self.stderr}")

    @property
    def stderr(self):
        """What the daemon printed so far (its report, once it has stopped)."""
        return "".join(self._stderr)

    # -- the clock -----------------------------------------------------------------------

    def _take(self):
        """Reads every sample the last step published; returns them (one numpy array) and
        keeps them in the history."""
        batches = []
        while True:
            batch = self.kit.batch()
            if len(batch) == 0:
                break
            batches.append(batch)
        got = np.concatenate(batches) if batches else np.empty(0, dtype=SAMPLE_DTYPE)
        if len(got):
            self._history.append(got)
            self._kept += len(got)
            while self._kept - len(self._history[0]) >= KEPT_SAMPLES:
                self._kept -= len(self._history.popleft())
        return got

    def step(self, ticks=1):
        """Runs ``ticks`` ticks and holds; returns the samples they published (a numpy array
        of :data:`rigsim.SAMPLE_DTYPE`). A long step runs as steps of at most the
        subscriber's buffer, so that no sample is lost; a lost one raises RigSimError."""
        left = whole("ticks", ticks, 1)
        parts = []
        while left > 0:
            n = min(left, self.kit.buffer)
            gaps = self.kit.gaps
            self.tick, self.sim_time_s = self.kit.step(n)
            parts.append(self._take())
            if self.kit.gaps != gaps:
                raise RigSimError(f"rig {self.instance}: {self.kit.gaps - gaps} samples lost "
                                  f"in a step of {n} ticks (subscriber buffer {self.kit.buffer})")
            left -= n
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def advance(self, seconds):
        """Runs ``seconds`` of simulated time (to the nearest tick) and holds; returns their
        samples."""
        n = math.floor(number("seconds", seconds, 0) * self.rate_hz + 0.5)
        if n < 1:
            raise RigSimError(f"advance({seconds}): less than one tick at {self.rate_hz} Hz")
        return self.step(n)

    def until(self, predicate, within, chunk_s=0.01):
        """Steps ``chunk_s`` at a time until a sample (a dict, as :func:`rigsim.ipc.sample_dict`
        gives) satisfies ``predicate``, and returns that sample; the rig is then held at the
        end of its chunk. Fails the test when no sample does within ``within`` simulated
        seconds, naming the last state."""
        within = number("within", within, 0)
        chunk = max(round(number("chunk_s", chunk_s, 0) * self.rate_hz), 1)
        end = self.sim_time_s + within
        last = None
        while self.sim_time_s < end - 0.5 / self.rate_hz:
            left = max(round((end - self.sim_time_s) * self.rate_hz), 1)
            for s in self.step(min(chunk, left)):
                last = _as_dict(s)
                if predicate(last):
                    return last
        state = "no sample at all" if last is None else _describe(last)
        pytest.fail(f"rig: no sample satisfied the condition within {within} s "
                    f"(t = {self.sim_time_s:.3f} s); the last: {state}", pytrace=False)

    def run(self):
        """Lets the rig run free (until its duration or the test's end)."""
        self.tick, self.sim_time_s = self.kit.run()

    def pause(self):
        self.tick, self.sim_time_s = self.kit.pause()

    # -- CAN (the rig_can fixture) --------------------------------------------------------

    def can_received(self):
        """Frames the daemon's CAN thread has received so far (each queued for the next
        tick)."""
        return self.kit.counters()["received-can"]

    def wait_can_received(self, count, timeout=5.0):
        """Waits until the daemon has received ``count`` frames in all, so that a frame a
        CAN device under test sent while the rig is held acts at the next tick; raises
        RigSimError after ``timeout`` wall seconds."""
        deadline = time.monotonic() + number("timeout", timeout, 0)
        while True:
            got = self.can_received()
            if got >= count:
                return got
            if time.monotonic() > deadline:
                raise RigSimError(f"the rig received {got} CAN frames, not {count}, within {timeout} s")
            time.sleep(0.0002)

    # -- samples -------------------------------------------------------------------------

    @property
    def samples(self):
        """The samples kept so far (at least the last :data:`KEPT_SAMPLES`), a numpy array
        of :data:`rigsim.SAMPLE_DTYPE`."""
        if not self._history:
            return np.empty(0, dtype=SAMPLE_DTYPE)
        return np.concatenate(list(self._history))

    def latest(self):
        """The newest sample as a dict, or None before the first step."""
        return _as_dict(self._history[-1][-1]) if self._history else None

    # -- acting on the rig (before the next tick) ----------------------------------------

    def ctl(self, words):
        """The control service's words (``rig-sim ctl``); raises RigSimError when refused."""
        answer = self.kit.ctl(words)
        if not answer.ok:
            raise RigSimError(f"{words}: {answer.text}")
        return answer.text

    def set_speed(self, speed_m_s):
        return self.ctl(f"set speed {number('speed_m_s', speed_m_s, 0)!r}")

    def ramp(self, to_m_s, rate_m_s2):
        return self.ctl(f"set ramp {number('to_m_s', to_m_s, 0)!r} "
                        f"{number('rate_m_s2', rate_m_s2, 0)!r}")

    def lock(self):
        return self.ctl("set gimbal locked")

    def release(self):
        return self.ctl("set gimbal free")

    def kick(self, y_m, psi_rad=0.0):
        return self.ctl(f"kick {number('y_m', y_m)!r} {number('psi_rad', psi_rad)!r}")

    def fault(self, words):
        """``fault TARGET KIND [PARAMETER] [for S]`` without the first word."""
        return self.ctl(f"fault {words}")

    def clear(self, target=""):
        return self.ctl(f"clear {target}".strip())

    # -- the end -------------------------------------------------------------------------

    def stop(self):
        """Stops the daemon (SIGTERM), waits for its report; idempotent. Returns its exit
        code (4: a budget broken)."""
        if self.exit_code is not None:
            return self.exit_code
        kit = getattr(self, "kit", None)
        if kit is not None:
            try:
                # Held first, so that what is waiting is all there is to read.
                kit.pause()
                self._take()
            except RigSimError:
                pass
            kit.close()
        if self._process.poll() is None:
            self._process.send_signal(signal.SIGTERM)
        try:
            self.exit_code = self._process.wait(STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self.exit_code = self._process.wait()
        self._reader.join(5.0)
        try:
            self.report = json.loads(self.report_path.read_text())
        except (OSError, ValueError):
            self.report = None
        return self.exit_code

    def failure_sections(self, last=20):
        """(title, text) pairs for a failed test's report."""
        sections = [("rig-sim daemon", f"instance {self.instance}, exit {self.exit_code}\n"
                                       f"command: {' '.join(self.command_line)}\n"
                                       f"recording: {self.recording}\n"
                                       f"report: {self.report_path}"),
                    ("rig-sim report", self.stderr)]
        tail = self.samples[-last:]
        if len(tail):
            lines = [_describe(_as_dict(s)) for s in tail]
            sections.append((f"rig-sim last {len(tail)} samples", "\n".join(lines)))
        return sections


def _as_dict(row):
    """A row of a batch as the dict :func:`rigsim.ipc.sample_dict` makes of a sample."""
    return sample_dict(StateSample.from_buffer_copy(np.array(row, dtype=SAMPLE_DTYPE).tobytes()))


def _describe(d):
    return (f"t = {d['sim_time_s']:.3f} s, seq {d['sequence']}, laser y {d['laser_y_m']:.6e} m, "
            f"roller {d['roller_speed_m_s']:.4f} m/s (setpoint {d['roller_setpoint_m_s']:.4f}), "
            f"state {['%.4e' % x for x in d['state']]}, flags {d['flags']:#x}")


#: The rig marker's arguments.
OPTIONS = ("config", "speed", "gimbal", "scenario", "kick_y", "duration", "rate", "args", "can")


def _options(request):
    marker = request.node.get_closest_marker("rig")
    if marker is not None and marker.args:
        raise pytest.UsageError(f"@pytest.mark.rig takes keywords only ({', '.join(OPTIONS)})")
    options = dict(marker.kwargs) if marker else {}
    # Fixture parameters (indirect parametrisation) override the marker's.
    param = getattr(request, "param", None)
    if isinstance(param, dict):
        options.update(param)
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise pytest.UsageError(f"@pytest.mark.rig: unknown {', '.join(unknown)} "
                                f"(known: {', '.join(OPTIONS)})")
    return options


def _start(request, tmp_path, can):
    config = request.config
    rig = HeldRig(binary(config), tmp_path, _options(request),
                  budget=config.getoption("--rig-budget"), can=can)
    request.node._rigsim_rig = rig
    return rig


@pytest.fixture
def rig(request, tmp_path):
    """A rig-sim daemon of this test's own, held at t = 0 (see :class:`HeldRig`)."""
    held = _start(request, tmp_path, None)
    yield held
    held.stop()


@pytest.fixture
def rig_can(request, tmp_path):
    """``(rig, bus)``: a held rig on a SocketCAN interface (the marker's ``can``, default
    vcan0) and a python-can bus on it; skipped where the interface does not exist."""
    iface = _options(request).get("can", "vcan0")
    if not os.path.exists(f"/sys/class/net/{iface}"):
        pytest.skip(f"no CAN interface {iface} here (the SocketCAN suite runs these tests in "
                    "rt/vcan-vm): `ip link add dev vcan0 type vcan && ip link set up vcan0`")
    can = pytest.importorskip("can", reason="python-can is needed for rig_can")
    held = _start(request, tmp_path, iface)
    try:
        bus = can.Bus(interface="socketcan", channel=iface, fd=True)
    except BaseException:
        held.stop()
        raise
    try:
        yield held, bus
    finally:
        held.stop()
        bus.shutdown()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    if call.when != "call":
        return
    rig = getattr(item, "_rigsim_rig", None)
    if rig is None:
        return
    report = outcome.get_result()
    # The test is over: stop its daemon now, so the report can carry what it said.
    code = rig.stop()
    if report.passed and code == 4:
        report.outcome = "failed"
        report.longrepr = (f"rig-sim: a budget of --rig-budget {item.config.getoption('--rig-budget')} "
                           f"failed (exit 4):\n{rig.stderr}")
    if report.failed:
        for title, text in rig.failure_sections():
            report.sections.append((title, text))
