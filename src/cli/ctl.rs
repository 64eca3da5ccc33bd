//! `rig-sim ctl INSTANCE REQUEST...`: prints the daemon's answer. Exit 0 done, 1 refused or
//! no answer, 2 a request the daemon did not understand.

use super::args::CtlArgs;
use super::exit;
use crate::ctl::client;
use crate::ctl::payload::status;
use crate::scenario::words::USAGE;
use std::process::ExitCode;
use std::time::Duration;

pub fn main(args: &CtlArgs) -> ExitCode {
    let words = args.words.join(" ");
    if words == "help" {
        println!("requests: {USAGE}");
        return ExitCode::from(exit::OK);
    }
    match client::request(
        &args.instance,
        &words,
        Duration::from_secs_f64(args.timeout),
    ) {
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
            eprintln!("rig-sim: error: {e:#}");
            ExitCode::from(exit::FAILURE)
        }
    }
}
