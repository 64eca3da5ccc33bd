//! What the user can type. Parsed by clap; turned into real objects in one place ([`super`]).

use crate::analysis::Grid;
use crate::analysis::boundary::Definition;
use crate::config::{FittedParameter, Scale};
use crate::echo::{Quoted, number};
use crate::identify::speeds::Arrangement;
use crate::model::{CoefficientSet, Gimbal};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "rig-sim",
    version,
    about = "Hardware-in-the-loop simulator of a scale wheelset with a gyroscopic damper on a roller rig"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Linear stability analysis (eigenvalues of the plant).
    #[command(subcommand)]
    Analyze(Analyze),
    /// Offline, faster-than-real-time run with the daemon's integrator.
    Simulate(SimulateArgs),
    /// The real-time daemon: plays the wheelset, roller and gimbal over SocketCAN and iceoryx2.
    Run(RunArgs),
    /// Control a running daemon: set speed 2.5 | fault laser stuck | status | ... (`ctl help`).
    Ctl(CtlArgs),
    /// Send a recorded session's frames (a candump log) onto a CAN interface.
    Replay(ReplayArgs),
    /// The daemons running on this machine: each instance with its tick (iceoryx2's service
    /// list, each asked through its control service).
    List,
    /// A live instrument panel in the browser: charts, latency histogram, counters, controls.
    Monitor(MonitorArgs),
    /// The iceoryx2 interfaces: `ipc layout` prints every payload's layout.
    #[command(subcommand)]
    Ipc(Ipc),
    /// The CAN side: `can check` loads the DBC and the mapping and prints the resolved plan.
    #[command(subcommand)]
    Can(Can),
    /// The plant as an FMI 3.0 co-simulation FMU: `fmu build` bundles rig_sim.fmu.
    #[command(subcommand)]
    Fmu(Fmu),
}

#[derive(Subcommand, Debug)]
pub enum Fmu {
    /// Bundles the FMU of a config: the model description (the config's values as start
    /// values), the shared library (librig_sim_fmu.so, built by `cargo build --release -p
    /// rig-sim -p rig-sim-fmu`) and the config itself (docs/fmu.md).
    Build(FmuBuildArgs),
}

#[derive(Args, Debug)]
pub struct FmuBuildArgs {
    /// The config file (default: config/rig.toml, else the built-in defaults).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Where to write the FMU.
    #[arg(long, value_name = "FILE", default_value = "rig_sim.fmu")]
    pub out: PathBuf,
    /// The FMU's shared library (default: librig_sim_fmu.so beside this rig-sim executable).
    #[arg(long, value_name = "FILE")]
    pub library: Option<PathBuf>,
}

#[derive(Subcommand, Debug)]
pub enum Can {
    /// The DBC and mapping of a config, compiled: each message's ID, direction, cycle, DLC
    /// and bound signals with their scale and unit conversion, the bus load at `can.bitrate`,
    /// warnings and errors (exit 1 with any error: the daemon refuses the same mapping).
    Check(CanCheckArgs),
}

#[derive(Args, Debug)]
pub struct CanCheckArgs {
    /// The config file (default: config/rig.toml, else the built-in defaults).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct MonitorArgs {
    /// The daemon's iceoryx2 instance (`rig-sim run --instance`).
    #[arg(long, value_name = "NAME", default_value = "default", value_parser = instance_name)]
    pub instance: String,
    /// Address and port to serve the page on; beyond loopback the controls need a token.
    #[arg(long, value_name = "ADDR:PORT", default_value = "127.0.0.1:8080")]
    pub listen: std::net::SocketAddr,
    /// The token the page must send with each control request (needed on a non-loopback
    /// address for the controls to work at all). A command line shows in `ps` to every user
    /// of the machine: prefer --control-token-file.
    #[arg(long, value_name = "TOKEN", conflicts_with = "control_token_file")]
    pub control_token: Option<String>,
    /// Read the control token from FILE (its first line; keep the file private).
    #[arg(long, value_name = "FILE")]
    pub control_token_file: Option<PathBuf>,
    /// A page origin besides the monitor's own that may open the live feed and send
    /// controls, as scheme://host[:port] (a reverse proxy in front of the monitor); repeat
    /// for several. On a loopback address its host is also accepted as the Host.
    #[arg(long, value_name = "ORIGIN", value_parser = crate::monitor::gate::parse_origin)]
    pub allow_origin: Vec<String>,
    /// Seconds of samples kept for the CSV download.
    #[arg(long, value_name = "S", default_value = "60", value_parser = history_seconds)]
    pub history: f64,
    /// Stop after S seconds (default: until SIGINT or SIGTERM).
    #[arg(long, value_name = "S", value_parser = positive)]
    pub duration: Option<f64>,
    /// The daemon's configuration, for the envelope the charts draw (end stops, flange
    /// clearance, laser range) [default: the built-in one, equal to config/rig.toml].
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

fn history_seconds(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("{} is not a number", Quoted(s)))?;
    if (1.0..=600.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{} s: must lie in [1, 600] s", number(v)))
    }
}

