//! The paper's horizontal-plane vehicle model (1) with g(η) = 0:
//! `η̇ = R(ψ) ν`, `M ν̇ = τ − C(ν) ν − D(ν) ν`, η = [x, y, ψ], ν = [u, v, r].
//!
//! Sign convention (Fossen/SNAME): the hydrodynamic derivatives `X_u̇, X_u, X_u|u|, …` are
//! negative for a stable vehicle, and
//! `m11 = m − X_u̇`, `m22 = m − Y_v̇`, `m33 = I_z − N_ṙ`,
//! `d11 = −X_u − X_u|u| |u|`, `d22 = −Y_v − Y_v|v| |v|`, `d33 = −N_r − N_r|r| |r|`.
//! The paper prints `d11 = X_u + X_u|u| |u|`, i.e. it uses positive coefficients; with the
//! Fossen-signed data files here the minus signs make `D(ν)` positive definite, so damping
//! dissipates: `d/dt (½ νᵀ M ν) = νᵀ τ − νᵀ D(ν) ν` (C(ν) is skew-symmetric).

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use super::SimError;

/// The default parameter set (BlueROV2, Wu 2018), shipped as `examples/vehicles/bluerov2.json`.
pub(crate) const BLUEROV2_JSON: &str = include_str!("../../examples/vehicles/bluerov2.json");

/// Names of the coefficients, in file order; `mismatch` keys must be among them.
pub(crate) const COEFFICIENTS: [&str; 11] = ["mass", "iz", "x_udot", "y_vdot", "n_rdot", "x_u", "y_v", "n_r", "x_uu", "y_vv", "n_rr"];

/// A vehicle parameter file: Fossen-signed coefficients plus documentation fields.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Free text: which vehicle.
    #[serde(default)]
    pub name: Option<String>,
    /// Free text: where the numbers come from.
    #[serde(default)]
    pub source: Option<String>,
    /// Free text: the sign convention used.
    #[serde(default)]
    pub convention: Option<String>,
    /// Unit of each coefficient (documentation only).
    #[serde(default)]
    pub units: Option<BTreeMap<String, String>>,
    /// Rigid-body mass m \[kg\].
    pub mass: f64,
    /// Yaw moment of inertia I_z [kg m²].
    pub iz: f64,
    /// Added mass X_u̇ \[kg\] (≤ 0).
    pub x_udot: f64,
    /// Added mass Y_v̇ \[kg\] (≤ 0).
    pub y_vdot: f64,
    /// Added inertia N_ṙ [kg m²] (≤ 0).
    pub n_rdot: f64,
    /// Linear surge damping X_u [kg/s] (≤ 0).
    pub x_u: f64,
    /// Linear sway damping Y_v [kg/s] (≤ 0).
    pub y_v: f64,
    /// Linear yaw damping N_r [kg m²/s] (≤ 0).
    pub n_r: f64,
    /// Quadratic surge damping X_u|u| [kg/m] (≤ 0).
    pub x_uu: f64,
    /// Quadratic sway damping Y_v|v| [kg/m] (≤ 0).
    pub y_vv: f64,
    /// Quadratic yaw damping N_r|r| [kg m²] (≤ 0).
    pub n_rr: f64,
    /// The thrust the vehicle can produce on all three axes at once (a box inside its
    /// allocation's attainable set), for the operating-envelope certificate; the simulator
    /// saturates only at a scenario's `thrust_limit`.
    #[serde(default)]
    pub thrust_max: Option<super::scenario::ThrustLimit>,
    /// Free text: where the thrust limits come from and how they were derived.
    #[serde(default)]
    pub thrust_source: Option<String>,
}

impl VehicleParams {
    /// The default BlueROV2 parameter set.
    pub fn bluerov2() -> Self {
        Self::from_json_str(BLUEROV2_JSON).expect("the shipped BlueROV2 file is valid")
    }

    /// Parses and validates a parameter file's text.
    pub fn from_json_str(text: &str) -> Result<Self, SimError> {
        let params: VehicleParams = crate::model::json::from_str(text).map_err(|e| SimError::Input(format!("vehicle parameters: {e}")))?;
        params.validate()?;
        Ok(params)
    }

