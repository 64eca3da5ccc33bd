"""The daemon's iceoryx2 services, from Python: samples, statistics, commands, control."""

import ctypes
import math
import numbers
import operator
import os
import re
import time
from dataclasses import dataclass

import iceoryx2 as iox2
import numpy as np

from . import payloads as p
from .errors import RigSimError

#: iceoryx2 takes back what a publisher sent when it goes away; the command publisher stays
#: this long after its last command (as the daemon's own tools do).
PUBLISHER_LINGER_S = 0.2


#: What `rig-sim run --instance` accepts.
INSTANCE_NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")


def check_instance(instance):
    """The instance name as the daemon accepts it, else RigSimError naming the rule."""
    if not isinstance(instance, str) or not INSTANCE_NAME.fullmatch(instance):
        raise RigSimError(
            f"invalid instance name {instance!r}: 1 to 64 letters, digits, '-' or '_' "
            "(as `rig-sim run --instance` takes it)"
        )
    return instance


def whole(name, value, minimum):
    """A whole number (an int, a numpy integer; not a bool) of at least ``minimum``."""
    try:
        if isinstance(value, (bool, np.bool_)):
            raise TypeError
        n = operator.index(value)
    except TypeError:
        raise RigSimError(f"{name} = {value!r}: a whole number is needed") from None
    if n < minimum:
        raise RigSimError(f"{name} = {value!r}: must be at least {minimum}")
    return n


def number(name, value, minimum=None):
    """A finite number (an int, a float, a numpy scalar; a bool is not one), else
    RigSimError naming the argument."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise RigSimError(f"{name} = {value!r}: a number is needed")
    x = float(value)
    if not math.isfinite(x):
        raise RigSimError(f"{name} = {value!r}: must be finite")
    if minimum is not None and x < minimum:
        raise RigSimError(f"{name} = {value!r}: must be at least {minimum}")
    return x


def service_name(instance, what):
    return f"rig-sim/{instance}/{what}"


def _node():
    iox2.set_log_level(iox2.LogLevel.Error)
    # rig-probe-*: the daemon removes what such a node leaves behind when it dies.
    name = iox2.NodeName.new(f"rig-probe-py-{os.getpid()}-{time.monotonic_ns() % 1000000}")
    return (
        iox2.NodeBuilder.new()
        .name(name)
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )


def _explain(instance, what, payload, error):
    full = service_name(instance, what)
    text = repr(error)
    if "DoesNotExist" in text and what == "rx":
        return (
            f"no device timing from instance `{instance}` (no iceoryx2 service {full}): no "
            f"daemon runs, or it runs without CAN, or its mapping supervises no received "
            f"message and declares no reaction"
        )
    if "DoesNotExist" in text:
        return f"no rig-sim daemon with instance `{instance}` is running (no iceoryx2 service {full})"
    if "IncompatibleTypes" in text or "IncompatibleMessagingPattern" in text:
        return (
            f"iceoryx2 service {full} carries another payload than {payload.type_name()} "
            f"({ctypes.sizeof(payload)} bytes, layout version {p.LAYOUT_VERSION}): the daemon "
            f"and this client disagree on the layout (compare `rig-sim ipc layout`)"
        )
    return f"iceoryx2 service {full}: {text}"


def open_publish_subscribe(node, instance, what, payload):
    """Opens one of the daemon's publish-subscribe services (it must be running)."""
    builder = node.service_builder(iox2.ServiceName.new(service_name(instance, what)))
    try:
        return builder.publish_subscribe(payload).open()
    except Exception as e:  # the binding raises its own error classes
        raise RigSimError(_explain(instance, what, payload, e)) from None


def open_request_response(node, instance, what, request, response):
    builder = node.service_builder(iox2.ServiceName.new(service_name(instance, what)))
    try:
        return builder.request_response(request, response).open()
    except Exception as e:
        raise RigSimError(_explain(instance, what, request, e)) from None