#[derive(Subcommand, Debug)]
pub enum Ipc {
    /// Every iceoryx2 payload: type name, size, alignment and each field's offset, size and
    /// type (what a C, C++ or Python client must declare).
    Layout(LayoutArgs),
}

#[derive(Args, Debug)]
pub struct LayoutArgs {
    /// JSON instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct CtlArgs {
    /// The daemon's iceoryx2 instance (`rig-sim run --instance`, default `iceoryx2.instance`).
    #[arg(value_name = "INSTANCE", value_parser = instance_name)]
    pub instance: String,
    /// The request, e.g. `set speed 2.5`, `fault laser stuck`, `fault LASER drop 0.3 for 2`,
    /// `clear`, `status`, `counters`. Negative numbers pass as they are (`kick -0.001`); a
    /// `--timeout S` among the words is the option, and a lone `--` is dropped.
    #[arg(value_name = "REQUEST", required = true, num_args = 1.., allow_hyphen_values = true)]
    pub words: Vec<String>,
    /// Seconds to wait for the answer (before the instance, or after the request).
    #[arg(long, value_name = "S", default_value = "5", value_parser = positive)]
    pub timeout: f64,
}

/// Which frames of a recording to send.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReplayFrames {
    /// The frames the daemon sent (the rig's sensor frames): stand in for the rig again.
    Sent,
    /// The frames the daemon received (the firmware's commands).
    Received,
    /// Every frame, in the order recorded.
    All,
}

#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// A candump log (`--record DIR` writes DIR/can.log) or rig-sim's MCAP recording
    /// (DIR/recording.mcap, `--record-format mcap`: its /rig/can frames).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// The interface to send on.
    #[arg(
        long,
        value_name = "IFACE",
        required_unless_present = "to",
        conflicts_with = "to"
    )]
    pub can: Option<String>,
    /// Write the schedule instead of sending: each chosen frame at its due time from the
    /// start (after --time-scale), as a candump log line on interface `replay`, to FILE
    /// ("-": stdout). No interface needed.
    #[arg(long, value_name = "FILE")]
    pub to: Option<PathBuf>,
    /// Recorded seconds per wall second: 2 plays twice as fast; 0 sends back to back.
    #[arg(long, value_name = "X", default_value = "1", allow_negative_numbers = true, value_parser = non_negative)]
    pub time_scale: f64,
    /// Which frames to send (lines without a direction flag count as sent).
    #[arg(long, value_enum, default_value = "sent")]
    pub frames: ReplayFrames,
}

