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
    sub: Vec<f64>,
    rhs: Vec<f64>,
    lambda: Vec<f64>,
}

impl FrictionSolver {
    /// Buffers for `n` joints.
    pub fn new(n: usize) -> Self {
        Self {
            free: Vec::with_capacity(n),
            sub: vec![0.0; n * n],
            rhs: vec![0.0; n],
            lambda: vec![0.0; n],
        }
    }

    /// Solve A v = r + λ with Coulomb complementarity; `a` is n×n column-major SPD, `beta`
    /// the impulse bounds, `slip` the warm start (updated to the solution's pattern), `v` the
    /// output velocities.
    pub fn solve(
        &mut self,
        a: &[f64],
        r: &[f64],
        beta: &[f64],
        slip: &mut [Slip],
        v: &mut [f64],
    ) -> SolveReport {
        let n = r.len();
        if beta.iter().all(|&b| b == 0.0) {
            slip.iter_mut().for_each(|s| *s = Slip::Forward);
            self.free.clear();
            self.free.extend(0..n);
            self.lambda[..n].iter_mut().for_each(|l| *l = 0.0);
            self.solve_free(a, r, v);
            for i in 0..n {
                slip[i] = if v[i] >= 0.0 { Slip::Forward } else { Slip::Backward };
            }
            return SolveReport {
                iterations: 1,
                fallback: false,
            };
        }
        // A joint without friction can never stick.
        for i in 0..n {
            if beta[i] == 0.0 && slip[i] == Slip::Stuck {
                slip[i] = Slip::Forward;
            }
        }
        let vscale = r.iter().map(|x| x.abs()).fold(0.0, f64::max)
            / (0..n).map(|i| a[i + i * n]).fold(f64::INFINITY, f64::min).max(1e-300);
        let vtol = 1e-13 * vscale.max(1e-300);
        let cap = 4 * n + 16;
        for it in 1..=cap {
            self.free.clear();
            for i in 0..n {
                match slip[i] {
                    Slip::Stuck => self.lambda[i] = 0.0,
                    Slip::Forward => {
                        self.free.push(i);
                        self.lambda[i] = -beta[i];
                    }
                    Slip::Backward => {
                        self.free.push(i);
                        self.lambda[i] = beta[i];
                    }
                }
            }
            self.solve_free(a, r, v);
            // Check consistency; collect violations.
            let mut first_violation = None;
            let mut any = false;
            let all_at_once = it <= n + 2;
            for i in 0..n {
                let new = match slip[i] {
                    Slip::Forward if v[i] < -vtol && beta[i] > 0.0 => Some(Slip::Stuck),
                    Slip::Backward if v[i] > vtol && beta[i] > 0.0 => Some(Slip::Stuck),
                    Slip::Stuck => {
                        let mut av = 0.0;
                        for &j in &self.free {
                            av += a[i + j * n] * v[j];
                        }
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
                for i in 0..n {
                    if slip[i] == Slip::Stuck {
                        v[i] = 0.0;
                    }
                }
                return SolveReport {
                    iterations: it,
                    fallback: false,
                };
            }
            if let Some((i, s)) = first_violation {
                slip[i] = s;
            }
        }
        self.coordinate_descent(a, r, beta, v);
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

    /// Solve the free block A_FF v_F = r_F + λ_F (λ of sliding joints), v = 0 elsewhere,
    /// by an in-place Cholesky factorisation of the sub-matrix.
    fn solve_free(&mut self, a: &[f64], r: &[f64], v: &mut [f64]) {
        let n = r.len();
        let f = &self.free;
        let m = f.len();
        for x in v.iter_mut() {
            *x = 0.0;
        }
        if m == 0 {
            return;
        }
        let s = &mut self.sub;
        for (cj, &j) in f.iter().enumerate() {
            for (ci, &i) in f.iter().enumerate().skip(cj) {
                s[ci + cj * m] = a[i + j * n];
            }
        }
        // Lower Cholesky, column by column.
        for j in 0..m {
            let mut d = s[j + j * m];
            for k in 0..j {
                d -= s[j + k * m] * s[j + k * m];
            }
            let d = d.max(1e-300).sqrt();
            s[j + j * m] = d;
            let inv = 1.0 / d;
            for i in j + 1..m {
                let mut x = s[i + j * m];
                for k in 0..j {
                    x -= s[i + k * m] * s[j + k * m];
                }
                s[i + j * m] = x * inv;
            }
        }
        let y = &mut self.rhs;
        for (ci, &i) in f.iter().enumerate() {
            y[ci] = r[i] + self.lambda[i];
        }
        // Forward then backward substitution.
        for i in 0..m {
            let mut x = y[i];
            for k in 0..i {
                x -= s[i + k * m] * y[k];
            }
            y[i] = x / s[i + i * m];
        }
        for i in (0..m).rev() {
            let mut x = y[i];
            for k in i + 1..m {
                x -= s[k + i * m] * y[k];
            }
            y[i] = x / s[i + i * m];
        }
        for (ci, &i) in f.iter().enumerate() {
            v[i] = y[ci];
        }
    }

    /// Cyclic coordinate descent on min ½vᵀAv − rᵀv + Σβᵢ|vᵢ| (soft thresholding), from the
    /// current `v`, until the largest update is below round-off or 100 000 sweeps.
    fn coordinate_descent(&mut self, a: &[f64], r: &[f64], beta: &[f64], v: &mut [f64]) {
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
