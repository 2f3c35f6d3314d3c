//! The closed loop and its fixed-step RK4 integration.
//!
//! State, stacked: per vehicle `[x, y, ψ, u_r, v_r, r]` (ν_r is the body velocity relative to
//! the water; it equals ν when there is no current), then the target `[p0x, p0y, v0x, v0y]`, then
//! the integrators of the consensus signal (`[z_x, z_y]` per vehicle, with integral action
//! `ki > 0`), then those of the heading error (`∫ψ̃` per vehicle, with heading integral action
//! `heading.ki > 0`), then per vehicle the estimates `[ŵ_x; ŵ_y]` (one entry per basis function
//! of each axis; last, where the exact flow of the estimator's stiff part reads them).
//!
//! Per axis, vehicle i's tracking law is, with neighbour terms at the current time and target
//! terms (b_i) through the delay line (superscript d: value at t − τ):
//!
//! `u_i = φ(t)ᵀŵ_i − Kp (Σ_j a_ij (p_i − p_j) + b_i (p_i^d − p0^d))
//!               − Kv (Σ_j a_ij (v_i − v_j) + b_i (v_i^d − v0^d))`,
//!
//! which is law (29), and law (7) when τ = 0. The update laws, with `ξ_i`, `ζ_i` of (8):
//! - Theorem 1, (13): `dŵ_i/dt = −φ (k1 (Hζ)_i + k2 (Hξ)_i)`,
//!   `(Hζ)_i = Σ_j a_ij (ζ_i − ζ_j) + b_i ζ_i`;
//! - Theorem 2, (37) (= (34) with the unavailable p0(t), v0(t) replaced by their delayed values,
//!   (35)–(36), and with a_ij on neighbour terms and b_i on target terms as in (29)):
//!   `dŵ_i/dt = φ [τ r (Kp (Σ a_ij (p_i − p_j) + b_i (p_i^d − p0^d)) + Kv (Σ a_ij (v_i − v_j) + b_i (v_i^d − v0^d)))
//!               − p12 (Σ a_ij (p_i − p_j) + b_i (p_i − p0^d)) − p22 (Σ a_ij (v_i − v_j) + b_i (v_i − v0^d))]
//!               − ρ1 ŵ_i − ρ2 Σ_j a_ij (ŵ_i − ŵ_j)`.
//!
//! The earth-frame command `u_i` and the heading command go through the feedback linearization
//! of the controller's nominal model ([`super::vehicle::Model::linearizing_thrust`]); the thrust
//! is saturated if limits are set and drives the plant's (possibly perturbed) model, in the
//! relative-velocity form `M ν̇_r = τ − C(ν_r)ν_r − D(ν_r)ν_r`, `η̇ = R(ψ)ν_r + [V_c(t); 0]` for a
//! uniform irrotational current V_c(t), constant or with a rotary part (`current.rs`). The form
//! holds for a varying current too when the vehicle is neutrally buoyant: the accelerating water
//! pushes it with `(m + m_A) V̇_c` (Froude–Krylov plus added mass; Newman, *Marine
//! Hydrodynamics*, MIT Press 1977, §4.13), so the water's acceleration moves the vehicle with
//! it and the relative motion does not feel it. The controller measures the ground velocity and
//! does not know the current.

use super::current::{current_at, RotaryCurrent};
use super::delay_profile::{DelayRealization, DelayRecorder, DelayReport, Side};
use super::history::DelayLine;
use super::rk4::Rk4;
use super::scenario::{Estimator, Law, Scenario};
use super::step_check::{self, StepCheck, MAX_CHECKED_STATES};
use super::stiff::LinearFlow;
use super::summary::{Metrics, Summary};
use super::target::AxisBasis;
use super::topology::TopologyReport;
use super::vehicle::Model;
use super::SimError;

/// States whose magnitude exceeds this are treated as a blow-up (the run stops, "diverged").
const BLOW_UP: f64 = 1e12;

/// Sampled time series of one run (the rows of `trajectory.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The column names, the CSV header (`t` first).
    pub columns: Vec<String>,
    /// Row-major samples, `columns.len()` values per row.
    pub data: Vec<f64>,
}

impl Trajectory {
    /// Values per row: the column count.
    pub fn width(&self) -> usize {
        self.columns.len()
    }

    /// Samples recorded.
    pub fn rows(&self) -> usize {
        self.data.len() / self.width()
    }

    /// Row `k`, in column order (panics when `k ≥ rows()`).
    pub fn row(&self, k: usize) -> &[f64] {
        &self.data[k * self.width()..(k + 1) * self.width()]
    }

    /// A column by name (e.g. `"t"`, `"uuv1_ex"`).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.columns.iter().position(|c| c == name)?;
        Some((0..self.rows()).map(|k| self.data[k * self.width() + j]).collect())
    }

    /// CSV with a header line; numbers in Rust's shortest round-trip form (deterministic).
    pub fn write_csv(&self, mut out: impl std::io::Write) -> std::io::Result<()> {
        use std::fmt::Write as _;
        writeln!(out, "{}", self.columns.join(","))?;
        let mut line = String::with_capacity(self.width() * 12);
        for k in 0..self.rows() {
            line.clear();
            for (j, v) in self.row(k).iter().enumerate() {
                if j > 0 {
                    line.push(',');
                }
                write!(line, "{v}").expect("writing to a String cannot fail");
            }
            line.push('\n');
            out.write_all(line.as_bytes())?;
        }
        Ok(())
    }
}

