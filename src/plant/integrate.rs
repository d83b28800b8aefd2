//! The simulated finger: integrator, zero-order hold, actuation, measurement.
//!
//! Each sample of length `ts` holds the input u (zero-order hold). The input is clamped to
//! the actuator range, delayed by the optional dead time d (`actuation.delay`: each sub-step
//! applies the input commanded at its midpoint minus d, the input the finger rested at
//! before the first command), passed through the optional first-order pressure lag
//! p' = (u − p)/τ (integrated exactly: the torque uses the exact mean of p over each sub-step),
//! and applied as the torque g_u·p at every joint. Inside the sample, n = ⌈ts/h_max⌉ equal
//! sub-steps of one of two schemes, both with friction as a velocity-level constraint on
//! v_{n+1} (see [`super::friction`]), the joint-velocity clamp, and the other forces
//! (gravity, Coriolis, link damping, tip force, actuation) explicit at the step start:
//!
//! * [`OdeMethod::SymplecticEuler`] — PyBullet's scheme: springs explicit,
//!   M(v⁺ − v) = h(f − K(q − q0)) + λ, q⁺ = q + h v⁺. Stable only for h < 2/ω_max
//!   (≈ 0.49 ms for the SoMo finger, ω_max ≈ 2π·654 Hz); used as the fine reference setting.
//! * [`OdeMethod::Trapezoidal`] — springs by the trapezoidal rule (linearly implicit):
//!   (M + hC + h²K/4) v⁺ = M v + h(f − K(q − q0)) − (h²/4)K v + λ, q⁺ = q + h(v + v⁺)/2.
//!   Unconditionally stable for the spring–mass part, no numerical dissipation (it conserves
//!   the quadratic energy of the linearised chain exactly), second order.
//!
//! The default ([`SimSettings::default`]) runs the first [`SimSettings::start_duration`]
//! seconds after a fresh start with the fine scheme (the start from the straight finger
//! excites the high modes violently) and the rest with the trapezoidal scheme at a coarse step.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use super::chain::{Chain, Workspace};
use super::finger::{FingerDef, FingerError};
use super::friction::{FrictionSolver, Slip};
use super::{Plant, PlantError};

/// Joint angle (rad) beyond which the simulation is reported as diverged: a full turn.
pub const DIVERGED_ANGLE: f64 = 2.0 * std::f64::consts::PI;

/// Consecutive sub-steps with a joint velocity at the clamp after which the simulation is
/// reported as diverged.
pub const DIVERGED_CLAMP_STEPS: usize = 50;

/// Time-stepping scheme of the finger's ODE (the PID's discretisation is
/// `control::Integrator`, a different thing). Serialized in snake case (`"trapezoidal"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OdeMethod {
    /// Semi-implicit (symplectic) Euler with explicit springs, as PyBullet steps.
    SymplecticEuler,
    /// Trapezoidal rule on the springs (linearly implicit), the other terms at the predicted
    /// midpoint: one pass of [`OdeMethod::ImplicitMidpoint`]. Stable at large steps.
    Trapezoidal,
    /// The implicit midpoint rule, iterated to convergence (≤ 50 passes per step): symmetric
    /// and second order, with no energy drift; the accurate reference for conservation tests.
    ImplicitMidpoint,
}

/// Integration settings of the finger simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimSettings {
    /// Scheme after the start phase.
    pub integrator: OdeMethod,
    /// Largest sub-step after the start phase, s.
    pub max_step: f64,
    /// Simulated time after a fresh start that uses the start scheme and step, s.
    pub start_duration: f64,
    /// Scheme of the start phase.
    pub start_integrator: OdeMethod,
    /// Largest sub-step of the start phase, s.
    pub start_step: f64,
    /// Accuracy rule for the implicit schemes: the sub-step is also limited to
    /// `mode_phase / ω₁` (ω₁ the finger's first modal frequency in rad/s at u = 0), which
    /// bounds the trapezoidal period error of the first mode, (ω₁h)²/12. `None`: no limit.
    /// Symplectic Euler is always limited to h ≤ 1/ω_max (its stability bound is 2/ω_max).
    #[serde(default)]
    pub mode_phase: Option<f64>,
}

