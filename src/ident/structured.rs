//! Shift-structured columns: the 1/C filter kernel, families of shifted columns and their
//! Gram matrices in O(N) per block, least squares on shifted regressors, and the free
//! responses of a 1/C filter (used by the ARMAX estimator and the fit criteria).
//!
//! A family of m columns c₀…c_{m−1} (length N) satisfies c_{i+1}(t) = c_i(t−1) + α_i h(t),
//! c_i(−1) = 0, where h is the impulse response of a causal filter 1/C (h = δ for plain shifted
//! regressors). Then, for two families c (α) and d (β),
//! ⟨c_{i+1}, d_{j+1}⟩ = ⟨c_i, d_j⟩ − c_i(N−1) d_j(N−1) + α_i D^d_j + β_j D^c_i + α_i β_j E,
//! D_i = Σ_{t≥1} h(t) c_i(t−1), E = Σ h², so a Gram block needs only its first row and
//! column by dot products. A family whose first column is κ h (the free responses of the
//! initial states) needs none: ⟨c_i, h⟩ = D_{i−1} + α_{i−1} E. Products use a fixed summation
//! order (four partial sums), so results are deterministic. Dimensionless; the units are those
//! of the signals.

use nalgebra::{Cholesky, DMatrix, DVector};

/// d(t) = src(t) − Σₖ cₖ d(t−k) into `col`, with pre-sample values `pre` (pre[k−1] = d(−k),
/// missing = 0).
pub(crate) fn filter_inv_c(c: &[f64], col: &mut [f64], src: &[f64], pre: &[f64]) {
    let nc = c.len();
    let n = col.len();
    let head = nc.min(n);
    for t in 0..head {
        let mut v = src[t];
        for k in 1..=nc {
            let prev = if t >= k {
                col[t - k]
            } else {
                pre.get(k - t - 1).copied().unwrap_or(0.0)
            };
            v -= c[k - 1] * prev;
        }
        col[t] = v;
    }
    if head < n {
        match nc {
            0 => col[head..].copy_from_slice(&src[head..]),
            1 => steady::<1>(c, col, src, head),
            2 => steady::<2>(c, col, src, head),
            3 => steady::<3>(c, col, src, head),
            4 => steady::<4>(c, col, src, head),
            5 => steady::<5>(c, col, src, head),
            6 => steady::<6>(c, col, src, head),
            7 => steady::<7>(c, col, src, head),
            8 => steady::<8>(c, col, src, head),
            9 => steady::<9>(c, col, src, head),
            10 => steady::<10>(c, col, src, head),
            _ => {
                for t in head..n {
                    let mut v = src[t];
                    for (k, ck) in c.iter().enumerate() {
                        v -= ck * col[t - k - 1];
                    }
                    col[t] = v;
                }
            }
        }
    }
}

/// The steady part (t ≥ K = nc) of [`filter_inv_c`] with the last K outputs held in a
/// fixed-size register window, two samples per step: d(t) = s(t) − Σₖ cₖ d(t−k) and
/// d(t+1) = s(t+1) − c₁ s(t) + Σₖ (c₁cₖ − cₖ₊₁) d(t−k) (c_{K+1} = 0) use the same history, so
/// the two sums run side by side and the loop-carried chain is half as long per sample.
fn steady<const K: usize>(c: &[f64], col: &mut [f64], src: &[f64], start: usize) {
    let cc: [f64; K] = std::array::from_fn(|k| c[k]);
    // Two samples per step from the same history: d(t+1) = s(t+1) − c₁ s(t)
    // + Σₖ (c₁cₖ − cₖ₊₁) d(t−k) (c_{K+1} = 0), so the two sums are independent.
    let ee: [f64; K] =
        std::array::from_fn(|k| cc[0] * cc[k] - if k + 1 < K { cc[k + 1] } else { 0.0 });
    // hist[k] = d(t−1−k).
    let mut hist: [f64; K] = std::array::from_fn(|k| col[start - 1 - k]);
    let n = col.len().min(src.len());
    let mut t = start;
    while t + 1 < n {
        // Oldest terms first, the newest (just computed) last: a short dependence chain.
        let (mut a, mut b) = (0.0, 0.0);
        for k in (0..K).rev() {
            a += cc[k] * hist[k];
            b += ee[k] * hist[k];
        }
        let v0 = src[t] - a;
        let v1 = (src[t + 1] - cc[0] * src[t]) + b;
        for k in (2..K).rev() {
            hist[k] = hist[k - 2];
        }
        if K >= 2 {
            hist[1] = v0;
        }
        hist[0] = v1;
        col[t] = v0;
        col[t + 1] = v1;
        t += 2;
    }
    if t < n {
        let mut a = 0.0;
        for k in (0..K).rev() {
            a += cc[k] * hist[k];
        }
        col[t] = src[t] - a;
    }
}

