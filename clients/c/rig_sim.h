/*
 * rig_sim.h: the iceoryx2 payloads of the rig-sim daemon as C11 structs.
 *
 * Valid C11 and C++11 to C++20 (compiled by the tests with -Wall -Wextra -Werror -pedantic).
 * Layout version 1 (the V1 in each type name). Written by hand from `rig-sim ipc layout`;
 * the static assertions below fix every size and offset, and the repository's tests compile
 * this header against the daemon's own layout output. Services (INSTANCE = the daemon's
 * --instance, default "default"):
 *
 *   rig-sim/INSTANCE/state    publish-subscribe  RigSimStateSample      one per tick
 *   rig-sim/INSTANCE/command  publish-subscribe  RigSimCommandMessage   to the daemon
 *   rig-sim/INSTANCE/stats    publish-subscribe  RigSimStatsMessage     one per second
 *   rig-sim/INSTANCE/control  request-response   RigSimControlRequest -> RigSimControlResponse
 *
 * Use the RIG_SIM_*_TYPE_NAME strings as the iceoryx2 payload type name (with sizeof and
 * alignment of the struct, RIG_SIM_ALIGNOF); the user header is iceoryx2's unit type "()" of size 0, align 1.
 * See clients/c/README.md.
 */
#ifndef RIG_SIM_H
#define RIG_SIM_H

#include <stddef.h>
#include <stdint.h>

#define RIG_SIM_LAYOUT_VERSION 1

/* The layout checks below, in C11 (_Static_assert, _Alignof) and in C++11 and later
 * (static_assert, alignof: keywords there). */
#ifdef __cplusplus
#define RIG_SIM_STATIC_ASSERT(condition, message) static_assert(condition, message)
#define RIG_SIM_ALIGNOF(type) alignof(type)
#else
#define RIG_SIM_STATIC_ASSERT(condition, message) _Static_assert(condition, message)
#define RIG_SIM_ALIGNOF(type) _Alignof(type)
#endif

#define RIG_SIM_STATE_SAMPLE_TYPE_NAME "RigSimStateSampleV1"
#define RIG_SIM_COMMAND_TYPE_NAME "RigSimCommandV1"
#define RIG_SIM_CONTROL_REQUEST_TYPE_NAME "RigSimControlRequestV1"
#define RIG_SIM_CONTROL_RESPONSE_TYPE_NAME "RigSimControlResponseV1"
#define RIG_SIM_STATS_TYPE_NAME "RigSimStatsV1"
#define RIG_SIM_RX_STATS_TYPE_NAME "RigSimRxStatsV1"

/* RigSimStateSample.flags */
#define RIG_SIM_FLAG_GIMBAL_LOCKED (1u << 0)
#define RIG_SIM_FLAG_ROTOR_DRIVEN (1u << 1)
#define RIG_SIM_FLAG_LASER_OUT_OF_RANGE (1u << 2)
#define RIG_SIM_FLAG_OVERRUN (1u << 3)
/* roller.encoder-index = true: the Z pulse passed in this tick; the A and B levels now */
#define RIG_SIM_FLAG_ENCODER_INDEX (1u << 4)
#define RIG_SIM_FLAG_ENCODER_A (1u << 5)
#define RIG_SIM_FLAG_ENCODER_B (1u << 6)
/* The plant guard has tripped: the wheelset is held, the roller comes to rest (until a reset) */
#define RIG_SIM_FLAG_PLANT_FAULT (1u << 7)
/* The flange contact's Y/Q, averaged over contact.climb-window-m of travel, is above
 * Nadal's limit now: a flange-climb risk */
#define RIG_SIM_FLAG_FLANGE_CLIMB_RISK (1u << 8)

