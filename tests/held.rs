//! Held lockstep (`rig-sim run --clock virtual --time-scale 0 --hold`): a test drives the
//! clock through the control service (`step N`, `advance S`, `run`, `pause`). A stepped run
//! records the same bytes as the free-running run given the same inputs at the same ticks;
//! a step is answered only when its ticks are done; inputs sent while held act at the next
//! tick; the wall clock refuses to be held.

mod common;

use common::*;
use rig_sim::ctl::client::Session;
use rig_sim::ctl::payload::status;
use std::io::Write;
use std::path::Path;
use std::process::{Child, Stdio};
use std::time::Duration;

const LONG: Duration = Duration::from_secs(60);

/// A scenario of speed, kicks, a fault window and a ramp, 2 s long.
const SCENARIO: &str = r#"
[scenario]
name = "held"
duration-s = 2.0
seed = 3

[[event]]
at-s = 0
speed-m-s = 3.4

[[event]]
at-s = 0.2
kick = { y-m = 0.001, psi-rad = 0.0005 }
every-s = 0.5
until-s = 1.8

[[event]]
at-s = 1.2
ramp-speed = { to-m-s = 2.0, rate-m-s2 = 1.0 }

[[fault]]
target = "laser"
kind = "noise"
sigma = 0.0002
start-s = 0.6
end-s = 0.9
"#;

fn scenario(name: &str, text: &str) -> std::path::PathBuf {
    let path = temp(name);
    std::fs::File::create(&path)
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    path
}

/// A daemon this test started: killed if the test fails before it ends.
struct Daemon(Child);

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

impl Daemon {
    fn signal(&self) {
        // SAFETY: signalling our own child.
        unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
    }
}

fn start(
    instance: &str,
    duration_s: &str,
    extra: &[&str],
) -> (Daemon, std::thread::JoinHandle<String>) {
    spawn(lockstep(instance, "0", duration_s, extra))
}

fn spawn(mut c: std::process::Command) -> (Daemon, std::thread::JoinHandle<String>) {
    let mut child = c.stderr(Stdio::piped()).spawn().expect("start rig-sim");
    let rest = until_ready(&mut child);
    (Daemon(child), rest)
}

fn done(mut child: Daemon, rest: std::thread::JoinHandle<String>) -> String {
    let status = child.0.wait().unwrap();
    let err = rest.join().unwrap();
    assert!(status.success(), "{status}: {err}");
    err
}

/// The `tick=N` word of a clock request's answer.
fn tick_of(text: &str) -> u64 {
    text.split_whitespace()
        .find_map(|w| w.strip_prefix("tick="))
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no tick= in {text:?}"))
}

fn ask(s: &Session, words: &str) -> (u32, String) {
    let r = s.request(words, LONG).unwrap();
    (r.status, r.message())
}

