//! Conditions on the unit circle z = e^{jθ}, θ ∈ [0, π], turned into real polynomials in
//! x = cos θ so that "where is L real / |L| = 1 / |S| stationary" become real roots in
//! [−1, 1] of a polynomial — exact up to root-finding round-off, no frequency grid.
//!
//! For real polynomials P, Q: P(e^{jθ})·conj Q(e^{jθ}) = Σₖ cₖ e^{jkθ} with
//! cₖ = Σᵢ pᵢ q_{i−k}. Hence
//!
//! * Re(P Q̄) = c₀ + Σ_{k≥1} (cₖ + c₋ₖ) cos kθ = Σ rₖ Tₖ(x)          ([`re_poly`]),
//! * Im(P Q̄) = Σ_{k≥1} (cₖ − c₋ₖ) sin kθ = sin θ · Σ sₖ U_{k−1}(x)   ([`im_poly`]),
//!
//! with Tₖ, Uₖ the Chebyshev polynomials of the first and second kind
//! (cos kθ = Tₖ(cos θ), sin kθ = sin θ·U_{k−1}(cos θ)). The factor sin θ of the imaginary
//! part vanishes at θ = 0 and θ = π (z = ±1, where P Q̄ is real anyway): callers treat
//! those two points separately. Equivalent to the reciprocal-polynomial condition
//! zᵐ[P(z)Q(1/z) − P(1/z)Q(z)] = 0, at half the degree and without a |z| = 1 tolerance.

use super::ControlError;
use crate::poly::{C64, Poly};

/// Tₖ (first kind) in the monomial basis, k = 0..=n.
fn cheb_t(n: usize) -> Vec<Poly> {
    let mut t = vec![Poly::constant(1.0), Poly::new(vec![0.0, 1.0])];
    let two_x = Poly::new(vec![0.0, 2.0]);
    while t.len() <= n {
        let k = t.len();
        let next = &(&two_x * &t[k - 1]) - &t[k - 2];
        t.push(next);
    }
    t.truncate(n + 1);
    t
}

/// Uₖ (second kind) in the monomial basis, k = 0..=n.
fn cheb_u(n: usize) -> Vec<Poly> {
    let mut u = vec![Poly::constant(1.0), Poly::new(vec![0.0, 2.0])];
    let two_x = Poly::new(vec![0.0, 2.0]);
    while u.len() <= n {
        let k = u.len();
        let next = &(&two_x * &u[k - 1]) - &u[k - 2];
        u.push(next);
    }
    u.truncate(n + 1);
    u
}

/// cₖ = Σᵢ pᵢ q_{i−k} for k = −deg q ..= deg p; returns (c, offset) with c[k + offset].
fn correlation(p: &Poly, q: &Poly) -> (Vec<f64>, usize) {
    let np = p.coeffs().len();
    let nq = q.coeffs().len();
    if np == 0 || nq == 0 {
        return (vec![0.0], 0);
    }
    let off = nq - 1;
    let mut c = vec![0.0; np + nq - 1];
    for (i, pi) in p.coeffs().iter().enumerate() {
        for (j, qj) in q.coeffs().iter().enumerate() {
            // k = i − j
            c[i + off - j] += pi * qj;
        }
    }
    (c, off)
}

fn c_at(c: &[f64], off: usize, k: isize) -> f64 {
    let idx = k + off as isize;
    if idx < 0 {
        0.0
    } else {
        c.get(idx as usize).copied().unwrap_or(0.0)
    }
}

/// R(x) with R(cos θ) = Re(P(e^{jθ})·conj Q(e^{jθ})).
pub fn re_poly(p: &Poly, q: &Poly) -> Poly {
    let (c, off) = correlation(p, q);
    let kmax = p.degree().max(q.degree());
    let t = cheb_t(kmax);
    let mut out = Poly::constant(c_at(&c, off, 0));
    for (k, tk) in t.iter().enumerate().skip(1) {
        let r = c_at(&c, off, k as isize) + c_at(&c, off, -(k as isize));
        if r != 0.0 {
            out = &out + &tk.scale(r);
        }
    }
    out
}

