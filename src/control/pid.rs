//! The discrete PID controller: one object that yields its transfer function C(z) for
//! analysis and runs as a difference equation for simulation (one source of truth).
//!
//! Parallel form (docs/architecture.md §3), error e = r − y, input u:
//!
//! C(z) = kp + ki·I(z) + kd·D(z), optionally times the extra integrator Ts/(z − 1).
//!
//! | integrator I(z) | formula | difference equation |
//! |---|---|---|
//! | forward Euler (docs/architecture.md §3) | Ts/(z−1) | I_k = I_{k−1} + Ts·x_{k−1} |
//! | backward Euler | Ts·z/(z−1) | I_k = I_{k−1} + Ts·x_k |
//! | trapezoidal | (Ts/2)(z+1)/(z−1) | I_k = I_{k−1} + (Ts/2)(x_k + x_{k−1}) |
//!
//! | derivative D(z) | formula | difference equation |
//! |---|---|---|
//! | forward (docs/architecture.md §3) | (z−1)/Ts | D_k = (x_{k+1} − x_k)/Ts — only with the extra integrator |
//! | backward | (z−1)/(Ts·z) | D_k = (x_k − x_{k−1})/Ts |
//! | filtered, N in rad/s | N(z−1)/((1+N·Ts)z − 1) | D_k = (D_{k−1} + N(x_k − x_{k−1}))/(1 + N·Ts) |
//!
//! The filtered derivative is the backward-Euler discretisation of kd·N·s/(s + N) (the
//! Simulink parallel form; filter time constant 1/N s), which tends to the backward
//! difference as N → ∞. Here x is the PID's input: x = e, or with the extra integrator
//! x = w, the forward-Euler integral of e (w_{k+1} = w_k + Ts·e_k). The forward derivative
//! of w is then (w_{k+1} − w_k)/Ts = e_k, known at time k — that is why kd·(z−1)/Ts is
//! proper only together with the extra integrator, and [`PidConfig::validate`] enforces it.
//!
//! Timing (docs/architecture.md §3): [`Pid::step`] computes u_k from r_k and y_k; u_k is held until
//! t_{k+1}. Output u_k = u_bias + kp·x_k + ki·I_k + kd·D_k, then limited to
//! [u_min, u_max] when limits are set.
//!
//! Anti-windup (only acts while the output is limited):
//! * clamping / conditional integration: when the unlimited output is beyond a limit and
//!   e_k pushes it further out (e_k·(u_lin − u)·sign(gain) > 0), the integrator states
//!   (I, and w with the extra integrator) do not change this sample;
//! * back-calculation with tracking time Tt (s): the integrator state receives
//!   (Ts/Tt)(u − u_lin) in output units — into I (divided by ki) without the extra
//!   integrator, into w (divided by kp) with it (w then carries the proportional path).
//!
//! Dead-band: while |e_k| < `dead_band` the integrator states do not change (a remedy for
//! stick–slip hunting under dry friction). Limits, anti-windup and the dead-band are the
//! nonlinear parts: C(z) describes the controller while none of them is active.
//!
//! ```
//! use softpid::control::{Pid, PidConfig};
//! // Thesis form: forward Euler everywhere, extra integrator.
//! let pid = Pid::new(PidConfig::thesis(2.0, 10.0, 0.05, 0.01)).unwrap();
//! let c = pid.tf().unwrap();
//! // Impulse response of the difference equation equals the expansion of C(z).
//! let mut sim = pid.clone();
//! let h: Vec<f64> = (0..6).map(|k| sim.step_error(if k == 0 { 1.0 } else { 0.0 })).collect();
//! let s = c.series_expansion(6).unwrap();
//! for (a, b) in h.iter().zip(&s) { assert!((a - b).abs() < 1e-12); }
//! // Bumpless start at the operating point u = 27.5: no kick at zero error.
//! let mut run = pid.clone();
//! run.reset_bumpless(27.5, 0.0);
//! assert_eq!(run.step(1.2, 1.2), 27.5);
//! ```