impl Default for SimSettings {
    /// The fast default: 0.3 s at 0.1 ms (symplectic Euler) after a fresh start, then the
    /// trapezoidal rule at 1.25 ms, or finer for stiff fingers (ω₁h ≤ 0.05).
    fn default() -> Self {
        Self {
            integrator: OdeMethod::Trapezoidal,
            max_step: 1.25e-3,
            start_duration: 0.3,
            start_integrator: OdeMethod::SymplecticEuler,
            start_step: 1e-4,
            mode_phase: Some(0.05),
        }
    }
}

impl SimSettings {
    /// The fine reference setting: PyBullet's own scheme and step (symplectic Euler, 0.1 ms).
    pub fn fine() -> Self {
        Self {
            integrator: OdeMethod::SymplecticEuler,
            max_step: 1e-4,
            start_duration: 0.0,
            start_integrator: OdeMethod::SymplecticEuler,
            start_step: 1e-4,
            mode_phase: None,
        }
    }

    /// One scheme at one step throughout (no start phase).
    pub fn uniform(integrator: OdeMethod, step: f64) -> Self {
        Self {
            integrator,
            max_step: step,
            start_duration: 0.0,
            start_integrator: integrator,
            start_step: step,
            mode_phase: None,
        }
    }

    /// Check the settings; errors name the field.
    pub fn validate(&self) -> Result<(), FingerError> {
        let field = |f: &str, v: f64| FingerError::Field {
            file: "simulation settings".into(),
            field: f.into(),
            msg: format!("expected a positive number of seconds, found {v}"),
        };
        for (f, v) in [("max_step", self.max_step), ("start_step", self.start_step)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(field(f, v));
            }
        }
        if let Some(m) = self.mode_phase
            && !(m.is_finite() && m > 0.0)
        {
            return Err(FingerError::Field {
                file: "simulation settings".into(),
                field: "mode_phase".into(),
                msg: format!("expected a positive number of radians, found {m}"),
            });
        }
        if !(self.start_duration.is_finite() && self.start_duration >= 0.0) {
            return Err(FingerError::Field {
                file: "simulation settings".into(),
                field: "start_duration".into(),
                msg: format!(
                    "expected a number of seconds ≥ 0, found {}",
                    self.start_duration
                ),
            });
        }
        Ok(())
    }
}

/// The simulated soft finger, a [`Plant`].
#[derive(Debug, Clone)]
pub struct Finger {
    chain: Chain,
    settings: SimSettings,
    /// Effective largest sub-steps (main phase, start phase) after the mode rules.
    steps_max: (f64, f64),
    ws: Workspace,
    solver: FrictionSolver,
    q: Vec<f64>,
    v: Vec<f64>,
    slip: Vec<Slip>,
    p: f64,
    t: f64,
    lag: f64,
    u_range: (f64, f64),
    /// Input dead time d in s.
    delay: f64,
    /// Commanded inputs (start time, u) no older than the dead time needs, oldest first.
    commands: std::collections::VecDeque<(f64, f64)>,
    /// The input before the first command (the rest input).
    u_before: f64,
    noise: Option<(ChaCha8Rng, Normal<f64>)>,
    a: Vec<f64>,
    r: Vec<f64>,
    beta: Vec<f64>,
    vnew: Vec<f64>,
    qmid: Vec<f64>,
    vmid: Vec<f64>,
    vguess: Vec<f64>,
    steps: u64,
    fallbacks: u64,
    iterations: u64,
    clamp_run: usize,
}

