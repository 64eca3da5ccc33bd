//! The loop's end against a statistics thread that lags.

use super::{LoopSettings, Observer, Ports, TickLoop};
use crate::can::plan::CanPlan;
use crate::config::RigConfig;
use crate::daemon::player::Player;
use crate::daemon::stats::StatsLink;
use crate::os::clock::{Clock, ClockKind};
use crate::rig::build::substep_plan;
use crate::rig::{CommandLimits, Rig};
use crate::scenario::Timeline;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Sets `done` after the last tick.
struct LastTick<'a> {
    last: u64,
    done: &'a AtomicBool,
}

impl Observer for LastTick<'_> {
    fn after_tick(&mut self, ticks: u64) {
        if ticks == self.last {
            self.done.store(true, Ordering::Release);
        }
    }
}

/// As fast as possible the loop can fill every interval box before the statistics thread
/// looks (it looks every 20 ms). Here it gives none back until 50 ms after the last tick:
/// the run's last interval must still be handed over, covering the run to its end.
#[test]
fn the_last_interval_reaches_a_statistics_thread_that_lags() {
    const RATE_HZ: f64 = 100.0;
    const TICKS: u64 = 1_000; // ten intervals, more than there are boxes
    let config = RigConfig::default();
    let model = config.model(None);
    let setup = config.gimbal.setup();
    let plan = substep_plan(&config, &model, setup, 0.0).unwrap();
    let rig = Rig::from_config(&config, model, setup, &plan);
    let link = StatsLink::new(RATE_HZ);
    let ports = Ports {
        commands: None,
        samples: None,
        can: None,
        ctl: None,
        record: None,
        wake_every_ticks: 1,
        stats: Some(&link),
    };
    let settings = LoopSettings {
        period_ns: 10_000_000,
        max_catch_up_steps: 10,
        max_ticks: Some(TICKS),
        limits: CommandLimits {
            max_speed_m_s: 6.0,
            max_rotor_rad_s: 300.0,
            max_kick: 0.3,
        },
        hold: false,
    };
    let (stop, done) = (AtomicBool::new(false), AtomicBool::new(false));
    let player = Player::new(Timeline::new(Vec::new()), 1, config.laser.resolution_m);
    let clock = Clock::start(ClockKind::Virtual { time_scale: 0.0 });
    let mut lp = TickLoop::new(
        rig,
        clock,
        settings,
        ports,
        &stop,
        player,
        CanPlan::default(),
    );
    let handed = std::thread::scope(|s| {
        let late = s.spawn(|| {
            while !done.load(Ordering::Acquire) {
                std::thread::sleep(Duration::from_millis(1));
            }
            std::thread::sleep(Duration::from_millis(50));
            // All taken before any is given back (the loop's last push comes after).
            let taken: Vec<_> = std::iter::from_fn(|| link.full.pop()).collect();
            let handed = taken.iter().map(|i| i.snapshot.tick).collect::<Vec<_>>();
            for i in taken {
                let _ = link.empty.push(i);
            }
            handed
        });
        lp.run(&mut LastTick {
            last: TICKS,
            done: &done,
        });
        late.join().unwrap()
    });
    let last = link.full.pop().map(|i| (i.snapshot.tick, i.ticks));
    assert!(handed.len() < 10, "the boxes never ran out: {handed:?}");
    assert_eq!(
        last,
        Some((TICKS, TICKS - handed.last().unwrap())),
        "the run's last interval (ticks to its end, and how many), after {handed:?}"
    );
}
