//! The ARMAX prediction-error problem: residuals, objective and Jacobian at ϑ.
//!
//! ϑ = [a₁…a_na, b₀…b_{nb−1}, c₁…c_nc, x₁…x_nc] (x: pre-sample innovations, cm). For
//! t = n₀ … L−1 (n₀ = max(na, nk+nb−1)) the equation error is w = A y − B q⁻ⁿᵏ u and the
//! prediction error ε(t) = w(t) − Σₖ cₖ ε(t−k), ε(n₀−k) = xₖ (cm). The objective is the sum of
//! squares of r̃ = f·[ε; x], f = det(I + GᵀG)^{1/(2N)} (G = ∂ε/∂x, the 1/C free responses), so
//! minimising it maximises the exact Gaussian likelihood N ln S + ln det(I + GᵀG),
//! S = Σε² + Σx² (cm²); `exact = false` drops f (the conditional likelihood with the x prior).
//!
//! Jacobian J_r = ∂[ε; x]/∂ϑ: C ∂ε/∂aᵢ = y(t−i), C ∂ε/∂bⱼ = −u(t−nk−j), C ∂ε/∂cₖ = −ε(t−k),
//! C ∂ε/∂xₘ = 0 from a unit initial state, and the identity rows of the x prior; the exact
//! objective's is J̃ = f (J_r + r dᵀ), d = ∇ ln f. Within one polynomial the columns are shifts
//! of each other up to a multiple of the impulse response h of 1/C ([`Family`]), so J_r and
//! J_rᵀJ_r cost O(N·(dim + nc)) (`super::super::structured`), and J_rᵀε = (J_rᵀJ_r) κ + J_rᵀv
//! needs no pass over the data ([`Problem::normal`]).
//!
//! The feasible set: every C is kept minimum phase with the margin [`MAX_REFLECTED_RADIUS`]
//! = 0.999 — a step is halved until C's roots are inside ([`Problem::keep_inside`]), else
//! roots of modulus ≥ 0.999 are reflected to 1/z̄ with the modulus capped at 0.999
//! ([`Problem::stabilise`], `crate::poly::roots::reflect_outside`).

use nalgebra::{Cholesky, DMatrix, DVector};

use super::super::IdentError;
use super::super::structured::{Columns, Family, axpy_many, dot, filter_inv_c, free_responses};
use crate::poly::Poly;
use crate::poly::roots::{reflect_outside, within_radius};

/// Radius a root of C is kept inside (and a reflected root is capped at), so that a root
/// exactly on the unit circle moves inside.
pub(super) const MAX_REFLECTED_RADIUS: f64 = 0.999;

/// One PEM problem on a window.
#[derive(Clone, Copy)]
pub(super) struct Problem<'a> {
    pub(super) u: &'a [f64],
    pub(super) y: &'a [f64],
    pub(super) na: usize,
    pub(super) nb: usize,
    pub(super) nc: usize,
    pub(super) nk: usize,
    pub(super) n0: usize,
    /// Include the ln det term (exact likelihood); `false` = conditional likelihood with the
    /// x prior (Σε² + Σx²).
    pub(super) exact: bool,
    /// −u, the source of the B columns of the Jacobian.
    pub(super) neg_u: &'a [f64],
}

