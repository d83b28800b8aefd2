//! An identified [`Model`] used as a plant: A(q⁻¹) δy = B(q⁻¹) δu + C(q⁻¹) e about an
//! operating point.
//!
//! Models of the finger are identified on detrended data, so they describe deviations
//! δu = u − u₀ and δy = y − y₀ from an operating point (u₀ in actuation units, y₀ = ΔR in cm).
//! The plant keeps the last inputs and outputs and evaluates the difference equation
//!
//! δy_k = Σ_{j=0}^{nb−1} b_j δu_{k−nk−j} − Σ_{i=1}^{na} a_i δy_{k−i} + e_k + Σ_{i=1}^{nc} c_i e_{k−i},
//!
//! with e_k ~ N(0, σ²) from a seeded ChaCha8 generator when innovations are enabled (σ = 0:
//! the deterministic part only). Timing is that of the finger (docs/architecture.md §3): [`Plant::measure`]
//! returns y_k = y₀ + δy_k, then [`Plant::advance`] takes u_k, held until t_{k+1}, and computes
//! y_{k+1}. The model must therefore be strictly proper (nk ≥ 1), and `advance` must be called
//! with the model's own sample time. The plant starts at rest: δu, δy and e are zero before
//! t₀ (so y₀ is measured first, plus e₀ when noisy).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::ident::Model;
use crate::plant::{Plant, PlantError};

