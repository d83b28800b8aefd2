//! System identification: ARX and ARMAX models in the q⁻¹ convention of DESIGN.md §3.
//!
//! A(q⁻¹) y(t) = B(q⁻¹) u(t) + C(q⁻¹) e(t) with A = 1 + a₁q⁻¹ + … + a_na q⁻ⁿᵃ,
//! B = q⁻ⁿᵏ (b₀ + b₁q⁻¹ + … + b_{nb−1} q⁻⁽ⁿᵇ⁻¹⁾), C = 1 + c₁q⁻¹ + … + c_nc q⁻ⁿᶜ (C = 1 for ARX);
//! orders as MATLAB `armax(data, [na nb nc nk])`; `ts` in s.

mod model;

pub use model::{Model, ModelError, Structure};
