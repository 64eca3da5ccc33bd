//! Linear stability analysis of the rig: eigenvalues, critical speed, stability maps and
//! gear-ratio design. Pure computation; the CLI prints what these return.

pub mod boundary;
pub mod charpoly;
pub mod continuation;
pub mod critical;
pub mod eigen;
pub mod gear;
pub mod grid;
pub mod limit_cycle;
pub mod map;
pub mod mode;
pub mod roots;
pub mod schur;
pub mod substeps;
pub mod uncertainty;

pub use critical::{CriticalSpeed, SearchError, SpeedSearch, critical_speed};
pub use grid::Grid;
