//! The jitter report: printed on every exit, and optionally written as JSON and as an
//! HdrHistogram interval log.

use super::budget::Failure;
use super::histograms::{Histograms, Summary};
use crate::can::Reject;
use crate::can::io::CanStats;
use crate::os::realtime::RtStatus;
use crate::telemetry::{Counters, FaultCounts};
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::Ordering::Relaxed;
use std::time::{Duration, SystemTime};

/// The bus counters at the end of the run.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CanSummary {
    pub interface: String,
    pub sent: u64,
    pub received: u64,
    pub dropped_queue_full: u64,
    pub dropped_no_buffer: u64,
    pub dropped_interface_down: u64,
    pub dropped_other: u64,
    pub dropped_unencodable: u64,
    pub received_dropped_queue_full: u64,
    /// All four kinds together (as the STATUS frame's flag counts them).
    pub dropped: u64,
    pub reopened: u64,
    pub last_errno: i32,
}

impl CanSummary {
    pub fn of(interface: &str, s: &CanStats) -> Self {
        Self {
            interface: interface.to_owned(),
            sent: s.sent.load(Relaxed),
            received: s.received.load(Relaxed),
            dropped_queue_full: s.dropped_queue_full.load(Relaxed),
            dropped_no_buffer: s.dropped_no_buffer.load(Relaxed),
            dropped_interface_down: s.dropped_interface_down.load(Relaxed),
            dropped_other: s.dropped_other.load(Relaxed),
            dropped_unencodable: s.dropped_unencodable.load(Relaxed),
            received_dropped_queue_full: s.received_dropped_queue_full.load(Relaxed),
            dropped: s.dropped(),
            reopened: s.reopened.load(Relaxed),
            last_errno: s.last_errno.load(Relaxed),
        }
    }
}

/// One mapped message's counters at the end of the run.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct MessageCounts {
    pub name: String,
    pub id: String,
    pub direction: &'static str,
    /// Sent: frames encoded (before bus faults); received: frames of this ID taken.
    pub frames: u64,
    /// Sent: values clipped to their signal's range.
    pub clipped: u64,
    /// Received: frames applied, held back (valid, while a timed-out message recovers), and
    /// rejected by reason.
    pub applied: u64,
    pub held_back: u64,
    pub rejected: serde_json::Map<String, Value>,
    /// AUTOSAR E2E: the profile, and a received message's frames by receive status.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub e2e: Option<Value>,
}

impl MessageCounts {
    pub fn of(plan: &crate::can::plan::CanPlan) -> Vec<Self> {
        let id = |i: &crate::can::plan::Identity| {
            if i.extended {
                format!("0x{:08X}", i.id)
            } else {
                format!("0x{:03X}", i.id)
            }
        };
        let tx = plan.tx.iter().map(|m| Self {
            name: m.identity.name.clone(),
            id: id(&m.identity),
            direction: "sent",
            frames: m.encoded,
            clipped: m.clipped,
            applied: 0,
            held_back: 0,
            rejected: Default::default(),
            e2e: m
                .e2e
                .as_ref()
                .map(|p| json!({ "profile": super::rx_report::profile_name(p) })),
        });
        let rx = plan.rx.iter().map(|m| Self {
            name: m.identity.name.clone(),
            id: id(&m.identity),
            direction: "received",
            frames: m.received,
            clipped: 0,
            applied: m.applied,
            held_back: m.held_back,
            rejected: Reject::ALL
                .iter()
                .zip(m.rejected)
                .map(|(r, n)| (r.name().to_owned(), json!(n)))
                .collect(),
            e2e: m
                .e2e
                .as_ref()
                .map(|c| super::rx_report::e2e_json(&c.profile, &m.e2e_status)),
        });
        tx.chain(rx).collect()
    }
}

/// The loop's iceoryx2 publisher's counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct IpcSummary {
    pub published: u64,
    /// Always 0 since the loop publishes itself (no queue to a publisher thread to overflow);
    /// kept for readers of the report.
    pub dropped: u64,
    pub errors: u64,
}

