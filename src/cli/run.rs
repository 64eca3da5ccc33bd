//! `rig-sim run`: options to [`RunOptions`], the daemon, then the report on every exit.

use super::args::{ClockArg, RunArgs};
use super::{exit, load_model, resolve_setup};
use crate::daemon::{self, CanChoice, RunOptions, budget, report};
use crate::os::clock::ClockKind;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

pub fn main(args: &RunArgs) -> ExitCode {
    // First of all, so that a signal during start-up (config, plan, iceoryx2) is seen: the
    // daemon checks the flag between start-up phases and ends with its report.
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)) {
        eprintln!("rig-sim: error: cannot install the SIGINT/SIGTERM handler: {e}");
        return ExitCode::from(exit::FAILURE);
    }
    let opts = match options(args) {
        Ok(o) => o,
        Err(e) => {
            eprintln!(
                "rig-sim: error: {}",
                crate::echo::message(&format!("{e:#}"))
            );
            return ExitCode::from(exit::FAILURE);
        }
    };
    let budgets = opts.budgets.clone();
    let (report, error) = daemon::run(opts, stop);
    // The cause first and on its own; the report after it, and only if a tick ran (an
    // all-zero table would bury the cause).
    if let Some(e) = &error {
        eprintln!(
            "rig-sim: error: {}",
            crate::echo::message(&format!("{e:#}"))
        );
    }
    if error.is_none() || report.counters.ticks > 0 {
        eprintln!("{}", report.table());
    }
    let mut code = exit::OK;
    if let Some(path) = &args.report_json {
        let text = serde_json::to_string_pretty(&report.json()).expect("plain values");
        if let Err(e) = std::fs::write(path, text + "\n") {
            eprintln!(
                "rig-sim: error: cannot write --report-json {}: {e}",
                path.display()
            );
            code = exit::FAILURE;
        }
    }
    if let Some(path) = &args.hlog
        && let Err(e) = report.write_hlog(path)
    {
        eprintln!(
            "rig-sim: error: cannot write --hlog {}: {e:#}",
            path.display()
        );
        code = exit::FAILURE;
    }
    if error.is_some() {
        return ExitCode::from(exit::FAILURE);
    }
    let failures = budget::check(
        &budgets,
        &report.histograms,
        &report.rx_supervision,
        &report.reactions,
    );
    report::print_failures(&failures);
    if !failures.is_empty() {
        return ExitCode::from(exit::BUDGET_FAILED);
    }
    ExitCode::from(code)
}

fn options(args: &RunArgs) -> anyhow::Result<RunOptions> {
    let budgets = match &args.budget {
        Some(text) => budget::parse(text).map_err(|e| anyhow::anyhow!("--budget: {e}"))?,
        None => Vec::new(),
    };
    anyhow::ensure!(
        args.kick_y.is_finite() && args.kick_y.abs() <= crate::rig::build::MAX_KICK,
        "--kick-y {}: must be a finite displacement within ±{} m",
        args.kick_y,
        crate::rig::build::MAX_KICK
    );
    let (mut config, model) = load_model(&args.model)?;
    anyhow::ensure!(
        args.kick_y.abs() <= config.stops.lateral_m,
        "--kick-y {}: the kick would start the wheelset beyond its lateral stop (stops.lateral-m = {} m)",
        args.kick_y,
        config.stops.lateral_m
    );
    if let Some(rate) = args.rate {
        config.realtime.rate_hz = rate;
    }
    if let Some(cpu) = args.cpu {
        config.realtime.cpu = cpu;
    }
    if let Some(p) = args.priority {
        config.realtime.priority = p;
    }
    anyhow::ensure!(
        args.speed <= config.roller.max_speed_m_s,
        "--speed {} m/s is above roller.max-speed-m-s = {} m/s",
        args.speed,
        config.roller.max_speed_m_s
    );
    let setup = resolve_setup(&config, &args.setup);
    let can = if args.no_can {
        CanChoice::Off
    } else if let Some(iface) = &args.can {
        CanChoice::Required(iface.clone())
    } else {
        CanChoice::IfAvailable(config.can.interface.clone())
    };
    let clock = match args.clock {
        ClockArg::Wall => ClockKind::Wall,
        ClockArg::Virtual => ClockKind::Virtual {
            time_scale: args.time_scale,
        },
    };
    anyhow::ensure!(
        !args.hold || args.clock == ClockArg::Virtual,
        "--hold: only a lockstep run can be held (add --clock virtual; the wall clock is real time)"
    );
    let scenario = match &args.scenario {
        Some(path) => Some(crate::scenario::load(
            path,
            &crate::daemon::limits(&config),
        )?),
        None => None,
    };
    let instance = args
        .instance
        .clone()
        .unwrap_or_else(|| config.iceoryx2.instance.clone());
    if let Some(dir) = &args.record
        && !args.overwrite
        && std::fs::read_dir(dir).is_ok_and(|mut entries| entries.next().is_some())
    {
        anyhow::bail!(
            "--record {}: the directory is not empty (an earlier recording?); choose another or add --overwrite",
            dir.display()
        );
    }
    Ok(RunOptions {
        config,
        model,
        setup,
        clock,
        duration_s: args.duration,
        strict_rt: args.strict_rt,
        can,
        instance,
        initial_speed_m_s: args.speed,
        initial_kick_y_m: args.kick_y,
        budgets,
        scenario,
        record: args.record.clone(),
        record_formats: args.record_format.iter().fold(Vec::new(), |mut f, &x| {
            if !f.contains(&x) {
                f.push(x);
            }
            f
        }),
        hold: args.hold,
    })
}
