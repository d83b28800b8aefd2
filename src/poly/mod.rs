//! Real polynomials in one variable (z, x = cos θ, …), stored in **ascending** powers, and
//! their roots ([`roots`]): the bottom of the module graph, imported by `ident` and `control`
//! and importing nothing else of softpid (docs/architecture.md §7).
//!
//! `Poly::new(vec![c0, c1, …, cn])` is c0 + c1·z + … + cn·zⁿ: `coeffs()[k]` multiplies zᵏ.
//! (numpy/MATLAB/python-control list coefficients in descending powers: use
//! [`Poly::from_descending`] / [`Poly::to_descending`].) Exact trailing zeros are trimmed, so
//! the last stored coefficient is the leading one; the zero polynomial has no coefficients.
//!
//! Models are written in q⁻¹ (docs/architecture.md §3): p(q⁻¹) = p₀ + p₁q⁻¹ + … + p_m q⁻ᵐ. With
//! q⁻¹ = z⁻¹, zᵈ·p(z⁻¹) = p₀zᵈ + p₁zᵈ⁻¹ + … is a polynomial in z for any d ≥ m:
//! [`Poly::from_q_inv`] builds it and [`Poly::to_q_inv`] goes back. A monic q⁻¹ slice
//! `[1, c₁, …, c_n]` read by [`Poly::from_descending`] is zⁿ·C(z⁻¹): its z-roots are the
//! roots of C as a model polynomial. Coefficients are dimensionless here; units belong to
//! the callers.
//!
//! ```
//! use softpid::poly::{Poly, C64};
//! // A(q⁻¹) = 1 − 1.5q⁻¹ + 0.56q⁻²  →  z² − 1.5z + 0.56 = (z − 0.7)(z − 0.8)
//! let a = Poly::from_q_inv(&[1.0, -1.5, 0.56], 2);
//! assert_eq!(a.coeffs(), &[0.56, -1.5, 1.0]);
//! assert_eq!(a.to_q_inv(2), vec![1.0, -1.5, 0.56]);
//! let mut r: Vec<f64> = a.roots().unwrap().iter().map(|z| z.re).collect();
//! r.sort_by(f64::total_cmp);
//! assert!((r[0] - 0.7).abs() < 1e-12 && (r[1] - 0.8).abs() < 1e-12);
//! assert!((a.eval(1.0) - 0.06).abs() < 1e-15);
//! assert!(a.eval_complex(C64::new(0.7, 0.0)).norm() < 1e-15);
//! ```

use std::ops::{Add, Mul, Neg, Sub};

use serde::{Deserialize, Serialize};
use thiserror::Error;

pub mod roots;

/// Errors of polynomial arithmetic and root finding.
#[derive(Debug, Error, Clone, Copy, PartialEq, Eq)]
pub enum PolyError {
    /// A coefficient is NaN or infinite.
    #[error("a polynomial coefficient is not a finite number")]
    NotFinite,
    /// The zero polynomial was asked for its roots or used as a divisor.
    #[error("the zero polynomial has no roots and divides nothing")]
    ZeroPolynomial,
    /// The root finder did not converge within its iteration caps ([`roots`]).
    #[error("polynomial root finding did not converge (degree {degree})")]
    NotConverged {
        /// Degree of the polynomial.
        degree: usize,
    },
}

/// Complex numbers (nalgebra's re-export of `num_complex::Complex<f64>`).
pub type C64 = nalgebra::Complex<f64>;

/// A real polynomial, coefficients in ascending powers (`coeffs()[k]` multiplies zᵏ).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Poly {
    coeffs: Vec<f64>,
}

impl Poly {
    /// From ascending coefficients `[c0, c1, …]` (c0 + c1·z + …); exact trailing zeros dropped.
    pub fn new(mut coeffs: Vec<f64>) -> Self {
        while coeffs.last() == Some(&0.0) {
            coeffs.pop();
        }
        Self { coeffs }
    }

    /// From descending coefficients (numpy / MATLAB order: leading coefficient first).
    pub fn from_descending(coeffs: &[f64]) -> Self {
        Self::new(coeffs.iter().rev().copied().collect())
    }

    /// The zero polynomial.
    pub fn zero() -> Self {
        Self { coeffs: Vec::new() }
    }

