//! What the user can type. Parsed by clap; turned into real objects in one place ([`super`]).

use crate::analysis::Grid;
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
}

#[derive(Subcommand, Debug)]
pub enum Analyze {
    /// The lowest running speed where the leading eigenvalue crosses into the right half-plane.
    CriticalSpeed(CriticalArgs),
    /// The (v, Omega) stability map (the paper's Figure 3).
    Map(MapArgs),
    /// Passive critical speed for each gear ratio, and the best ratio.
    GearRatio(GearArgs),
    /// Dimensionless coefficients derived from the SI table beside the printed ones.
    Coefficients(CoefficientsArgs),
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
        allow_negative_numbers = true
    )]
    pub omega: Option<f64>,
    /// Rotor driven by the axle, Omega = N v / r0 (passive damper).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub gear_ratio: Option<f64>,
}

#[derive(Args, Debug)]
pub struct CriticalArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub setup: SetupArgs,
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
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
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
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub from: f64,
    /// Largest gear ratio.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    pub to: f64,
    /// Number of ratios from `--from` to `--to`, both included.
    #[arg(long, default_value_t = 41)]
    pub steps: usize,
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
    #[arg(long, value_name = "V", allow_negative_numbers = true)]
    pub speed: f64,
    /// Simulated duration, s.
    #[arg(long, value_name = "S")]
    pub duration: f64,
    /// Initial lateral displacement, m.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 1e-3,
        allow_negative_numbers = true
    )]
    pub kick_y: f64,
    /// Write every step as CSV (`-` for standard output).
    #[arg(long, value_name = "FILE|-")]
    pub csv: Option<PathBuf>,
}