#[derive(Subcommand, Debug)]
pub enum Analyze {
    /// The critical speed judged by mode: every unstable interval of the wheelset's and the
    /// gimbal's modes, and the wheelset's lowest crossing that amplifies (`--definition
    /// first-crossing`: the lowest of any eigenvalue; `constant-speed`: a dwell-growth rule).
    CriticalSpeed(CriticalArgs),
    /// The (v, Omega) stability map (the paper's Figure 3).
    Map(MapArgs),
    /// For each gear ratio the wheelset's boundary and the gimbal's growth below it, and the
    /// best ratio by a stated criterion.
    GearRatio(GearArgs),
    /// Dimensionless coefficients derived from the SI table beside the printed ones.
    Coefficients(CoefficientsArgs),
    /// Hunting limit-cycle amplitude against speed, nonlinear plant (from rest, from a large
    /// cycle, and a slow ramp-down).
    Bifurcation(BifurcationArgs),
    /// Hunting frequency against speed from simulated runs (the paper's Figure 6).
    Campbell(CampbellArgs),
    /// Monte Carlo over the `[[uncertainty.parameter]]` distributions: the distribution of the
    /// hunting boundary and a sensitivity ranking; shards (`--shard K/N --out FILE`) merge
    /// exactly (`--merge FILES`).
    Uncertainty(UncertaintyArgs),
    /// Fits the config's `[[identify.parameter]]` (and each recording's initial state) to
    /// recorded runs: values with standard errors, correlations, what cannot be told apart,
    /// the residual per recording, the predicted critical speeds; `--write-config` keeps them.
    /// With `--critical-speed` / `--hunting-frequency` instead of recordings: the fit to
    /// measured onsets (the paper's data), every distinct answer and the curves they leave.
    Identify(IdentifyArgs),
}

#[derive(Args, Debug)]
pub struct IdentifyArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Recorded runs: rig-sim's samples.csv (or a `--record` directory holding one), CSVs
    /// whose columns `--map` names, or candump logs (the rig's frames, decoded through the
    /// config's DBC and mapping). Each run keeps one gimbal set-up.
    #[arg(
        value_name = "CSV",
        required_unless_present_any = ["critical_speed", "hunting_frequency"],
        conflicts_with_all = ["critical_speed", "hunting_frequency"]
    )]
    pub recordings: Vec<PathBuf>,
    /// Fit to a measured critical speed instead of recordings: `clamped=M_S` or `free=M_S`
    /// (the paper's: `--critical-speed clamped=2.70 --critical-speed free=3.20`).
    #[arg(long, value_name = "GIMBAL=M_S", value_parser = arrangement_value)]
    pub critical_speed: Vec<(Arrangement, f64)>,
    /// ... or a measured hunting frequency at the onset: `clamped=HZ` or `free=HZ`.
    #[arg(long, value_name = "GIMBAL=HZ", value_parser = arrangement_value)]
    pub hunting_frequency: Vec<(Arrangement, f64)>,
    /// The measured critical speeds' standard uncertainty, m/s.
    #[arg(long, value_name = "M_S", default_value_t = 0.01, value_parser = positive)]
    pub speed_sigma: f64,
    /// ASSUMPTION (not measured): the onset-definition uncertainty of a critical speed, m/s:
    /// the spread between the linear hunting boundary the fit computes, the nonlinear fold
    /// and an onset observed on a rig, 10-50 mm/s. Each critical speed is weighed with
    /// sqrt(speed-sigma^2 + this^2), in the fit and its standard errors (those from
    /// --speed-sigma alone printed beside them); 0: the measurement's alone.
    #[arg(long, value_name = "M_S", default_value_t = 0.03, value_parser = non_negative)]
    pub onset_definition_sigma: f64,
    /// The measured hunting frequencies' standard uncertainty, Hz.
    #[arg(long, value_name = "HZ", default_value_t = 0.05, value_parser = positive)]
    pub frequency_sigma: f64,
    /// Fit these instead of the config's `[[identify.parameter]]`: `KEY=FROM..TO`, or
    /// `KEY=FROM..TO:log` (e.g. `--parameter fit.creep-scale=0.25..4:log`).
    #[arg(long, value_name = "KEY=FROM..TO[:log]", value_parser = fitted_parameter)]
    pub parameter: Vec<FittedParameter>,
    /// Points along the first parameter of each datum's level curve (two fitted parameters,
    /// `--critical-speed` and `--hunting-frequency` only; 0: none).
    #[arg(long, value_name = "N", default_value_t = 21, value_parser = clap::value_parser!(u32).range(0..=400))]
    pub curve_points: u32,
    /// The columns of foreign CSVs (TOML): `time`, `laser-y` and `roller-speed`, each
    /// `{ column = "NAME", unit = "UNIT" }`, `gimbal = "clamped" | "free"`, `rotor =
    /// "passive" | RAD_S`, and for a free run optionally `gimbal-xi = { column, unit }`.
    #[arg(long, value_name = "FILE")]
    pub map: Option<PathBuf>,
    /// Fit each recording from this time on, s.
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = finite)]
    pub from: Option<f64>,
    /// ... up to this time, s.
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = finite)]
    pub to: Option<f64>,
    /// Starts of the fit [default: the config's `identify.starts`].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=64))]
    pub starts: Option<u32>,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
    /// Also the modal route: a damped sinusoid per recording (a kick decay at one speed; skip
    /// its first transient with --from), and the parameters fitted to those modes against the
    /// linear model's eigenvalues.
    #[arg(long)]
    pub modal: bool,
    /// Fit the laser alone: leave out a free run's gimbal angle (samples.csv's
    /// `gimbal_xi_rad`, a map's `gimbal-xi`, a candump log's `gimbal.xi`).
    #[arg(long)]
    pub no_gimbal_channel: bool,
    /// Write a plot per recording (measured and fitted laser reading, SVG) into DIR.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Write the config with the fitted values to FILE (the loaded file's text, comments
    /// kept, the fitted keys changed).
    #[arg(long, value_name = "FILE")]
    pub write_config: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct UncertaintyArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Number of samples of the whole study (a shard runs its part of them).
    /// (At most 10 million in one run: every sample is kept; split bigger studies into shards.)
    #[arg(long, value_name = "N", default_value_t = 10_000,
          value_parser = clap::value_parser!(u64).range(1..=10_000_000_000))]
    pub samples: u64,
    /// Seed of the study: sample i draws from a stream of (seed, i).
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Report the share of samples hunting below this speed, m/s [default: the config's
    /// `uncertainty.below-m-s`].
    #[arg(long, value_name = "M_S", value_parser = positive)]
    pub below: Option<f64>,
    /// Run only shard K of N (1-based; contiguous index ranges); needs --out.
    #[arg(long, value_name = "K/N", value_parser = shard, requires = "out")]
    pub shard: Option<(u64, u64)>,
    /// Write every sample (drawn values and results) to FILE as JSON, for --merge.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Merge shard files written by --shard K/N --out into the study's result.
    #[arg(long, value_name = "FILE", num_args = 1..,
          conflicts_with_all = ["shard", "out", "samples", "seed", "scan_step", "config"])]
    pub merge: Vec<PathBuf>,
    /// Speed step of each sample's scan for the boundary, m/s.
    #[arg(long, value_name = "M_S", default_value_t = 0.02, value_parser = scan_step)]
    pub scan_step: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write the histogram and the sensitivity ranking as an SVG figure.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
}