    /// The constant `c`.
    pub fn constant(c: f64) -> Self {
        Self::new(vec![c])
    }

    /// c·zᵏ.
    pub fn monomial(c: f64, k: usize) -> Self {
        let mut v = vec![0.0; k + 1];
        v[k] = c;
        Self::new(v)
    }

    /// The monic polynomial with the given roots, ∏(z − rᵢ); complex roots must come in
    /// conjugate pairs (the imaginary parts of the product, ≈ round-off, are dropped).
    pub fn from_roots(roots: &[C64]) -> Self {
        let mut c = vec![C64::new(1.0, 0.0)];
        for r in roots {
            let mut next = vec![C64::new(0.0, 0.0); c.len() + 1];
            for (k, ck) in c.iter().enumerate() {
                next[k + 1] += ck;
                next[k] -= ck * r;
            }
            c = next;
        }
        Self::new(c.iter().map(|z| z.re).collect())
    }

    /// zᵈ·p(z⁻¹) for the q⁻¹ polynomial `q[0] + q[1]q⁻¹ + …` (needs d ≥ `q.len() − 1`; shorter
    /// `d` drops the excess coefficients, which is never what a caller wants, so it pads).
    pub fn from_q_inv(q: &[f64], d: usize) -> Self {
        let d = d.max(q.len().saturating_sub(1));
        let mut c = vec![0.0; d + 1];
        for (i, qi) in q.iter().enumerate() {
            c[d - i] = *qi;
        }
        Self::new(c)
    }

    /// The q⁻¹ coefficients of z⁻ᵈ·p(z): element i multiplies q⁻ⁱ (i = 0..=d); needs
    /// d ≥ degree (higher powers of z would be q⁺ⁱ and are dropped).
    pub fn to_q_inv(&self, d: usize) -> Vec<f64> {
        (0..=d).map(|i| self.coeff(d - i)).collect()
    }

    /// Ascending coefficients (leading coefficient last).
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// Descending coefficients (numpy order).
    pub fn to_descending(&self) -> Vec<f64> {
        self.coeffs.iter().rev().copied().collect()
    }

    /// Coefficient of zᵏ (0 beyond the degree).
    pub fn coeff(&self, k: usize) -> f64 {
        self.coeffs.get(k).copied().unwrap_or(0.0)
    }

    /// Degree (0 for constants and for the zero polynomial).
    pub fn degree(&self) -> usize {
        self.coeffs.len().saturating_sub(1)
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.coeffs.is_empty()
    }

    /// Leading coefficient (0 for the zero polynomial).
    pub fn leading(&self) -> f64 {
        self.coeffs.last().copied().unwrap_or(0.0)
    }