impl Finger {
    /// A finger at rest, straight (q = 0, as PyBullet loads it), with no input applied yet.
    pub fn new(def: &FingerDef, settings: &SimSettings) -> Result<Self, FingerError> {
        settings.validate()?;
        let chain = Chain::new(def)?;
        let n = chain.n;
        let steps_max = effective_steps(&chain, settings);
        let noise = if def.measurement.noise_std > 0.0 {
            let normal = Normal::new(0.0, def.measurement.noise_std)
                .map_err(|e| FingerError::Numerics(e.to_string()))?;
            Some((
                ChaCha8Rng::seed_from_u64(def.measurement.noise_seed),
                normal,
            ))
        } else {
            None
        };
        Ok(Self {
            ws: Workspace::new(n),
            solver: FrictionSolver::new(n),
            q: vec![0.0; n],
            v: vec![0.0; n],
            slip: vec![Slip::Stuck; n],
            p: 0.0,
            t: 0.0,
            lag: def.actuation.lag,
            delay: def.actuation.delay,
            commands: std::collections::VecDeque::new(),
            u_before: 0.0,
            u_range: (
                def.actuation.u_min.unwrap_or(f64::NEG_INFINITY),
                def.actuation.u_max.unwrap_or(f64::INFINITY),
            ),
            noise,
            a: vec![0.0; n * n],
            r: vec![0.0; n],
            beta: vec![0.0; n],
            vnew: vec![0.0; n],
            qmid: vec![0.0; n],
            vmid: vec![0.0; n],
            vguess: vec![0.0; n],
            steps: 0,
            fallbacks: 0,
            iterations: 0,
            clamp_run: 0,
            settings: settings.clone(),
            steps_max,
            chain,
        })
    }

    /// A finger at rest in its frictionless static equilibrium under the constant input `u`
    /// (the lagged pressure already at u), the start phase skipped.
    pub fn at_rest(def: &FingerDef, settings: &SimSettings, u: f64) -> Result<Self, FingerError> {
        let mut f = Self::new(def, settings)?;
        let u = u.clamp(f.u_range.0, f.u_range.1);
        f.q = f.chain.equilibrium(u)?;
        f.p = u;
        f.u_before = u;
        f.t = 0.0;
        f.settings.start_duration = 0.0;
        Ok(f)
    }

    /// Set the external force on the tip (simulation units, as `environment.tip_force`)
    /// from now on: a contact that starts or ends during a run.
    pub fn set_tip_force(&mut self, force: [f64; 2]) {
        self.chain.tip_force = force;
    }

    /// Largest sub-steps in s actually used (after the start phase, during it), after the
    /// accuracy and stability rules of [`SimSettings`].
    pub fn sub_steps(&self) -> (f64, f64) {
        self.steps_max
    }

    /// The precomputed chain.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// Joint angles in rad.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Joint velocities in rad/s.
    pub fn qd(&self) -> &[f64] {
        &self.v
    }