@dataclass(frozen=True)
class Answer:
    """The daemon's answer to a control request."""

    status: int
    text: str

    @property
    def ok(self):
        return self.status == p.DONE

    def __str__(self):
        return self.text


def _text(buf, n):
    return bytes(buf[: min(n, len(buf))]).decode("utf-8", "replace")


def sample_dict(s):
    """A StateSample as a dict of plain Python values (every field, the state by name)."""
    d = {name: getattr(s, name) for name, _ in p.StateSample._fields_ if not name.startswith("_")}
    d["state"] = list(s.state)
    for name, value in zip(p.STATE_NAMES, s.state):
        d[name] = value
    d["gimbal_locked"] = bool(s.flags & p.GIMBAL_LOCKED)
    d["rotor_driven"] = bool(s.flags & p.ROTOR_DRIVEN)
    d["laser_out_of_range"] = bool(s.flags & p.LASER_OUT_OF_RANGE)
    d["overrun"] = bool(s.flags & p.OVERRUN)
    d["encoder_index"] = bool(s.flags & p.ENCODER_INDEX)
    d["plant_fault"] = bool(s.flags & p.PLANT_FAULT)
    d["flange_climb_risk"] = bool(s.flags & p.FLANGE_CLIMB_RISK)
    return d


def _histogram(h):
    us = lambda ns: ns / 1000.0  # noqa: E731
    return {
        "count": h.count,
        "p50_us": us(h.p50_ns),
        "p90_us": us(h.p90_ns),
        "p99_us": us(h.p99_ns),
        "p999_us": us(h.p999_ns),
        "max_us": us(h.max_ns),
    }


def stats_dict(m):
    """A StatsMessage as a dict (histograms in µs, as in the daemon's report)."""
    d = {
        name: getattr(m, name)
        for name in (
            "sequence",
            "wall_time_ns",
            "ticks",
            "sim_time_s",
            "rate_hz",
            "interval_ticks",
            "overruns",
            "catch_up_steps",
            "skipped_periods",
            "commands_applied",
            "commands_rejected_ipc",
            "samples_published",
            "samples_publish_errors",
            "speed_m_s",
            "setpoint_m_s",
            "rotor_rad_s",
            "cpu",
        )
    }
    d["since_start"] = {n: _histogram(h) for n, h in zip(p.HISTOGRAMS, m.since_start)}
    d["last_interval"] = {n: _histogram(h) for n, h in zip(p.HISTOGRAMS, m.last_interval)}
    d["commands_rejected_can"] = dict(zip(p.CAN_REJECT_REASONS, m.commands_rejected_can))
    d["can"] = {name: getattr(m.can, name) for name, _ in p.CanCounters._fields_}
    d["flags"] = {name: bool(m.flags & bit) for name, bit in p.STATS_FLAGS.items()}
    d["faults"] = [
        {"id": f.id, "label": _text(f.label, f.label_len), "remaining_s": f.remaining_s}
        for f in list(m.faults)[: m.faults_active]
    ]
    d["wakeup_buckets"] = list(m.wakeup_buckets)
    d["budgets"] = [
        {
            "histogram": p.HISTOGRAMS[b.histogram],
            "quantile": None if b.quantile < 0 else b.quantile,
            "limit_us": b.limit_ns / 1000.0,
        }
        for b in list(m.budgets)[: m.budgets_active]
    ]
    return d