/// A finished run: the summary and the sampled trajectory.
#[derive(Debug, Clone)]
pub struct Run {
    /// The run's verdict and metrics (`summary.json`).
    pub summary: Summary,
    /// The sampled time series (`trajectory.csv`).
    pub trajectory: Trajectory,
}

/// Column names of `trajectory.csv` for n vehicles with the given basis sizes, with `tau` and
/// `graph` at the end when the run records the channel.
fn column_names(n: usize, nbx: usize, nby: usize, integral: bool, heading_integral: bool, channel: bool) -> Vec<String> {
    let mut cols: Vec<String> = ["t", "target_x", "target_y", "target_vx", "target_vy"].iter().map(|s| s.to_string()).collect();
    for i in 1..=n {
        for q in ["x", "y", "psi", "u", "v", "r", "vx", "vy", "ex", "ey", "evx", "evy", "tau_u", "tau_v", "tau_r"] {
            cols.push(format!("uuv{i}_{q}"));
        }
        for k in 0..nbx {
            cols.push(format!("uuv{i}_what_x{k}"));
        }
        for k in 0..nby {
            cols.push(format!("uuv{i}_what_y{k}"));
        }
        if integral {
            cols.extend([format!("uuv{i}_zx"), format!("uuv{i}_zy")]);
        }
        if heading_integral {
            cols.push(format!("uuv{i}_zpsi"));
        }
    }
    if channel {
        cols.extend(["tau".to_string(), "graph".to_string()]);
    }
    cols
}

/// One graph's data as the right-hand side reads it.
#[derive(Debug, Clone)]
struct GraphData {
    neighbours: Vec<Vec<(usize, f64)>>,
    b: Vec<f64>,
}

impl GraphData {
    fn new(graph: &crate::Graph) -> Self {
        let n = graph.n();
        let adj = graph.adjacency();
        let neighbours = (0..n).map(|i| (0..n).filter(|&j| adj[(i, j)] != 0.0).map(|j| (j, adj[(i, j)])).collect()).collect();
        Self { neighbours, b: graph.informed().iter().copied().collect() }
    }
}

/// A delay (≥ 0) in grid steps, snapped to the grid point it is within 1e-9 steps of (a cast
/// rather than `round`, a library call on the baseline x86-64 target, as this runs every stage
/// under a delay profile).
fn snapped_steps(delay: f64, dt: f64) -> f64 {
    let steps = delay / dt;
    let nearest = (steps + 0.5) as u64 as f64;
    if (steps - nearest).abs() < 1e-9 {
        nearest
    } else {
        steps
    }
}

fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    if (-PI..PI).contains(&a) {
        a
    } else {
        (a + PI).rem_euclid(2.0 * PI) - PI
    }
}

/// The closed-loop right-hand side with its precomputed data and scratch space.
struct ClosedLoop {
    n: usize,
    nbx: usize,
    nby: usize,
    law: Law,
    estimator: Estimator,
    kp: f64,
    kv: f64,
    /// Integral gain on the consensus signal (0: the paper's law, no integrator states).
    ki: f64,
    k1: f64,
    k2: f64,
    r: f64,
    p12: f64,
    p22: f64,
    tau: f64,
    tau_steps: f64,
    /// The time-varying delay; `None` for the constant `tau` (then `tau_steps`).
    delay: Option<DelayRealization>,
    dt: f64,
    /// The active graph's data (a copy of `graphs[distinct[active]]`).
    neighbours: Vec<Vec<(usize, f64)>>,
    b: Vec<f64>,
    /// The distinct graphs of the topology (one without a topology).
    graphs: Vec<GraphData>,
    /// For each topology entry, its index in `graphs`.
    distinct: Vec<usize>,
    /// For each of `graphs`, the first topology entry holding it.
    firsts: Vec<usize>,
    /// The topology entry in force.
    active: usize,
    basis_x: AxisBasis,
    basis_y: AxisBasis,
    nominal: Model,
    /// The fraction of the modelled Coriolis and damping forces the controller cancels.
    cancellation: f64,
    plant: Model,
    /// The heading law's `(k_p, k_d, ψ_d)`.
    heading: (f64, f64, f64),
    /// The heading law's integral gain (0: the PD law, no heading integrator states).
    heading_ki: f64,
    thrust_limit: Option<[f64; 3]>,
    /// The current's constant part and rotary part (earth frame).
    current: [f64; 2],
    rotary_current: Option<RotaryCurrent>,
    history: DelayLine,
    // scratch
    m_now: Vec<f64>,
    m_del: Vec<f64>,
    phix: Vec<f64>,
    phiy: Vec<f64>,
    sincos: Vec<(f64, f64)>,
    nbr_p: Vec<f64>,
    nbr_v: Vec<f64>,
    tgt_p: Vec<f64>,
    tgt_v: Vec<f64>,
    u_cmd: Vec<f64>,
    thrust: Vec<f64>,
    a0: [f64; 2],
    /// Time at which phix, phiy, a0 were evaluated.
    phi_time: f64,
    /// True weights w per axis.
    wx: Vec<f64>,
    wy: Vec<f64>,
    /// The exact flow of (37)'s −ρ1 ŵ − ρ2 (L ⊗ I) ŵ (adaptive law (29)/(37) only), one per
    /// distinct graph; those terms are then left out of `deriv` and integrated exactly (`stiff.rs`).
    flows: Vec<Option<LinearFlow>>,
}

