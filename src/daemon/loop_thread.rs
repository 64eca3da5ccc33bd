//! The real-time loop's thread: it enters real time (or, in lockstep, stays on one CPU),
//! opens its own iceoryx2 ports (their node belongs to this thread), owns the real-time pool,
//! runs the tick loop and hands back what it counted.

use super::tick::{LoopSettings, Observer, Ports, SampleSink, TickLoop};
use super::{
    LOCKSTEP_WAKE_EVERY_TICKS, PREFAULT_STACK_BYTES, histograms, player::Player, report, rx_report,
};
use crate::can::io::CanLink;
use crate::can::plan::CanPlan;
use crate::ctl::link::CtlLink;
use crate::daemon::report::Report;
use crate::daemon::stats::StatsLink;
use crate::ipc;
use crate::ipc::commands::CommandInbox;
use crate::ipc::handoff::Handoff;
use crate::ipc::publisher::{PublishStats, SamplePublisher};
use crate::os::clock::{Clock, ClockKind};
use crate::os::realtime::{self, RtStatus};
use crate::os::rt_alloc;
use crate::record::Recorder;
use crate::rig::Rig;
use crate::telemetry::{Counters, FaultCounts};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// What the loop thread hands back.
pub(super) struct LoopResult {
    counters: Counters,
    faults: FaultCounts,
    histograms: histograms::Histograms,
    realtime: RtStatus,
    pub(super) published: Arc<PublishStats>,
    can_messages: Vec<report::MessageCounts>,
    rx_supervision: Vec<rx_report::RxSupervision>,
    reactions: Vec<rx_report::ReactionReport>,
    guard: Option<crate::rig::Guard>,
    climb: crate::model::climb::ClimbWatch,
    error: Option<anyhow::Error>,
}

impl LoopResult {
    /// A loop that never ran: `e` says why.
    fn failed(realtime: RtStatus, e: anyhow::Error) -> LoopResult {
        LoopResult {
            counters: Counters::default(),
            faults: Default::default(),
            histograms: Default::default(),
            realtime,
            published: Default::default(),
            can_messages: Vec::new(),
            rx_supervision: Vec::new(),
            reactions: Vec::new(),
            guard: None,
            climb: Default::default(),
            error: Some(e),
        }
    }

    /// The loop's counters into the report; the loop's error, if any, back.
    pub(super) fn into_report(self, report: &mut Report) -> Option<anyhow::Error> {
        report.counters = self.counters;
        report.histograms = self.histograms;
        report.realtime = self.realtime;
        report.faults = self.faults;
        report.can_messages = self.can_messages;
        report.rx_supervision = self.rx_supervision;
        report.reactions = self.reactions;
        report.plant.commands_refused = self.counters.commands_refused;
        if let Some(g) = self.guard {
            report.plant.faults = g.trips;
            report.plant.first_fault = g.first;
            report.plant.fault_at_end = g.tripped();
        }
        report.plant.peak_flange_y_over_q = self.climb.peak_y_over_q;
        report.plant.flange_climb_events = self.climb.events;
        report.plant.peak_windowed_flange_y_over_q = self.climb.peak_windowed_y_over_q;
        report.plant.instantaneous_flange_climb_rises = self.climb.instantaneous_rises;
        self.error
    }
}

pub(super) struct ThreadOptions {
    pub(super) cpu: usize,
    pub(super) priority: i32,
    pub(super) strict_rt: bool,
    pub(super) instance: String,
    pub(super) clock: ClockKind,
    pub(super) subscriber_buffer: usize,
    pub(super) tick_event: bool,
}

/// Where the loop's output goes (besides its own iceoryx2 ports).
pub(super) struct LoopOutputs<'a> {
    pub(super) handoff: Option<&'a Handoff>,
    pub(super) can: Option<&'a CanLink>,
    pub(super) ctl: &'a CtlLink,
    pub(super) record: Option<&'a Recorder>,
    pub(super) stats: &'a StatsLink,
}

/// The real-time thread: enter real time, open the iceoryx2 ports here (their node belongs to
/// this thread), make this thread the real-time pool's owner, then loop.
#[allow(clippy::too_many_arguments)]
pub(super) fn loop_thread(
    rig: Rig,
    player: Player,
    can_plan: CanPlan,
    settings: LoopSettings,
    t: ThreadOptions,
    out: LoopOutputs<'_>,
    stop: &AtomicBool,
    mut rt: RtStatus,
    observer: &mut impl Observer,
) -> LoopResult {
    if let Err(e) = enter_thread_mode(&t, &mut rt) {
        return LoopResult::failed(rt, e);
    }
    let (node, commands, publisher) = match loop_ports(&t, out.handoff.is_none()) {
        Ok(p) => p,
        Err(e) => return LoopResult::failed(rt, e),
    };
    let pool = enter_pool();
    let _ = out.stats.realtime.set(rt.clone());
    if let Some(p) = &publisher {
        let _ = out.stats.published.set(p.stats.clone());
    }
    announce(&t.instance, settings.hold);
    let ports = tick_ports(&t, &out, commands, publisher.as_ref());
    let mut lp = TickLoop::new(
        rig,
        Clock::start(t.clock),
        settings,
        ports,
        stop,
        player,
        can_plan,
    );
    lp.run(observer);
    let ran = Ran::of(lp);
    drop(pool);
    let published = close_ports(node, publisher);
    ran.into_result(rt, published)
}

