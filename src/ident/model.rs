//! The identified [`Model`]: polynomial coefficients in q⁻¹ plus the statistics of the fit.
//!
//! `a = [1, a₁, …, a_na]`, `b = [b₀, …, b_{nb−1}]` (the delay `nk` is separate),
//! `c = [1, c₁, …, c_nc]`. The model file format of docs/architecture.md §5 is this struct's JSON:
//! `{"structure":"armax","ts":0.01,"nk":0,"a":[1,…],"b":[…],"c":[1,…]}`; the statistics of
//! an estimated model (`std`, `covariance`, `loss`, `estimation`) are optional keys, so that
//! minimal file still reads. The parameter vector θ is ordered `[a₁…a_na, b₀…b_{nb−1},
//! c₁…c_nc]` everywhere (covariance rows and columns too).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Model structure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Structure {
    /// A y = B u + e.
    Arx,
    /// A y = B u + C e.
    Armax,
}

impl Structure {
    /// Both structures, in the order the Identify step offers them.
    pub const ALL: [Structure; 2] = [Structure::Arx, Structure::Armax];

    /// Name as written in session files and on the CLI ("arx", "armax").
    pub fn name(self) -> &'static str {
        match self {
            Structure::Arx => "arx",
            Structure::Armax => "armax",
        }
    }
}

/// Errors building a model from coefficients.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// A monic polynomial does not start with 1.
    #[error("`{field}` must start with 1 (monic), found {found}")]
    NotMonic {
        /// `a` or `c`.
        field: &'static str,
        /// The leading coefficient found.
        found: f64,
    },
    /// `b` is empty.
    #[error("`b` needs at least one coefficient")]
    EmptyB,
    /// A coefficient or the sample time is not finite.
    #[error("`{field}` contains a value that is not a finite number")]
    NotFinite {
        /// The field.
        field: &'static str,
    },
    /// The sample time is not positive.
    #[error("`ts` must be a positive number of seconds, found {0}")]
    BadSampleTime(f64),
    /// ARX with a non-trivial C.
    #[error("an ARX model must have c = [1], found {0} coefficients")]
    ArxWithC(usize),
    /// The covariance is not a square matrix of the parameter count, or not finite.
    #[error("`covariance` must be a finite {expected}×{expected} matrix")]
    BadCovariance {
        /// Number of parameters na + nb + nc.
        expected: usize,
    },
}

/// Standard deviations of the coefficients, shaped like `a`, `b`, `c` (0 for the fixed
/// leading 1 of `a` and `c`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelStd {
    /// Standard deviations of `a` (first entry 0).
    pub a: Vec<f64>,
    /// Standard deviations of `b`.
    pub b: Vec<f64>,
    /// Standard deviations of `c` (first entry 0).
    pub c: Vec<f64>,
}

/// Means removed from the data before estimation (the model then relates deviations:
/// A (y − y₀) = B (u − u₀) + C e).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Offsets {
    /// Input mean u₀ (actuation units).
    pub u: f64,
    /// Output mean y₀ (cm).
    pub y: f64,
}

/// How a model was estimated: method, data window, detrending and the optimiser's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstimationInfo {
    /// `"arx-qr"` (least squares by QR) or `"armax-pem"` (prediction error, Levenberg–Marquardt).
    pub method: String,
    /// First dataset row of the estimation window.
    pub start: usize,
    /// One past the last dataset row of the estimation window.
    pub end: usize,
    /// Number of prediction errors in the loss (window length minus the lag rows).
    pub n_errors: usize,
    /// The means removed when the data were detrended, `None` for raw data.
    pub detrend: Option<Offsets>,
    /// Optimiser iterations (0 for ARX, which is solved directly).
    pub iterations: usize,
    /// Whether the optimiser met its tolerance before the iteration cap (always true for ARX).
    pub converged: bool,
}

