//! The request-response payloads of `rig-sim/<instance>/control`: plain `#[repr(C)]` text
//! buffers, so any iceoryx2 client (C, C++, Python) can send the same words `rig-sim ctl`
//! sends and print the answer.

use crate::ipc::fixed::{fill, text};
use iceoryx2::prelude::ZeroCopySend;

pub const REQUEST_BYTES: usize = 252;
pub const RESPONSE_BYTES: usize = 4088;

/// The request's words, UTF-8, space separated (e.g. `set speed 2.5`).
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug)]
#[type_name("RigSimControlRequestV1")]
pub struct ControlRequest {
    pub len: u32,
    pub text: [u8; REQUEST_BYTES],
}

/// [`ControlResponse::status`] values.
pub mod status {
    /// Done (the text says what changed).
    pub const DONE: u32 = 0;
    /// Understood but refused (the text says why); nothing changed.
    pub const REFUSED: u32 = 1;
    /// Not understood (the text says what is wrong, and the usage).
    pub const BAD_REQUEST: u32 = 2;
}

#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug)]
#[type_name("RigSimControlResponseV1")]
pub struct ControlResponse {
    pub status: u32,
    pub len: u32,
    pub text: [u8; RESPONSE_BYTES],
}

impl ControlRequest {
    /// None when the words do not fit.
    pub fn new(words: &str) -> Option<Self> {
        (words.len() <= REQUEST_BYTES).then(|| {
            let (len, text) = fill(words);
            Self { len, text }
        })
    }

    pub fn words(&self) -> String {
        text(self.len, &self.text)
    }
}

impl Default for ControlRequest {
    fn default() -> Self {
        Self {
            len: 0,
            text: [0; REQUEST_BYTES],
        }
    }
}

impl ControlResponse {
    pub fn new(status: u32, message: &str) -> Self {
        let (len, text) = fill(message);
        Self { status, len, text }
    }

    pub fn message(&self) -> String {
        text(self.len, &self.text)
    }
}

impl Default for ControlResponse {
    fn default() -> Self {
        Self::new(status::DONE, "")
    }
}
