"""The daemon's iceoryx2 payloads as ctypes structures.

Declared by hand from the daemon's layouts (``rig-sim ipc layout --json``); the package's
tests check every offset, size and type name against that output, and iceoryx2 itself
refuses to connect a port whose type name, size or alignment differs from the daemon's.
"""

import ctypes

import numpy as np

#: The layout version these declarations follow (the ``V1`` in every type name).
LAYOUT_VERSION = 1

c_u8, c_u32, c_i32, c_u64, c_f64 = (
    ctypes.c_uint8,
    ctypes.c_uint32,
    ctypes.c_int32,
    ctypes.c_uint64,
    ctypes.c_double,
)


class _Payload(ctypes.Structure):
    TYPE_NAME = ""

    @classmethod
    def type_name(cls):
        """The iceoryx2 type name (checked when a port connects)."""
        return cls.TYPE_NAME


class StateSample(_Payload):
    """One sample per tick on ``rig-sim/<instance>/state``."""

    TYPE_NAME = "RigSimStateSampleV1"
    _fields_ = [
        ("sequence", c_u64),
        ("sim_time_s", c_f64),
        ("wall_time_ns", c_u64),
        ("overruns", c_u64),
        ("encoder_count", c_u32),
        ("laser_counts", c_i32),
        ("flags", c_u32),
        ("encoder_index_count", c_u32),
        ("roller_speed_m_s", c_f64),
        ("roller_setpoint_m_s", c_f64),
        ("roller_angle_rad", c_f64),
        ("laser_y_m", c_f64),
        ("gimbal_xi_rad", c_f64),
        ("rotor_rad_s", c_f64),
        ("state", c_f64 * 6),
    ]


#: Bits of StateSample.flags.
GIMBAL_LOCKED, ROTOR_DRIVEN, LASER_OUT_OF_RANGE, OVERRUN = 1, 2, 4, 8
# roller.encoder-index = true: the Z pulse passed in this tick; the A and B levels now.
ENCODER_INDEX, ENCODER_A, ENCODER_B = 16, 32, 64
# The plant guard has tripped: the wheelset is held, the roller comes to rest (until a reset).
PLANT_FAULT = 128
# The flange contact's Y/Q, averaged over contact.climb-window-m of travel, is above Nadal's
# limit now: a flange-climb risk.
FLANGE_CLIMB_RISK = 256

#: The true state's components, in the order of StateSample.state.
STATE_NAMES = ("y_m", "psi_rad", "xi_rad", "y_dot_m_s", "psi_dot_rad_s", "xi_dot_rad_s")


class CommandMessage(_Payload):
    """A command on ``rig-sim/<instance>/command``."""

    TYPE_NAME = "RigSimCommandV1"
    _fields_ = [("kind", c_u32), ("_reserved", c_u32), ("a", c_f64), ("b", c_f64)]


#: CommandMessage.kind values.
SET_SPEED, GIMBAL_LOCK, GIMBAL_FREE_PASSIVE, GIMBAL_FREE_DRIVEN, KICK, RESET, GIMBAL_FREE = range(1, 8)
COMMAND_KINDS = frozenset(range(1, 8))

REQUEST_BYTES, RESPONSE_BYTES = 252, 4088


class ControlRequest(_Payload):
    """A ``rig-sim ctl`` request on ``rig-sim/<instance>/control``: the words, UTF-8."""

    TYPE_NAME = "RigSimControlRequestV1"
    _fields_ = [("len", c_u32), ("text", c_u8 * REQUEST_BYTES)]


class ControlResponse(_Payload):
    TYPE_NAME = "RigSimControlResponseV1"
    _fields_ = [("status", c_u32), ("len", c_u32), ("text", c_u8 * RESPONSE_BYTES)]


#: ControlResponse.status values.
DONE, REFUSED, BAD_REQUEST = 0, 1, 2


class HistogramStats(_Payload):
    TYPE_NAME = "RigSimHistogramStatsV1"
    _fields_ = [(n, c_u64) for n in ("count", "p50_ns", "p90_ns", "p99_ns", "p999_ns", "max_ns")]


FAULT_LABEL_BYTES = 24


class FaultStats(_Payload):
    TYPE_NAME = "RigSimFaultStatsV1"
    _fields_ = [
        ("id", c_u32),
        ("label_len", c_u32),
        ("remaining_s", c_f64),
        ("label", c_u8 * FAULT_LABEL_BYTES),
    ]


class BudgetStats(_Payload):
    TYPE_NAME = "RigSimBudgetStatsV1"
    _fields_ = [("histogram", c_u32), ("_reserved", c_u32), ("quantile", c_f64), ("limit_ns", c_u64)]


MAX_BUDGETS = 8


class CanCounters(_Payload):
    TYPE_NAME = "RigSimCanStatsV1"
    _fields_ = [
        (n, c_u64)
        for n in (
            "sent",
            "received",
            "dropped_queue_full",
            "dropped_no_buffer",
            "dropped_interface_down",
            "dropped_other",
            "dropped_unencodable",
            "received_dropped_queue_full",
            "reopened",
        )
    ]


#: The histograms of StatsMessage.since_start and .last_interval, in order.
HISTOGRAMS = ("wakeup_latency", "period", "compute", "publish")
#: StatsMessage.commands_rejected_can, in order.
CAN_REJECT_REASONS = ("unknown_id", "wrong_dlc", "out_of_range", "stale_counter")
MAX_FAULTS, WAKEUP_BUCKETS = 16, 128

