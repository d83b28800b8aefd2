//! Root locus of 1 + K·L(z) = 0: the closed-loop poles as one real gain K ≥ 0 varies.
//!
//! Every case is a pencil P₀(z) + K·P₁(z) ([`LocusProblem`]):
//! * [`LocusGain::Overall`]: K scales the whole loop L = C·G (PID zeros fixed; K = 1 is the
//!   design), P₀ = D_C·D_G, P₁ = N_C·N_G;
//! * [`LocusGain::Kp`] / [`LocusGain::Ki`] / [`LocusGain::Kd`]: with C = (kp·p + ki·i + kd·d)/den
//!   ([`super::pid::PidParts`]), the chosen gain is K and the others keep their values, e.g.
//!   for kp: P₀ = den·D_G + (ki·i + kd·d)·N_G, P₁ = p·N_G.
//!
//! Poles along the locus come from warm-started Aberth–Ehrlich iterations (continuation
//! from the previous gain; companion-matrix eigenvalues if that fails) and are sorted into
//! branches by minimum-distance matching with the previous gain, so a branch never jumps.
//! [`LocusProblem::adaptive_locus`] bisects every gain step whose largest relative pole move
//! |Δz|/max(1, |z|) exceeds a bound, which concentrates samples near breakaway points
//! (where poles move like √(K − K₀)) and near the exact unit-circle crossings, which are
//! inserted as samples too. [`LocusProblem::stable_intervals`] gives every K interval with
//! all poles strictly inside the circle, exactly: its endpoints are the crossings.

use serde::{Deserialize, Serialize};

use super::ControlError;
use super::pid::Pid;
use super::tf::Tf;
use super::ultimate::{self, Crossing, UltimatePoint};
use crate::poly::roots::{aberth, aberth_refine, is_schur_stable};
use crate::poly::{C64, Poly};

/// Which quantity the locus varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LocusGain {
    /// The overall loop gain (K = 1 is the design).
    Overall,
    /// kp, with ki and kd fixed.
    Kp,
    /// ki, with kp and kd fixed.
    Ki,
    /// kd, with kp and ki fixed.
    Kd,
}

impl LocusGain {
    /// Every varied gain, in the order the Tune step offers them.
    pub const ALL: [LocusGain; 4] = [
        LocusGain::Overall,
        LocusGain::Kp,
        LocusGain::Ki,
        LocusGain::Kd,
    ];

    /// Display name ("overall K", "kp", "ki", "kd").
    pub fn name(self) -> &'static str {
        match self {
            LocusGain::Overall => "overall K",
            LocusGain::Kp => "kp",
            LocusGain::Ki => "ki",
            LocusGain::Kd => "kd",
        }
    }
}

/// A root-locus problem: closed-loop characteristic polynomial P₀ + K·P₁.
#[derive(Debug, Clone, PartialEq)]
pub struct LocusProblem {
    /// P₀ (the characteristic polynomial at K = 0).
    pub p0: Poly,
    /// P₁ (what K multiplies).
    pub p1: Poly,
    /// Sample time (s).
    pub ts: f64,
}

/// An open gain interval (lo, hi); `hi = None` means unbounded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GainInterval {
    /// Lower end (≥ 0).
    pub lo: f64,
    /// Upper end; `None` = ∞.
    pub hi: Option<f64>,
}

/// Sampled root locus: `branches[b][i]` is pole b at `gains[i]`.
#[derive(Debug, Clone, PartialEq)]
pub struct RootLocus {
    /// Gains, ascending.
    pub gains: Vec<f64>,
    /// Poles by branch.
    pub branches: Vec<Vec<C64>>,
}

/// Options of [`LocusProblem::adaptive_locus`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveOptions {
    /// Smallest positive gain of the initial geometric grid.
    pub k_min: f64,
    /// Largest gain.
    pub k_max: f64,
    /// Points of the initial geometric grid.
    pub initial: usize,
    /// Cap on the total number of samples.
    pub max_points: usize,
    /// Largest relative pole move between neighbouring samples.
    pub max_step: f64,
}

