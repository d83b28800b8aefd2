//! Reference feed-forward of the two-degree-of-freedom PID: u_k = u_ff(r_k) + C(z)·e_k.
//!
//! **Static map and its inverse.** The plant's static map v = m(u) (for the finger: the rest
//! ΔR in cm at the constant input u, in actuation units, docs/architecture.md §3) is strictly
//! increasing over its range. Its inverse is tabulated at nodes (v_i = m(u_i), u_i,
//! s_i = du/dv = 1/m′(u_i)) and interpolated by the cubic Hermite polynomial in v through the
//! two nodes of the segment and their slopes; beyond the table it continues linearly with the
//! end slope. With smooth maps the error of m(m⁻¹(v)) − v is O(h⁴) in the node spacing h.
//!
//! **Dry friction.** Under Coulomb friction the quasi-static map is a hysteresis loop: while
//! the reference rises the joints slip at their friction bound, so the loading branch is
//! m(u − u_c) and the unloading branch m(u + u_c), u_c = friction bound / actuation gain in
//! input units (exact for equal joint bounds: every joint sees the same actuation torque).
//! The feed-forward inverts the branch the reference moves along:
//!
//! u_ff,k = m⁻¹(ρ_k) + u_c·sign(ρ_k − ρ_{k−1})      (sign 0 while ρ holds still)
//!
//! where ρ is the reference rate-limited to R (cm/s): ρ_k = ρ_{k−1} + clamp(r_k − ρ_{k−1},
//! −R·Ts, R·Ts), ρ₀ = r₀. A ramp slower than R passes unchanged; a reference step is fed
//! forward as a ramp of slope R instead of an input step, which would ring a lightly damped
//! plant (the SoMo finger's first mode, ζ ≈ 0.01) and, through the friction, can start a
//! growing stick–slip oscillation on a softer or heavier finger than the one designed on.
//! [`DEFAULT_RATE_LIMIT`] = 0.5 cm/s, five times the thesis ramp's slope.
//!
//! so the integrator no longer has to supply the ramp nor climb through the friction band at
//! every flip; the feedback only corrects the residual. With u_c = 0 and a linear map
//! m(u) = y₀ + g·(u − u₀) it is the classic static-gain prefilter u_ff = u₀ + (r − y₀)/g.
//! The loop C(z)·G(z) that the control layer analyses is unchanged: the feed-forward acts
//! outside it (on the reference), so stability and margins do not depend on it.
//!
//! ```
//! use softpid::control::feedforward::{FeedForward, InverseMap};
//! // A linear map v = 0.05·u (cm per unit): the inverse is u = 20·v.
//! let map = InverseMap::from_map(0.0, 40.0, 5, |u| Ok::<_, std::convert::Infallible>(0.05 * u)).unwrap();
//! assert!((map.eval(1.0) - 20.0).abs() < 1e-9);
//! let ff = FeedForward { map, coulomb: 0.4, rate_limit: 0.5 };
//! assert!((ff.u_ff(1.0, 1.0) - 20.4).abs() < 1e-9);
//! ```

use serde::{Deserialize, Serialize};

use super::ControlError;

/// The tabulated inverse v ↦ u of a strictly increasing static map (see the module header).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InverseMap {
    /// Map outputs v_i at the nodes, strictly increasing (cm for the finger).
    pub v: Vec<f64>,
    /// Inputs u_i = m⁻¹(v_i).
    pub u: Vec<f64>,
    /// Slopes du/dv at the nodes (input units per cm), positive.
    pub slope: Vec<f64>,
}

/// Why a map cannot be inverted.
fn bad(name: &'static str, value: f64, why: &'static str) -> ControlError {
    ControlError::InvalidParameter { name, value, why }
}

impl InverseMap {
    /// A validated table: at least two nodes, equal lengths, finite values, v strictly
    /// increasing, slopes positive.
    pub fn new(v: Vec<f64>, u: Vec<f64>, slope: Vec<f64>) -> Result<Self, ControlError> {
        let map = Self { v, u, slope };
        map.validate()?;
        Ok(map)
    }

    /// Check the table (see [`InverseMap::new`]).
    pub fn validate(&self) -> Result<(), ControlError> {
        let n = self.v.len();
        if n < 2 || self.u.len() != n || self.slope.len() != n {
            return Err(bad(
                "feed_forward.map",
                n as f64,
                "the inverse map needs at least two nodes and as many u and slope values as v values",
            ));
        }
        for i in 0..n {
            for (name, x) in [
                ("feed_forward.map.v", self.v[i]),
                ("feed_forward.map.u", self.u[i]),
                ("feed_forward.map.slope", self.slope[i]),
            ] {
                if !x.is_finite() {
                    return Err(bad(name, x, "must be a finite number"));
                }
            }
            if self.slope[i] <= 0.0 {
                return Err(bad(
                    "feed_forward.map.slope",
                    self.slope[i],
                    "the map must be increasing (positive slopes)",
                ));
            }
            if i > 0 && self.v[i] <= self.v[i - 1] {
                return Err(bad(
                    "feed_forward.map.v",
                    self.v[i],
                    "the map outputs must be strictly increasing",
                ));
            }
        }
        Ok(())
    }