    /// Reads, parses and validates a parameter file.
    pub fn from_path(path: &Path) -> Result<Self, SimError> {
        let text = crate::model::json::read_bounded(path, crate::model::json::MAX_INPUT_BYTES)
            .map_err(|e| SimError::Input(format!("cannot read vehicle file {}: {e}", path.display())))?;
        Self::from_json_str(&text).map_err(|e| SimError::Input(format!("{}: {e}", path.display())))
    }

    fn get(&self, name: &str) -> f64 {
        match name {
            "mass" => self.mass,
            "iz" => self.iz,
            "x_udot" => self.x_udot,
            "y_vdot" => self.y_vdot,
            "n_rdot" => self.n_rdot,
            "x_u" => self.x_u,
            "y_v" => self.y_v,
            "n_r" => self.n_r,
            "x_uu" => self.x_uu,
            "y_vv" => self.y_vv,
            "n_rr" => self.n_rr,
            _ => unreachable!("coefficient names are checked against COEFFICIENTS"),
        }
    }

    fn get_mut(&mut self, name: &str) -> &mut f64 {
        match name {
            "mass" => &mut self.mass,
            "iz" => &mut self.iz,
            "x_udot" => &mut self.x_udot,
            "y_vdot" => &mut self.y_vdot,
            "n_rdot" => &mut self.n_rdot,
            "x_u" => &mut self.x_u,
            "y_v" => &mut self.y_v,
            "n_r" => &mut self.n_r,
            "x_uu" => &mut self.x_uu,
            "y_vv" => &mut self.y_vv,
            "n_rr" => &mut self.n_rr,
            _ => unreachable!("coefficient names are checked against COEFFICIENTS"),
        }
    }

    /// Checks finiteness and the Fossen signs: m, I_z > 0, every added-mass and damping
    /// derivative ≤ 0 (so M ≻ 0 and D(ν) ⪰ 0). A positive damping derivative would make the
    /// plant generate energy; it is rejected with the convention named.
    pub fn validate(&self) -> Result<(), SimError> {
        for name in COEFFICIENTS {
            let value = self.get(name);
            if !value.is_finite() {
                return Err(SimError::Input(format!("vehicle coefficient `{name}` = {value} is not finite")));
            }
        }
        for name in ["mass", "iz"] {
            if self.get(name) <= 0.0 {
                return Err(SimError::Input(format!("vehicle coefficient `{name}` = {} must be > 0", self.get(name))));
            }
        }
        for name in &COEFFICIENTS[2..] {
            let value = self.get(name);
            if value > 0.0 {
                return Err(SimError::Input(format!(
                    "vehicle coefficient `{name}` = {value} must be <= 0 (Fossen sign convention: \
                     hydrodynamic derivatives of a stable vehicle are negative, d11 = -x_u - x_uu |u|)"
                )));
            }
        }
        if let Some(limit) = self.thrust_max {
            for (name, value) in [("surge", limit.surge), ("sway", limit.sway), ("yaw", limit.yaw)] {
                if !(value.is_finite() && value > 0.0) {
                    return Err(SimError::Input(format!("vehicle `thrust_max.{name}` = {value} must be finite and > 0")));
                }
            }
        }
        Ok(())
    }

    /// The plant's parameters: each named coefficient scaled by `1 + fraction`
    /// (`{"x_u": 0.2}` makes the true linear surge damping 20% larger in magnitude).
    pub fn perturbed(&self, mismatch: &BTreeMap<String, f64>) -> Result<Self, SimError> {
        let mut out = self.clone();
        for (name, &fraction) in mismatch {
            if !COEFFICIENTS.contains(&name.as_str()) {
                return Err(SimError::Input(format!(
                    "mismatch: unknown coefficient `{name}` (expected one of {})",
                    COEFFICIENTS.join(", ")
                )));
            }
            if !fraction.is_finite() {
                return Err(SimError::Input(format!("mismatch `{name}` = {fraction} is not finite")));
            }
            *out.get_mut(name) *= 1.0 + fraction;
        }
        out.validate().map_err(|e| SimError::Input(format!("after applying `mismatch`: {e}")))?;
        Ok(out)
    }

