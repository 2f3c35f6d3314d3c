//! Scenario files: everything one closed-loop run needs, as JSON (every field is documented in
//! `docs/simulator.md`; unknown fields are errors). Paths inside a scenario are relative to the
//! scenario file's directory.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::current::RotaryCurrent;
use super::delay_profile::{DelayProfile, DelaySpec};
use super::rng::SplitMix64;
use super::target::{AxisBasis, BasisTermSpec};
use super::topology::{Switching, Topology};
use super::vehicle::{VehicleParams, COEFFICIENTS};
use super::SimError;
use crate::{Gains, Graph};

/// Which tracking law drives the vehicles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Law {
    /// Law (7) with update law (13); no delay (τ = 0).
    Theorem1,
    /// Law (29) with the implementable update law (37); detection delay τ ≥ 0.
    Theorem2,
}

/// What the vehicles use as the target-acceleration feedforward φ(t)ᵀŵ_i.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Estimator {
    /// ŵ_i follows the theorem's update law, starting from 0.
    Adaptive,
    /// ŵ_i ≡ 0: no feedforward.
    Off,
    /// ŵ_i ≡ w (the true weights): the feedforward is φ(t)ᵀw = a0(t) at the current time (the
    /// basis is a known function of time; only w is unknown in the paper). Then W̃ = 0 and the
    /// error dynamics are exactly the nominal linear loop (31) with W̃ = 0.
    Known,
}

/// Upper bounds on the thrust components (symmetric saturation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrustLimit {
    /// |τ_u| ≤ surge \[N\].
    pub surge: f64,
    /// |τ_v| ≤ sway \[N\].
    pub sway: f64,
    /// |τ_r| ≤ yaw [N m].
    pub yaw: f64,
}

/// Bounds on every vehicle's initial errors, for the envelope certificate: it then covers every
/// initial state with `‖p_i(0) − p0(0)‖ ≤ position_m` and `‖v_i(0) − v0(0)‖ ≤ velocity_m_s` for
/// every vehicle (the headings and yaw rates as in `initial`), not only the scenario's own
/// (docs/robustness.md#a-stated-region-of-initial-errors). The simulator runs `initial`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialErrors {
    /// Per vehicle, `‖p_i(0) − p0(0)‖ ≤ position_m` \[m\].
    #[serde(default)]
    pub position_m: f64,
    /// Per vehicle, `‖v_i(0) − v0(0)‖ ≤ velocity_m_s` (ground velocity) [m/s].
    #[serde(default)]
    pub velocity_m_s: f64,
}

/// Largest stated initial errors: a position error above this [m] (or a velocity error above
/// [`MAX_INITIAL_VELOCITY_ERROR`]) is no formation problem a UUV certificate addresses.
pub(crate) const MAX_INITIAL_POSITION_ERROR: f64 = 1e4;
/// See [`MAX_INITIAL_POSITION_ERROR`] [m/s].
pub(crate) const MAX_INITIAL_VELOCITY_ERROR: f64 = 100.0;

/// The heading loop (the paper is silent on it): `ṙ_cmd = −kp wrap(ψ − psi) − kd r`, fed
/// through the same feedback linearization as the position loop; with `ki > 0` (an extension
/// beyond the paper, docs/robustness.md#the-heading-loop) the PID law
/// `ṙ_cmd = −kp ψ̃ − kd r − ki ∫ψ̃`, `ψ̃ = wrap(ψ − psi)` (Fossen 2011, *Handbook of Marine Craft
/// Hydrodynamics and Motion Control*, §12, PID autopilots).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadingControl {
    /// Proportional gain [1/s²].
    #[serde(default = "default_heading_kp")]
    pub kp: f64,
    /// Derivative gain [1/s].
    #[serde(default = "default_heading_kd")]
    pub kd: f64,
    /// Integral gain [1/s³] (0, the default: the PD law, no integrator state).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ki: f64,
    /// Held heading \[rad\].
    #[serde(default)]
    pub psi: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn default_heading_kp() -> f64 {
    1.0
}
fn default_heading_kd() -> f64 {
    2.0
}

impl Default for HeadingControl {
    fn default() -> Self {
        Self { kp: default_heading_kp(), kd: default_heading_kd(), ki: 0.0, psi: 0.0 }
    }
}

/// The (1,2) and (2,2) entries of Theorem 2's P' that the update law (37) uses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PPrime {
    /// Accepted so a certificate's P' can be pasted; the update law does not use it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p11: Option<f64>,
    /// `P'₁₂`, the weight of the position terms in (37).
    pub p12: f64,
    /// `P'₂₂`, the weight of the velocity terms in (37).
    pub p22: f64,
}