impl IpcSummary {
    pub fn of(s: &crate::ipc::publisher::PublishStats) -> Self {
        Self {
            published: s.published.load(Relaxed),
            dropped: 0,
            errors: s.errors.load(Relaxed),
        }
    }
}

/// `--record`'s counters at the end of the run.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RecordSummary {
    pub dir: String,
    pub frames: u64,
    pub samples: u64,
    /// Records some file lacks: those the full queue refused (`lost_in_queue`) and the most
    /// any one file lacks after its write errors (`files`). 0 only when every file holds
    /// everything the run handed the recorder.
    pub lost: u64,
    /// Records the full queue refused (wall clock only): no file has them.
    pub lost_in_queue: u64,
    pub sequence_gaps: u64,
    pub write_errors: u64,
    /// Each file that saw a write error: what it lacks (samples by sequence range).
    pub files: Vec<crate::record::loss::FileLoss>,
    /// What `--record-format` wrote (csv, mcap).
    pub formats: Vec<String>,
    /// The recorder thread's CPU time, s.
    pub cpu_s: f64,
    /// Scenario and ctl actions and fault ends the recorder was handed (written as the MCAP
    /// file's `/rig/events` when mcap is a format).
    pub events: u64,
    /// Statistics messages the recorder was handed (the MCAP file's `/rig/stats`), and those
    /// its full queue refused.
    pub statistics: u64,
    pub statistics_lost: u64,
}

impl RecordSummary {
    pub fn of(
        dir: &Path,
        s: &crate::record::RecordStats,
        formats: &[crate::record::Format],
    ) -> Self {
        let files = s.files.lock().map(|f| f.clone()).unwrap_or_default();
        let lost_in_queue = s.lost.load(Relaxed);
        let in_files = files
            .iter()
            .map(|f| f.samples_missing + f.frames_missing + f.other_missing)
            .max()
            .unwrap_or(0);
        Self {
            formats: formats.iter().map(|f| f.name().to_string()).collect(),
            cpu_s: s.cpu_ns.load(Relaxed) as f64 * 1e-9,
            dir: dir.display().to_string(),
            frames: s.frames.load(Relaxed),
            samples: s.samples.load(Relaxed),
            lost: lost_in_queue + in_files,
            lost_in_queue,
            files,
            sequence_gaps: s.sequence_gaps.load(Relaxed),
            write_errors: s.write_errors.load(Relaxed),
            events: s.events.load(Relaxed),
            statistics: s.statistics.load(Relaxed),
            statistics_lost: s.statistics_lost.load(Relaxed),
        }
    }
}

/// The plant the run played and what its guard did.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PlantSummary {
    /// The plant's terms, e.g. "flange contact and creep saturation, end stops".
    pub model: String,
    /// Trips of the plant guard.
    pub faults: u64,
    /// The first trip: when, and why.
    pub first_fault: Option<crate::rig::Trip>,
    /// Whether the guard was still tripped when the run ended.
    pub fault_at_end: bool,
    /// Valid commands the rig refused (a kick beyond a stop; speed or kick while tripped).
    pub commands_refused: u64,
    /// Nadal's Y/Q limit of the flange contact (None with the flange off).
    pub nadal_limit: Option<f64>,
    /// The run's peak Y/Q of any one tick (an instantaneous index) ...
    pub peak_flange_y_over_q: f64,
    /// ... the rises of the windowed Y/Q over the limit ("flange-climb risk" events) ...
    pub flange_climb_events: u64,
    /// ... the peak of Y/Q averaged over `flange_climb_window_m` of roller travel ...
    pub peak_windowed_flange_y_over_q: f64,
    pub flange_climb_window_m: Option<f64>,
    /// ... and the rises of one tick's Y/Q over the limit.
    pub instantaneous_flange_climb_rises: u64,
    /// Q includes the flange force's load transfer `Y r0 / (2 d0)`.
    pub wheel_load_transfer: bool,
}