use serde::{Deserialize, Serialize};

use super::feedforward::FeedForward;

use super::ControlError;
use super::tf::Tf;
use super::tuning::Gains;
use crate::poly::Poly;

/// Discretisation of the integral term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Ts/(z−1) (docs/architecture.md §3).
    #[default]
    ForwardEuler,
    /// Ts·z/(z−1).
    BackwardEuler,
    /// (Ts/2)(z+1)/(z−1).
    Trapezoidal,
}

/// Discretisation of the derivative term.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Derivative {
    /// (z−1)/Ts (docs/architecture.md §3); proper only with the extra integrator.
    Forward,
    /// (z−1)/(Ts·z).
    Backward,
    /// N(z−1)/((1 + N·Ts)z − 1), N in rad/s (backward-Euler of N·s/(s + N)).
    Filtered {
        /// Filter coefficient N (rad/s), > 0.
        n: f64,
    },
}

/// Anti-windup scheme (active only with output limits).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AntiWindup {
    /// Integrators run freely.
    #[default]
    None,
    /// Conditional integration: freeze while limited and pushing further out.
    Clamping,
    /// Back-calculation with tracking time constant `tt` (s).
    BackCalculation {
        /// Tracking time Tt (s), > 0.
        tt: f64,
    },
}

impl Integrator {
    /// Names of the three discretisations, as `softpid tune --integrator` takes them.
    pub const NAMES: [&'static str; 3] = ["forward", "backward", "trapezoidal"];

    /// The discretisation named `name` (one of [`Integrator::NAMES`]).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "forward" => Some(Integrator::ForwardEuler),
            "backward" => Some(Integrator::BackwardEuler),
            "trapezoidal" => Some(Integrator::Trapezoidal),
            _ => None,
        }
    }
}

impl Derivative {
    /// Names of the three discretisations, in the order the Tune step offers them.
    pub const KIND_NAMES: [&'static str; 3] = ["forward", "backward", "filtered"];

    /// The discretisation named `name` (one of [`Derivative::KIND_NAMES`]), filtered with
    /// coefficient `n` (rad/s).
    pub fn from_kind_name(name: &str, n: f64) -> Option<Self> {
        match Self::KIND_NAMES.iter().position(|k| *k == name)? {
            0 => Some(Derivative::Forward),
            1 => Some(Derivative::Backward),
            _ => Some(Derivative::Filtered { n }),
        }
    }

    /// Position of this discretisation in [`Derivative::KIND_NAMES`].
    pub fn kind_index(self) -> usize {
        match self {
            Derivative::Forward => 0,
            Derivative::Backward => 1,
            Derivative::Filtered { .. } => 2,
        }
    }

    /// Name without the filter coefficient ("forward", "backward", "filtered").
    pub fn kind_name(self) -> &'static str {
        Self::KIND_NAMES[self.kind_index()]
    }

    /// Name with the filter coefficient ("filtered N=100").
    pub fn describe(self) -> String {
        match self {
            Derivative::Filtered { n } => format!("filtered N={n}"),
            d => d.kind_name().into(),
        }
    }
}

impl AntiWindup {
    /// Names of the three schemes, in the order the Tune step offers them.
    pub const NAMES: [&'static str; 3] = ["none", "clamping", "back-calculation"];

    /// The scheme named `name` (one of [`AntiWindup::NAMES`]), back-calculation with
    /// tracking time `tt` (s).
    pub fn from_name(name: &str, tt: f64) -> Option<Self> {
        match Self::NAMES.iter().position(|k| *k == name)? {
            0 => Some(AntiWindup::None),
            1 => Some(AntiWindup::Clamping),
            _ => Some(AntiWindup::BackCalculation { tt }),
        }
    }

    /// The scheme in words: "no anti-windup", "clamping anti-windup", "back-calculation
    /// anti-windup, Tt = 0.0235 s".
    pub fn describe(self) -> String {
        match self {
            AntiWindup::None => "no anti-windup".into(),
            AntiWindup::Clamping => "clamping anti-windup".into(),
            AntiWindup::BackCalculation { tt } => {
                format!("back-calculation anti-windup, Tt = {tt:.4} s")
            }
        }
    }

    /// Position of this scheme in [`AntiWindup::NAMES`].
    pub fn index(self) -> usize {
        match self {
            AntiWindup::None => 0,
            AntiWindup::Clamping => 1,
            AntiWindup::BackCalculation { .. } => 2,
        }
    }

    /// Name without the tracking time ("none", "clamping", "back-calculation").
    pub fn name(self) -> &'static str {
        Self::NAMES[self.index()]
    }
}