/// A family of m columns c₀…c_{m−1} of length N with c_{i+1}(t) = c_i(t−1) + α_i h(t) and
/// c_i(−1) = 0 (a shift, plus the impulse response of 1/C scaled by the sample that enters).
/// For two families c (α) and d (β), ⟨c_{i+1}, d_{j+1}⟩ = ⟨c_i, d_j⟩ − c_i(N−1) d_j(N−1)
/// plus α_i D^d_j, β_j D^c_i and α_i β_j E, with D_i = Σ_{t≥1} h(t) c_i(t−1) and E = Σ h²;
/// so the Gram matrix needs only the first row and column of each block by dot products.
pub(crate) struct Family {
    /// Column indices of c₀…c_{m−1}.
    pub(crate) cols: Vec<usize>,
    /// α₀…α_{m−2}.
    pub(crate) alpha: Vec<f64>,
    /// `Some(κ)` when c₀ = κ h (the free responses of the initial states): then
    /// ⟨c_i, h⟩ = D_{i−1} + α_{i−1} E for i ≥ 1 gives every product with c₀ without a pass
    /// over the data.
    pub(crate) head: Option<f64>,
}

/// Columns of length N stored column-major, with their family structure (the top rows of
/// the ARMAX Jacobian, the free responses of a filter, or plain shifted regressors).
pub(crate) struct Columns {
    /// Column length N.
    pub(crate) n: usize,
    /// The columns, column j at `buf[j·N..(j+1)·N]`.
    pub(crate) buf: Vec<f64>,
    /// The impulse response h of the families' filter (δ for plain shifts).
    pub(crate) h: Vec<f64>,
    /// The families; every column belongs to one.
    pub(crate) fams: Vec<Family>,
}

impl Columns {
    /// Column j.
    pub(crate) fn col(&self, j: usize) -> &[f64] {
        &self.buf[j * self.n..(j + 1) * self.n]
    }

