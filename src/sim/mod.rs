//! Closed-loop simulation of n nonlinear 3-DOF underwater vehicles tracking a maneuvering
//! target with the paper's consensus laws (7)/(13) (Theorem 1) and (29)/(37) (Theorem 2), with
//! the target seen by the informed vehicles through a detection delay τ.
//!
//! Independent of the SDP code: it never calls a solver. It validates certified gains on the
//! plant the certificates abstract away (feedback linearization of the nonlinear model, with
//! optional parameter mismatch, thrust limits and a current), and its nominal configuration
//! (perfect model, estimator `known`) reproduces the linear delay system the certificates are
//! about, which the tests check against an independent integration.
//!
//! The acoustic channel is optional: a time-varying delay profile (`delay_profile.rs`: sampled
//! packets with losses, random, switching, from a file) and a switching topology (`topology.rs`).
//! [`simulate_linear_dde`] integrates a bare linear delay system under any delay profile, for
//! falsification searches.
//!
//! Entry points: [`Scenario::from_path`] + [`simulate`], or [`validate`] for a default scenario
//! built from a graph, gains and τ. `docs/simulator.md` documents every choice.

mod current;
pub(crate) mod delay_profile;
mod engine;
pub(crate) mod figures;
mod history;
mod linear_dde;
mod rk4;
pub(crate) mod rng;
mod scenario;
pub(crate) use scenario::MIN_STEPS_PER_TURN;
mod step_check;
mod stiff;
mod summary;
pub(crate) mod target;
pub(crate) mod topology;
pub(crate) mod vehicle;

pub use current::RotaryCurrent;
pub use delay_profile::{DelayKind, DelayProfile, DelayRealization, DelayReport, PacketCounts, RealizedDelay, Side};

pub use engine::{check_step, simulate_with_progress, Run, Trajectory};
pub(crate) use linear_dde::simulate_observed_dde;
pub use linear_dde::{simulate_linear_dde, simulate_switched_dde, LinearDdeRun};
pub(crate) use scenario::DEFAULT_SAMPLE_DT;
pub use scenario::{Estimator, HeadingControl, InitialErrors, Law, PPrime, Scenario, TargetSetup, Thresholds, ThrustLimit, VehicleInitial};
pub(crate) use step_check::rk4_amplification;
pub use summary::{RunVerdict, Summary, VehicleSummary};
pub use target::{AxisBasis, BasisKind, BasisTerm};

pub use step_check::StepCheck;
pub use topology::{Switching, Topology, TopologyReport};
pub use vehicle::VehicleParams;

use crate::{Gains, Graph};

/// Why a simulation could not run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A scenario, vehicle or target input is malformed or inconsistent; the message names it.
    #[error("{0}")]
    Input(String),
    /// Writing an output (a figure) failed.
    #[error("{0}")]
    Output(String),
}

/// Runs a scenario to the end (or until a state blows up).
pub fn simulate(scenario: &Scenario) -> Result<Run, SimError> {
    simulate_with_progress(scenario, &mut |_| {})
}

/// The default validation scenario for a graph, gains and delay: n BlueROV2 vehicles (nominal
/// model, no current, no thrust limit) on a circle of radius 20 m around the origin, heading 0,
/// surge 1 m/s; the target starts from the paper's random draw (seed 1) and is driven by the
/// paper's input for the law (Example 1's for Theorem 1, Example 2's for Theorem 2); adaptive
/// estimator; 200 s; dt = 1 ms (or τ if τ is smaller); default P' and thresholds.
pub fn default_scenario(graph: &Graph, gains: &Gains, law: Law, tau: f64) -> Result<Scenario, SimError> {
    default_scenario_with(graph, gains, law, tau, Estimator::Adaptive)
}

/// [`default_scenario`] with a chosen estimator (validated with it: the known estimator needs no
/// update-law gains).
fn default_scenario_with(graph: &Graph, gains: &Gains, law: Law, tau: f64, estimator: Estimator) -> Result<Scenario, SimError> {
    use std::f64::consts::PI;
    let n = graph.n();
    let initial = (0..n)
        .map(|i| {
            let angle = 2.0 * PI * i as f64 / n as f64;
            VehicleInitial { eta: [20.0 * angle.cos(), 20.0 * angle.sin(), 0.0], surge: 1.0, sway: 0.0, yaw_rate: 0.0 }
        })
        .collect();
    let term = |kind, omega_pi: f64, weight| BasisTerm { kind, omega: omega_pi * PI, weight };
    let (x, y) = match law {
        Law::Theorem1 => (
            vec![term(BasisKind::Sin, 0.02, 0.2), term(BasisKind::Cos, 0.01, 0.1)],
            vec![term(BasisKind::Cos, 0.02, 0.4), term(BasisKind::Sin, 0.01, 0.2)],
        ),
        Law::Theorem2 => (
            vec![term(BasisKind::Sin, 0.1, 0.4), term(BasisKind::Cos, 0.05, 0.2)],
            vec![term(BasisKind::Cos, 0.1, 0.8), term(BasisKind::Sin, 0.05, 0.4)],
        ),
    };
    let mut rng = rng::SplitMix64::new(1);
    let position = [rng.uniform(-10.0, 10.0), rng.uniform(-10.0, 10.0)];
    let velocity = [rng.uniform(0.0, 0.5), 0.0];
    let nominal = VehicleParams::bluerov2();
    let dt = if tau > 0.0 { tau.min(1e-3) } else { 1e-3 };
    let duration = (200.0 / dt).round() * dt;
    let scenario = Scenario {
        graph: graph.clone(),
        gains: gains.clone(),
        law,
        tau,
        delay: None,
        topology: None,
        seed: 0,
        duration,
        dt,
        sample_dt: DEFAULT_SAMPLE_DT,
        plant: nominal.clone(),
        nominal,
        mismatch: Default::default(),
        initial,
        target: TargetSetup { position, velocity, x: AxisBasis { terms: x }, y: AxisBasis { terms: y } },
        estimator,
        p_prime: PPrime::lyapunov_default(gains.kp, gains.kv),
        p_prime_given: false,
        heading: HeadingControl::default(),
        thrust_limit: None,
        current: [0.0, 0.0],
        rotary_current: None,
        uncertainty: Default::default(),
        current_max: 0.0,
        current_rate_max: 0.0,
        cancellation: 1.0,
        initial_errors: None,
        thresholds: Thresholds::default(),
    };
    scenario.validate()?;
    Ok(scenario)
}

/// Simulates [`default_scenario`] and returns its summary (for `design --validate`).
pub fn validate(graph: &Graph, gains: &Gains, law: Law, tau: f64) -> Result<Summary, SimError> {
    validate_with(graph, gains, law, tau, Estimator::Adaptive)
}

/// [`validate`] with a chosen estimator: [`Estimator::Known`] simulates the nominal loop
/// (W̃ = 0) that the exact margin and the LKF certificates cover. Gains too fast for the
/// default 1 ms step run at half the largest step RK4 is stable at ([`check_step`]).
pub(crate) fn validate_with(graph: &Graph, gains: &Gains, law: Law, tau: f64, estimator: Estimator) -> Result<Summary, SimError> {
    let mut scenario = default_scenario_with(graph, gains, law, tau, estimator)?;
    let step = check_step(&scenario)?;
    if let (false, Some(max_dt)) = (step.passes(), step.max_stable_dt) {
        // Fast gains: half the largest stable step, so that `duration` stays a multiple of it.
        scenario.dt = scenario.duration / (scenario.duration / (0.5 * max_dt)).ceil();
        scenario.validate()?;
    }
    Ok(simulate(&scenario)?.summary)
}