/* One sample per tick: the sensors as the DAQ sees them and the true state behind them. */
typedef struct RigSimStateSample {
    uint64_t sequence;     /* 1 for the first tick, +1 per tick: a gap is a lost sample */
    double sim_time_s;     /* ticks times the step */
    uint64_t wall_time_ns; /* CLOCK_MONOTONIC when written */
    uint64_t overruns;
    uint32_t encoder_count;
    int32_t laser_counts;
    uint32_t flags; /* RIG_SIM_FLAG_* */
    uint32_t encoder_index_count; /* count latched at the last Z pulse (encoder-index), else 0 */
    double roller_speed_m_s;
    double roller_setpoint_m_s;
    double roller_angle_rad;
    double laser_y_m;
    double gimbal_xi_rad;
    double rotor_rad_s;
    double state[6]; /* true y (m), psi (rad), xi (rad), y_dot (m/s), psi_dot, xi_dot (rad/s) */
} RigSimStateSample;

/* RigSimCommandMessage.kind */
#define RIG_SIM_CMD_SET_SPEED 1u           /* a = speed, m/s */
#define RIG_SIM_CMD_GIMBAL_LOCK 2u
#define RIG_SIM_CMD_GIMBAL_FREE_PASSIVE 3u
#define RIG_SIM_CMD_GIMBAL_FREE_DRIVEN 4u  /* a = rotor speed, rad/s */
#define RIG_SIM_CMD_KICK 5u                /* a = y, m; b = psi, rad */
#define RIG_SIM_CMD_RESET 6u
#define RIG_SIM_CMD_GIMBAL_FREE 7u         /* release, the rotor's mode unchanged */

typedef struct RigSimCommandMessage {
    uint32_t kind;
    uint32_t _reserved;
    double a;
    double b;
} RigSimCommandMessage;

#define RIG_SIM_CONTROL_REQUEST_BYTES 252
#define RIG_SIM_CONTROL_RESPONSE_BYTES 4088

/* The words `rig-sim ctl` takes, UTF-8, e.g. "set speed 2.5". */
typedef struct RigSimControlRequest {
    uint32_t len;
    uint8_t text[RIG_SIM_CONTROL_REQUEST_BYTES];
} RigSimControlRequest;

/* RigSimControlResponse.status */
#define RIG_SIM_CONTROL_DONE 0u
#define RIG_SIM_CONTROL_REFUSED 1u
#define RIG_SIM_CONTROL_BAD_REQUEST 2u

typedef struct RigSimControlResponse {
    uint32_t status;
    uint32_t len;
    uint8_t text[RIG_SIM_CONTROL_RESPONSE_BYTES];
} RigSimControlResponse;

/* One histogram's percentiles, ns (0 while empty). */
typedef struct RigSimHistogramStats {
    uint64_t count;
    uint64_t p50_ns;
    uint64_t p90_ns;
    uint64_t p99_ns;
    uint64_t p999_ns;
    uint64_t max_ns;
} RigSimHistogramStats;

#define RIG_SIM_FAULT_LABEL_BYTES 24

typedef struct RigSimFaultStats {
    uint32_t id; /* scenario faults from 1, ctl's from 1001 */
    uint32_t label_len;
    double remaining_s; /* negative: until cleared */
    uint8_t label[RIG_SIM_FAULT_LABEL_BYTES]; /* "laser stuck", "LASER drop", UTF-8 */
} RigSimFaultStats;

/* One --budget limit of the run. */
typedef struct RigSimBudgetStats {
    uint32_t histogram; /* enum RigSimHistogram */
    uint32_t _reserved;
    double quantile; /* 0.99 for p99; negative for the maximum */
    uint64_t limit_ns;
} RigSimBudgetStats;

#define RIG_SIM_MAX_BUDGETS 8

typedef struct RigSimCanCounters {
    uint64_t sent;
    uint64_t received;
    uint64_t dropped_queue_full;
    uint64_t dropped_no_buffer;
    uint64_t dropped_interface_down;
    uint64_t dropped_other;
    uint64_t dropped_unencodable;
    uint64_t received_dropped_queue_full;
    uint64_t reopened;
} RigSimCanCounters;

