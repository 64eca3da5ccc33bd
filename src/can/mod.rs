//! SocketCAN: the frames of `config/rig.dbc` (pure) and the I/O thread that moves them.

pub mod bits;
pub mod dbc;
pub mod frames;
pub mod io;
pub mod protect;
pub mod signal;

pub use frames::{CommandDecoder, RawFrame, Reject};
