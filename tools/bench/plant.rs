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
/// and the sample and the four CAN frames encoded.
fn rig_tick(c: &mut Criterion) {
    use rig_sim::can::frames;
    use rig_sim::config::RigConfig;
    use rig_sim::ipc::StateSample;
    use rig_sim::rig::Rig;
    use rig_sim::rig::build::substep_plan;
    let config = RigConfig::default();
    let model = config.model(None);
    let setup = config.gimbal.setup();
    let plan = substep_plan(&config, &model, setup, 0.0).unwrap();
    let mut rig = Rig::from_config(&config, model, setup, &plan);
    rig.run_at(3.0);
    let mut n = 0_u64;
    c.bench_function("rig_tick/1khz_sensors_and_frames", |b| {
        b.iter(|| {
            n += 1;
            let r = rig.tick();
            let sample = StateSample::new(&r, n, 0, 0, false);
            let f = [
                frames::encoder(&r, n, 0),
                frames::laser(&r, n, 0),
                frames::gimbal(&r, n, 0),
            ];
            std::hint::black_box((sample, f))
        })
    });
}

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
        (FrameSel::parse("LASER").unwrap(), BusFault::Drop { share: 0.3 }),
        (FrameSel::parse("ENCODER").unwrap(), BusFault::Delay { ticks: 5 }),
    ];
    for (i, (frame, fault)) in bus.into_iter().enumerate() {
        busy.start(10 + i as u32, Fault::Bus { frame, fault }, None)
            .unwrap();
    }
    let mut idle = FaultSet::new(1, 1e-6);
    let mut group = c.benchmark_group("faults_per_tick");
    for (name, set) in [("none_active", &mut idle), ("eight_active", &mut busy)] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut r = Reading::default();
                if !set.is_empty() {
                    set.apply_sensors(&mut r);
                }
                let v = [0, 1, 2, 3].map(|slot| set.bus_verdict(slot));
                std::hint::black_box((r, v))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, plant_step, eigen, map, rig_tick, faults);
criterion_main!(benches);
