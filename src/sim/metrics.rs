//! Metrics of a closed-loop trace (e = r − y in cm, u in input units, t in s, N samples).
//!
//! Over the main reference (and again from its first flip on):
//! RMSE = √(Σe²/N), IAE = Σ|e|·ts (cm·s), ISE = Σe²·ts (cm²·s), max |e|.
//! Control effort = Σ|u_k − u_{k−1}| (the input's total variation, input units): what noise,
//! hunting and aggressive derivative action cost the actuator. Time in saturation = ts × the
//! number of samples flagged saturated. Ramp steady-state error per segment (between flips):
//! the mean of e over the segment's second half (the first half holds the flip transient);
//! a type-1 loop shows ±slope/Kv there, a type-2 loop ≈ 0.
//! Steps: overshoot (% of the step), 2 % settling time, as [`crate::control::response`].
//!
//! Plant checks (the reason the finger is simulated at all, see [`Scenario`]):
//! * **Hold**: over the last 5 s of the hold, the peak-to-peak of y and of u and their
//!   dominant frequency (largest DFT amplitude of the mean-removed window, on a 0.05 Hz grid
//!   from 0.2 Hz to the Nyquist frequency). Hunting is measured on what it is, the dominant
//!   line: its peak-to-peak 2A (A the DFT amplitude). The loop **hunts** (a stick–slip limit
//!   cycle) when 2A ≥ [`HUNT_2A`] = 0.01 cm; it **holds still** only when 2A ≤ [`QUALIFY_2A`]
//!   = 0.005 cm, a factor-2 margin below the hunting threshold, so a verdict is not a coin toss
//!   at it. Measurement noise alone cannot fail it: white noise of σ spreads over the window's
//!   N/2 lines, so its largest line has 2A ≈ 2σ·√(2 ln(N/2)·2/N) ≈ 0.0006 cm at σ = 0.002 cm and
//!   N = 500 (the peak-to-peak of y, 0.011 cm there, is reported but judges nothing).
//! * **Step**: after the reference step, `step_ok` unless the loop diverged, its max |e| over
//!   the last 5 s exceeds the step height (it neither settled nor stayed near the new value),
//!   or the input saturated for more than [`STEP_SATURATION_MAX`] = 2 s of the step part or
//!   at all in its last 5 s (saturation in a step must be bounded and recovered).
//! * **Saturation on the reference**: a run whose input saturates anywhere on its main
//!   reference (the ramp) fails: a controller that tracks only by sitting at the actuator's
//!   limit is never recommended (docs/architecture.md §3.12).
//!
//! [`Scenario`]: super::Scenario

use serde::{Deserialize, Serialize};

use super::reference::{Scenario, Windows};
use super::runner::{Sample, Trace};
use crate::control::response::step_metrics;

/// 2A of the hold's dominant line (cm) from which the loop hunts.
pub const HUNT_2A: f64 = 0.01;

/// 2A of the hold's dominant line (cm) up to which the loop holds still: the qualification's
/// margin, half of [`HUNT_2A`].
pub const QUALIFY_2A: f64 = 0.005;

/// Length of the window at the end of the hold and of the step in which the checks look (s).
pub const CHECK_WINDOW: f64 = 5.0;

/// Longest time the input may saturate in a step part (s); none in its last [`CHECK_WINDOW`].
pub const STEP_SATURATION_MAX: f64 = 2.0;

/// Tracking metrics over one window.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WindowMetrics {
    /// Samples in the window.
    pub n: usize,
    /// √(mean e²), cm.
    pub rmse: f64,
    /// Σ|e|·ts, cm·s.
    pub iae: f64,
    /// Σe²·ts, cm²·s.
    pub ise: f64,
    /// max |e|, cm.
    pub max_abs_error: f64,
    /// Σ|Δu|, input units.
    pub control_effort: f64,
    /// Time with u at a limit, s.
    pub saturated_s: f64,
}

/// The signed mean error over the second half of one segment between flips.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SegmentError {
    /// Segment start, s.
    pub start: f64,
    /// Segment end, s.
    pub end: f64,
    /// Mean e over the second half, cm.
    pub mean_error: f64,
}

/// Residual oscillation during the hold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HoldCheck {
    /// Peak-to-peak of y over the window, cm.
    pub ptp_y: f64,
    /// Peak-to-peak of u over the window.
    pub ptp_u: f64,
    /// Dominant frequency of y, Hz.
    pub freq_y_hz: f64,
    /// Amplitude of that component of y, cm.
    pub amp_y: f64,
    /// Dominant frequency of u, Hz.
    pub freq_u_hz: f64,
    /// A sustained oscillation: 2A ≥ [`HUNT_2A`] (see the module header).
    pub hunting: bool,
}

