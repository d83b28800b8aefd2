//! Shared helpers of the control tests: the reference models
//! (`tests/data/reference/closedloop/*.json`: model-file shape plus a `note` key, which the
//! loader ignores) and the python-control anchor plant of `tests/data/reference/README.md`.
#![allow(dead_code, clippy::unwrap_used)]

use softpid::control::{Poly, Tf};
use softpid::ident::Model;

/// Path of a reference closed-loop model.
pub fn closedloop_path(name: &str) -> String {
    format!(
        "{}/tests/data/reference/closedloop/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// Load and validate a reference model (unknown keys such as `note` are ignored).
pub fn load_model(name: &str) -> Model {
    let text = std::fs::read_to_string(closedloop_path(name)).unwrap();
    let m: Model = serde_json::from_str(&text).unwrap();
    m.validate().unwrap();
    m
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
