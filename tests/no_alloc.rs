//! The plant step and the whole daemon tick make no call into the system allocator: the
//! process's allocator is rig-sim's real-time allocator over a counting system allocator, and
//! the count of the watched thread's system allocations must stay 0; the loop thread's
//! real-time pool must hold as much after every tick as before it (nothing grows, nothing
//! leaks). (Its own test binary, since the allocator is global.) Only allocations made by the
//! watched thread count: the test harness's own threads allocate whenever they like.

use rig_sim::integrator::FixedStep;
use rig_sim::model::rig::Setup;
use rig_sim::model::{RigModel, State};
use rig_sim::os::rt_alloc::RtAllocator;
use rig_sim::sim::Simulation;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

/// The system allocator, counting the watched thread's calls.
struct Counting;
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    // const-initialised: reading it never allocates.
    static WATCHED: Cell<bool> = const { Cell::new(false) };
}

fn watch(on: bool) {
    WATCHED.with(|w| w.set(on));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if WATCHED.try_with(Cell::get).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: RtAllocator<Counting> = RtAllocator::new(Counting);

#[test]
fn stepping_the_plant_allocates_nothing() {
    // The paper's linear law and the default plant (flange contact, creep saturation and end
    // stops), from a state that reaches the stops.
    for m in [
        RigModel::default(),
        rig_sim::config::RigConfig::default().model(None),
    ] {
        let setup = Setup::passive(6.0);
        let mut sim = Simulation::new(
            m.plant,
            FixedStep::new(1e-3, 5),
            m.operating(&setup, 0.0),
            State::from([0.0039, 0.029, 0.3, 0.5, 1.0, 5.0]),
        );
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        watch(true);
        for n in 0..10_000 {
            sim.operating = m.operating(&setup, n as f64 * 1e-4);
            sim.step();
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        // The counter works: a Vec allocates, and is counted exactly once.
        let v: Vec<u8> = Vec::with_capacity(16);
        let with_vec = ALLOCATIONS.load(Ordering::SeqCst);
        watch(false);
        assert!(sim.state.iter().all(|x| x.is_finite()));
        assert_eq!(after - before, 0, "allocations during 10 000 steps");
        assert_eq!(
            with_vec - after,
            1,
            "the counter missed a Vec ({})",
            v.capacity()
        );
    }
}

mod daemon_loop {
    //! The whole real-time tick: iceoryx2 commands in, samples out to the publisher thread (a
    //! real ipc service, a subscriber on the other end), CAN command frames in and sensor
    //! frames out through the lock-free queues, the plant, the sensors and the histograms;
    //! with config/scenarios/every-fault.toml playing (every fault kind, ramps, conicity
    //! changes), `ctl` requests answered (the lateral excitation switched on and off among
    //! them), every sensor model on, and `--record` taking every frame and sample; once with
    //! rig-sim's own DBC and once with a firmware team's (tests/data/firmware.dbc: Motorola
    //! signals, CRC-8 and XOR checksums, counters, multiplexed and CAN FD messages), fed good
    //! command frames and bad ones of every kind the plan rejects.
    use super::{ALLOCATIONS, watch};
    use rig_sim::can::RawFrame;
    use rig_sim::can::Reject;
    use rig_sim::can::io::CanLink;
    use rig_sim::can::plan::quantity::Received;
    use rig_sim::can::plan::{CanPlan, firmware};
    use rig_sim::config::{Decoding, GimbalSensorModel, OutOfRange, RigConfig};
    use rig_sim::ctl::link::CtlLink;
    use rig_sim::daemon::limits;
    use rig_sim::daemon::player::Player;
    use rig_sim::daemon::stats::{self, StatsLink, StatsOptions};
    use rig_sim::daemon::tick::{LoopSettings, Observer, Ports, SampleSink, TickLoop};
    use rig_sim::ipc::commands::CommandInbox;
    use rig_sim::ipc::handoff::Handoff;
    use rig_sim::ipc::publisher::SamplePublisher;
    use rig_sim::ipc::{self, CommandMessage};
    use rig_sim::os::clock::{Clock, ClockKind};
    use rig_sim::os::rt_alloc;
    use rig_sim::record::Recorder;
    use rig_sim::rig::CommandLimits;
    use rig_sim::rig::build::substep_plan;
    use rig_sim::rig::{Command, Rig};
    use rig_sim::scenario::words::{self, ClockRequest, Request};
    use rig_sim::scenario::{self, Timeline};
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

    const WARM_UP_TICKS: u64 = 200;
    /// The scenario's 8.5 s at 1 kHz.
    const TICKS: u64 = 8_500;
    /// The last tick an iceoryx2 command is sent after; the publisher goes 50 ticks later.
    const COMMANDS_UNTIL: u64 = 6_000;

    /// Turns the counter on after the warm-up, and feeds commands from both transports while
    /// watching (the feeding itself is not the loop's work, so it is not watched).
    struct Feeder<'a> {
        can: &'a CanLink,
        /// The other end of the loop's own socket (the write-from-loop design).
        peer: Option<i32>,
        frames_written: u64,
        /// The iceoryx2 command publisher, gone after [`COMMANDS_UNTIL`] (the loop's inbox then
        /// drains what it left and stops receiving: both paths watched).
        commands: Option<ipc::CommandPublisher>,
        counter: u64,
        /// The plan's received messages, to encode command frames as the firmware would.
        plan: CanPlan,
        /// The firmware DBC: also bad frames of every kind.
        dut: bool,
        /// tests/data/e2e.dbc: E2E-protected commands, repeated and corrupted ones too.
        e2e: bool,
        ctl: &'a CtlLink,
        requests: [Request; 5],
        /// Replies to the feeder's requests, and to the stepper's steps (held lockstep).
        replies: &'a AtomicU64,
        steps: &'a AtomicU64,
        /// The pool's occupancy when the last tick began (after the feeding), bytes.
        pool_before: usize,
        /// Watched ticks after which the pool held more or less than before them.
        pool_changed: Vec<(u64, usize, usize)>,
    }

    impl Feeder<'_> {
        /// A wrong checksum, a repeated counter, a multiplexor page the mapping does not
        /// accept, a classic frame where the DBC has CAN FD; and good rotor-mode and kick
        /// frames (multiplexed, XOR; CAN FD, CRC-8).
        fn bad_and_other_frames(&mut self, good: &RawFrame, ticks: u64) {
            let mut wrong_crc = *good;
            wrong_crc.data[0] ^= 0x40;
            let stale = *good;
            let mode = [(Received::RotorMode, 0.0)];
            let [mode_frame] = firmware::frames(&self.plan, &mode, &[], self.counter).unwrap()[..]
            else {
                panic!("one MODE_CMD frame")
            };
            // Page 2 under a fresh counter, its XOR checksum (byte 7) made right again.
            let [mut bad_mux] =
                firmware::frames(&self.plan, &mode, &[], self.counter + 8).unwrap()[..]
            else {
                panic!("one MODE_CMD frame")
            };
            bad_mux.data[0] = 2;
            bad_mux.data[7] ^= 2;
            let kick = Command::Kick {
                y_m: 1e-4,
                psi_rad: -2e-4,
            };
            let [kick_frame] =
                firmware::frames(&self.plan, &firmware::quantities(&kick), &[], ticks).unwrap()[..]
            else {
                panic!("one KICK_FD frame")
            };
            let mut classic = kick_frame;
            classic.fd = false;
            classic.len = 8;
            for f in [wrong_crc, stale, mode_frame, bad_mux, kick_frame, classic] {
                assert!(self.can.inject_received(f));
            }
        }
    }

    impl Observer for Feeder<'_> {
        fn after_tick(&mut self, ticks: u64) {
            watch(false);
            let after = rt_alloc::stats().in_use_bytes;
            if ticks > WARM_UP_TICKS && after != self.pool_before && self.pool_changed.len() < 8 {
                self.pool_changed.push((ticks, self.pool_before, after));
            }
            // Drain what the bus would have taken, so the queue never fills.
            while self.can.take_sent().is_some() {}
            if let Some(fd) = self.peer {
                let mut frame = [0_u8; 64];
                // SAFETY: reading datagrams into a local buffer from our own socketpair.
                while unsafe { libc::recv(fd, frame.as_mut_ptr().cast(), 64, libc::MSG_DONTWAIT) }
                    > 0
                {
                    self.frames_written += 1;
                }
            }
            drain(self.ctl, self.replies, self.steps);
            if ticks == COMMANDS_UNTIL + 50 {
                self.commands = None;
            }
            if ticks.is_multiple_of(250) {
                let r = self.requests[(ticks / 250) as usize % 5];
                assert!(self.ctl.requests.push((ticks, r)).is_ok());
            }
            if self.e2e && ticks % 200 == 61 {
                // 61 ticks after the last: past DRIVE_CMD's 60 ms timeout, which the poll of
                // the tick before (60 ms) did not call yet: a timeout found by its late frame.
                let c = Command::SetSpeed { speed_m_s: 1.0 };
                self.counter += 1;
                let with = [(Received::Clamp, 0.0)];
                let frames =
                    firmware::frames(&self.plan, &firmware::quantities(&c), &with, self.counter)
                        .unwrap();
                assert!(self.can.inject_received(frames[0]));
            }
            if ticks.is_multiple_of(100) {
                let c = Command::SetSpeed {
                    speed_m_s: (ticks % 600) as f64 / 100.0,
                };
                self.counter += 1;
                let with = [(Received::Clamp, 0.0)];
                let frames =
                    firmware::frames(&self.plan, &firmware::quantities(&c), &with, self.counter)
                        .unwrap();
                for f in &frames {
                    assert!(self.can.inject_received(*f));
                }
                if self.dut {
                    self.bad_and_other_frames(&frames[0], ticks);
                }
                if self.e2e {
                    // The same frame again (REPEATED) and one bit off (ERROR).
                    let mut corrupt = frames[0];
                    corrupt.data[3] ^= 0x10;
                    assert!(self.can.inject_received(frames[0]));
                    assert!(self.can.inject_received(corrupt));
                }
                let kick = Command::Kick {
                    y_m: 1e-4,
                    psi_rad: 0.0,
                };
                if let Some(p) = self.commands.as_ref().filter(|_| ticks <= COMMANDS_UNTIL) {
                    p.send_copy(CommandMessage::from_command(&kick)).unwrap();
                }
            }
            self.pool_before = rt_alloc::stats().in_use_bytes;
            if (WARM_UP_TICKS..TICKS).contains(&ticks) {
                watch(true);
            }
        }
    }

    /// The step requests' numbers (the feeder's requests are numbered by their tick).
    const STEP_SEQ: u64 = 1 << 40;

    fn drain(ctl: &CtlLink, replies: &AtomicU64, steps: &AtomicU64) {
        while let Some(r) = ctl.replies.pop() {
            let count = if r.seq >= STEP_SEQ { steps } else { replies };
            count.fetch_add(1, Ordering::SeqCst);
        }
    }

    /// Held lockstep's other side (a test stepping the rig): one step always asked for, of
    /// 1 to 1000 ticks; the feeder's `pause` and `run` cut some short.
    fn stepper(ctl: &CtlLink, replies: &AtomicU64, steps: &AtomicU64, finished: &AtomicBool) {
        let sizes = [1, 7, 64, 250, 1000, 3];
        let mut asked = 0_u64;
        while !finished.load(Ordering::SeqCst) {
            drain(ctl, replies, steps);
            if steps.load(Ordering::SeqCst) == asked {
                let n = sizes[asked as usize % sizes.len()];
                let step = Request::Clock(ClockRequest::Step(n));
                if ctl.push(STEP_SEQ + asked, step) {
                    asked += 1;
                }
            }
            std::thread::yield_now();
        }
    }

    /// Every path of the loop: both CAN designs (frames queued for the CAN thread, and frames
    /// the loop writes itself, `can.write-from-loop`, here on a socketpair: the same
    /// non-blocking send), and both sample paths (published from the loop; handed to the
    /// publisher thread of an as-fast-as-possible lockstep run). One test, so the one
    /// real-time pool has one owner at a time.
    #[test]
    fn a_daemon_tick_allocates_nothing() {
        rt_alloc::set_up(1 << 20).unwrap();
        watched_run(&CanLink::unconnected(1024), None, false, "queue", false);
        watched_run(&CanLink::unconnected(1024), None, false, "dut", true);
        // AUTOSAR E2E sent and checked, a supervised command timing out (a stop ramp) and
        // recovering every 100 ticks (every other time found by the late frame ending it), a reaction's stimuli (the clamp, from ctl) and answers.
        watched_run(&CanLink::unconnected(1024), None, false, "e2e", false);
        // The same with on-timeout = "safe": the clamp and a driven rotor at each timeout.
        watched_run(&CanLink::unconnected(1024), None, false, "e2e-safe", false);
        let (ours, peer) = std::os::unix::net::UnixDatagram::pair().unwrap();
        peer.set_nonblocking(true).unwrap();
        let written = watched_run(
            &CanLink::writing_to(ours.into(), 1024),
            Some(std::os::fd::AsRawFd::as_raw_fd(&peer)),
            false,
            "direct",
            false,
        );
        assert!(written > TICKS, "{written} frames written by the loop");
        watched_run(&CanLink::unconnected(1024), None, true, "handoff", false);
        // The plant guard's path: it trips, holds the wheelset, ramps the roller down and
        // refuses the speed and kick commands that follow.
        watched_run(&CanLink::unconnected(1024), None, false, "guard", false);
        // Held lockstep: steps, pauses and runs, the loop waiting while held.
        watched_run(&CanLink::unconnected(1024), None, true, "held", false);
    }

    /// Every sensor model on: x4 quadrature with the index and a random start, the laser's
    /// response time, ADC, linearity, offset and hold alarm, the gimbal encoder with noise.
    fn every_sensor_option() -> RigConfig {
        let mut c = RigConfig::default();
        c.roller.encoder_decoding = Decoding::X4;
        c.roller.encoder_index = true;
        c.roller.encoder_random_start = true;
        c.laser.response_time_s = 2e-3;
        c.laser.adc_bits = 16;
        c.laser.linearity_error_fs = 1e-3;
        c.laser.measuring_offset_m = 0.05;
        c.laser.out_of_range = OutOfRange::Hold;
        c.gimbal_sensor.model = GimbalSensorModel::Encoder;
        c.gimbal_sensor.noise_sigma_rad = 1e-4;
        c
    }

    /// One watched run of the whole loop on `can`, publishing itself or (`handoff`) through
    /// the lockstep publisher thread; returns the frames the loop wrote on its own socket
    /// (`peer`'s end).
    fn watched_run(can: &CanLink, peer: Option<i32>, handoff: bool, tag: &str, dut: bool) -> u64 {
        let mut config = every_sensor_option();
        // "guard": accepted but absurd, the paper's linear law against buffers that ring at
        // 0.5 Hz, at 6 m/s: hunting pushes through the lateral buffer and the guard trips.
        let trip = tag == "guard";
        let held = tag == "held";
        if trip {
            config.contact.flange = false;
            config.contact.creep_saturation = false;
            config.stops.buffer_frequency_hz = 0.5;
        }
        let mut scenario_text = include_str!("../config/scenarios/every-fault.toml").to_owned();
        if dut {
            let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/");
            config.can.dbc = Some(format!("{data}firmware.dbc").into());
            config.can.map = Some(rig_sim::config::MapSource::File(
                format!("{data}firmware-map.toml").into(),
            ));
            for (ours, theirs) in [
                ("\"LASER\"", "\"WHEELSET_STATE\""),
                ("\"ENCODER\"", "\"ROLLER\""),
                ("\"GIMBAL\"", "\"TRUTH_FD\""),
            ] {
                scenario_text = scenario_text.replace(ours, theirs);
            }
        }
        let e2e = tag.starts_with("e2e");
        if e2e {
            let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/");
            config.can.dbc = Some(format!("{data}e2e.dbc").into());
            let mut map = std::path::PathBuf::from(format!("{data}e2e-map.toml"));
            if tag == "e2e-safe" {
                let text = std::fs::read_to_string(&map).unwrap().replace(
                    "on-timeout = \"stop\"",
                    "on-timeout = \"safe\"\nsafe-clamp = true\nsafe-rotor = 50.0",
                ) + "\n[reaction.kicked]\nstimulus = \"action kick\"\nanswer = \"command.speed < 2.5\"\n";
                // (and a reaction to the scenario's kicks)
                map = std::env::temp_dir()
                    .join(format!("rig-sim-noalloc-{}-safe.toml", std::process::id()));
                std::fs::write(&map, text).unwrap();
            }
            config.can.map = Some(rig_sim::config::MapSource::File(map));
            for (ours, theirs) in [
                ("\"LASER\"", "\"E2E_STATE\""),
                ("\"ENCODER\"", "\"E2E_ROLLER\""),
                ("\"GIMBAL\"", "\"E2E_GIMBAL\""),
            ] {
                scenario_text = scenario_text.replace(ours, theirs);
            }
        }
        let compiled = rig_sim::can::plan::load::load(&config).unwrap();
        assert!(compiled.errors.is_empty(), "{:?}", compiled.errors);
        let can_plan = compiled.plan;
        // The configured plant: the default's flange contact, creep saturation and end stops.
        let model = config.model(None);
        let setup = config.gimbal.setup();
        let plan = substep_plan(&config, &model, setup, 0.0).unwrap();
        let mut rig = Rig::from_config(&config, model, setup, &plan);
        rig.run_at(if trip { 6.0 } else { 3.0 });

        let instance = format!("noalloc-{}-{tag}", std::process::id());
        let node = ipc::node(&format!("no-alloc-{}-{tag}", std::process::id())).unwrap();
        let sub = ipc::state_subscriber(&node, &instance, 16_384).unwrap();
        // The daemon's sample sink: the loop (this thread) publishes itself.
        let publisher =
            (!handoff).then(|| SamplePublisher::create(&node, &instance, 16_384, true).unwrap());
        let handoff = handoff.then(|| Handoff::start(&instance, 16_384, true).unwrap());
        let command_service = ipc::command_service(&node, &instance).unwrap();
        let command_sub = command_service.subscriber_builder().create().unwrap();
        let commands = ipc::command_publisher(&node, &instance).unwrap();
        let stop = AtomicBool::new(false);
        let settings = LoopSettings {
            period_ns: 1_000_000,
            max_catch_up_steps: 10,
            max_ticks: Some(TICKS),
            limits: CommandLimits {
                max_speed_m_s: 6.0,
                max_rotor_rad_s: 300.0,
                max_kick: 0.3,
            },
            hold: held,
        };
        let limits = limits(&config);
        let every_fault = scenario::parse(&scenario_text, "every-fault.toml", &limits).unwrap();
        let player = Player::new(
            Timeline::new(every_fault.actions.clone()),
            every_fault.seed,
            config.laser.resolution_m,
        );
        let ctl = CtlLink::default();
        let parse = |w: &str| {
            words::parse(&w.split_whitespace().collect::<Vec<_>>(), &limits, 2000).unwrap()
        };
        let requests = if held {
            [
                parse("pause"),
                parse("fault rotor noise 0.5 for 0.1"),
                parse("set speed 2.5"),
                parse("run"),
                parse("excite off"),
            ]
        } else if e2e {
            [
                parse("set gimbal locked"),
                parse("fault rotor noise 0.5 for 0.1"),
                parse("set gimbal free"),
                parse("excite 0.3 5 seed 4"),
                parse("excite off"),
            ]
        } else {
            [
                parse("status"),
                parse("fault rotor noise 0.5 for 0.1"),
                parse("set speed 2.5"),
                parse("excite 0.3 5 seed 4"),
                parse("excite off"),
            ]
        };
        let (replies, steps, finished) =
            (AtomicU64::new(0), AtomicU64::new(0), AtomicBool::new(false));
        let dir =
            std::env::temp_dir().join(format!("rig-sim-noalloc-{}-{tag}", std::process::id()));
        let recorder = Recorder::start(
            &dir,
            &rig_sim::record::Setup {
                interface: "vcan0",
                can_off: None,
                epoch_us: 0,
                lossless: true,
                rate_hz: 100.0,
                formats: &[
                    rig_sim::record::Format::Csv,
                    rig_sim::record::Format::Mcap,
                    rig_sim::record::Format::Mf4,
                ],
            },
        )
        .unwrap();
        // Statistics every 100 ticks: the loop hands intervals over 83 times, faster than the
        // statistics thread takes them back, so it also runs out of empty boxes.
        let stats_link = std::sync::Arc::new(StatsLink::new(100.0));
        let stats_sub = ipc::stats_service(&node, &instance)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        // The device's intervals and latencies go from the loop to the statistics thread too.
        let device = rig_sim::daemon::device_stats::DeviceInfo::of(&can_plan);
        let rx_sub = ipc::rx_stats_service(&node, &instance)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        let stats_thread = stats::start(
            StatsOptions {
                instance: instance.clone(),
                rate_hz: 100.0,
                wall_clock: false,
                can: None,
                budgets: Vec::new(),
                record: Some(recorder.statistics_inbox()),
                device: device.clone(),
            },
            stats_link.clone(),
        )
        .unwrap();
        let ports = Ports {
            commands: Some(CommandInbox::new(command_service, command_sub)),
            samples: match (&publisher, &handoff) {
                (Some(p), _) => Some(SampleSink::Publish(p)),
                (None, Some(h)) => Some(SampleSink::Handoff(h)),
                (None, None) => None,
            },
            can: Some(can),
            ctl: Some(&ctl),
            record: Some(&recorder),
            wake_every_ticks: 1,
            stats: Some(&stats_link),
        };
        let clock = Clock::start(ClockKind::Virtual { time_scale: 0.0 });
        let mut lp = TickLoop::new(rig, clock, settings, ports, &stop, player, can_plan.clone());
        let mut feeder = Feeder {
            can,
            peer,
            frames_written: 0,
            commands: Some(commands),
            counter: 0,
            plan: can_plan,
            dut,
            e2e,
            ctl: &ctl,
            requests,
            replies: &replies,
            steps: &steps,
            pool_before: 0,
            pool_changed: Vec::new(),
        };
        let pool_start = rt_alloc::stats();
        let guard = rt_alloc::enter().unwrap();
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        std::thread::scope(|scope| {
            if held {
                scope.spawn(|| stepper(&ctl, &replies, &steps, &finished));
            }
            lp.run(&mut feeder);
            watch(false);
            finished.store(true, Ordering::SeqCst);
        });
        watch(false);
        let during = ALLOCATIONS.load(Ordering::SeqCst) - before;
        let pool_end = rt_alloc::stats();
        // The pool is really in the path: a Vec made on this thread now comes from it.
        watch(true);
        let v: Vec<u8> = Vec::with_capacity(64);
        watch(false);
        let with_vec = rt_alloc::stats().allocations;
        assert_eq!(
            ALLOCATIONS.load(Ordering::SeqCst) - before,
            during,
            "{}",
            v.capacity()
        );
        drop(v);
        drop(guard);
        let counters = lp.counters;
        let faults = lp.player.counts;
        let plant_guard = *lp.rig.guard();
        let ran_plan = std::mem::take(&mut lp.plan);
        drop(lp);
        // The statistics thread publishes beside the loop: wait for a message (a count).
        let waited = std::time::Instant::now();
        let (mut last_stats, mut last_rx) = (None, None);
        while (last_stats.is_none() || (last_rx.is_none() && !device.is_empty()))
            && waited.elapsed() < std::time::Duration::from_secs(30)
        {
            while let Ok(Some(m)) = stats_sub.receive() {
                last_stats = Some(*m.payload());
            }
            while let Ok(Some(m)) = rx_sub.receive() {
                last_rx = Some(*m.payload());
            }
            std::thread::yield_now();
        }
        drop(stats_thread);
        let last_stats = last_stats.expect("the statistics thread published");
        if !device.is_empty() {
            let rx = last_rx.expect("the statistics thread published the device's timing");
            assert_eq!(rx.messages_active as usize, device.rx.len());
            if e2e {
                // DRIVE_CMD's intervals, and the reactions' answers, made it to the thread.
                assert!(rx.messages[0].since_start.count > 0, "{:?}", rx.messages[0]);
                assert!(rx.reactions.iter().any(|r| r.since_start.count > 0));
            }
        }
        assert!(
            last_stats.ticks >= 100 && last_stats.ticks.is_multiple_of(100),
            "{}",
            last_stats.ticks
        );
        assert_eq!(last_stats.since_start[0].count, last_stats.ticks);
        let record_stats = recorder.stats.clone();
        drop(recorder);
        let _ = std::fs::remove_dir_all(&dir);
        let stats = match (&publisher, &handoff) {
            (Some(p), _) => p.stats.clone(),
            (None, Some(h)) => h.stats.clone(),
            (None, None) => unreachable!(),
        };
        // The publisher thread sends beside the loop: wait for it (a count, not a time).
        while stats.published.load(Ordering::SeqCst) < TICKS {
            if let Some(h) = &handoff {
                h.wake();
            }
            std::thread::yield_now();
        }
        assert_eq!(stats.published.load(Ordering::SeqCst), TICKS);
        if publisher.is_some() {
            assert_eq!(stats.notified.load(Ordering::SeqCst), TICKS);
        }

        // The loop really did its work while watched.
        assert_eq!(counters.ticks, TICKS);
        if e2e {
            use rig_sim::can::e2e::Status;
            for m in &ran_plan.tx {
                assert!(m.encoded > 0, "{} never sent", m.identity.name);
            }
            let m = &ran_plan.rx[0];
            for st in [
                Status::Ok,
                Status::Repeated,
                Status::WrongSequence,
                Status::Error,
            ] {
                if st != Status::WrongSequence {
                    assert!(m.e2e_status[st as usize] > 0, "{st:?}: {:?}", m.e2e_status);
                }
            }
            let sup = m.supervisor.as_ref().expect("DRIVE_CMD is supervised");
            assert!(sup.timeouts > 10 && sup.recoveries > 10, "{sup:?}");
            // Both ways a timeout is found ran: by a poll, and by the late frame ending it.
            assert!(
                sup.found_by_frame > 5 && sup.timeouts - sup.found_by_frame > 5,
                "{} of {} timeouts found by their frame",
                sup.found_by_frame,
                sup.timeouts
            );
            let safe = matches!(
                sup.rule.on_timeout,
                rig_sim::can::supervision::OnTimeout::Safe { locked: true, .. }
            );
            assert_eq!(safe, tag == "e2e-safe", "{:?}", sup.rule);
            for r in &ran_plan.reactions {
                assert!(
                    r.triggers > 0 && r.answered > 0,
                    "{}: {} {}",
                    r.name,
                    r.triggers,
                    r.answered
                );
            }
            assert_eq!(
                ran_plan.reactions.len(),
                if tag == "e2e-safe" { 2 } else { 1 }
            );
        }
        if dut {
            // Every message went out (both multiplexor pages), every command message was
            // applied, and every kind of bad frame was rejected for its own reason.
            for m in &ran_plan.tx {
                assert!(m.encoded > 0, "{} never sent", m.identity.name);
            }
            for m in &ran_plan.rx {
                assert!(m.applied > 0, "{}: {:?}", m.identity.name, m.rejected);
            }
            for r in [
                Reject::BadChecksum,
                Reject::StaleCounter,
                Reject::BadMux,
                Reject::WrongDlc,
            ] {
                assert!(
                    counters.commands_rejected_can[r as usize] > 0,
                    "{}: {counters:?}",
                    r.name()
                );
            }
        } else if !e2e {
            assert_eq!(
                counters.commands_applied + counters.commands_refused,
                // CAN: every 100 ticks but the last (read after the run); iceoryx2: every 100
                // ticks up to COMMANDS_UNTIL.
                (TICKS / 100 - 1) + COMMANDS_UNTIL / 100 - faults.received_while_bus_off,
                "{counters:?}"
            );
            assert_eq!(counters.rejected_can(), 0);
        }
        if trip {
            assert!(plant_guard.trips >= 1, "{plant_guard:?}");
            assert!(counters.commands_refused > 0, "{counters:?}");
        } else {
            assert_eq!(plant_guard.trips, 0, "{plant_guard:?}");
        }
        // The scenario, its faults, ctl and the recorder did their work too.
        assert_eq!(faults.scenario_actions, every_fault.actions.len() as u64);
        let replies = replies.load(Ordering::SeqCst);
        // (Held: two of the five requests are pause and run.)
        assert!(
            faults.ctl_actions >= if held { 15 } else { 20 },
            "{faults:?}"
        );
        assert!(replies >= TICKS / 250 - 1, "{replies} replies");
        if held {
            // Steps of every size ran, and were answered while the loop waited.
            let steps = steps.load(Ordering::SeqCst);
            assert!(steps >= 20, "{steps} steps answered");
        }
        // (tests/data/e2e.dbc's messages go out every 10 and 20 ms, not every 1 ms.)
        let least = if e2e { 10 } else { 100 };
        assert!(
            faults.frames_dropped > least && faults.frames_suppressed > least,
            "{faults:?}"
        );
        assert!(
            faults.frames_delayed > 5 * least && faults.received_while_bus_off > 0,
            "{faults:?}"
        );
        assert_eq!(record_stats.samples.load(Ordering::SeqCst), TICKS);
        assert_eq!(record_stats.sequence_gaps.load(Ordering::SeqCst), 0);
        assert!(record_stats.frames.load(Ordering::SeqCst) > TICKS * least / 100);
        let mut received = 0;
        while let Ok(Some(_)) = sub.receive() {
            received += 1;
        }
        assert_eq!(received, TICKS);
        assert_eq!(
            during,
            0,
            "system allocations during {} watched ticks",
            TICKS - WARM_UP_TICKS
        );
        // Publishing itself, iceoryx2 allocated per sample, from the pool, and gave it all back
        // each tick.
        if publisher.is_some() {
            assert!(
                pool_end.allocations - pool_start.allocations >= TICKS - WARM_UP_TICKS,
                "{pool_start:?} -> {pool_end:?}"
            );
        }
        assert_eq!(pool_end.fallbacks, 0, "{pool_end:?}");
        // Around every tick but one: the tick after the command publisher went away, whose
        // receive removed its connection (made from the pool at the loop's first receive) and
        // gave that memory back.
        let departed = COMMANDS_UNTIL + 51;
        assert!(
            matches!(feeder.pool_changed[..], [(t, before, after)] if t == departed && after < before),
            "ticks whose pool occupancy (bytes before, after) differed: {:?}",
            feeder.pool_changed
        );
        assert_eq!(
            with_vec,
            pool_end.allocations + 1,
            "the Vec came from the pool"
        );
        feeder.frames_written
    }
}
