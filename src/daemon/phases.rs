//! The daemon's start-up and shut-down as phases, each a function whose result owns what the
//! phase made, so the next phase (and a reader) sees what is held:
//!
//! 1. [`plan`]: everything that can be refused before any resource is taken: the CPU, the
//!    substeps, the CAN plan, the budgets' names, the rig with its initial kick, the scenario's
//!    player ([`Plan`]);
//! 2. [`open`]: the ports: stale iceoryx2 resources removed, CAN opened (with its I/O thread),
//!    the scenario's bus faults checked against it, memory locked and `cpu_dma_latency` held on
//!    the wall clock, the recorder's files (with its writer thread) ([`Ports`]);
//! 3. [`start`]: the threads, in this order: the control server, the real-time pool, the
//!    lockstep publisher, the statistics thread ([`Threads`]), their set-ups side by side;
//! 4. run: the loop thread, until the duration, a signal or a fatal error (`super::run_loop`);
//! 5. [`stop`]: the threads in the reverse order of their start, then the ports (the recorder's
//!    files flushed, CAN closed), each one's counters into the report.
//!
//! A signal between two phases ends the start-up there ([`started_up_so_far`]); whatever the
//! exit, the report is written by the caller.

use super::player::Player;
use super::report::{CanSummary, IpcSummary, RecordSummary, Report};
use super::stats::{self, StatsLink, StatsOptions};
use super::tick::LoopSettings;
use super::{CanChoice, RT_POOL_BYTES, RunOptions, device_stats, plan as substep};
use crate::can::io::CanLink;
use crate::can::plan::CanPlan;
use crate::ctl::link::CtlLink;
use crate::ctl::server::{self as ctl_server, ServerOptions};
use crate::integrator::SubstepBands;
use crate::ipc;
use crate::ipc::handoff::Handoff;
use crate::os::clock::ClockKind;
use crate::os::realtime::{self, RtStatus};
use crate::os::rt_alloc;
use crate::record::Recorder;
use crate::rig::{Command, Rig};
use crate::scenario::Timeline;
use crate::scenario::rules::ticks;
use crate::worker::Worker;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};

/// Set by a signal during start-up: the phases after it are not started.
#[derive(Debug)]
pub struct StoppedDuringStartUp;

impl std::fmt::Display for StoppedDuringStartUp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("stopped by a signal during start-up")
    }
}

impl std::error::Error for StoppedDuringStartUp {}

/// Between two start-up phases: a signal ends the start-up here.
pub fn started_up_so_far(stop: &AtomicBool) -> anyhow::Result<()> {
    if stop.load(Relaxed) {
        return Err(StoppedDuringStartUp.into());
    }
    Ok(())
}

/// What the plan phase decided: nothing in it holds a resource.
pub struct Plan {
    pub wall_clock: bool,
    pub substeps: u32,
    pub bands: SubstepBands,
    pub can: CanPlan,
    pub settings: LoopSettings,
    pub rig: Rig,
    pub player: Player,
}

/// Phase 1: everything that can be refused before any resource is taken.
pub fn plan(opts: &RunOptions) -> anyhow::Result<Plan> {
    let c = &opts.config;
    let wall_clock = opts.clock == ClockKind::Wall;
    if wall_clock {
        realtime::check_cpu(c.realtime.cpu).map_err(anyhow::Error::msg)?;
    }
    // (Lockstep runs the loop there too when it may; the helpers keep off it either way.)
    realtime::set_loop_cpu(c.realtime.cpu);
    let steps = substep::substeps(
        c,
        &opts.model,
        opts.setup,
        opts.initial_speed_m_s,
        opts.scenario.as_ref(),
    )?;
    eprintln!(
        "rig-sim: {} Hz, step in {}, {}, {} coefficients; plant: {} (stops: y {} m, psi {} rad, xi {} rad)",
        c.realtime.rate_hz,
        steps.bands.describe(),
        opts.setup.describe(),
        opts.model.set.name(),
        opts.model.plant.contact().describe(),
        c.stops.lateral_m,
        c.stops.yaw_rad,
        c.stops.gimbal_roll_rad
    );
    let can = super::can_plan(opts)?;
    let supervised: Vec<&str> = can
        .rx
        .iter()
        .filter(|m| m.supervisor.is_some())
        .map(|m| m.identity.name.as_str())
        .collect();
    let reactions: Vec<&str> = can.reactions.iter().map(|r| r.name.as_str()).collect();
    super::budget::check_names(&opts.budgets, &supervised, &reactions)
        .map_err(anyhow::Error::msg)?;
    let max_ticks = opts
        .duration_s
        .or(opts.scenario.as_ref().and_then(|s| s.duration_s))
        .map(|s| ticks(s, c.realtime.rate_hz));
    let settings = LoopSettings {
        period_ns: (1e9 / c.realtime.rate_hz).round() as u64,
        max_catch_up_steps: u64::from(c.realtime.max_catch_up_steps),
        max_ticks,
        limits: substep::limits(c).commands(),
        hold: opts.hold,
    };
    let mut rig = Rig::from_config(c, opts.model, opts.setup, &steps);
    rig.run_at(opts.initial_speed_m_s);
    if opts.initial_kick_y_m != 0.0 {
        rig.apply(&Command::Kick {
            y_m: opts.initial_kick_y_m,
            psi_rad: 0.0,
        })
        .map_err(|why| anyhow::anyhow!("--kick-y {}: {why}", opts.initial_kick_y_m))?;
    }
    let (actions, seed) = match &opts.scenario {
        Some(s) => {
            let about = if s.description.is_empty() {
                String::new()
            } else {
                format!(" ({})", s.description)
            };
            eprintln!(
                "rig-sim: scenario `{}`{about}: {} actions",
                s.name,
                s.actions.len()
            );
            (s.actions.clone(), s.seed)
        }
        None => (Vec::new(), 0),
    };
    Ok(Plan {
        wall_clock,
        substeps: steps.substeps,
        bands: steps.bands,
        can,
        settings,
        rig,
        player: Player::new(Timeline::new(actions), seed, c.laser.resolution_m),
    })
}