impl PPrime {
    /// The documented default: the solution of `P'A + AᵀP' = −I` for the single informed,
    /// undelayed mode `A = [[0, 1], [−Kp, −Kv]]`:
    /// `p12 = 1/(2Kp)`, `p22 = (1 + Kp)/(2 Kp Kv)`, `p11 = Kv/(2Kp) + (1 + Kp)/(2Kv)`.
    pub fn lyapunov_default(kp: f64, kv: f64) -> Self {
        Self { p11: Some(kv / (2.0 * kp) + (1.0 + kp) / (2.0 * kv)), p12: 1.0 / (2.0 * kp), p22: (1.0 + kp) / (2.0 * kp * kv) }
    }
}

/// The run verdict's thresholds (see [`super::RunVerdict`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Thresholds {
    /// "converged" needs the ultimate position bound ≤ this \[m\].
    #[serde(default = "default_tol_position")]
    pub position: f64,
    /// … and the ultimate velocity bound ≤ this [m/s].
    #[serde(default = "default_tol_velocity")]
    pub velocity: f64,
    /// "diverged" when the ultimate position bound exceeds `growth` × the peak position error
    /// over the first 80% of the horizon (and the position threshold).
    #[serde(default = "default_growth")]
    pub growth: f64,
}

fn default_tol_position() -> f64 {
    0.1
}
fn default_tol_velocity() -> f64 {
    0.1
}
fn default_growth() -> f64 {
    1.0
}

impl Default for Thresholds {
    fn default() -> Self {
        Self { position: default_tol_position(), velocity: default_tol_velocity(), growth: default_growth() }
    }
}

/// A vehicle's state at t = 0: η = [x, y, ψ] and the body velocities.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleInitial {
    /// [x (north) m, y (east) m, ψ rad].
    pub eta: [f64; 3],
    /// u [m/s].
    #[serde(default)]
    pub surge: f64,
    /// v [m/s].
    #[serde(default)]
    pub sway: f64,
    /// r [rad/s].
    #[serde(default)]
    pub yaw_rate: f64,
}

