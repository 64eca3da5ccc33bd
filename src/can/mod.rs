//! SocketCAN: the frames (pure), the plan that maps a DBC onto the rig (compiled at start),
//! and the I/O thread that moves frames.

pub mod bits;
pub mod dbc;
pub mod e2e;
pub mod frame;
pub mod frames;
pub mod io;
pub mod name;
pub mod plan;
pub mod protect;
pub mod reaction;
pub mod signal;
pub mod supervision;

pub use frame::RawFrame;
pub use frames::{CommandDecoder, Reject};
