//! Input delay nk from data, as MATLAB `delayest`: fit ARX(na, nb, nk) by least squares for
//! every nk in `nk_min..=nk_max` on one common set of rows (t ≥ max(na, nk_max + nb − 1), so
//! the losses compare like with like) and take the nk with the smallest loss (on a tie to
//! 1e-10 of the output power, the largest such nk: a smaller delay with a zero leading
//! coefficient fits as well). Rank-deficient candidates are solved by minimum-norm SVD. Defaults na = nb = 2, nk = 0..=10 as in MATLAB.

use std::ops::Range;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::IdentError;
use super::arx::lstsq;
use super::data::{self, MAX_DELAY, MAX_ORDER};
use crate::experiment::Dataset;

/// Settings of the delay search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DelayOptions {
    /// Order of A of the test ARX models.
    pub na: usize,
    /// Number of B coefficients of the test ARX models.
    pub nb: usize,
    /// Smallest delay tried (samples).
    pub nk_min: usize,
    /// Largest delay tried (samples).
    pub nk_max: usize,
    /// Dataset rows used; `None` = the rows after the warm-up.
    pub range: Option<Range<usize>>,
    /// Remove the window means first.
    pub detrend: bool,
}

impl Default for DelayOptions {
    fn default() -> Self {
        Self {
            na: 2,
            nb: 2,
            nk_min: 0,
            nk_max: 10,
            range: None,
            detrend: false,
        }
    }
}

/// The delay found and the loss of every candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DelayEstimate {
    /// The delay with the smallest loss (samples).
    pub nk: usize,
    /// `(nk, V)` for every candidate, V = mean squared ARX residual on the common rows.
    pub losses: Vec<(usize, f64)>,
}

/// Estimate the input delay (see the module header).
///
/// ```
/// use softpid::experiment::Dataset;
/// use softpid::ident::delay::{estimate_delay, DelayOptions};
/// let u: Vec<f64> = (0..400).map(|k| if (k * 7919) % 11 < 5 { 1.0 } else { -1.0 }).collect();
/// let mut y = vec![0.0; 400];
/// for t in 3..400 {
///     y[t] = 0.7 * y[t - 1] + u[t - 3];
/// }
/// let d = Dataset::new(0.01, u, y).unwrap();
/// assert_eq!(estimate_delay(&d, &DelayOptions::default()).unwrap().nk, 3);
/// ```
pub fn estimate_delay(ds: &Dataset, opts: &DelayOptions) -> Result<DelayEstimate, IdentError> {
    data::check_order("na", opts.na, 0, MAX_ORDER)?;
    data::check_order("nb", opts.nb, 1, MAX_ORDER)?;
    data::check_order("nk", opts.nk_max, opts.nk_min, MAX_DELAY)?;
    let w = data::window(ds, opts.range.clone(), opts.detrend, None)?;
    data::check_excitation(&w, opts.nb)?;
    let (na, nb) = (opts.na, opts.nb);
    let n0 = na.max(opts.nk_max + nb - 1);
    let len = w.y.len();
    let p = na + nb;
    if len <= n0 + p {
        return Err(IdentError::NotEnoughSamples {
            needed: n0 + p + 1,
            found: len,
        });
    }
    let rows = len - n0;
    let rhs = DVector::from_column_slice(&w.y[n0..]);
    let mut losses = Vec::new();
    for nk in opts.nk_min..=opts.nk_max {
        let phi = DMatrix::from_fn(rows, p, |r, j| {
            let t = r + n0;
            if j < na {
                -w.y[t - 1 - j]
            } else {
                w.u[t - nk - (j - na)]
            }
        });
        let v = match lstsq(phi.clone(), &rhs) {
            Ok(sol) => sol.resid.norm_squared() / rows as f64,
            // Rank deficient (e.g. noise-free data of lower order than the test model): the
            // minimum-norm solution still gives the loss.
            Err(rank) => {
                let sol = phi
                    .clone()
                    .svd(true, true)
                    .solve(&rhs, 1e-12)
                    .map_err(|_| IdentError::RankDeficient {
                        na,
                        nb,
                        nk,
                        rank,
                        params: p,
                    })?;
                (rhs.clone() - &phi * sol).norm_squared() / rows as f64
            }
        };
        losses.push((nk, v));
    }
    // Ties (to 1e-10 of the output power): the largest such delay, since a smaller delay with a
    // zero leading coefficient can reproduce it (noise-free data of low order).
    let vmin = losses.iter().fold(f64::INFINITY, |m, l| m.min(l.1));
    let power = rhs.norm_squared() / rows as f64;
    let tol = 1e-10 * power;
    let best = losses
        .iter()
        .filter(|l| l.1 <= vmin + tol)
        .map(|l| l.0)
        .max()
        .unwrap_or(opts.nk_min);
    Ok(DelayEstimate { nk: best, losses })
}