pub struct Report {
    pub rate_hz: f64,
    pub clock: String,
    pub step_s: f64,
    pub substeps: u32,
    /// `(lower edge m/s, substeps)` of each speed band of the plan.
    pub substep_bands: Vec<(f64, u32)>,
    pub started: SystemTime,
    pub wall: Duration,
    /// Why the run ended: "duration", "signal" or "error: ...".
    pub exit: String,
    pub counters: Counters,
    pub histograms: Histograms,
    pub can: Option<CanSummary>,
    /// Per mapped message (the DBC's names).
    pub can_messages: Vec<MessageCounts>,
    /// The supervised received messages (the device under test's timing).
    pub rx_supervision: Vec<super::rx_report::RxSupervision>,
    /// The reaction latencies measured (`[reaction.NAME]`).
    pub reactions: Vec<super::rx_report::ReactionReport>,
    pub ipc: IpcSummary,
    pub realtime: RtStatus,
    /// The scenario's name, if one ran.
    pub scenario: Option<String>,
    pub faults: FaultCounts,
    pub record: Option<RecordSummary>,
    pub plant: PlantSummary,
}

/// The process's peak resident set (VmHWM) in KiB, from /proc/self/status.
pub fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

impl Report {
    pub fn sim_time_s(&self) -> f64 {
        self.counters.ticks as f64 * self.step_s
    }

    /// Simulated seconds per wall second of the loop itself (start-up and shutdown excluded).
    pub fn real_time_factor(&self) -> f64 {
        self.sim_time_s() / (self.counters.loop_wall_ns as f64 * 1e-9).max(1e-9)
    }