fn shard(s: &str) -> Result<(u64, u64), String> {
    let (k, n) = s.split_once('/').ok_or("must be K/N, e.g. 3/8")?;
    let (k, n): (u64, u64) = (
        k.trim()
            .parse()
            .map_err(|_| format!("K in {} is not a whole number", Quoted(s)))?,
        n.trim()
            .parse()
            .map_err(|_| format!("N in {} is not a whole number", Quoted(s)))?,
    );
    if n == 0 || n > 100_000 || k == 0 || k > n {
        return Err(format!("{}: need 1 <= K <= N <= 100000", Quoted(s)));
    }
    Ok((k, n))
}

fn scan_step(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("{} is not a number", Quoted(s)))?;
    if (1e-4..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "{} m/s: the scan step must lie in 0.0001..1 m/s",
            number(v)
        ))
    }
}

/// Options every model command takes.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// Rig configuration file [default: config/rig.toml, or built-in defaults if absent].
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Coefficient set [default: the config's `model.coefficients`].
    #[arg(long, value_enum)]
    pub coefficients: Option<CoefficientSet>,
}

/// Gimbal and rotor options.
#[derive(Args, Debug, Clone)]
pub struct SetupArgs {
    /// Gimbal clamped or free [default: the config's `gimbal.state`].
    #[arg(long, value_enum)]
    pub gimbal: Option<Gimbal>,
    /// Rotor driven at this fixed speed (active damper).
    #[arg(
        long,
        value_name = "RAD_S",
        conflicts_with = "gear_ratio",
        allow_negative_numbers = true,
        value_parser = finite
    )]
    pub omega: Option<f64>,
    /// Rotor driven by the axle, Omega = N v / r0 (passive damper).
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = finite)]
    pub gear_ratio: Option<f64>,
}