/// Everything that defines a PID controller (gains, sample time, discretisation, limits).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PidConfig {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain (1/s).
    pub ki: f64,
    /// Derivative gain (s).
    pub kd: f64,
    /// Sample time (s).
    pub ts: f64,
    /// Integrator discretisation.
    pub integrator: Integrator,
    /// Derivative discretisation.
    pub derivative: Derivative,
    /// Extra integrator Ts/(z−1) in series (zero ramp error).
    pub extra_integrator: bool,
    /// Output limits (u_min, u_max).
    pub limits: Option<(f64, f64)>,
    /// Anti-windup scheme.
    pub anti_windup: AntiWindup,
    /// Integrator dead-band on |e| (0 = off).
    pub dead_band: f64,
    /// Reference feed-forward u_ff(r) added to the output (two-degree-of-freedom PID,
    /// [`crate::control::feedforward`]); `None` = one degree of freedom.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feed_forward: Option<FeedForward>,
}

impl PidConfig {
    /// Gains with forward-Euler integrator, backward derivative, no extra integrator, no
    /// limits.
    pub fn new(kp: f64, ki: f64, kd: f64, ts: f64) -> Self {
        Self {
            kp,
            ki,
            kd,
            ts,
            integrator: Integrator::ForwardEuler,
            derivative: Derivative::Backward,
            extra_integrator: false,
            limits: None,
            anti_windup: AntiWindup::None,
            dead_band: 0.0,
            feed_forward: None,
        }
    }

    /// The thesis controller of docs/architecture.md §3: forward Euler integrator and derivative, with
    /// the extra integrator: C(z)·Ts/(z−1) = (kp + ki·Ts/(z−1) + kd·(z−1)/Ts)·Ts/(z−1).
    pub fn thesis(kp: f64, ki: f64, kd: f64, ts: f64) -> Self {
        Self {
            derivative: Derivative::Forward,
            extra_integrator: true,
            ..Self::new(kp, ki, kd, ts)
        }
    }

    /// Tracking time of back-calculation chosen from the gains (Åström–Hägglund):
    /// Tt = √(Ti·Td) with a derivative, Ti without, where Ti = kp/ki and Td = kd/kp (s);
    /// 10·Ts when the gains give no positive Ti; never below Ts (a shorter Tt would feed back
    /// more than the whole excess in one sample).
    pub fn default_tracking_time(&self) -> f64 {
        let ti = self.kp / self.ki;
        let td = self.kd / self.kp;
        let tt = if !(ti.is_finite() && ti > 0.0) {
            10.0 * self.ts
        } else if td.is_finite() && td > 0.0 {
            (ti * td).sqrt()
        } else {
            ti
        };
        tt.max(self.ts)
    }

    /// This controller on an actuator with the input `range` (`None`: unlimited, unchanged):
    /// its output limits become the range, or the tighter of the range and its own limits
    /// where both bound it, and an unlimited integrator gets the default anti-windup,
    /// back-calculation with [`PidConfig::default_tracking_time`]. The one rule by which every
    /// designed controller meets the finger's range (docs/architecture.md §3.12).
    pub fn limited_to(mut self, range: Option<(f64, f64)>) -> Self {
        let Some(range) = range else {
            return self;
        };
        self.limits = Some(crate::plant::FingerDef::tighter_range(self.limits, range));
        if self.anti_windup == AntiWindup::None {
            self.anti_windup = AntiWindup::BackCalculation {
                tt: self.default_tracking_time(),
            };
        }
        self
    }