/// Lockstep keeps the loop on one CPU (it may write frames itself: on one CPU they reach the
/// bus's other sockets in the order it wrote them); the wall clock enters real time, refused
/// under `--strict-rt` when incomplete, and prefaults the stack.
fn enter_thread_mode(t: &ThreadOptions, rt: &mut RtStatus) -> anyhow::Result<()> {
    if t.clock != ClockKind::Wall {
        let cpu = match realtime::allowed_cpus().contains(&t.cpu) {
            true => t.cpu,
            false => realtime::current_cpu(),
        };
        realtime::keep_on_cpu_or_warn(cpu, "the loop");
        return Ok(());
    }
    realtime::enter_realtime(t.cpu, t.priority, rt);
    for w in &rt.warnings {
        eprintln!("rig-sim: warning: {w}");
    }
    if t.strict_rt && !rt.warnings.is_empty() {
        anyhow::bail!(
            "--strict-rt: the real-time setup is incomplete: {}",
            rt.warnings.join("; ")
        );
    }
    realtime::prefault_stack(PREFAULT_STACK_BYTES);
    Ok(())
}

/// This thread becomes the real-time pool's owner (a warning, and the system allocator, when
/// it cannot).
fn enter_pool() -> Option<rt_alloc::PoolGuard> {
    match rt_alloc::enter() {
        Ok(guard) => {
            if !routes_to_pool() {
                eprintln!(
                    "rig-sim: warning: the real-time pool is not this process's global \
                     allocator: iceoryx2's per-sample allocation goes to the system allocator"
                );
            }
            Some(guard)
        }
        Err(e) => {
            eprintln!("rig-sim: warning: real-time pool: {e}");
            None
        }
    }
}

/// The readiness lines (tests and the kit wait for the first).
fn announce(instance: &str, hold: bool) {
    eprintln!(
        "rig-sim: publishing on iceoryx2 service {}, commands on {}",
        ipc::service_name(instance, "state"),
        ipc::service_name(instance, "command")
    );
    if hold {
        eprintln!(
            "rig-sim: held at t = 0: `step N`, `advance S` or `run` on {} lets it go on",
            ipc::service_name(instance, "control")
        );
    }
}

/// The tick loop's ports: its own iceoryx2 ones and the other threads' links.
fn tick_ports<'a>(
    t: &ThreadOptions,
    out: &LoopOutputs<'a>,
    commands: CommandInbox,
    publisher: Option<&'a SamplePublisher>,
) -> Ports<'a> {
    Ports {
        commands: Some(commands),
        samples: match (publisher, out.handoff) {
            (Some(p), _) => Some(SampleSink::Publish(p)),
            (None, Some(h)) => Some(SampleSink::Handoff(h)),
            (None, None) => None,
        },
        can: out.can,
        ctl: Some(out.ctl),
        record: out.record,
        stats: Some(out.stats),
        wake_every_ticks: match t.clock {
            ClockKind::Virtual { time_scale } if time_scale <= 0.0 => LOCKSTEP_WAKE_EVERY_TICKS,
            _ => 1,
        },
    }
}

/// iceoryx2 takes back what a publisher sent when the publisher goes away: stay a moment so
/// subscribers can read the last samples (the lockstep publisher thread lingers itself); with
/// nobody subscribed there is no one to wait for. What it published, and the node closed.
fn close_ports(
    node: iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    publisher: Option<SamplePublisher>,
) -> Arc<PublishStats> {
    if let Some(p) = &publisher {
        p.linger();
    }
    let published = publisher
        .as_ref()
        .map_or_else(Default::default, |p| p.stats.clone());
    drop(publisher);
    drop(node);
    published
}

/// What a finished tick loop counted.
struct Ran {
    counters: Counters,
    histograms: histograms::Histograms,
    faults: FaultCounts,
    can_messages: Vec<report::MessageCounts>,
    rx_supervision: Vec<rx_report::RxSupervision>,
    reactions: Vec<rx_report::ReactionReport>,
    guard: crate::rig::Guard,
    climb: crate::model::climb::ClimbWatch,
}

impl Ran {
    fn of(lp: TickLoop<'_>) -> Ran {
        Ran {
            can_messages: report::MessageCounts::of(&lp.plan),
            rx_supervision: rx_report::RxSupervision::of(&lp.plan),
            reactions: rx_report::ReactionReport::of(&lp.plan),
            guard: *lp.rig.guard(),
            climb: lp.rig.climb_watch(),
            counters: lp.counters,
            histograms: lp.histograms,
            faults: lp.player.counts,
        }
    }

    fn into_result(self, realtime: RtStatus, published: Arc<PublishStats>) -> LoopResult {
        LoopResult {
            counters: self.counters,
            faults: self.faults,
            histograms: self.histograms,
            realtime,
            published,
            can_messages: self.can_messages,
            rx_supervision: self.rx_supervision,
            reactions: self.reactions,
            guard: Some(self.guard),
            climb: self.climb,
            error: None,
        }
    }
}

/// Whether this thread's allocations now come from the real-time pool (the binary declares
/// [`rt_alloc::RtAllocator`] as its global allocator).
fn routes_to_pool() -> bool {
    let before = rt_alloc::stats().allocations;
    let probe = std::hint::black_box(Box::new(0_u64));
    drop(probe);
    rt_alloc::stats().allocations > before
}

type LoopPorts = (
    iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    CommandInbox,
    Option<SamplePublisher>,
);

fn loop_ports(t: &ThreadOptions, publish: bool) -> anyhow::Result<LoopPorts> {
    let [name, ..] = ipc::daemon_node_names(&t.instance);
    let node = ipc::node(&name)?;
    let service = ipc::command_service(&node, &t.instance)?;
    let subscriber = service
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("iceoryx2 command subscriber: {e:?}"))?;
    let commands = CommandInbox::new(service, subscriber);
    let publisher = match publish {
        true => Some(SamplePublisher::create(
            &node,
            &t.instance,
            t.subscriber_buffer,
            t.tick_event,
        )?),
        false => None,
    };
    Ok((node, commands, publisher))
}