/* Index into since_start / last_interval. */
enum RigSimHistogram {
    RIG_SIM_HIST_WAKEUP_LATENCY = 0,
    RIG_SIM_HIST_PERIOD = 1,
    RIG_SIM_HIST_COMPUTE = 2,
    RIG_SIM_HIST_PUBLISH = 3
};

/* RigSimStatsMessage.flags */
#define RIG_SIM_STATS_WALL_CLOCK (1u << 0)
#define RIG_SIM_STATS_MEMORY_LOCKED (1u << 1)
#define RIG_SIM_STATS_SCHED_FIFO (1u << 2)
#define RIG_SIM_STATS_PINNED (1u << 3)
#define RIG_SIM_STATS_CPU_DMA_LATENCY_ZERO (1u << 4)
#define RIG_SIM_STATS_CAN_ENABLED (1u << 5)
#define RIG_SIM_STATS_GIMBAL_LOCKED (1u << 6)
#define RIG_SIM_STATS_ROTOR_DRIVEN (1u << 7)
#define RIG_SIM_STATS_PLANT_FAULT (1u << 8)
#define RIG_SIM_STATS_FLANGE_CLIMB_RISK (1u << 9)

#define RIG_SIM_MAX_FAULTS 16
/* Bucket k counts wake-ups in [2^(k/4), 2^((k+1)/4)) ns. */
#define RIG_SIM_WAKEUP_BUCKETS 128

typedef struct RigSimStatsMessage {
    uint64_t sequence;
    uint64_t wall_time_ns;
    uint64_t ticks;
    double sim_time_s;
    double rate_hz;
    uint64_t interval_ticks;
    RigSimHistogramStats since_start[4];
    RigSimHistogramStats last_interval[4];
    uint64_t overruns;
    uint64_t catch_up_steps;
    uint64_t skipped_periods;
    uint64_t commands_applied;
    uint64_t commands_rejected_ipc;
    uint64_t commands_rejected_can[4]; /* unknown ID, wrong DLC, out of range, stale counter */
    uint64_t samples_published;
    uint64_t samples_publish_errors;
    RigSimCanCounters can;
    double speed_m_s;
    double setpoint_m_s;
    double rotor_rad_s;
    uint32_t flags; /* RIG_SIM_STATS_* */
    int32_t cpu;    /* the loop's CPU when pinned, else -1 */
    uint32_t faults_active;
    uint32_t budgets_active;
    RigSimFaultStats faults[RIG_SIM_MAX_FAULTS];
    uint64_t wakeup_buckets[RIG_SIM_WAKEUP_BUCKETS];
    RigSimBudgetStats budgets[RIG_SIM_MAX_BUDGETS];
} RigSimStatsMessage;

/* RigSimRxMessageStats.flags and RigSimReactionStats.flags */
#define RIG_SIM_RX_TIMED_OUT (1u << 0) /* timed out now, not yet recovered */
#define RIG_SIM_RX_E2E (1u << 1)       /* E2E protected: e2e[] counts */
#define RIG_SIM_RX_WAITING (1u << 2)   /* a reaction's stimulus waits for its answer */

#define RIG_SIM_MAX_RX_MESSAGES 8
#define RIG_SIM_MAX_REACTIONS 8
#define RIG_SIM_RX_NAME_BYTES 32

/* One supervised received message: the time between its valid frames (ns) and its counts. */
typedef struct RigSimRxMessageStats {
    uint8_t name[RIG_SIM_RX_NAME_BYTES]; /* UTF-8, name_len bytes */
    uint32_t name_len;
    uint32_t flags;        /* RIG_SIM_RX_* */
    uint64_t cycle_ns;     /* 0: an event message (timeouts only) */
    uint64_t tolerance_ns;
    uint64_t timeout_ns;
    uint64_t misses;
    uint64_t timeouts;
    uint64_t e2e[4];       /* ok, repeated, wrong sequence, error */
    RigSimHistogramStats since_start;
    RigSimHistogramStats last_interval;
} RigSimRxMessageStats;