/// The target's initial state as written: explicit, or drawn with a seed.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetInitialFile {
    position: Option<[f64; 2]>,
    velocity: Option<[f64; 2]>,
    seed: Option<u64>,
    position_range: Option<[f64; 2]>,
    speed_range: Option<[f64; 2]>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct AccelerationFile {
    #[serde(default)]
    x: Vec<BasisTermSpec>,
    #[serde(default)]
    y: Vec<BasisTermSpec>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetFile {
    initial: TargetInitialFile,
    #[serde(default)]
    acceleration: AccelerationFile,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    #[serde(default)]
    #[allow(dead_code)]
    note: Option<String>,
    #[serde(default)]
    graph: Option<Value>,
    gains: Value,
    law: Law,
    #[serde(default)]
    tau: Option<f64>,
    #[serde(default)]
    delay: Option<DelaySpec>,
    #[serde(default)]
    topology: Option<TopologyFile>,
    #[serde(default)]
    seed: Option<u64>,
    duration: f64,
    dt: f64,
    #[serde(default)]
    sample_dt: Option<f64>,
    #[serde(default)]
    vehicle: Option<Value>,
    initial: Vec<VehicleInitial>,
    target: TargetFile,
    #[serde(default)]
    estimator: Option<Estimator>,
    #[serde(default)]
    mismatch: BTreeMap<String, f64>,
    #[serde(default)]
    thrust_limit: Option<ThrustLimit>,
    #[serde(default)]
    current: Option<[f64; 2]>,
    #[serde(default)]
    uncertainty: BTreeMap<String, f64>,
    #[serde(default)]
    current_max: Option<f64>,
    #[serde(default)]
    rotary_current: Option<RotaryCurrent>,
    #[serde(default)]
    current_rate_max: Option<f64>,
    #[serde(default)]
    cancellation: Option<f64>,
    #[serde(default)]
    initial_errors: Option<InitialErrors>,
    #[serde(default)]
    p_prime: Option<PPrime>,
    #[serde(default)]
    heading: Option<HeadingControl>,
    #[serde(default)]
    verdict: Option<Thresholds>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScheduleEntry {
    t: f64,
    graph: Value,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RandomTopologyFile {
    graphs: Vec<Value>,
    min_dwell: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TopologyFile {
    #[serde(default)]
    schedule: Option<Vec<ScheduleEntry>>,
    #[serde(default)]
    random: Option<RandomTopologyFile>,
}

/// The target after resolution: initial state and the per-axis basis with true weights.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetSetup {
    /// Initial position `[x (north), y (east)]` \[m\].
    pub position: [f64; 2],
    /// Initial velocity `[v_x, v_y]` [m/s].
    pub velocity: [f64; 2],
    /// Acceleration basis of the x (north) axis.
    pub x: AxisBasis,
    /// Acceleration basis of the y (east) axis.
    pub y: AxisBasis,
}

/// Default CSV/figure sampling interval \[s\].
pub(crate) const DEFAULT_SAMPLE_DT: f64 = 0.1;

/// Most integration steps one run takes (200 s at dt = 1 ms is 2e5).
pub(super) const MAX_STEPS: usize = 50_000_000;
/// Most steps of delayed history one run keeps (τ / dt).
pub(super) const MAX_DELAY_STEPS: usize = 10_000_000;
/// Most numbers a recorded trajectory may hold (rows × columns, ~8 bytes each in memory).
pub(super) const MAX_SAMPLES: usize = 200_000_000;

/// A validated scenario, ready to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The communication graph: the followers' adjacency and who is informed of the target.
    pub graph: Graph,
    /// The control and update-law gains.
    pub gains: Gains,
    /// The tracking and update laws.
    pub law: Law,
    /// Detection delay τ \[s\]: 0, or at least `dt` (any value, not only multiples of dt). With a
    /// `delay` profile, the τ of the update law (37) (the parser sets the profile's upper bound).
    pub tau: f64,
    /// A time-varying delay of the target information; `None` is the constant `tau`.
    pub delay: Option<DelayProfile>,
    /// A switching topology; `graph` is then its first graph. `None`: `graph` throughout.
    pub topology: Option<Topology>,
    /// Seeds every random choice of the delay profile and the topology.
    pub seed: u64,
    /// Horizon T \[s\], a multiple of `dt`.
    pub duration: f64,
    /// RK4 step \[s\].
    pub dt: f64,
    /// Interval of the rows of `trajectory.csv` and of the figure points \[s\].
    pub sample_dt: f64,
    /// The controller's model (nominal parameters).
    pub nominal: VehicleParams,
    /// The plant's parameters (nominal with `mismatch` applied).
    pub plant: VehicleParams,
    /// The applied mismatch fractions (for the report).
    pub mismatch: BTreeMap<String, f64>,
    /// Each vehicle's state at t = 0, one per graph node.
    pub initial: Vec<VehicleInitial>,
    /// The target's initial state and acceleration basis.
    pub target: TargetSetup,
    /// What the vehicles use as the acceleration feedforward.
    pub estimator: Estimator,
    /// P' entries for the update law (37).
    pub p_prime: PPrime,
    /// True when `p_prime` came from the scenario, false for [`PPrime::lyapunov_default`].
    pub p_prime_given: bool,
    /// The heading loop.
    pub heading: HeadingControl,
    /// Symmetric saturation of the thrust; `None`: unlimited.
    pub thrust_limit: Option<ThrustLimit>,
    /// The current's constant part in the earth frame [m/s] (uniform and irrotational).
    pub current: [f64; 2],
    /// The current's rotary part (`None`: the current is constant); [`Scenario::current_at`].
    pub rotary_current: Option<RotaryCurrent>,
    /// What the user states about the real vehicle, for the operating-envelope certificate: a
    /// relative bound per hydrodynamic coefficient (`"all"` expanded), `true = model (1 + ε)`,
    /// `|ε| ≤ bound`. Empty: the model is exact.
    pub uncertainty: BTreeMap<String, f64>,
    /// A bound on the current's speed [m/s] (the simulated current's largest speed when not
    /// given).
    pub current_max: f64,
    /// A bound on the current's rate of change `‖V̇_c‖` [m/s²] (the simulated current's rate
    /// when not given: 0 for a constant current).
    pub current_rate_max: f64,
    /// The fraction of the modelled Coriolis and damping forces the feedback linearization
    /// cancels: 1 (the paper's law, the default) to 0 (none: PD on the kinematics with
    /// acceleration feed-forward).
    pub cancellation: f64,
    /// Bounds on every vehicle's initial errors the envelope certificate covers
    /// ([`InitialErrors`]); `None`: the scenario's own initial state only.
    pub initial_errors: Option<InitialErrors>,
    /// The thresholds of the run's verdict.
    pub thresholds: Thresholds,
}

/// Largest relative coefficient error accepted: beyond it a coefficient may change sign or a
/// mass vanish, and no feedback-linearizing certificate can hold.
pub(crate) const MAX_UNCERTAINTY: f64 = 0.9;

/// The largest current speed [m/s] a scenario states (`current`, `current_max`): an input bound,
/// far above the few m/s of the strongest tidal streams; beyond it the dynamics are meaningless
/// (a current of 1e308 m/s reached the simulator's step-size check as NaN).
const MAX_CURRENT: f64 = 10.0;

/// The largest current rate of change [m/s²] a scenario states (`current_rate_max`, or a
/// `rotary_current`'s `2π a / T`): a current reaching 10 m/s in a second is no ocean current.
const MAX_CURRENT_RATE: f64 = 10.0;

/// The fewest integration steps per turn of a `rotary_current` (its `period` over `dt`): the
/// fixed-step integrator (RK4) reads the current at its stage times, and a turn in fewer steps
/// is resolved too coarsely for the recorded run to be the turning current's.
pub(crate) const MIN_STEPS_PER_TURN: f64 = 20.0;

/// A stated bound on the current (`current_max`, `current_rate_max`): at least what the
/// simulated current reaches (`simulated`, its default), at most `cap`.
fn stated_bound(name: &str, unit: &str, given: Option<f64>, simulated: f64, cap: f64) -> Result<f64, SimError> {
    let shown = crate::report::number;
    if !(simulated.is_finite() && simulated <= cap) {
        return Err(bad(format!("the simulated current reaches {} {unit} (`{name}`): at most {cap} {unit} is accepted", shown(simulated))));
    }
    match given {
        Some(c) if !(c.is_finite() && c >= 0.0) => Err(bad(format!("{name} = {} must be finite and >= 0 [{unit}]", shown(c)))),
        Some(c) if c > cap => Err(bad(format!("{name} = {} must be at most {cap} {unit}", shown(c)))),
        Some(c) if c < simulated => Err(bad(format!(
            "the simulated current reaches {} {unit}, above `{name}` = {} {unit} (the bound must hold for the current simulated)",
            shown(simulated),
            shown(c)
        ))),
        Some(c) => Ok(c),
        None => Ok(simulated),
    }
}

/// `uncertainty` with `"all"` expanded to every coefficient (explicit keys override it),
/// validated by name.
fn expand_uncertainty(given: &BTreeMap<String, f64>) -> Result<BTreeMap<String, f64>, SimError> {
    let mut out = BTreeMap::new();
    if let Some(&all) = given.get("all") {
        for name in COEFFICIENTS {
            out.insert(name.to_string(), all);
        }
    }
    for (name, &value) in given {
        if name != "all" && !COEFFICIENTS.contains(&name.as_str()) {
            return Err(bad(format!("uncertainty: unknown coefficient `{name}` (expected `all` or one of {})", COEFFICIENTS.join(", "))));
        }
        if !(value.is_finite() && (0.0..MAX_UNCERTAINTY).contains(&value)) {
            return Err(bad(format!("uncertainty.{name} = {value} must be in [0, {MAX_UNCERTAINTY}) (a relative bound)")));
        }
        if name != "all" {
            out.insert(name.clone(), value);
        }
    }
    Ok(out)
}

fn bad(message: impl Into<String>) -> SimError {
    SimError::Input(message.into())
}

pub(crate) fn resolve_path(base: &Path, relative: &str) -> PathBuf {
    let p = Path::new(relative);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

impl Scenario {
    /// Reads a scenario file; relative paths inside it are resolved against its directory.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, SimError> {
        let path = path.as_ref();
        let text = crate::model::json::read_bounded(path, crate::model::json::MAX_INPUT_BYTES)
            .map_err(|e| bad(format!("cannot read scenario file {}: {e}", path.display())))?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_json_str(&text, base).map_err(|e| match e {
            SimError::Input(m) => bad(format!("scenario {}: {m}", path.display())),
            other => other,
        })
    }

    /// Parses and validates scenario text; `base` is the directory relative paths refer to.
    pub fn from_json_str(text: &str, base: &Path) -> Result<Self, SimError> {
        let file: ScenarioFile = crate::model::json::from_str(text).map_err(|e| bad(format!("malformed JSON: {e}")))?;
        let topology = file.topology.map(|t| resolve_topology(t, base)).transpose()?;
        let graph = match (&file.graph, &topology) {
            (Some(v), None) => load_graph(base, v, "graph")?,
            (None, Some(t)) => t.graphs[0].clone(),
            (Some(_), Some(_)) => {
                return Err(bad("give `graph` or `topology`, not both (the topology's first graph is in force at t = 0)"))
            }
            (None, None) => return Err(bad("missing field `graph` (or a `topology`)")),
        };
        let gains = match &file.gains {
            Value::String(p) => Gains::from_path(resolve_path(base, p)),
            v @ Value::Object(_) => Gains::from_json_str(&v.to_string()),
            _ => return Err(bad("`gains` must be a gains object or a path string")),
        }
        .map_err(|e| bad(format!("`gains`: {e}")))?;
        let nominal = match &file.vehicle {
            None => VehicleParams::bluerov2(),
            Some(Value::String(p)) => VehicleParams::from_path(&resolve_path(base, p))?,
            Some(v @ Value::Object(_)) => VehicleParams::from_json_str(&v.to_string())?,
            Some(_) => return Err(bad("`vehicle` must be a parameter object or a path string")),
        };
        let target = resolve_target(&file.target)?;
        let delay = file.delay.map(|d| d.resolve(base)).transpose()?;
        let tau = match (&delay, file.tau) {
            (Some(_), Some(_)) => {
                return Err(bad("give `delay` or the legacy `tau`, not both (`tau` is `delay` {\"kind\": \"constant\"})"))
            }
            (Some(profile), None) => profile.bounds().1,
            (None, tau) => tau.unwrap_or(0.0),
        };
        let scenario = Scenario {
            plant: nominal.perturbed(&file.mismatch)?,
            mismatch: file.mismatch,
            nominal,
            p_prime_given: file.p_prime.is_some(),
            p_prime: file.p_prime.unwrap_or(PPrime::lyapunov_default(gains.kp, gains.kv)),
            graph,
            gains,
            law: file.law,
            tau,
            delay,
            topology,
            seed: file.seed.unwrap_or(0),
            duration: file.duration,
            dt: file.dt,
            sample_dt: file.sample_dt.unwrap_or(DEFAULT_SAMPLE_DT),
            initial: file.initial,
            target,
            estimator: file.estimator.unwrap_or(Estimator::Adaptive),
            heading: file.heading.unwrap_or_default(),
            thrust_limit: file.thrust_limit,
            current: match file.current {
                Some(c) if !(c[0].is_finite() && c[1].is_finite() && c[0].hypot(c[1]) <= MAX_CURRENT) => {
                    return Err(bad(format!(
                        "`current` = [{}, {}]: its speed must be at most {MAX_CURRENT} m/s (far above any current a UUV operates in)",
                        crate::report::number(c[0]),
                        crate::report::number(c[1])
                    )))
                }
                c => c.unwrap_or([0.0, 0.0]),
            },
            rotary_current: file.rotary_current.map(|r| r.validate().map(|()| r)).transpose()?,
            uncertainty: expand_uncertainty(&file.uncertainty)?,
            current_max: stated_bound(
                "current_max",
                "m/s",
                file.current_max,
                file.current.map_or(0.0, |c| c[0].hypot(c[1])) + file.rotary_current.map_or(0.0, |r| r.amplitude),
                MAX_CURRENT,
            )?,
            current_rate_max: stated_bound(
                "current_rate_max",
                "m/s²",
                file.current_rate_max,
                file.rotary_current.map_or(0.0, |r| r.rate()),
                MAX_CURRENT_RATE,
            )?,
            initial_errors: file.initial_errors,
            cancellation: match file.cancellation {
                Some(k) if (0.0..=1.0).contains(&k) => k,
                Some(k) => {
                    return Err(bad(format!(
                        "cancellation = {k} must be in [0, 1] (the fraction of the modelled damping and Coriolis forces cancelled)"
                    )))
                }
                None => 1.0,
            },
            thresholds: file.verdict.unwrap_or_default(),
        };
        scenario.validate()?;
        Ok(scenario)
    }

    /// Number of RK4 steps, `duration / dt`.
    pub fn steps(&self) -> usize {
        (self.duration / self.dt).round() as usize
    }

    /// Rows (an upper bound: every `sample_every` steps and the last) and columns of the recorded
    /// trajectory, as `trajectory.csv` has them; rows as f64 so that absurd scenarios stay finite.
    pub fn trajectory_shape(&self) -> (f64, usize) {
        let rows = (self.duration / self.dt) / self.sample_every() as f64 + 2.0;
        let channel = if self.records_channel() { 2 } else { 0 };
        // Per vehicle: the 15 state and thrust columns, the estimates, `zx`, `zy` with integral
        // action and `zpsi` with heading integral action.
        let integrators = if self.gains.ki.unwrap_or(0.0) > 0.0 { 2 } else { 0 } + if self.heading.ki > 0.0 { 1 } else { 0 };
        (rows, 5 + self.graph.n() * (15 + self.target.x.len() + self.target.y.len() + integrators) + channel)
    }

    /// True when `trajectory.csv` carries the `tau` and `graph` columns: a `delay` profile or a
    /// `topology` was given.
    pub fn records_channel(&self) -> bool {
        self.delay.is_some() || self.topology.is_some()
    }

    /// The seeds of the delay profile's and the topology's random choices: the first two
    /// outputs of SplitMix64 seeded with `seed`, so the two never share a stream.
    pub fn channel_seeds(&self) -> (u64, u64) {
        let mut master = SplitMix64::new(self.seed);
        (master.next_u64(), master.next_u64())
    }

    /// The current at time `t` [m/s], earth frame: the constant part plus the rotary part
    /// (src/sim/current.rs).
    pub fn current_at(&self, t: f64) -> [f64; 2] {
        super::current::current_at(self.current, self.rotary_current.as_ref(), t)
    }

    /// The bounds a certificate covers: the stated `current_max` and `current_rate_max`, or
    /// the simulated current's own speed `‖current‖ + a` and rate `2π a / T` where larger
    /// (src/sim/current.rs: both exact).
    pub fn current_bounds(&self) -> (f64, f64) {
        let speed = self.current[0].hypot(self.current[1]) + self.rotary_current.map_or(0.0, |r| r.amplitude);
        let rate = self.rotary_current.map_or(0.0, |r| r.rate());
        (self.current_max.max(speed), self.current_rate_max.max(rate))
    }

    /// The largest delay of the run \[s\]: what the delay line must hold.
    pub fn max_delay(&self) -> f64 {
        self.delay.as_ref().map_or(self.tau, |d| d.bounds().1.max(self.tau))
    }

    /// Steps between recorded samples (at least 1).
    pub fn sample_every(&self) -> usize {
        ((self.sample_dt / self.dt).round() as usize).max(1)
    }

    /// Every consistency rule, with the offending field named, and the size limits
    /// (`MAX_STEPS`, `MAX_DELAY_STEPS`, `MAX_SAMPLES`) checked before anything is allocated. Run by the constructors; call it
    /// again after editing a scenario in code.
    pub fn validate(&self) -> Result<(), SimError> {
        let n = self.graph.n();
        let finite_pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(format!("`{name}` = {v} must be finite and > 0")))
            }
        };
        finite_pos("dt", self.dt)?;
        finite_pos("duration", self.duration)?;
        finite_pos("sample_dt", self.sample_dt)?;
        if let Some(profile) = &self.delay {
            profile.validate(self.dt, self.duration)?;
        }
        if !(self.tau.is_finite() && self.tau >= 0.0) {
            return Err(bad(format!("`tau` = {} must be finite and >= 0", self.tau)));
        }
        let steps = self.duration / self.dt;
        if !(0.0..=MAX_STEPS as f64).contains(&steps) {
            return Err(bad(format!(
                "`duration` / `dt` = {steps:e} steps: at most {MAX_STEPS:e} are run (a longer `dt` or a shorter `duration`)"
            )));
        }
        let delay_steps = self.max_delay() / self.dt;
        if !(0.0..=MAX_DELAY_STEPS as f64).contains(&delay_steps) {
            let name = if self.delay.is_some() { "the largest delay of `delay`" } else { "`tau`" };
            return Err(bad(format!(
                "{name} / `dt` = {delay_steps:e} steps of history: at most {MAX_DELAY_STEPS:e} are kept (a longer `dt` or a shorter delay)"
            )));
        }
        if let Some(topology) = &self.topology {
            topology.validate(self.dt, self.duration)?;
            if topology.graphs[0] != self.graph {
                return Err(bad("`graph` must be the topology's first graph"));
            }
        }
        let (rows, columns) = self.trajectory_shape();
        let samples = rows * columns as f64;
        if !(0.0..=MAX_SAMPLES as f64).contains(&samples) {
            return Err(bad(format!(
                "the trajectory would hold {samples:e} numbers (steps / sample_every x columns): at most {MAX_SAMPLES:e}; \
                 raise `sample_dt`"
            )));
        }
        if steps < 1.0 || (steps - steps.round()).abs() > 1e-6 * steps.max(1.0) {
            return Err(bad(format!("`duration` = {} must be a positive multiple of `dt` = {}", self.duration, self.dt)));
        }
        if self.tau > 0.0 && self.tau < self.dt * (1.0 - 1e-9) {
            return Err(bad(format!(
                "`tau` = {} is below `dt` = {}: the delayed state would lie inside the current step; \
                 use tau = 0 or dt <= tau",
                self.tau, self.dt
            )));
        }
        if self.law == Law::Theorem1 && (self.tau != 0.0 || self.max_delay() != 0.0) {
            return Err(bad(format!(
                "`law` = \"theorem1\" is the undelayed law (7)/(13) and needs `tau` = 0 (got {}); \
                 use \"theorem2\" for a detection delay",
                self.tau
            )));
        }
        if self.initial.len() != n {
            return Err(bad(format!("`initial` has {} vehicles but the graph has {n}", self.initial.len())));
        }
        for (i, v) in self.initial.iter().enumerate() {
            if !(v.eta.iter().all(|x| x.is_finite()) && v.surge.is_finite() && v.sway.is_finite() && v.yaw_rate.is_finite()) {
                return Err(bad(format!("`initial[{i}]` has a non-finite entry")));
            }
        }
        if self.estimator == Estimator::Adaptive {
            let need = |name: &str, v: Option<f64>| {
                v.map(|_| ()).ok_or_else(|| bad(format!("the adaptive estimator of law {:?} needs gain `{name}` in `gains`", self.law)))
            };
            match self.law {
                Law::Theorem1 => {
                    need("k1", self.gains.k1)?;
                    need("k2", self.gains.k2)?;
                }
                Law::Theorem2 => {
                    need("r", self.gains.r)?;
                    need("rho1", self.gains.rho1)?;
                    need("rho2", self.gains.rho2)?;
                }
            }
        }
        if !(self.p_prime.p12.is_finite() && self.p_prime.p22.is_finite()) {
            return Err(bad("`p_prime` entries must be finite"));
        }
        if !(self.heading.kp.is_finite()
            && self.heading.kp > 0.0
            && self.heading.kd.is_finite()
            && self.heading.kd > 0.0
            && self.heading.psi.is_finite())
        {
            return Err(bad("`heading`: kp and kd must be finite and > 0, psi finite"));
        }
        let h = self.heading;
        if !(h.ki.is_finite() && h.ki >= 0.0) {
            return Err(bad(format!("`heading.ki` = {} must be finite and >= 0", h.ki)));
        }
        if h.ki > 0.0 && h.kd * h.kp <= h.ki {
            // Routh–Hurwitz of s³ + kd s² + kp s + ki: all coefficients > 0 and kd kp > ki.
            return Err(bad(format!(
                "`heading.ki` = {} must be below `heading.kd` * `heading.kp` = {} (Routh–Hurwitz of s^3 + kd s^2 + kp s + ki: the PID heading loop is unstable otherwise)",
                h.ki,
                h.kd * h.kp
            )));
        }
        if let Some(l) = self.thrust_limit {
            for (name, v) in [("surge", l.surge), ("sway", l.sway), ("yaw", l.yaw)] {
                finite_pos(&format!("thrust_limit.{name}"), v)?;
            }
        }
        if !self.current.iter().all(|c| c.is_finite()) {
            return Err(bad("`current` entries must be finite"));
        }
        if let Some(rotary) = &self.rotary_current {
            rotary.validate()?;
            if rotary.period < MIN_STEPS_PER_TURN * self.dt {
                return Err(bad(format!(
                    "`rotary_current.period` = {} s must be at least {MIN_STEPS_PER_TURN} steps of `dt` = {} s: the fixed-step integrator resolves a turn in no fewer steps, and a faster turn would be integrated inaccurately without a warning",
                    crate::report::number(rotary.period),
                    crate::report::number(self.dt)
                )));
            }
        }
        // The stated bounds against their caps only: a scenario built in code may state less than
        // it simulates, and the certificate then covers the larger (`Scenario::current_bounds`).
        stated_bound("current_max", "m/s", Some(self.current_max), 0.0, MAX_CURRENT)?;
        stated_bound("current_rate_max", "m/s²", Some(self.current_rate_max), 0.0, MAX_CURRENT_RATE)?;
        let (speed, rate) = self.current_bounds();
        if speed == 0.0 && rate > 0.0 {
            return Err(bad(format!(
                "`current_rate_max` = {} m/s² with no current (`current_max` = 0): a current bounded by 0 m/s cannot change; state `current_max`, or leave `current_rate_max` out",
                crate::report::number(rate)
            )));
        }
        if let Some(e) = self.initial_errors {
            for (name, v, cap) in
                [("position_m", e.position_m, MAX_INITIAL_POSITION_ERROR), ("velocity_m_s", e.velocity_m_s, MAX_INITIAL_VELOCITY_ERROR)]
            {
                if !(v.is_finite() && (0.0..=cap).contains(&v)) {
                    return Err(bad(format!("`initial_errors.{name}` = {} must be in [0, {cap}]", crate::report::number(v))));
                }
            }
            if e.position_m == 0.0 && e.velocity_m_s == 0.0 {
                return Err(bad(
                    "`initial_errors`: state `position_m` or `velocity_m_s` (> 0); both 0 is the formation at rest, which `initial` states",
                ));
            }
        }
        finite_pos("verdict.position", self.thresholds.position)?;
        finite_pos("verdict.velocity", self.thresholds.velocity)?;
        finite_pos("verdict.growth", self.thresholds.growth)?;
        if !(self.target.position.iter().chain(&self.target.velocity).all(|x| x.is_finite())) {
            return Err(bad("`target.initial` entries must be finite"));
        }
        Ok(())
    }
}

