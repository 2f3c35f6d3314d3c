//! The integration tests of `lmi`, in one test binary (one link instead of one per test file).
//! Each module below was a file `tests/<module>.rs`; `common` holds the fixtures they share. A new
//! test file belongs here as a module too: a file `tests/*.rs` would be a binary of its own.

mod common;

mod errors;
mod known_optima;
mod lyapunov;
mod planted;
mod sdpa;
mod sdplib;
mod sparse_kron;