impl HoldCheck {
    /// Peak-to-peak of the dominant line, 2A in cm.
    pub fn line_ptp(&self) -> f64 {
        2.0 * self.amp_y
    }

    /// Holds still with the margin: 2A ≤ [`QUALIFY_2A`].
    pub fn holds_still(&self) -> bool {
        self.line_ptp() <= QUALIFY_2A
    }

    /// The verdict clause when it does not hold still: "hunts at 0.75 Hz in the hold, 2A
    /// 0.1117 cm", or "oscillates … (over the 0.005 cm margin)" below the hunting threshold.
    pub fn failure_clause(&self) -> Option<String> {
        if self.holds_still() {
            return None;
        }
        let (f, a) = (self.freq_y_hz, self.line_ptp());
        Some(if self.hunting {
            format!("hunts at {f:.2} Hz in the hold, 2A {a:.4} cm")
        } else {
            format!(
                "oscillates at {f:.2} Hz in the hold, 2A {a:.4} cm (over the {QUALIFY_2A} cm margin)"
            )
        })
    }
}

/// Outcome of the reference step after the hold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepCheck {
    /// Overshoot in % of the step height.
    pub overshoot_pct: f64,
    /// 2 % settling time after the step, s (`None`: never settled).
    pub settling_time: Option<f64>,
    /// Fraction of the last 5 s with u saturated.
    pub saturated_fraction: f64,
    /// Time with u saturated over the whole step part, s.
    #[serde(default)]
    pub saturated_s: f64,
    /// max |e| over the last 5 s, cm.
    pub max_abs_error_end: f64,
    /// The loop diverged after the step: the run hit the divergence bound, or its error over
    /// the last 5 s exceeds the step height (an oscillation that grew instead of settling).
    pub diverged: bool,
    /// Survived (see the module header).
    pub ok: bool,
}

impl StepCheck {
    /// The verdict clause when the step named `name` (e.g. "0.25 cm step") is not survived.
    pub fn failure_clause(&self, name: &str) -> Option<String> {
        match self {
            s if s.ok => None,
            s if s.diverged => Some(format!("diverges after the {name}")),
            s if s.saturated_s > STEP_SATURATION_MAX || s.saturated_fraction > 0.0 => {
                Some(format!(
                    "saturates for {:.2} s after the {name} (at most {STEP_SATURATION_MAX} s, none in its last 5 s)",
                    s.saturated_s
                ))
            }
            s => Some(format!(
                "fails the {name} (max |e| {:.4} cm over its last 5 s)",
                s.max_abs_error_end
            )),
        }
    }
}

/// Everything measured on one run of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// The main reference and the hold ran without hitting the divergence bound (a
    /// divergence after the reference step only fails [`RunMetrics::step`]).
    pub stable: bool,
    /// Time of divergence, s.
    pub diverged_at: Option<f64>,
    /// Over the whole main reference.
    pub main: WindowMetrics,
    /// From the first flip of the main reference to its end.
    pub after_first_flip: WindowMetrics,
    /// Ramp (or any flipping reference) steady-state error per segment.
    pub segments: Vec<SegmentError>,
    /// Step metrics when the main reference is a step (overshoot %, settling s).
    pub main_step: Option<(f64, Option<f64>)>,
    /// The hold check (`None` without a hold, or when the run diverged before it ended).
    pub hold: Option<HoldCheck>,
    /// The step check (`None` without a step); a divergence before or during it fails it.
    pub step: Option<StepCheck>,
}

impl RunMetrics {
    /// Mean |segment error| over the ramp segments after the first, cm: the measured
    /// steady-state ramp error (`None` with fewer than two segments).
    pub fn measured_ramp_error(&self) -> Option<f64> {
        let s = self.segments.get(1..).filter(|s| !s.is_empty())?;
        Some(s.iter().map(|g| g.mean_error.abs()).sum::<f64>() / s.len() as f64)
    }

    /// Residual peak-to-peak of y in the hold (cm); `None` without a hold result.
    pub fn hold_ptp(&self) -> Option<f64> {
        self.hold.map(|h| h.ptp_y)
    }

    /// True when the hold showed hunting (2A ≥ [`HUNT_2A`]).
    pub fn hunting(&self) -> bool {
        self.hold.is_some_and(|h| h.hunting)
    }