def rx_stats_dict(m):
    """An RxStatsMessage as a dict, keyed like the report's ``can.supervision`` and
    ``can.reactions`` entries and the monitor's ``/api/rx`` (histograms in µs)."""
    ms = lambda ns: ns * 1e-6  # noqa: E731

    def message(r):
        e2e = None
        if r.flags & p.RX_FLAGS["e2e"]:
            e2e = dict(zip(("ok", "repeated", "wrong_sequence", "error"), r.e2e))
        return {
            "message": _text(r.name, r.name_len),
            "cycle_ms": ms(r.cycle_ns) if r.cycle_ns else None,
            "tolerance_ms": ms(r.tolerance_ns),
            "timeout_ms": ms(r.timeout_ns),
            "timed_out": bool(r.flags & p.RX_FLAGS["timed_out"]),
            "misses": r.misses,
            "timeouts": r.timeouts,
            "e2e": e2e,
            "period": _histogram(r.since_start),
            "period_last_interval": _histogram(r.last_interval),
        }

    def reaction(r):
        return {
            "name": _text(r.name, r.name_len),
            "within_ms": ms(r.within_ns),
            "waiting": bool(r.flags & p.RX_FLAGS["waiting"]),
            "triggers": r.triggers,
            "answered": r.answered,
            "unanswered": r.unanswered,
            "latency": _histogram(r.since_start),
            "latency_last_interval": _histogram(r.last_interval),
        }

    return {
        "sequence": m.sequence,
        "ticks": m.ticks,
        "sim_time_s": m.sim_time_s,
        "values_dropped": m.values_dropped,
        "messages": [message(r) for r in list(m.messages)[: m.messages_active]],
        "reactions": [reaction(r) for r in list(m.reactions)[: m.reactions_active]],
    }


def _fields(text):
    """The ``name=value`` words of a control answer (``counters``, a clock request's)."""
    return dict(w.split("=", 1) for w in text.split() if "=" in w)


def _newest(take, timeout, poll_s):
    """Everything ``take()`` has waiting, the newest kept; waits up to ``timeout`` s for one."""
    deadline = time.monotonic() + timeout
    newest = None
    while True:
        got = take()
        if got is not None:
            newest = got
        elif newest is not None or time.monotonic() > deadline:
            return newest
        else:
            time.sleep(poll_s)