/* One declared reaction: stimulus-to-answer latencies (ns) and counts. */
typedef struct RigSimReactionStats {
    uint8_t name[RIG_SIM_RX_NAME_BYTES];
    uint32_t name_len;
    uint32_t flags;        /* RIG_SIM_RX_WAITING */
    uint64_t within_ns;
    uint64_t triggers;
    uint64_t answered;
    uint64_t unanswered;
    RigSimHistogramStats since_start;
    RigSimHistogramStats last_interval;
} RigSimReactionStats;

/* The device's timing, with each statistics message on rig-sim/<instance>/rx (only when the
 * mapping supervises a message or declares a reaction). */
typedef struct RigSimRxStatsMessage {
    uint64_t sequence; /* the statistics message's */
    uint64_t wall_time_ns;
    uint64_t ticks;
    double sim_time_s;
    uint32_t messages_active;
    uint32_t reactions_active;
    uint64_t values_dropped;
    RigSimRxMessageStats messages[RIG_SIM_MAX_RX_MESSAGES];
    RigSimReactionStats reactions[RIG_SIM_MAX_REACTIONS];
} RigSimRxStatsMessage;

RIG_SIM_STATIC_ASSERT(sizeof(RigSimStateSample) == 144, "RigSimStateSampleV1 size");
RIG_SIM_STATIC_ASSERT(RIG_SIM_ALIGNOF(RigSimStateSample) == 8, "RigSimStateSampleV1 align");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimStateSample, encoder_count) == 32, "encoder_count");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimStateSample, roller_speed_m_s) == 48, "roller_speed_m_s");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimStateSample, state) == 96, "state");
RIG_SIM_STATIC_ASSERT(sizeof(RigSimCommandMessage) == 24, "RigSimCommandV1 size");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimCommandMessage, a) == 8, "a");
RIG_SIM_STATIC_ASSERT(sizeof(RigSimControlRequest) == 256, "RigSimControlRequestV1 size");
RIG_SIM_STATIC_ASSERT(RIG_SIM_ALIGNOF(RigSimControlRequest) == 4, "RigSimControlRequestV1 align");
RIG_SIM_STATIC_ASSERT(sizeof(RigSimControlResponse) == 4096, "RigSimControlResponseV1 size");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimControlResponse, text) == 8, "text");
RIG_SIM_STATIC_ASSERT(sizeof(RigSimHistogramStats) == 48, "RigSimHistogramStatsV1 size");
RIG_SIM_STATIC_ASSERT(sizeof(RigSimFaultStats) == 40, "RigSimFaultStatsV1 size");
RIG_SIM_STATIC_ASSERT(sizeof(RigSimCanCounters) == 72, "RigSimCanStatsV1 size");
RIG_SIM_STATIC_ASSERT(sizeof(RigSimBudgetStats) == 24, "RigSimBudgetStatsV1 size");
RIG_SIM_STATIC_ASSERT(sizeof(RigSimStatsMessage) == 2488, "RigSimStatsV1 size");
RIG_SIM_STATIC_ASSERT(sizeof(RigSimRxStatsMessage) == 3056, "RigSimRxStatsV1 size");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimStatsMessage, since_start) == 48, "since_start");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimStatsMessage, overruns) == 432, "overruns");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimStatsMessage, can) == 520, "can");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimStatsMessage, flags) == 616, "flags");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimStatsMessage, faults) == 632, "faults");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimStatsMessage, wakeup_buckets) == 1272, "wakeup_buckets");
RIG_SIM_STATIC_ASSERT(offsetof(RigSimStatsMessage, budgets) == 2296, "budgets");

#endif /* RIG_SIM_H */