impl ClosedLoop {
    fn new(s: &Scenario) -> Result<Self, SimError> {
        let n = s.graph.n();
        let (entries, (distinct, firsts)) = match &s.topology {
            Some(t) => {
                let classes = t.classes().ok_or_else(|| SimError::Input("`topology`: too many distinct graphs".into()))?;
                (t.graphs.iter().collect::<Vec<_>>(), classes)
            }
            None => (vec![&s.graph], (vec![0], vec![0])),
        };
        let graphs: Vec<GraphData> = firsts.iter().map(|&k| GraphData::new(entries[k])).collect();
        let flows = firsts
            .iter()
            .map(|&k| {
                (s.law == Law::Theorem2 && s.estimator == Estimator::Adaptive).then(|| {
                    let channels = s.target.x.len() + s.target.y.len();
                    LinearFlow::new(&entries[k].laplacian(), s.gains.rho1.unwrap_or(0.0), s.gains.rho2.unwrap_or(0.0), s.dt, channels)
                })
            })
            .collect();
        let delay = match &s.delay {
            None | Some(super::DelayProfile::Constant { .. }) => None,
            Some(profile) => Some(profile.realize(s.channel_seeds().0, s.duration)?),
        };
        let tau_steps = snapped_steps(s.tau, s.dt);
        let width = 4 * n + 4;
        Ok(Self {
            n,
            nbx: s.target.x.len(),
            nby: s.target.y.len(),
            law: s.law,
            estimator: s.estimator,
            kp: s.gains.kp,
            kv: s.gains.kv,
            ki: s.gains.ki.unwrap_or(0.0),
            k1: s.gains.k1.unwrap_or(0.0),
            k2: s.gains.k2.unwrap_or(0.0),
            r: s.gains.r.unwrap_or(0.0),
            p12: s.p_prime.p12,
            p22: s.p_prime.p22,
            tau: s.tau,
            tau_steps,
            delay,
            dt: s.dt,
            neighbours: graphs[0].neighbours.clone(),
            b: graphs[0].b.clone(),
            graphs,
            distinct,
            firsts,
            active: 0,
            basis_x: s.target.x.clone(),
            basis_y: s.target.y.clone(),
            nominal: s.nominal.model(),
            cancellation: s.cancellation,
            plant: s.plant.model(),
            heading: (s.heading.kp, s.heading.kd, s.heading.psi),
            heading_ki: s.heading.ki,
            thrust_limit: s.thrust_limit.map(|l| [l.surge, l.sway, l.yaw]),
            current: s.current,
            rotary_current: s.rotary_current,
            history: DelayLine::new(width, snapped_steps(s.max_delay(), s.dt)),
            m_now: vec![0.0; width],
            m_del: vec![0.0; width],
            phix: vec![0.0; s.target.x.len()],
            phiy: vec![0.0; s.target.y.len()],
            sincos: vec![(0.0, 1.0); n],
            nbr_p: vec![0.0; 2 * n],
            nbr_v: vec![0.0; 2 * n],
            tgt_p: vec![0.0; 2 * n],
            tgt_v: vec![0.0; 2 * n],
            u_cmd: vec![0.0; 2 * n],
            thrust: vec![0.0; 3 * n],
            a0: [0.0; 2],
            phi_time: f64::NAN,
            wx: s.target.x.weights(),
            wy: s.target.y.weights(),
            flows,
        })
    }

    /// Puts topology entry `entry`'s graph in force.
    fn activate(&mut self, entry: usize) {
        self.active = entry;
        let g = &self.graphs[self.distinct[entry]];
        self.neighbours.clone_from(&g.neighbours);
        self.b.clone_from(&g.b);
    }

    /// The delay at time t [s] (`side` for profiles with jumps).
    fn delay_at(&self, t: f64, side: Side) -> f64 {
        self.delay.as_ref().map_or(self.tau, |d| d.delay(t, side))
    }

    fn state_len(&self) -> usize {
        self.w_offset(0, 0) + self.n * (self.nbx + self.nby)
    }

    /// Integrator states (`2n` with integral action, vehicle-major `z_{i,x}, z_{i,y}`, between
    /// the target and the estimates; none without).
    fn integrators(&self) -> usize {
        if self.ki > 0.0 {
            2 * self.n
        } else {
            0
        }
    }