#: Bits of StatsMessage.flags.
STATS_FLAGS = {
    "wall_clock": 1 << 0,
    "memory_locked": 1 << 1,
    "sched_fifo": 1 << 2,
    "pinned": 1 << 3,
    "cpu_dma_latency_zero": 1 << 4,
    "can_enabled": 1 << 5,
    "gimbal_locked": 1 << 6,
    "rotor_driven": 1 << 7,
    "plant_fault": 1 << 8,
    "flange_climb_risk": 1 << 9,
}


class StatsMessage(_Payload):
    """The daemon's statistics, once a second on ``rig-sim/<instance>/stats``."""

    TYPE_NAME = "RigSimStatsV1"
    _fields_ = [
        ("sequence", c_u64),
        ("wall_time_ns", c_u64),
        ("ticks", c_u64),
        ("sim_time_s", c_f64),
        ("rate_hz", c_f64),
        ("interval_ticks", c_u64),
        ("since_start", HistogramStats * 4),
        ("last_interval", HistogramStats * 4),
        ("overruns", c_u64),
        ("catch_up_steps", c_u64),
        ("skipped_periods", c_u64),
        ("commands_applied", c_u64),
        ("commands_rejected_ipc", c_u64),
        ("commands_rejected_can", c_u64 * 4),
        ("samples_published", c_u64),
        ("samples_publish_errors", c_u64),
        ("can", CanCounters),
        ("speed_m_s", c_f64),
        ("setpoint_m_s", c_f64),
        ("rotor_rad_s", c_f64),
        ("flags", c_u32),
        ("cpu", c_i32),
        ("faults_active", c_u32),
        ("budgets_active", c_u32),
        ("faults", FaultStats * MAX_FAULTS),
        ("wakeup_buckets", c_u64 * WAKEUP_BUCKETS),
        ("budgets", BudgetStats * MAX_BUDGETS),
    ]


#: Bits of RxMessageStats.flags and ReactionStats.flags.
RX_FLAGS = {"timed_out": 1 << 0, "e2e": 1 << 1, "waiting": 1 << 2}
MAX_RX_MESSAGES, MAX_REACTIONS, RX_NAME_BYTES = 8, 8, 32


class RxMessageStats(_Payload):
    """One supervised received message: the time between its valid frames and its counts."""

    TYPE_NAME = "RigSimRxMessageStatsV1"
    _fields_ = [
        ("name", c_u8 * RX_NAME_BYTES),
        ("name_len", c_u32),
        ("flags", c_u32),
        ("cycle_ns", c_u64),
        ("tolerance_ns", c_u64),
        ("timeout_ns", c_u64),
        ("misses", c_u64),
        ("timeouts", c_u64),
        ("e2e", c_u64 * 4),
        ("since_start", HistogramStats),
        ("last_interval", HistogramStats),
    ]


class ReactionStats(_Payload):
    """One declared reaction: stimulus-to-answer latencies and counts."""

    TYPE_NAME = "RigSimReactionStatsV1"
    _fields_ = [
        ("name", c_u8 * RX_NAME_BYTES),
        ("name_len", c_u32),
        ("flags", c_u32),
        ("within_ns", c_u64),
        ("triggers", c_u64),
        ("answered", c_u64),
        ("unanswered", c_u64),
        ("since_start", HistogramStats),
        ("last_interval", HistogramStats),
    ]


class RxStatsMessage(_Payload):
    """The device's timing, with each statistics message on ``rig-sim/<instance>/rx``."""

    TYPE_NAME = "RigSimRxStatsV1"
    _fields_ = [
        ("sequence", c_u64),
        ("wall_time_ns", c_u64),
        ("ticks", c_u64),
        ("sim_time_s", c_f64),
        ("messages_active", c_u32),
        ("reactions_active", c_u32),
        ("values_dropped", c_u64),
        ("messages", RxMessageStats * MAX_RX_MESSAGES),
        ("reactions", ReactionStats * MAX_REACTIONS),
    ]


ALL = (
    StateSample,
    CommandMessage,
    ControlRequest,
    ControlResponse,
    HistogramStats,
    FaultStats,
    BudgetStats,
    CanCounters,
    StatsMessage,
    RxMessageStats,
    ReactionStats,
    RxStatsMessage,
)


#: The one sample schema, in order: the columns of samples.csv, ``rig-probe ipc --csv`` and the
#: monitor's download, the keys of ``Rig.samples()`` dicts and the fields of ``Rig.batch()``
#: arrays (every StateSample field, the true state by name; docs/clients.md).
SAMPLE_FIELDS = (
    "sequence", "sim_time_s", "wall_time_ns", "encoder_count", "laser_counts", "laser_y_m",
    "flags", "roller_speed_m_s", "roller_setpoint_m_s", "roller_angle_rad", "gimbal_xi_rad",
    "rotor_rad_s", *STATE_NAMES, "overruns", "encoder_index_count",
)


def _numpy_dtype():
    """StateSample as a numpy structured dtype with the same offsets (for batches); the
    state's six are also fields of their own by name (``a["y_m"]``), over the same bytes."""
    names, formats, offsets = [], [], []
    for name, ctype in StateSample._fields_:
        if name.startswith("_"):
            continue
        names.append(name)
        field = getattr(StateSample, name)
        if name == "state":
            formats.append(("<f8", (6,)))
        else:
            formats.append({c_u64: "<u8", c_f64: "<f8", c_u32: "<u4", c_i32: "<i4"}[ctype])
        offsets.append(field.offset)
    state = StateSample.state.offset
    for i, name in enumerate(STATE_NAMES):
        names.append(name)
        formats.append("<f8")
        offsets.append(state + 8 * i)
    return np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": ctypes.sizeof(StateSample)}
    )


#: StateSample as a numpy dtype: ``Rig.batch()`` returns arrays of it.
SAMPLE_DTYPE = _numpy_dtype()
