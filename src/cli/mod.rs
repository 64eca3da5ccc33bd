//! The command line: parse, build the real objects once, run, map the outcome to an exit code.

mod analyze;
pub mod args;
mod critical;
mod ctl;
mod fmu;
mod identify;
mod identify_shared;
mod identify_speeds;
mod monitor;
mod nonlinear;
mod output;
mod replay;
mod run;
mod simulate;
mod uncertainty;

use crate::analysis::SearchError;
use crate::config::RigConfig;
use crate::model::RigModel;
use crate::model::Rotor;
use crate::model::rig::Setup;
use args::{Analyze, Cli, Command, Ipc, ModelArgs, SetupArgs};
use clap::Parser;
use std::io::Write;
use std::process::ExitCode;

/// Exit codes (also in the README).
pub mod exit {
    pub const OK: u8 = 0;
    /// A runtime failure: unreadable or invalid config, I/O error.
    pub const FAILURE: u8 = 1;
    /// The command line itself was wrong (clap's own code).
    pub const USAGE: u8 = 2;
    /// The analysis has no answer in the searched range (for example no stability crossing),
    /// or one it cannot stand behind (`analyze identify`'s verdict).
    pub const NO_RESULT: u8 = 3;
    /// `rig-sim run --budget`: a jitter budget was exceeded.
    pub const BUDGET_FAILED: u8 = 4;
}

/// An answer the command printed but cannot stand behind (exit 3, [`exit::NO_RESULT`]).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NoAnswer(pub String);

pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(), // --help, --version: stdout, exit 0
        Err(e) => {
            // clap quotes the argument it refused whole: a 10 MB argument stays one line.
            eprintln!(
                "{}",
                crate::echo::message(e.render().to_string().trim_end())
            );
            return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
        }
    };
    // A closed standard output (`rig-sim analyze ... | head`) ends a command quietly, as a
    // Unix filter ends: by SIGPIPE's default action (exit status 141 in a shell), never a
    // panic. Not the daemon and the monitor: their output is their report and their sockets,
    // and a reader that goes away must not end them (they keep SIGPIPE ignored).
    if !matches!(cli.command, Command::Run(_) | Command::Monitor(_)) {
        // SAFETY: restoring a signal's default disposition, before any other thread exists.
        unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    }
    // A file-size limit (`ulimit -f`) makes a write past it fail with EFBIG, a counted write
    // error, instead of SIGXFSZ's default action killing the process before its report.
    // SAFETY: ignoring a signal, before any other thread exists.
    unsafe { libc::signal(libc::SIGXFSZ, libc::SIG_IGN) };
    match &cli.command {
        Command::Run(args) => return run::main(args),
        Command::Ctl(args) => return ctl::main(args),
        _ => {}
    }
    match run(cli) {
        Ok(()) => ExitCode::from(exit::OK),
        Err(err) => {
            if output::is_broken_pipe(&err) {
                return ExitCode::from(exit::OK);
            }
            eprintln!(
                "rig-sim: error: {}",
                crate::echo::message(&format!("{err:#}"))
            );
            let code = if err.downcast_ref::<SearchError>().is_some()
                || err.downcast_ref::<NoAnswer>().is_some()
            {
                exit::NO_RESULT
            } else {
                exit::FAILURE
            };
            ExitCode::from(code)
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Analyze(Analyze::CriticalSpeed(a)) => critical::critical_speed(&a),
        Command::Analyze(Analyze::Map(a)) => analyze::map(&a),
        Command::Analyze(Analyze::GearRatio(a)) => critical::gear_ratio(&a),
        Command::Analyze(Analyze::Coefficients(a)) => analyze::coefficients(&a),
        Command::Analyze(Analyze::Bifurcation(a)) => nonlinear::bifurcation(&a),
        Command::Analyze(Analyze::Campbell(a)) => nonlinear::campbell(&a),
        Command::Analyze(Analyze::Uncertainty(a)) => uncertainty::run(&a),
        Command::Analyze(Analyze::Identify(a)) => identify::run(&a),
        Command::Simulate(a) => simulate::run(&a),
        Command::Replay(a) => replay::run(&a),
        Command::List => list(),
        Command::Ipc(Ipc::Layout(a)) => layout(&a),
        Command::Can(args::Can::Check(a)) => can_check(&a),
        Command::Monitor(a) => monitor::run(&a),
        Command::Fmu(args::Fmu::Build(a)) => fmu::build(&a),
        Command::Run(_) | Command::Ctl(_) => {
            unreachable!("handled in main: they have their own exit codes")
        }
    }
}

