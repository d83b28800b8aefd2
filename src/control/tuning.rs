//! Tuning rules from the ultimate point (ku, Pu), in the parallel form of docs/architecture.md §3:
//! C = kp + ki·Ts/(z−1) + kd·(z−1)/Ts, i.e. ki = kp/Ti (1/s) and kd = kp·Td (s) for the
//! textbook ideal-form parameters (Kc, Ti, Td).
//!
//! | rule | kp | Ti | Td |
//! |---|---|---|---|
//! | Ziegler–Nichols P | 0.5 ku | — | — |
//! | Ziegler–Nichols PI | 0.45 ku | Pu/1.2 | — |
//! | Ziegler–Nichols PID (classic) | 0.6 ku | Pu/2 | Pu/8 |
//! | Tyreus–Luyben PI | ku/3.2 | 2.2 Pu | — |
//! | Tyreus–Luyben PID | ku/2.2 | 2.2 Pu | Pu/6.3 |
//! | Pessen integral rule | 0.7 ku | 0.4 Pu | 0.15 Pu |
//! | some overshoot | ku/3 | 0.5 Pu | Pu/3 |
//! | no overshoot | 0.2 ku | 0.5 Pu | Pu/3 |
//!
//! So ZN PID is kp = 0.6ku, ki = 2kp/Pu = 1.2ku/Pu, kd = kp·Pu/8 = 0.075ku·Pu. The rules were
//! derived for continuous loops; on the finger (with the extra integrator, the loop the
//! thesis tunes) they are starting points, which is why [`super::optimise`] exists.

use serde::{Deserialize, Serialize};

use super::ControlError;

/// Parallel PID gains (kp, ki in 1/s, kd in s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain (1/s).
    pub ki: f64,
    /// Derivative gain (s).
    pub kd: f64,
}

impl Gains {
    /// All three gains times `s` (a softer or sharper copy of a design).
    pub fn scaled(self, s: f64) -> Gains {
        Gains {
            kp: self.kp * s,
            ki: self.ki * s,
            kd: self.kd * s,
        }
    }
}

/// A tuning rule of the table in the module header.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TuningRule {
    /// Ziegler–Nichols P: kp = 0.5 ku.
    ZnP,
    /// Ziegler–Nichols PI: kp = 0.45 ku, Ti = Pu/1.2.
    ZnPi,
    /// Ziegler–Nichols classic PID: kp = 0.6 ku, Ti = Pu/2, Td = Pu/8.
    ZnPid,
    /// Tyreus–Luyben PI: kp = ku/3.2, Ti = 2.2 Pu.
    TyreusLuybenPi,
    /// Tyreus–Luyben PID: kp = ku/2.2, Ti = 2.2 Pu, Td = Pu/6.3.
    TyreusLuyben,
    /// Pessen integral rule: kp = 0.7 ku, Ti = 0.4 Pu, Td = 0.15 Pu.
    Pessen,
    /// Some overshoot: kp = ku/3, Ti = 0.5 Pu, Td = Pu/3.
    SomeOvershoot,
    /// No overshoot: kp = 0.2 ku, Ti = 0.5 Pu, Td = Pu/3.
    NoOvershoot,
}

impl TuningRule {
    /// All rules, in table order.
    pub const ALL: [TuningRule; 8] = [
        TuningRule::ZnP,
        TuningRule::ZnPi,
        TuningRule::ZnPid,
        TuningRule::TyreusLuybenPi,
        TuningRule::TyreusLuyben,
        TuningRule::Pessen,
        TuningRule::SomeOvershoot,
        TuningRule::NoOvershoot,
    ];

    /// (kp/ku, Ti/Pu, Td/Pu); `None` for an absent term.
    pub fn coefficients(self) -> (f64, Option<f64>, Option<f64>) {
        match self {
            TuningRule::ZnP => (0.5, None, None),
            TuningRule::ZnPi => (0.45, Some(1.0 / 1.2), None),
            TuningRule::ZnPid => (0.6, Some(0.5), Some(0.125)),
            TuningRule::TyreusLuybenPi => (1.0 / 3.2, Some(2.2), None),
            TuningRule::TyreusLuyben => (1.0 / 2.2, Some(2.2), Some(1.0 / 6.3)),
            TuningRule::Pessen => (0.7, Some(0.4), Some(0.15)),
            TuningRule::SomeOvershoot => (1.0 / 3.0, Some(0.5), Some(1.0 / 3.0)),
            TuningRule::NoOvershoot => (0.2, Some(0.5), Some(1.0 / 3.0)),
        }
    }

    /// The gains for ultimate gain `ku` and period `pu` (s), both positive and finite.
    pub fn gains(self, ku: f64, pu: f64) -> Result<Gains, ControlError> {
        if !(ku.is_finite() && ku > 0.0) {
            return Err(ControlError::InvalidParameter {
                name: "ku",
                value: ku,
                why: "the ultimate gain must be positive and finite",
            });
        }
        if !(pu.is_finite() && pu > 0.0) {
            return Err(ControlError::InvalidParameter {
                name: "pu",
                value: pu,
                why: "the ultimate period must be positive and finite",
            });
        }
        let (a, ti, td) = self.coefficients();
        let kp = a * ku;
        Ok(Gains {
            kp,
            ki: ti.map_or(0.0, |t| kp / (t * pu)),
            kd: td.map_or(0.0, |t| kp * t * pu),
        })
    }

    /// The CLI name (`zn`, `zn-pi`, `zn-p`, `tyreus-luyben`, `tyreus-luyben-pi`, `pessen`,
    /// `some-overshoot`, `no-overshoot`).
    pub fn name(self) -> &'static str {
        match self {
            TuningRule::ZnP => "zn-p",
            TuningRule::ZnPi => "zn-pi",
            TuningRule::ZnPid => "zn",
            TuningRule::TyreusLuybenPi => "tyreus-luyben-pi",
            TuningRule::TyreusLuyben => "tyreus-luyben",
            TuningRule::Pessen => "pessen",
            TuningRule::SomeOvershoot => "some-overshoot",
            TuningRule::NoOvershoot => "no-overshoot",
        }
    }

    /// Parse a CLI name (see [`TuningRule::name`]).
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.name() == s)
    }
}