/// A discrete input–output model A y = B u + C e with its fit statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// ARX or ARMAX.
    pub structure: Structure,
    /// Sample time in s.
    pub ts: f64,
    /// Input delay in samples (0 = direct feedthrough).
    pub nk: usize,
    /// `[1, a₁, …, a_na]`.
    pub a: Vec<f64>,
    /// `[b₀, …, b_{nb−1}]`, applied from q⁻ⁿᵏ.
    pub b: Vec<f64>,
    /// `[1, c₁, …, c_nc]` (`[1]` for ARX). A model file may omit it: C = 1, as MATLAB's
    /// `idpoly(A, B)` assumes.
    #[serde(default = "unit_c")]
    pub c: Vec<f64>,
    /// Innovation variance λ = E e².
    #[serde(default)]
    pub noise_variance: f64,
    /// Standard deviations of the coefficients, when estimated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std: Option<ModelStd>,
    /// Parameter covariance λ·(ΨᵀΨ)⁻¹ in θ order (empty when unknown).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub covariance: Vec<Vec<f64>>,
    /// Loss V = (1/N) Σ ε² on the estimation window, when estimated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loss: Option<f64>,
    /// How the model was estimated, when it was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimation: Option<EstimationInfo>,
}

/// C = 1: the noise polynomial of a model file that gives none.
fn unit_c() -> Vec<f64> {
    vec![1.0]
}

impl Model {
    /// Build a model from its polynomials, checking monic A and C, finiteness and `ts`.
    ///
    /// ```
    /// use softpid::ident::{Model, Structure};
    /// let m = Model::from_polynomials(Structure::Arx, 0.01, 1,
    ///     vec![1.0, -0.9], vec![0.1], vec![1.0]).unwrap();
    /// assert_eq!(m.na(), 1);
    /// ```
    pub fn from_polynomials(
        structure: Structure,
        ts: f64,
        nk: usize,
        a: Vec<f64>,
        b: Vec<f64>,
        c: Vec<f64>,
    ) -> Result<Self, ModelError> {
        let m = Self {
            structure,
            ts,
            nk,
            a,
            b,
            c,
            noise_variance: 0.0,
            std: None,
            covariance: Vec::new(),
            loss: None,
            estimation: None,
        };
        m.validate()?;
        Ok(m)
    }

    /// Check the invariants of a model (used after deserialising a model file too).
    pub fn validate(&self) -> Result<(), ModelError> {
        if !self.ts.is_finite() {
            return Err(ModelError::NotFinite { field: "ts" });
        }
        if self.ts <= 0.0 {
            return Err(ModelError::BadSampleTime(self.ts));
        }
        for (field, p) in [("a", &self.a), ("b", &self.b), ("c", &self.c)] {
            if p.iter().any(|v| !v.is_finite()) {
                return Err(ModelError::NotFinite { field });
            }
        }
        if self.b.is_empty() {
            return Err(ModelError::EmptyB);
        }
        for (field, p) in [("a", &self.a), ("c", &self.c)] {
            let lead = p.first().copied().unwrap_or(0.0);
            if lead != 1.0 {
                return Err(ModelError::NotMonic { field, found: lead });
            }
        }
        if self.structure == Structure::Arx && self.c.len() != 1 {
            return Err(ModelError::ArxWithC(self.c.len()));
        }
        if !self.noise_variance.is_finite() {
            return Err(ModelError::NotFinite {
                field: "noise_variance",
            });
        }
        if !self.covariance.is_empty() {
            let d = self.n_params();
            let ok = self.covariance.len() == d
                && self
                    .covariance
                    .iter()
                    .all(|r| r.len() == d && r.iter().all(|v| v.is_finite()));
            if !ok {
                return Err(ModelError::BadCovariance { expected: d });
            }
        }
        Ok(())
    }

    /// Number of free parameters d = na + nb + nc.
    pub fn n_params(&self) -> usize {
        self.na() + self.nb() + self.nc()
    }

    /// The parameter vector θ = `[a₁…a_na, b₀…b_{nb−1}, c₁…c_nc]`.
    pub fn theta(&self) -> Vec<f64> {
        let mut th = Vec::with_capacity(self.n_params());
        th.extend_from_slice(self.a.get(1..).unwrap_or(&[]));
        th.extend_from_slice(&self.b);
        th.extend_from_slice(self.c.get(1..).unwrap_or(&[]));
        th
    }

    /// The means the model's data were detrended with, if any.
    pub fn offsets(&self) -> Option<Offsets> {
        self.estimation.as_ref().and_then(|e| e.detrend)
    }

    /// Order of A.
    pub fn na(&self) -> usize {
        self.a.len().saturating_sub(1)
    }

    /// Number of B coefficients.
    pub fn nb(&self) -> usize {
        self.b.len()
    }

    /// Order of C.
    pub fn nc(&self) -> usize {
        self.c.len().saturating_sub(1)
    }
}
