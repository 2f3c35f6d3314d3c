//! The integration tests of `uuvlmi`, in one test binary (one link of the crate and its
//! dependencies instead of one per test file). The folders mirror `src/`;
//! `common` and `lkf_common` are the fixtures they share, reached as `crate::common`. A new test
//! file belongs here as a module too: a file `tests/*.rs` would be a binary of its own.

mod common;
mod lkf_common;

mod adaptive;
mod app;
mod architecture;
mod campaign;
mod cli;
mod delay;
mod inputs;
mod lkf;
mod paper;
mod robust;
mod sim;
mod varying;
