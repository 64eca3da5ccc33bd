//! The payloads' memory layouts as data: every field's offset, size and type, taken from the
//! Rust types themselves (`offset_of!`, `size_of`). `rig-sim ipc layout [--json]` prints it,
//! and the client kit's Python and C layouts are checked against it.

use crate::ctl::payload::{ControlRequest, ControlResponse};
use crate::ipc::payload::{CommandMessage, StateSample};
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
}

fn field_size<T, F>(_: fn(&T) -> &F) -> usize {
    size_of::<F>()
}

macro_rules! layout {
    ($t:ty, $name:literal, $tn:literal, $service:literal,
     { $($f:ident : $ty:literal $(* $n:literal)?),* $(,)? }) => {
        Layout {
            name: $name,
            type_name: $tn,
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            service: $service,
            fields: vec![$(Field {
                name: stringify!($f),
                offset: offset_of!($t, $f),
                size: field_size::<$t, _>(|s| &s.$f),
                ty: $ty,
                count: 1 $(* 0 + $n)?,
            }),*],
        }
    };
}

pub fn all() -> Layouts {
    Layouts {
        layout_version: LAYOUT_VERSION,
        types: vec![
            layout!(StateSample, "StateSample", "RigSimStateSampleV1", "state", {
                sequence: "u64", sim_time_s: "f64", wall_time_ns: "u64", overruns: "u64",
                encoder_count: "u32", laser_counts: "i32", flags: "u32", _reserved: "u32",
                roller_speed_m_s: "f64", roller_setpoint_m_s: "f64", roller_angle_rad: "f64",
                laser_y_m: "f64", gimbal_xi_rad: "f64", rotor_rad_s: "f64", state: "f64" * 6,
            }),
            layout!(CommandMessage, "CommandMessage", "RigSimCommandV1", "command", {
                kind: "u32", _reserved: "u32", a: "f64", b: "f64",
            }),
            layout!(ControlRequest, "ControlRequest", "RigSimControlRequestV1", "control", {
                len: "u32", text: "u8" * 252,
            }),
            layout!(ControlResponse, "ControlResponse", "RigSimControlResponseV1", "control", {
                status: "u32", len: "u32", text: "u8" * 4088,
            }),
            layout!(HistogramStats, "HistogramStats", "RigSimHistogramStatsV1", "", {
                count: "u64", p50_ns: "u64", p90_ns: "u64", p99_ns: "u64", p999_ns: "u64",
                max_ns: "u64",
            }),
            layout!(FaultStats, "FaultStats", "RigSimFaultStatsV1", "", {
                id: "u32", label_len: "u32", remaining_s: "f64", label: "u8" * 24,
            }),
            layout!(BudgetStats, "BudgetStats", "RigSimBudgetStatsV1", "", {
                histogram: "u32", _reserved: "u32", quantile: "f64", limit_ns: "u64",
            }),
            layout!(CanCounters, "CanCounters", "RigSimCanStatsV1", "", {
                sent: "u64", received: "u64", dropped_queue_full: "u64", dropped_no_buffer: "u64",
                dropped_interface_down: "u64", dropped_other: "u64", dropped_unencodable: "u64",
                received_dropped_queue_full: "u64", reopened: "u64",
            }),
            layout!(StatsMessage, "StatsMessage", "RigSimStatsV1", "stats", {
                sequence: "u64", wall_time_ns: "u64", ticks: "u64", sim_time_s: "f64",
                rate_hz: "f64", interval_ticks: "u64",
                since_start: "HistogramStats" * 4, last_interval: "HistogramStats" * 4,
                overruns: "u64", catch_up_steps: "u64", skipped_periods: "u64",
                commands_applied: "u64", commands_rejected_ipc: "u64",
                commands_rejected_can: "u64" * 4,
                samples_published: "u64", samples_publish_errors: "u64",
                can: "CanCounters", speed_m_s: "f64", setpoint_m_s: "f64", rotor_rad_s: "f64",
                flags: "u32", cpu: "i32", faults_active: "u32", budgets_active: "u32",
                faults: "FaultStats" * 16, wakeup_buckets: "u64" * 128,
                budgets: "BudgetStats" * 8,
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
