//! `rig-sim run`: the real-time daemon. [`run`] is the list of [`phases`] (plan, open, start,
//! run, stop) and the report on every exit; the loop's own thread is [`loop_thread`].

pub mod budget;
pub mod device_stats;
pub mod histograms;
pub mod player;
pub mod report;
pub mod rx_report;
pub mod stats;
pub mod tick;

mod loop_thread;
pub mod phases;
pub mod plan;

pub use plan::limits;

use crate::can::io::{self as can_io, CanLink};
use crate::can::plan::CanPlan;
use crate::config::{CanConfig, RigConfig};
use crate::model::RigModel;
use crate::model::rig::Setup;
use crate::os::clock::ClockKind;
use crate::os::realtime::{self, RtStatus};
use crate::scenario::Scenario;
use crate::telemetry::Counters;
use anyhow::{Context, bail};
use budget::Budget;
use loop_thread::{LoopOutputs, LoopResult, ThreadOptions, loop_thread};
use phases::{StoppedDuringStartUp, started_up_so_far};
use report::{IpcSummary, Report};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Instant, SystemTime};
use tick::NoObserver;

/// Where CAN comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CanChoice {
    Off,
    /// The config's interface: used when it can be opened, else a warning and iceoryx2 only.
    IfAvailable(String),
    /// `--can IFACE`: it must open, or the daemon does not start.
    Required(String),
}

pub struct RunOptions {
    pub config: RigConfig,
    pub model: RigModel,
    pub setup: Setup,
    pub clock: ClockKind,
    pub duration_s: Option<f64>,
    pub strict_rt: bool,
    pub can: CanChoice,
    pub instance: String,
    /// The roller already runs at this speed at t = 0 (the setpoint too).
    pub initial_speed_m_s: f64,
    pub initial_kick_y_m: f64,
    pub budgets: Vec<Budget>,
    pub scenario: Option<Scenario>,
    /// `--record DIR`.
    pub record: Option<PathBuf>,
    /// What the recording writes (`--record-format`).
    pub record_formats: Vec<crate::record::Format>,
    /// `--hold`: lockstep, paused at t = 0 until the control service's `step`, `advance` or
    /// `run`.
    pub hold: bool,
}

/// Stack for the loop thread, all touched before the first tick.
const RT_STACK_BYTES: usize = 1 << 20;
const PREFAULT_STACK_BYTES: usize = 256 * 1024;
/// As-fast-as-possible lockstep wakes the publisher and CAN threads this often (ticks).
const LOCKSTEP_WAKE_EVERY_TICKS: u64 = 64;
/// The loop thread's real-time pool (TLSF): iceoryx2's per-loan state is 48 bytes, freed
/// within the tick; the rest is room for the connection state of subscribers that join
/// mid-run.
pub(crate) const RT_POOL_BYTES: usize = 4 << 20;

/// Runs until `--duration`, a signal (`stop` set) or a fatal error, and always returns a report.
/// The error, if any, is returned beside it so the caller prints the report first.
pub fn run(opts: RunOptions, stop: Arc<AtomicBool>) -> (Report, Option<anyhow::Error>) {
    let started = SystemTime::now();
    let wall = Instant::now();
    let rate_hz = opts.config.realtime.rate_hz;
    let mut report = Report {
        rate_hz,
        clock: match opts.clock {
            ClockKind::Wall => "wall".into(),
            ClockKind::Virtual { time_scale } => format!("virtual x{time_scale}"),
        },
        step_s: 1.0 / rate_hz,
        substeps: 0,
        substep_bands: Vec::new(),
        started,
        wall: Default::default(),
        exit: String::new(),
        counters: Counters::default(),
        histograms: Default::default(),
        can: None,
        can_messages: Vec::new(),
        rx_supervision: Vec::new(),
        reactions: Vec::new(),
        ipc: IpcSummary::default(),
        realtime: RtStatus::default(),
        scenario: opts.scenario.as_ref().map(|s| s.name.clone()),
        faults: Default::default(),
        record: None,
        plant: report::PlantSummary {
            model: opts.model.plant.contact().describe(),
            nadal_limit: opts.config.flange_climb().map(|c| c.nadal_limit),
            flange_climb_window_m: opts.config.flange_climb().map(|c| c.window_m),
            wheel_load_transfer: opts.config.contact.wheel_load_transfer,
            ..Default::default()
        },
    };
    let result = run_inner(&opts, &stop, &mut report);
    report.wall = wall.elapsed();
    let error = match result {
        Err(e) if e.is::<StoppedDuringStartUp>() => {
            report.exit = "signal during start-up".into();
            None
        }
        Ok(()) if stop.load(std::sync::atomic::Ordering::Relaxed) => {
            report.exit = "signal".into();
            None
        }
        Ok(()) => {
            report.exit = "duration".into();
            None
        }
        Err(e) => {
            // One line: the cause's first (a list of mapping errors follows its colon).
            let text = format!("{e:#}");
            let first = text.lines().next().unwrap_or("").trim_end_matches(':');
            report.exit = format!("error: {first}");
            Some(e)
        }
    };
    (report, error)
}

