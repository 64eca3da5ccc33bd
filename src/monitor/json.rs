//! The statistics messages as the JSON the page reads (histograms in µs, as in the report).

use crate::ipc::fixed::text;
use crate::ipc::rx_stats::{self, RxStatsMessage};
use crate::ipc::stats::{HISTOGRAMS, HistogramStats, StatsMessage, flags};
use serde_json::{Value, json};

fn histogram(h: &HistogramStats) -> Value {
    let us = |ns: u64| ns as f64 / 1000.0;
    json!({
        "count": h.count, "p50_us": us(h.p50_ns), "p90_us": us(h.p90_ns), "p99_us": us(h.p99_ns),
        "p999_us": us(h.p999_ns), "max_us": us(h.max_ns),
    })
}

fn all(hs: &[HistogramStats; 4]) -> Value {
    Value::Object(
        HISTOGRAMS
            .iter()
            .zip(hs)
            .map(|(n, h)| (n.to_string(), histogram(h)))
            .collect(),
    )
}

pub fn stats(m: &StatsMessage) -> String {
    let on = |bit: u32| m.flags & bit != 0;
    let faults: Vec<Value> = m.faults[..(m.faults_active as usize).min(m.faults.len())]
        .iter()
        .map(|f| {
            let n = (f.label_len as usize).min(f.label.len());
            json!({
                "id": f.id,
                "label": String::from_utf8_lossy(&f.label[..n]),
                "remaining_s": f.remaining_s,
            })
        })
        .collect();
    let budgets: Vec<Value> = m.budgets[..(m.budgets_active as usize).min(m.budgets.len())]
        .iter()
        .map(|b| {
            json!({
                "histogram": HISTOGRAMS.get(b.histogram as usize).copied().unwrap_or("?"),
                "quantile": (b.quantile >= 0.0).then_some(b.quantile),
                "limit_us": b.limit_ns as f64 / 1000.0,
            })
        })
        .collect();
    let c = &m.can;
    json!({
        "type": "stats",
        "sequence": m.sequence,
        "ticks": m.ticks,
        "sim_time_s": m.sim_time_s,
        "rate_hz": m.rate_hz,
        "interval_ticks": m.interval_ticks,
        "since_start": all(&m.since_start),
        "last_interval": all(&m.last_interval),
        "counters": {
            "overruns": m.overruns,
            "catch_up_steps": m.catch_up_steps,
            "skipped_periods": m.skipped_periods,
            "commands_applied": m.commands_applied,
            "commands_rejected_ipc": m.commands_rejected_ipc,
            "commands_rejected_can": {
                "unknown_id": m.commands_rejected_can[0],
                "wrong_dlc": m.commands_rejected_can[1],
                "out_of_range": m.commands_rejected_can[2],
                "stale_counter": m.commands_rejected_can[3],
            },
            "samples_published": m.samples_published,
            "samples_publish_errors": m.samples_publish_errors,
        },
        "can": {
            "sent": c.sent, "received": c.received, "dropped_queue_full": c.dropped_queue_full,
            "dropped_no_buffer": c.dropped_no_buffer,
            "dropped_interface_down": c.dropped_interface_down, "dropped_other": c.dropped_other,
            "dropped_unencodable": c.dropped_unencodable,
            "received_dropped_queue_full": c.received_dropped_queue_full, "reopened": c.reopened,
        },
        "speed_m_s": m.speed_m_s,
        "setpoint_m_s": m.setpoint_m_s,
        "rotor_rad_s": m.rotor_rad_s,
        "setup": {
            "clock": if on(flags::WALL_CLOCK) { "wall" } else { "lockstep" },
            "memory_locked": on(flags::MEMORY_LOCKED),
            "sched_fifo": on(flags::SCHED_FIFO),
            "pinned_cpu": (m.cpu >= 0).then_some(m.cpu),
            "cpu_dma_latency_zero": on(flags::CPU_DMA_LATENCY_ZERO),
            "can": on(flags::CAN_ENABLED),
            "gimbal_locked": on(flags::GIMBAL_LOCKED),
            "rotor_driven": on(flags::ROTOR_DRIVEN),
            "plant_fault": on(flags::PLANT_FAULT),
            "flange_climb_risk": on(flags::FLANGE_CLIMB_RISK),
        },
        "faults": faults,
        "budgets": budgets,
        "wakeup_buckets": m.wakeup_buckets.to_vec(),
    })
    .to_string()
}

/// The device's timing (`rig-sim/<instance>/rx`), keyed like the report's `can.supervision`
/// and `can.reactions` entries.
pub fn rx(m: &RxStatsMessage) -> String {
    let ms = |ns: u64| ns as f64 * 1e-6;
    let messages: Vec<Value> = m.messages[..(m.messages_active as usize).min(m.messages.len())]
        .iter()
        .map(|r| {
            let e2e = (r.flags & rx_stats::flags::E2E != 0).then(|| {
                let [ok, repeated, wrong_sequence, error] = r.e2e;
                json!({"ok": ok, "repeated": repeated, "wrong_sequence": wrong_sequence, "error": error})
            });
            json!({
                "message": text(r.name_len, &r.name),
                "cycle_ms": (r.cycle_ns > 0).then(|| ms(r.cycle_ns)),
                "tolerance_ms": ms(r.tolerance_ns),
                "timeout_ms": ms(r.timeout_ns),
                "timed_out": r.flags & rx_stats::flags::TIMED_OUT != 0,
                "misses": r.misses,
                "timeouts": r.timeouts,
                "e2e": e2e,
                "period": histogram(&r.since_start),
                "period_last_interval": histogram(&r.last_interval),
            })
        })
        .collect();
    let reactions: Vec<Value> = m.reactions[..(m.reactions_active as usize).min(m.reactions.len())]
        .iter()
        .map(|r| {
            json!({
                "name": text(r.name_len, &r.name),
                "within_ms": ms(r.within_ns),
                "waiting": r.flags & rx_stats::flags::WAITING != 0,
                "triggers": r.triggers,
                "answered": r.answered,
                "unanswered": r.unanswered,
                "latency": histogram(&r.since_start),
                "latency_last_interval": histogram(&r.last_interval),
            })
        })
        .collect();
    json!({
        "type": "rx",
        "sequence": m.sequence,
        "ticks": m.ticks,
        "sim_time_s": m.sim_time_s,
        "values_dropped": m.values_dropped,
        "messages": messages,
        "reactions": reactions,
    })
    .to_string()
}
