//! Robust check: one controller against a set of models — the other candidate models of
//! the order table and draws from the identified parameter covariance — reported as the
//! fraction of closed loops that are stable and the worst Ms (∞ → `None` as soon as one
//! loop is unstable or marginal).
//!
//! Draws: θ = [a₁ … a_na, b₀ … b_{nb−1}] (the order of the model file), θᵢ ~ N(θ̂, Σ) with
//! Σ = L·Lᵀ (Cholesky), standard normals from a seeded ChaCha8 generator, so the same seed
//! gives the same set. A covariance that also covers c (size na + nb + nc) is accepted; its
//! c block is ignored (G does not depend on C).

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::ControlError;
use super::margins::max_sensitivity;
use super::pid::Pid;
use super::tf::Tf;
use crate::ident::Model;
use crate::poly::roots::is_schur_stable;

/// Outcome of [`robust_check`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobustReport {
    /// Number of models.
    pub n_models: usize,
    /// Number with a stable closed loop.
    pub n_stable: usize,
    /// n_stable / n_models.
    pub fraction_stable: f64,
    /// Largest Ms over the set; `None` if any loop is unstable (Ms = ∞ or meaningless).
    pub worst_ms: Option<f64>,
}

/// Closed-loop stability and Ms of `pid` on every plant.
pub fn robust_check(pid: &Pid, plants: &[Tf]) -> Result<RobustReport, ControlError> {
    let c = pid.tf()?;
    let mut n_stable = 0;
    let mut worst: Option<f64> = Some(0.0);
    for p in plants {
        let l = c.series(p)?;
        if is_schur_stable(&(l.den() + l.num())) {
            n_stable += 1;
            let ms = max_sensitivity(l.num(), l.den())?.map(|m| m.0);
            worst = match (worst, ms) {
                (Some(w), Some(m)) => Some(w.max(m)),
                _ => None,
            };
        } else {
            worst = None;
        }
    }
    Ok(RobustReport {
        n_models: plants.len(),
        n_stable,
        fraction_stable: if plants.is_empty() {
            0.0
        } else {
            n_stable as f64 / plants.len() as f64
        },
        worst_ms: worst,
    })
}

/// `n` plants with parameters drawn from N(θ̂, Σ), seeded.
pub fn draw_models(
    model: &Model,
    cov: &DMatrix<f64>,
    n: usize,
    seed: u64,
) -> Result<Vec<Tf>, ControlError> {
    model.validate()?;
    let na = model.na();
    let nb = model.nb();
    let d = na + nb;
    if cov.nrows() != cov.ncols() || cov.nrows() < d || !cov.iter().all(|v| v.is_finite()) {
        return Err(ControlError::InvalidParameter {
            name: "covariance",
            value: cov.nrows() as f64,
            why: "must be a finite square matrix of size na + nb (or na + nb + nc)",
        });
    }
    let sigma = cov.view((0, 0), (d, d)).into_owned();
    let l = nalgebra::Cholesky::new(sigma)
        .ok_or(ControlError::InvalidParameter {
            name: "covariance",
            value: d as f64,
            why: "must be symmetric positive definite",
        })?
        .l();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let z = DVector::from_fn(d, |_, _| StandardNormal.sample(&mut rng));
        let dz = &l * z;
        let mut a = model.a.clone();
        let mut b = model.b.clone();
        for i in 0..na {
            a[i + 1] += dz[i];
        }
        for j in 0..nb {
            b[j] += dz[na + j];
        }
        out.push(Tf::from_q_inv(&b, &a, model.nk, model.ts)?);
    }
    Ok(out)
}