    /// Check every field: finite gains, positive sample time, N > 0, Tt > 0, u_min < u_max,
    /// dead-band ≥ 0, and the forward derivative only with the extra integrator.
    pub fn validate(&self) -> Result<(), ControlError> {
        let fin = |name: &'static str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(ControlError::InvalidParameter {
                    name,
                    value: v,
                    why: "must be a finite number",
                })
            }
        };
        fin("kp", self.kp)?;
        fin("ki", self.ki)?;
        fin("kd", self.kd)?;
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(ControlError::BadSampleTime(self.ts));
        }
        if let Derivative::Filtered { n } = self.derivative
            && !(n.is_finite() && n > 0.0)
        {
            return Err(ControlError::InvalidParameter {
                name: "N",
                value: n,
                why: "the derivative filter coefficient must be positive and finite",
            });
        }
        if let AntiWindup::BackCalculation { tt } = self.anti_windup
            && !(tt.is_finite() && tt > 0.0)
        {
            return Err(ControlError::InvalidParameter {
                name: "tt",
                value: tt,
                why: "the tracking time must be positive and finite",
            });
        }
        if let Some((lo, hi)) = self.limits {
            fin("u_min", lo)?;
            fin("u_max", hi)?;
            if lo >= hi {
                return Err(ControlError::InvalidParameter {
                    name: "u_min",
                    value: lo,
                    why: "must be below u_max",
                });
            }
        }
        if !(self.dead_band.is_finite() && self.dead_band >= 0.0) {
            return Err(ControlError::InvalidParameter {
                name: "dead_band",
                value: self.dead_band,
                why: "must be a finite number ≥ 0",
            });
        }
        if self.derivative == Derivative::Forward && !self.extra_integrator {
            return Err(ControlError::ImproperController);
        }
        if let Some(ff) = &self.feed_forward {
            ff.validate()?;
        }
        Ok(())
    }
}

/// C(z) split by gain: C(z) = (kp·p(z) + ki·i(z) + kd·d(z)) / den(z), with the same
/// denominator whichever gains are zero (what a root locus in one gain needs).
#[derive(Debug, Clone, PartialEq)]
pub struct PidParts {
    /// Proportional numerator.
    pub p: Poly,
    /// Integral numerator.
    pub i: Poly,
    /// Derivative numerator.
    pub d: Poly,
    /// Common denominator.
    pub den: Poly,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
struct PidState {
    /// Extra integrator state w_k (integral of e).
    w: f64,
    /// Integrator state (I_{k−1} for backward/trapezoidal, I_k for forward).
    i: f64,
    /// Previous PID input x_{k−1}.
    x_prev: f64,
    /// Previous derivative output D_{k−1}.
    d_prev: f64,
    /// Output offset set by a bumpless reset.
    bias: f64,
    /// The feed-forward's rate-limited reference ρ_{k−1}, `None` before the first sample.
    r_ff: Option<f64>,
}

/// A PID controller: configuration plus difference-equation state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pid {
    cfg: PidConfig,
    state: PidState,
}

/// One evaluation of the control law without committing it.
struct Eval {
    u_lin: f64,
    x: f64,
    i_now: f64,
    d: f64,
}

impl Pid {
    /// A validated controller at rest (all states zero).
    pub fn new(cfg: PidConfig) -> Result<Self, ControlError> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            state: PidState::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PidConfig {
        &self.cfg
    }

    /// The gains.
    pub fn gains(&self) -> Gains {
        Gains {
            kp: self.cfg.kp,
            ki: self.cfg.ki,
            kd: self.cfg.kd,
        }
    }

    /// The same controller with other gains (validated; state reset).
    pub fn with_gains(&self, g: Gains) -> Result<Self, ControlError> {
        Self::new(PidConfig {
            kp: g.kp,
            ki: g.ki,
            kd: g.kd,
            ..self.cfg.clone()
        })
    }