/// What the open phase holds: the bus, the real-time set-up so far, the recording.
pub struct Ports {
    pub link: Option<CanLink>,
    /// CAN off, and why (None with a bus).
    pub can_off: Option<String>,
    pub rt: RtStatus,
    /// Held open for the whole run: closing it lets the CPUs back into deep idle states.
    _dma_latency: Option<std::fs::File>,
    pub recorder: Option<Recorder>,
}

/// Phase 2: the ports.
pub fn open(opts: &RunOptions, plan: &Plan) -> anyhow::Result<Ports> {
    let c = &opts.config;
    match ipc::remove_stale_resources(&opts.instance) {
        Ok(names) if names.is_empty() => {}
        Ok(names) => eprintln!(
            "rig-sim: removed the iceoryx2 resources of {} dead node(s): {}",
            names.len(),
            names.join(", ")
        ),
        Err(e) => {
            eprintln!("rig-sim: warning: could not check for stale iceoryx2 resources: {e:#}")
        }
    }
    let link = super::open_can(&opts.can, &c.can, &plan.can, c.realtime.cpu)?;
    let can_off = match (&link, &opts.can) {
        (Some(_), _) => None,
        (None, CanChoice::Off) => Some("--no-can".to_string()),
        (None, CanChoice::IfAvailable(i) | CanChoice::Required(i)) => {
            Some(format!("{i} could not be opened"))
        }
    };
    if let Some(s) = &opts.scenario {
        super::check_bus_faults(s, &plan.can, can_off.as_deref())?;
    }
    if let Some(l) = &link {
        eprintln!("rig-sim: CAN on {}", l.interface);
    }
    let mut rt = RtStatus::default();
    let dma_latency = match plan.wall_clock {
        true => {
            realtime::lock_memory(&mut rt);
            realtime::hold_cpu_dma_latency(&mut rt)
        }
        false => None,
    };
    let recorder = match &opts.record {
        Some(dir) => {
            let iface = link
                .as_ref()
                .map_or(c.can.interface.as_str(), |l| l.interface.as_str());
            let epoch_us = if plan.wall_clock {
                super::unix_time_us()
            } else {
                0
            };
            let r = Recorder::start(
                dir,
                &crate::record::Setup {
                    interface: iface,
                    can_off: can_off.as_deref(),
                    epoch_us,
                    lossless: !plan.wall_clock,
                    rate_hz: c.realtime.rate_hz,
                    formats: &opts.record_formats,
                },
            )?;
            match &can_off {
                None => eprintln!("rig-sim: recording to {}", dir.display()),
                Some(why) => eprintln!(
                    "rig-sim: recording to {} (no CAN frames: CAN is off, {why}; see {})",
                    dir.display(),
                    crate::record::CAN_OFF
                ),
            }
            Some(r)
        }
        None => None,
    };
    Ok(Ports {
        link,
        can_off,
        rt,
        _dma_latency: dma_latency,
        recorder,
    })
}

/// What the start phase runs beside the loop.
pub struct Threads {
    pub ctl_link: Arc<CtlLink>,
    ctl: Worker,
    /// As fast as possible in lockstep, a publisher thread sends beside the loop.
    pub handoff: Option<Handoff>,
    pub stats_link: Arc<StatsLink>,
    stats: Worker,
}

