//! Shared helpers of the control tests: the reference models (located and loaded by
//! `tests/common`) and the python-control anchor plant of `tests/data/reference/README.md`.
#![allow(dead_code, clippy::unwrap_used)]

use softpid::control::{Poly, Tf};
use softpid::ident::Model;

#[path = "../common/mod.rs"]
mod common;

/// Path of a reference closed-loop model ([`common::closedloop`]).
pub fn closedloop_path(name: &str) -> String {
    common::closedloop(name).display().to_string()
}

/// Load and validate a reference model (unknown keys such as `note` are ignored).
pub fn load_model(name: &str) -> Model {
    common::closedloop_model(name)
}

/// The anchor plant G(z) = (0.9536e-3 q⁻¹ − 0.1331e-3 q⁻²)/(1 − 1.8962q⁻¹ + 0.9734q⁻²).
pub fn anchor_plant() -> Tf {
    Tf::new(
        Poly::from_descending(&[0.9536e-3, -0.1331e-3]),
        Poly::from_descending(&[1.0, -1.8962, 0.9734]),
        0.01,
    )
    .unwrap()
}

/// Relative difference.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}