    /// C(z) split by gain (see [`PidParts`]).
    pub fn parts(&self) -> PidParts {
        let ts = self.cfg.ts;
        let zm1 = Poly::new(vec![-1.0, 1.0]);
        let (nd, dd) = match self.cfg.derivative {
            Derivative::Forward => (zm1.scale(1.0 / ts), Poly::constant(1.0)),
            Derivative::Backward => (zm1.clone(), Poly::new(vec![0.0, ts])),
            Derivative::Filtered { n } => (zm1.scale(n), Poly::new(vec![-1.0, 1.0 + n * ts])),
        };
        let ni = match self.cfg.integrator {
            Integrator::ForwardEuler => Poly::constant(ts),
            Integrator::BackwardEuler => Poly::new(vec![0.0, ts]),
            Integrator::Trapezoidal => Poly::new(vec![0.5 * ts, 0.5 * ts]),
        };
        let mut parts = PidParts {
            p: &zm1 * &dd,
            i: &ni * &dd,
            d: &nd * &zm1,
            den: &zm1 * &dd,
        };
        if self.cfg.extra_integrator {
            parts.p = parts.p.scale(ts);
            parts.i = parts.i.scale(ts);
            parts.d = parts.d.scale(ts);
            parts.den = &parts.den * &zm1;
        }
        parts
    }

    /// The transfer function C(z) (times Ts/(z−1) with the extra integrator), with the
    /// factors of unused terms cancelled (e.g. no pole at z = 1 when ki = 0 and there is
    /// no extra integrator).
    pub fn tf(&self) -> Result<Tf, ControlError> {
        let ts = self.cfg.ts;
        let zm1 = Poly::new(vec![-1.0, 1.0]);
        let parts = self.parts();
        let num = &(&parts.p.scale(self.cfg.kp) + &parts.i.scale(self.cfg.ki))
            + &parts.d.scale(self.cfg.kd);
        // Divide out exact structural factors instead of relying on a tolerance: the
        // derivative denominator when kd = 0, and (z − 1) when ki = 0 (the remaining terms
        // all carry it).
        let mut num = num;
        let mut den = parts.den.clone();
        if self.cfg.kd == 0.0 {
            let dd = match self.cfg.derivative {
                Derivative::Forward => Poly::constant(1.0),
                Derivative::Backward => Poly::new(vec![0.0, ts]),
                Derivative::Filtered { n } => Poly::new(vec![-1.0, 1.0 + n * ts]),
            };
            num = num.div_rem(&dd)?.0;
            den = den.div_rem(&dd)?.0;
        }
        if self.cfg.ki == 0.0 && !num.is_zero() {
            num = num.div_rem(&zm1)?.0;
            den = den.div_rem(&zm1)?.0;
        }
        Tf::new(num, den, ts)
    }

    /// Zero state (the controller at rest, u = 0 at e = 0).
    pub fn reset(&mut self) {
        self.state = PidState::default();
    }

    /// Bumpless start at an operating point: states set so that the next [`Pid::step`]
    /// with error `e0` returns exactly `u0` (integrators zero, derivative memory at rest,
    /// the offset held as a constant output bias).
    pub fn reset_bumpless(&mut self, u0: f64, e0: f64) {
        self.state = PidState::default();
        if !self.cfg.extra_integrator {
            self.state.x_prev = e0;
        }
        let ev = self.eval(e0, true, 0.0);
        self.state.bias = u0 - ev.u_lin;
    }

    /// [`Pid::reset_bumpless`] for a first sample at reference `r0`: the next [`Pid::step`]
    /// with r0 and error `e0` returns exactly `u0`, the feed-forward u_ff(r0) included (the
    /// reference is still there, so its direction term is 0).
    pub fn reset_bumpless_at(&mut self, u0: f64, r0: f64, e0: f64) {
        let ff = self
            .cfg
            .feed_forward
            .as_ref()
            .map_or(0.0, |f| f.u_ff(r0, 0.0));
        self.reset_bumpless(u0 - ff, e0);
        self.state.r_ff = Some(r0);
    }

