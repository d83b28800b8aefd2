//! Estimation windows: row ranges, detrending, finiteness and excitation checks.
//!
//! A window is the dataset rows `start..end` (0-based, end exclusive; by default the rows after
//! the dataset's warm-up). Detrending removes the window means u₀, y₀ of `u` and `y`; the model
//! then relates deviations and records the means ([`Offsets`]). Validation windows reuse the
//! estimation means, so both see the same operating point.
//!
//! Persistent excitation: the input is persistently exciting of order m on the window when the
//! m×m Toeplitz matrix of its sample autocovariances (mean removed) is nonsingular, judged by
//! λ_min/λ_max > [`PE_RCOND`]. A model with nb B-coefficients needs order ≥ nb; a constant
//! input has order 0.

use std::ops::Range;

use nalgebra::{DMatrix, SymmetricEigen};

use super::IdentError;
use super::model::Offsets;
use crate::experiment::Dataset;

/// Relative eigenvalue threshold of the excitation test.
pub const PE_RCOND: f64 = 1e-9;

/// Largest order supported for na, nb and nc.
pub const MAX_ORDER: usize = 10;

/// Largest delay supported.
pub const MAX_DELAY: usize = 100;

/// Options shared by every estimator.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Dataset rows used for estimation (0-based, end exclusive); `None` = the rows after the
    /// dataset's warm-up.
    pub range: Option<Range<usize>>,
    /// Remove the window means of `u` and `y` before estimating.
    pub detrend: bool,
    /// Iteration cap of the prediction-error optimiser (ARMAX).
    pub max_iterations: usize,
    /// Relative tolerance on the expected loss improvement of a Gauss–Newton step (ARMAX).
    pub tolerance: f64,
    /// ARMAX: maximise the exact Gaussian likelihood (with the ln det term of the initial
    /// states) after the conditional one; `false` stops at the conditional likelihood (faster
    /// at high orders, ĉ slightly biased towards the unit circle when a C root is near it).
    pub exact: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            range: None,
            detrend: false,
            max_iterations: 100,
            tolerance: 1e-7,
            exact: true,
        }
    }
}

/// How the rows of a dataset outside the warm-up are split (used by the order table and CLI).
pub fn default_range(ds: &Dataset) -> Range<usize> {
    ds.warmup.min(ds.len())..ds.len()
}

/// One window of data, possibly detrended.
#[derive(Debug, Clone)]
pub(crate) struct Window {
    pub start: usize,
    pub end: usize,
    pub u: Vec<f64>,
    pub y: Vec<f64>,
    pub offsets: Option<Offsets>,
}

/// Cut `range` out of `ds`, check finiteness, and remove `offsets` (given) or the window means
/// (when `detrend`).
pub(crate) fn window(
    ds: &Dataset,
    range: Option<Range<usize>>,
    detrend: bool,
    offsets: Option<Offsets>,
) -> Result<Window, IdentError> {
    let len = ds.u.len().min(ds.y.len());
    let r = range.unwrap_or_else(|| default_range(ds));
    if r.start >= r.end || r.end > len {
        return Err(IdentError::BadRange {
            start: r.start,
            end: r.end,
            len,
        });
    }
    for (signal, col) in [("u", &ds.u), ("y", &ds.y)] {
        if let Some(k) = col[r.clone()].iter().position(|v| !v.is_finite()) {
            return Err(IdentError::NotFinite {
                signal,
                row: r.start + k,
            });
        }
    }
    let mut u = ds.u[r.clone()].to_vec();
    let mut y = ds.y[r.clone()].to_vec();
    let offsets = match (offsets, detrend) {
        (Some(o), _) => Some(o),
        (None, true) => Some(Offsets {
            u: mean(&u),
            y: mean(&y),
        }),
        (None, false) => None,
    };
    if let Some(o) = offsets {
        u.iter_mut().for_each(|v| *v -= o.u);
        y.iter_mut().for_each(|v| *v -= o.y);
    }
    Ok(Window {
        start: r.start,
        end: r.end,
        u,
        y,
        offsets,
    })
}

pub(crate) fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// Check a polynomial order against `min..=max`.
pub(crate) fn check_order(
    what: &'static str,
    value: usize,
    min: usize,
    max: usize,
) -> Result<(), IdentError> {
    if value < min || value > max {
        Err(IdentError::InvalidOrder {
            what,
            value,
            min,
            max,
        })
    } else {
        Ok(())
    }
}

/// The order (≤ `max`) up to which `u` is persistently exciting (see the module header).
pub fn excitation_order(u: &[f64], max: usize) -> usize {
    let n = u.len();
    if n < 2 || max == 0 {
        return 0;
    }
    let m = mean(u);
    let d: Vec<f64> = u.iter().map(|v| v - m).collect();
    let scale = u.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-300);
    let max = max.min(n - 1);
    let r: Vec<f64> = (0..max)
        .map(|k| {
            d[k..]
                .iter()
                .zip(&d[..n - k])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / n as f64
        })
        .collect();
    if r[0] <= (1e-12 * scale).powi(2) {
        return 0;
    }
    let ok = |order: usize| {
        let t = DMatrix::from_fn(order, order, |i, j| r[i.abs_diff(j)]);
        let ev = SymmetricEigen::new(t).eigenvalues;
        let lo = ev.iter().fold(f64::INFINITY, |a, &v| a.min(v));
        let hi = ev.iter().fold(0.0f64, |a, &v| a.max(v));
        hi > 0.0 && lo / hi > PE_RCOND
    };
    if ok(max) {
        return max;
    }
    (1..max).rev().find(|&o| ok(o)).unwrap_or(0)
}

/// Fail with [`IdentError::NotExciting`] when `u` is not persistently exciting of order `nb`.
pub(crate) fn check_excitation(w: &Window, nb: usize) -> Result<(), IdentError> {
    let found = excitation_order(&w.u, nb);
    if found < nb {
        return Err(IdentError::NotExciting {
            nb,
            needed: nb,
            found,
            start: w.start,
            end: w.end,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn constant_input_has_excitation_order_zero() {
        assert_eq!(excitation_order(&[27.5; 100], 4), 0);
    }

    #[test]
    fn sine_input_has_excitation_order_two() {
        let u: Vec<f64> = (0..4000).map(|k| (0.3 * k as f64).sin()).collect();
        assert_eq!(excitation_order(&u, 2), 2);
    }

    #[test]
    fn window_reports_the_dataset_row_of_a_nan() {
        let mut ds = Dataset::new(0.01, vec![1.0; 10], vec![0.0; 10]).unwrap();
        ds.y[7] = f64::NAN;
        let e = window(&ds, Some(2..10), false, None).unwrap_err();
        assert_eq!(
            e,
            IdentError::NotFinite {
                signal: "y",
                row: 7
            }
        );
    }
}
