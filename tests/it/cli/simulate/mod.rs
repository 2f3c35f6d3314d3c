//! `uuvlmi simulate` end to end (the single run is tested in `sim::`, beside the simulator).

mod monte_carlo;
