//! The one error type of the identification module, [`IdentError`].
//!
//! Every variant carries the numbers that explain it (orders, rows, sample counts), so a front
//! end can print one clear sentence. Numerical trouble (rank deficiency, no excitation) is an
//! error value, never a NaN hidden in a model.

use thiserror::Error;

use super::model::ModelError;
use crate::poly::PolyError;

/// Everything that can go wrong while estimating or validating a model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum IdentError {
    /// The estimation window is too short for the orders asked for.
    #[error(
        "not enough samples: the model needs at least {needed} rows in the window, found {found}"
    )]
    NotEnoughSamples {
        /// Rows needed (parameters + the rows consumed by the lags + 1).
        needed: usize,
        /// Rows in the window.
        found: usize,
    },
    /// More free parameters than prediction errors to fit them.
    #[error("{params} parameters cannot be estimated from {samples} prediction errors")]
    TooManyParameters {
        /// Number of parameters (including estimated initial states).
        params: usize,
        /// Number of prediction errors in the window.
        samples: usize,
    },
    /// The input does not excite the dynamics enough for the order (constant or too simple).
    #[error(
        "the input on rows {start}..{end} is persistently exciting of order {found} only; \
         a model with nb = {nb} needs order {needed} (is the input constant?)"
    )]
    NotExciting {
        /// Number of B coefficients asked for.
        nb: usize,
        /// Excitation order needed.
        needed: usize,
        /// Excitation order found in the window.
        found: usize,
        /// First row of the window.
        start: usize,
        /// One past the last row of the window.
        end: usize,
    },
    /// The regression matrix is rank deficient (e.g. a constant output).
    #[error(
        "the regression for na = {na}, nb = {nb}, nk = {nk} has numerical rank {rank} of {params}: \
         the data do not determine the parameters"
    )]
    RankDeficient {
        /// Order of A.
        na: usize,
        /// Number of B coefficients.
        nb: usize,
        /// Delay.
        nk: usize,
        /// Numerical rank found.
        rank: usize,
        /// Number of parameters.
        params: usize,
    },
    /// A signal holds NaN or an infinity.
    #[error("`{signal}` row {row}: value is not a finite number")]
    NotFinite {
        /// `u` or `y`.
        signal: &'static str,
        /// Zero-based row in the dataset.
        row: usize,
    },
    /// A polynomial order outside the supported range.
    #[error("{what} = {value} is outside the supported range {min}..={max}")]
    InvalidOrder {
        /// `na`, `nb`, `nc`, `nk` or `n`.
        what: &'static str,
        /// The value asked for.
        value: usize,
        /// Smallest allowed.
        min: usize,
        /// Largest allowed.
        max: usize,
    },
    /// A row range that does not fit the dataset.
    #[error("row range {start}..{end} does not fit a dataset of {len} rows")]
    BadRange {
        /// First row.
        start: usize,
        /// One past the last row.
        end: usize,
        /// Rows in the dataset.
        len: usize,
    },
    /// A dataset and a model (or two datasets) disagree on the sample time.
    #[error("sample time mismatch: {expected} s expected, found {found} s")]
    SampleTimeMismatch {
        /// The sample time expected.
        expected: f64,
        /// The sample time found.
        found: f64,
    },
    /// The estimate could not be turned into a valid model.
    #[error("the estimate is not a valid model: {0}")]
    Model(#[from] ModelError),
    /// A numerical step failed (singular matrix, root finder without convergence).
    #[error("numerical failure in {0}")]
    Numerical(&'static str),
    /// An order table was asked for with nothing to do.
    #[error("the order table needs at least one order and one trial")]
    EmptyTable,
    /// Generating or loading one trial of an order table failed.
    #[error("trial {index}: {msg}")]
    Trial {
        /// Zero-based trial index.
        index: usize,
        /// What went wrong.
        msg: String,
    },
}

impl From<PolyError> for IdentError {
    /// A root-finding failure is a numerical failure of the step that needed the roots.
    fn from(e: PolyError) -> Self {
        IdentError::Numerical(match e {
            PolyError::NotFinite => "polynomial roots (non-finite coefficient)",
            PolyError::ZeroPolynomial => "polynomial roots (zero polynomial)",
            PolyError::NotConverged { .. } => "polynomial roots (no convergence)",
        })
    }
}
