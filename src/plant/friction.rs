//! Dry (Coulomb) joint friction as a velocity-level box-constrained problem.
//!
//! One integrator step gives A·v = r + λ with A symmetric positive definite (the mass matrix
//! plus implicit spring/damper terms), r the momentum-like right-hand side and λ the friction
//! impulses, bounded |λᵢ| ≤ βᵢ = h·Fᵢ. Coulomb's law at the velocity level:
//! vᵢ > 0 ⇒ λᵢ = −βᵢ, vᵢ < 0 ⇒ λᵢ = +βᵢ, |λᵢ| < βᵢ ⇒ vᵢ = 0 (stiction holds the joint).
//! This is the optimality condition of the strictly convex problem
//! min ½vᵀAv − rᵀv + Σβᵢ|vᵢ|, so the solution exists and is unique.
//!
//! Solver: an active-set (principal pivoting) method warm-started from the previous step's
//! stick/slip pattern, exact up to round-off: for a pattern, the sliding joints carry their
//! known impulse, the stuck ones have vᵢ = 0, and one Cholesky solve of the free block gives
//! v; the pattern is corrected until consistent (all violators at once for the first
//! iterations, then the least-index rule). If that fails within its cap, cyclic coordinate
//! descent on the convex problem (soft thresholding) converges to the same solution.

/// Stick/slip state of one joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slip {
    /// Held by stiction: v = 0, |λ| ≤ β.
    Stuck,
    /// Sliding forward: v ≥ 0, λ = −β.
    Forward,
    /// Sliding backward: v ≤ 0, λ = +β.
    Backward,
}

/// How a friction solve went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SolveReport {
    /// Active-set iterations used.
    pub iterations: usize,
    /// True when the coordinate-descent fallback was needed.
    pub fallback: bool,
}

/// Reusable solver buffers for chains of up to `n` joints.
#[derive(Debug, Clone)]
pub struct FrictionSolver {
    free: Vec<usize>,
    /// Free block of A, row-major, overwritten by its Cholesky factor.
    sub: Vec<f64>,
    inv_diag: Vec<f64>,
    rhs: Vec<f64>,
}

impl FrictionSolver {
    /// Buffers for `n` joints.
    pub fn new(n: usize) -> Self {
        Self {
            free: Vec::with_capacity(n),
            sub: vec![0.0; n * n],
            inv_diag: vec![0.0; n],
            rhs: vec![0.0; n],
        }
    }

    /// Solve A v = r + λ with Coulomb complementarity; `a` is n×n column-major SPD, `beta`
    /// the impulse bounds, `slip` the warm start (updated to the solution's pattern), `v` the
    /// output velocities.
    ///
    /// For a stick/slip pattern the sliding joints carry λᵢ = ∓βᵢ and the stuck ones vᵢ = 0;
    /// one Cholesky solve of the free block A_FF v_F = r_F + λ_F gives v, and
    /// λ_S = A_SF v_F − r_S the stiction impulses, checked against their bounds.
    pub fn solve(
        &mut self,
        a: &[f64],
        r: &[f64],
        beta: &[f64],
        slip: &mut [Slip],
        v: &mut [f64],
    ) -> SolveReport {
        let n = r.len();
        // A joint without friction never sticks.
        for i in 0..n {
            if beta[i] == 0.0 && slip[i] == Slip::Stuck {
                slip[i] = Slip::Forward;
            }
        }
        let vscale = r.iter().map(|x| x.abs()).fold(0.0, f64::max)
            / (0..n)
                .map(|i| a[i + i * n])
                .fold(f64::INFINITY, f64::min)
                .max(1e-300);
        let vtol = 1e-13 * vscale.max(1e-300);
        let cap = 4 * n + 16;
        for it in 1..=cap {
            self.solve_pattern(a, r, beta, slip, v);
            // Consistency of the pattern: all violators change at once for the first
            // iterations (fast in practice), then only the lowest-index one (Murty's rule).
            let all_at_once = it <= n + 2;
            let mut first_violation = None;
            let mut any = false;
            for i in 0..n {
                let new = match slip[i] {
                    Slip::Forward if v[i] < -vtol && beta[i] > 0.0 => Some(Slip::Stuck),
                    Slip::Backward if v[i] > vtol && beta[i] > 0.0 => Some(Slip::Stuck),
                    Slip::Stuck => {
                        let col = &a[i * n..(i + 1) * n]; // row i of symmetric A
                        let av: f64 = self.free.iter().map(|&j| col[j] * v[j]).sum();
                        let lam = av - r[i];
                        let tol = beta[i] * 1e-12 + 1e-300;
                        if lam > beta[i] + tol {
                            Some(Slip::Backward)
                        } else if lam < -beta[i] - tol {
                            Some(Slip::Forward)
                        } else {
                            None
                        }
                    }
                    _ => None,
                };
                if let Some(s) = new {
                    any = true;
                    if all_at_once {
                        slip[i] = s;
                    } else if first_violation.is_none() {
                        first_violation = Some((i, s));
                    }
                }
            }
            if !any {
                return SolveReport {
                    iterations: it,
                    fallback: false,
                };
            }
            if let Some((i, s)) = first_violation {
                slip[i] = s;
            }
        }
        coordinate_descent(a, r, beta, v);
        for i in 0..n {
            slip[i] = if v[i] > 0.0 {
                Slip::Forward
            } else if v[i] < 0.0 {
                Slip::Backward
            } else {
                Slip::Stuck
            };
        }
        SolveReport {
            iterations: cap,
            fallback: true,
        }
    }