    /// Heading integrator states (`n` with heading integral action, one `∫ψ̃` per vehicle, after
    /// the consensus integrators; none without).
    fn heading_integrators(&self) -> usize {
        if self.heading_ki > 0.0 {
            self.n
        } else {
            0
        }
    }

    /// Offset of vehicle i's heading integrator `∫ψ̃`.
    fn zpsi_offset(&self, i: usize) -> usize {
        6 * self.n + 4 + self.integrators() + i
    }

    /// Offset of vehicle i's integrator of the consensus signal on axis `ax`.
    fn z_offset(&self, i: usize, ax: usize) -> usize {
        6 * self.n + 4 + 2 * i + ax
    }

    fn target_offset(&self) -> usize {
        6 * self.n
    }

    /// Offset of vehicle i's ŵ for axis `ax` (0 = x, 1 = y).
    fn w_offset(&self, i: usize, ax: usize) -> usize {
        6 * self.n + 4 + self.integrators() + self.heading_integrators() + i * (self.nbx + self.nby) + if ax == 0 { 0 } else { self.nbx }
    }

    fn initial_state(&self, s: &Scenario) -> Vec<f64> {
        let mut y = vec![0.0; self.state_len()];
        for (i, v) in s.initial.iter().enumerate() {
            let (sn, cs) = v.eta[2].sin_cos();
            // The given body velocities are over ground; the state holds them relative to water.
            let current = self.current_at(0.0);
            let cur_body = [cs * current[0] + sn * current[1], -sn * current[0] + cs * current[1]];
            y[6 * i..6 * i + 6].copy_from_slice(&[v.eta[0], v.eta[1], v.eta[2], v.surge - cur_body[0], v.sway - cur_body[1], v.yaw_rate]);
        }
        let to = self.target_offset();
        y[to..to + 4].copy_from_slice(&[s.target.position[0], s.target.position[1], s.target.velocity[0], s.target.velocity[1]]);
        if self.estimator == Estimator::Known {
            // Not integrated (their derivative is 0) but recorded: ŵ ≡ w.
            for i in 0..self.n {
                let ox = self.w_offset(i, 0);
                y[ox..ox + self.nbx].copy_from_slice(&self.basis_x.weights());
                let oy = self.w_offset(i, 1);
                y[oy..oy + self.nby].copy_from_slice(&self.basis_y.weights());
            }
        }
        y
    }

    /// The current at time `t` (earth frame).
    fn current_at(&self, t: f64) -> [f64; 2] {
        current_at(self.current, self.rotary_current.as_ref(), t)
    }

    /// Fills `m_now` (earth-frame positions and ground velocities, then the target) from y at
    /// time t.
    fn measure(&mut self, t: f64, y: &[f64]) {
        let n = self.n;
        let current = self.current_at(t);
        for i in 0..n {
            let b = 6 * i;
            let (sn, cs) = y[b + 2].sin_cos();
            let (u, v) = (y[b + 3], y[b + 4]);
            self.sincos[i] = (sn, cs);
            self.m_now[4 * i] = y[b];
            self.m_now[4 * i + 1] = y[b + 1];
            self.m_now[4 * i + 2] = cs * u - sn * v + current[0];
            self.m_now[4 * i + 3] = sn * u + cs * v + current[1];
        }
        let to = self.target_offset();
        self.m_now[4 * n..4 * n + 4].copy_from_slice(&y[to..to + 4]);
    }

