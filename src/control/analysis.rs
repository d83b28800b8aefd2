//! Loop analysis of L(z) = C(z)·G(z) under unity negative feedback.
//!
//! * Loop type t: the number of poles of L at z = 1 (integrators), after cancelling
//!   numerator factors (z − 1).
//! * Error constants (discrete, ts in s), with L = N/((z−1)ᵗ·D̃) and g = N(1)/D̃(1):
//!   Kp = lim_{z→1} L, Kv = lim (z−1)·L/ts, Ka = lim (z−1)²·L/ts²  (`None` = ∞).
//! * Steady-state errors of a stable loop (final-value theorem): unit step 1/(1 + Kp),
//!   ramp r_k = v·k·ts: v/Kv, parabola r_k = a(k·ts)²/2: a/Ka (`None` = unbounded).
//!   A type-1 loop tracks the thesis ramp with e_ss = 0.1/Kv; the extra integrator makes
//!   the PID loop type 2 and e_ss = 0.
//! * Closed-loop poles: roots of D_L + N_L with, for each, s = ln(z)/ts,
//!   ωn = |s| (rad/s) and ζ = −Re(s)/|s| (`None` for a pole at z = 0).
//! * Margins and Ms: [`super::margins`].

use serde::{Deserialize, Serialize};

use super::ControlError;
use super::margins::{Margins, margins};
use super::pid::Pid;
use super::tf::Tf;
use crate::poly::roots::is_schur_stable;
use crate::poly::{C64, Poly};

/// Loop type and error constants (`None` = infinite).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorConstants {
    /// Number of integrators (poles at z = 1) in L.
    pub loop_type: usize,
    /// Position constant Kp.
    pub kp: Option<f64>,
    /// Velocity constant Kv (1/s).
    pub kv: Option<f64>,
    /// Acceleration constant Ka (1/s²).
    pub ka: Option<f64>,
}

impl ErrorConstants {
    /// Steady-state error for a unit step: 1/(1 + Kp) (0 when Kp = ∞).
    pub fn step_error(&self) -> f64 {
        match self.kp {
            Some(k) => 1.0 / (1.0 + k),
            None => 0.0,
        }
    }

    /// Steady-state error for a ramp of `slope` units/s: slope/Kv (`None` = unbounded).
    pub fn ramp_error(&self, slope: f64) -> Option<f64> {
        match self.kv {
            None => Some(0.0),
            Some(k) if k != 0.0 => Some(slope / k),
            Some(_) => None,
        }
    }

    /// Steady-state error for r = a·t²/2: a/Ka (`None` = unbounded).
    pub fn parabola_error(&self, a: f64) -> Option<f64> {
        match self.ka {
            None => Some(0.0),
            Some(k) if k != 0.0 => Some(a / k),
            Some(_) => None,
        }
    }
}

/// Loop type and error constants of L. `rel_tol` decides D(1) ≈ 0 relative to the
/// coefficient 1-norm (1e-9 is a good value for identified models).
pub fn error_constants(l: &Tf, rel_tol: f64) -> Result<ErrorConstants, ControlError> {
    let zm1 = Poly::new(vec![-1.0, 1.0]);
    let l1 = |p: &Poly| p.coeffs().iter().map(|c| c.abs()).sum::<f64>();
    let mut n = l.num().clone();
    let mut d = l.den().clone();
    let mut t: usize = 0;
    while d.degree() > 0 && d.eval(1.0).abs() <= rel_tol * l1(&d) {
        d = d.div_rem(&zm1)?.0;
        t += 1;
    }
    while t > 0 && !n.is_zero() && n.eval(1.0).abs() <= rel_tol * l1(&n) {
        n = n.div_rem(&zm1)?.0;
        t -= 1;
    }
    let g = n.eval(1.0) / d.eval(1.0);
    let ts = l.ts();
    let (kp, kv, ka) = match t {
        0 => (Some(g), Some(0.0), Some(0.0)),
        1 => (None, Some(g / ts), Some(0.0)),
        2 => (None, None, Some(g / (ts * ts))),
        _ => (None, None, None),
    };
    Ok(ErrorConstants {
        loop_type: t,
        kp,
        kv,
        ka,
    })
}

/// A closed-loop pole with its equivalent continuous damping and natural frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopPole {
    /// Real part of z.
    pub re: f64,
    /// Imaginary part of z.
    pub im: f64,
    /// |z|.
    pub abs: f64,
    /// ζ = −Re(s)/|s| with s = ln(z)/ts; `None` at z = 0.
    pub zeta: Option<f64>,
    /// ωn = |s| (rad/s); `None` at z = 0.
    pub wn: Option<f64>,
}

impl ClosedLoopPole {
    /// From a pole z and the sample time.
    pub fn new(z: C64, ts: f64) -> Self {
        let (zeta, wn) = if z.norm() == 0.0 {
            (None, None)
        } else {
            let s = z.ln() / ts;
            let w = s.norm();
            if w == 0.0 {
                (Some(1.0), Some(0.0))
            } else {
                (Some(-s.re / w), Some(w))
            }
        };
        Self {
            re: z.re,
            im: z.im,
            abs: z.norm(),
            zeta,
            wn,
        }
    }
}

/// Everything `softpid tune` reports about a loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopAnalysis {
    /// Loop type and error constants.
    pub constants: ErrorConstants,
    /// Margins, crossovers and Ms.
    pub margins: Margins,
    /// Closed-loop poles (roots of D + N), sorted by decreasing |z|.
    pub poles: Vec<ClosedLoopPole>,
    /// All closed-loop poles strictly inside the unit circle (Schur–Cohn).
    pub stable: bool,
}

impl LoopAnalysis {
    /// Analyse L.
    pub fn new(l: &Tf) -> Result<Self, ControlError> {
        let cl = l.den() + l.num();
        let mut poles: Vec<ClosedLoopPole> = cl
            .roots()?
            .into_iter()
            .map(|z| ClosedLoopPole::new(z, l.ts()))
            .collect();
        poles.sort_by(|a, b| b.abs.total_cmp(&a.abs).then(b.im.total_cmp(&a.im)));
        Ok(Self {
            constants: error_constants(l, 1e-9)?,
            margins: margins(l)?,
            poles,
            stable: is_schur_stable(&cl),
        })
    }

    /// Analyse the loop of a PID on a plant, L = C·G.
    pub fn of_pid(pid: &Pid, plant: &Tf) -> Result<Self, ControlError> {
        Self::new(&pid.tf()?.series(plant)?)
    }
}
