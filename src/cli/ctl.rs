//! `rig-sim ctl INSTANCE REQUEST...`: prints the daemon's answer. Exit 0 done, 1 refused or
//! no answer, 2 a request the daemon did not understand.

use super::args::CtlArgs;
use super::exit;
use crate::ctl::client;
use crate::ctl::payload::status;
use crate::scenario::words::USAGE;
use std::process::ExitCode;
use std::time::Duration;

/// The request's words without the options written among them: `--timeout S` (or
/// `--timeout=S`) after the request, and a lone `--` (the end of options). Err: a bad value.
fn split_options(words: &[String], mut timeout: f64) -> Result<(Vec<&str>, f64), String> {
    let mut out = Vec::new();
    let mut it = words.iter();
    while let Some(w) = it.next() {
        let value = match w.as_str() {
            "--" => continue,
            "--timeout" => Some(
                it.next()
                    .ok_or("--timeout needs a value, seconds")?
                    .as_str(),
            ),
            other => other.strip_prefix("--timeout="),
        };
        match value {
            Some(v) => {
                timeout = super::args::positive(v).map_err(|e| format!("--timeout {v}: {e}"))?
            }
            None => out.push(w.as_str()),
        }
    }
    Ok((out, timeout))
}

pub fn main(args: &CtlArgs) -> ExitCode {
    let (words, timeout) = match split_options(&args.words, args.timeout) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("rig-sim: error: {}", crate::echo::message(&e.to_string()));
            return ExitCode::from(exit::USAGE);
        }
    };
    let words = words.join(" ");
    if words == "help" {
        println!("requests: {USAGE}");
        return ExitCode::from(exit::OK);
    }
    match client::request(&args.instance, &words, Duration::from_secs_f64(timeout)) {
        Ok(r) => {
            let code = match r.status {
                status::DONE => exit::OK,
                status::BAD_REQUEST => exit::USAGE,
                _ => exit::FAILURE,
            };
            if code == exit::OK {
                println!("{}", r.message());
            } else {
                eprintln!("rig-sim: {}", r.message());
            }
            ExitCode::from(code)
        }
        Err(e) => {
            eprintln!(
                "rig-sim: error: {}",
                crate::echo::message(&format!("{e:#}"))
            );
            ExitCode::from(exit::FAILURE)
        }
    }
}
