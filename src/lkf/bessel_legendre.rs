//! The order-`N` Bessel–Legendre functional of one delay system as a value: its settings are
//! validated once, when it is built, and every question asked of it (the LMI at a delay, the
//! largest certified delay, the hierarchy of orders, a decay rate, an L2 gain) is a method.
//!
//! Built from a factored system ([`BesselLegendre::new`]), from a generic delay system with its
//! performance channel ([`BesselLegendre::of_system`]), or from the nominal tracking loop of a
//! graph and gains ([`BesselLegendre::tracking`]), whose exact delay margin, the searches' upper
//! bracket, is then computed mode by mode on the graph rather than on the `2n` state.

use std::borrow::Cow;

use nalgebra::DMatrix;

use crate::delay::{exact_delay_margin, DelayMargin, DelayMarginReport, DelaySystem, Io};
use crate::lkf::decay::{certified_decay_rate_of, check_decay_rate_of};
use crate::lkf::functional::{
    bracket_from_margin, check_bessel_legendre, hierarchy_with_margin, max_certified_delay_above, max_certified_delay_in, not_certifiable,
};
use crate::lkf::l2::{certified_l2_gain_of, system_channel_output, tracking_channel_output, L2Channel};
use crate::lkf::{CertifiedDecay, CertifiedL2, LkfCheck, LkfError, LkfSettings, LkfSystem, MaxDelay, UpperBracket};
use crate::Graph;

/// An L2 channel's output `z = C_z ζ_w`, given `F_0` widened by `w` and `dim ζ` ([`L2Channel`]).
type ChannelOutput<'a> = dyn Fn(&lmi::SparseMatrix, usize) -> DMatrix<f64> + 'a;

/// The order-`N` Bessel–Legendre functional of a system, with validated settings.
#[derive(Debug, Clone)]
pub struct BesselLegendre<'a> {
    system: Cow<'a, LkfSystem>,
    order: usize,
    settings: LkfSettings,
    origin: Origin,
}

/// Where the system came from: what its exact margin and its L2 channel are.
#[derive(Debug, Clone)]
enum Origin {
    /// A factored system given as such: exact margin on its delay system, no L2 channel.
    Factored,
    /// A generic delay system: its `B_w`, `C`, `D` (when the file has them) are the L2 channel.
    System(Option<Io>),
    /// The nominal tracking loop: the exact margin by the graph's modes; the L2 channel from the
    /// feedforward error to `[E_p; β u]`.
    Tracking { graph: Graph, kp: f64, kv: f64, effort_weight: f64 },
}

impl<'a> BesselLegendre<'a> {
    /// The functional of `system` at `order`; the settings are checked here, once.
    pub fn new(system: &'a LkfSystem, order: usize, settings: &LkfSettings) -> Result<Self, LkfError> {
        settings.validate()?;
        Ok(BesselLegendre { system: Cow::Borrowed(system), order, settings: settings.clone(), origin: Origin::Factored })
    }