impl Problem<'_> {
    pub(super) fn n(&self) -> usize {
        self.y.len() - self.n0
    }

    /// Dimension of ϑ (θ plus the nc initial states).
    pub(super) fn dim(&self) -> usize {
        self.na + self.nb + 2 * self.nc
    }

    /// Equation error w(t) = A y − B u, t = n₀…L−1 (one axpy per coefficient).
    pub(super) fn w(&self, th: &[f64]) -> Vec<f64> {
        let (na, nb, n0, nk) = (self.na, self.nb, self.n0, self.nk);
        let mut w = self.y[n0..].to_vec();
        let mut terms: Vec<(f64, &[f64])> = Vec::with_capacity(na + nb);
        for (i, ai) in th[..na].iter().enumerate() {
            terms.push((*ai, &self.y[n0 - 1 - i..]));
        }
        for (j, bj) in th[na..na + nb].iter().enumerate() {
            terms.push((*bj, &self.neg_u[n0 - nk - j..]));
        }
        axpy_many(&mut w, &terms);
        w
    }

    /// Prediction errors for ϑ: ε = w/C from the initial states x.
    pub(super) fn eps(&self, th: &[f64]) -> Vec<f64> {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        let c = &th[na + nb..na + nb + nc];
        let x = &th[na + nb + nc..];
        let w = self.w(th);
        let mut e = vec![0.0; w.len()];
        filter_inv_c(c, &mut e, &w, x);
        e
    }

    /// The top N rows of J_r = ∂[ε; x]/∂ϑ (module header) as dim columns of length N, built
    /// with the shift recursion of [`Family`]: one 1/C filter per polynomial plus the impulse
    /// response h, O(N·(dim + nc)) instead of O(N·dim·nc).
    ///
    /// a: col_i(t) = (1/C) y(n₀−1−i+t) (zero state at t = 0), α_i = y(n₀−2−i);
    /// b: col_j(t) = (1/C)(−u)(n₀−nk−j+t), α_j = −u(n₀−nk−j−1);
    /// c: col_k(t) = (1/C) ext(nc−k+t) with ext = [−x_nc … −x₁, −ε], α = ext(nc−k−1);
    /// x: the free responses g_m (unit pre-sample state ε(−m−1) = 1) satisfy
    /// g_{m−1}(t) = g_m(t−1) − c_m h(t) with g_{nc−1} = −c_nc h, so they form a family in the
    /// order m = nc−1 … 0.
    pub(super) fn columns(&self, th: &[f64], e: &[f64], mut buf: Vec<f64>) -> Columns {
        let (na, nb, nc, n0, nk) = (self.na, self.nb, self.nc, self.n0, self.nk);
        let n = self.n();
        let dim = self.dim();
        let c = &th[na + nb..na + nb + nc];
        let x = &th[na + nb + nc..];
        let mut h = vec![0.0; n];
        // h(t) = δ(t) − Σ c_k h(t−k), the impulse response of 1/C.
        let mut imp = vec![0.0; n];
        imp[0] = 1.0;
        // Column `dim` is the lead column v = (1/C) y(n₀ + t) ahead of the a family (see
        // [`Problem::normal`]). Every entry is overwritten below, so a recycled buffer of the
        // right size is used as it is.
        if buf.len() != n * (dim + 1) {
            buf.clear();
            buf.resize(n * (dim + 1), 0.0);
        }
        let mut fams = Vec::with_capacity(4);
        // ext[nc + s] = −ε(s), ext[nc − m] = −x_m.
        let mut ext = vec![0.0; nc + n];
        for m in 1..=nc {
            ext[nc - m] = -x[m - 1];
        }
        for (d, v) in ext[nc..].iter_mut().zip(e) {
            *d = -v;
        }
        {
            // The first column of each polynomial's family, and h: one 1/C filter each.
            let s0 = n0 - nk;
            let mut heads: Vec<(usize, &[f64])> = Vec::with_capacity(3);
            heads.push((dim, &self.y[n0..n0 + n]));
            heads.push((na, &self.neg_u[s0..s0 + n]));
            if nc > 0 {
                heads.push((na + nb, &ext[nc - 1..nc - 1 + n]));
            }
            let mut chunks: Vec<Option<&mut [f64]>> = buf.chunks_exact_mut(n).map(Some).collect();
            let mut outs: Vec<&mut [f64]> = vec![&mut h];
            let mut srcs: Vec<&[f64]> = vec![&imp];
            for (j, src) in heads {
                if let Some(col) = chunks.get_mut(j).and_then(Option::take) {
                    outs.push(col);
                    srcs.push(src);
                }
            }
            for (o, s) in outs.iter_mut().zip(&srcs) {
                filter_inv_c(c, o, s, &[]);
            }
        }
        {
            // The lead column, then a₀…a_{na−1}: α = y(n₀−1), y(n₀−2), ….
            let cols: Vec<usize> = std::iter::once(dim).chain(0..na).collect();
            let alpha: Vec<f64> = (0..na).map(|i| self.y[n0 - 1 - i]).collect();
            fams.push(Family {
                cols,
                alpha,
                head: None,
            });
        }
        {
            let cols: Vec<usize> = (na..na + nb).collect();
            let alpha: Vec<f64> = (0..nb - 1).map(|j| self.neg_u[n0 - nk - j - 1]).collect();
            fams.push(Family {
                cols,
                alpha,
                head: None,
            });
        }
        if nc > 0 {
            let cols: Vec<usize> = (na + nb..na + nb + nc).collect();
            let alpha: Vec<f64> = (0..nc - 1).map(|i| ext[nc - 2 - i]).collect();
            fams.push(Family {
                cols,
                alpha,
                head: None,
            });
            // x: X_i = g_{nc−1−i}, ϑ column na+nb+nc+(nc−1−i); X_0 = −c_nc h, α_i = −c_{nc−1−i}.
            let base = na + nb + nc;
            let cols: Vec<usize> = (0..nc).map(|i| base + nc - 1 - i).collect();
            let alpha: Vec<f64> = (0..nc - 1).map(|i| -c[nc - 2 - i]).collect();
            let cn = c[nc - 1];
            let col0 = cols[0];
            for (d, hv) in buf[col0 * n..(col0 + 1) * n].iter_mut().zip(&h) {
                *d = -cn * hv;
            }
            fams.push(Family {
                cols,
                alpha,
                head: Some(-cn),
            });
        }
        for f in &fams {
            for (i, a) in f.alpha.iter().enumerate() {
                let (src, dst) = (f.cols[i], f.cols[i + 1]);
                // dst(t) = src(t−1) + α h(t), src(−1) = 0.
                let (s, d) = if src < dst {
                    let (lo, hi) = buf.split_at_mut(dst * n);
                    (&lo[src * n..(src + 1) * n], &mut hi[..n])
                } else {
                    let (lo, hi) = buf.split_at_mut(src * n);
                    (&hi[..n], &mut lo[dst * n..(dst + 1) * n])
                };
                d[0] = *a;
                for t in 1..n {
                    d[t] = s[t - 1] + a * h[t];
                }
            }
        }
        Columns { n, buf, h, fams }
    }

    /// The normal equations of the conditional problem at ϑ: J_rᵀJ_r (with the identity of
    /// the x prior rows) and J_rᵀr, r = [ε; x], plus the columns they came from.
    ///
    /// J_rᵀε needs no pass over the data: ε = (1/C)(A y − B u) + G x is a combination of the
    /// Jacobian's own columns, ε = v + Σ aᵢ J_{aᵢ} + Σ bⱼ J_{bⱼ} + Σ x_m J_{x_m} with the lead
    /// column v = (1/C) y(n₀ + t), so J_rᵀε = (J_rᵀJ_r) κ + J_rᵀv (κ = ϑ with the c entries
    /// zeroed), and J_rᵀv is the extra row of the Gram matrix with v as the a family's first
    /// column.
    pub(super) fn normal(&self, th: &[f64], e: &[f64], spare: Vec<f64>) -> Normal {
        let cols = self.columns(th, e, spare);
        let dim = self.dim();
        let g = cols.gram(dim + 1);
        let mut jtj = g.view((0, 0), (dim, dim)).into_owned();
        let x0 = self.na + self.nb + self.nc;
        let x = &th[x0..];
        let mut kappa = DVector::from_column_slice(th);
        for k in self.na + self.nb..x0 {
            kappa[k] = 0.0;
        }
        let mut jtr = &jtj * kappa + g.view((0, dim), (dim, 1));
        for (m, xm) in x.iter().enumerate() {
            jtj[(x0 + m, x0 + m)] += 1.0;
            jtr[x0 + m] += xm;
        }
        Normal { jtj, jtr, cols }
    }

    /// Shorten the step from `th` to `cand` (halving, at most 20 times) until C of `cand`
    /// has all roots inside the reflection radius; `th` itself is inside. True when the step
    /// was shortened.
    pub(super) fn keep_inside(&self, th: &[f64], cand: &mut [f64]) -> bool {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        if nc == 0 {
            return false;
        }
        let inside =
            |v: &[f64]| within_radius(&c_poly(&v[na + nb..na + nb + nc]), MAX_REFLECTED_RADIUS);
        if inside(cand) || !inside(th) {
            return false;
        }
        for _ in 0..20 {
            for (cv, tv) in cand.iter_mut().zip(th) {
                *cv = tv + 0.5 * (*cv - tv);
            }
            if inside(cand) {
                return true;
            }
        }
        true
    }

    /// Reflect unstable C roots of ϑ in place.
    pub(super) fn stabilise(&self, th: &mut [f64]) -> Result<(), IdentError> {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        if nc == 0 {
            return Ok(());
        }
        let c = c_poly(&th[na + nb..na + nb + nc]);
        if !within_radius(&c, MAX_REFLECTED_RADIUS * (1.0 + 1e-9)) {
            let r = reflect_outside(&c, MAX_REFLECTED_RADIUS)?.to_q_inv(nc);
            th[na + nb..na + nb + nc].copy_from_slice(&r[1..]);
        }
        Ok(())
    }

    /// Exact-likelihood objective pieces at ϑ (module header), `None` if not finite.
    pub(super) fn evaluate(&self, th: &[f64]) -> Option<Eval> {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        let eps = self.eps(th);
        let x = &th[na + nb + nc..];
        let s = sumsq(&eps) + sumsq(x);
        let mut lndet = 0.0;
        if nc > 0 && self.exact {
            let c = &th[na + nb..na + nb + nc];
            let mut m = free_responses(c, eps.len()).gram(nc);
            for i in 0..nc {
                m[(i, i)] += 1.0;
            }
            let ch = Cholesky::new(m)?;
            lndet = 2.0 * ch.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
        }
        let f = (lndet / (2.0 * eps.len() as f64)).exp();
        let obj = f * f * s;
        obj.is_finite().then_some(Eval { eps, f, obj })
    }
    /// The LM system at ϑ: H̃ = J̃ᵀJ̃ and g̃ = J̃ᵀr̃ of the residuals r̃ = f·[ε; x] with
    /// J̃ = f (J_r + r dᵀ), formed from the conditional normal equations without building J̃:
    /// H̃ = f² (JᵀJ + v dᵀ + d vᵀ + s d dᵀ), g̃ = f² (v + s d), v = J_rᵀr, s = rᵀr (in the
    /// conditional case H̃ = J_rᵀJ_r, g̃ = v).
    pub(super) fn system(&self, th: &[f64], ev: &Eval, spare: Vec<f64>) -> Sys {
        let (na, nb, nc) = (self.na, self.nb, self.nc);
        let n = ev.eps.len();
        let nm = self.normal(th, &ev.eps, spare);
        if !(self.exact && nc > 0) {
            return Sys {
                h: nm.jtj.clone(),
                g: nm.jtr,
                jtj: nm.jtj,
                spare: nm.cols.buf,
            };
        }
        let mut d = DVector::<f64>::zeros(self.dim());
        {
            // d ln det(I + GᵀG)/d c_k = 2 tr(M⁻¹ Gᵀ ∂G/∂c_k); G = the x columns of J_ε.
            let c = &th[na + nb..na + nb + nc];
            let g: Vec<&[f64]> = (0..nc).map(|m| nm.cols.col(na + nb + nc + m)).collect();
            let mm = DMatrix::from_fn(nc, nc, |i, k| dot(g[i], g[k]) + f64::from(i == k));
            if let Some(minv) = Cholesky::new(mm).map(|ch| ch.inverse()) {
                // ⟨g_m', C⁻¹ s⟩ = ⟨C⁻ᵀ g_m', s⟩: one backward (adjoint) filter per m', then
                // q_m = Σ_m' M⁻¹[m, m'] C⁻ᵀ g_m' and tr_k = −Σ_m ⟨q_m, s_km⟩ with
                // s_km(t) = g_m(t−k) (t ≥ k) and the unit pre-sample value at t = k−1−m.
                let h: Vec<Vec<f64>> = g
                    .iter()
                    .map(|gm| {
                        let mut h = vec![0.0; n];
                        for t in (0..n).rev() {
                            let mut v = gm[t];
                            for (j, cj) in c.iter().enumerate() {
                                if let Some(hv) = h.get(t + j + 1) {
                                    v -= cj * hv;
                                }
                            }
                            h[t] = v;
                        }
                        h
                    })
                    .collect();
                let q: Vec<Vec<f64>> = (0..nc)
                    .map(|m| {
                        let mut qm = vec![0.0; n];
                        for (mp, hmp) in h.iter().enumerate() {
                            let w = minv[(m, mp)];
                            qm.iter_mut().zip(hmp).for_each(|(a, b)| *a += w * b);
                        }
                        qm
                    })
                    .collect();
                for k in 1..=nc {
                    let mut tr = 0.0;
                    for m in 0..nc {
                        let dot: f64 = q[m][k..].iter().zip(g[m]).map(|(a, b)| a * b).sum();
                        let pre = if m < k { q[m][k - 1 - m] } else { 0.0 };
                        tr -= dot + pre;
                    }
                    d[na + nb + k - 1] = 2.0 * tr / (2.0 * n as f64);
                }
            }
        }
        let s = sumsq(&ev.eps) + sumsq(&th[na + nb + nc..]);
        let v = &nm.jtr;
        let f2 = ev.f * ev.f;
        let vd = v * d.transpose();
        let h = (&nm.jtj + &vd + vd.transpose() + (&d * d.transpose()) * s) * f2;
        let g = (v + &d * s) * f2;
        Sys {
            h,
            g,
            jtj: nm.jtj,
            spare: nm.cols.buf,
        }
    }
}