    pub fn table(&self) -> String {
        let mut out = String::new();
        let c = &self.counters;
        let _ = writeln!(
            out,
            "rig-sim report: {} ticks at {} Hz ({} clock), {:.3} s simulated in {:.3} s of loop ({:.0}x real time), {:.3} s wall in all; exit: {}",
            c.ticks,
            self.rate_hz,
            self.clock,
            self.sim_time_s(),
            c.loop_wall_ns as f64 * 1e-9,
            self.real_time_factor(),
            self.wall.as_secs_f64(),
            self.exit
        );
        let _ = writeln!(
            out,
            "overruns {}, catch-up steps {}, skipped periods {}; commands applied {}, rejected {} (iceoryx2 {}, CAN {})",
            c.overruns,
            c.catch_up_steps,
            c.skipped_periods,
            c.commands_applied,
            c.commands_rejected_ipc + c.rejected_can(),
            c.commands_rejected_ipc,
            c.rejected_can()
        );
        let _ = writeln!(
            out,
            "{:<16}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}",
            "histogram [us]", "count", "p50", "p90", "p99", "p99.9", "max"
        );
        for (name, h) in self.histograms.all() {
            let s = Summary::of(h);
            let _ = writeln!(
                out,
                "{:<16}{:>10}{:>10.1}{:>10.1}{:>10.1}{:>10.1}{:>10.1}",
                name, s.count, s.p50_us, s.p90_us, s.p99_us, s.p999_us, s.max_us
            );
        }
        match &self.can {
            Some(can) => {
                let _ = writeln!(
                    out,
                    "CAN {}: sent {}, received {} ({} lost to a full queue), dropped {} (queue full {}, no buffer {}, interface down {}, other {}, unencodable {}), reopened {}, rejected {}",
                    can.interface,
                    can.sent,
                    can.received,
                    can.received_dropped_queue_full,
                    can.dropped,
                    can.dropped_queue_full,
                    can.dropped_no_buffer,
                    can.dropped_interface_down,
                    can.dropped_other,
                    can.dropped_unencodable,
                    can.reopened,
                    c.rejected_can()
                );
                for m in &self.can_messages {
                    let detail = match m.direction {
                        "sent" => format!("{} encoded, {} values clipped", m.frames, m.clipped),
                        _ => {
                            let rejected: Vec<String> = m
                                .rejected
                                .iter()
                                .filter(|(_, n)| n.as_u64() != Some(0))
                                .map(|(r, n)| format!("{r} {n}"))
                                .collect();
                            format!(
                                "{} received, {} applied{}{}",
                                m.frames,
                                m.applied,
                                if m.held_back > 0 {
                                    format!(", {} held back", m.held_back)
                                } else {
                                    String::new()
                                },
                                if rejected.is_empty() {
                                    String::new()
                                } else {
                                    format!(", rejected: {}", rejected.join(", "))
                                }
                            )
                        }
                    };
                    let _ = writeln!(out, "  {} {} {}: {detail}", m.direction, m.name, m.id);
                }
                for s in &self.rx_supervision {
                    let _ = writeln!(out, "{}", s.line());
                }
                for r in &self.reactions {
                    let _ = writeln!(out, "{}", r.line());
                }
            }
            None => {
                let _ = writeln!(out, "CAN: off");
            }
        }
        let _ = writeln!(
            out,
            "iceoryx2: published {}, dropped {}, errors {}",
            self.ipc.published, self.ipc.dropped, self.ipc.errors
        );
        let p = &self.plant;
        let _ = writeln!(
            out,
            "plant: {}; plant faults {}{}; commands refused by the rig {}, scenario actions refused {}",
            p.model,
            p.faults,
            match &p.first_fault {
                Some(t) => format!(
                    " (PLANT FAULT at {:.3} s: {}; the roller brought to rest{})",
                    t.sim_time_s,
                    t.breach.describe(),
                    if p.fault_at_end {
                        ", still tripped at the end"
                    } else {
                        ""
                    }
                ),
                None => String::new(),
            },
            p.commands_refused,
            self.faults.actions_refused
        );
        if let Some(limit) = p.nadal_limit {
            let _ = writeln!(
                out,
                "flange contact: Y/Q over {} m of travel peak {:.3} against Nadal's limit {:.3}; flange-climb risk events {}; instantaneous peak Y/Q {:.3} (one tick, {} rises over the limit){}",
                p.flange_climb_window_m.unwrap_or(f64::NAN),
                p.peak_windowed_flange_y_over_q,
                limit,
                p.flange_climb_events,
                p.peak_flange_y_over_q,
                p.instantaneous_flange_climb_rises,
                if p.wheel_load_transfer {
                    "; Q with the load transfer"
                } else {
                    ""
                }
            );
        }
        if let Some(name) = &self.scenario {
            let _ = writeln!(out, "scenario: {name}");
        }
        let f = &self.faults;
        if *f != FaultCounts::default() {
            let _ = writeln!(
                out,
                "scenario actions {}, ctl actions {}; faults: frames dropped {}, suppressed {}, delayed {} (delay overflow {}), unheard while bus-off {}, refused {}",
                f.scenario_actions,
                f.ctl_actions,
                f.frames_dropped,
                f.frames_suppressed,
                f.frames_delayed,
                f.delay_overflow,
                f.received_while_bus_off,
                f.faults_refused
            );
        }
        if let Some(r) = &self.record {
            let _ = writeln!(
                out,
                "recorded to {}: {} frames, {} samples, lost {}, sequence gaps {}, write errors {}",
                r.dir, r.frames, r.samples, r.lost, r.sequence_gaps, r.write_errors
            );
            for f in &r.files {
                let _ = writeln!(out, "  {}", f.text());
            }
            let _ = writeln!(
                out,
                "recorder: {} ({:.3} s of CPU), {} events, {} statistics messages",
                r.formats.join(", "),
                r.cpu_s,
                r.events,
                r.statistics
            );
        }
        let _ = writeln!(
            out,
            "peak RSS: {} KiB",
            peak_rss_kib().map_or("?".into(), |k| k.to_string())
        );
        let _ = write!(out, "real-time: {}", self.realtime);
        out
    }