    /// Tabulate the inverse of `m` at `nodes` equally spaced inputs over [u_lo, u_hi]; the
    /// slopes from central differences of m with step 10⁻⁴·(u_hi − u_lo). Fails when m fails,
    /// is not finite, or is not strictly increasing there.
    pub fn from_map<E: std::fmt::Display>(
        u_lo: f64,
        u_hi: f64,
        nodes: usize,
        m: impl Fn(f64) -> Result<f64, E>,
    ) -> Result<Self, ControlError> {
        if !(u_lo.is_finite() && u_hi.is_finite() && u_hi > u_lo) || nodes < 2 {
            return Err(bad(
                "feed_forward.range",
                u_hi - u_lo,
                "the map's input range must be finite and non-empty, with at least two nodes",
            ));
        }
        let eval = |u: f64| -> Result<f64, ControlError> {
            m(u).map_err(|e| ControlError::Map(format!("the static map at u = {u}: {e}")))
        };
        let span = u_hi - u_lo;
        let d = 1e-4 * span;
        let mut v = Vec::with_capacity(nodes);
        let mut u = Vec::with_capacity(nodes);
        let mut slope = Vec::with_capacity(nodes);
        for i in 0..nodes {
            let ui = u_lo + span * i as f64 / (nodes - 1) as f64;
            let dm = (eval(ui + d)? - eval(ui - d)?) / (2.0 * d);
            v.push(eval(ui)?);
            u.push(ui);
            slope.push(1.0 / dm);
        }
        Self::new(v, u, slope)
    }

    /// u = m⁻¹(v): cubic Hermite inside the table, linear with the end slope outside.
    pub fn eval(&self, v: f64) -> f64 {
        let n = self.v.len();
        if v <= self.v[0] {
            return self.u[0] + self.slope[0] * (v - self.v[0]);
        }
        if v >= self.v[n - 1] {
            return self.u[n - 1] + self.slope[n - 1] * (v - self.v[n - 1]);
        }
        // First node above v; v lies in [v_{i}, v_{i+1}).
        let i = self.v.partition_point(|&x| x <= v) - 1;
        let h = self.v[i + 1] - self.v[i];
        let t = (v - self.v[i]) / h;
        let (t2, t3) = (t * t, t * t * t);
        let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
        let h10 = t3 - 2.0 * t2 + t;
        let h01 = -2.0 * t3 + 3.0 * t2;
        let h11 = t3 - t2;
        h00 * self.u[i]
            + h10 * h * self.slope[i]
            + h01 * self.u[i + 1]
            + h11 * h * self.slope[i + 1]
    }

    /// The table's output range (v_0, v_last).
    pub fn range(&self) -> (f64, f64) {
        (self.v[0], self.v[self.v.len() - 1])
    }
}

/// The feed-forward's default reference rate limit R (cm/s).
pub const DEFAULT_RATE_LIMIT: f64 = 0.5;

/// The reference feed-forward u_ff = m⁻¹(ρ) + u_c·sign(ρ̇) (see the module header).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeedForward {
    /// The inverse static map.
    pub map: InverseMap,
    /// Coulomb term u_c ≥ 0 in input units (0 = the map alone).
    pub coulomb: f64,
    /// Rate limit R of the fed-forward reference, cm/s (> 0; `f64::MAX`-like values: none).
    pub rate_limit: f64,
}

impl FeedForward {
    /// Check the table and u_c (finite, ≥ 0).
    pub fn validate(&self) -> Result<(), ControlError> {
        self.map.validate()?;
        if !(self.coulomb.is_finite() && self.coulomb >= 0.0) {
            return Err(bad(
                "feed_forward.coulomb",
                self.coulomb,
                "the Coulomb term must be a finite number ≥ 0",
            ));
        }
        if !(self.rate_limit.is_finite() && self.rate_limit > 0.0) {
            return Err(bad(
                "feed_forward.rate_limit",
                self.rate_limit,
                "the reference rate limit must be a positive finite number of cm/s",
            ));
        }
        Ok(())
    }

    /// ρ_k from ρ_{k−1} = `prev` and r_k = `r` at sample time `ts` (the rate limit).
    pub fn limited(&self, prev: f64, r: f64, ts: f64) -> f64 {
        let d = self.rate_limit * ts;
        prev + (r - prev).clamp(-d, d)
    }

    /// u_ff at reference `r` moving in `direction` (its sign: > 0 rising, < 0 falling, 0 still).
    pub fn u_ff(&self, r: f64, direction: f64) -> f64 {
        let s = if direction > 0.0 {
            1.0
        } else if direction < 0.0 {
            -1.0
        } else {
            0.0
        };
        self.map.eval(r) + self.coulomb * s
    }
}
