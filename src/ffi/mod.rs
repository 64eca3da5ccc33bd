//! What the C-ABI libraries (librigsim, the FMU) share: a table of open objects behind
//! tokens, so that a caller's pointer is never dereferenced.

pub mod handles;