/// Objective pieces at one ϑ.
pub(super) struct Eval {
    pub(super) eps: Vec<f64>,
    /// det(I + GᵀG)^{1/(2N)}.
    pub(super) f: f64,
    /// f² (Σε² + Σx²).
    pub(super) obj: f64,
}

/// The LM system at one ϑ (see [`Problem::system`]).
pub(super) struct Sys {
    /// H̃ = J̃ᵀJ̃.
    pub(super) h: DMatrix<f64>,
    /// g̃ = J̃ᵀr̃.
    pub(super) g: DVector<f64>,
    /// The unscaled J_rᵀJ_r (the covariance's information matrix).
    pub(super) jtj: DMatrix<f64>,
    /// The storage of the Jacobian columns, recycled by the next system.
    pub(super) spare: Vec<f64>,
}

/// Conditional normal equations at one ϑ.
pub(super) struct Normal {
    pub(super) jtj: DMatrix<f64>,
    pub(super) jtr: DVector<f64>,
    pub(super) cols: Columns,
}

/// z^nc·C(z⁻¹) for C = 1 + c₁q⁻¹ + … + c_nc q⁻ⁿᶜ (`c` = [c₁ … c_nc]).
pub(super) fn c_poly(c: &[f64]) -> Poly {
    let mut desc = Vec::with_capacity(c.len() + 1);
    desc.push(1.0);
    desc.extend_from_slice(c);
    Poly::from_descending(&desc)
}

