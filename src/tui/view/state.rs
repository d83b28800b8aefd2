//! View-only state of the terminal UI: what drawing needs and the app's state does not hold —
//! whether the help overlay is open, and the ζ/ωn grid the Tune view draws under the root
//! locus (curves of constant damping ratio and natural frequency in the z-plane,
//! docs/architecture.md §3.9), computed once. The GUI keeps its own view state in
//! `gui::ViewState`.

use std::sync::LazyLock;

use crate::app::geometry::zeta_wn_grid;

/// Drawing-only state owned by the terminal UI (the event loop holds one; the `&App` widget
/// uses [`ViewState::shared`]).
#[derive(Debug, Clone)]
pub struct ViewState {
    /// The help overlay is open (it takes the keys until closed).
    pub help: bool,
    /// The z-plane's ζ/ωn grid: polylines of (re, im) points.
    pub(super) zeta_grid: Vec<Vec<(f64, f64)>>,
}

impl ViewState {
    /// The view state of a fresh screen (computes the ζ/ωn grid).
    pub fn new() -> Self {
        Self {
            help: false,
            zeta_grid: zeta_wn_grid(),
        }
    }

    /// One view state shared by every caller without its own (computed on first use).
    pub fn shared() -> &'static Self {
        static SHARED: LazyLock<ViewState> = LazyLock::new(ViewState::new);
        &SHARED
    }
}

impl Default for ViewState {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shared_grid_is_the_z_plane_grid_inside_the_unit_disc() {
        let g = &ViewState::shared().zeta_grid;
        assert_eq!(g, &zeta_wn_grid());
        assert!(!g.is_empty());
        for p in g.iter().flatten() {
            assert!(p.0.hypot(p.1) <= 1.0 + 1e-12, "{p:?}");
        }
    }
}
