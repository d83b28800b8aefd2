//! The identified [`Model`]: polynomial coefficients in q⁻¹ plus the statistics of the fit.
//!
//! `a = [1, a₁, …, a_na]`, `b = [b₀, …, b_{nb−1}]` (the delay `nk` is separate),
//! `c = [1, c₁, …, c_nc]`. The model file format of DESIGN.md §5 is this struct's JSON:
//! `{"structure":"armax","ts":0.01,"nk":0,"a":[1,…],"b":[…],"c":[1,…]}`.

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
    /// `[1, c₁, …, c_nc]` (`[1]` for ARX).
    pub c: Vec<f64>,
    /// Innovation variance λ = E e².
    #[serde(default)]
    pub noise_variance: f64,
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
        Ok(())
    }

    /// Order of A.
    pub fn na(&self) -> usize {
        self.a.len() - 1
    }

    /// Number of B coefficients.
    pub fn nb(&self) -> usize {
        self.b.len()
    }

    /// Order of C.
    pub fn nc(&self) -> usize {
        self.c.len() - 1
    }
}
