//! System identification: ARX and ARMAX models in the q⁻¹ convention of docs/architecture.md §3.
//!
//! A(q⁻¹) y(t) = B(q⁻¹) u(t) + C(q⁻¹) e(t) with A = 1 + a₁q⁻¹ + … + a_na q⁻ⁿᵃ,
//! B = q⁻ⁿᵏ (b₀ + b₁q⁻¹ + … + b_{nb−1} q⁻⁽ⁿᵇ⁻¹⁾), C = 1 + c₁q⁻¹ + … + c_nc q⁻ⁿᶜ (C = 1 for ARX);
//! orders as MATLAB `armax(data, [na nb nc nk])`; `ts` in s, `u` in actuation units, `y` in cm.
//!
//! * [`ArxSpec`] — least squares by QR; [`ArmaxSpec`] — prediction error (Levenberg–Marquardt).
//! * [`delay`] — the input delay from data (as MATLAB `delayest`).
//! * [`criteria`] — one-step RMSE, AIC, BIC, FPE and simulation fit %.
//! * [`order_table`] — orders × trials in parallel, per-order diagnostics, a recommendation.
//! * [`validation`] — poles/zeros with confidence, cancellations, frequency response,
//!   residual whiteness and input–residual independence.

mod armax;
mod arx;
pub mod criteria;
mod data;
pub mod delay;
mod error;
mod model;
pub mod order_table;
mod structured;
pub mod validation;

pub use armax::ArmaxSpec;
pub use arx::ArxSpec;
pub use data::{FitOptions, MAX_DELAY, MAX_ORDER, PE_RCOND, default_range, excitation_order};
pub use error::IdentError;
pub use model::{EstimationInfo, Model, ModelError, ModelStd, Offsets, Structure};
