//! The Tune step's derived view: everything the screen shows about the current controller on
//! the chosen model, recomputed synchronously on every edit (it costs well under 2 ms).
//!
//! The loop is L(z) = C(z)·G(z) with C the PID of the step's [`PidConfig`] (parallel form,
//! kp + ki·Ts/(z−1) + kd·(z−1)/Ts, times Ts/(z−1) with the extra integrator) and G the model
//! as stored (docs/architecture.md §3). The ultimate point is that of the P-only loop kp·G (or
//! kp·Ts/(z−1)·G with the extra integrator), the one the tuning rules start from. The root
//! locus varies the chosen [`LocusGain`] K ≥ 0 from 0 to a few times its current value.

use crate::control::analysis::LoopAnalysis;
use crate::control::design::{LoopDesign, analyse};
use crate::control::ultimate::ultimate_p_only;
use crate::control::{C64, LocusGain, LocusProblem, Pid, PidConfig, Tf, UltimatePoint};

/// Length of the model step response shown, in s.
pub const STEP_SECONDS: f64 = crate::control::design::STEP_SECONDS;
/// Number of gains on the root-locus grid.
pub const LOCUS_POINTS: usize = 160;

/// What the Tune screen shows.
#[derive(Debug, Clone, Default)]
pub struct TuneView {
    /// Ultimate point of the P-only loop (None: never reaches the unit circle).
    pub ultimate: Option<UltimatePoint>,
    /// Analysis of the designed loop.
    pub analysis: Option<LoopAnalysis>,
    /// Open-loop poles of the locus problem (K = 0), as (re, im).
    pub ol_poles: Vec<(f64, f64)>,
    /// Open-loop zeros of the locus problem (K → ∞), as (re, im).
    pub ol_zeros: Vec<(f64, f64)>,
    /// Root-locus branches, each a list of (re, im) points for increasing K.
    pub branches: Vec<Vec<(f64, f64)>>,
    /// The gain K of each branch point (the same grid for every branch).
    pub locus_gains: Vec<f64>,
    /// Current value of the varied gain K (where the closed-loop poles sit on the locus).
    pub locus_k: f64,
    /// Largest K on the locus grid.
    pub locus_k_max: f64,
    /// Closed-loop unit-step response of the model, (t, y).
    pub step: Vec<(f64, f64)>,
    /// Thesis ramp reference, (t, r).
    pub ramp_r: Vec<(f64, f64)>,
    /// Closed-loop ramp response of the model, (t, y).
    pub ramp_y: Vec<(f64, f64)>,
    /// RMSE of the model ramp response, cm.
    pub ramp_rmse: Option<f64>,
    /// Steady-state ramp error for slope 0.1 cm/s (None: unbounded or unstable).
    pub ramp_ess: Option<f64>,
    /// The loop design the figures above come from ([`analyse`]).
    pub design: Option<LoopDesign>,
    /// Why something could not be computed.
    pub error: Option<String>,
}

/// A point of the root locus found by [`TuneView::nearest_on_locus`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocusPoint {
    /// The varied gain K there.
    pub k: f64,
    /// Distance from the query point, in the z-plane.
    pub distance: f64,
    /// Index of the branch into [`TuneView::branches`].
    pub branch: usize,
    /// The point on the branch, (re, im).
    pub at: (f64, f64),
}

fn pts(v: &[C64]) -> Vec<(f64, f64)> {
    v.iter().map(|z| (z.re, z.im)).collect()
}

fn series(ts: f64, y: &[f64]) -> Vec<(f64, f64)> {
    y.iter()
        .enumerate()
        .map(|(k, &v)| (k as f64 * ts, v))
        .collect()
}