    /// v for one pattern: v_S = 0, A_FF v_F = r_F + λ_F.
    fn solve_pattern(&mut self, a: &[f64], r: &[f64], beta: &[f64], slip: &[Slip], v: &mut [f64]) {
        let n = r.len();
        self.free.clear();
        for i in 0..n {
            v[i] = 0.0;
            if slip[i] != Slip::Stuck {
                self.free.push(i);
            }
        }
        let m = self.free.len();
        if m == 0 {
            return;
        }
        let sub = &mut self.sub[..m * m];
        for (ci, &i) in self.free.iter().enumerate() {
            let row = &mut sub[ci * m..ci * m + ci + 1];
            let col = &a[i * n..(i + 1) * n]; // symmetric: column i = row i
            for (x, &j) in row.iter_mut().zip(&self.free) {
                *x = col[j];
            }
            self.rhs[ci] = r[i]
                + match slip[i] {
                    Slip::Forward => -beta[i],
                    Slip::Backward => beta[i],
                    Slip::Stuck => 0.0,
                };
        }
        let rhs = &mut self.rhs[..m];
        // Fixed-size kernels for the usual chain lengths (fully unrolled, no bounds checks),
        // the general one otherwise; both compute the same factorisation in the same order.
        macro_rules! fixed {
            ($($k:literal)*) => {
                match m {
                    $($k => spd_solve_fixed::<$k>(sub, rhs),)*
                    _ => {
                        cholesky_in_place(sub, m, &mut self.inv_diag[..m]);
                        chol_solve(sub, &self.inv_diag[..m], m, rhs);
                    }
                }
            };
        }
        fixed!(1 2 3 4 5 6 7 8 9 10 11 12);
        for (ci, &i) in self.free.iter().enumerate() {
            v[i] = self.rhs[ci];
        }
    }
}

/// Solve the `M`×`M` SPD system whose lower triangle is in `s` (row-major) in place in `b`
/// by Cholesky, with compile-time size. Same arithmetic order as the general kernels.
fn spd_solve_fixed<const M: usize>(s: &[f64], b: &mut [f64]) {
    let mut l = [[0.0f64; M]; M];
    for i in 0..M {
        l[i][..=i].copy_from_slice(&s[i * M..i * M + i + 1]);
    }
    let mut inv = [0.0f64; M];
    for i in 0..M {
        for j in 0..i {
            let mut dot = 0.0;
            for k in 0..j {
                dot += l[i][k] * l[j][k];
            }
            l[i][j] = (l[i][j] - dot) * inv[j];
        }
        let mut sq = 0.0;
        for k in 0..i {
            sq += l[i][k] * l[i][k];
        }
        let d = (l[i][i] - sq).max(1e-300).sqrt();
        l[i][i] = d;
        inv[i] = 1.0 / d;
    }
    let mut x = [0.0f64; M];
    x.copy_from_slice(&b[..M]);
    for i in 0..M {
        let mut dot = 0.0;
        for k in 0..i {
            dot += l[i][k] * x[k];
        }
        x[i] = (x[i] - dot) * inv[i];
    }
    for i in (0..M).rev() {
        let xi = x[i] * inv[i];
        x[i] = xi;
        for k in 0..i {
            x[k] -= l[i][k] * xi;
        }
    }
    b[..M].copy_from_slice(&x);
}

/// Solve L Lᵀ x = b in place (row-major lower L, reciprocal diagonal given).
fn chol_solve(l: &[f64], inv_diag: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let row = &l[i * n..i * n + i];
        let dot: f64 = row.iter().zip(&b[..i]).map(|(x, y)| x * y).sum();
        b[i] = (b[i] - dot) * inv_diag[i];
    }
    for i in (0..n).rev() {
        let xi = b[i] * inv_diag[i];
        b[i] = xi;
        let row = &l[i * n..i * n + i];
        for (bk, lik) in b[..i].iter_mut().zip(row) {
            *bk -= lik * xi;
        }
    }
}