    /// dy = f(t, y); `s` is t/dt (the position in grid steps, for the delay line); `side` says
    /// whether events at t (a packet's arrival, a delay switch) have happened: from a grid point
    /// `After`, inside a step and at its end `Before`.
    fn deriv(&mut self, t: f64, s: f64, side: Side, y: &[f64], dy: &mut [f64]) {
        let n = self.n;
        self.measure(t, y);
        if let Some(delay) = &self.delay {
            let steps = snapped_steps(delay.delay(t, side), self.dt);
            self.history.lookup(s - steps, self.dt, &mut self.m_del);
        } else if self.tau > 0.0 {
            self.history.lookup(s - self.tau_steps, self.dt, &mut self.m_del);
        } else {
            self.m_del.copy_from_slice(&self.m_now);
        }
        if t != self.phi_time {
            // Stages that share t (the two half steps; a full step and the next step's first
            // stage) evaluate the basis once.
            self.basis_x.eval(t, &mut self.phix);
            self.basis_y.eval(t, &mut self.phiy);
            let dot = |phi: &[f64], w: &[f64]| phi.iter().zip(w).map(|(p, w)| p * w).sum::<f64>();
            self.a0 = [dot(&self.phix, &self.wx), dot(&self.phiy, &self.wy)];
            self.phi_time = t;
        }
        let to = self.target_offset();
        dy[to] = y[to + 2];
        dy[to + 1] = y[to + 3];
        dy[to + 2] = self.a0[0];
        dy[to + 3] = self.a0[1];

        let (m, md) = (&self.m_now, &self.m_del);
        for i in 0..n {
            for ax in 0..2 {
                let (pi, vi) = (m[4 * i + ax], m[4 * i + 2 + ax]);
                let (mut np, mut nv) = (0.0, 0.0);
                for &(j, a) in &self.neighbours[i] {
                    np += a * (pi - m[4 * j + ax]);
                    nv += a * (vi - m[4 * j + 2 + ax]);
                }
                let bi = self.b[i];
                self.nbr_p[2 * i + ax] = np;
                self.nbr_v[2 * i + ax] = nv;
                self.tgt_p[2 * i + ax] = bi * (md[4 * i + ax] - md[4 * n + ax]);
                self.tgt_v[2 * i + ax] = bi * (md[4 * i + 2 + ax] - md[4 * n + 2 + ax]);
            }
        }

        for i in 0..n {
            for ax in 0..2 {
                let k = 2 * i + ax;
                let ff = match self.estimator {
                    Estimator::Off => 0.0,
                    Estimator::Known => self.a0[ax],
                    Estimator::Adaptive => {
                        let phi = if ax == 0 { &self.phix } else { &self.phiy };
                        let o = self.w_offset(i, ax);
                        phi.iter().zip(&y[o..o + phi.len()]).map(|(p, w)| p * w).sum()
                    }
                };
                let consensus = self.kp * (self.nbr_p[k] + self.tgt_p[k]) + self.kv * (self.nbr_v[k] + self.tgt_v[k]);
                self.u_cmd[k] = ff - consensus;
                if self.ki > 0.0 {
                    // The integral action: ż = s, u −= K_i z (docs/robustness.md#integral-action).
                    let z = self.z_offset(i, ax);
                    self.u_cmd[k] -= self.ki * y[z];
                    dy[z] = consensus;
                }
            }
        }

        let w_start = self.w_offset(0, 0);
        if self.estimator == Estimator::Adaptive {
            self.update_law(dy);
        } else {
            dy[w_start..].fill(0.0);
        }

        let (hk, hd, psi_d) = self.heading;
        let current = self.current_at(t);
        for i in 0..n {
            let b = 6 * i;
            let (sn, cs) = self.sincos[i];
            let nu_r = [y[b + 3], y[b + 4], y[b + 5]];
            let cur_body = [cs * current[0] + sn * current[1], -sn * current[0] + cs * current[1]];
            let nu_measured = [nu_r[0] + cur_body[0], nu_r[1] + cur_body[1], nu_r[2]];
            let heading_error = wrap_angle(y[b + 2] - psi_d);
            let mut a_r = -hk * heading_error - hd * nu_r[2];
            if self.heading_ki > 0.0 {
                // The PID heading law (Fossen 2011, §12): d(∫ψ̃)/dt = ψ̃, a_r −= k_i ∫ψ̃.
                let zpsi = self.zpsi_offset(i);
                a_r -= self.heading_ki * y[zpsi];
                dy[zpsi] = heading_error;
            }
            let a = [self.u_cmd[2 * i], self.u_cmd[2 * i + 1]];
            let mut tau = self.nominal.partially_linearizing_thrust((sn, cs), nu_measured, a, a_r, self.cancellation);
            if let Some(limit) = self.thrust_limit {
                let mut clamped = false;
                let yaw_clamped = tau[2].abs() > limit[2];
                for k in 0..3 {
                    clamped |= tau[k].abs() > limit[k];
                    tau[k] = tau[k].clamp(-limit[k], limit[k]);
                }
                if clamped && self.ki > 0.0 {
                    // Anti-windup by conditional integration (Åström & Hägglund, *Advanced PID
                    // Control*, ISA 2006, §3.5): a saturated vehicle's integrators hold.
                    let z = self.z_offset(i, 0);
                    dy[z..z + 2].fill(0.0);
                }
                if yaw_clamped && self.heading_ki > 0.0 {
                    // The same conditional integration for the heading (Åström & Hägglund 2006,
                    // §3.5): a vehicle whose yaw thrust is clamped holds its heading integrator.
                    dy[self.zpsi_offset(i)] = 0.0;
                }
            }
            self.thrust[3 * i..3 * i + 3].copy_from_slice(&tau);
            let dnu = self.plant.acceleration(nu_r, tau);
            dy[b] = cs * nu_r[0] - sn * nu_r[1] + current[0];
            dy[b + 1] = sn * nu_r[0] + cs * nu_r[1] + current[1];
            dy[b + 2] = nu_r[2];
            dy[b + 3..b + 6].copy_from_slice(&dnu);
        }
    }

