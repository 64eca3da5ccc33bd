//! `rig-sim run` end to end: the real daemon, with `rig-probe` subscribing and commanding from
//! other processes over iceoryx2. No CAN here (see tests/socketcan/ for the vcan suite).
//! Every daemon runs with its own instance name, so the tests run side by side.

use std::process::Stdio;

mod common;

use common::*;

#[test]
fn lockstep_run_reproduces_simulate_sample_for_sample_and_every_sequence_arrives() {
    let inst = instance("lockstep");
    let probe_csv = temp("lockstep-probe.csv");
    let sim_csv = temp("lockstep-simulate.csv");
    let (child, err) = probe(
        &inst,
        &probe_csv,
        &["--count", "2000", "--require-contiguous"],
    );
    let run = lockstep(&inst, "0", "2", &["--speed", "3", "--kick-y", "1e-3"])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", stderr(&run));
    let (code, probe_err) = finish(child, err);
    assert_eq!(code, 0, "missing samples: {probe_err}");
    assert!(
        probe_err.contains("received 2000 samples (sequence 1..2000), missing 0"),
        "{probe_err}"
    );

    let sim = output(
        RIG_SIM,
        &[
            "simulate",
            "--speed",
            "3",
            "--duration",
            "2",
            "--kick-y",
            "1e-3",
            "--csv",
            sim_csv.to_str().unwrap(),
        ],
    );
    assert!(sim.status.success(), "{}", stderr(&sim));
    let (ph, prows) = read_csv(&probe_csv);
    let (sh, srows) = read_csv(&sim_csv);
    assert_eq!(prows.len(), 2000);
    assert_eq!(srows.len(), 2001, "simulate writes t = 0 too");
    for name in [
        "y_m",
        "psi_rad",
        "xi_rad",
        "y_dot_m_s",
        "psi_dot_rad_s",
        "xi_dot_rad_s",
    ] {
        let (pc, sc) = (column(&ph, name), column(&sh, name));
        for (i, p) in prows.iter().enumerate() {
            assert_eq!(
                p[pc],
                srows[i + 1][sc],
                "{name} differs at sample {}",
                i + 1
            );
        }
    }
    assert_eq!(
        prows[0][column(&ph, "sim_time_s")],
        srows[1][column(&sh, "t_s")]
    );
    // The state moves: the comparison is not between two rows of zeros.
    assert_ne!(
        prows[999][column(&ph, "y_m")],
        prows[1999][column(&ph, "y_m")]
    );

    // Encoder counts follow the integrated roller angle: 3 m/s on a 0.15 m roller.
    let (ec, tc) = (column(&ph, "encoder_count"), column(&ph, "sim_time_s"));
    for p in &prows {
        let t: f64 = p[tc].parse().unwrap();
        let angle_rad = 3.0 * t / 0.15;
        let expected = (angle_rad / std::f64::consts::TAU * 10800.0 + 1e-6).floor() as u64;
        let count: u64 = p[ec].parse().unwrap();
        assert!(
            count == expected || count + 1 == expected,
            "t {t}: {count} vs {expected}"
        );
    }
    assert!(prows[1999][ec].parse::<u64>().unwrap() > 60_000);
}

#[test]
fn commands_over_iceoryx2_change_the_plant_and_bad_ones_are_counted() {
    let inst = instance("commands");
    let csv = temp("commands-probe.csv");
    let json = temp("commands-report.json");
    let (probe_child, err) = probe(&inst, &csv, &[]);
    let mut daemon = lockstep(&inst, "1", "3", &["--report-json", json.to_str().unwrap()])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let _rest = until_ready(&mut daemon);
    // Each send learns what became of its command: applied (exit 0) or rejected (exit 1).
    for (args, applied) in [
        (&["speed", "2.5"][..], true),
        (&["kick", "0.002", "0.001"], true),
        (&["speed", "99"], false),
        (&["driven", "1e6"], false),
    ] {
        let out = output(
            RIG_PROBE,
            &[&["send", "--instance", &inst][..], args].concat(),
        );
        let text = stderr(&out);
        if applied {
            assert!(out.status.success(), "{args:?}: {text}");
            assert!(text.contains(": applied by tick"), "{args:?}: {text}");
        } else {
            assert_eq!(out.status.code(), Some(1), "{args:?}: {text}");
            assert!(
                text.contains("REJECTED by the daemon at tick"),
                "{args:?}: {text}"
            );
        }
    }
    // No daemon of that instance: nothing is sent, and it says so.
    let out = output(
        RIG_PROBE,
        &["send", "--instance", &instance("nobody"), "speed", "2"],
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("no rig-sim daemon with instance"),
        "{}",
        stderr(&out)
    );
    assert!(daemon.wait().unwrap().success());
    let (code, probe_err) = finish(probe_child, err);
    assert_eq!(code, 0, "{probe_err}");
    let r = report(&json);
    assert_eq!(r["commands_applied"], 2, "{r}");
    assert_eq!(r["commands_rejected_ipc"], 2, "{r}");

    let (h, rows) = read_csv(&csv);
    let last = rows.last().unwrap();
    let value = |row: &Vec<String>, name: &str| row[column(&h, name)].parse::<f64>().unwrap();
    assert_eq!(value(last, "roller_setpoint_m_s"), 2.5);
    assert!(value(last, "roller_speed_m_s") > 0.5, "the roller spun up");
    let peak_y = rows
        .iter()
        .map(|r| value(r, "y_m").abs())
        .fold(0.0, f64::max);
    assert!(peak_y > 1e-3, "the kick moved the wheelset: peak {peak_y}");
    assert_eq!(value(&rows[0], "y_m"), 0.0, "at rest before the kick");
}