#[derive(Args, Debug)]
pub struct CriticalArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Which crossing is the critical speed: by mode, the wheelset's lowest crossing into an
    /// interval that amplifies beyond `analysis.hunting-amplification`; the lowest of any
    /// eigenvalue (gimbal-mode islands included); or the constant-speed dwell-growth rule.
    #[arg(long, value_enum, default_value = "hunting-boundary")]
    pub definition: Definition,
    /// Also follow the nonlinear plant's hunting cycle down to its subcritical fold (as
    /// `analyze bifurcation` does; always with `--definition constant-speed`).
    #[arg(long)]
    pub fold: bool,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct MapArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Gimbal clamped or free [default: free].
    #[arg(long, value_enum, default_value = "free")]
    pub gimbal: Gimbal,
    /// Gear ratio of the line drawn on the SVG [default: the config's `gimbal.gear-ratio`].
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = finite)]
    pub gear_ratio: Option<f64>,
    /// Running speeds, m/s.
    #[arg(long, value_name = "MIN:MAX:N", default_value = "0.2:6:200")]
    pub v: Grid,
    /// Rotor speeds, rad/s.
    #[arg(
        long,
        value_name = "MIN:MAX:N",
        default_value = "0:1000:200",
        allow_hyphen_values = true
    )]
    pub omega: Grid,
    /// Write the map as CSV (`-` for standard output).
    #[arg(long, value_name = "FILE|-")]
    pub csv: Option<PathBuf>,
    /// Write the map as an SVG figure.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct GearArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Smallest gear ratio.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = finite)]
    pub from: f64,
    /// Largest gear ratio.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true, value_parser = finite)]
    pub to: f64,
    /// Number of ratios from `--from` to `--to`, both included.
    #[arg(long, default_value_t = 41)]
    pub steps: usize,
    /// Which critical speed picks the best ratio (all three are reported; hunting-boundary with
    /// the gimbal criterion).
    #[arg(long, value_enum, default_value = "hunting-boundary")]
    pub definition: Definition,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct CoefficientsArgs {
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Running speed, m/s.
    #[arg(long, value_name = "V", allow_negative_numbers = true, value_parser = finite)]
    pub speed: f64,
    /// Simulated duration, s.
    #[arg(long, value_name = "S", value_parser = positive)]
    pub duration: f64,
    /// Initial lateral displacement, m.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 1e-3,
        allow_negative_numbers = true,
        value_parser = finite
    )]
    pub kick_y: f64,
    /// Write every step as CSV (`-` for standard output).
    #[arg(long, value_name = "FILE|-")]
    pub csv: Option<PathBuf>,
}

/// Which clock drives `rig-sim run`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClockArg {
    /// Real time: absolute CLOCK_MONOTONIC deadlines.
    Wall,
    /// Lockstep: simulated time, at --time-scale.
    Virtual,
}

fn positive_rate(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("{} is not a number", Quoted(s)))?;
    if v.is_finite() && v > 0.0 && v <= 100_000.0 {
        Ok(v)
    } else {
        Err(format!(
            "{} Hz: the rate must lie in (0, 100000] Hz",
            number(v)
        ))
    }
}

/// Any finite number (NaN and the infinities are a bad command line, exit 2, naming the flag).
/// `clamped=X` or `free=X`, X a positive number.
fn arrangement_value(s: &str) -> Result<(Arrangement, f64), String> {
    let (name, value) = s.split_once('=').ok_or_else(|| {
        format!(
            "{}: expected GIMBAL=VALUE, GIMBAL clamped or free",
            Quoted(s)
        )
    })?;
    let arrangement = match name.trim() {
        "clamped" => Arrangement::Clamped,
        "free" => Arrangement::Free,
        other => {
            return Err(format!(
                "{}: the gimbal is \"clamped\" or \"free\"",
                Quoted(other)
            ));
        }
    };
    Ok((arrangement, positive(value.trim())?))
}