    fn update_law(&self, dy: &mut [f64]) {
        let n = self.n;
        let (m, md) = (&self.m_now, &self.m_del);
        for i in 0..n {
            for ax in 0..2 {
                let k = 2 * i + ax;
                let phi = if ax == 0 { &self.phix } else { &self.phiy };
                let o = self.w_offset(i, ax);
                match self.law {
                    Law::Theorem1 => {
                        // τ = 0, so the target terms are current: ξ_i = nbr_p + b_i (p_i − p0).
                        let xi = |j: usize| self.nbr_p[2 * j + ax] + self.tgt_p[2 * j + ax];
                        let zeta = |j: usize| self.nbr_v[2 * j + ax] + self.tgt_v[2 * j + ax];
                        let (mut h_xi, mut h_zeta) = (self.b[i] * xi(i), self.b[i] * zeta(i));
                        for &(j, a) in &self.neighbours[i] {
                            h_xi += a * (xi(i) - xi(j));
                            h_zeta += a * (zeta(i) - zeta(j));
                        }
                        let g = -(self.k1 * h_zeta + self.k2 * h_xi);
                        for (q, p) in phi.iter().enumerate() {
                            dy[o + q] = p * g;
                        }
                    }
                    Law::Theorem2 => {
                        let bi = self.b[i];
                        let own_vs_delayed_target_p = bi * (m[4 * i + ax] - md[4 * n + ax]);
                        let own_vs_delayed_target_v = bi * (m[4 * i + 2 + ax] - md[4 * n + 2 + ax]);
                        let g = self.tau * self.r * (self.kp * (self.tgt_p[k] + self.nbr_p[k]) + self.kv * (self.tgt_v[k] + self.nbr_v[k]))
                            - self.p12 * (self.nbr_p[k] + own_vs_delayed_target_p)
                            - self.p22 * (self.nbr_v[k] + own_vs_delayed_target_v);
                        // −ρ1 ŵ − ρ2 (L ⊗ I) ŵ is integrated exactly by `self.flow`.
                        for (q, p) in phi.iter().enumerate() {
                            dy[o + q] = p * g;
                        }
                    }
                }
            }
        }
    }

    /// The Jacobian of `deriv` in y at time t (central differences), with the delay line read at
    /// its initial value: the part RK4 integrates (the estimator's stiff part is not in `deriv`).
    fn explicit_jacobian(&mut self, t: f64, y: &[f64]) -> faer::Mat<f64> {
        let len = y.len();
        let mut jacobian = faer::Mat::<f64>::zeros(len, len);
        let (mut plus, mut minus) = (vec![0.0; len], vec![0.0; len]);
        let mut point = y.to_vec();
        for j in 0..len {
            let h = 1e-6 * y[j].abs().max(1.0);
            point[j] = y[j] + h;
            self.deriv(t, 0.0, Side::After, &point, &mut plus);
            point[j] = y[j] - h;
            self.deriv(t, 0.0, Side::After, &point, &mut minus);
            point[j] = y[j];
            for i in 0..len {
                jacobian[(i, j)] = (plus[i] - minus[i]) / (2.0 * h);
            }
        }
        jacobian
    }

    /// `dt` against RK4's region at the initial state, at five times spread over the run so the
    /// basis φ(t) takes different values (`step_check.rs`), on every distinct graph of a topology.
    fn step_check(&mut self, y: &[f64], duration: f64) -> Result<StepCheck, SimError> {
        if y.len() > MAX_CHECKED_STATES {
            return Ok(StepCheck::skipped(y.len()));
        }
        let mut eigenvalues = Vec::new();
        let firsts = self.firsts.clone();
        for &entry in &firsts {
            self.activate(entry);
            for fraction in [0.0, 0.13, 0.37, 0.61, 0.89] {
                let jacobian = self.explicit_jacobian(fraction * duration, y);
                let modes = crate::delay::linalg::real_eigenvalues(jacobian.as_ref())
                    .map_err(|e| SimError::Input(format!("the step-size check could not compute the Jacobian's eigenvalues: {e}")))?;
                eigenvalues.extend(modes);
            }
        }
        self.activate(0);
        self.phi_time = f64::NAN;
        let graphs = if firsts.len() > 1 { format!(", on each of the {} distinct graphs", firsts.len()) } else { String::new() };
        let note = format!(
            "Jacobian of the explicitly integrated part by finite differences at the initial state, t = 0, 0.13, 0.37, 0.61, 0.89 T{graphs}"
        );
        Ok(step_check::assess(&eigenvalues, self.dt, &note))
    }

