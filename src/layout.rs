//! The payloads' memory layouts as data: every field's offset, size and type, taken from the
//! Rust types themselves (`offset_of!`, `size_of`). `rig-sim ipc layout [--json]` prints it,
//! and the client kit's Python and C layouts are checked against it.

use crate::ctl::payload::{ControlRequest, ControlResponse};
use crate::ipc::payload::{CommandMessage, StateSample};
use crate::ipc::rx_stats::{ReactionStats, RxMessageStats, RxStatsMessage};
use crate::ipc::stats::{BudgetStats, CanCounters, FaultStats, HistogramStats, StatsMessage};
use std::mem::{align_of, offset_of, size_of};

/// Bumped when a payload's layout changes (with the `V1` in its type name).
pub const LAYOUT_VERSION: u32 = 1;

#[derive(Clone, Debug, serde::Serialize)]
pub struct Field {
    pub name: &'static str,
    pub offset: usize,
    pub size: usize,
    /// The element's type: u8, u32, i32, u64, f64 or another payload's `name`.
    #[serde(rename = "type")]
    pub ty: &'static str,
    /// Elements (1 for a scalar).
    pub count: usize,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Layout {
    /// The C / Python struct name (`RigSim` + this in clients/c/rig_sim.h).
    pub name: &'static str,
    /// The iceoryx2 type name, checked when a port connects.
    pub type_name: &'static str,
    pub size: usize,
    pub align: usize,
    /// The iceoryx2 service suffix (`rig-sim/<instance>/<service>`), or "" for a nested type.
    pub service: &'static str,
    pub fields: Vec<Field>,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Layouts {
    pub layout_version: u32,
    pub types: Vec<Layout>,
    /// The values of the flag bits and codes, per field (`StateSample.flags`: name -> value).
    pub constants: std::collections::BTreeMap<&'static str, Vec<(&'static str, u32)>>,
}

fn constants() -> std::collections::BTreeMap<&'static str, Vec<(&'static str, u32)>> {
    use crate::ctl::payload::status;
    use crate::ipc::payload::{flags, kind};
    use crate::ipc::rx_stats::flags as rx;
    use crate::ipc::stats::flags as stats;
    [
        (
            "StateSample.flags",
            vec![
                ("GIMBAL_LOCKED", flags::GIMBAL_LOCKED),
                ("ROTOR_DRIVEN", flags::ROTOR_DRIVEN),
                ("LASER_OUT_OF_RANGE", flags::LASER_OUT_OF_RANGE),
                ("OVERRUN", flags::OVERRUN),
                ("ENCODER_INDEX", flags::ENCODER_INDEX),
                ("ENCODER_A", flags::ENCODER_A),
                ("ENCODER_B", flags::ENCODER_B),
                ("PLANT_FAULT", flags::PLANT_FAULT),
                ("FLANGE_CLIMB_RISK", flags::FLANGE_CLIMB_RISK),
            ],
        ),
        (
            "CommandMessage.kind",
            vec![
                ("SET_SPEED", kind::SET_SPEED),
                ("GIMBAL_LOCK", kind::GIMBAL_LOCK),
                ("GIMBAL_FREE_PASSIVE", kind::GIMBAL_FREE_PASSIVE),
                ("GIMBAL_FREE_DRIVEN", kind::GIMBAL_FREE_DRIVEN),
                ("KICK", kind::KICK),
                ("RESET", kind::RESET),
                ("GIMBAL_FREE", kind::GIMBAL_FREE),
            ],
        ),
        (
            "ControlResponse.status",
            vec![
                ("DONE", status::DONE),
                ("REFUSED", status::REFUSED),
                ("BAD_REQUEST", status::BAD_REQUEST),
            ],
        ),
        (
            "StatsMessage.flags",
            vec![
                ("WALL_CLOCK", stats::WALL_CLOCK),
                ("MEMORY_LOCKED", stats::MEMORY_LOCKED),
                ("SCHED_FIFO", stats::SCHED_FIFO),
                ("PINNED", stats::PINNED),
                ("CPU_DMA_LATENCY_ZERO", stats::CPU_DMA_LATENCY_ZERO),
                ("CAN_ENABLED", stats::CAN_ENABLED),
                ("GIMBAL_LOCKED", stats::GIMBAL_LOCKED),
                ("ROTOR_DRIVEN", stats::ROTOR_DRIVEN),
                ("PLANT_FAULT", stats::PLANT_FAULT),
                ("FLANGE_CLIMB_RISK", stats::FLANGE_CLIMB_RISK),
            ],
        ),
        (
            "RxMessageStats.flags",
            vec![("TIMED_OUT", rx::TIMED_OUT), ("E2E", rx::E2E)],
        ),
        ("ReactionStats.flags", vec![("WAITING", rx::WAITING)]),
    ]
    .into_iter()
    .collect()
}

/// A field's element type name and element count, from its Rust type (so a layout listed
/// here cannot say `f64` where the struct has a `u64`).
trait Element {
    const NAME: &'static str;
    const COUNT: usize = 1;
}