/// `KEY=FROM..TO` or `KEY=FROM..TO:log`.
fn fitted_parameter(s: &str) -> Result<FittedParameter, String> {
    let (key, range) = s
        .split_once('=')
        .ok_or_else(|| format!("{}: expected KEY=FROM..TO[:log]", Quoted(s)))?;
    let (range, scale) = match range.rsplit_once(':') {
        Some((r, "log")) => (r, Scale::Log),
        Some((r, "linear")) => (r, Scale::Linear),
        Some((_, other)) => {
            return Err(format!(
                "{}: the scale is \"log\" or \"linear\"",
                Quoted(other)
            ));
        }
        None => (range, Scale::Linear),
    };
    let (from, to) = range
        .split_once("..")
        .ok_or_else(|| format!("{}: expected FROM..TO", Quoted(range)))?;
    Ok(FittedParameter {
        key: key.trim().to_string(),
        from: finite(from.trim())?,
        to: finite(to.trim())?,
        scale,
    })
}

fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("{} is not a number", Quoted(s)))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{}: must be a finite number", number(v)))
    }
}

/// A `--budget` list that parses (checked again, with the run's histograms, at start).
fn budget_list(s: &str) -> Result<String, String> {
    crate::daemon::budget::parse(s)
        .map(|_| s.to_string())
        .map_err(|e| e.to_string())
}

fn non_negative(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("{} is not a number", Quoted(s)))?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "{}: must be a finite number of at least 0",
            number(v)
        ))
    }
}

pub(super) fn positive(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("{} is not a number", Quoted(s)))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "{}: must be a finite number greater than 0",
            number(v)
        ))
    }
}

fn instance_name(s: &str) -> Result<String, String> {
    let ok = !s.is_empty()
        && s.len() <= 64
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(s.to_owned())
    } else {
        Err(format!(
            "{}: an instance name is 1 to 64 letters, digits, '-' or '_'",
            Quoted(s)
        ))
    }
}

