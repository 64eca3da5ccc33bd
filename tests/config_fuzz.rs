//! Config fuzz: hundreds of mutations of config/rig.toml (NaN, inf, 0, negative, 1e308,
//! 1e-320, wrong types, dropped and duplicated keys). Each either loads, and then the substep
//! plan and the critical-speed search it implies finish (bounded: a worker thread with a
//! deadline, so a hang fails the test instead of stalling it), or is refused with an error
//! that names the key. Nothing panics. A sample of them also goes through the real binary
//! (`rig-sim run` and `rig-sim analyze critical-speed`), which must exit 0, 1 or 3, never
//! panic or hang.

use rig_sim::analysis::{SpeedSearch, critical_speed};
use rig_sim::config::RigConfig;
use rig_sim::rig::build::substep_plan;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// Generous: the default config plans and searches in well under a second.
const HANG: Duration = Duration::from_secs(60);
const VALUES: [&str; 10] = [
    "nan", "inf", "-inf", "0", "-1", "1e308", "-1e308", "1e-320", "\"text\"", "true",
];

fn base() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("config/rig.toml")).unwrap()
}

/// `(section.key, line index)` of every `key = value` line.
fn keys(text: &str) -> Vec<(String, usize)> {
    let mut section = String::new();
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if let Some(s) = t.strip_prefix('[') {
            section = s.trim_end_matches(']').to_string();
        } else if let Some((k, _)) = t.split_once('=')
            && !t.starts_with('#')
        {
            out.push((format!("{section}.{}", k.trim()), i));
        }
    }
    out
}

fn with_line(text: &str, at: usize, replace: impl Fn(&str) -> Vec<String>) -> String {
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        if i == at {
            for l in replace(line) {
                out.push_str(&l);
                out.push('\n');
            }
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

struct Case {
    key: String,
    what: String,
    text: String,
}

fn cases() -> Vec<Case> {
    let text = base();
    let mut out = Vec::new();
    for (key, line) in keys(&text) {
        let short = key.rsplit('.').next().unwrap().to_string();
        for v in VALUES {
            out.push(Case {
                key: key.clone(),
                what: format!("{key} = {v}"),
                text: with_line(&text, line, |_| vec![format!("{short} = {v}")]),
            });
        }
        out.push(Case {
            key: key.clone(),
            what: format!("{key} dropped"),
            text: with_line(&text, line, |_| vec![]),
        });
        out.push(Case {
            key: key.clone(),
            what: format!("{key} duplicated"),
            text: with_line(&text, line, |l| vec![l.to_string(), l.to_string()]),
        });
    }
    out
}

/// What the library makes of one config: Ok(loaded) or Err(message); the plan and the search
/// run on a worker so a hang shows as a time-out.
fn outcome(c: &Case) -> Result<bool, String> {
    let config = match RigConfig::parse(&c.text, Path::new("fuzz.toml")) {
        Ok(cfg) => cfg,
        Err(e) => return Err(e.to_string()),
    };
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let model = config.model(None);
        let setup = config.gimbal.setup();
        let _ = substep_plan(&config, &model, setup, 0.0);
        let a = &config.analysis;
        let search = SpeedSearch {
            min_m_s: a.search_min_speed_m_s,
            max_m_s: a.search_max_speed_m_s,
            points: a.search_points,
            ..SpeedSearch::default()
        };
        let _ = critical_speed(&model, &setup, &search);
        let _ = tx.send(());
    });
    match rx.recv_timeout(HANG) {
        Ok(()) => Ok(true),
        Err(mpsc::RecvTimeoutError::Timeout) => Ok(false),
        Err(mpsc::RecvTimeoutError::Disconnected) => Err("panicked".into()),
    }
}

#[test]
fn every_mutation_is_loaded_and_bounded_or_refused_by_name() {
    let cases = cases();
    assert!(cases.len() >= 500, "{} cases", cases.len());
    let (mut loaded, mut refused) = (0, 0);
    for c in &cases {
        match outcome(c) {
            Ok(true) => loaded += 1,
            Ok(false) => panic!("{}: the plan or the search did not finish", c.what),
            Err(m) if m == "panicked" => panic!("{}: panicked", c.what),
            Err(m) => {
                refused += 1;
                let short = c.key.rsplit('.').next().unwrap();
                assert!(
                    m.contains(&c.key) || m.contains(short),
                    "{}: the error does not name the key: {m}",
                    c.what
                );
            }
        }
        // Every key has a default, except the fields of an array-of-tables entry
        // (`[[uncertainty.parameter]]`: its `key` and `distribution`), whose drop is refused
        // by name above.
        if c.what.ends_with("dropped") && !c.key.starts_with('[') {
            assert!(
                RigConfig::parse(&c.text, Path::new("fuzz.toml")).is_ok(),
                "{}",
                c.what
            );
        }
    }
    assert!(
        loaded > 0 && refused > 0,
        "{loaded} loaded, {refused} refused"
    );
    eprintln!(
        "{} mutations: {loaded} loaded, {refused} refused",
        cases.len()
    );
}

/// The values the issue saw hang the tool: refused at once, naming the key.
#[test]
fn the_reported_absurd_values_are_refused_with_their_range() {
    for (key, line) in [
        (
            "model.creep-regularisation-speed-m-s",
            "creep-regularisation-speed-m-s = 1e-320",
        ),
        ("wheelset.contact-spacing-m", "contact-spacing-m = 1e-320"),
        (
            "gyro.rotor-spin-inertia-kg-m2",
            "rotor-spin-inertia-kg-m2 = 1e308",
        ),
    ] {
        let text = base();
        let at = keys(&text).into_iter().find(|(k, _)| k == key).unwrap().1;
        let text = with_line(&text, at, |_| vec![line.to_string()]);
        let e = RigConfig::parse(&text, Path::new("fuzz.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && e.contains("must lie in ["), "{e}");
    }
}

/// The binary itself, on a sample: `run` (lockstep, a few ticks) and `critical-speed`.
#[test]
fn the_binary_exits_cleanly_on_a_sample_of_mutations() {
    let dir = std::env::temp_dir().join(format!("rig-sim-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = cases();
    for (i, c) in cases.iter().enumerate().step_by(23) {
        let path = dir.join(format!("c{i}.toml"));
        std::fs::write(&path, &c.text).unwrap();
        let instance = format!("t{}-fuzz{i}", std::process::id());
        let runs: [Vec<&str>; 2] = [
            vec![
                "run",
                "--clock",
                "virtual",
                "--time-scale",
                "0",
                "--duration",
                "0.02",
                "--no-can",
                "--instance",
                &instance,
            ],
            vec!["analyze", "critical-speed"],
        ];
        for args in runs {
            let mut child = Command::new(env!("CARGO_BIN_EXE_rig-sim"))
                .args(&args)
                .arg("--config")
                .arg(&path)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            let deadline = std::time::Instant::now() + HANG;
            let status = loop {
                if let Some(s) = child.try_wait().unwrap() {
                    break s;
                }
                if std::time::Instant::now() > deadline {
                    let _ = child.kill();
                    panic!("{}: rig-sim {} did not finish", c.what, args[0]);
                }
                std::thread::sleep(Duration::from_millis(20));
            };
            let mut err = String::new();
            std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
            let code = status.code().unwrap_or(-1);
            assert!(
                [0, 1, 3].contains(&code),
                "{}: rig-sim {} exited {code}: {err}",
                c.what,
                args[0]
            );
            assert!(!err.contains("panicked"), "{}: {err}", c.what);
        }
    }
}
