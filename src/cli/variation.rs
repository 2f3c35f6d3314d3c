//! The flags of a time-varying delay, shared by `delay-system` and `margin`.

use uuvlmi::app::time_varying::{parse_mu, VariationSpec};

#[derive(Debug, clap::Args)]
pub(crate) struct VariationArgs {
    /// Also certify time-varying delays tau(t) in [tau-min, tau_max] with |tau'| <= MU (MU a
    /// number, at least 0, or `unknown` for any rate, jumps included): the largest certified
    /// tau_max for each order 0..=--order, in max_tau.time_varying (docs/time-varying.md).
    #[arg(long, value_name = "MU|unknown", allow_negative_numbers = true)]
    pub mu: Option<String>,
    /// Lower end of the time-varying delay range (with --mu) [s].
    #[arg(long, allow_negative_numbers = true, requires = "mu")]
    pub tau_min: Option<f64>,
    /// With --mu: search delay profiles (constant, triangle and sine waves at rates up to MU;
    /// square waves and sawtooths for an unknown rate; 100 seeds plus refinement) for a growing
    /// solution at 0.95 of the certified bound (none must be found) and above it (the smallest
    /// bound with a counterexample), in `falsification`. With `margin --graphs` (no --mu
    /// needed): switching signals among the graphs at a constant delay, in
    /// max_tau.switching.falsification.
    #[arg(long)]
    pub falsify: bool,
}

impl VariationArgs {
    /// The validated range specification, `None` without `--mu`; `--falsify` needs `--mu`.
    pub(crate) fn spec(&self) -> anyhow::Result<Option<VariationSpec>> {
        if self.falsify && self.mu.is_none() {
            anyhow::bail!("--falsify: needs --mu (the delay range whose certificate is falsified), or --graphs with margin");
        }
        self.spec_for_set()
    }

    /// [`VariationArgs::spec`] for a set of graphs, whose `--falsify` searches switching signals at
    /// a constant delay and needs no `--mu`.
    pub(crate) fn spec_for_set(&self) -> anyhow::Result<Option<VariationSpec>> {
        let Some(mu) = &self.mu else { return Ok(None) };
        let mu = parse_mu(mu).map_err(super::flag_error)?;
        Ok(Some(VariationSpec::new(mu, self.tau_min).map_err(super::flag_error)?))
    }
}
