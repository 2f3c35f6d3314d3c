//! The simulator (`uuvlmi::sim`) against the linear analysis, closed forms and its contract.

mod channel;
mod heading;
mod linear;
mod linear_dde;
mod monte_carlo;
mod paper;
mod stiff;