    pub fn json(&self) -> Value {
        let c = &self.counters;
        let rejected_by_reason: serde_json::Map<String, Value> = Reject::ALL
            .iter()
            .zip(c.commands_rejected_can)
            .map(|(r, n)| (r.name().to_owned(), json!(n)))
            .collect();
        let can = match &self.can {
            Some(s) => json!({
                "enabled": true,
                "interface": s.interface,
                "sent": s.sent,
                "received": s.received,
                "dropped": s.dropped,
                "dropped_queue_full": s.dropped_queue_full,
                "dropped_no_buffer": s.dropped_no_buffer,
                "dropped_interface_down": s.dropped_interface_down,
                "dropped_other": s.dropped_other,
                "dropped_unencodable": s.dropped_unencodable,
                "received_dropped_queue_full": s.received_dropped_queue_full,
                "reopened": s.reopened,
                "last_error": (s.last_errno != 0)
                    .then(|| std::io::Error::from_raw_os_error(s.last_errno).to_string()),
                "rejected": c.rejected_can(),
                "rejected_by_reason": rejected_by_reason,
                "messages": self.can_messages,
                "supervision": self.rx_supervision.iter().map(|s| s.json()).collect::<Vec<_>>(),
                "reactions": self.reactions.iter().map(|r| r.json()).collect::<Vec<_>>(),
            }),
            None => json!({
                "enabled": false, "sent": 0, "received": 0, "dropped": 0, "rejected": 0,
            }),
        };
        let mut v = json!({
            "ticks": c.ticks,
            "overruns": c.overruns,
            "can": can,
            "catch_up_steps": c.catch_up_steps,
            "skipped_periods": c.skipped_periods,
            "commands_applied": c.commands_applied,
            "commands_rejected_ipc": c.commands_rejected_ipc,
            "ipc": self.ipc,
            "rate_hz": self.rate_hz,
            "clock": self.clock,
            "substeps": self.substeps,
            "substep_bands": self.substep_bands.iter()
                .map(|&(from_m_s, substeps)| serde_json::json!({"from_m_s": from_m_s, "substeps": substeps}))
                .collect::<Vec<_>>(),
            "sim_time_s": self.sim_time_s(),
            "wall_time_s": self.wall.as_secs_f64(),
            "loop_wall_time_s": c.loop_wall_ns as f64 * 1e-9,
            "real_time_factor": self.real_time_factor(),
            "exit": self.exit,
            "peak_rss_kib": peak_rss_kib(),
            "realtime": self.realtime,
            "scenario": self.scenario,
            "faults": self.faults,
            "record": self.record,
            "plant": self.plant,
        });
        for (name, h) in self.histograms.all() {
            v[name] = serde_json::to_value(Summary::of(h)).expect("plain numbers");
        }
        v
    }

    /// One interval per histogram covering the whole run, tagged with its name.
    pub fn write_hlog(&self, path: &Path) -> anyhow::Result<()> {
        let mut file = std::io::BufWriter::new(std::fs::File::create(path)?);
        let mut serializer = V2DeflateSerializer::new();
        let mut log = IntervalLogWriterBuilder::new()
            .add_comment("rig-sim jitter histograms, values in ns, compressed V2 encoding as HdrHistogram's log tools expect")
            .with_start_time(self.started)
            .with_base_time(self.started)
            .begin_log_with(&mut file, &mut serializer)?;
        for (name, h) in self.histograms.all() {
            log.write_histogram(h, Duration::ZERO, self.wall, Tag::new(name))
                .map_err(|e| anyhow::anyhow!("writing {name} to {}: {e:?}", path.display()))?;
        }
        drop(log);
        std::io::Write::flush(&mut file)?;
        Ok(())
    }
}

pub fn print_failures(failures: &[Failure]) {
    for f in failures {
        eprintln!("rig-sim: {f}");
    }
}
