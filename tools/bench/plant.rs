//! `cargo bench`: one plant step (RK4, with and without the planned substeps), one
//! leading-eigenvalue solve each way, and the stability map's throughput. Figures and how they
//! compare with numpy are in docs/performance.md.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rig_sim::analysis::Grid;
use rig_sim::analysis::eigen::{SweepSpectrum, max_real_part};
use rig_sim::analysis::map::stability_map;
use rig_sim::integrator::FixedStep;
use rig_sim::model::rig::Setup;
use rig_sim::model::{Gimbal, RigModel, State};
use rig_sim::sim::Simulation;
use std::hint::black_box;

fn plant_step(c: &mut Criterion) {
    let m = RigModel::default();
    let setup = Setup::passive(6.0);
    let mut group = c.benchmark_group("plant_step");
    for substeps in [1, 5] {
        let start = Simulation::new(
            m.plant,
            FixedStep::new(1e-3, substeps),
            m.operating(&setup, 2.5),
            State::repeat(1e-3),
        );
        // Each iteration steps a fresh copy: stepping one state millions of times would decay
        // it into subnormal floats and time those instead.
        group.bench_with_input(BenchmarkId::new("rk4_1ms", substeps), &substeps, |b, _| {
            b.iter(|| {
                let mut sim = black_box(start);
                sim.step();
                black_box(sim.state)
            })
        });
    }
    group.finish();
}

fn eigen(c: &mut Criterion) {
    let m = RigModel::default();
    let setup = Setup::driven(300.0);
    let mut group = c.benchmark_group("max_real_part");
    group.bench_function("nalgebra_6x6", |b| {
        b.iter(|| max_real_part(&m, &setup, black_box(2.5)))
    });
    let mut sweep = SweepSpectrum::default();
    let mut v = 0.5;
    group.bench_function("sweep_warm_start", |b| {
        b.iter(|| {
            v += 1e-4;
            if v > 6.0 {
                v = 0.5;
                sweep.restart();
            }
            sweep.max_real_part(&m.plant, Gimbal::Free, black_box(v), 300.0)
        })
    });
    group.finish();
}

fn map(c: &mut Criterion) {
    let m = RigModel::default();
    let (speeds, rotors) = (Grid::new(0.2, 6.0, 200), Grid::new(0.0, 1000.0, 200));
    let mut group = c.benchmark_group("stability_map");
    group.throughput(Throughput::Elements((speeds.points * rotors.points) as u64));
    group.sample_size(20);
    group.bench_function("200x200_all_cores", |b| {
        b.iter(|| stability_map(&m.plant, Gimbal::Free, speeds, rotors, || {}))
    });
    group.finish();
}

/// One daemon tick without its I/O: motor, plant (5 substeps), encoder, laser (with noise),
/// the sample, and the CAN frames due at that tick encoded by the compiled plan, with rig-sim's
/// own DBC and with the firmware-style test DBC (tests/data/firmware.dbc: Motorola signals, a
/// CRC-8, a 64-byte CAN FD frame, a multiplexed one), side by side; and the frames alone.
fn rig_tick(c: &mut Criterion) {
    use rig_sim::can::plan::load::load;
    use rig_sim::can::plan::quantity::Inputs;
    use rig_sim::config::RigConfig;
    use rig_sim::ipc::StateSample;
    use rig_sim::rig::Rig;
    use rig_sim::rig::build::substep_plan;
    fn encode(can: &mut rig_sim::can::plan::CanPlan, sample: &StateSample, n: u64) -> u32 {
        let x = Inputs::of(sample, n);
        let mut sent = 0_u32;
        for m in can.tx.iter_mut() {
            if m.due(n)
                && let Some(f) = m.encode(&x)
            {
                sent += u32::from(f.len);
            }
        }
        sent
    }
    let firmware = RigConfig::load(std::path::Path::new("tests/data/firmware.toml")).unwrap();
    let mut group = c.benchmark_group("rig_tick");
    for (name, config) in [
        ("rig_dbc", RigConfig::default()),
        ("firmware_dbc", firmware),
    ] {
        let model = config.model(None);
        let setup = config.gimbal.setup();
        let plan = substep_plan(&config, &model, setup, 0.0).unwrap();
        let mut rig = Rig::from_config(&config, model, setup, &plan);
        rig.run_at(3.0);
        let compiled = load(&config).unwrap();
        assert!(compiled.errors.is_empty(), "{:?}", compiled.errors);
        let mut can = compiled.plan;
        let mut n = 0_u64;
        group.bench_function(BenchmarkId::new("plant_sensors_and_frames", name), |b| {
            b.iter(|| {
                n += 1;
                let r = rig.tick();
                let sample = StateSample::new(&r, n, 0, 0, false);
                let bytes = encode(&mut can, &sample, n);
                std::hint::black_box((sample, bytes))
            })
        });
        let sample = StateSample::new(&rig.tick(), 1, 0, 0, false);
        group.bench_function(BenchmarkId::new("frames_only", name), |b| {
            b.iter(|| {
                n += 1;
                std::hint::black_box(encode(&mut can, &sample, n))
            })
        });
    }
    group.finish();
}

