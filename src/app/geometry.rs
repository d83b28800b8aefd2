//! Drawing geometry of the finger chain, for the front ends.
//!
//! The chain is planar: the base face centre is the origin, `x` points forward along the
//! finger at rest, `y` up; lengths in cm (real units: the finger's simulation units divided
//! by its world scale, as [`crate::plant::chain::Chain::tip_position`] reports them). The
//! points are those the front ends join with line segments: the base face centre, every
//! joint, and the tip. Pure geometry, no UI types.

use crate::plant::chain::Chain;

/// Points of the chain at joint angles `q` (rad): base face centre, the N joints, the tip,
/// in cm. The last point equals [`Chain::tip_position`].
pub fn chain_points(chain: &Chain, q: &[f64]) -> Vec<(f64, f64)> {
    let s = chain.cm_per_unit;
    let mut phi = chain.base_angle;
    let (s0, c0) = phi.sin_cos();
    let mut x = 0.5 * chain.h * c0;
    let mut y = 0.5 * chain.h * s0;
    let mut pts = Vec::with_capacity(q.len() + 2);
    pts.push((0.0, 0.0));
    pts.push((x * s, y * s));
    for (j, qj) in q.iter().enumerate() {
        phi += qj;
        let len = if j + 1 == chain.n {
            chain.last_len
        } else {
            chain.h
        };
        let (sn, cs) = phi.sin_cos();
        x += len * cs;
        y += len * sn;
        pts.push((x * s, y * s));
    }
    pts
}

/// Bounding box `([x_min, x_max], [y_min, y_max])` of several point lists, padded by 10 %
/// and made square (so the chain is drawn undistorted) with at least 1 cm of extent.
pub fn bounds(sets: &[&[(f64, f64)]]) -> ([f64; 2], [f64; 2]) {
    let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for p in sets.iter().flat_map(|s| s.iter()) {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    let span = (x1 - x0).max(y1 - y0).max(1.0) * 1.1;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    (
        [cx - 0.5 * span, cx + 0.5 * span],
        [cy - 0.5 * span, cy + 0.5 * span],
    )
}

/// The ζ/ωn grid of the z-plane for sample time `ts`: curves of constant damping ratio
/// ζ ∈ {0.2, 0.4, 0.6, 0.8} (upper and lower halves) and of constant natural frequency
/// ωn·ts ∈ {π/5, 2π/5, …, π}, from z = exp(s·ts) with s = ωn(−ζ ± j√(1−ζ²)).
pub fn zeta_wn_grid() -> Vec<Vec<(f64, f64)>> {
    let mut curves = Vec::new();
    for zeta in [0.2f64, 0.4, 0.6, 0.8] {
        let r = zeta / (1.0 - zeta * zeta).sqrt();
        for sign in [1.0, -1.0] {
            curves.push(
                (0..=40)
                    .map(|i| {
                        let th = std::f64::consts::PI * i as f64 / 40.0;
                        let m = (-r * th).exp();
                        (m * th.cos(), sign * m * th.sin())
                    })
                    .collect(),
            );
        }
    }
    for k in 1..=5 {
        let wt = std::f64::consts::PI * k as f64 / 5.0;
        for sign in [1.0, -1.0] {
            curves.push(
                (0..=20)
                    .map(|i| {
                        let zeta = i as f64 / 20.0;
                        let m = (-zeta * wt).exp();
                        let th = wt * (1.0 - zeta * zeta).sqrt();
                        (m * th.cos(), sign * m * th.sin())
                    })
                    .collect(),
            );
        }
    }
    curves
}