#[test]
fn sigterm_ends_the_run_with_the_report_written() {
    let inst = instance("sigterm");
    let json = temp("sigterm-report.json");
    let hlog = temp("sigterm.hlog");
    let mut child = cmd(
        RIG_SIM,
        &[
            "run",
            "--no-can",
            "--duration",
            "120",
            "--instance",
            &inst,
            "--report-json",
            json.to_str().unwrap(),
            "--hlog",
            hlog.to_str().unwrap(),
        ],
    )
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let rest = until_ready(&mut child);
    until_ticks(&inst, 150);
    // SAFETY: plain kill(2) on our own child.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let status = child.wait().unwrap();
    let err = rest.join().unwrap();
    assert!(status.success(), "{err}");
    assert!(err.contains("exit: signal"), "{err}");
    assert!(
        err.contains("wakeup_latency"),
        "the table is printed: {err}"
    );
    let r = report(&json);
    assert_eq!(r["exit"], "signal");
    let ticks = r["ticks"].as_u64().unwrap();
    assert!(ticks > 100, "{r}");
    for h in ["wakeup_latency", "period", "compute", "publish"] {
        for k in ["count", "p50_us", "p90_us", "p99_us", "p999_us", "max_us"] {
            assert!(r[h][k].is_number(), "{h}.{k} in {r}");
        }
    }
    // One compute sample per wake-up; catch-up steps after an overrun are ticks too.
    let wakes = r["compute"]["count"].as_u64().unwrap();
    assert_eq!(wakes + r["catch_up_steps"].as_u64().unwrap(), ticks, "{r}");
    // This daemon ran without CAN: the report says so, with zero counts.
    assert_eq!(r["can"]["enabled"], false, "{r}");
    assert_eq!(r["can"]["sent"], 0, "{r}");
    assert!(r["overruns"].is_u64(), "{r}");

    // The interval log reads back with HdrHistogram's own reader, one tagged interval each.
    let bytes = std::fs::read(&hlog).unwrap();
    let tags: Vec<String> =
        hdrhistogram::serialization::interval_log::IntervalLogIterator::new(&bytes)
            .filter_map(|e| match e.unwrap() {
                hdrhistogram::serialization::interval_log::LogEntry::Interval(h) => {
                    Some(h.tag().unwrap().as_str().to_owned())
                }
                _ => None,
            })
            .collect();
    assert_eq!(tags, ["wakeup_latency", "period", "compute", "publish"]);
}

#[test]
fn a_failed_budget_has_its_own_exit_code_and_names_the_budget() {
    let inst = instance("budget");
    let out = lockstep(
        &inst,
        "0",
        "0.2",
        &["--budget", "compute.max=1ns,period.p99=1000s"],
    )
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("budget failed: compute.max"), "{err}");
    assert!(!err.contains("budget failed: period"), "{err}");
}