/// The plant law's share of a tick (plant and sensors, no frames), hunting at 3.3 m/s after a
/// 2 mm kick: the paper's linear law as the daemon played it before the bounded plant (no
/// stops), the linear law within the end stops, and the default (flange contact, creep
/// saturation, end stops), side by side.
fn plant_law(c: &mut Criterion) {
    use rig_sim::config::RigConfig;
    use rig_sim::rig::build::substep_plan;
    use rig_sim::rig::{Command, Rig};
    let mut linear_config = RigConfig::default();
    linear_config.contact.flange = false;
    linear_config.contact.creep_saturation = false;
    let default_config = RigConfig::default();
    let mut group = c.benchmark_group("plant_law");
    for (name, config, model) in [
        ("linear_no_stops", &linear_config, RigModel::default()),
        (
            "linear_with_stops",
            &linear_config,
            linear_config.model(None),
        ),
        (
            "nonlinear_default",
            &default_config,
            default_config.model(None),
        ),
    ] {
        let setup = config.gimbal.setup();
        let plan = substep_plan(config, &model, setup, 0.0).unwrap();
        let mut rig = Rig::from_config(config, model, setup, &plan);
        rig.run_at(3.3);
        rig.apply(&Command::Kick {
            y_m: 0.002,
            psi_rad: 0.0,
        })
        .unwrap();
        for _ in 0..20_000 {
            rig.tick();
        }
        // 1000 ticks from the same hunting state each time (the linear law without stops
        // would otherwise grow without bound over the benchmark's millions of ticks).
        group.bench_function(name, |b| {
            b.iter_batched(
                || rig.clone(),
                |mut r| {
                    for _ in 0..TICKS_PER_ITERATION {
                        std::hint::black_box(r.tick());
                    }
                    r
                },
                criterion::BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

/// Ticks per iteration of [`plant_law`]: its times are per this many ticks.
const TICKS_PER_ITERATION: usize = 1000;

/// The faults' share of a tick: six sensor faults and a drop and a delay fault active, their
/// effect on one reading and on the verdicts for four frames, beside an empty fault set.
fn faults(c: &mut Criterion) {
    use rig_sim::faults::{BusFault, Fault, FaultSet, FrameSel, Sensor, SensorFault};
    use rig_sim::rig::Reading;
    let mut busy = FaultSet::new(1, 1e-6);
    let sensor = [
        (Sensor::Laser, SensorFault::Stuck { value: None }),
        (Sensor::Encoder, SensorFault::Gain { factor: 0.9 }),
        (Sensor::RollerSpeed, SensorFault::Offset { value: 0.1 }),
        (Sensor::Gimbal, SensorFault::Noise { sigma: 0.01 }),
        (Sensor::Rotor, SensorFault::Saturation { limit: 50.0 }),
        (Sensor::Laser, SensorFault::Dropout),
    ];
    for (i, (sensor, fault)) in sensor.into_iter().enumerate() {
        busy.start(i as u32, Fault::Sensor { sensor, fault }, None)
            .unwrap();
    }
    let bus = [
        (
            FrameSel::parse("LASER").unwrap(),
            BusFault::Drop { share: 0.3 },
        ),
        (
            FrameSel::parse("ENCODER").unwrap(),
            BusFault::Delay { ticks: 5 },
        ),
    ];
    for (i, (frame, fault)) in bus.into_iter().enumerate() {
        busy.start(10 + i as u32, Fault::Bus { frame, fault }, None)
            .unwrap();
    }
    let mut idle = FaultSet::new(1, 1e-6);
    let keys = ["ENCODER", "LASER", "GIMBAL", "STATUS"].map(rig_sim::faults::Name::frame);
    let mut group = c.benchmark_group("faults_per_tick");
    for (name, set) in [("none_active", &mut idle), ("eight_active", &mut busy)] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut r = Reading::default();
                if !set.is_empty() {
                    set.apply_sensors(&mut r);
                }
                let v = keys.map(|k| set.bus_verdict(&k));
                std::hint::black_box((r, v))
            })
        });
    }
    group.finish();
}