    /// The diagonal model in the form the integrator uses.
    pub fn model(&self) -> Model {
        Model {
            m11: self.mass - self.x_udot,
            m22: self.mass - self.y_vdot,
            m33: self.iz - self.n_rdot,
            xu: -self.x_u,
            yv: -self.y_v,
            nr: -self.n_r,
            xuu: -self.x_uu,
            yvv: -self.y_vv,
            nrr: -self.n_rr,
        }
    }
}

/// `M = diag(m11, m22, m33)` and the damping `d_kk = lin + quad |·|` with positive coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// Surge inertia `m − X_u̇` \[kg\].
    pub m11: f64,
    /// Sway inertia `m − Y_v̇` \[kg\].
    pub m22: f64,
    /// Yaw inertia `I_z − N_ṙ` [kg m²].
    pub m33: f64,
    /// Linear surge damping `−X_u` [kg/s].
    pub xu: f64,
    /// Linear sway damping `−Y_v` [kg/s].
    pub yv: f64,
    /// Linear yaw damping `−N_r` [kg m²/s].
    pub nr: f64,
    /// Quadratic surge damping `−X_u|u|` [kg/m].
    pub xuu: f64,
    /// Quadratic sway damping `−Y_v|v|` [kg/m].
    pub yvv: f64,
    /// Quadratic yaw damping `−N_r|r|` [kg m²].
    pub nrr: f64,
}

impl Model {
    /// `D(ν) = diag(d11, d22, d33)`.
    pub fn damping(&self, nu: [f64; 3]) -> [f64; 3] {
        [self.xu + self.xuu * nu[0].abs(), self.yv + self.yvv * nu[1].abs(), self.nr + self.nrr * nu[2].abs()]
    }

    /// `C(ν) ν + D(ν) ν` with the paper's C(ν) (skew-symmetric, so it does no work).
    pub fn coriolis_plus_damping(&self, nu: [f64; 3]) -> [f64; 3] {
        let [u, v, r] = nu;
        let d = self.damping(nu);
        [-self.m22 * v * r + d[0] * u, self.m11 * u * r + d[1] * v, (self.m22 - self.m11) * u * v + d[2] * r]
    }

    /// `ν̇ = M⁻¹ (τ − C(ν)ν − D(ν)ν)`.
    pub fn acceleration(&self, nu: [f64; 3], tau: [f64; 3]) -> [f64; 3] {
        let cd = self.coriolis_plus_damping(nu);
        [(tau[0] - cd[0]) / self.m11, (tau[1] - cd[1]) / self.m22, (tau[2] - cd[2]) / self.m33]
    }

    /// Kinetic energy `½ νᵀ M ν`.
    pub fn kinetic_energy(&self, nu: [f64; 3]) -> f64 {
        0.5 * (self.m11 * nu[0] * nu[0] + self.m22 * nu[1] * nu[1] + self.m33 * nu[2] * nu[2])
    }

    /// Feedback linearization (computed with the controller's nominal model): the thrust that
    /// gives the earth-frame acceleration `a = [ẍ, ÿ]` and yaw acceleration `ṙ = a_r` for a
    /// vehicle with heading ψ (given as `(sin ψ, cos ψ)`) and body velocity ν.
    ///
    /// From `[ẋ, ẏ] = R₂(ψ)[u, v]`: `[ẍ, ÿ] = R₂(ψ)([u̇, v̇] + r [−v, u])`, so the body
    /// accelerations are `[u̇, v̇] = R₂(ψ)ᵀ a + [r v, −r u]`, and `τ = M ν̇ + C(ν)ν + D(ν)ν`.
    pub fn linearizing_thrust(&self, sc: (f64, f64), nu: [f64; 3], a: [f64; 2], a_r: f64) -> [f64; 3] {
        self.partially_linearizing_thrust(sc, nu, a, a_r, 1.0)
    }

