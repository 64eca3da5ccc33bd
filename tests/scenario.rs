//! Scenarios end to end: `rig-sim run --scenario ... --record DIR` in lockstep repeats byte
//! for byte, every sensor fault of config/scenarios/every-fault.toml shows in the recorded
//! samples, `rig-sim ctl` changes a running daemon and answers with what it did, and bad
//! scenario files are refused with the line and the field. (The bus faults and replay need
//! SocketCAN: tests/socketcan/.)

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

const RIG_SIM: &str = env!("CARGO_BIN_EXE_rig-sim");
const EVERY_FAULT: &str = "config/scenarios/every-fault.toml";

fn rig_sim(args: &[&str]) -> Command {
    let mut c = Command::new(RIG_SIM);
    c.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rig-sim-scenario-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// every-fault.toml without its bus faults (the last part of the file): these runs have no
/// CAN (`--no-can`), where a bus fault is refused at start.
fn sensor_faults() -> String {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(EVERY_FAULT)).unwrap();
    let (sensors, bus) = text
        .split_once("# Bus faults.")
        .expect("the bus faults come last");
    assert!(bus.contains("target = \"bus\""));
    let path = temp("sensor-faults.toml");
    std::fs::write(&path, sensors).unwrap();
    path.to_str().unwrap().to_string()
}

/// Plays the every-fault scenario's sensor faults in lockstep, as fast as possible, without
/// CAN, recording to a fresh directory.
fn play(name: &str) -> PathBuf {
    play_scenario(&sensor_faults(), name)
}

/// `rig-sim run` in lockstep, as fast as possible, without CAN, playing `scenario`.
fn run_scenario(scenario: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        "--clock",
        "virtual",
        "--time-scale",
        "0",
        "--no-can",
        "--scenario",
        scenario,
    ];
    args.extend(extra);
    rig_sim(&args).output().unwrap()
}

fn play_scenario(scenario: &str, name: &str) -> PathBuf {
    let dir = temp(name);
    let instance = format!("s{}-{name}", std::process::id());
    let record = dir.to_str().unwrap();
    let out = run_scenario(scenario, &["--instance", &instance, "--record", record]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("sequence gaps 0"), "{}", text(&out));
    dir
}

/// samples.csv as rows of named columns.
struct Samples {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Samples {
    fn read(dir: &Path) -> Self {
        let csv = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
        let mut lines = csv.lines();
        let header = lines.next().unwrap().split(',').map(String::from).collect();
        let rows = lines
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        Self { header, rows }
    }

    fn col(&self, name: &str) -> usize {
        self.header.iter().position(|h| h == name).expect(name)
    }

    /// The rows with start < t <= end, leaving out `margin_s` at each edge.
    fn window(&self, start: f64, end: f64) -> Vec<&Vec<f64>> {
        let t = self.col("sim_time_s");
        self.rows
            .iter()
            .filter(|r| r[t] > start + 0.005 && r[t] <= end)
            .collect()
    }