pub(super) fn sumsq(e: &[f64]) -> f64 {
    e.iter().map(|v| v * v).sum()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::super::fixtures::{problem, problem_data};
    use super::*;

    impl Problem<'_> {
        /// J_r = ∂[ε; x]/∂ϑ ((N + nc) × dim), each column filtered on its own (the reference for
        /// the shift recursion of [`Problem::columns`]): the top N rows
        /// are the regressors filtered by 1/C, the bottom nc rows the identity of the x prior.
        fn dense_jacobian(&self, th: &[f64], e: &[f64]) -> DMatrix<f64> {
            let (na, nb, nc, n0, nk) = (self.na, self.nb, self.nc, self.n0, self.nk);
            let n = self.n();
            let rows = n + nc;
            let dim = self.dim();
            let c = &th[na + nb..na + nb + nc];
            let x = &th[na + nb + nc..];
            let mut jm = DMatrix::<f64>::zeros(rows, dim);
            let js = jm.as_mut_slice();
            // −ε extended backwards by the initial states: ext[nc + s] = −ε(s), ext[nc − m] = −x_m.
            let mut ext = vec![0.0; nc + n];
            for m in 1..=nc {
                ext[nc - m] = -x[m - 1];
            }
            for (d, v) in ext[nc..].iter_mut().zip(e) {
                *d = -v;
            }
            let zeros = vec![0.0; n];
            let none: [f64; 0] = [];
            for i in 0..na {
                let s0 = n0 - 1 - i;
                filter_inv_c(
                    c,
                    &mut js[i * rows..i * rows + n],
                    &self.y[s0..s0 + n],
                    &none,
                );
            }
            for j in 0..nb {
                let s0 = n0 - nk - j;
                let col = na + j;
                filter_inv_c(
                    c,
                    &mut js[col * rows..col * rows + n],
                    &self.neg_u[s0..s0 + n],
                    &none,
                );
            }
            for k in 1..=nc {
                let col = na + nb + k - 1;
                filter_inv_c(
                    c,
                    &mut js[col * rows..col * rows + n],
                    &ext[nc - k..nc - k + n],
                    &none,
                );
            }
            for m in 0..nc {
                let col = na + nb + nc + m;
                let mut pre = vec![0.0; nc];
                pre[m] = 1.0;
                filter_inv_c(c, &mut js[col * rows..col * rows + n], &zeros, &pre);
                js[col * rows + n + m] = 1.0;
            }
            jm
        }
    }

    #[test]
    fn shift_recursion_gram_matches_the_dense_jacobian() {
        let (u, y) = problem_data();
        let neg_u: Vec<f64> = u.iter().map(|v| -v).collect();
        for (na, nb, nc, nk) in [
            (2, 2, 1, 1),
            (0, 3, 2, 0),
            (3, 1, 3, 2),
            (10, 10, 10, 0),
            (1, 4, 0, 3),
        ] {
            let p = problem(&u, &y, &neg_u, (na, nb, nc, nk), false);
            let mut th = p.start().unwrap();
            for (i, v) in th.iter_mut().enumerate() {
                *v += 0.02 * ((i * 7 % 5) as f64 - 2.0);
            }
            p.stabilise(&mut th).unwrap();
            let eps = p.eps(&th);
            let dense = p.dense_jacobian(&th, &eps);
            let nm = p.normal(&th, &eps, Vec::new());
            let n = eps.len();
            for j in 0..p.dim() {
                let scale = dense.column(j).amax().max(1e-300);
                for t in 0..n {
                    assert!(
                        (nm.cols.col(j)[t] - dense[(t, j)]).abs() <= 1e-11 * scale,
                        "({na},{nb},{nc},{nk}) column {j} row {t}"
                    );
                }
            }
            let want = dense.tr_mul(&dense);
            let r = DVector::from_iterator(
                n + nc,
                eps.iter().chain(th[na + nb + nc..].iter()).copied(),
            );
            let want_g = dense.tr_mul(&r);
            for i in 0..p.dim() {
                for k in 0..p.dim() {
                    let s = (want[(i, i)] * want[(k, k)]).sqrt();
                    assert!(
                        (nm.jtj[(i, k)] - want[(i, k)]).abs() <= 1e-10 * s,
                        "({na},{nb},{nc},{nk}) JᵀJ[{i},{k}] {} vs {}",
                        nm.jtj[(i, k)],
                        want[(i, k)]
                    );
                }
                assert!((nm.jtr[i] - want_g[i]).abs() <= 1e-10 * want_g.norm());
            }
        }
    }

    #[test]
    fn free_responses_by_shifts_match_the_direct_recursion_and_gram() {
        // C = (1 − 1.9 cos 0.7 q⁻¹ + 0.9025 q⁻²)(1 + 0.9 q⁻¹)(1 − 0.3 q⁻¹): roots 0.95 e^{±0.7i},
        // −0.9, 0.3 (slow decay, alternating signs).
        let c = [-0.853_200_16, -0.239_420_09, 0.933_864_04, -0.243_675];
        let n = 200;
        let g = free_responses(&c, n);
        let mut gm = DMatrix::<f64>::zeros(n, c.len());
        for m in 0..c.len() {
            // ε(t) = −Σ c_k ε(t−k) from the unit pre-sample state ε(−m−1) = 1.
            let mut e = vec![0.0; n];
            for t in 0..n {
                let mut v = 0.0;
                for (k, ck) in c.iter().enumerate() {
                    let lag = k + 1;
                    let prev = if t >= lag {
                        e[t - lag]
                    } else {
                        f64::from(lag - t - 1 == m)
                    };
                    v -= ck * prev;
                }
                e[t] = v;
            }
            for t in 0..n {
                assert!((g.col(m)[t] - e[t]).abs() <= 1e-13, "g_{m}({t})");
                gm[(t, m)] = e[t];
            }
        }
        let want = gm.tr_mul(&gm);
        let got = g.gram(c.len());
        assert!((got - &want).amax() <= 1e-12 * want.amax());
    }

    #[test]
    fn analytic_gradient_matches_finite_differences() {
        let (u, y) = problem_data();
        let neg_u: Vec<f64> = u.iter().map(|v| -v).collect();
        for (na, nb, nc) in [(2, 2, 1), (2, 2, 2), (3, 3, 3)] {
            let p = problem(&u, &y, &neg_u, (na, nb, nc, 1), true);
            let mut th = p.start().unwrap();
            for (i, v) in th.iter_mut().enumerate() {
                *v += 0.01 * ((i * 7 % 5) as f64 - 2.0);
            }
            p.stabilise(&mut th).unwrap();
            let ev = p.evaluate(&th).unwrap();
            let g = p.system(&th, &ev, Vec::new()).g * 2.0;
            for i in 0..p.dim() {
                let h = 1e-6 * th[i].abs().max(1e-3);
                let mut tp = th.clone();
                tp[i] += h;
                let mut tm = th.clone();
                tm[i] -= h;
                let fd = (p.evaluate(&tp).unwrap().obj - p.evaluate(&tm).unwrap().obj) / (2.0 * h);
                assert!(
                    (fd - g[i]).abs() <= 1e-5 * (fd.abs() + g.norm()),
                    "({na},{nb},{nc}) param {i}: fd {fd} analytic {}",
                    g[i]
                );
            }
        }
    }
}