macro_rules! element {
    ($($t:ty => $n:literal),* $(,)?) => { $(impl Element for $t { const NAME: &'static str = $n; })* };
}
element!(u8 => "u8", u32 => "u32", i32 => "i32", u64 => "u64", f64 => "f64",
    HistogramStats => "HistogramStats", FaultStats => "FaultStats", BudgetStats => "BudgetStats",
    CanCounters => "CanCounters", RxMessageStats => "RxMessageStats",
    ReactionStats => "ReactionStats");

impl<T: Element, const N: usize> Element for [T; N] {
    const NAME: &'static str = T::NAME;
    const COUNT: usize = N * T::COUNT;
}

fn field<T, F: Element>(name: &'static str, offset: usize, _: fn(&T) -> &F) -> Field {
    Field {
        name,
        offset,
        size: size_of::<F>(),
        ty: F::NAME,
        count: F::COUNT,
    }
}

macro_rules! layout {
    ($t:ty, $name:literal, $tn:literal, $service:literal, { $($f:ident),* $(,)? }) => {
        Layout {
            name: $name,
            type_name: $tn,
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            service: $service,
            fields: vec![$(field::<$t, _>(stringify!($f), offset_of!($t, $f), |s| &s.$f)),*],
        }
    };
}

pub fn all() -> Layouts {
    Layouts {
        layout_version: LAYOUT_VERSION,
        constants: constants(),
        types: vec![
            layout!(StateSample, "StateSample", "RigSimStateSampleV1", "state", {
                sequence, sim_time_s, wall_time_ns, overruns,
                encoder_count, laser_counts, flags, encoder_index_count,
                roller_speed_m_s, roller_setpoint_m_s, roller_angle_rad,
                laser_y_m, gimbal_xi_rad, rotor_rad_s, state,
            }),
            layout!(CommandMessage, "CommandMessage", "RigSimCommandV1", "command", {
                kind, _reserved, a, b,
            }),
            layout!(ControlRequest, "ControlRequest", "RigSimControlRequestV1", "control", {
                len, text,
            }),
            layout!(ControlResponse, "ControlResponse", "RigSimControlResponseV1", "control", {
                status, len, text,
            }),
            layout!(HistogramStats, "HistogramStats", "RigSimHistogramStatsV1", "", {
                count, p50_ns, p90_ns, p99_ns, p999_ns,
                max_ns,
            }),
            layout!(FaultStats, "FaultStats", "RigSimFaultStatsV1", "", {
                id, label_len, remaining_s, label,
            }),
            layout!(BudgetStats, "BudgetStats", "RigSimBudgetStatsV1", "", {
                histogram, _reserved, quantile, limit_ns,
            }),
            layout!(CanCounters, "CanCounters", "RigSimCanStatsV1", "", {
                sent, received, dropped_queue_full, dropped_no_buffer,
                dropped_interface_down, dropped_other, dropped_unencodable,
                received_dropped_queue_full, reopened,
            }),
            layout!(StatsMessage, "StatsMessage", "RigSimStatsV1", "stats", {
                sequence, wall_time_ns, ticks, sim_time_s,
                rate_hz, interval_ticks,
                since_start, last_interval,
                overruns, catch_up_steps, skipped_periods,
                commands_applied, commands_rejected_ipc,
                commands_rejected_can,
                samples_published, samples_publish_errors,
                can, speed_m_s, setpoint_m_s, rotor_rad_s,
                flags, cpu, faults_active, budgets_active,
                faults, wakeup_buckets,
                budgets,
            }),
            layout!(RxMessageStats, "RxMessageStats", "RigSimRxMessageStatsV1", "", {
                name, name_len, flags, cycle_ns, tolerance_ns, timeout_ns,
                misses, timeouts, e2e, since_start, last_interval,
            }),
            layout!(ReactionStats, "ReactionStats", "RigSimReactionStatsV1", "", {
                name, name_len, flags, within_ns, triggers, answered, unanswered,
                since_start, last_interval,
            }),
            layout!(RxStatsMessage, "RxStatsMessage", "RigSimRxStatsV1", "rx", {
                sequence, wall_time_ns, ticks, sim_time_s,
                messages_active, reactions_active, values_dropped,
                messages, reactions,
            }),
        ],
    }
}

/// The plain-text table `rig-sim ipc layout` prints.
pub fn table(l: &Layouts) -> String {
    let mut out = format!("payload layout version {}\n", l.layout_version);
    for t in &l.types {
        let service = match t.service {
            "" => "nested".to_string(),
            s => format!("rig-sim/<instance>/{s}"),
        };
        out += &format!(
            "\n{} ({}): {} bytes, align {}, {}\n",
            t.name, t.type_name, t.size, t.align, service
        );
        out += &format!(
            "  {:>5}  {:>5}  {:<18} {}\n",
            "off", "size", "type", "field"
        );
        for f in &t.fields {
            let ty = match f.count {
                1 => f.ty.to_string(),
                n => format!("{}[{n}]", f.ty),
            };
            out += &format!("  {:>5}  {:>5}  {:<18} {}\n", f.offset, f.size, ty, f.name);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every byte of every payload belongs to exactly one listed field (none left out, no
    /// padding the clients would have to guess), and each field's size is its type's.
    #[test]
    fn the_fields_tile_each_payload() {
        let l = all();
        let size_of_type = |ty: &str| -> usize {
            match ty {
                "u8" => 1,
                "u32" | "i32" => 4,
                "u64" | "f64" => 8,
                other => l.types.iter().find(|t| t.name == other).unwrap().size,
            }
        };
        for t in &l.types {
            let mut at = 0;
            for f in &t.fields {
                assert_eq!(f.offset, at, "{}.{}", t.name, f.name);
                assert_eq!(
                    f.size,
                    size_of_type(f.ty) * f.count,
                    "{}.{}",
                    t.name,
                    f.name
                );
                at += f.size;
            }
            assert_eq!(at, t.size, "{}: fields end before the struct", t.name);
        }
    }
}