    fn values(&self, start: f64, end: f64, name: &str) -> Vec<f64> {
        let c = self.col(name);
        self.window(start, end).iter().map(|r| r[c]).collect()
    }
}

fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    (
        m,
        (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

#[test]
fn lockstep_recordings_repeat_bit_for_bit() {
    let (a, b) = (play("repeat-a"), play("repeat-b"));
    // CAN is off: no can.log, a CAN-OFF.txt that says so.
    assert!(!a.join("can.log").exists());
    assert!(
        std::fs::read_to_string(a.join("CAN-OFF.txt"))
            .unwrap()
            .contains("CAN was off in this run (--no-can)")
    );
    for file in ["samples.csv", "CAN-OFF.txt"] {
        let (x, y) = (
            std::fs::read(a.join(file)).unwrap(),
            std::fs::read(b.join(file)).unwrap(),
        );
        assert!(x == y, "{file} differs between two lockstep runs");
    }
    let s = Samples::read(&a);
    assert_eq!(s.rows.len(), 8500);
    let seq = s.col("sequence");
    assert!(
        s.rows
            .iter()
            .enumerate()
            .all(|(i, r)| r[seq] == (i + 1) as f64),
        "sequence numbers run 1, 2, 3, ... with no gap"
    );
}

#[test]
fn every_sensor_fault_shows_in_the_recorded_samples() {
    let s = Samples::read(&play("sensors"));
    let residual = |start, end| -> Vec<f64> {
        let (l, y) = (
            s.values(start, end, "laser_y_m"),
            s.values(start, end, "y_m"),
        );
        l.iter().zip(&y).map(|(l, y)| l - y).collect()
    };

    // Healthy before the first fault: the laser reads y within its noise and resolution.
    let (_, healthy_std) = mean_std(&residual(0.5, 1.0));
    assert!(healthy_std < 5e-6, "healthy laser residual {healthy_std}");

    // stuck, 1.0-1.5: one value throughout, while the wheelset moves.
    let stuck = s.values(1.0, 1.5, "laser_counts");
    assert!(stuck.iter().all(|&c| c == stuck[0]), "laser stuck");
    let y = s.values(1.0, 1.5, "y_m");
    assert!(
        y.iter().any(|&v| (v - y[0]).abs() > 1e-4),
        "the wheelset moved"
    );

    // offset 2 mm, 1.5-2.0.
    let (m, _) = mean_std(&residual(1.5, 2.0));
    assert!((m - 0.002).abs() < 5e-6, "offset mean {m}");

    // gain x2 on the gimbal angle, 2.0-2.5: exactly twice the true angle.
    let (g, xi) = (
        s.values(2.0, 2.5, "gimbal_xi_rad"),
        s.values(2.0, 2.5, "xi_rad"),
    );
    assert!(g.iter().zip(&xi).all(|(g, x)| *g == 2.0 * x), "gimbal gain");
    assert!(xi.iter().any(|x| x.abs() > 1e-3), "the gimbal moved");

    // noise sigma 0.1 mm, 2.5-3.0.
    let (_, noisy) = mean_std(&residual(2.5, 3.0));
    assert!((0.7e-4..1.3e-4).contains(&noisy), "noise sigma {noisy}");

    // dropout of the encoder, 3.0-3.5: reads 0; counting before and after.
    assert!(
        s.values(3.0, 3.5, "encoder_count")
            .iter()
            .all(|&c| c == 0.0)
    );
    assert!(s.values(2.9, 3.0, "encoder_count").iter().all(|&c| c > 0.0));
    assert!(s.values(3.5, 3.6, "encoder_count").iter().all(|&c| c > 0.0));

    // saturation at 50 rad/s of the rotor driven at 100, 3.5-4.0.
    assert!(s.values(3.5, 4.0, "rotor_rad_s").iter().all(|&r| r == 50.0));
    assert!(
        s.values(4.0, 4.5, "rotor_rad_s")
            .iter()
            .all(|&r| r == 100.0)
    );

    // After the last sensor fault the laser is healthy again.
    let (_, after_std) = mean_std(&residual(4.0, 4.5));
    assert!(
        after_std < 5e-6,
        "laser residual after the faults {after_std}"
    );
}

#[test]
fn ctl_changes_a_running_daemon_and_says_what_it_did() {
    let instance = format!("s{}-ctl", std::process::id());
    let dir = temp("ctl");
    let mut daemon = rig_sim(&[
        "run",
        "--clock",
        "virtual",
        "--time-scale",
        "1",
        "--duration",
        "30",
        "--no-can",
        "--instance",
        &instance,
        "--record",
        dir.to_str().unwrap(),
    ])
    .stderr(std::process::Stdio::null())
    .spawn()
    .unwrap();
    let ctl = |words: &str| {
        let mut args = vec!["ctl", instance.as_str()];
        args.extend(words.split_whitespace());
        rig_sim(&args).output().unwrap()
    };
    // Wait for the daemon's control service.
    let mut status = ctl("status");
    for _ in 0..200 {
        if status.status.success() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
        status = ctl("status");
    }
    assert!(status.status.success(), "{}", text(&status));
    assert!(text(&status).contains("faults: none"), "{}", text(&status));
    // Let the laser read for a while first, so the recording has samples before the fault.
    while tick_of(&text(&status)) < 100 {
        std::thread::sleep(Duration::from_millis(20));
        status = ctl("status");
    }

    let speed = ctl("set speed 2.5");
    assert!(speed.status.success(), "{}", text(&speed));
    assert!(
        text(&speed).contains("speed setpoint 0.000 -> 2.500 m/s"),
        "{}",
        text(&speed)
    );

    let stuck = ctl("fault laser stuck");
    assert!(stuck.status.success(), "{}", text(&stuck));
    assert!(text(&stuck).contains("laser stuck"), "{}", text(&stuck));
    let status = ctl("status");
    assert!(
        text(&status).contains("setpoint 2.500 m/s"),
        "{}",
        text(&status)
    );
    assert!(text(&status).contains("laser stuck"), "{}", text(&status));

    let kick = ctl("kick 0.002");
    assert!(text(&kick).contains("kicked"), "{}", text(&kick));

    // Refused and misunderstood requests change nothing and say why.
    let bad = ctl("set speed 99");
    assert_eq!(bad.status.code(), Some(2), "{}", text(&bad));
    assert!(text(&bad).contains("[0, 6]"), "{}", text(&bad));
    let unknown = ctl("fault laser melt");
    assert_eq!(unknown.status.code(), Some(2));
    assert!(text(&unknown).contains("unknown fault kind `melt`"));
    let conicity = ctl("set conicity 0.2");
    assert!(
        text(&conicity).contains("conicity 0.0466 -> 0.2"),
        "{}",
        text(&conicity)
    );
    assert_eq!(ctl("set conicity 0").status.code(), Some(2));

    let cleared = ctl("clear laser");
    assert!(
        text(&cleared).contains("cleared 1 fault(s) on laser"),
        "{}",
        text(&cleared)
    );
    let (stuck_from, stuck_until) = (tick_of(&text(&stuck)), tick_of(&text(&cleared)));

    // Sixteen faults at once fill the set; the seventeenth is refused (exit 1), not lost.
    let kinds = [
        "stuck",
        "dropout",
        "offset 1",
        "gain 1",
        "noise 1",
        "saturation 1",
    ];
    let sensors = ["laser", "encoder", "roller-speed", "gimbal", "rotor"];
    let all: Vec<String> = sensors
        .iter()
        .flat_map(|s| kinds.iter().map(move |k| format!("fault {s} {k}")))
        .collect();
    for f in &all[..16] {
        assert!(ctl(f).status.success(), "{f}");
    }
    let full = ctl(&all[16]);
    assert_eq!(full.status.code(), Some(1), "{}", text(&full));
    assert!(
        text(&full).contains("every fault slot is in use"),
        "{}",
        text(&full)
    );
    let cleared = ctl("clear");
    assert!(
        text(&cleared).contains("cleared 16 fault(s)"),
        "{}",
        text(&cleared)
    );
    // Let the laser read again for 100 ticks after the clear before stopping the run.
    let cleared_at = tick_of(&text(&cleared));
    while tick_of(&text(&ctl("status"))) < cleared_at + 100 {
        std::thread::sleep(Duration::from_millis(20));
    }

    unsafe { libc::kill(daemon.id() as i32, libc::SIGTERM) };
    assert!(daemon.wait().unwrap().success());

    // The recording shows it: the setpoint steps to 2.5 and stays; the laser holds one
    // value from the fault until it was cleared, and reads again afterwards.
    let s = Samples::read(&dir);
    let (set, counts) = (s.col("roller_setpoint_m_s"), s.col("laser_counts"));
    let first = s
        .rows
        .iter()
        .position(|r| r[set] == 2.5)
        .expect("setpoint 2.5");
    assert!(s.rows[first..].iter().all(|r| r[set] == 2.5));
    assert!(s.rows[..first].iter().all(|r| r[set] == 0.0));
    // Sample n is the reading after tick n; a request answered at tick k acts from sample k+1.
    let stuck = &s.rows[stuck_from as usize..stuck_until as usize];
    assert!(stuck.len() > 10, "{stuck_from}..{stuck_until}");
    assert!(
        stuck.iter().all(|r| r[counts] == stuck[0][counts]),
        "the laser holds one value from tick {stuck_from} to {stuck_until}"
    );
    let before = &s.rows[stuck_from as usize - 50..stuck_from as usize];
    assert!(
        before.iter().any(|r| r[counts] != before[0][counts]),
        "it read before"
    );
    let tail = &s.rows[s.rows.len() - 50..];
    assert!(
        tail.iter().any(|r| r[counts] != tail[0][counts]),
        "the laser reads again after `clear`"
    );

    let gone = rig_sim(&["ctl", "no-such-instance", "status"])
        .output()
        .unwrap();
    assert_eq!(gone.status.code(), Some(1));
    assert!(text(&gone).contains("no rig-sim daemon with instance `no-such-instance`"));
}

/// The tick in an answer's "at t = ... s (tick N)" or a status's "t = ... s, tick N".
fn tick_of(answer: &str) -> u64 {
    let rest = answer.split("tick ").nth(1).expect(answer);
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    digits.parse().expect(answer)
}

/// Writes `body` as a scenario and runs it; returns the error text.
fn refused(name: &str, body: &str) -> String {
    let path = temp(&format!("{name}.toml"));
    std::fs::write(&path, body).unwrap();
    // Bounded even if the file were accepted.
    let instance = format!("s{}-refused-{name}", std::process::id());
    let out = run_scenario(
        path.to_str().unwrap(),
        &["--duration", "1", "--instance", &instance],
    );
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    text(&out)
}

const HEAD: &str = "[scenario]\nname = \"bad\"\n\n";

#[test]
fn bad_scenario_files_name_the_line_and_the_field() {
    let cases: [(&str, String, &str); 8] = [
        (
            "unknown-key",
            format!("{HEAD}[[event]]\nat-s = 1\nspede-m-s = 2\n"),
            "unknown-key.toml:6: spede-m-s: unknown field `spede-m-s`",
        ),
        (
            "wrong-type",
            format!("{HEAD}[[event]]\nat-s = \"soon\"\nspeed-m-s = 2\n"),
            "wrong-type.toml:5: at-s: invalid type: string \"soon\"",
        ),
        (
            "out-of-range",
            format!("{HEAD}[[event]]\nat-s = 1\nspeed-m-s = 99\n"),
            "out-of-range.toml:6: event[1].speed-m-s: 99 m/s: must lie in [0, 6] m/s",
        ),
        (
            "two-actions",
            format!("{HEAD}[[event]]\nat-s = 1\nspeed-m-s = 2\nreset = true\n"),
            "two-actions.toml:4: event[1].action: one action per event, found speed-m-s, reset",
        ),
        (
            "end-before-start",
            format!(
                "{HEAD}[[fault]]\ntarget = \"laser\"\nkind = \"dropout\"\nstart-s = 2\nend-s = 1\n"
            ),
            "end-before-start.toml:8: fault[1].end-s: 1 s must come after start-s = 2 s",
        ),
        (
            "unknown-kind",
            format!("{HEAD}[[fault]]\ntarget = \"laser\"\nkind = \"melt\"\nstart-s = 1\n"),
            "unknown-kind.toml:4: fault[1].kind: unknown fault kind `melt`",
        ),
        (
            "wrong-parameter",
            format!(
                "{HEAD}[[fault]]\ntarget = \"laser\"\nkind = \"stuck\"\nshare = 0.5\nstart-s = 1\n"
            ),
            "wrong-parameter.toml:7: fault[1].share: a stuck fault takes `value`, not `share`",
        ),
        (
            "after-the-end",
            "[scenario]\nname = \"x\"\nduration-s = 5\n\n[[event]]\nat-s = 6\nreset = true\n"
                .to_string(),
            "after-the-end.toml:6: event[1].at-s: 6 s is after scenario.duration-s = 5 s",
        ),
    ];
    for (name, body, expected) in &cases {
        let err = refused(name, body);
        assert!(
            err.contains(expected),
            "{name}: expected `{expected}` in:\n{err}"
        );
    }
}

/// The critical speed `rig-sim analyze critical-speed` finds with `extra` options.
fn critical_speed(extra: &[&str]) -> f64 {
    let mut args = vec!["analyze", "critical-speed"];
    args.extend(extra);
    let out = rig_sim(&args).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let line = stdout
        .lines()
        .find(|l| l.starts_with("critical speed"))
        .expect(&stdout);
    line.split_whitespace().nth(2).unwrap().parse().unwrap()
}

#[test]
fn the_paper_sweep_shows_hunting_onset_at_both_critical_speeds() {
    let dir = play_scenario("config/scenarios/paper-speed-sweep.toml", "sweep");
    let onset = Command::new("python3")
        .args([
            "tools/hunting-onset",
            dir.join("samples.csv").to_str().unwrap(),
            "--json",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(onset.status.success(), "{}", text(&onset));
    let v: serde_json::Value = serde_json::from_slice(&onset.stdout).unwrap();
    for (gimbal, extra) in [("locked", vec!["--gimbal", "locked"]), ("free", vec![])] {
        let eigen = critical_speed(&extra);
        let seen = v[gimbal]["onset_m_s"].as_f64().expect(gimbal);
        assert!(
            (seen - eigen).abs() < 0.02,
            "gimbal {gimbal}: hunting from {seen:.3} m/s in the sweep, critical speed {eigen:.3} m/s"
        );
        let stairs = v[gimbal]["stairs"].as_array().unwrap();
        assert_eq!(stairs.len(), 6, "{gimbal}: {stairs:?}");
    }
}

#[test]
fn replay_refuses_bad_logs_before_touching_the_bus() {
    let bad = temp("bad.log");
    std::fs::write(&bad, "(0.001) vcan0 100#00 T\n(0.002) vcan0 101#0 T\n").unwrap();
    let out = rig_sim(&["replay", bad.to_str().unwrap(), "--can", "vcan0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out).contains("bad.log: line 2: frame `101#0` is not a classic CAN data frame"),
        "{}",
        text(&out)
    );
    let out = rig_sim(&["replay", "/no/such.log", "--can", "vcan0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out).contains("cannot read /no/such.log"),
        "{}",
        text(&out)
    );
    let sent_only = temp("sent.log");
    std::fs::write(&sent_only, "(0.001) vcan0 100#00 T\n").unwrap();
    let out = rig_sim(&[
        "replay",
        sent_only.to_str().unwrap(),
        "--can",
        "vcan0",
        "--frames",
        "received",
    ])
    .output()
    .unwrap();
    assert!(
        text(&out).contains("no received frames to replay"),
        "{}",
        text(&out)
    );
}

/// SHA-256 of samples.csv of every-fault.toml played in lockstep with `[contact]` switched
/// back to the paper's linear law (every sensor option off; the end stops, always on, never
/// touched by this scenario). Recorded by the change that plans the RK4 substeps by speed band
/// (2026-12-24): one substep a tick above 0.54 m/s where there were five, and the plant's
/// speed-dependent gains divided out once per step (the law's arithmetic in another order),
/// so every sample after the roller left rest changed in its last bits. Before it the digest
/// was e028a1d1..., unchanged since commit f2f4947 (2026-12-15). It holds later versions to it.
const EVERY_FAULT_LINEAR_SAMPLES_SHA256: &str =
    "9e11473159863252126b6209aea17803002b7effbd259001fe9efdcba2b36653";

/// The same scenario on today's default, the bounded nonlinear plant (flange contact and creep
/// saturation): the creep saturation changes every sample after the first kick, so the
/// recording differs from the linear one. Recorded by the same change as the linear digest
/// (before it 81594a42..., since the bounded-plant change); it holds later versions to it.
const EVERY_FAULT_SAMPLES_SHA256: &str =
    "184c0e997cf5605499bf77c1ea29caba7524201daba9443b19242866e6105fe2";

/// The columns samples.csv had when the references were recorded (the one-schema change
/// added wall_time_ns, 0 in lockstep, third and overruns and encoder_index_count last).
const REFERENCE_COLUMNS: &str = "sequence,sim_time_s,encoder_count,laser_counts,laser_y_m,flags,roller_speed_m_s,roller_setpoint_m_s,roller_angle_rad,gimbal_xi_rad,rotor_rad_s,y_m,psi_rad,xi_rad,y_dot_m_s,psi_dot_rad_s,xi_dot_rad_s";

/// SHA-256 of samples.csv cut to the reference's columns, each value in the text the
/// references were written in (Rust's plain `{}` form: samples.csv now writes a float in its
/// shortest text, `1.5e-7` where that is shorter, the same bits), so the digest holds the
/// values to the bit.
fn samples_sha256(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = REFERENCE_COLUMNS
        .split(',')
        .map(|c| header.iter().position(|h| h == &c).expect(c))
        .collect();
    let mut cut = REFERENCE_COLUMNS.to_string() + "\n";
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let values: Vec<String> = keep.iter().map(|&i| reference_text(f[i])).collect();
        cut.push_str(&values.join(","));
        cut.push('\n');
    }
    let path = dir.join("reference-columns.csv");
    std::fs::write(&path, cut).unwrap();
    let out = Command::new("sha256sum")
        .arg(&path)
        .output()
        .expect("sha256sum (coreutils)");
    let digest = String::from_utf8_lossy(&out.stdout);
    digest.split_whitespace().next().unwrap_or("").to_string()
}

/// A value as the references wrote it: an integer as it is, a float in Rust's plain form.
fn reference_text(field: &str) -> String {
    if field.contains(['.', 'e', 'E', 'N', 'i']) {
        let x: f64 = field
            .parse()
            .unwrap_or_else(|_| panic!("{field:?} is no number"));
        format!("{x}")
    } else {
        field.to_string()
    }
}

#[test]
fn the_defaults_record_what_the_previous_version_recorded() {
    let linear = temp("linear.toml");
    std::fs::write(
        &linear,
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/rig.toml"))
            .unwrap()
            .replacen("flange = true ", "flange = false ", 1)
            .replacen("creep-saturation = true ", "creep-saturation = false ", 1),
    )
    .unwrap();
    let dir = temp("golden-linear");
    let instance = format!("s{}-golden-linear", std::process::id());
    let out = run_scenario(
        &sensor_faults(),
        &[
            "--instance",
            &instance,
            "--record",
            dir.to_str().unwrap(),
            "--config",
            linear.to_str().unwrap(),
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(
        samples_sha256(&dir),
        EVERY_FAULT_LINEAR_SAMPLES_SHA256,
        "the linear law's samples.csv differs from the previous version's recording"
    );
    assert_eq!(
        samples_sha256(&play("golden")),
        EVERY_FAULT_SAMPLES_SHA256,
        "samples.csv of the default plant differs from its reference"
    );
}

/// Without CAN a scenario's bus fault cannot act: refused at start, naming its line.
#[test]
fn a_bus_fault_without_can_is_refused_at_start() {
    let instance = format!("s{}-bus-no-can", std::process::id());
    let out = run_scenario(EVERY_FAULT, &["--instance", &instance]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(
        text(&out).contains(
            "scenario `every fault kind` line 81: a bus fault, but CAN is off (--no-can): there are no frames to fault"
        ),
        "{}",
        text(&out)
    );
}