    /// The functional of a generic delay system on its full state ([`LkfSystem::full`]), with
    /// its performance channel `B_w`, `C`, `D` for [`BesselLegendre::certified_l2_gain`].
    pub fn of_system(system: &DelaySystem, order: usize, settings: &LkfSettings) -> Result<BesselLegendre<'static>, LkfError> {
        settings.validate()?;
        Ok(BesselLegendre {
            system: Cow::Owned(LkfSystem::full(system)),
            order,
            settings: settings.clone(),
            origin: Origin::System(system.io.clone()),
        })
    }

    /// The functional of the nominal tracking loop `Ė = A0 E + A1 E(t − τ)` (paper (31)/(33)
    /// with `W̃ = 0`) on the full `2n` state with the exact factorization of the delayed term
    /// ([`LkfSystem::tracking`]); its L2 channel weighs the effort by 0 until
    /// [`BesselLegendre::with_effort_weight`].
    pub fn tracking(graph: &Graph, kp: f64, kv: f64, order: usize, settings: &LkfSettings) -> Result<BesselLegendre<'static>, LkfError> {
        settings.validate()?;
        Ok(BesselLegendre {
            system: Cow::Owned(LkfSystem::tracking(graph, kp, kv)?),
            order,
            settings: settings.clone(),
            origin: Origin::Tracking { graph: graph.clone(), kp, kv, effort_weight: 0.0 },
        })
    }

    /// The tracking loop's L2 output `[E_p; β u]` with `β = effort_weight` (≥ 0); no effect on
    /// other systems.
    pub fn with_effort_weight(mut self, effort_weight: f64) -> Self {
        if let Origin::Tracking { effort_weight: beta, .. } = &mut self.origin {
            *beta = effort_weight;
        }
        self
    }

    /// The system the functional is built on.
    pub fn system(&self) -> &LkfSystem {
        &self.system
    }

    /// The order `N`.
    pub fn order(&self) -> usize {
        self.order
    }

    /// The validated settings.
    pub fn settings(&self) -> &LkfSettings {
        &self.settings
    }

    /// The order-`N` LMI at delay `h`, solved and verified on the user's data.
    pub fn check(&self, h: f64) -> Result<LkfCheck, LkfError> {
        check_bessel_legendre(&self.system, self.order, h, &self.settings)
    }

    /// The exact delay margin of the system: the searches' upper bracket (no LKF certificate can
    /// exceed it).
    pub fn exact_margin(&self) -> Result<DelayMarginReport, LkfError> {
        Ok(match &self.origin {
            Origin::Tracking { graph, kp, kv, .. } => crate::delay::tracking_exact_margin(graph, *kp, *kv)?,
            Origin::Factored | Origin::System(_) => exact_delay_margin(&self.system.delay_system()?)?,
        })
    }

    /// The upper bracket of the searches: the exact margin, the cap when the system is stable
    /// for every delay, `Err(note)` when it is unstable at `h = 0` (nothing to certify).
    pub fn upper_bracket(&self) -> Result<Result<UpperBracket, String>, LkfError> {
        Ok(bracket_from_margin(&self.exact_margin()?.margin, &self.settings))
    }

    /// The largest certified delay, bracketed by the exact margin, bisected from 0; not
    /// certifiable (with a note) when the system is unstable at `h = 0`.
    pub fn max_delay(&self) -> Result<MaxDelay, LkfError> {
        match self.upper_bracket()? {
            Ok(upper) => self.max_delay_in(upper, None),
            Err(note) => Ok(not_certifiable(self.order, &note, &self.settings)),
        }
    }

    /// The largest certified delay in `(0, upper]`: `lo_hint` tried first (e.g. the previous
    /// order's value, which nesting makes feasible here too), then the top of the bracket (high
    /// orders come within the tolerance of the exact margin), then bisection to the tolerance.
    pub fn max_delay_in(&self, upper: UpperBracket, lo_hint: Option<f64>) -> Result<MaxDelay, LkfError> {
        max_certified_delay_in(&self.system, self.order, upper, lo_hint, &self.settings)
    }

    /// The largest certified delay **if it exceeds `floor`** (`certified: None` otherwise), for
    /// searches that must beat an incumbent; every tested delay is kept.
    pub fn max_delay_above(&self, upper: UpperBracket, floor: f64) -> Result<MaxDelay, LkfError> {
        max_certified_delay_above(&self.system, self.order, upper, floor, &self.settings)
    }

    /// The largest certified delay of every order `0..=N`, each bisection bracketed by the exact
    /// margin (returned alongside) and seeded with the previous order's value.
    pub fn hierarchy(&self) -> Result<(DelayMarginReport, Vec<MaxDelay>), LkfError> {
        let report = self.exact_margin()?;
        let levels = self.hierarchy_with_margin(&report.margin)?;
        Ok((report, levels))
    }

    /// [`BesselLegendre::hierarchy`] with the exact margin given (computed once by the caller).
    pub fn hierarchy_with_margin(&self, margin: &DelayMargin) -> Result<Vec<MaxDelay>, LkfError> {
        hierarchy_with_margin(&self.system, self.order, margin, &self.settings)
    }

    /// One solve: does the functional certify the decay rate `alpha` at delay `tau` (the LMI of
    /// the α-shifted system)? The check carries the verified certificate.
    pub fn check_decay_rate(&self, tau: f64, alpha: f64) -> Result<LkfCheck, LkfError> {
        check_decay_rate_of(&self.system, self.order, tau, alpha, &self.settings)
    }

    /// The largest decay rate certified at delay `tau > 0`, searched below the exact rate
    /// `exact_alpha`.
    pub fn certified_decay_rate(&self, tau: f64, exact_alpha: f64) -> Result<CertifiedDecay, LkfError> {
        certified_decay_rate_of(&self.system, tau, self.order, exact_alpha, &self.settings)
    }

    /// The smallest certified L2 gain at delay `tau > 0` of the system's performance channel:
    /// `w → [E_p; β u]` for the tracking loop, `B_w`, `C`, `D` for a generic system (`None`
    /// when it has none, or for a factored system given without one).
    pub fn certified_l2_gain(&self, tau: f64) -> Result<Option<CertifiedL2>, LkfError> {
        if !(tau.is_finite() && tau > 0.0) {
            return Err(LkfError::InvalidDelay(tau));
        }
        let (b_w, output): (DMatrix<f64>, Box<ChannelOutput<'_>>) = match &self.origin {
            Origin::Tracking { effort_weight, .. } => {
                let (nx, n) = (self.system.dim(), self.system.dim() / 2);
                (DMatrix::from_fn(nx, n, |r, i| if r == n + i { 1.0 } else { 0.0 }), Box::new(tracking_channel_output(n, *effort_weight)))
            }
            Origin::System(Some(io)) => (io.b_w.clone(), Box::new(system_channel_output(io, self.system.dim()))),
            Origin::System(None) | Origin::Factored => return Ok(None),
        };
        let channel = L2Channel { b_w: &b_w, output: output.as_ref() };
        certified_l2_gain_of(&self.system, &channel, tau, self.order, &self.settings).map(Some)
    }
}