/// The received side of a tick with four messages at 10 ms (a frame of each every tenth tick,
/// decoded and checked, as the loop's `take_commands` and `supervise` do), supervised (the
/// cycle, deadline and timeout of each) against the same plan with supervision taken off:
/// the difference is what supervision costs per tick.
fn rx_supervision(c: &mut Criterion) {
    use rig_sim::can::plan::quantity::Received;
    use rig_sim::can::plan::{Held, firmware, load::load};
    use rig_sim::config::RigConfig;
    use rig_sim::rig::CommandLimits;
    let config = RigConfig::load(std::path::Path::new("tools/bench/data/rx4.toml")).unwrap();
    let compiled = load(&config).unwrap();
    assert!(compiled.errors.is_empty(), "{:?}", compiled.errors);
    let supervised = compiled.plan;
    assert!(supervised.rx.len() == 4 && supervised.rx.iter().all(|m| m.supervisor.is_some()));
    let mut bare = supervised.clone();
    for m in &mut bare.rx {
        m.supervisor = None;
    }
    let values = [
        (Received::Speed, 2.0),
        (Received::Clamp, 1.0),
        (Received::KickY, 1e-4),
        (Received::RotorSpeed, 10.0),
    ];
    let frames: Vec<_> = values
        .iter()
        .map(|v| firmware::frames(&supervised, &[*v], &[], 0).unwrap()[0])
        .collect();
    let limits = CommandLimits {
        max_speed_m_s: 6.0,
        max_rotor_rad_s: 300.0,
        max_kick: 0.3,
    };
    let held = Held {
        locked: false,
        driven: true,
        rotor_rad_s: 10.0,
    };
    let mut group = c.benchmark_group("rx_supervision");
    for (name, mut plan) in [("supervised", supervised), ("unsupervised", bare)] {
        let mut n = 0_u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                n += 1;
                let now_ns = n * 1_000_000;
                let mut acted = 0_u32;
                if n.is_multiple_of(10) {
                    for f in &frames {
                        let i = plan.rx_index(f.id, f.extended).unwrap();
                        let m = &mut plan.rx[i];
                        if m.decode(f, &limits, &held).is_ok()
                            && m.supervisor
                                .as_mut()
                                .is_none_or(|s| s.valid_frame(now_ns, now_ns))
                        {
                            acted += 1;
                        }
                    }
                }
                for m in &mut plan.rx {
                    if let Some(s) = m.supervisor.as_mut() {
                        black_box(s.poll(now_ns, now_ns));
                    }
                }
                black_box(acted)
            })
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    plant_step,
    eigen,
    map,
    rig_tick,
    plant_law,
    faults,
    rx_supervision
);
criterion_main!(benches);