impl TuneView {
    /// Compute the view of `cfg` on `plant`, varying `gain` on the locus. `ultimate` is
    /// reused when given (it depends only on the plant and the extra integrator).
    pub fn compute(
        plant: &Tf,
        cfg: &PidConfig,
        gain: LocusGain,
        ultimate: Option<Option<UltimatePoint>>,
    ) -> Self {
        let mut v = TuneView::default();
        let ts = plant.ts();
        v.ultimate = match ultimate {
            Some(u) => u,
            None => match ultimate_p_only(plant, cfg.extra_integrator) {
                Ok(u) => u,
                Err(e) => {
                    v.error = Some(format!("ultimate point: {e}"));
                    None
                }
            },
        };
        let pid = match Pid::new(cfg.clone()) {
            Ok(p) => p,
            Err(e) => {
                v.error = Some(e.to_string());
                return v;
            }
        };
        // The one analysis of softpid (`softpid tune`, the session and the report use it).
        let design = match analyse(plant, cfg) {
            Ok(d) => d,
            Err(e) => {
                v.error = Some(format!("loop analysis: {e}"));
                return v;
            }
        };
        v.ramp_ess = design.ramp_ess;
        v.analysis = Some(design.analysis.clone());
        // Root locus of the chosen gain.
        v.locus_k = match gain {
            LocusGain::Overall => 1.0,
            LocusGain::Kp => cfg.kp,
            LocusGain::Ki => cfg.ki,
            LocusGain::Kd => cfg.kd,
        };
        match LocusProblem::of_pid(&pid, plant, gain) {
            Ok(p) => {
                let mut k_max = 3.0 * v.locus_k.abs().max(1e-9);
                if gain == LocusGain::Overall {
                    k_max = k_max.max(3.0);
                }
                if let Ok(Some(u)) = p.ultimate() {
                    k_max = k_max.max(1.5 * u.ku);
                }
                v.locus_k_max = k_max;
                // Denser near K = 0, where the poles move fastest.
                let ks: Vec<f64> = (0..LOCUS_POINTS)
                    .map(|i| {
                        let s = i as f64 / (LOCUS_POINTS - 1) as f64;
                        k_max * s * s
                    })
                    .collect();
                if let Ok(r0) = p.char_poly(0.0).roots() {
                    v.ol_poles = pts(&r0);
                }
                let p1 = p.char_poly(1.0);
                let p0 = p.char_poly(0.0);
                let num = &p1 - &p0;
                if let Ok(z) = num.roots() {
                    v.ol_zeros = pts(&z);
                }
                match p.locus(&ks) {
                    Ok(rl) => {
                        v.branches = rl.branches.iter().map(|b| pts(b)).collect();
                        v.locus_gains = rl.gains;
                    }
                    Err(e) => v.error = Some(format!("root locus: {e}")),
                }
            }
            Err(e) => v.error = Some(format!("root locus: {e}")),
        }
        // Model responses, only for a stable loop (an unstable one just blows up).
        if let Some(r) = &design.responses {
            v.step = series(ts, &r.step);
            v.ramp_rmse = Some(r.ramp_rmse);
            v.ramp_y = series(ts, &r.ramp_y);
            v.ramp_r = series(ts, &r.ramp_r);
        }
        v.design = Some(design);
        v
    }

    /// The locus point nearest to `(re, im)` in the z-plane, on `branch` only when given:
    /// its gain K, interpolated linearly along the branch segment it lies on. None without
    /// a locus (or when `branch` does not exist).
    pub fn nearest_on_locus(&self, re: f64, im: f64, branch: Option<usize>) -> Option<LocusPoint> {
        let mut best: Option<LocusPoint> = None;
        for (bi, b) in self.branches.iter().enumerate() {
            if branch.is_some_and(|want| want != bi) {
                continue;
            }
            for (i, w) in b.windows(2).enumerate() {
                let (Some(&k0), Some(&k1)) = (self.locus_gains.get(i), self.locus_gains.get(i + 1))
                else {
                    continue;
                };
                let (dx, dy) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
                let len2 = dx * dx + dy * dy;
                let s = if len2 > 0.0 {
                    (((re - w[0].0) * dx + (im - w[0].1) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (px, py) = (w[0].0 + s * dx, w[0].1 + s * dy);
                let d = (re - px).hypot(im - py);
                if d.is_finite() && best.is_none_or(|b| d < b.distance) {
                    best = Some(LocusPoint {
                        k: k0 + s * (k1 - k0),
                        distance: d,
                        branch: bi,
                        at: (px, py),
                    });
                }
            }
        }
        best
    }

    /// Closed-loop poles as (re, im).
    pub fn closed_loop_poles(&self) -> Vec<(f64, f64)> {
        self.analysis
            .as_ref()
            .map(|a| a.poles.iter().map(|p| (p.re, p.im)).collect())
            .unwrap_or_default()
    }
}