impl AdaptiveOptions {
    /// Defaults for a range (0, k_max]: 100 initial points from k_max·1e-4, at most 4000
    /// samples, pole moves ≤ 0.02.
    pub fn up_to(k_max: f64) -> Self {
        Self {
            k_min: k_max * 1e-4,
            k_max,
            initial: 100,
            max_points: 4000,
            max_step: 0.02,
        }
    }
}

impl LocusProblem {
    /// 1 + K·L for a loop L = N/D.
    pub fn of_loop(l: &Tf) -> Self {
        Self {
            p0: l.den().clone(),
            p1: l.num().clone(),
            ts: l.ts(),
        }
    }

    /// The loop of a PID on a plant, varying `gain` (see the module header).
    pub fn of_pid(pid: &Pid, plant: &Tf, gain: LocusGain) -> Result<Self, ControlError> {
        let ts = plant.ts();
        if (pid.config().ts - ts).abs() > 1e-12 * ts {
            return Err(ControlError::SampleTimeMismatch(pid.config().ts, ts));
        }
        let (ng, dg) = (plant.num(), plant.den());
        if gain == LocusGain::Overall {
            let l = pid.tf()?.series(plant)?;
            return Ok(Self::of_loop(&l));
        }
        let parts = pid.parts();
        let g = pid.gains();
        let (fixed, varied) = match gain {
            LocusGain::Kp => (&parts.i.scale(g.ki) + &parts.d.scale(g.kd), parts.p.clone()),
            LocusGain::Ki => (&parts.p.scale(g.kp) + &parts.d.scale(g.kd), parts.i.clone()),
            _ => (&parts.p.scale(g.kp) + &parts.i.scale(g.ki), parts.d.clone()),
        };
        Ok(Self {
            p0: &(&parts.den * dg) + &(&fixed * ng),
            p1: &varied * ng,
            ts,
        })
    }

    /// P₀ + K·P₁.
    pub fn char_poly(&self, k: f64) -> Poly {
        &self.p0 + &self.p1.scale(k)
    }

    /// True when every closed-loop pole at gain K is strictly inside the unit circle.
    pub fn is_stable(&self, k: f64) -> bool {
        is_schur_stable(&self.char_poly(k))
    }

    /// Every gain K > 0 with a pole on the circle (exact, see [`super::ultimate`]).
    pub fn crossings(&self) -> Result<Vec<Crossing>, ControlError> {
        ultimate::crossings(&self.p0, &self.p1, self.ts)
    }

    /// The smallest such gain, with ωu and Pu.
    pub fn ultimate(&self) -> Result<Option<UltimatePoint>, ControlError> {
        ultimate::ultimate(&self.p0, &self.p1, self.ts)
    }

    /// Gains where the degree of P₀ + K·P₁ drops (a pole passes through ∞), K > 0.
    fn degree_drops(&self) -> Vec<f64> {
        let n = self.p0.degree().max(self.p1.degree());
        let (a, b) = (self.p0.coeff(n), self.p1.coeff(n));
        if b != 0.0 && -a / b > 0.0 {
            vec![-a / b]
        } else {
            Vec::new()
        }
    }