/// A graph given as an object or a path, errors prefixed with its field.
fn load_graph(base: &Path, value: &Value, field: &str) -> Result<Graph, SimError> {
    match value {
        Value::String(p) => Graph::from_path(resolve_path(base, p)),
        v @ Value::Object(_) => Graph::from_json_str(&v.to_string()),
        _ => return Err(bad(format!("`{field}` must be a graph object or a path string"))),
    }
    .map_err(|e| bad(format!("`{field}`: {e}")))
}

fn resolve_topology(file: TopologyFile, base: &Path) -> Result<Topology, SimError> {
    let (values, fields, switching): (Vec<&Value>, Vec<String>, Switching) = match (&file.schedule, &file.random) {
        (Some(entries), None) => {
            if entries.is_empty() {
                return Err(bad("`topology.schedule` needs at least one entry"));
            }
            let fields = (0..entries.len()).map(|k| format!("topology.schedule[{k}].graph")).collect();
            (entries.iter().map(|e| &e.graph).collect(), fields, Switching::Schedule(entries.iter().map(|e| e.t).collect()))
        }
        (None, Some(random)) => {
            if random.graphs.is_empty() {
                return Err(bad("`topology.random.graphs` needs at least one graph"));
            }
            let fields = (0..random.graphs.len()).map(|k| format!("topology.random.graphs[{k}]")).collect();
            (random.graphs.iter().collect(), fields, Switching::Random { min_dwell: random.min_dwell })
        }
        _ => return Err(bad("`topology` needs exactly one of `schedule` and `random`")),
    };
    let graphs = values.iter().zip(&fields).map(|(v, f)| load_graph(base, v, f)).collect::<Result<_, _>>()?;
    Ok(Topology { graphs, switching, fields })
}