/// In-place Cholesky of a row-major symmetric `m`×`m` matrix (lower factor overwrites the
/// lower triangle), with the reciprocal diagonal.
fn cholesky_in_place(s: &mut [f64], m: usize, inv_diag: &mut [f64]) {
    for i in 0..m {
        let (done, row_i) = s.split_at_mut(i * m);
        let row_i = &mut row_i[..m];
        for j in 0..i {
            let row_j = &done[j * m..j * m + j];
            let dot: f64 = row_i[..j].iter().zip(row_j).map(|(x, y)| x * y).sum();
            row_i[j] = (row_i[j] - dot) * inv_diag[j];
        }
        let sq: f64 = row_i[..i].iter().map(|x| x * x).sum();
        let d = (row_i[i] - sq).max(1e-300).sqrt();
        row_i[i] = d;
        inv_diag[i] = 1.0 / d;
    }
}

/// Cyclic coordinate descent on min ½vᵀAv − rᵀv + Σβᵢ|vᵢ| (soft thresholding), from the
/// current `v`, until the largest update is below round-off or 100 000 sweeps.
fn coordinate_descent(a: &[f64], r: &[f64], beta: &[f64], v: &mut [f64]) {
    let n = r.len();
    let scale = v.iter().map(|x| x.abs()).fold(1e-300, f64::max);
    for _ in 0..100_000 {
        let mut change: f64 = 0.0;
        for i in 0..n {
            let mut g = r[i];
            for j in 0..n {
                if j != i {
                    g -= a[i + j * n] * v[j];
                }
            }
            let aii = a[i + i * n];
            let new = if g > beta[i] {
                (g - beta[i]) / aii
            } else if g < -beta[i] {
                (g + beta[i]) / aii
            } else {
                0.0
            };
            change = change.max((new - v[i]).abs());
            v[i] = new;
        }
        if change <= 1e-15 * scale {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Objective of the convex problem, for optimality checks.
    fn objective(a: &[f64], r: &[f64], beta: &[f64], v: &[f64]) -> f64 {
        let n = r.len();
        let mut o = 0.0;
        for i in 0..n {
            for j in 0..n {
                o += 0.5 * v[i] * a[i + j * n] * v[j];
            }
            o -= r[i] * v[i] - beta[i] * v[i].abs();
        }
        o
    }

    fn random_spd(n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let b: Vec<f64> = (0..n * n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += b[i + k * n] * b[j + k * n];
                }
                a[i + j * n] = s + if i == j { 0.1 } else { 0.0 };
            }
        }
        a
    }

    #[test]
    fn solution_satisfies_coulomb_complementarity_and_minimises_the_convex_problem() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for trial in 0..200 {
            let n = 1 + trial % 12;
            let a = random_spd(n, &mut rng);
            let r: Vec<f64> = (0..n).map(|_| rng.random_range(-3.0..3.0)).collect();
            let beta: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..2.0)).collect();
            let mut slip = vec![Slip::Stuck; n];
            let mut v = vec![0.0; n];
            let mut s = FrictionSolver::new(n);
            let rep = s.solve(&a, &r, &beta, &mut slip, &mut v);
            // λ = A v − r must satisfy the bounds and complementarity.
            for i in 0..n {
                let lam: f64 = (0..n).map(|j| a[i + j * n] * v[j]).sum::<f64>() - r[i];
                assert!(lam.abs() <= beta[i] * (1.0 + 1e-9) + 1e-12, "trial {trial}");
                if v[i] > 1e-12 {
                    assert!((lam + beta[i]).abs() < 1e-9, "trial {trial}");
                } else if v[i] < -1e-12 {
                    assert!((lam - beta[i]).abs() < 1e-9, "trial {trial}");
                }
            }
            // No coordinate perturbation improves the objective.
            let o = objective(&a, &r, &beta, &v);
            for i in 0..n {
                for d in [-1e-5, 1e-5] {
                    let mut w = v.clone();
                    w[i] += d;
                    assert!(objective(&a, &r, &beta, &w) >= o - 1e-12, "trial {trial}");
                }
            }
            assert!(rep.iterations >= 1);
        }
    }

    #[test]
    fn stiction_holds_when_the_load_is_below_the_bound() {
        let a = vec![2.0, 0.5, 0.5, 1.0];
        let r = vec![0.3, -0.2];
        let beta = vec![1.0, 1.0];
        let mut slip = vec![Slip::Forward, Slip::Backward];
        let mut v = vec![0.0; 2];
        FrictionSolver::new(2).solve(&a, &r, &beta, &mut slip, &mut v);
        assert_eq!(v, vec![0.0, 0.0]);
        assert_eq!(slip, vec![Slip::Stuck, Slip::Stuck]);
    }
}