    /// ṁ at a grid point from y and dy = f(t, y) (after `deriv`, which left m_now for y).
    fn measurement_rate(&self, y: &[f64], dy: &[f64], out: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let b = 6 * i;
            let (sn, cs) = self.sincos[i];
            let (u, v, r) = (y[b + 3], y[b + 4], y[b + 5]);
            // d/dt R₂(ψ)[u, v] = R₂(ψ)([u̇, v̇] + r [−v, u]).
            let bu = dy[b + 3] - r * v;
            let bv = dy[b + 4] + r * u;
            out[4 * i] = self.m_now[4 * i + 2];
            out[4 * i + 1] = self.m_now[4 * i + 3];
            out[4 * i + 2] = cs * bu - sn * bv;
            out[4 * i + 3] = sn * bu + cs * bv;
        }
        let to = self.target_offset();
        out[4 * n..4 * n + 4].copy_from_slice(&dy[to..to + 4]);
    }

    fn push_sample(&self, t: f64, y: &[f64], channel: bool, data: &mut Vec<f64>) {
        let n = self.n;
        let to = self.target_offset();
        data.push(t);
        data.extend_from_slice(&y[to..to + 4]);
        for i in 0..n {
            data.extend_from_slice(&y[6 * i..6 * i + 6]);
            let (vx, vy) = (self.m_now[4 * i + 2], self.m_now[4 * i + 3]);
            data.extend_from_slice(&[vx, vy, y[6 * i] - y[to], y[6 * i + 1] - y[to + 1], vx - y[to + 2], vy - y[to + 3]]);
            data.extend_from_slice(&self.thrust[3 * i..3 * i + 3]);
            let o = self.w_offset(i, 0);
            data.extend_from_slice(&y[o..o + self.nbx + self.nby]);
            if self.ki > 0.0 {
                let z = self.z_offset(i, 0);
                data.extend_from_slice(&y[z..z + 2]);
            }
            if self.heading_ki > 0.0 {
                data.push(y[self.zpsi_offset(i)]);
            }
        }
        if channel {
            data.extend_from_slice(&[self.delay_at(t, Side::After), self.active as f64]);
        }
    }

    fn record_metrics(&self, t: f64, metrics: &mut Metrics) {
        let n = self.n;
        let m = &self.m_now;
        for i in 0..n {
            let norm = |a: f64, b: f64| (a * a + b * b).sqrt();
            let ep = norm(m[4 * i] - m[4 * n], m[4 * i + 1] - m[4 * n + 1]);
            let ev = norm(m[4 * i + 2] - m[4 * n + 2], m[4 * i + 3] - m[4 * n + 3]);
            metrics.record(t, i, ep, ev, [self.thrust[3 * i], self.thrust[3 * i + 1], self.thrust[3 * i + 2]]);
        }
    }
}

/// The loop for a scenario and its initial state, with the delay line holding the t = 0 reading
/// for t ≤ 0 (the first RK4 stage already reads it).
fn start(scenario: &Scenario) -> Result<(ClosedLoop, Vec<f64>), SimError> {
    let mut sys = ClosedLoop::new(scenario)?;
    let y = sys.initial_state(scenario);
    sys.measure(0.0, &y);
    sys.history.set_initial(&sys.m_now);
    Ok((sys, y))
}

/// The scenario's `dt` against RK4's stability region for its explicitly integrated part
/// (`step_check.rs`); [`simulate_with_progress`] refuses a run that fails it.
pub fn check_step(scenario: &Scenario) -> Result<StepCheck, SimError> {
    let (mut sys, y) = start(scenario)?;
    sys.step_check(&y, scenario.duration)
}

/// Runs a scenario. `progress` is called with the fraction done, about 100 times per run.
pub fn simulate_with_progress(scenario: &Scenario, progress: &mut dyn FnMut(f64)) -> Result<Run, SimError> {
    scenario.validate()?;
    let (mut sys, y) = start(scenario)?;
    // On the loop that will run (the check only writes scratch space that `deriv` rewrites).
    let step_check = sys.step_check(&y, scenario.duration)?;
    if !step_check.passes() {
        return Err(SimError::Input(step_check.refusal(scenario.dt)));
    }
    let switches =
        scenario.topology.as_ref().map(|t| t.realize(scenario.channel_seeds().1, scenario.dt, scenario.duration)).unwrap_or_default();
    let columns = column_names(sys.n, sys.nbx, sys.nby, sys.ki > 0.0, sys.heading_ki > 0.0, scenario.records_channel());
    let mut recorded = run_steps(&mut sys, y, scenario, &switches, columns.len(), progress);
    let data = std::mem::take(&mut recorded.data);
    let summary = summarize(scenario, &sys, recorded, &switches, step_check);
    Ok(Run { summary, trajectory: Trajectory { columns, data } })
}

/// What the stepping loop records at the grid points.
struct Recorded {
    /// The trajectory's rows, row-major.
    data: Vec<f64>,
    metrics: Metrics,
    delays: DelayRecorder,
    /// Steps taken: all of the run's, or up to the one whose result blew up.
    completed: usize,
}

impl Recorded {
    /// Records grid point t (after `deriv` there, whose measurements and thrusts it reads), with
    /// a trajectory row when `sample`.
    fn grid_point(&mut self, sys: &ClosedLoop, t: f64, y: &[f64], sample: bool, channel: bool) {
        if let Some(delay) = &sys.delay {
            self.delays.record(t, delay.delay(t, Side::After), delay.piece(t, Side::After));
        }
        sys.record_metrics(t, &mut self.metrics);
        if sample {
            sys.push_sample(t, y, channel, &mut self.data);
        }
    }
}