    /// u_ff and the new rate-limited reference ρ_k at reference `r` (0 and `None` without
    /// feed-forward).
    fn feed_forward(&self, r: f64) -> (f64, Option<f64>) {
        match &self.cfg.feed_forward {
            Some(ff) => {
                let prev = self.state.r_ff.unwrap_or(r);
                let rho = ff.limited(prev, r, self.cfg.ts);
                (ff.u_ff(rho, rho - prev), Some(rho))
            }
            None => (0.0, None),
        }
    }

    fn eval(&self, e: f64, integrate: bool, ff: f64) -> Eval {
        let c = &self.cfg;
        let s = &self.state;
        let ts = c.ts;
        let x = if c.extra_integrator { s.w } else { e };
        let i_now = if !integrate {
            s.i
        } else {
            match c.integrator {
                Integrator::ForwardEuler => s.i,
                Integrator::BackwardEuler => s.i + ts * x,
                Integrator::Trapezoidal => s.i + 0.5 * ts * (x + s.x_prev),
            }
        };
        let d = match c.derivative {
            // Only reachable with the extra integrator: (w_{k+1} − w_k)/Ts = e_k.
            Derivative::Forward => e,
            Derivative::Backward => (x - s.x_prev) / ts,
            Derivative::Filtered { n } => (s.d_prev + n * (x - s.x_prev)) / (1.0 + n * ts),
        };
        let u_lin = s.bias + c.kp * x + c.ki * i_now + c.kd * d + ff;
        Eval { u_lin, x, i_now, d }
    }

    fn limit(&self, u: f64) -> f64 {
        match self.cfg.limits {
            Some((lo, hi)) => u.clamp(lo, hi),
            None => u,
        }
    }

    /// One sample of the control law from the error e_k = r_k − y_k; returns u_k.
    pub fn step_error(&mut self, e: f64) -> f64 {
        self.step_with(e, 0.0)
    }

    /// One sample with the feed-forward `ff` added before the limits (so the limits and the
    /// anti-windup see the whole output).
    fn step_with(&mut self, e: f64, ff: f64) -> f64 {
        let c = &self.cfg;
        let mut integrate = !(c.dead_band > 0.0 && e.abs() < c.dead_band);
        let mut ev = self.eval(e, integrate, ff);
        let mut u = self.limit(ev.u_lin);
        if integrate && c.anti_windup == AntiWindup::Clamping && u != ev.u_lin {
            let dir = if c.ki != 0.0 {
                c.ki.signum()
            } else {
                c.kp.signum()
            };
            if e * (ev.u_lin - u) * dir > 0.0 {
                integrate = false;
                ev = self.eval(e, false, ff);
                u = self.limit(ev.u_lin);
            }
        }
        let ts = c.ts;
        let st = &mut self.state;
        let mut i_next = ev.i_now;
        if integrate && c.integrator == Integrator::ForwardEuler {
            i_next += ts * ev.x;
        }
        let mut w_next = st.w;
        if c.extra_integrator && integrate {
            w_next += ts * e;
        }
        if let AntiWindup::BackCalculation { tt } = c.anti_windup
            && u != ev.u_lin
        {
            let corr = ts / tt * (u - ev.u_lin);
            if c.extra_integrator && c.kp != 0.0 {
                w_next += corr / c.kp;
            } else if c.ki != 0.0 {
                i_next += corr / c.ki;
            }
        }
        st.i = i_next;
        st.w = w_next;
        st.x_prev = ev.x;
        st.d_prev = ev.d;
        u
    }

    /// One sample from reference and measurement: u_k = u_ff(r_k) + the feedback on
    /// e_k = r_k − y_k (without feed-forward: [`Pid::step_error`] of e_k).
    pub fn step(&mut self, r: f64, y: f64) -> f64 {
        let (ff, rho) = self.feed_forward(r);
        self.state.r_ff = rho;
        self.step_with(r - y, ff)
    }
}
