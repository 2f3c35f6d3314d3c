//! uuvlmi: LMI certificates, exact delay margins, gain design and closed-loop simulation for
//! consensus-based target tracking by a team of underwater vehicles over an undirected graph.
//!
//! See `ARCHITECTURE.md` for the data flow and the code map. One folder per concern:
//! [`model`] (what the user describes), [`paper`] (Theorems 1 and 2), [`lkf`]
//! (Lyapunov–Krasovskii certificates), [`varying`] (time-varying delays and switching),
//! [`adaptive`] (the adaptive loop's own certificate), [`delay`] (the exact analysis, no
//! solver), [`falsify`] and [`sim`] (simulation, no solver), [`robust`] (the real vehicle:
//! model error, current, thrust limits), [`search`] (the generic gain
//! search), [`campaign`] (sweeps over many cases), [`app`] (one function per job), [`render`] (human and JSON output).

#![warn(unreachable_pub, missing_docs)]

pub mod adaptive;
pub mod app;
pub mod campaign;
pub mod delay;
pub mod falsify;
pub mod lkf;
pub mod model;
pub mod paper;
pub mod render;
pub mod report;
pub mod robust;
pub mod search;
pub mod sim;
pub mod varying;

pub use model::{Gains, Graph};