fn resolve_target(file: &TargetFile) -> Result<TargetSetup, SimError> {
    let init = &file.initial;
    let (position, velocity) = match init.seed {
        Some(seed) => {
            if init.position.is_some() || init.velocity.is_some() {
                return Err(bad("`target.initial`: give `seed` (random draw) or `position`/`velocity`, not both"));
            }
            let [plo, phi] = init.position_range.unwrap_or([-10.0, 10.0]);
            let [slo, shi] = init.speed_range.unwrap_or([0.0, 0.5]);
            if !(plo.is_finite() && phi.is_finite() && plo <= phi && slo.is_finite() && shi.is_finite() && slo <= shi) {
                return Err(bad("`target.initial`: ranges must be finite [lo, hi] with lo <= hi"));
            }
            // Draw order: x, y, surge speed. The heading is 0, so the velocity is [speed, 0]
            // (the paper: "the remaining states are zero").
            let mut rng = SplitMix64::new(seed);
            let x = rng.uniform(plo, phi);
            let y = rng.uniform(plo, phi);
            let speed = rng.uniform(slo, shi);
            ([x, y], [speed, 0.0])
        }
        None => {
            if init.position_range.is_some() || init.speed_range.is_some() {
                return Err(bad("`target.initial`: `position_range`/`speed_range` need a `seed`"));
            }
            let position = init.position.ok_or_else(|| bad("`target.initial` needs `position` (or a `seed`)"))?;
            (position, init.velocity.unwrap_or([0.0, 0.0]))
        }
    };
    let axis = |name: &str, specs: &[BasisTermSpec]| -> Result<AxisBasis, SimError> {
        Ok(AxisBasis { terms: specs.iter().enumerate().map(|(k, s)| s.resolve(name, k)).collect::<Result<_, _>>()? })
    };
    Ok(TargetSetup { position, velocity, x: axis("x", &file.acceleration.x)?, y: axis("y", &file.acceleration.y)? })
}