    /// The verdict clauses of this run's own checks, in order: divergence, the hold (when it
    /// does not hold still) and, when the run was stable, its step (named `step`); empty when
    /// it passes them all.
    pub fn failure_clauses(&self, step: &str) -> Vec<String> {
        let mut r = Vec::new();
        if !self.stable {
            r.push(match self.diverged_at {
                Some(t) => format!("diverged at t = {t:.1} s"),
                None => "diverged".to_string(),
            });
        }
        if self.main.saturated_s > 0.0 {
            r.push(format!(
                "saturates on the reference for {:.2} s (the input sits at the actuator's limit)",
                self.main.saturated_s
            ));
        }
        r.extend(self.hold.and_then(|h| h.failure_clause()));
        if self.stable {
            r.extend(self.step.and_then(|s| s.failure_clause(step)));
        }
        r
    }

    /// True when the hold stayed within the qualification margin (2A ≤ [`QUALIFY_2A`]), or
    /// there was no hold and the run is stable.
    pub fn holds_still(&self) -> bool {
        match self.hold {
            Some(h) => h.holds_still(),
            None => self.stable,
        }
    }

    /// True when the input saturated somewhere on the main reference.
    pub fn saturates_on_reference(&self) -> bool {
        self.main.saturated_s > 0.0
    }

    /// True when the step check passed (or there was none and the run is stable).
    pub fn step_ok(&self) -> bool {
        match self.step {
            Some(s) => s.ok,
            None => self.stable,
        }
    }
}

/// Window metrics over samples (ts s apart).
pub fn window_metrics(s: &[Sample], ts: f64) -> WindowMetrics {
    let n = s.len();
    if n == 0 {
        return WindowMetrics::default();
    }
    let (mut se, mut sa, mut m, mut eff, mut sat) = (0.0, 0.0, 0.0_f64, 0.0, 0usize);
    for (i, x) in s.iter().enumerate() {
        se += x.e * x.e;
        sa += x.e.abs();
        m = m.max(x.e.abs());
        if i > 0 {
            eff += (x.u - s[i - 1].u).abs();
        }
        sat += usize::from(x.saturated);
    }
    WindowMetrics {
        n,
        rmse: (se / n as f64).sqrt(),
        iae: sa * ts,
        ise: se * ts,
        max_abs_error: m,
        control_effort: eff,
        saturated_s: sat as f64 * ts,
    }
}

/// Peak-to-peak of a signal.
pub fn peak_to_peak(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    hi - lo
}