/// A directory for a recording, emptied.
fn fresh_dir(name: &str) -> std::path::PathBuf {
    let dir = temp(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The free-running lockstep run of `scenario_file` for `duration_s`, recorded; its
/// directory.
fn free_recording(name: &str, duration_s: &str, scenario_file: &str) -> std::path::PathBuf {
    let dir = fresh_dir(name);
    let free = lockstep(
        &instance(name),
        "0",
        duration_s,
        &["--scenario", scenario_file],
    )
    .arg("--record")
    .arg(&dir)
    .output()
    .unwrap();
    assert!(free.status.success(), "{}", stderr(&free));
    dir
}

fn samples_csv(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("samples.csv")).unwrap()
}

#[test]
fn a_stepped_run_records_the_bytes_of_the_free_run() {
    let file = scenario("held-scenario.toml", SCENARIO);
    let file = file.to_str().unwrap();
    let free_dir = free_recording("held-free", "2", file);
    let held_dir = fresh_dir("held-stepped");

    let inst = instance("held-stepped");
    let held_dir_s = held_dir.to_str().unwrap();
    let (child, rest) = start(
        &inst,
        "2",
        &["--scenario", file, "--hold", "--record", held_dir_s],
    );
    let s = Session::open(&inst).unwrap();
    // Held at t = 0 until asked.
    let (code, text) = ask(&s, "status");
    assert_eq!(code, status::DONE);
    assert!(text.starts_with("t = 0.000 s, tick 0"), "{text}");
    assert!(text.contains("clock held"), "{text}");
    // Irregular steps, across the kicks, the fault window and the ramp, with a pause and
    // status requests between; each answered at exactly its start + N.
    let mut at = 0;
    for (i, n) in [1_u64, 7, 64, 199, 250, 3, 500, 1, 475].iter().enumerate() {
        let (code, text) = if i % 3 == 2 {
            ask(&s, &format!("advance {}", *n as f64 / 1000.0))
        } else {
            ask(&s, &format!("step {n}"))
        };
        assert_eq!(code, status::DONE, "{text}");
        at += n;
        assert_eq!(tick_of(&text), at, "{text}");
        let (_, text) = ask(&s, "status");
        assert!(text.contains(&format!("tick {at}\n")), "{text}");
        let (code, text) = ask(&s, "pause");
        assert_eq!((code, tick_of(&text)), (status::DONE, at), "{text}");
    }
    // The last 500 ticks: the run ends at its duration with the step's answer.
    let (code, text) = ask(&s, "step 500");
    assert_eq!((code, tick_of(&text)), (status::DONE, 2000), "{text}");
    drop(s);
    done(child, rest);
    assert_eq!(at + 500, 2000);
    let (a, b) = (samples_csv(&free_dir), samples_csv(&held_dir));
    assert_eq!(a.iter().filter(|&&c| c == b'\n').count(), 2001);
    assert!(a == b, "the stepped recording differs from the free run's");
}

/// Control words and iceoryx2 commands sent while held act before the next tick: the same
/// recording as a scenario that plays them at that tick.
#[test]
fn inputs_sent_while_held_act_at_the_next_tick() {
    let file = scenario(
        "held-inputs.toml",
        r#"
[scenario]
name = "inputs"
duration-s = 1.0

[[event]]
at-s = 0.3
speed-m-s = 3.0

[[event]]
at-s = 0.6
kick = { y-m = 0.002, psi-rad = 0.0 }
"#,
    );
    let free_dir = free_recording("inputs-free", "1", file.to_str().unwrap());
    let held_dir = fresh_dir("inputs-held");

    let inst = instance("inputs-held");
    let (child, rest) = start(
        &inst,
        "1",
        &["--hold", "--record", held_dir.to_str().unwrap()],
    );
    let s = Session::open(&inst).unwrap();
    assert_eq!(tick_of(&ask(&s, "step 300").1), 300);
    // The speed over iceoryx2 (the DAQ's command path), sent while held ...
    let node = rig_sim::ipc::node(&format!("held-test-{}", std::process::id())).unwrap();
    let commands = rig_sim::ipc::command_publisher(&node, &inst).unwrap();
    let speed = rig_sim::rig::Command::SetSpeed { speed_m_s: 3.0 };
    commands
        .send_copy(rig_sim::ipc::CommandMessage::from_command(&speed))
        .unwrap();
    assert_eq!(tick_of(&ask(&s, "step 300").1), 600);
    // ... the kick through the control service.
    let (code, text) = ask(&s, "kick 0.002");
    assert_eq!(code, status::DONE, "{text}");
    assert!(text.contains("tick 600"), "{text}");
    let (code, text) = ask(&s, "run");
    assert_eq!(code, status::DONE, "{text}");
    let err = done(child, rest);
    assert!(err.contains("commands applied 1"), "{err}");
    drop(commands);
    assert!(
        samples_csv(&free_dir) == samples_csv(&held_dir),
        "the held run's inputs did not act at the scenario's ticks"
    );
}

/// `pause` from a second client ends a long step early (the control service answers both:
/// it does not wait on the step), and a signal ends a held run with its report.
#[test]
fn pause_cuts_a_step_short_and_a_signal_ends_a_held_run() {
    let inst = instance("held-pause");
    let report = temp("held-pause.json");
    let _ = std::fs::remove_file(&report);
    let (mut child, rest) = start(
        &inst,
        "100000",
        &["--hold", "--report-json", report.to_str().unwrap()],
    );
    let stepper = {
        let inst = inst.clone();
        std::thread::spawn(move || {
            let s = Session::open(&inst).unwrap();
            ask(&s, "step 90000000")
        })
    };
    let s = Session::open(&inst).unwrap();
    // Wait (on the rig's own tick count) until the step runs, then pause it.
    loop {
        let (_, text) = ask(&s, "counters");
        if tick_of(&text) > 1000 {
            break;
        }
        std::thread::yield_now();
    }
    // One step at a time.
    let (code, text) = ask(&s, "step 10");
    assert_eq!(code, status::REFUSED, "{text}");
    assert!(text.contains("a step is being run"), "{text}");
    let (code, text) = ask(&s, "pause");
    assert_eq!(code, status::DONE, "{text}");
    let paused = tick_of(&text);
    let (code, text) = stepper.join().unwrap();
    assert_eq!(code, status::REFUSED, "{text}");
    assert!(text.contains("interrupted by `pause`"), "{text}");
    assert_eq!(tick_of(&text), paused, "{text}");
    // Held: the tick stays.
    assert_eq!(tick_of(&ask(&s, "counters").1), paused);
    // Free again, then held by a step from the free run; a step of 0 is not understood
    let (code, text) = ask(&s, "run");
    assert_eq!(code, status::DONE, "{text}");
    let (code, text) = ask(&s, "step 10");
    assert_eq!(code, status::DONE, "{text}");
    let (code, text) = ask(&s, "step 0");
    assert_eq!(code, status::BAD_REQUEST, "{text}");
    drop(s);
    child.signal();
    let status = child.0.wait().unwrap();
    let err = rest.join().unwrap();
    assert!(status.success(), "{status}: {err}");
    let json = common::report(&report);
    assert_eq!(json["exit"], "signal", "{json}");
}

#[test]
fn the_wall_clock_is_not_held() {
    let out = output(
        RIG_SIM,
        &[
            "run",
            "--hold",
            "--no-can",
            "--duration",
            "0.01",
            "--instance",
            &instance("held-wall"),
        ],
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("--hold"), "{}", stderr(&out));

    let inst = instance("held-wall-ctl");
    let (mut child, rest) = spawn(cmd(
        RIG_SIM,
        &["run", "--no-can", "--duration", "5", "--instance", &inst],
    ));
    let s = Session::open(&inst).unwrap();
    for words in ["step 5", "pause", "run"] {
        let (code, text) = ask(&s, words);
        assert_eq!(code, status::REFUSED, "{words}: {text}");
        assert!(text.contains("wall clock"), "{words}: {text}");
    }
    drop(s);
    child.signal();
    child.0.wait().unwrap();
    rest.join().unwrap();
}