/// Phase 3: the threads, in order: control server, real-time pool, lockstep publisher,
/// statistics. Each thread makes its own iceoryx2 ports; those set-ups run side by side (they
/// were most of the start-up one after the other), and are waited for in the same order, so a
/// failure is the first thread's to fail (the pool's after the control server's).
pub fn start(opts: &RunOptions, plan: &Plan, ports: &mut Ports) -> anyhow::Result<Threads> {
    let c = &opts.config;
    let ctl_link = Arc::new(CtlLink::default());
    let ctl = ctl_server::begin(
        ServerOptions {
            instance: opts.instance.clone(),
            limits: substep::limits(c),
            sent_frames: plan.can.tx.iter().map(|m| m.identity.key).collect(),
            can_off: ports.can_off.clone(),
            check_conicity: substep::conicity_check(
                c,
                &opts.model,
                opts.setup,
                opts.initial_speed_m_s,
                plan.bands,
            ),
        },
        ctl_link.clone(),
    )?;
    // (While the control server makes its ports; a failure of both is named the server's, as
    // when it was waited for before the pool.)
    let pool = match rt_alloc::is_set_up() {
        true => Ok(None),
        false => rt_alloc::set_up(RT_POOL_BYTES),
    };
    ipc::set_max_subscribers(c.iceoryx2.max_subscribers);
    let fast_lockstep =
        matches!(opts.clock, ClockKind::Virtual { time_scale } if time_scale <= 0.0);
    let handoff = match fast_lockstep {
        true => Some(Handoff::begin(
            &opts.instance,
            c.iceoryx2.subscriber_buffer,
            c.iceoryx2.tick_event,
        )?),
        false => None,
    };
    let stats_link = Arc::new(StatsLink::new(c.realtime.rate_hz));
    // The loop reads the publisher's count with each interval's snapshot (the handoff
    // thread's here; the loop's own publisher sets it when it starts).
    if let Some(h) = &handoff {
        let _ = stats_link.published.set(h.stats.clone());
    }
    let stats = stats::begin(
        StatsOptions {
            instance: opts.instance.clone(),
            rate_hz: c.realtime.rate_hz,
            wall_clock: plan.wall_clock,
            can: ports.link.as_ref().map(|l| l.stats.clone()),
            budgets: opts.budgets.clone(),
            record: ports.recorder.as_ref().map(Recorder::statistics_inbox),
            device: match &ports.link {
                Some(_) => device_stats::DeviceInfo::of(&plan.can),
                None => Default::default(),
            },
        },
        stats_link.clone(),
    )?;
    let ctl = ctl.ready()?;
    match pool {
        Ok(Some(w)) if plan.wall_clock => ports.rt.warnings.push(w),
        Ok(_) => {}
        Err(e) => anyhow::bail!("{e}"),
    }
    let handoff = handoff.map(|h| h.ready()).transpose()?;
    let stats = stats.ready()?;
    Ok(Threads {
        ctl_link,
        ctl,
        handoff,
        stats_link,
        stats,
    })
}

/// Phase 5: the threads stopped in the reverse order of their start, then the ports; each
/// one's counters go into the report. The statistics thread and the lockstep publisher are
/// told at once, so their ends (the publishers' lingers for their subscribers, their iceoryx2
/// nodes' removal) run side by side; the control server, last, answers until both are gone.
/// `published` is the loop's own publisher's count (used when there was no lockstep
/// publisher).
pub fn stop(
    opts: &RunOptions,
    threads: Threads,
    ports: Ports,
    published: &Arc<ipc::publisher::PublishStats>,
    report: &mut Report,
) {
    let Threads {
        ctl_link: _,
        ctl,
        handoff,
        stats_link: _,
        stats,
    } = threads;
    stats.ask_to_stop();
    if let Some(h) = &handoff {
        h.ask_to_stop();
    }
    drop(stats);
    match handoff {
        Some(h) => {
            let stats = h.stats.clone();
            // Dropping it publishes what is queued.
            drop(h);
            report.ipc = IpcSummary::of(&stats);
        }
        None => report.ipc = IpcSummary::of(published),
    }
    drop(ctl);
    let Ports { link, recorder, .. } = ports;
    if let Some(r) = recorder {
        let (dir, stats) = (r.dir.clone(), r.stats.clone());
        // Dropping it writes what is queued and flushes the files.
        drop(r);
        report.record = Some(RecordSummary::of(&dir, &stats, &opts.record_formats));
    }
    if let Some(l) = link {
        let (iface, stats) = (l.interface.clone(), l.stats.clone());
        drop(l);
        report.can = Some(CanSummary::of(&iface, &stats));
    }
}