/// S(x) with sin θ·S(cos θ) = Im(P(e^{jθ})·conj Q(e^{jθ})).
pub fn im_poly(p: &Poly, q: &Poly) -> Poly {
    let (c, off) = correlation(p, q);
    let kmax = p.degree().max(q.degree());
    let u = cheb_u(kmax.max(1));
    let mut out = Poly::zero();
    for k in 1..=kmax {
        let s = c_at(&c, off, k as isize) - c_at(&c, off, -(k as isize));
        if s != 0.0 {
            out = &out + &u[k - 1].scale(s);
        }
    }
    out
}

/// Real roots of `r` in [−1, 1] as angles θ = acos x ∈ [0, π], ascending, de-duplicated.
/// Complex roots with |Im| ≤ `im_tol`·(1 + |x|) count as real (double roots of tangential
/// contacts split into a near-real pair); callers verify and polish the candidates on the
/// exact condition. The zero polynomial (condition holds everywhere) gives no roots.
pub fn real_roots_in_unit_interval(r: &Poly, im_tol: f64) -> Result<Vec<f64>, ControlError> {
    let r = r.trimmed(1e-14);
    if r.degree() == 0 {
        return Ok(Vec::new());
    }
    let mut th: Vec<f64> = Vec::new();
    for z in r.roots()? {
        let x = z.re;
        if z.im.abs() <= im_tol * (1.0 + x.abs()) && (-1.0 - 1e-7..=1.0 + 1e-7).contains(&x) {
            th.push(x.clamp(-1.0, 1.0).acos());
        }
    }
    th.sort_by(f64::total_cmp);
    th.dedup_by(|a, b| (*a - *b).abs() < 1e-10);
    Ok(th)
}

/// e^{jθ}.
pub fn unit(theta: f64) -> C64 {
    C64::from_polar(1.0, theta)
}

/// Newton polishing of a root θ of f(θ) = Im(P(e^{jθ})·conj Q(e^{jθ})) (analytic
/// derivative; accepted only while |f| decreases), kept inside [0, π].
pub fn polish_im_root(p: &Poly, q: &Poly, mut theta: f64) -> f64 {
    let f = |t: f64| -> (f64, f64) {
        let z = unit(t);
        let (pv, dp) = p.eval_with_derivative(z);
        let (qv, dq) = q.eval_with_derivative(z);
        // d/dθ P(e^{jθ}) = j z P′(z)
        let j = C64::new(0.0, 1.0);
        let pd = j * z * dp;
        let qd = j * z * dq;
        let v = pv * qv.conj();
        let dv = pd * qv.conj() + pv * qd.conj();
        (v.im, dv.im)
    };
    let (mut fv, _) = f(theta);
    for _ in 0..20 {
        let (v, dv) = f(theta);
        if v == 0.0 || dv == 0.0 {
            break;
        }
        let tn = (theta - v / dv).clamp(0.0, std::f64::consts::PI);
        let (vn, _) = f(tn);
        if vn.abs() >= fv.abs() || vn.is_nan() {
            break;
        }
        theta = tn;
        fv = vn;
    }
    theta
}

/// Newton polishing of a root θ of g(θ) = |P(e^{jθ})|² − |Q(e^{jθ})|² (|L| = 1 for L = P/Q).
pub fn polish_mag_root(p: &Poly, q: &Poly, mut theta: f64) -> f64 {
    let g = |t: f64| -> (f64, f64) {
        let z = unit(t);
        let j = C64::new(0.0, 1.0);
        let (pv, dp) = p.eval_with_derivative(z);
        let (qv, dq) = q.eval_with_derivative(z);
        let pd = j * z * dp;
        let qd = j * z * dq;
        let v = pv.norm_sqr() - qv.norm_sqr();
        let dv = 2.0 * (pv.conj() * pd).re - 2.0 * (qv.conj() * qd).re;
        (v, dv)
    };
    let (mut gv, _) = g(theta);
    for _ in 0..20 {
        let (v, dv) = g(theta);
        if v == 0.0 || dv == 0.0 {
            break;
        }
        let tn = (theta - v / dv).clamp(0.0, std::f64::consts::PI);
        let (vn, _) = g(tn);
        if vn.abs() >= gv.abs() || vn.is_nan() {
            break;
        }
        theta = tn;
        gv = vn;
    }
    theta
}