/// Dominant frequency (Hz) and its sinusoid amplitude of the mean-removed signal `x` sampled
/// every `ts` s: the largest |X(f)| on a 0.05 Hz grid from 0.2 Hz to the Nyquist frequency,
/// A = 2|X(f)|/N. `(0, 0)` for fewer than 4 samples.
///
/// |X(f)|² by the Goertzel recursion sₙ = dₙ + 2cos(ω) sₙ₋₁ − sₙ₋₂,
/// |X|² = s²_{N−1} + s²_{N−2} − 2cos(ω) s_{N−1} s_{N−2}, four grid frequencies per pass over
/// the samples (independent recursions, so the loop is not bound by one dependency chain).
pub fn dominant_frequency(x: &[f64], ts: f64) -> (f64, f64) {
    const LANES: usize = 4;
    let n = x.len();
    if n < 4 {
        return (0.0, 0.0);
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let nyq = 0.5 / ts;
    let mut grid = Vec::new();
    let mut f = 0.2;
    while f <= nyq + 1e-9 {
        grid.push(f);
        f += 0.05;
    }
    let (mut best_f, mut best_a) = (0.0, 0.0);
    for chunk in grid.chunks(LANES) {
        let mut coeff = [0.0; LANES];
        for (c, f) in coeff.iter_mut().zip(chunk) {
            *c = 2.0 * (2.0 * std::f64::consts::PI * f * ts).cos();
        }
        let (mut s1, mut s2) = ([0.0; LANES], [0.0; LANES]);
        for v in &d {
            for j in 0..LANES {
                let s0 = v + coeff[j] * s1[j] - s2[j];
                s2[j] = s1[j];
                s1[j] = s0;
            }
        }
        for (j, f) in chunk.iter().enumerate() {
            let p = s1[j] * s1[j] + s2[j] * s2[j] - coeff[j] * s1[j] * s2[j];
            let a = 2.0 * p.max(0.0).sqrt() / n as f64;
            if a > best_a {
                best_a = a;
                best_f = *f;
            }
        }
    }
    (best_f, best_a)
}

/// The hold check over the last [`CHECK_WINDOW`] s of `s` (the hold's samples).
pub fn hold_check(s: &[Sample], ts: f64) -> HoldCheck {
    let w = ((CHECK_WINDOW / ts).round() as usize).min(s.len());
    let tail = &s[s.len() - w..];
    let y: Vec<f64> = tail.iter().map(|x| x.y).collect();
    let u: Vec<f64> = tail.iter().map(|x| x.u).collect();
    let ptp_y = peak_to_peak(&y);
    let (fy, ay) = dominant_frequency(&y, ts);
    let (fu, _) = dominant_frequency(&u, ts);
    HoldCheck {
        ptp_y,
        ptp_u: peak_to_peak(&u),
        freq_y_hz: fy,
        amp_y: ay,
        freq_u_hz: fu,
        hunting: 2.0 * ay >= HUNT_2A,
    }
}

/// The step check over the step part `s` of a run (step of `height` cm); `complete` is false
/// when the run diverged before the step part ended.
pub fn step_check(s: &[Sample], ts: f64, height: f64, complete: bool) -> StepCheck {
    let r0 = s.first().map_or(0.0, |x| x.r - height);
    let y: Vec<f64> = s.iter().map(|x| x.y - r0).collect();
    let sm = step_metrics(&y, height, ts);
    let w = ((CHECK_WINDOW / ts).round() as usize).min(s.len());
    let tail = &s[s.len() - w..];
    let sat = tail.iter().filter(|x| x.saturated).count() as f64 / w.max(1) as f64;
    let sat_s = s.iter().filter(|x| x.saturated).count() as f64 * ts;
    let me = tail.iter().fold(0.0_f64, |m, x| m.max(x.e.abs()));
    StepCheck {
        overshoot_pct: sm.overshoot_pct,
        settling_time: sm.settling_time,
        saturated_fraction: sat,
        saturated_s: sat_s,
        max_abs_error_end: me,
        diverged: !complete || me > height.abs(),
        ok: complete
            && !s.is_empty()
            && sat == 0.0
            && sat_s <= STEP_SATURATION_MAX
            && me <= height.abs(),
    }
}

/// Score a trace of `scenario` (flip times from its main reference).
pub fn run_metrics(trace: &Trace, scenario: &Scenario) -> RunMetrics {
    let ts = trace.ts;
    let w: Windows = scenario.windows(ts);
    let s = &trace.samples;
    let n = s.len();
    let clip = |a: usize, b: usize| (a.min(n), b.min(n));
    let (m0, m1) = clip(w.main.0, w.main.1);
    let main = window_metrics(&s[m0..m1], ts);
    let flips = scenario.main.flip_times();
    let first_flip = flips
        .first()
        .map_or(0, |t| (t / ts).round() as usize)
        .min(m1);
    let after_first_flip = window_metrics(&s[first_flip..m1], ts);
    let mut bounds = vec![0.0];
    bounds.extend(flips.iter().copied());
    bounds.push(scenario.main.duration());
    let mut segments = Vec::new();
    if !matches!(scenario.main, super::Reference::Step { .. }) {
        for b in bounds.windows(2) {
            let i0 = (((b[0] + b[1]) / 2.0) / ts).round() as usize;
            let i1 = ((b[1] / ts).round() as usize).min(m1);
            if i1 > i0 {
                let mean = s[i0..i1].iter().map(|x| x.e).sum::<f64>() / (i1 - i0) as f64;
                segments.push(SegmentError {
                    start: b[0],
                    end: b[1],
                    mean_error: mean,
                });
            }
        }
    }
    let main_step = match scenario.main {
        super::Reference::Step {
            initial,
            height,
            at,
            ..
        } if height != 0.0 => {
            let i0 = ((at / ts).round() as usize).min(m1);
            let y: Vec<f64> = s[i0..m1].iter().map(|x| x.y - initial).collect();
            let sm = step_metrics(&y, height, ts);
            Some((sm.overshoot_pct, sm.settling_time))
        }
        _ => None,
    };
    let diverged_at = trace.divergence_time();
    let hold =
        (w.hold.1 > w.hold.0 && n >= w.hold.1).then(|| hold_check(&s[w.hold.0..w.hold.1], ts));
    let step = scenario.step.map(|h| {
        let (a, b) = clip(w.step.0, w.step.1);
        step_check(&s[a..b], ts, h, !trace.diverged() && n >= w.step.1)
    });
    // A divergence during the step part fails the step check, not the tracking run.
    let stable = match trace.status {
        super::RunOutcome::Diverged { k, .. } => scenario.step.is_some() && k >= w.step.0,
        // An external plant that failed proves nothing: the run does not count as stable.
        super::RunOutcome::Failed { .. } => false,
        _ => true,
    };
    RunMetrics {
        stable,
        diverged_at,
        main,
        after_first_flip,
        segments,
        main_step,
        hold,
        step,
    }
}