    /// The Gram matrix ΣₜJ(t)ᵀJ(t) of the columns (dim × dim), from the family structure.
    pub(crate) fn gram(&self, dim: usize) -> DMatrix<f64> {
        let n = self.n;
        let nf = self.fams.len();
        let mut out = DMatrix::<f64>::zeros(dim, dim);
        let e = dot(&self.h, &self.h);
        // h = δ (plain shifts, as in the least-squares start) makes every D_i zero.
        let delta = self.h.get(1..).is_none_or(|t| t.iter().all(|v| *v == 0.0));
        // D_i = ⟨h(1..), c_i(..N−1)⟩ for every column but each family's last.
        let dvals: Vec<Vec<f64>> = self
            .fams
            .iter()
            .map(|f| {
                if delta {
                    return vec![0.0; f.cols.len() - 1];
                }
                let cols: Vec<&[f64]> = f.cols[..f.cols.len() - 1]
                    .iter()
                    .map(|&j| &self.col(j)[..n - 1])
                    .collect();
                multi_dot(&self.h[1..], &cols)
            })
            .collect();
        // ⟨h, c^q_j⟩ = D^q_{j−1} + α^q_{j−1} E for j ≥ 1; ⟨h, c^q_0⟩ = κ E for a head
        // family, one dot otherwise (only needed when some family has a head).
        let any_head = self.fams.iter().any(|f| f.head.is_some());
        let h0: Vec<f64> = self
            .fams
            .iter()
            .map(|f| match f.head {
                _ if !any_head => 0.0,
                Some(k) => k * e,
                None => dot(&self.h, self.col(f.cols[0])),
            })
            .collect();
        let hdot = |q: usize, j: usize| {
            if j == 0 {
                h0[q]
            } else {
                dvals[q][j - 1] + self.fams[q].alpha[j - 1] * e
            }
        };
        // First rows: ⟨c^p_0, c^q_j⟩ for q ≥ p and every j, one pass over c^p_0.
        let rows: Vec<Vec<f64>> = (0..nf)
            .map(|p| match self.fams[p].head {
                Some(k) => (p..nf)
                    .flat_map(|q| (0..self.fams[q].cols.len()).map(move |j| (q, j)))
                    .map(|(q, j)| k * hdot(q, j))
                    .collect(),
                None => {
                    let cols: Vec<&[f64]> = self.fams[p..]
                        .iter()
                        .flat_map(|f| f.cols.iter().map(|&j| self.col(j)))
                        .collect();
                    multi_dot(self.col(self.fams[p].cols[0]), &cols)
                }
            })
            .collect();
        // First columns: ⟨c^p_i, c^q_0⟩ for p < q and i ≥ 1, one pass over c^q_0.
        let firsts: Vec<Vec<f64>> = (0..nf)
            .map(|q| match self.fams[q].head {
                Some(k) => (0..q)
                    .flat_map(|p| (1..self.fams[p].cols.len()).map(move |i| (p, i)))
                    .map(|(p, i)| k * hdot(p, i))
                    .collect(),
                None => {
                    let cols: Vec<&[f64]> = self.fams[..q]
                        .iter()
                        .flat_map(|f| f.cols[1..].iter().map(|&j| self.col(j)))
                        .collect();
                    multi_dot(self.col(self.fams[q].cols[0]), &cols)
                }
            })
            .collect();
        let last: Vec<Vec<f64>> = self
            .fams
            .iter()
            .map(|f| f.cols.iter().map(|&j| self.col(j)[n - 1]).collect())
            .collect();
        for p in 0..nf {
            // Offset of family q's columns in rows[p].
            let mut row_off = 0;
            for q in p..nf {
                let (fp, fq) = (&self.fams[p], &self.fams[q]);
                let (mp, mq) = (fp.cols.len(), fq.cols.len());
                // Offset of family p's columns (i ≥ 1) in firsts[q].
                let first_off: usize = self.fams[..p].iter().map(|f| f.cols.len() - 1).sum();
                let mut s = vec![0.0; mp * mq];
                s[..mq].copy_from_slice(&rows[p][row_off..row_off + mq]);
                for i in 1..mp {
                    s[i * mq] = if p == q {
                        s[i]
                    } else {
                        firsts[q][first_off + i - 1]
                    };
                }
                for i in 0..mp - 1 {
                    let j0 = if p == q { i } else { 0 };
                    for j in j0..mq - 1 {
                        let (a, b) = (fp.alpha[i], fq.alpha[j]);
                        s[(i + 1) * mq + j + 1] = s[i * mq + j] - last[p][i] * last[q][j]
                            + a * dvals[q][j]
                            + b * dvals[p][i]
                            + a * b * e;
                    }
                }
                for i in 0..mp {
                    let j0 = if p == q { i } else { 0 };
                    for j in j0..mq {
                        let v = s[i * mq + j];
                        out[(fp.cols[i], fq.cols[j])] = v;
                        out[(fq.cols[j], fp.cols[i])] = v;
                    }
                }
                row_off += mq;
            }
        }
        out
    }
}