/// Errors building a [`ModelPlant`].
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ModelPlantError {
    /// The model has direct feedthrough (nk = 0): y_k would depend on u_k.
    #[error(
        "the model has nk = 0 (direct feedthrough): as a plant under zero-order hold it needs nk ≥ 1 (docs/architecture.md §3)"
    )]
    DirectFeedthrough,
    /// The model itself is invalid.
    #[error("invalid model: {0}")]
    Model(#[from] crate::ident::ModelError),
    /// The operating point or the noise level is not a finite number (σ must be ≥ 0).
    #[error("`{name}` = {value} is not valid for a model plant")]
    BadParameter {
        /// `u0`, `y0` or `noise_std`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
}

/// An identified model as a [`Plant`] (see the module header).
#[derive(Debug, Clone)]
pub struct ModelPlant {
    /// a₁ … a_na.
    a: Vec<f64>,
    /// Coefficients of δu_{k−1}, δu_{k−2}, … (the delay folded in: leading zeros for nk > 1).
    b: Vec<f64>,
    /// c₁ … c_nc.
    c: Vec<f64>,
    /// δu_{k−1}, δu_{k−2}, … (most recent first).
    du: Vec<f64>,
    /// δy_k, δy_{k−1}, … (most recent first).
    dy: Vec<f64>,
    /// e_k, e_{k−1}, … (most recent first).
    e: Vec<f64>,
    u0: f64,
    y0: f64,
    ts: f64,
    t: f64,
    noise: Option<(ChaCha8Rng, Normal<f64>)>,
}

impl ModelPlant {
    /// The model at rest at the operating point (u0, y0), without innovations.
    ///
    /// ```
    /// use softpid::ident::{Model, Structure};
    /// use softpid::plant::Plant;
    /// use softpid::sim::ModelPlant;
    /// // y_{k+1} = 0.9 y_k + 0.1 u_k about (u0, y0) = (27.5, 1.2).
    /// let m = Model::from_polynomials(Structure::Arx, 0.01, 1, vec![1.0, -0.9], vec![0.1], vec![1.0]).unwrap();
    /// let mut p = ModelPlant::new(&m, 27.5, 1.2).unwrap();
    /// let mut ch = Vec::new();
    /// assert_eq!(p.measure(&mut ch), 1.2);
    /// p.advance(28.5, 0.01).unwrap();
    /// assert!((p.measure(&mut ch) - 1.3).abs() < 1e-12);
    /// ```
    pub fn new(model: &Model, u0: f64, y0: f64) -> Result<Self, ModelPlantError> {
        Self::with_noise(model, u0, y0, 0.0, 0)
    }

    /// The model at rest at (u0, y0) with innovations e_k ~ N(0, `noise_std`²) drawn from a
    /// ChaCha8 generator seeded with `seed` (`noise_std` = 0: none). `noise_std` is in cm;
    /// `model.noise_variance.sqrt()` is the identified value.
    pub fn with_noise(
        model: &Model,
        u0: f64,
        y0: f64,
        noise_std: f64,
        seed: u64,
    ) -> Result<Self, ModelPlantError> {
        model.validate()?;
        if model.nk == 0 {
            return Err(ModelPlantError::DirectFeedthrough);
        }
        for (name, value) in [("u0", u0), ("y0", y0)] {
            if !value.is_finite() {
                return Err(ModelPlantError::BadParameter { name, value });
            }
        }
        if !(noise_std.is_finite() && noise_std >= 0.0) {
            return Err(ModelPlantError::BadParameter {
                name: "noise_std",
                value: noise_std,
            });
        }
        let noise = if noise_std > 0.0 {
            let normal =
                Normal::new(0.0, noise_std).map_err(|_| ModelPlantError::BadParameter {
                    name: "noise_std",
                    value: noise_std,
                })?;
            Some((ChaCha8Rng::seed_from_u64(seed), normal))
        } else {
            None
        };
        let mut b = vec![0.0; model.nk - 1];
        b.extend_from_slice(&model.b);
        let a = model.a[1..].to_vec();
        let c = model.c[1..].to_vec();
        let mut p = Self {
            du: vec![0.0; b.len()],
            dy: vec![0.0; a.len() + 1],
            e: vec![0.0; c.len() + 1],
            a,
            b,
            c,
            u0,
            y0,
            ts: model.ts,
            t: 0.0,
            noise,
        };
        p.e[0] = p.draw();
        p.dy[0] = p.e[0];
        Ok(p)
    }

    fn draw(&mut self) -> f64 {
        match &mut self.noise {
            Some((rng, normal)) => normal.sample(rng),
            None => 0.0,
        }
    }

    /// The current output y_k = y₀ + δy_k (innovations included).
    pub fn output(&self) -> f64 {
        self.y0 + self.dy[0]
    }

    /// The operating point (u₀, y₀).
    pub fn operating_point(&self) -> (f64, f64) {
        (self.u0, self.y0)
    }

    /// The model's sample time in s.
    pub fn ts(&self) -> f64 {
        self.ts
    }
}

/// Shift `v` one place towards older samples and put `x` in front.
fn push_front(v: &mut [f64], x: f64) {
    if v.is_empty() {
        return;
    }
    v.copy_within(..v.len() - 1, 1);
    v[0] = x;
}

impl Plant for ModelPlant {
    fn channel_names(&self) -> Vec<String> {
        Vec::new()
    }

    fn measure(&mut self, channels: &mut Vec<f64>) -> f64 {
        channels.clear();
        self.output()
    }

    /// Errors: [`PlantError::BadInput`] for a non-finite u, or with the offending `ts` when it
    /// differs from the model's sample time (relative 1e-9); [`PlantError::Diverged`] when the
    /// output leaves the finite range.
    fn advance(&mut self, u: f64, ts: f64) -> Result<(), PlantError> {
        if !u.is_finite() {
            return Err(PlantError::BadInput(u));
        }
        if !(ts.is_finite() && (ts - self.ts).abs() <= 1e-9 * self.ts) {
            return Err(PlantError::BadInput(ts));
        }
        push_front(&mut self.du, u - self.u0);
        let e_next = self.draw();
        push_front(&mut self.e, e_next);
        // dy currently holds δy_k, δy_{k−1}, …: compute δy_{k+1}.
        let mut acc = 0.0;
        for (bj, du) in self.b.iter().zip(&self.du) {
            acc += bj * du;
        }
        for (ai, dy) in self.a.iter().zip(&self.dy) {
            acc -= ai * dy;
        }
        acc += self.e[0];
        for (ci, e) in self.c.iter().zip(&self.e[1..]) {
            acc += ci * e;
        }
        push_front(&mut self.dy, acc);
        self.t += ts;
        if !acc.is_finite() {
            return Err(PlantError::Diverged { t: self.t });
        }
        Ok(())
    }

    fn time(&self) -> f64 {
        self.t
    }
}