    /// True when every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        self.coeffs.iter().all(|c| c.is_finite())
    }

    /// Largest absolute coefficient (∞-norm of the coefficient vector).
    pub fn norm_inf(&self) -> f64 {
        self.coeffs.iter().fold(0.0, |m, c| m.max(c.abs()))
    }

    /// Evaluate at a real point (Horner).
    pub fn eval(&self, x: f64) -> f64 {
        self.coeffs.iter().rev().fold(0.0, |acc, c| acc * x + c)
    }

    /// Evaluate at a complex point (Horner).
    pub fn eval_complex(&self, z: C64) -> C64 {
        self.coeffs
            .iter()
            .rev()
            .fold(C64::new(0.0, 0.0), |acc, c| acc * z + c)
    }

    /// p(z) and p′(z) at a complex point in one Horner pass.
    pub fn eval_with_derivative(&self, z: C64) -> (C64, C64) {
        let mut p = C64::new(0.0, 0.0);
        let mut dp = C64::new(0.0, 0.0);
        for c in self.coeffs.iter().rev() {
            dp = dp * z + p;
            p = p * z + c;
        }
        (p, dp)
    }

    /// The derivative p′.
    pub fn derivative(&self) -> Self {
        Self::new(
            self.coeffs
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, c)| k as f64 * c)
                .collect(),
        )
    }

    /// `s·p`.
    pub fn scale(&self, s: f64) -> Self {
        Self::new(self.coeffs.iter().map(|c| c * s).collect())
    }

    /// `p / leading(p)`; the zero polynomial stays zero.
    pub fn monic(&self) -> Self {
        let l = self.leading();
        if l == 0.0 {
            self.clone()
        } else {
            self.scale(1.0 / l)
        }
    }

    /// zⁿ·p(1/z) (coefficients reversed in a window of length n + 1; needs n ≥ degree).
    pub fn reversed(&self, n: usize) -> Self {
        Self::new((0..=n).map(|k| self.coeff(n - k)).collect())
    }

    /// Drop leading coefficients with |c| ≤ `rel_tol`·‖p‖∞ (numerical cancellation of the
    /// leading term, e.g. D + K·N at the gain where the degree drops).
    pub fn trimmed(&self, rel_tol: f64) -> Self {
        let tol = rel_tol * self.norm_inf();
        let mut c = self.coeffs.clone();
        while c.last().is_some_and(|x| x.abs() <= tol) {
            c.pop();
        }
        Self::new(c)
    }

    /// Polynomial division: `(q, r)` with p = q·d + r and deg r < deg d. Errors on d = 0.
    pub fn div_rem(&self, d: &Poly) -> Result<(Poly, Poly), PolyError> {
        if d.is_zero() {
            return Err(PolyError::ZeroPolynomial);
        }
        let n = self.coeffs.len();
        let m = d.coeffs.len();
        if n < m {
            return Ok((Poly::zero(), self.clone()));
        }
        let mut r = self.coeffs.clone();
        let mut q = vec![0.0; n - m + 1];
        let lead = d.leading();
        for k in (0..=(n - m)).rev() {
            let f = r[k + m - 1] / lead;
            q[k] = f;
            for (j, dj) in d.coeffs.iter().enumerate() {
                r[k + j] -= f * dj;
            }
        }
        r.truncate(m - 1);
        Ok((Poly::new(q), Poly::new(r)))
    }

    /// Divide out the real factor of a root: (z − r) for a real root, z² − 2Re(r)z + |r|² for
    /// a complex one (its conjugate goes too); the remainder is discarded.
    pub fn deflate(&self, r: C64) -> Result<Poly, PolyError> {
        let f = real_factor(r);
        Ok(self.div_rem(&f)?.0)
    }

    /// All complex roots (companion-matrix eigenvalues with a fallback and Newton
    /// polishing, see [`roots`]). The zero polynomial is an error.
    pub fn roots(&self) -> Result<Vec<C64>, PolyError> {
        roots::roots(self)
    }
}

/// The real factor carrying root `r`: (z − r) if r is real, else z² − 2Re(r)·z + |r|².
pub fn real_factor(r: C64) -> Poly {
    if r.im == 0.0 {
        Poly::new(vec![-r.re, 1.0])
    } else {
        Poly::new(vec![r.norm_sqr(), -2.0 * r.re, 1.0])
    }
}

impl Add for &Poly {
    type Output = Poly;
    fn add(self, o: &Poly) -> Poly {
        let n = self.coeffs.len().max(o.coeffs.len());
        Poly::new((0..n).map(|k| self.coeff(k) + o.coeff(k)).collect())
    }
}

impl Sub for &Poly {
    type Output = Poly;
    fn sub(self, o: &Poly) -> Poly {
        let n = self.coeffs.len().max(o.coeffs.len());
        Poly::new((0..n).map(|k| self.coeff(k) - o.coeff(k)).collect())
    }
}

impl Mul for &Poly {
    type Output = Poly;
    fn mul(self, o: &Poly) -> Poly {
        if self.is_zero() || o.is_zero() {
            return Poly::zero();
        }
        let mut c = vec![0.0; self.coeffs.len() + o.coeffs.len() - 1];
        for (i, a) in self.coeffs.iter().enumerate() {
            for (j, b) in o.coeffs.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Poly::new(c)
    }
}

impl Neg for &Poly {
    type Output = Poly;
    fn neg(self) -> Poly {
        self.scale(-1.0)
    }
}

impl Add for Poly {
    type Output = Poly;
    fn add(self, o: Poly) -> Poly {
        &self + &o
    }
}

impl Sub for Poly {
    type Output = Poly;
    fn sub(self, o: Poly) -> Poly {
        &self - &o
    }
}

impl Mul for Poly {
    type Output = Poly;
    fn mul(self, o: Poly) -> Poly {
        &self * &o
    }
}