#[derive(Args, Debug)]
pub struct RunArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Loop rate in Hz [default: the config's `realtime.rate-hz`].
    #[arg(long, value_name = "HZ", value_parser = positive_rate)]
    pub rate: Option<f64>,
    /// CPU the real-time thread is pinned to [default: `realtime.cpu`].
    #[arg(long, value_name = "N")]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority, 1 to 99 [default: `realtime.priority`].
    #[arg(long, value_name = "P", value_parser = clap::value_parser!(i32).range(1..=99))]
    pub priority: Option<i32>,
    /// Fail instead of warning when SCHED_FIFO, the CPU pinning or mlockall is refused.
    #[arg(long)]
    pub strict_rt: bool,
    /// wall: real time; virtual: lockstep at --time-scale.
    #[arg(long, value_enum, default_value = "wall")]
    pub clock: ClockArg,
    /// Lockstep only: simulated seconds per wall second; 0 = as fast as possible.
    #[arg(long, value_name = "X", allow_negative_numbers = true, value_parser = non_negative, default_value = "1")]
    pub time_scale: f64,
    /// Lockstep only: start held at t = 0; the control service's `step N`, `advance S`,
    /// `run` and `pause` (`rig-sim ctl`, the kit, the monitor) drive the clock.
    #[arg(long)]
    pub hold: bool,
    /// Stop after this many simulated seconds [default: run until Ctrl-C or SIGTERM].
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = positive)]
    pub duration: Option<f64>,
    /// CAN on IFACE; the daemon does not start if it cannot be opened.
    #[arg(long, value_name = "IFACE", conflicts_with = "no_can")]
    pub can: Option<String>,
    /// No CAN at all (iceoryx2 only).
    #[arg(long)]
    pub no_can: bool,
    /// iceoryx2 instance name: services are rig-sim/<INSTANCE>/... [default: `iceoryx2.instance`].
    #[arg(long, value_name = "NAME", value_parser = instance_name)]
    pub instance: Option<String>,
    /// The roller already runs at this speed (and setpoint) at t = 0, m/s.
    #[arg(long, value_name = "V", allow_negative_numbers = true, value_parser = non_negative, default_value = "0")]
    pub speed: f64,
    /// Initial lateral displacement of the wheelset, m.
    #[arg(
        long,
        value_name = "M",
        default_value = "0",
        allow_negative_numbers = true,
        value_parser = finite
    )]
    pub kick_y: f64,
    /// Write the report as JSON to FILE on exit.
    #[arg(long, value_name = "FILE")]
    pub report_json: Option<PathBuf>,
    /// Write the histograms as an HdrHistogram interval log to FILE on exit.
    #[arg(long, value_name = "FILE")]
    pub hlog: Option<PathBuf>,
    /// Jitter budgets, e.g. wakeup_latency.p99=200us,compute.max=50us, and the device's own:
    /// rx.MSG.period.p99=12ms, rx.MSG.timeouts.max=0, rx.MSG.misses.max=N,
    /// reaction.NAME.p99=50ms, reaction.NAME.unanswered.max=N; exit code 4 if one fails.
    #[arg(long, value_name = "LIST", value_parser = budget_list)]
    pub budget: Option<String>,
    /// Play a scenario file (config/scenarios/*.toml); its duration-s applies unless
    /// --duration is given.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Record every CAN frame sent and received (DIR/can.log, candump format) and every
    /// state sample (DIR/samples.csv). An existing directory that is not empty is refused
    /// (an earlier recording) unless --overwrite is given.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Let --record write into a directory that already holds files (replacing can.log,
    /// samples.csv, recording.mcap and recording.mf4; those of formats not written this time
    /// are removed).
    #[arg(long, requires = "record")]
    pub overwrite: bool,
    /// What --record writes, one or several (comma-separated or repeated): `csv` (can.log and
    /// samples.csv, the default), `mcap` (DIR/recording.mcap: state and CAN channels, JSON
    /// with schemas), `mf4` (DIR/recording.mf4: ASAM MDF 4.10, the state as channels with
    /// units, the CAN frames as ASAM bus logging); docs/scenarios.md.
    #[arg(long, value_name = "LIST", requires = "record", value_delimiter = ',',
          value_parser = crate::record::Format::parse, default_value = "csv")]
    pub record_format: Vec<crate::record::Format>,
}

/// Options of the limit-cycle commands.
#[derive(Args, Debug, Clone)]
pub struct CycleArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub setup: SetupArgs,
    /// Running speeds, m/s.
    #[arg(long, value_name = "MIN:MAX:N", default_value = "1:6:26")]
    pub v: Grid,
    /// Simulated seconds each run settles before it is measured.
    #[arg(long, value_name = "S", default_value_t = 60.0, value_parser = non_negative)]
    pub settle: f64,
    /// Simulated seconds measured after settling.
    #[arg(long, value_name = "S", default_value_t = 10.0, value_parser = positive)]
    pub measure: f64,
}

#[derive(Args, Debug)]
pub struct BifurcationArgs {
    #[command(flatten)]
    pub cycle: CycleArgs,
    /// Deceleration of the ramp-down, m/s^2.
    #[arg(long, value_name = "M_S2", default_value_t = 0.01, value_parser = positive)]
    pub ramp_rate: f64,
    /// Speed step of the continuation near onset, m/s [default: 0.2 % of the linear critical
    /// speed]: the fold and the onset are found to within one step.
    #[arg(long, value_name = "M_S", value_parser = positive)]
    pub step: Option<f64>,
    /// Longest simulated time at each continuation speed before the cycle counts as lost, s.
    #[arg(long, value_name = "S", default_value_t = 120.0, value_parser = positive)]
    pub max_dwell: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write the diagram as an SVG figure.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct CampbellArgs {
    #[command(flatten)]
    pub cycle: CycleArgs,
    /// Write the points as CSV (`-` for standard output).
    #[arg(long, value_name = "FILE|-")]
    pub csv: Option<PathBuf>,
    /// Write the diagram as an SVG figure.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
}
