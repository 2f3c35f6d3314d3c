//! The real vehicle (`uuvlmi::robust`, `check --criterion envelope`) against the simulator.

mod design;
mod envelope;
mod integral;
mod sector;
