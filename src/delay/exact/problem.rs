//! The μ form of a crossing problem ([`MuProblem`]), shared by the generic system and the
//! tracking loop, and the generic system's own ([`exact_delay_margin`]).

use faer::c64;
use faer::linalg::solvers::Solve;
use faer::Mat;

use super::{analyze, DelayMarginReport};
use crate::delay::linalg::{complex_eigenvalues, mobius_mu, real_eigenvalues, smallest_singular_value, spectral_norm, to_faer};
use crate::delay::{DelayError, DelaySystem};

/// Roots of the undelayed system, as needed for the count at τ = 0+.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RootsAtZero {
    pub unstable: usize,
    pub marginal: bool,
    pub abscissa: f64,
    /// The smallest modulus of a root away from 0 (`∞` when there is none): a slow mode's roots
    /// can cross the axis at about its frequency once τ > 0, so the sweep reaches well below it.
    pub slowest: f64,
}

/// The smallest modulus of a nonzero root.
pub(crate) fn slowest_root(roots: &[c64]) -> f64 {
    roots.iter().map(|l| l.norm()).filter(|m| *m > 0.0).fold(f64::INFINITY, f64::min)
}

impl RootsAtZero {
    pub(crate) fn from_eigenvalues(eigenvalues: &[c64], scale: f64) -> Self {
        let tol = 1e-12 * scale.max(1.0);
        let abscissa = eigenvalues.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
        Self {
            unstable: eigenvalues.iter().filter(|l| l.re > tol).count(),
            marginal: eigenvalues.iter().any(|l| l.re.abs() <= tol),
            abscissa,
            slowest: eigenvalues.iter().map(|l| l.norm()).filter(|m| *m > tol).fold(f64::INFINITY, f64::min),
        }
    }
}

/// A crossing problem in the μ form: roots at `s = jω` with delay τ exactly when `e^{jωτ}` is an
/// eigenvalue `μ(ω)` of a matrix analytic in `s = jω` (see the module docs).
pub(crate) trait MuProblem: Sync {
    /// Every eigenvalue μ(ω).
    fn mu(&self, omega: f64) -> Result<Vec<c64>, DelayError>;
    /// An upper bound on every crossing frequency.
    fn omega_max(&self) -> f64;
    /// State dimension of the delay system.
    fn dim(&self) -> usize;
    fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError>;
    /// The eigenvalues μ(ω) by one and the same route at every ω (no switch between routes), for
    /// re-bracketing; the default is [`MuProblem::mu`] (problems with a single route).
    fn mu_single_route(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        self.mu(omega)
    }
    /// Whether [`MuProblem::mu_single_route`] differs from [`MuProblem::mu`] somewhere.
    fn has_distinct_single_route(&self) -> bool {
        false
    }
    /// Smallest singular value of the characteristic matrix at `s = jω` and delay factor `z`,
    /// relative to the matrix's scale (see [`Crossing::matrix_residual`](super::Crossing::matrix_residual)).
    fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError>;
}

/// Largest Frobenius norm of `G(ω)` for which its standard eigenvalues are used: the absolute
/// error of the eigenvalues is about `ε‖G‖`, so past this the moduli near 1 are recomputed from
/// the pencil through a bounded Blaschke transform ([`mobius_mu`]; this happens as ω → 0 when A,
/// or the graph Laplacian, is singular).
pub(crate) const WELL_SCALED_NORM: f64 = 1e3;

pub(crate) fn is_well_scaled(g: &Mat<c64>) -> bool {
    let norm2: f64 = g.col_iter().flat_map(|c| c.iter().map(|v| v.norm_sqr()).collect::<Vec<_>>()).sum();
    norm2.is_finite() && norm2 <= WELL_SCALED_NORM * WELL_SCALED_NORM
}

/// The generic system's μ problem: `G(ω) = (jωI − A)^{−1} A_d`.
struct GenericProblem {
    a: Mat<c64>,
    ad: Mat<c64>,
    undelayed: Mat<f64>,
    undelayed_scale: f64,
    /// `‖A‖₂ + ‖A_d‖₂`, the scale of the characteristic matrix (plus ω).
    norm_sum: f64,
    omega_max: f64,
}

impl GenericProblem {
    /// On the balanced pair `D⁻¹AD`, `D⁻¹A_dD` ([`crate::lkf::balance_pair`]: same roots,
    /// exact in floating point), so that `ω_max = ‖A‖ + ‖A_d‖` and the sweep's lower end
    /// `ω_max · OMEGA_MIN_RELATIVE` do not depend on the units of the state.
    fn new(system: &DelaySystem) -> Self {
        let to_c = |m: &nalgebra::DMatrix<f64>| Mat::from_fn(m.nrows(), m.ncols(), |i, j| c64::new(m[(i, j)], 0.0));
        let (_, a, ad) = crate::lkf::balance_pair(&system.a, &system.ad);
        let undelayed = &a + &ad;
        Self {
            a: to_c(&a),
            ad: to_c(&ad),
            undelayed_scale: spectral_norm(&undelayed),
            undelayed: to_faer(&undelayed),
            norm_sum: spectral_norm(&a) + spectral_norm(&ad),
            omega_max: spectral_norm(&a) + spectral_norm(&ad),
        }
    }

    /// `jωI − A`.
    fn x(&self, omega: f64) -> Mat<c64> {
        let n = self.a.nrows();
        Mat::from_fn(n, n, |i, j| if i == j { c64::new(0.0, omega) } else { c64::new(0.0, 0.0) } - self.a[(i, j)])
    }

    fn g(&self, omega: f64) -> Mat<c64> {
        self.x(omega).partial_piv_lu().solve(&self.ad)
    }
}

impl MuProblem for GenericProblem {
    fn mu(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        let g = self.g(omega);
        if is_well_scaled(&g) {
            return complex_eigenvalues(g.as_ref());
        }
        // jωI − A (nearly) singular: the bounded Blaschke form keeps the moduli near 1 accurate.
        self.mu_single_route(omega)
    }

    /// The Blaschke route at every ω: accurate near the unit circle whatever ‖G‖.
    fn mu_single_route(&self, omega: f64) -> Result<Vec<c64>, DelayError> {
        mobius_mu(self.ad.as_ref(), self.x(omega).as_ref())
    }

    fn has_distinct_single_route(&self) -> bool {
        true
    }

    fn matrix_residual(&self, omega: f64, z: c64) -> Result<f64, DelayError> {
        let n = self.a.nrows();
        let m = Mat::from_fn(n, n, |i, j| {
            let diag = if i == j { c64::new(0.0, omega) } else { c64::new(0.0, 0.0) };
            diag - self.a[(i, j)] - z * self.ad[(i, j)]
        });
        Ok(smallest_singular_value(m.as_ref())? / (omega + self.norm_sum).max(f64::MIN_POSITIVE))
    }

    fn omega_max(&self) -> f64 {
        self.omega_max
    }

    fn dim(&self) -> usize {
        self.a.nrows()
    }

    fn roots_at_zero(&self) -> Result<RootsAtZero, DelayError> {
        let eig = real_eigenvalues(self.undelayed.as_ref())?;
        Ok(RootsAtZero::from_eigenvalues(&eig, self.undelayed_scale))
    }
}

/// The exact delay margin, every crossing and the stability windows of `ẋ = A x + A_d x(t − τ)`.
pub fn exact_delay_margin(system: &DelaySystem) -> Result<DelayMarginReport, DelayError> {
    analyze(&GenericProblem::new(system))
}