/// The phases (see [`phases`]): plan, open, start, run, stop.
fn run_inner(opts: &RunOptions, stop: &Arc<AtomicBool>, report: &mut Report) -> anyhow::Result<()> {
    started_up_so_far(stop)?;
    let plan = phases::plan(opts)?;
    report.substeps = plan.substeps;
    report.substep_bands = plan.bands.bands().collect();
    started_up_so_far(stop)?;
    let mut ports = phases::open(opts, &plan)?;
    started_up_so_far(stop)?;
    let threads = phases::start(opts, &plan, &mut ports)?;
    started_up_so_far(stop)?;
    let result = run_loop(opts, plan, &mut ports, &threads, stop)?;
    let published = result.published.clone();
    let error = result.into_report(report);
    phases::stop(opts, threads, ports, &published, report);
    error.map_or(Ok(()), Err)
}

/// Phase 4: the loop thread, until the duration, a signal or a fatal error.
fn run_loop(
    opts: &RunOptions,
    plan: phases::Plan,
    ports: &mut phases::Ports,
    threads: &phases::Threads,
    stop: &Arc<AtomicBool>,
) -> anyhow::Result<LoopResult> {
    let c = &opts.config;
    let thread_opts = ThreadOptions {
        cpu: c.realtime.cpu,
        priority: c.realtime.priority,
        strict_rt: opts.strict_rt,
        instance: opts.instance.clone(),
        clock: opts.clock,
        subscriber_buffer: c.iceoryx2.subscriber_buffer,
        tick_event: c.iceoryx2.tick_event,
    };
    let rt = std::mem::take(&mut ports.rt);
    let (link, recorder) = (ports.link.as_ref(), ports.recorder.as_ref());
    std::thread::scope(|scope| {
        std::thread::Builder::new()
            .name("rig-sim-rt".into())
            .stack_size(RT_STACK_BYTES)
            .spawn_scoped(scope, || {
                let out = LoopOutputs {
                    handoff: threads.handoff.as_ref(),
                    can: link,
                    ctl: &threads.ctl_link,
                    record: recorder,
                    stats: &threads.stats_link,
                };
                let phases::Plan {
                    can,
                    settings,
                    rig,
                    player,
                    ..
                } = plan;
                loop_thread(
                    rig,
                    player,
                    can,
                    settings,
                    thread_opts,
                    out,
                    stop,
                    rt,
                    &mut NoObserver,
                )
            })
            .context("cannot start the real-time thread")?
            .join()
            .map_err(|_| anyhow::anyhow!("the real-time thread panicked"))
    })
}

/// The configuration's CAN plan, checked: every error refuses the start (all of them named),
/// warnings are printed; a bus fault of the scenario must name a message the plan sends.
fn can_plan(opts: &RunOptions) -> anyhow::Result<CanPlan> {
    let c = &opts.config;
    let compiled = plan::can_plan(c).map_err(anyhow::Error::msg)?;
    for w in &compiled.warnings {
        eprintln!("rig-sim: CAN warning: {w}");
    }
    if !compiled.errors.is_empty() {
        bail!(
            "the CAN mapping has {} error(s) (`rig-sim can check` shows the whole plan):\n  {}",
            compiled.errors.len(),
            compiled.errors.join("\n  ")
        );
    }
    Ok(compiled.plan)
}

/// A scenario's bus faults must name frames the plan sends and need a bus (`can_off` says
/// why there is none); the first that cannot act is named with its line.
fn check_bus_faults(
    s: &crate::scenario::Scenario,
    plan: &CanPlan,
    can_off: Option<&str>,
) -> anyhow::Result<()> {
    for a in &s.actions {
        let crate::scenario::Action::FaultOn {
            fault: crate::faults::Fault::Bus { frame, .. },
            ..
        } = &a.action
        else {
            continue;
        };
        if let crate::faults::FrameSel::Named(n) = frame
            && !plan.has_sent(n)
        {
            bail!(
                "scenario `{}` line {}: a bus fault on {n}, which is not among the frames the daemon sends ({})",
                s.name,
                a.line,
                plan.sent_names().join(", ")
            );
        }
        if let Some(why) = can_off {
            bail!(
                "scenario `{}` line {}: a bus fault, but CAN is off ({why}): there are no frames to fault",
                s.name,
                a.line
            );
        }
    }
    Ok(())
}

/// Opens the CAN link; its I/O thread stays on a CPU other than `rt_cpu` (the loop's) where it can.
fn open_can(
    choice: &CanChoice,
    c: &CanConfig,
    plan: &CanPlan,
    rt_cpu: usize,
) -> anyhow::Result<Option<CanLink>> {
    let start = |iface: &str| -> Result<CanLink, String> {
        if plan.fd && can_io::takes_fd(iface) == Some(false) {
            return Err(format!(
                "the DBC has CAN FD messages and {iface} takes classic frames only (MTU 16): \
                 `ip link set {iface} mtu 72`"
            ));
        }
        can_io::start(
            iface,
            c.tx_queue_frames,
            c.write_from_loop,
            &plan.filters,
            realtime::helper_cpu(rt_cpu),
        )
    };
    match choice {
        CanChoice::Off => Ok(None),
        CanChoice::Required(iface) => start(iface)
            .map(Some)
            .map_err(|e| anyhow::anyhow!("--can {iface}: {e}")),
        CanChoice::IfAvailable(iface) => match start(iface) {
            Ok(l) => Ok(Some(l)),
            Err(e) => {
                eprintln!(
                    "rig-sim: warning: {e}; running on iceoryx2 only (--no-can silences this)"
                );
                Ok(None)
            }
        },
    }
}

fn unix_time_us() -> u64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}