class Rig:
    """A running daemon's iceoryx2 services.

    ``Rig("default")`` subscribes to ``rig-sim/default/state`` at once (samples published
    before that are not seen); the other services open when first used. Every sample taken
    updates :attr:`received` and :attr:`gaps` (sequence numbers skipped: samples lost because
    this reader fell more than the buffer behind), as ``rig-probe ipc`` counts them. With
    ``timeout`` it waits that many seconds for the daemon to start (default: fails at once).
    """

    def __init__(self, instance="default", buffer=None, timeout=0.0):
        self.instance = check_instance(instance)
        if buffer is not None:
            buffer = whole("buffer", buffer, 1)
        timeout = number("timeout", timeout, 0)
        self._closed = False
        self._node = _node()
        # Up to ``timeout`` s for the daemon to come up (as rig-probe and the monitor wait).
        deadline = time.monotonic() + timeout
        while True:
            try:
                state = open_publish_subscribe(self._node, instance, "state", p.StateSample)
                break
            except RigSimError as e:
                if "no rig-sim daemon" not in str(e) or time.monotonic() >= deadline:
                    raise
                time.sleep(0.01)
        limit = state.static_config.subscriber_max_buffer_size
        self.buffer = limit if buffer is None else min(int(buffer), limit)
        self._state = state.subscriber_builder().buffer_size(self.buffer).create()
        self._stats = None
        self._rx_stats = None
        self._commands = None
        self._client = None
        self._last_command_ns = 0
        self.received = 0
        self.gaps = 0
        self.last_sequence = None
        self._raw = bytearray()

    def _open(self):
        if self._closed:
            raise RigSimError(f"this Rig ({self.instance}) is closed: open a new one")

    # -- samples -------------------------------------------------------------------------

    def _count(self, seq):
        if self.last_sequence is not None and seq > self.last_sequence + 1:
            self.gaps += seq - self.last_sequence - 1
        self.last_sequence = seq
        self.received += 1

    def poll(self):
        """The next sample (a :class:`payloads.StateSample` copy), or None if none is waiting."""
        self._open()
        sample = self._state.receive()
        if sample is None:
            return None
        s = p.StateSample.from_address(sample.payload_ptr)
        copy = p.StateSample.from_buffer_copy(s)
        sample.delete()
        self._count(copy.sequence)
        return copy

    def samples(self, timeout=5.0, count=None, as_dict=True):
        """Samples as they arrive: dicts with every field of StateSample (or the ctypes
        structs with ``as_dict=False``). Ends after ``count`` samples, or when none came for
        ``timeout`` seconds (the daemon stopped)."""
        # Checked now, not at the first next(): a generator would defer the error.
        self._open()
        if count is not None:
            count = whole("count", count, 0)
        timeout = number("timeout", timeout, 0)
        return self._samples(timeout, count, as_dict)

    def _samples(self, timeout, count, as_dict):
        taken = 0
        idle_since = time.monotonic()
        while count is None or taken < count:
            s = self.poll()
            if s is None:
                if time.monotonic() - idle_since > timeout:
                    return
                time.sleep(0.0005)
                continue
            idle_since = time.monotonic()
            taken += 1
            yield sample_dict(s) if as_dict else s

    def batch(self, max_samples=None):
        """Every sample now waiting (at most ``max_samples``), as one numpy structured array
        of :data:`payloads.SAMPLE_DTYPE` (fields as in StateSample; ``state`` is (n, 6))."""
        self._open()
        if max_samples is not None:
            max_samples = whole("max_samples", max_samples, 1)
        size = ctypes.sizeof(p.StateSample)
        limit = self.buffer if max_samples is None else max_samples
        if len(self._raw) < limit * size:
            self._raw = bytearray(limit * size)
        raw = self._raw
        n = 0
        while n < limit:
            sample = self._state.receive()
            if sample is None:
                break
            ctypes.memmove((ctypes.c_char * size).from_buffer(raw, n * size), sample.payload_ptr, size)
            sample.delete()
            n += 1
        out = np.frombuffer(raw, dtype=p.SAMPLE_DTYPE, count=n).copy()
        if n:
            seq = out["sequence"]
            if self.last_sequence is not None and seq[0] > self.last_sequence + 1:
                self.gaps += int(seq[0] - self.last_sequence - 1)
            steps = np.diff(seq.astype(np.int64))
            self.gaps += int(np.sum(steps[steps > 1] - 1))
            self.last_sequence = int(seq[-1])
            self.received += n
        return out

    def latest(self, timeout=2.0):
        """The newest sample (a dict), reading everything waiting; None if none came within
        ``timeout`` seconds."""
        newest = _newest(self.poll, number("timeout", timeout, 0), 0.0005)
        return None if newest is None else sample_dict(newest)

    # -- statistics ----------------------------------------------------------------------

    def stats(self, timeout=3.0):
        """The daemon's newest statistics (a dict; see docs/clients.md), waiting up to
        ``timeout`` seconds for the next message (one a second); None if none came."""
        return self._newest_message("_stats", "stats", p.StatsMessage, stats_dict, timeout)

    def rx_stats(self, timeout=3.0):
        """The device's newest timing (a dict; see docs/clients.md): the supervised received
        messages and the reactions, with each statistics message. None if none came within
        ``timeout`` seconds; RigSimError when the daemon publishes none (no CAN, or a
        mapping that supervises nothing and declares no reaction)."""
        return self._newest_message("_rx_stats", "rx", p.RxStatsMessage, rx_stats_dict, timeout)

    def _newest_message(self, attr, what, payload, as_dict, timeout):
        """The newest message of service ``what`` as ``as_dict`` makes it, its subscriber kept
        in ``attr`` (opened on first use), waiting up to ``timeout`` seconds for one."""
        self._open()
        timeout = number("timeout", timeout, 0)
        if getattr(self, attr) is None:
            service = open_publish_subscribe(self._node, self.instance, what, payload)
            setattr(self, attr, service.subscriber_builder().create())
        subscriber = getattr(self, attr)

        def take():
            m = subscriber.receive()
            if m is None:
                return None
            copy = payload.from_buffer_copy(payload.from_address(m.payload_ptr))
            m.delete()
            return copy

        newest = _newest(take, timeout, 0.01)
        return None if newest is None else as_dict(newest)

    # -- commands ------------------------------------------------------------------------

    def counters(self, timeout=5.0):
        """The daemon's command counters (``rig-sim ctl INSTANCE counters``): a dict of
        ``tick``, ``applied``, ``refused``, ``applied-ipc``, ``refused-ipc``,
        ``rejected-can``, ``rejected-ipc`` and ``received-can`` (frames the CAN thread
        received)."""
        answer = self.ctl("counters", timeout=timeout)
        try:
            return {k: int(v) for k, v in _fields(answer.text).items()}
        except ValueError:
            raise RigSimError(f"the daemon's counters answer is not understood: {answer.text!r}") from None

    def _taken(self, before, what, timeout):
        """Waits until the counters move past ``before``; the tick it was applied at, or
        RigSimError when the daemon rejected it or the rig refused it."""
        deadline = time.monotonic() + timeout
        while True:
            now = self.counters(timeout=timeout)
            if now["rejected-ipc"] > before["rejected-ipc"]:
                raise RigSimError(f"{what}: rejected by the daemon at tick {now['tick']} "
                                  "(outside the command's range)")
            if now["refused-ipc"] > before["refused-ipc"]:
                raise RigSimError(f"{what}: refused by the rig at tick {now['tick']} "
                                  "(a kick beyond a stop, or the plant guard has tripped)")
            if now["applied-ipc"] > before["applied-ipc"]:
                return now["tick"]
            if time.monotonic() > deadline:
                raise RigSimError(f"{what}: the daemon did not take it within {timeout} s")
            time.sleep(0.0005)

    def command(self, kind, a=0.0, b=0.0, confirm=False, timeout=5.0):
        """Sends one command message (``payloads.SET_SPEED`` ... ``GIMBAL_FREE``); the loop
        applies it at its next tick, or rejects and counts it. With ``confirm``, waits until
        the daemon has taken it and returns the tick it was applied at, or raises
        RigSimError when it was rejected or refused (learned from the control service's
        counters: another sender's commands in the same ticks would be counted too)."""
        self._open()
        if isinstance(kind, bool) or not isinstance(kind, int):
            raise RigSimError(f"command kind {kind!r}: not one of {sorted(p.COMMAND_KINDS)}")
        if kind not in p.COMMAND_KINDS:
            raise RigSimError(f"command kind {kind!r}: not one of {sorted(p.COMMAND_KINDS)}")
        a, b = number("a", a), number("b", b)
        before = self.counters(timeout=timeout) if confirm else None
        if self._commands is None:
            service = open_publish_subscribe(self._node, self.instance, "command", p.CommandMessage)
            self._commands = service.publisher_builder().create()
        self._commands.send_copy(p.CommandMessage(kind=kind, a=a, b=b))
        self._last_command_ns = time.monotonic_ns()
        if confirm:
            return self._taken(before, f"command {kind} ({a}, {b})", timeout)
        return None

    # The helpers confirm: each returns the tick its command was applied at, or raises.

    def set_speed(self, speed_m_s):
        v = number("speed_m_s", speed_m_s, 0)
        return self.command(p.SET_SPEED, v, confirm=True)

    def lock(self):
        return self.command(p.GIMBAL_LOCK, confirm=True)

    def release(self, rotor=None, rotor_rad_s=0.0):
        """Releases the clamp; ``rotor``: None (its mode unchanged), "passive" or "driven"."""
        kind = {None: p.GIMBAL_FREE, "passive": p.GIMBAL_FREE_PASSIVE, "driven": p.GIMBAL_FREE_DRIVEN}
        if not (rotor is None or isinstance(rotor, str)) or rotor not in kind:
            raise RigSimError(f"rotor = {rotor!r}: None, 'passive' or 'driven'")
        return self.command(kind[rotor], number("rotor_rad_s", rotor_rad_s), confirm=True)

    def kick(self, y_m, psi_rad=0.0):
        return self.command(p.KICK, number("y_m", y_m), number("psi_rad", psi_rad), confirm=True)

    def reset(self):
        return self.command(p.RESET, confirm=True)

    # -- control -------------------------------------------------------------------------

    def ctl(self, words, timeout=5.0):
        """Sends the words ``rig-sim ctl`` takes (``"set speed 2.5"``, ``"fault laser stuck"``,
        ``"status"``) and returns the daemon's :class:`Answer` (``.ok``, ``.status``,
        ``.text``: what changed, at which tick)."""
        self._open()
        if not isinstance(words, str):
            raise RigSimError(f"words = {words!r}: the request is a str, as `rig-sim ctl` takes it")
        timeout = number("timeout", timeout, 0)
        data = words.encode("utf-8")
        if not data.strip():
            raise RigSimError("words = '': an empty request (try \"status\")")
        if len(data) > p.REQUEST_BYTES:
            raise RigSimError(f"ctl request of {len(data)} bytes: at most {p.REQUEST_BYTES}")
        if self._client is None:
            service = open_request_response(
                self._node, self.instance, "control", p.ControlRequest, p.ControlResponse
            )
            self._client = service.client_builder().create()
        request = p.ControlRequest(len=len(data))
        ctypes.memmove(request.text, data, len(data))
        pending = self._client.send_copy(request)
        deadline = time.monotonic() + timeout
        # Short polls first (a held rig answers a step within a millisecond or so), then 1 ms.
        poll_s = 0.00005
        while time.monotonic() < deadline:
            response = pending.receive()
            if response is not None:
                r = p.ControlResponse.from_address(response.payload_ptr)
                answer = Answer(r.status, _text(r.text, r.len))
                response.delete()
                pending.delete()
                return answer
            time.sleep(poll_s)
            poll_s = min(poll_s * 1.5, 0.001)
        pending.delete()
        raise RigSimError(f"no answer from {service_name(self.instance, 'control')} within {timeout} s")

    # -- the clock of a lockstep run (`rig-sim run --clock virtual --hold`) ----------------

    def _clock(self, words, timeout):
        answer = self.ctl(words, timeout=timeout)
        if not answer.ok:
            raise RigSimError(f"{words}: {answer.text}")
        fields = _fields(answer.text)
        try:
            return int(fields["tick"]), float(fields["sim_time_s"])
        except (KeyError, ValueError):
            raise RigSimError(f"{words}: the answer is not understood: {answer.text!r}") from None

    def step(self, ticks, timeout=60.0):
        """Runs a held lockstep rig ``ticks`` ticks on and holds it again; returns
        ``(tick, sim_time_s)`` once they are done and every one of their samples is
        published. Raises RigSimError when the daemon refuses (the wall clock, a step already
        running) or the run ends first."""
        return self._clock(f"step {whole('ticks', ticks, 1)}", timeout)

    def advance(self, seconds, timeout=60.0):
        """As :meth:`step`, for the ticks of ``seconds`` of simulated time."""
        return self._clock(f"advance {number('seconds', seconds, 0)!r}", timeout)

    def run(self, timeout=5.0):
        """Lets a held lockstep rig run free; returns ``(tick, sim_time_s)``."""
        return self._clock("run", timeout)

    def pause(self, timeout=5.0):
        """Holds a lockstep rig at its current tick; returns ``(tick, sim_time_s)``."""
        return self._clock("pause", timeout)

    # -- lifetime ------------------------------------------------------------------------

    def close(self):
        """Releases the ports and the iceoryx2 node (waiting so the last command is read
        first). Using the Rig afterwards raises RigSimError; closing twice is harmless."""
        if self._closed:
            return
        self._closed = True
        if self._commands is not None:
            left = PUBLISHER_LINGER_S - (time.monotonic_ns() - self._last_command_ns) / 1e9
            if left > 0:
                time.sleep(left)
            self._commands.delete()
            self._commands = None
        for port in ("_state", "_stats", "_client"):
            if getattr(self, port) is not None:
                getattr(self, port).delete()
                setattr(self, port, None)
        # The node goes with its last reference (the binding has no delete for it).
        self._node = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