    /// Set the joint state (angles and velocities).
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) {
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(qd);
    }

    /// The lagged actuation input p currently acting.
    pub fn pressure(&self) -> f64 {
        self.p
    }

    /// Noise-free ΔR in cm.
    pub fn delta_r(&self) -> f64 {
        self.chain.delta_r(&self.q)
    }

    /// Tip position `[forward, up]` in cm from the centre of the base face.
    pub fn tip_position(&self) -> [f64; 2] {
        self.chain.tip_position(&self.q)
    }

    /// Total mechanical energy (sim units) with the current actuation torque taken as a
    /// constant potential force (meaningful without friction and damping).
    pub fn energy(&mut self) -> f64 {
        let tau = self.chain.gain * self.p;
        self.chain.energy(&self.q, &self.v, tau, &mut self.ws)
    }

    /// Sub-steps taken so far, friction active-set iterations over them, and how many steps
    /// needed the friction fallback solver.
    pub fn counters(&self) -> (u64, u64, u64) {
        (self.steps, self.iterations, self.fallbacks)
    }

    /// Small-angle modal frequencies (Hz) about the static equilibrium at input `u`.
    pub fn modal_frequencies_hz(&self, u: f64) -> Result<Vec<f64>, FingerError> {
        self.chain.modal_frequencies_hz(u)
    }

    /// Assemble A v⁺ = r + λ for one pass of a sub-step and solve it with friction into
    /// `vnew`. Configuration- and velocity-dependent terms are evaluated at the midpoint
    /// q + (h/4)(v + v̂), (v + v̂)/2 with v̂ = `vguess` (= v on the first pass) for the
    /// trapezoidal and midpoint schemes, at (q, v) for symplectic Euler.
    fn assemble_and_solve(&mut self, h: f64, scheme: OdeMethod, p_mean: f64) {
        let n = self.chain.n;
        let c = &self.chain;
        let ws = &mut self.ws;
        match scheme {
            OdeMethod::SymplecticEuler => {
                c.angles(&self.q, ws);
                c.mass_matrix(ws);
                c.explicit_forces(&self.v, c.gain * p_mean, ws);
            }
            OdeMethod::Trapezoidal | OdeMethod::ImplicitMidpoint => {
                for a in 0..n {
                    self.qmid[a] = self.q[a] + 0.25 * h * (self.v[a] + self.vguess[a]);
                    self.vmid[a] = 0.5 * (self.v[a] + self.vguess[a]);
                }
                c.angles(&self.qmid, ws);
                c.mass_matrix(ws);
                c.explicit_forces(&self.vmid, c.gain * p_mean, ws);
            }
        }
        let m = &ws.m;
        let quarter = if scheme == OdeMethod::SymplecticEuler {
            0.0
        } else {
            0.25 * h * h
        };
        for a in 0..n {
            let col = &m[a * n..(a + 1) * n]; // symmetric: column a = row a
            let arow = &mut self.a[a * n..(a + 1) * n];
            arow.copy_from_slice(col);
            let mv: f64 = col.iter().zip(&self.v).map(|(x, v)| x * v).sum();
            let k = c.stiffness[a];
            let spring = -k * (self.q[a] - c.neutral[a]);
            arow[a] += h * c.viscous[a] + quarter * k;
            self.r[a] = mv + h * (ws.f[a] + spring) - quarter * k * self.v[a];
            self.beta[a] = h * c.friction[a];
        }
        let rep = self
            .solver
            .solve(&self.a, &self.r, &self.beta, &mut self.slip, &mut self.vnew);
        if rep.fallback {
            self.fallbacks += 1;
        }
        self.iterations += rep.iterations as u64;
    }

    /// The input commanded at time `t` (the rest input before the first command).
    fn commanded_at(&self, t: f64) -> f64 {
        self.commands
            .iter()
            .rev()
            .find(|(t0, _)| *t0 <= t + 1e-12)
            .map_or(self.u_before, |(_, u)| *u)
    }

    /// One sub-step of length `h` with the commanded (saturated) input `u`.
    fn substep(&mut self, h: f64, scheme: OdeMethod, u: f64) {
        let n = self.chain.n;
        // Exact first-order lag over the step; the torque uses p's exact mean.
        let p_mean = if self.lag > 0.0 {
            let e = (-h / self.lag).exp();
            let mean = u + (self.p - u) * self.lag / h * (1.0 - e);
            self.p = u + (self.p - u) * e;
            mean
        } else {
            self.p = u;
            u
        };
        let n_pass = if scheme == OdeMethod::ImplicitMidpoint {
            50
        } else {
            1
        };
        self.vguess.copy_from_slice(&self.v);
        for pass in 0..n_pass {
            self.assemble_and_solve(h, scheme, p_mean);
            if scheme != OdeMethod::ImplicitMidpoint {
                break;
            }
            let scale = self.vnew.iter().map(|x| x.abs()).fold(1e-12, f64::max);
            let change = self
                .vnew
                .iter()
                .zip(&self.vguess)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            self.vguess.copy_from_slice(&self.vnew);
            if change <= 1e-14 * scale || pass + 1 == n_pass {
                break;
            }
        }
        let c = &self.chain;
        let vmax = c.velocity_limit;
        let mut clamped = false;
        for a in 0..n {
            let vn = self.vnew[a].clamp(-vmax, vmax);
            clamped |= vn != self.vnew[a];
            self.q[a] += match scheme {
                OdeMethod::SymplecticEuler => h * vn,
                OdeMethod::Trapezoidal | OdeMethod::ImplicitMidpoint => 0.5 * h * (self.v[a] + vn),
            };
            self.v[a] = vn;
        }
        self.clamp_run = if clamped { self.clamp_run + 1 } else { 0 };
        self.steps += 1;
    }
}