#[test]
fn two_instances_run_side_by_side_and_one_name_cannot_run_twice() {
    let (a, b) = (instance("side-a"), instance("side-b"));
    let start = |inst: &str| {
        lockstep(inst, "1", "2", &[])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (mut first, mut second) = (start(&a), start(&b));
    let (first_err, second_err) = (until_ready(&mut first), until_ready(&mut second));
    let twin = lockstep(&a, "1", "1", &[]).output().unwrap();
    assert_eq!(twin.status.code(), Some(1));
    assert!(
        stderr(&twin).contains("another rig-sim"),
        "{}",
        stderr(&twin)
    );
    assert!(
        first.wait().unwrap().success(),
        "{}",
        first_err.join().unwrap()
    );
    assert!(
        second.wait().unwrap().success(),
        "{}",
        second_err.join().unwrap()
    );
}

#[test]
fn a_killed_daemon_leaves_nothing_that_stops_the_next_one() {
    let inst = instance("killed");
    let mut child = lockstep(&inst, "1", "120", &[])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let _rest = until_ready(&mut child);
    child.kill().unwrap(); // SIGKILL: no cleanup at all
    child.wait().unwrap();
    let out = lockstep(&inst, "0", "0.5", &[]).output().unwrap();
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    // This instance's own nodes (the loop's, the control thread's) are gone afterwards, dead or
    // alive: whoever cleaned them (the daemon names what it cleaned; iceoryx2 also cleans dead
    // nodes when any process creates a node), another test's nodes cannot make this pass.
    let own = [format!("rig-sim-{inst}"), format!("rig-sim-{inst}-ctl")];
    let left = nodes_named(&own);
    assert!(left.is_empty(), "still there after the next run: {left:?}");
}

/// The iceoryx2 nodes on this machine with one of `names`, with their state.
fn nodes_named(names: &[String]) -> Vec<String> {
    use iceoryx2::node::NodeView;
    use iceoryx2::prelude::*;
    set_log_level(LogLevel::Error);
    let mut found = Vec::new();
    Node::<ipc::Service>::list(Config::global_config(), |state| {
        let (kind, name) = match &state {
            NodeState::Alive(v) => ("alive", v.details().as_ref().map(|d| d.name().to_string())),
            NodeState::Dead(v) => ("dead", v.details().as_ref().map(|d| d.name().to_string())),
            _ => ("other", None),
        };
        if let Some(n) = name
            && names.contains(&n)
        {
            found.push(format!("{n} ({kind})"));
        }
        CallbackProgression::Continue
    })
    .unwrap();
    found
}

#[test]
fn bad_options_and_config_give_named_errors() {
    let cases: &[(&[&str], i32, &str)] = &[
        (&["run", "--rate", "0"], 2, "the rate must lie in"),
        (&["run", "--priority", "100"], 2, "100"),
        (
            &["run", "--time-scale", "-1", "--clock", "virtual"],
            2,
            "at least 0",
        ),
        (&["run", "--instance", "a/b"], 2, "instance name"),
        (
            &["run", "--can", "vcan0", "--no-can"],
            2,
            "cannot be used with",
        ),
        // A budget list is checked as the command line is parsed: a bad one is exit 2.
        (
            &["run", "--budget", "latency.p99=1us", "--no-can"],
            2,
            "unknown histogram",
        ),
        (
            &["run", "--speed", "9", "--no-can"],
            1,
            "roller.max-speed-m-s",
        ),
        (
            &["run", "--cpu", "999", "--no-can", "--duration", "1"],
            1,
            "CPU 999",
        ),
        (
            &["run", "--can", "nosuchcan0", "--duration", "1"],
            1,
            "nosuchcan0",
        ),
        (&["run", "--config", "no/such.toml"], 1, "no/such.toml"),
    ];
    let inst = instance("bad-options");
    for (args, code, needle) in cases {
        // Bounded even if validation regressed and the daemon started.
        let mut bounded = args.to_vec();
        if !args.contains(&"--duration") {
            bounded.extend(["--duration", "1"]);
        }
        if !args.contains(&"--instance") {
            bounded.extend(["--instance", &inst]);
        }
        let out = output(RIG_SIM, &bounded);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(*code), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let bad = temp("bad.toml");
    let run_bad = |text: &str| {
        std::fs::write(&bad, text).unwrap();
        output(
            RIG_SIM,
            &[
                "run",
                "--config",
                bad.to_str().unwrap(),
                "--no-can",
                "--duration",
                "1",
                "--instance",
                &inst,
            ],
        )
    };
    let out = run_bad("[realtime]\nrate-hz = 1000\npriority = 0\n");
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("realtime.priority"),
        "{}",
        stderr(&out)
    );
    let out = run_bad("[can]\nbitrate = 5\n");
    assert!(stderr(&out).contains("bitrate"), "{}", stderr(&out));
}

/// Without CAP_SYS_NICE and CAP_IPC_LOCK and with small limits (util-linux's setpriv and
/// prlimit take them away, also from root): warnings that name the remedy, then the run;
/// with --strict-rt, an error.
#[test]
fn missing_realtime_privileges_warn_or_with_strict_rt_fail() {
    let unprivileged = |extra: &[&str]| {
        let inst = instance(&format!("noprivs{}", extra.len()));
        let mut args = vec![
            "--bounding-set",
            "-sys_nice,-ipc_lock",
            "--inh-caps",
            "-sys_nice,-ipc_lock",
            "--",
            "prlimit",
            "--memlock=65536",
            "--rtprio=0",
            RIG_SIM,
            "run",
            "--no-can",
            "--duration",
            "0.3",
            "--instance",
            &inst,
        ];
        args.extend_from_slice(extra);
        output("setpriv", &args)
    };
    let out = unprivileged(&[]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("SCHED_FIFO priority 80 refused") && err.contains("CAP_SYS_NICE"),
        "{err}"
    );
    assert!(
        err.contains("mlockall refused") && err.contains("LimitMEMLOCK"),
        "{err}"
    );
    assert!(err.contains("SCHED_FIFO: no"), "{err}");

    let out = unprivileged(&["--strict-rt"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("--strict-rt: the real-time setup is incomplete"),
        "{err}"
    );
    // No tick ran: the cause, and no all-zero report table after it.
    assert!(!err.contains("rig-sim report:"), "{err}");
}
