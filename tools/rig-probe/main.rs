//! `rig-probe`: the DAQ's side of rig-sim. Subscribes to the daemon over iceoryx2 or SocketCAN
//! (decoding frames with the DBC file), prints or records CSV, sends commands, and reports the
//! end-to-end latency from the daemon's sample time to receipt.

mod can;
mod ipc_sub;
mod send;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "rig-probe",
    version,
    about = "DAQ-side probe for rig-sim: subscribe, record, command"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Receive the daemon's samples over iceoryx2.
    Ipc(ipc_sub::IpcArgs),
    /// Receive and decode the daemon's frames over SocketCAN with the DBC file.
    Can(can::CanArgs),
    /// Send one command over iceoryx2 or CAN.
    Send(send::SendArgs),
}

/// Exit codes: 0 done, 1 runtime error, 2 bad command line (clap's), and this one for
/// `ipc --require-contiguous` when a sequence number was missing or nothing arrived.
pub const EXIT_GAP: u8 = 3;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Cmd::Ipc(a) => ipc_sub::run(&a),
        Cmd::Can(a) => can::run(&a),
        Cmd::Send(a) => send::run(&a),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("rig-probe: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// Stops a receive loop on Ctrl-C or SIGTERM.
fn stop_flag() -> anyhow::Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::Relaxed))?;
    Ok(stop)
}

/// A CSV sink: a file, or stdout for "-".
fn csv_out(path: &Option<std::path::PathBuf>) -> anyhow::Result<Option<Box<dyn std::io::Write>>> {
    use anyhow::Context;
    Ok(match path {
        None => None,
        Some(p) if p.as_os_str() == "-" => {
            Some(Box::new(std::io::BufWriter::new(std::io::stdout())))
        }
        Some(p) => Some(Box::new(std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        ))),
    })
}
