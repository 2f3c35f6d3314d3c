//! Controller gains as users write them: `{"kp": 1.5, "kv": 4, "k1": 4, "k2": 1, "k3": 0.4}` for
//! Theorem 1 (law (7), update law (13)), `{"kp": 1.5, "kv": 3, "r": 0.1, "rho1": 6, "rho2": 2}`
//! for Theorem 2 (law (29), update law (37)). Unknown fields are errors (they catch typos).

use std::path::Path;

use serde::{Deserialize, Serialize};

/// Default `sup_t ‖φ(t)‖²` when a gains file does not give one: 2.0 bounds any basis of two
/// unit-amplitude sinusoids (Example 2's y axis attains it; its x axis peaks at 25/16).
pub const DEFAULT_PHI_SQ_MAX: f64 = 2.0;

/// Largest Kp, Kv and sup‖φ‖² accepted (documented in the README): beyond, the LMIs' data span
/// more than the solver's 1e-8 tolerances can resolve, and no answer would be about the loop.
pub(super) const MAX_GAIN: f64 = 1e6;
/// Largest r, ρ1, ρ2 accepted (Theorem 2's ρ1 for real delays reaches 1e4–1e5).
pub(super) const MAX_UPDATE_GAIN: f64 = 1e9;

/// Why a gains file was rejected.
#[derive(Debug, thiserror::Error)]
pub enum GainsError {
    /// The file could not be read (missing, unreadable, or above the input size limit).
    #[error("cannot read gains file {path}: {source}")]
    Io {
        /// The file as given.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The text is not valid JSON for [`Gains`] (a missing or unknown field, a wrong type).
    #[error("gains JSON is malformed: {0}")]
    Json(#[from] crate::model::json::JsonError),
    /// A value is not finite or outside its accepted range.
    #[error("gain `{name}` = {} must be {requirement}", crate::report::number(*.value))]
    Invalid {
        /// The JSON field, e.g. `"kp"`.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The accepted range, as printed (e.g. `"in (0, 1e6]"`).
        requirement: &'static str,
    },
}

/// Gains of the tracking laws; fields a theorem does not use are ignored by it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// Position feedback gain K_p > 0.
    pub kp: f64,
    /// Velocity feedback gain K_v > 0.
    pub kv: f64,
    /// Theorem 1 update-law gain on velocity errors (P's (2,2) entry).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k1: Option<f64>,
    /// Theorem 1 update-law gain on position errors (P's off-diagonal entry).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k2: Option<f64>,
    /// Theorem 1 Lyapunov weight (P's (1,1) entry).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k3: Option<f64>,
    /// Theorem 2 weight r of R = rI in the functional (39).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r: Option<f64>,
    /// Theorem 2 leakage gain ρ1 of the update law (37).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho1: Option<f64>,
    /// Theorem 2 consensus gain ρ2 of the update law (37).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho2: Option<f64>,
    /// Integral gain K_i ≥ 0 on the consensus signal (an extension, docs/robustness.md#integral-action):
    /// `ż_i = s_i`, `u_i = … − s_i − K_i z_i` with `s_i` the law's PD term, so a constant
    /// disturbance (a current's drag) leaves no steady error. Absent or 0: the paper's law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ki: Option<f64>,
    /// sup_t ‖φ(t)‖² of the target basis, used by C3 (default [`DEFAULT_PHI_SQ_MAX`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_sq_max: Option<f64>,
    /// Free text: where the gains come from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

impl Gains {
    /// Only K_p, K_v given: the theorems search the rest.
    pub fn pd(kp: f64, kv: f64) -> Self {
        Self { kp, kv, ki: None, k1: None, k2: None, k3: None, r: None, rho1: None, rho2: None, phi_sq_max: None, note: None }
    }

    /// Checks every given value is finite and in range; run on every gains value from outside.
    pub fn validate(&self) -> Result<(), GainsError> {
        let positive = "in (0, 1e6]";
        let nonnegative = "in [0, 1e9]";
        check("kp", Some(self.kp), positive, |v| v > 0.0 && v <= MAX_GAIN)?;
        check("kv", Some(self.kv), positive, |v| v > 0.0 && v <= MAX_GAIN)?;
        check("ki", self.ki, "in [0, 1e6]", |v| (0.0..=MAX_GAIN).contains(&v))?;
        // k1..k3 may be any finite numbers: a P that is not positive definite is a failed
        // certificate, reported as such, not an input error.
        check("k1", self.k1, "finite", |_| true)?;
        check("k2", self.k2, "finite", |_| true)?;
        check("k3", self.k3, "finite", |_| true)?;
        check("r", self.r, "in (0, 1e9]", |v| v > 0.0 && v <= MAX_UPDATE_GAIN)?;
        check("rho1", self.rho1, nonnegative, |v| (0.0..=MAX_UPDATE_GAIN).contains(&v))?;
        check("rho2", self.rho2, nonnegative, |v| (0.0..=MAX_UPDATE_GAIN).contains(&v))?;
        check("phi_sq_max", self.phi_sq_max, "in [0, 1e6]", |v| (0.0..=MAX_GAIN).contains(&v))?;
        Ok(())
    }

    /// Parses and validates the JSON form.
    pub fn from_json_str(text: &str) -> Result<Self, GainsError> {
        let gains: Gains = crate::model::json::from_str(text)?;
        gains.validate()?;
        Ok(gains)
    }

    /// Reads, parses and validates a gains file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, GainsError> {
        let path = path.as_ref();
        let text = crate::model::json::read_bounded(path, crate::model::json::MAX_INPUT_BYTES)
            .map_err(|source| GainsError::Io { path: path.display().to_string(), source })?;
        Self::from_json_str(&text)
    }

    /// The (k1, k2, k3) triple when all three are given.
    pub fn theorem1_weights(&self) -> Option<(f64, f64, f64)> {
        Some((self.k1?, self.k2?, self.k3?))
    }

    /// K_i when integral action is on (`ki` given and positive).
    pub fn integral(&self) -> Option<f64> {
        self.ki.filter(|&k| k > 0.0)
    }

    /// sup ‖φ‖² with the documented default.
    pub fn phi_sq_max_or_default(&self) -> f64 {
        self.phi_sq_max.unwrap_or(DEFAULT_PHI_SQ_MAX)
    }
}

fn check(name: &'static str, value: Option<f64>, requirement: &'static str, ok: impl Fn(f64) -> bool) -> Result<(), GainsError> {
    match value {
        Some(v) if !v.is_finite() || !ok(v) => Err(GainsError::Invalid { name, value: v, requirement }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_example_gains_parse() {
        let g = Gains::from_json_str(r#"{"kp": 1.5, "kv": 4, "k1": 4, "k2": 1, "k3": 0.4}"#).unwrap();
        assert_eq!(g.theorem1_weights(), Some((4.0, 1.0, 0.4)));
        assert_eq!(g.phi_sq_max_or_default(), DEFAULT_PHI_SQ_MAX);
    }

    #[test]
    fn bad_gains_are_rejected_by_name() {
        let e = Gains::from_json_str(r#"{"kp": -1, "kv": 4}"#).unwrap_err().to_string();
        assert!(e.contains("`kp`"), "{e}");
        let e = Gains::from_json_str(r#"{"kp": 1, "kv": 4, "rho1": -2}"#).unwrap_err().to_string();
        assert!(e.contains("`rho1`"), "{e}");
        let e = Gains::from_json_str(r#"{"kp": 1, "kv": 4, "kd": 2}"#).unwrap_err().to_string();
        assert!(e.contains("unknown field"), "{e}");
        let e = Gains::from_json_str(r#"{"kv": 4}"#).unwrap_err().to_string();
        assert!(e.contains("missing field `kp`"), "{e}");
    }
}