/// ⟨a, b_k⟩ for every k, four b's per pass over `a` (each with two two-lane partial sums, so
/// a is loaded once per four products); the same sums in the same order as [`dot`].
pub(crate) fn multi_dot(a: &[f64], bs: &[&[f64]]) -> Vec<f64> {
    let mut out = Vec::with_capacity(bs.len());
    let mut chunks = bs.chunks_exact(4);
    for c in chunks.by_ref() {
        let n = c.iter().fold(a.len(), |m, b| m.min(b.len()));
        let a = &a[..n];
        let (b0, b1, b2, b3) = (&c[0][..n], &c[1][..n], &c[2][..n], &c[3][..n]);
        let mut p = [[0.0f64; 2]; 4];
        let mut q = [[0.0f64; 2]; 4];
        let mut i = 0;
        while i + 4 <= n {
            let x = &a[i..i + 4];
            for (k, b) in [b0, b1, b2, b3].iter().enumerate() {
                let y = &b[i..i + 4];
                p[k][0] += x[0] * y[0];
                p[k][1] += x[1] * y[1];
                q[k][0] += x[2] * y[2];
                q[k][1] += x[3] * y[3];
            }
            i += 4;
        }
        for (k, b) in [b0, b1, b2, b3].iter().enumerate() {
            let mut tail = 0.0;
            for t in i..n {
                tail += a[t] * b[t];
            }
            out.push((p[k][0] + p[k][1]) + (q[k][0] + q[k][1]) + tail);
        }
    }
    for b in chunks.remainder() {
        out.push(dot(a, b));
    }
    out
}

/// Least squares min ‖rhs − Φθ‖ for regressors that are shifted copies of a few sequences:
/// family f = (src, o, m, σ) contributes the m columns σ·src(o − j + t), j = 0…m−1,
/// t = 0…rows−1, in order. The Gram matrix comes from the shift structure ([`Family`] with
/// h = δ), O(rows·p) instead of O(rows·p²); solved by the column-scaled Cholesky factor.
/// `None` when ΦᵀΦ is ill-conditioned (smallest scaled pivot ≤ 1e-5), for the QR fallback.
/// Returns θ and the residuals.
pub(crate) fn shifted_lstsq(
    fams: &[(&[f64], usize, usize, f64)],
    rhs: &[f64],
) -> Option<(Vec<f64>, Vec<f64>)> {
    let n = rhs.len();
    let p: usize = fams.iter().map(|f| f.2).sum();
    if n == 0 || p == 0 {
        return None;
    }
    // When rhs is the first family's next sample src₀(o₀ + 1 + t) (y regressed on its own
    // past), σ₀·rhs is that family's lead column: Φᵀrhs is then one more row of the structured
    // Gram matrix (column p) instead of p dot products.
    let lead = fams
        .first()
        .filter(|f| f.2 > 0)
        .and_then(|&(src, o, _, sign)| {
            src.get(o + 1..o + 1 + n)
                .filter(|s| *s == rhs)
                .map(|_| sign)
        });
    let pc = p + usize::from(lead.is_some());
    let mut buf = vec![0.0; n * pc];
    if let Some(sign) = lead {
        for (d, v) in buf[p * n..].iter_mut().zip(rhs) {
            *d = sign * v;
        }
    }
    let mut families = Vec::with_capacity(fams.len());
    let mut col = 0;
    for (f, &(src, o, m, sign)) in fams.iter().enumerate() {
        if m == 0 {
            continue;
        }
        for j in 0..m {
            let start = o.checked_sub(j)?;
            let seg = src.get(start..start + n)?;
            for (d, v) in buf[(col + j) * n..(col + j + 1) * n].iter_mut().zip(seg) {
                *d = sign * v;
            }
        }
        let with_lead = f == 0 && lead.is_some();
        let first = with_lead.then(|| sign * src[o]);
        let alpha: Vec<f64> = first
            .into_iter()
            .chain((0..m - 1).map(|j| sign * src[o - j - 1]))
            .collect();
        families.push(Family {
            cols: with_lead
                .then_some(p)
                .into_iter()
                .chain(col..col + m)
                .collect(),
            alpha,
            head: None,
        });
        col += m;
    }
    let mut h = vec![0.0; n];
    h[0] = 1.0;
    let cols = Columns {
        n,
        buf,
        h,
        fams: families,
    };
    let theta = match lead {
        Some(sign) => {
            let g = cols.gram(p + 1);
            let b: Vec<f64> = (0..p).map(|i| sign * g[(i, p)]).collect();
            gram_lstsq(g.view((0, 0), (p, p)).into_owned(), &b)?
        }
        None => columns_lstsq(&cols, p, rhs)?,
    };
    let mut resid = rhs.to_vec();
    let terms: Vec<(f64, &[f64])> = theta
        .iter()
        .enumerate()
        .map(|(i, t)| (-t, cols.col(i)))
        .collect();
    axpy_many(&mut resid, &terms);
    Some((theta, resid))
}