    /// Every open interval of K > 0 on which the closed loop is stable (endpoints: the exact
    /// crossings). Adjacent intervals separated by a tangential touch stay separate.
    pub fn stable_intervals(&self) -> Result<Vec<GainInterval>, ControlError> {
        let mut bps: Vec<f64> = self.crossings()?.iter().map(|c| c.k).collect();
        bps.extend(self.degree_drops());
        bps.sort_by(f64::total_cmp);
        bps.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(b.abs()));
        let mut out = Vec::new();
        let mut lo = 0.0;
        for hi in bps.iter().copied().map(Some).chain(std::iter::once(None)) {
            let probe = match hi {
                Some(h) => 0.5 * (lo + h),
                None => {
                    if lo > 0.0 {
                        2.0 * lo
                    } else {
                        1.0
                    }
                }
            };
            if self.is_stable(probe) {
                out.push(GainInterval { lo, hi });
            }
            if let Some(h) = hi {
                lo = h;
            }
        }
        Ok(out)
    }

    fn degree(&self) -> usize {
        self.p0.degree().max(self.p1.degree())
    }

    /// Closed-loop poles at K, warm-started from `init` when given.
    fn roots_at(&self, k: f64, init: Option<&[C64]>) -> Result<Vec<C64>, ControlError> {
        let n = self.degree();
        let mut kk = k;
        let mut p = self.char_poly(kk);
        // At a degree drop, nudge K so the number of poles stays n.
        let mut tries = 0;
        while p.degree() < n || p.leading().abs() <= 1e-13 * p.norm_inf() {
            kk = if kk == 0.0 { 1e-12 } else { kk * (1.0 + 1e-9) };
            p = self.char_poly(kk);
            tries += 1;
            if tries > 5 {
                break;
            }
        }
        if p.degree() < n {
            return Err(ControlError::Improper {
                what: "root-locus pencil",
                num: self.p1.degree(),
                den: self.p0.degree(),
            });
        }
        if let Some(init) = init
            && let Some(r) = aberth(&p, Some(init), 60)
        {
            return Ok(r);
        }
        Ok(p.roots()?)
    }

    /// Poles at the given gains (ascending order recommended), sorted into branches.
    pub fn locus(&self, gains: &[f64]) -> Result<RootLocus, ControlError> {
        let n = self.degree();
        let c0: Vec<f64> = (0..=n).map(|k| self.p0.coeff(k)).collect();
        let c1: Vec<f64> = (0..=n).map(|k| self.p1.coeff(k)).collect();
        let scale = c0.iter().chain(&c1).fold(0.0f64, |m, c| m.max(c.abs()));
        let mut coef = vec![0.0; n + 1];
        let mut branches = vec![Vec::with_capacity(gains.len()); n];
        let mut prev: Vec<C64> = Vec::new();
        let mut cur: Vec<C64> = vec![C64::new(0.0, 0.0); n];
        let mut used = vec![false; n];
        for &k in gains {
            for (i, c) in coef.iter_mut().enumerate() {
                *c = c0[i] + k * c1[i];
            }
            let healthy = coef[n].abs() > 1e-13 * scale.max(k.abs() * scale);
            let r = if !prev.is_empty() && healthy {
                cur.copy_from_slice(&prev);
                if aberth_refine(&coef, &mut cur, 60) {
                    None
                } else {
                    Some(self.roots_at(k, Some(&prev))?)
                }
            } else {
                Some(self.roots_at(k, (!prev.is_empty()).then_some(&prev[..]))?)
            };
            if prev.is_empty() {
                prev = r.unwrap_or_else(|| cur.clone());
            } else {
                let found = r.as_deref().unwrap_or(&cur);
                if found.len() != n {
                    return Err(ControlError::RootsNotConverged { degree: n });
                }
                match_into(&mut prev, found, &mut used);
            }
            for (b, z) in prev.iter().enumerate() {
                branches[b].push(*z);
            }
        }
        Ok(RootLocus {
            gains: gains.to_vec(),
            branches,
        })
    }

    /// Adaptive locus on [0, k_max]: geometric grid plus the exact crossings, bisected
    /// until no pole moves more than `max_step` (relative) between samples or the sample
    /// cap is reached.
    pub fn adaptive_locus(&self, opt: &AdaptiveOptions) -> Result<RootLocus, ControlError> {
        if !(opt.k_max.is_finite() && opt.k_max > 0.0 && opt.k_min > 0.0 && opt.k_min < opt.k_max) {
            return Err(ControlError::InvalidParameter {
                name: "k_max",
                value: opt.k_max,
                why: "needs 0 < k_min < k_max < ∞",
            });
        }
        let mut ks = vec![0.0];
        let m = opt.initial.max(2);
        let ratio = (opt.k_max / opt.k_min).powf(1.0 / (m - 1) as f64);
        ks.extend((0..m).map(|i| opt.k_min * ratio.powi(i as i32)));
        for c in self.crossings()? {
            if c.k < opt.k_max {
                ks.extend([c.k * (1.0 - 1e-6), c.k, c.k * (1.0 + 1e-6)]);
            }
        }
        ks.sort_by(f64::total_cmp);
        ks.dedup();
        let base = self.locus(&ks)?;
        let n = base.branches.len();
        let mut pts: Vec<(f64, Vec<C64>)> = (0..ks.len())
            .map(|i| (ks[i], (0..n).map(|b| base.branches[b][i]).collect()))
            .collect();
        for _pass in 0..40 {
            let mut inserts: Vec<(usize, f64, Vec<C64>)> = Vec::new();
            for i in 0..pts.len() - 1 {
                if pts.len() + inserts.len() >= opt.max_points {
                    break;
                }
                let (k0, k1) = (pts[i].0, pts[i + 1].0);
                if k1 - k0 <= 1e-12 * k1 {
                    continue;
                }
                if max_move(&pts[i].1, &pts[i + 1].1) > opt.max_step {
                    let km = 0.5 * (k0 + k1);
                    let r = self.roots_at(km, Some(&pts[i].1))?;
                    inserts.push((i + 1, km, match_to(&pts[i].1, r)));
                }
            }
            if inserts.is_empty() {
                break;
            }
            for (idx, k, r) in inserts.into_iter().rev() {
                pts.insert(idx, (k, r));
            }
            for i in 1..pts.len() {
                let r = std::mem::take(&mut pts[i].1);
                pts[i].1 = match_to(&pts[i - 1].1, r);
            }
        }
        let mut branches = vec![Vec::with_capacity(pts.len()); n];
        for (_, r) in &pts {
            for (b, z) in r.iter().enumerate() {
                branches[b].push(*z);
            }
        }
        Ok(RootLocus {
            gains: pts.iter().map(|p| p.0).collect(),
            branches,
        })
    }
}

