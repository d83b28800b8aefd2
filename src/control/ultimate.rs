//! Exact unit-circle crossings of the closed-loop poles and the ultimate point.
//!
//! The characteristic polynomial of 1 + K·L(z), L = N/D, is P₀(z) + K·P₁(z) with P₀ = D,
//! P₁ = N (more generally any pencil, e.g. one PID gain varied with the others fixed, see
//! [`super::rlocus::LocusProblem`]). A pole sits at z = e^{jθ} for a real K exactly when
//! K = −P₀(e^{jθ})/P₁(e^{jθ}) is real, i.e. Im(P₀·conj P₁)(θ) = 0. With x = cos θ this is
//! sin θ·S(x) = 0 ([`super::unitcircle::im_poly`]), so the candidate angles are θ = 0,
//! θ = π and θ = acos x for the real roots x ∈ [−1, 1] of S — found as polynomial roots and
//! polished by Newton on the exact condition, never by scanning. Each candidate gives
//! K = −Re(P₀/P₁); only finite K > 0 are crossings (K = 0 is an open-loop pole on the circle,
//! such as an integrator).
//!
//! The ultimate gain ku is the smallest crossing K; the pole's angle θu gives ωu = θu/ts
//! (rad/s) and Pu = 2π·ts/θu (s). A crossing at z = −1 has Pu = 2·ts (the Nyquist
//! frequency; second-order ARX models of the finger cross there), one at z = 1 has no period
//! (ωu = 0, Pu = ∞, reported as `None`), and a locus that never reaches the circle has no
//! finite ultimate gain (`Ok(None)`).

use serde::{Deserialize, Serialize};

use super::ControlError;
use super::tf::Tf;
use super::unitcircle::{im_poly, polish_im_root, real_roots_in_unit_interval, unit};
use crate::poly::roots::is_schur_stable;
use crate::poly::{C64, Poly};

/// A gain at which a closed-loop pole is on the unit circle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Crossing {
    /// Gain K > 0.
    pub k: f64,
    /// Pole angle θ ∈ [0, π] (the conjugate pole is at −θ).
    pub theta: f64,
    /// Frequency ω = θ/ts (rad/s).
    pub w: f64,
}

impl Crossing {
    /// The pole on the circle, e^{jθ}.
    pub fn z(&self) -> C64 {
        unit(self.theta)
    }
}

/// The ultimate point: the smallest gain putting a closed-loop pole on |z| = 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UltimatePoint {
    /// Ultimate gain ku.
    pub ku: f64,
    /// Pole angle θu ∈ [0, π].
    pub theta: f64,
    /// ωu = θu/ts (rad/s).
    pub wu: f64,
    /// Pu = 2π·ts/θu (s); `None` for a crossing at z = 1 (θu = 0).
    pub pu: Option<f64>,
    /// True when the crossing is at z = −1 (Pu = 2·ts).
    pub at_minus_one: bool,
    /// True when the closed loop is stable for 0 < K < ku (otherwise ku is where an
    /// unstable loop first touches the circle, not a stability limit).
    pub stable_below: bool,
}

/// Tolerance on |Im x| for a root x of S to count as real (tangential contacts split a
/// double root into a near-real pair; every candidate is verified afterwards).
const IM_TOL: f64 = 1e-3;

/// All crossings K > 0 of P₀ + K·P₁ with the unit circle, ascending in K.
pub fn crossings(p0: &Poly, p1: &Poly, ts: f64) -> Result<Vec<Crossing>, ControlError> {
    if !(ts.is_finite() && ts > 0.0) {
        return Err(ControlError::BadSampleTime(ts));
    }
    if p1.is_zero() {
        return Ok(Vec::new());
    }
    let pi = std::f64::consts::PI;
    let s = im_poly(p0, p1);
    let mut thetas = vec![0.0, pi];
    for th in real_roots_in_unit_interval(&s, IM_TOL)? {
        if th > 1e-9 && th < pi - 1e-9 {
            thetas.push(polish_im_root(p0, p1, th));
        }
    }
    let n0: f64 = p0.coeffs().iter().map(|c| c.abs()).sum();
    let n1: f64 = p1.coeffs().iter().map(|c| c.abs()).sum();
    let mut out: Vec<Crossing> = Vec::new();
    for th in thetas {
        let z = unit(th);
        let a = p0.eval_complex(z);
        let b = p1.eval_complex(z);
        if b.norm() <= 1e-12 * n1 || a.norm() <= 1e-12 * n0 {
            continue;
        }
        let k = -(a / b);
        if !(k.re > 0.0 && k.re.is_finite()) || k.im.abs() > 1e-7 * k.norm() {
            continue;
        }
        if out
            .iter()
            .any(|c| (c.theta - th).abs() < 1e-9 && (c.k - k.re).abs() <= 1e-9 * k.re)
        {
            continue;
        }
        out.push(Crossing {
            k: k.re,
            theta: th,
            w: th / ts,
        });
    }
    out.sort_by(|a, b| a.k.total_cmp(&b.k));
    Ok(out)
}

/// The ultimate point of P₀ + K·P₁ (`None`: no finite K > 0 reaches the circle).
pub fn ultimate(p0: &Poly, p1: &Poly, ts: f64) -> Result<Option<UltimatePoint>, ControlError> {
    let cs = crossings(p0, p1, ts)?;
    let Some(c) = cs.first().copied() else {
        return Ok(None);
    };
    let pi = std::f64::consts::PI;
    let stable_below = is_schur_stable(&(p0 + &p1.scale(0.5 * c.k)));
    Ok(Some(UltimatePoint {
        ku: c.k,
        theta: c.theta,
        wu: c.w,
        pu: (c.theta > 0.0).then(|| 2.0 * pi * ts / c.theta),
        at_minus_one: c.theta == pi,
        stable_below,
    }))
}

/// The ultimate point of the loop K·L (P₀ = D, P₁ = N).
pub fn ultimate_of_loop(l: &Tf) -> Result<Option<UltimatePoint>, ControlError> {
    ultimate(l.den(), l.num(), l.ts())
}

/// The P-only loop kp·G, or kp·Ts/(z−1)·G with the extra integrator (docs/architecture.md §3: the
/// thesis's Ziegler–Nichols experiment on the augmented plant).
pub fn ultimate_p_only(
    plant: &Tf,
    extra_integrator: bool,
) -> Result<Option<UltimatePoint>, ControlError> {
    let l = if extra_integrator {
        Tf::integrator(plant.ts())?.series(plant)?
    } else {
        plant.clone()
    };
    ultimate_of_loop(&l)
}