/// ⟨a, b⟩ with four partial sums (two SIMD lanes × two chains; fixed order, so
/// deterministic).
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let (mut p, mut q) = ([0.0f64; 2], [0.0f64; 2]);
    let mut i = 0;
    while i + 4 <= n {
        let (x, y) = (&a[i..i + 4], &b[i..i + 4]);
        p[0] += x[0] * y[0];
        p[1] += x[1] * y[1];
        q[0] += x[2] * y[2];
        q[1] += x[3] * y[3];
        i += 4;
    }
    let mut tail = 0.0;
    while i < n {
        tail += a[i] * b[i];
        i += 1;
    }
    (p[0] + p[1]) + (q[0] + q[1]) + tail
}

/// Free responses g_m of 1/C to a unit initial state ε(−m−1) = 1 (m = 0…nc−1) as the
/// columns of one [`Family`] (column m = g_m): g_{nc−1} = −c_nc h and
/// g_{m−1}(t) = g_m(t−1) − c_m h(t), h the impulse response of 1/C, so they cost one filter
/// and nc shifts; the family is headed by κ h (κ = −c_nc), so its Gram matrix needs only the
/// D sums.
pub(crate) fn free_responses(c: &[f64], n: usize) -> Columns {
    let nc = c.len();
    let mut h = vec![0.0; n];
    if n > 0 {
        let mut imp = vec![0.0; n];
        imp[0] = 1.0;
        filter_inv_c(c, &mut h, &imp, &[]);
    }
    let mut buf = vec![0.0; n * nc];
    let mut fams = Vec::with_capacity(1);
    if nc > 0 && n > 0 {
        let cn = c[nc - 1];
        let last = nc - 1;
        for (d, hv) in buf[last * n..].iter_mut().zip(&h) {
            *d = -cn * hv;
        }
        for m in (1..nc).rev() {
            // g_{m−1}(t) = g_m(t−1) − c_m h(t), g_m(−1) = 0.
            let a = -c[m - 1];
            let (lo, hi) = buf.split_at_mut(m * n);
            let (dst, src) = (&mut lo[(m - 1) * n..], &hi[..n]);
            dst[0] = a * h[0];
            for t in 1..n {
                dst[t] = src[t - 1] + a * h[t];
            }
        }
        fams.push(Family {
            cols: (0..nc).rev().collect(),
            alpha: (0..nc - 1).map(|i| -c[nc - 2 - i]).collect(),
            head: Some(-cn),
        });
    }
    Columns { n, buf, h, fams }
}

/// argmin ‖rhs − Σ θ_j col_j‖ over the first `p` columns, by the column-scaled Cholesky factor
/// of their Gram matrix (from the family structure); `None` when a scaled pivot is ≤ 1e-5
/// (condition number ≳ 1e10: the caller falls back to QR) or θ is not finite.
pub(crate) fn columns_lstsq(cols: &Columns, p: usize, rhs: &[f64]) -> Option<Vec<f64>> {
    let all: Vec<&[f64]> = (0..p).map(|j| cols.col(j)).collect();
    gram_lstsq(cols.gram(p), &multi_dot(rhs, &all))
}

