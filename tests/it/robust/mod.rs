//! The real vehicle (`uuvlmi::robust`, `check --criterion envelope`) against the simulator.

mod design;
mod envelope;
mod heading;
mod integral;
mod sector;