    /// The same with only the fraction `cancellation` ∈ [0, 1] of the modelled Coriolis and
    /// damping forces cancelled (`τ = M ν̇_d + κ (C(ν)ν + D(ν)ν)`): an over-estimated damping
    /// coefficient then cannot turn into positive feedback when `κ ≤ 1 − (relative error)`, at
    /// the price of a drag the position loop must absorb (docs/robustness.md, "Partial
    /// cancellation").
    pub fn partially_linearizing_thrust(&self, (s, c): (f64, f64), nu: [f64; 3], a: [f64; 2], a_r: f64, cancellation: f64) -> [f64; 3] {
        let [u, v, r] = nu;
        let du = c * a[0] + s * a[1] + r * v;
        let dv = -s * a[0] + c * a[1] - r * u;
        let cd = self.coriolis_plus_damping(nu);
        [self.m11 * du + cancellation * cd[0], self.m22 * dv + cancellation * cd[1], self.m33 * a_r + cancellation * cd[2]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bluerov2_file_gives_positive_inertia_and_damping() {
        let m = VehicleParams::bluerov2().model();
        // m11 = 11.5 + 5.5, m22 = 11.5 + 12.7, m33 = 0.16 + 0.12 (Wu 2018; docs/derivations.md#vehicle-model-and-parameters).
        assert_eq!((m.m11, m.m22), (17.0, 24.2));
        assert!((m.m33 - 0.28).abs() < 1e-15);
        let d = m.damping([0.5, -0.3, 0.2]);
        assert!(d.iter().all(|&dk| dk > 0.0), "{d:?}");
        assert!((d[0] - (4.03 + 18.18 * 0.5)).abs() < 1e-12);
    }

    #[test]
    fn wrong_sign_and_unknown_coefficients_are_rejected_by_name() {
        let text = BLUEROV2_JSON.replace("\"x_u\": -4.03", "\"x_u\": 4.03");
        let e = VehicleParams::from_json_str(&text).unwrap_err().to_string();
        assert!(e.contains("`x_u`") && e.contains("Fossen"), "{e}");
        let text = BLUEROV2_JSON.replace("\"iz\"", "\"izz\"");
        let e = VehicleParams::from_json_str(&text).unwrap_err().to_string();
        assert!(e.contains("unknown field"), "{e}");
        let base = VehicleParams::bluerov2();
        let e = base.perturbed(&BTreeMap::from([("xu".to_string(), 0.2)])).unwrap_err().to_string();
        assert!(e.contains("`xu`"), "{e}");
        let e = base.perturbed(&BTreeMap::from([("mass".to_string(), -1.5)])).unwrap_err().to_string();
        assert!(e.contains("`mass`"), "{e}");
        let p = base.perturbed(&BTreeMap::from([("x_u".to_string(), 0.2)])).unwrap();
        assert!((p.x_u - 1.2 * base.x_u).abs() < 1e-15);
    }

    proptest::proptest! {
        /// Exact feedback linearization: the plant with the same model reaches the commanded
        /// earth-frame acceleration and yaw acceleration from any state.
        #[test]
        fn linearizing_thrust_produces_the_commanded_earth_acceleration(
            psi in -7.0..7.0f64, u in -3.0..3.0f64, v in -3.0..3.0f64, r in -2.0..2.0f64,
            ax in -5.0..5.0f64, ay in -5.0..5.0f64, a_r in -1.0..1.0f64,
        ) {
            let m = VehicleParams::bluerov2().model();
            let nu = [u, v, r];
            let tau = m.linearizing_thrust(psi.sin_cos(), nu, [ax, ay], a_r);
            let dnu = m.acceleration(nu, tau);
            let (s, c) = psi.sin_cos();
            // d/dt (R₂(ψ)[u, v]) = R₂(ψ)[u̇, v̇] + r R₂'(ψ)[u, v].
            let gx = c * dnu[0] - s * dnu[1] + r * (-s * u - c * v);
            let gy = s * dnu[0] + c * dnu[1] + r * (c * u - s * v);
            // Tolerance: the force terms reach ~4e2 N, so rounding is ~1e-13 N; divided by the
            // masses (>= 0.28) it stays far below the 1e-11 / 1e-10 asserted.
            proptest::prop_assert!((gx - ax).abs() < 1e-11 && (gy - ay).abs() < 1e-11, "{gx} {gy}");
            proptest::prop_assert!((dnu[2] - a_r).abs() < 1e-10);
        }
    }
}