/// θ = G⁻¹ b for the Gram matrix G = ΦᵀΦ and b = Φᵀ rhs, by the column-scaled Cholesky
/// factor ([`columns_lstsq`]'s conditions).
fn gram_lstsq(g: DMatrix<f64>, b: &[f64]) -> Option<Vec<f64>> {
    let p = g.nrows();
    let sc: Vec<f64> = (0..p).map(|i| g[(i, i)].sqrt()).collect();
    if !sc.iter().all(|v| *v > 0.0 && v.is_finite()) {
        return None;
    }
    let gs = DMatrix::from_fn(p, p, |i, k| g[(i, k)] / (sc[i] * sc[k]));
    let ch = Cholesky::new(gs)?;
    if ch.l().diagonal().iter().any(|v| v.abs() <= 1e-5) {
        return None;
    }
    let bs = DVector::from_iterator(p, b.iter().zip(&sc).map(|(v, s)| v / s));
    let x = ch.solve(&bs);
    let theta: Vec<f64> = x.iter().zip(&sc).map(|(v, s)| v / s).collect();
    theta.iter().all(|v| v.is_finite()).then_some(theta)
}

/// The initial states of 1/C that minimise Σ (ε₀ + G x)² + Σ x² (the pre-sample innovations
/// with their N(0, λ) prior): x = −(GᵀG + I)⁻¹ Gᵀ ε₀, G the free responses of 1/C on the
/// length of ε₀. Returns x and G; `None` when C is empty or x is not finite.
pub(crate) fn prior_states(c: &[f64], e0: &[f64]) -> Option<(Vec<f64>, Columns)> {
    let nc = c.len();
    if nc == 0 {
        return None;
    }
    let g = free_responses(c, e0.len());
    let mut m = g.gram(nc);
    for k in 0..nc {
        m[(k, k)] += 1.0;
    }
    let cols: Vec<&[f64]> = (0..nc).map(|k| g.col(k)).collect();
    let rhs = -DVector::from_vec(multi_dot(e0, &cols));
    let x = Cholesky::new(m)?.solve(&rhs);
    x.iter()
        .all(|v| v.is_finite())
        .then(|| (x.as_slice().to_vec(), g))
}

/// w += Σ_k a_k s_k for terms (a_k, s_k) (each s_k at least as long as w), four terms per
/// pass over w: w(t) += (a₀s₀(t) + a₁s₁(t)) + (a₂s₂(t) + a₃s₃(t)).
pub(crate) fn axpy_many(w: &mut [f64], terms: &[(f64, &[f64])]) {
    let n = w.len();
    let mut chunks = terms.chunks_exact(4);
    for c in chunks.by_ref() {
        let (a0, a1, a2, a3) = (c[0].0, c[1].0, c[2].0, c[3].0);
        let (s0, s1, s2, s3) = (&c[0].1[..n], &c[1].1[..n], &c[2].1[..n], &c[3].1[..n]);
        for t in 0..n {
            w[t] += (a0 * s0[t] + a1 * s1[t]) + (a2 * s2[t] + a3 * s3[t]);
        }
    }
    for &(a, src) in chunks.remainder() {
        for (d, v) in w.iter_mut().zip(src) {
            *d += a * v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_sample_filter_matches_the_direct_recursion() {
        for n in [1usize, 2, 9, 10, 11, 96, 97] {
            let src: Vec<f64> = (0..n)
                .map(|t| ((t * 7919) % 101) as f64 / 50.0 - 1.0)
                .collect();
            for nc in 0..=10usize {
                let c: Vec<f64> = (0..nc)
                    .map(|k| 0.9 * (-0.6f64).powi(k as i32 + 1))
                    .collect();
                let pre: Vec<f64> = (0..nc).map(|k| 0.1 * k as f64 - 0.2).collect();
                let mut got = vec![0.0; n];
                filter_inv_c(&c, &mut got, &src, &pre);
                let mut want = vec![0.0; n];
                for t in 0..n {
                    let mut v = src[t];
                    for k in 1..=nc {
                        let prev = if t >= k { want[t - k] } else { pre[k - t - 1] };
                        v -= c[k - 1] * prev;
                    }
                    want[t] = v;
                }
                for t in 0..n {
                    assert!(
                        (got[t] - want[t]).abs() <= 1e-12 * (1.0 + want[t].abs()),
                        "n {n} nc {nc} t {t}: {} vs {}",
                        got[t],
                        want[t]
                    );
                }
            }
        }
    }
}