/// Steps the loop from `y` to the end of the run (or a blow-up), switching graphs at `switches`
/// and recording every grid point; `width` is the trajectory's column count.
fn run_steps(
    sys: &mut ClosedLoop,
    mut y: Vec<f64>,
    scenario: &Scenario,
    switches: &[(usize, usize)],
    width: usize,
    progress: &mut dyn FnMut(f64),
) -> Recorded {
    let (steps, dt, sample_every) = (scenario.steps(), scenario.dt, scenario.sample_every());
    let channel = scenario.records_channel();
    let data = Vec::with_capacity((steps / sample_every + 2) * width);
    let mut recorded = Recorded { data, metrics: Metrics::new(sys.n, scenario.duration), delays: DelayRecorder::new(), completed: steps };
    let len = sys.state_len();
    let (mut k1, mut rk4) = (vec![0.0; len], Rk4::new(len));
    let mut rate = vec![0.0; 4 * sys.n + 4];
    let w_start = sys.w_offset(0, 0);
    let flows = std::mem::take(&mut sys.flows);
    let progress_every = (steps / 100).max(1);
    let mut next_switch = 1;
    for step in 0..=steps {
        let s = step as f64;
        let t = s * dt;
        while let Some(&(_, entry)) = switches.get(next_switch).filter(|&&(at, _)| at <= step) {
            sys.activate(entry);
            next_switch += 1;
        }
        sys.deriv(t, s, Side::After, &y, &mut k1);
        sys.measurement_rate(&y, &k1, &mut rate);
        sys.history.push(step, &sys.m_now, &rate);
        recorded.grid_point(sys, t, &y, step % sample_every == 0 || step == steps, channel);
        if step == steps {
            break;
        }
        // The estimator block by ETDRK4 (stiff.rs) when the adaptive law runs. Stage times as
        // (s + c) dt, so the full-step stage and the next step's first stage share the same t bit
        // for bit (the basis is then evaluated once for both).
        let stiff = flows[sys.distinct[sys.active]].as_ref().map(|flow| (w_start, flow));
        rk4.step(&mut y, &k1, dt, stiff, |c, stage, out| sys.deriv((s + c) * dt, s + c, Side::Before, stage, out));
        if !y.iter().all(|v| v.is_finite() && v.abs() < BLOW_UP) {
            recorded.metrics.nonfinite_at = Some((step + 1) as f64 * dt);
            recorded.completed = step + 1;
            break;
        }
        if step % progress_every == 0 {
            progress(step as f64 / steps as f64);
        }
    }
    progress(1.0);
    recorded
}

/// The run's summary (`summary.json`) from what the loop recorded.
fn summarize(scenario: &Scenario, sys: &ClosedLoop, recorded: Recorded, switches: &[(usize, usize)], step_check: StepCheck) -> Summary {
    let Recorded { metrics, delays, completed, .. } = recorded;
    let (verdict, reason, ubp, ubv) = metrics.verdict(&scenario.thresholds);
    let end_time = if metrics.nonfinite_at.is_some() { completed as f64 * scenario.dt } else { metrics.end_time };
    let delay = scenario.delay.as_ref().map(|profile| DelayReport {
        profile: profile.clone(),
        seed: scenario.seed,
        realized: match &sys.delay {
            Some(realization) => delays.finish(realization, end_time),
            None => super::RealizedDelay::constant(scenario.tau),
        },
    });
    Summary {
        verdict,
        reason,
        law: scenario.law,
        estimator: scenario.estimator,
        tau: scenario.tau,
        duration: scenario.duration,
        dt: scenario.dt,
        steps: completed,
        end_time,
        ultimate_position_bound: ubp,
        ultimate_velocity_bound: ubv,
        thresholds: scenario.thresholds,
        p_prime: [scenario.p_prime.p12, scenario.p_prime.p22],
        p_prime_source: p_prime_source(scenario),
        mismatch: scenario.mismatch.clone(),
        current: scenario.current,
        rotary_current: scenario.rotary_current,
        thrust_limit: scenario.thrust_limit,
        target_initial: [
            scenario.target.position[0],
            scenario.target.position[1],
            scenario.target.velocity[0],
            scenario.target.velocity[1],
        ],
        step_check,
        vehicles: metrics.per_vehicle,
        delay,
        topology: topology_report(scenario, switches, completed),
    }
}

/// Where the run's P' came from, as the summary states it.
fn p_prime_source(scenario: &Scenario) -> &'static str {
    if scenario.law != Law::Theorem2 || scenario.estimator != Estimator::Adaptive {
        "not used (only the adaptive update law (37) of theorem2 uses P')"
    } else if scenario.p_prime_given {
        "scenario"
    } else {
        "default: P'A + A^T P' = -I with A = [[0, 1], [-Kp, -Kv]]"
    }
}

/// The switches that happened in the `completed` steps, as the summary reports them.
fn topology_report(scenario: &Scenario, switches: &[(usize, usize)], completed: usize) -> Option<TopologyReport> {
    let realized: Vec<(usize, usize)> = switches.iter().copied().filter(|&(at, _)| at <= completed).collect();
    scenario.topology.as_ref().map(|t| TopologyReport {
        graphs: t.graphs.len(),
        seed: scenario.seed,
        switch_times: realized.iter().skip(1).map(|&(at, _)| at as f64 * scenario.dt).collect(),
        sequence: realized.iter().map(|&(_, entry)| entry).collect(),
    })
}
