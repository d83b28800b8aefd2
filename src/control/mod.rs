//! Controller design: polynomials, discrete transfer functions, the PID controller, root
//! locus, the exact ultimate point, tuning rules, loop analysis and the optimising tuner.
//!
//! Conventions (docs/architecture.md §3):
//!
//! * Models are stored in q⁻¹ (`A y = q⁻ⁿᵏ B u + C e`); everything here works with
//!   polynomials in z (see [`crate::poly`] for the coefficient ordering and the conversions).
//! * Sample time `ts` in s; frequencies ω in rad/s, so z = e^{jω·ts}; periods in s.
//! * PID, parallel form: C(z) = kp + ki·Ts/(z−1) + kd·(z−1)/Ts (forward Euler as written;
//!   other discretisations selectable), optional extra integrator Ts/(z−1) for zero ramp
//!   error. The same [`Pid`] object yields C(z) and runs as the difference equation.
//! * Timing: u_k is computed from y_k and r_k and held until t_{k+1}; the loop analysed is
//!   exactly L(z) = C(z)·G(z) with G(z) the model as stored, negative unity feedback.
//! * Root locus: closed-loop poles of 1 + K·L(z) = 0, K > 0 one chosen gain; the ultimate
//!   gain ku is the smallest K > 0 putting a pole on |z| = 1, Pu = 2π·ts/ωu.
//!
//! The numerics never loop without a cap: root finding reports non-convergence as an error.

pub mod analysis;
pub mod design;
pub mod feedforward;
pub mod margins;
pub mod migo;
pub mod optimise;
pub mod pid;
pub mod response;
pub mod rlocus;
pub mod robust;
pub mod tf;
pub mod tuning;
pub mod ultimate;
pub mod unitcircle;

pub use crate::poly::{C64, Poly};
pub use analysis::{ClosedLoopPole, ErrorConstants, LoopAnalysis};
pub use feedforward::{FeedForward, InverseMap};
pub use margins::Margins;
pub use pid::{AntiWindup, Derivative, Integrator, Pid, PidConfig};
pub use rlocus::{LocusGain, LocusProblem, RootLocus};
pub use tf::Tf;
pub use tuning::{Gains, TuningRule};
pub use ultimate::{Crossing, UltimatePoint};

use thiserror::Error;

/// Errors of the control layer, with the data that explains them.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ControlError {
    /// A polynomial root finder did not converge within its iteration cap.
    #[error("polynomial root finding did not converge (degree {degree})")]
    RootsNotConverged {
        /// Degree of the polynomial.
        degree: usize,
    },
    /// A static map could not be evaluated for the feed-forward.
    #[error("{0}")]
    Map(String),
    /// A polynomial or transfer function has a non-finite coefficient.
    #[error("`{what}` contains a coefficient that is not a finite number")]
    NotFinite {
        /// Which object.
        what: &'static str,
    },
    /// A denominator is the zero polynomial.
    #[error("the denominator of a transfer function is zero")]
    ZeroDenominator,
    /// The sample time is not a positive finite number.
    #[error("the sample time must be a positive finite number of seconds, found {0}")]
    BadSampleTime(f64),
    /// Two transfer functions with different sample times were combined.
    #[error("sample times differ: {0} s and {1} s")]
    SampleTimeMismatch(f64, f64),
    /// A transfer function has more zeros than poles where a causal one is needed.
    #[error("`{what}` is improper (numerator degree {num} > denominator degree {den})")]
    Improper {
        /// Which object.
        what: &'static str,
        /// Numerator degree.
        num: usize,
        /// Denominator degree.
        den: usize,
    },
    /// The forward-difference derivative is non-causal without the extra integrator.
    #[error(
        "the forward-difference derivative kd·(z−1)/Ts is improper on its own; use it only with the extra integrator, or choose the backward or filtered derivative"
    )]
    ImproperController,
    /// A gain or parameter is not finite or out of its range.
    #[error("`{name}` = {value} is invalid: {why}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Value given.
        value: f64,
        /// What it must satisfy.
        why: &'static str,
    },
    /// The model behind a transfer function is invalid.
    #[error("invalid model: {0}")]
    Model(#[from] crate::ident::ModelError),
    /// A closed-loop simulation with a direct-feedthrough plant would be an algebraic loop.
    #[error(
        "the plant has direct feedthrough (nk = 0): the loop u_k = C(r_k − y_k), y_k = G u_k is algebraic; models of the finger have nk ≥ 1 (docs/architecture.md §3)"
    )]
    AlgebraicLoop,
}

impl From<crate::poly::PolyError> for ControlError {
    /// The polynomial layer's errors in this layer's words (same messages as before the
    /// polynomial module moved to `crate::poly`).
    fn from(e: crate::poly::PolyError) -> Self {
        use crate::poly::PolyError;
        match e {
            PolyError::NotFinite => ControlError::NotFinite { what: "polynomial" },
            PolyError::ZeroPolynomial => ControlError::ZeroDenominator,
            PolyError::NotConverged { degree } => ControlError::RootsNotConverged { degree },
        }
    }
}