/// `rig-sim list`: every instance with a state service, and whether its daemon answers.
fn list() -> anyhow::Result<()> {
    use iceoryx2::prelude::*;
    set_log_level(LogLevel::Error);
    let mut instances = std::collections::BTreeSet::new();
    ipc::Service::list(Config::global_config(), |d| {
        let name = d.static_details.name().as_str();
        if let Some(rest) = name.strip_prefix("rig-sim/")
            && let Some(instance) = rest.strip_suffix("/state")
        {
            instances.insert(instance.to_string());
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow::anyhow!("cannot list the iceoryx2 services: {e:?}"))?;
    let mut out = output::create(std::path::Path::new("-"))?;
    if instances.is_empty() {
        writeln!(out, "no rig-sim daemon is running")?;
    }
    for i in &instances {
        let c = crate::ctl::client::Counters::of(i, std::time::Duration::from_millis(500));
        match c {
            Ok(c) => writeln!(out, "{i}\trunning, tick {}", c.tick)?,
            Err(_) => writeln!(out, "{i}\tnot answering (starting, stopped or stale)")?,
        }
    }
    out.flush()?;
    Ok(())
}

fn can_check(a: &args::CanCheckArgs) -> anyhow::Result<()> {
    let config = RigConfig::load_or_default(a.config.as_deref())?;
    let compiled = crate::can::plan::load::load(&config).map_err(anyhow::Error::msg)?;
    let text =
        crate::can::plan::check::text(&compiled, config.can.bitrate, config.can.data_bitrate);
    let mut out = output::create(std::path::Path::new("-"))?;
    out.write_all(text.as_bytes())?;
    out.flush()?;
    if !compiled.errors.is_empty() {
        anyhow::bail!("the mapping has {} error(s)", compiled.errors.len());
    }
    Ok(())
}

fn layout(a: &args::LayoutArgs) -> anyhow::Result<()> {
    let l = crate::layout::all();
    let text = match a.json {
        true => serde_json::to_string_pretty(&l)? + "\n",
        false => crate::layout::table(&l),
    };
    let mut out = output::create(std::path::Path::new("-"))?;
    out.write_all(text.as_bytes())?;
    Ok(out.flush()?)
}

/// The config and the model it describes, with the command line's overrides.
fn load_model(args: &ModelArgs) -> anyhow::Result<(RigConfig, RigModel)> {
    let config = RigConfig::load_or_default(args.config.as_deref())?;
    let model = config.model(args.coefficients);
    Ok((config, model))
}

/// The gimbal and rotor setup: command line first, then the config.
/// The clamp and the rotor are independent: `--gimbal locked` keeps the rotor's mode.
fn resolve_setup(config: &RigConfig, args: &SetupArgs) -> Setup {
    let base = config.gimbal.setup();
    let with_rotor = match (args.omega, args.gear_ratio) {
        (Some(rotor_rad_s), _) => Setup {
            rotor: Rotor::Driven { rotor_rad_s },
            ..base
        },
        (None, Some(gear_ratio)) => Setup {
            rotor: Rotor::Passive,
            gear_ratio,
            ..base
        },
        (None, None) => base,
    };
    with_rotor.with_gimbal(args.gimbal.unwrap_or(base.gimbal))
}