/// Largest relative move |Δz|/max(1, |z|) between two branch-ordered pole sets.
fn max_move(a: &[C64], b: &[C64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm() / x.norm().max(1.0))
        .fold(0.0, f64::max)
}

/// Overwrite `prev` with `cur` reordered to follow it (greedy minimum-distance assignment,
/// O(n³) scans, no allocation; `used` is scratch of length n).
fn match_into(prev: &mut [C64], cur: &[C64], used: &mut [bool]) {
    let n = prev.len();
    used.iter_mut().for_each(|u| *u = false);
    let mut assigned = [false; 64];
    let mut out_small = [C64::new(0.0, 0.0); 64];
    if n > 64 {
        let v = match_to(prev, cur.to_vec());
        prev.copy_from_slice(&v);
        return;
    }
    for _ in 0..n {
        let mut best = (f64::INFINITY, 0, 0);
        for (i, p) in prev.iter().enumerate() {
            if assigned[i] {
                continue;
            }
            for (j, c) in cur.iter().enumerate() {
                if !used[j] {
                    let d = (p - c).norm_sqr();
                    if d < best.0 {
                        best = (d, i, j);
                    }
                }
            }
        }
        let (_, i, j) = best;
        assigned[i] = true;
        used[j] = true;
        out_small[i] = cur[j];
    }
    prev.copy_from_slice(&out_small[..n]);
}

/// Reorder `cur` to follow `prev` (greedy minimum-distance assignment over all pairs).
fn match_to(prev: &[C64], cur: Vec<C64>) -> Vec<C64> {
    let n = prev.len();
    if cur.len() != n {
        return cur;
    }
    let mut pairs: Vec<(f64, usize, usize)> = Vec::with_capacity(n * n);
    for (i, p) in prev.iter().enumerate() {
        for (j, c) in cur.iter().enumerate() {
            pairs.push(((p - c).norm_sqr(), i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = vec![C64::new(f64::NAN, f64::NAN); n];
    let mut used_p = vec![false; n];
    let mut used_c = vec![false; n];
    let mut left = n;
    for (_, i, j) in pairs {
        if !used_p[i] && !used_c[j] {
            out[i] = cur[j];
            used_p[i] = true;
            used_c[j] = true;
            left -= 1;
            if left == 0 {
                break;
            }
        }
    }
    out
}
