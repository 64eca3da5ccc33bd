//! rig-sim: a hardware-in-the-loop stand-in for a scale railway wheelset with a passive
//! gyroscopic damper on a roller rig.
//!
//! - [`model`]: the physics (parameters, coefficient sets, the plant), pure and I/O-free.
//! - [`integrator`]: the fixed-step RK4 the daemon and the offline simulator share.
//! - [`analysis`]: eigenvalues, critical speed, stability maps, gear-ratio design.
//! - [`config`]: `config/rig.toml`, loaded and validated.
//! - [`fmu`]: the plant as an FMI 3.0 co-simulation FMU (docs/fmu.md).
//! - [`layout`]: the iceoryx2 payloads' layouts as data (`rig-sim ipc layout`).

/// `eprintln!` for the whole library, that never panics: a standard error closed under the
/// process (`rig-sim run 2>&1 >/dev/null | head -c 10`, EPIPE) is not a crash. The message is
/// lost, the run goes on, its report still goes to `--report-json` and the exit code stays
/// the run's. (Defined before the modules, it shadows std's macro in all of them.)
macro_rules! eprintln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

pub mod analysis;
pub mod can;
pub mod cli;
pub mod config;
pub mod ctl;
pub mod daemon;
pub mod echo;
pub mod faults;
pub mod ffi;
pub mod fmu;
pub mod identify;
pub mod integrator;
pub mod ipc;
pub mod layout;
pub mod model;
pub mod monitor;
pub mod os;
pub mod plot;
pub mod record;
pub mod rig;
pub mod scenario;
pub mod sim;
pub mod telemetry;
pub mod worker;