/// Apply the mode rules of [`SimSettings`] to its step bounds: implicit schemes h ≤
/// mode_phase/ω₁, symplectic Euler h ≤ 1/ω_max (modes at u = 0; unchanged when the modal
/// analysis fails).
fn effective_steps(chain: &Chain, s: &SimSettings) -> (f64, f64) {
    let modes = chain.modal_frequencies_hz(0.0).ok();
    let limit = |scheme: OdeMethod, h: f64| -> f64 {
        let Some(f) = modes.as_ref() else { return h };
        let two_pi = 2.0 * std::f64::consts::PI;
        match scheme {
            OdeMethod::SymplecticEuler => match f.last() {
                Some(&fmax) if fmax > 0.0 => h.min(1.0 / (two_pi * fmax)),
                _ => h,
            },
            OdeMethod::Trapezoidal | OdeMethod::ImplicitMidpoint => {
                match (s.mode_phase, f.first()) {
                    (Some(m), Some(&f1)) if f1 > 0.0 => h.min(m / (two_pi * f1)),
                    _ => h,
                }
            }
        }
    };
    (
        limit(s.integrator, s.max_step),
        limit(s.start_integrator, s.start_step),
    )
}

impl Plant for Finger {
    fn input_range(&self) -> Option<(f64, f64)> {
        let (lo, hi) = self.u_range;
        (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
    }

    fn channel_names(&self) -> Vec<String> {
        let mut names: Vec<String> = (1..=self.chain.n).map(|i| format!("q{i}")).collect();
        names.push("tip_x".into());
        names.push("tip_y".into());
        names
    }

    fn measure(&mut self, channels: &mut Vec<f64>) -> f64 {
        channels.clear();
        channels.extend_from_slice(&self.q);
        channels.extend_from_slice(&self.chain.tip_position(&self.q));
        let y = self.chain.delta_r(&self.q);
        match &mut self.noise {
            Some((rng, normal)) => y + normal.sample(rng),
            None => y,
        }
    }

    fn advance(&mut self, u: f64, ts: f64) -> Result<(), PlantError> {
        if !u.is_finite() {
            return Err(PlantError::BadInput(u));
        }
        if !(ts.is_finite() && ts > 0.0) {
            return Err(PlantError::BadInput(ts));
        }
        let u = u.clamp(self.u_range.0, self.u_range.1);
        let (scheme, hmax) = if self.t + 1e-12 < self.settings.start_duration {
            (self.settings.start_integrator, self.steps_max.1)
        } else {
            (self.settings.integrator, self.steps_max.0)
        };
        let nsub = ((ts / hmax) - 1e-9).ceil().max(1.0) as usize;
        let h = ts / nsub as f64;
        if self.delay > 0.0 {
            self.commands.push_back((self.t, u));
            for i in 0..nsub {
                let at = self.t + (i as f64 + 0.5) * h - self.delay;
                let applied = self.commanded_at(at);
                self.substep(h, scheme, applied);
            }
            // Keep the newest command at or before the oldest time still needed.
            let oldest = self.t + ts - self.delay;
            while self.commands.len() > 1 && self.commands[1].0 <= oldest {
                self.commands.pop_front();
            }
        } else {
            for _ in 0..nsub {
                self.substep(h, scheme, u);
            }
        }
        self.t += ts;
        // A joint past a full turn means the chain folded through itself, outside the model; a
        // velocity held at the clamp for many sub-steps means the integration lost the physics
        // (an explicit scheme beyond its stability limit saturates there instead of blowing up).
        let bad = self
            .q
            .iter()
            .any(|x| !x.is_finite() || x.abs() > DIVERGED_ANGLE)
            || self.v.iter().any(|x| !x.is_finite())
            || self.clamp_run >= DIVERGED_CLAMP_STEPS;
        if bad {
            return Err(PlantError::Diverged { t: self.t });
        }
        Ok(())
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn set_tip_force(&mut self, force: [f64; 2]) -> bool {
        if force.iter().all(|f| f.is_finite()) {
            Finger::set_tip_force(self, force);
            true
        } else {
            false
        }
    }
}
