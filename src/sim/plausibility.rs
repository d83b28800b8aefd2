//! Plausibility checks before long work: does the simulator's step resolve the finger, and
//! how long will the work take? [`check`] answers in words, one warning per finding, for the
//! CLI (`softpid experiment`, `simulate`, `run`: `warning: …` on stderr, never blocking) and
//! the app (a confirmation dialog before a job that would warn).
//!
//! **Resolution.** The integrator's own rules (`plant::SimSettings`, docs/architecture.md §3)
//! decide which mode a step must resolve: symplectic Euler (the start phase, `--fine`) is
//! stable only for ω·h < 2 and is run at ω_max·h ≤ 1, so its step must resolve the *fastest*
//! mode; the trapezoidal and midpoint rules are unconditionally stable and are held to
//! ω₁·h ≤ `mode_phase` (period error (ω₁h)²/12 of the *first* mode), the higher modes being
//! followed only as far as the step allows. A step resolves modes up to
//! f = ω/(2π) = 1/(2π·h) (symplectic Euler) or `mode_phase`/(2π·h) (implicit schemes).
//! When the finger's mode lies beyond that, the finger refines its sub-step automatically
//! (accurate, but slower): [`check`] warns once the refinement is [`REFINEMENT_WARN`]× or
//! more, which no finger near the presets needs (the SoMo finger needs none; stiffness ×100
//! needs 7.4× on the trapezoidal step). An implicit scheme without `mode_phase` is not
//! refined: a first mode with ω₁·h > 1 is then not followed at all, and [`check`] says the
//! results will not be trustworthy.
//!
//! **Time.** The estimate counts the sub-steps the work will take (per sample ⌈ts/h⌉ with
//! the finger's effective sub-steps, the start phase on a fresh start) and multiplies by a
//! measured cost per sub-step, [`SUBSTEP_COST_S`] for the 10-joint SoMo finger, scaled by
//! (joints/10)² and ×[`MIDPOINT_PASSES`] for the iterated midpoint rule. Measured on 2 shared
//! cores, in the release and the test (dev, opt-level 1) builds alike: 0.8–1.6 µs per
//! sub-step of the bare finger, 2.4 µs with the closed loop around it; the default pipeline
//! (`softpid run`, 5152 s of finger time in 4.1 million sub-steps) is estimated at 4 s and
//! takes 3.5–10 s; the 1e9-stiffness experiment (22.1 million sub-steps) at 22 s and takes
//! 17 s. The estimate is good to a factor of about 2 either way: enough to say "minutes, not
//! milliseconds". [`check`] warns above [`LONG_WORK_S`].
//!
//! Deterministic: the estimate is arithmetic on the finger and the work, no timing here.

use super::reference::Scenario;
use crate::experiment::PrbsDesign;
use crate::plant::{Finger, FingerDef, OdeMethod, SimSettings};

/// Wall time of one sub-step of the 10-joint SoMo finger, s (see the module header).
pub const SUBSTEP_COST_S: f64 = 1.0e-6;

/// Joint count [`SUBSTEP_COST_S`] was measured at; the cost scales with (joints/this)².
pub const COST_JOINTS: usize = 10;

/// Cost factor of the iterated implicit midpoint rule over one trapezoidal pass (measured
/// 11× on the moving SoMo finger; it iterates up to 50 passes).
pub const MIDPOINT_PASSES: f64 = 10.0;

/// Estimated wall time beyond which [`check`] warns, s.
pub const LONG_WORK_S: f64 = 10.0;

/// Sub-step refinement (nominal step / effective step) from which [`check`] names the mode
/// the step does not resolve.
pub const REFINEMENT_WARN: f64 = 10.0;

/// Finger runs of the thesis scenario the plant verification takes (measured on the default
/// pipeline: 5152 s of finger time in all, 4390 s of it the verification, about 88 runs of
/// 50 s; the count depends on how many candidates reach the plant cases).
pub const VERIFY_RUNS: usize = 90;

/// Extra finger runs of the thesis scenario `--tune-on-plant` adds (the `sim` benches:
/// 16 s against 3.5 s without it, about 3.5× the verification).
pub const TUNE_ON_PLANT_RUNS: usize = 350;

/// One piece of work on the finger: `runs` runs of `samples` samples at `ts`.
#[derive(Debug, Clone, PartialEq)]
pub struct Work {
    /// What it is, as a sentence names it ("the experiment").
    pub what: String,
    /// Sample time, s.
    pub ts: f64,
    /// Samples per run.
    pub samples: usize,
    /// Number of runs.
    pub runs: usize,
    /// Each run starts from the straight finger (the start phase applies), not at rest.
    pub fresh: bool,
}

impl Work {
    /// A PRBS experiment (fresh start), `runs` times (the identification's extra trials).
    /// An invalid design is zero samples (the run itself reports why).
    pub fn experiment(what: impl Into<String>, design: &PrbsDesign, runs: usize) -> Self {
        Self {
            what: what.into(),
            ts: design.ts,
            samples: design.total_samples().unwrap_or(0),
            runs,
            fresh: true,
        }
    }

    /// `runs` closed-loop runs of `scenario` at `ts` from the finger at rest.
    pub fn closed_loop(what: impl Into<String>, scenario: &Scenario, ts: f64, runs: usize) -> Self {
        let samples = if ts.is_finite() && ts > 0.0 {
            scenario.windows(ts).step.1
        } else {
            0
        };
        Self {
            what: what.into(),
            ts,
            samples,
            runs,
            fresh: false,
        }
    }

    /// Simulated seconds of all runs.
    pub fn simulated_s(&self) -> f64 {
        self.samples as f64 * self.ts * self.runs as f64
    }
}

/// What [`check`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Plausibility {
    /// The warnings, each a sentence (no trailing period), e.g. "the experiment will take
    /// about 22 s (…)".
    pub warnings: Vec<String>,
    /// Sub-steps the work takes.
    pub substeps: f64,
    /// Estimated wall time, s.
    pub estimate_s: f64,
    /// The finger's (first, fastest) modal frequency at u = 0, Hz (None when the modal
    /// analysis fails).
    pub modes_hz: Option<(f64, f64)>,
}

impl Plausibility {
    /// The warnings as one sentence, joined by "; " (empty when there are none).
    pub fn sentence(&self) -> String {
        self.warnings.join("; ")
    }
}

/// Check `work` on the finger `def` simulated with `settings` (see the module header). A
/// finger or settings that do not build give no warnings: the work itself then reports the
/// error, by the field.
pub fn check(def: &FingerDef, settings: &SimSettings, work: &[Work]) -> Plausibility {
    let mut out = Plausibility {
        warnings: Vec::new(),
        substeps: 0.0,
        estimate_s: 0.0,
        modes_hz: None,
    };
    let Ok(finger) = Finger::new(def, settings) else {
        return out;
    };
    let (h_main, h_start) = finger.sub_steps();
    // A sample is never split into sub-steps longer than itself: the steps in use are at
    // most the shortest sample time of the work.
    let ts_min = work
        .iter()
        .map(|w| w.ts)
        .filter(|t| t.is_finite() && *t > 0.0)
        .fold(f64::INFINITY, f64::min);
    let uses_start = settings.start_duration > 0.0 && work.iter().any(|w| w.fresh);
    let uses_main = work
        .iter()
        .any(|w| !w.fresh || (w.samples as f64) * w.ts > settings.start_duration + 1e-12);
    match finger.modal_frequencies_hz(0.0) {
        Ok(f) => {
            let (f1, fmax) = (
                f.first().copied().unwrap_or(0.0),
                f.last().copied().unwrap_or(0.0),
            );
            out.modes_hz = Some((f1, fmax));
            let mut parts = Vec::new();
            let start = Phase {
                scheme: settings.start_integrator,
                nominal: settings.start_step.min(ts_min),
                effective: h_start.min(ts_min),
                name: "start step",
            };
            let main = Phase {
                scheme: settings.integrator,
                nominal: settings.max_step.min(ts_min),
                effective: h_main.min(ts_min),
                name: "step",
            };
            let both = uses_start && uses_main;
            for (used, phase) in [(uses_start, start), (uses_main, main)] {
                let phase = Phase {
                    name: if both { phase.name } else { "step" },
                    ..phase
                };
                if used && let Some(p) = phase.finding(settings.mode_phase, f1, fmax) {
                    parts.push(p);
                }
            }
            if !parts.is_empty() {
                out.warnings.push(parts.join("; "));
            }
        }
        Err(e) => out.warnings.push(format!(
            "the finger's modal frequencies cannot be computed at u = 0 ({e}): the sub-step is not refined for its modes, and symplectic Euler goes unstable beyond ω·h = 2"
        )),
    }
    let n = def.links.count.max(1) as f64;
    let per = |scheme: OdeMethod| {
        let k = SUBSTEP_COST_S * (n / COST_JOINTS as f64).powi(2);
        if scheme == OdeMethod::ImplicitMidpoint {
            k * MIDPOINT_PASSES
        } else {
            k
        }
    };
    let mut cost = 0.0;
    for w in work {
        if !(w.ts.is_finite() && w.ts > 0.0) || w.samples == 0 || w.runs == 0 {
            continue;
        }
        let start_samples = if w.fresh && settings.start_duration > 0.0 {
            (((settings.start_duration - 1e-12) / w.ts).ceil().max(0.0) as usize).min(w.samples)
        } else {
            0
        };
        let main_samples = w.samples - start_samples;
        let s_start = start_samples as f64 * substeps_per_sample(w.ts, h_start);
        let s_main = main_samples as f64 * substeps_per_sample(w.ts, h_main);
        let runs = w.runs as f64;
        out.substeps += runs * (s_start + s_main);
        cost +=
            runs * (s_start * per(settings.start_integrator) + s_main * per(settings.integrator));
    }
    out.estimate_s = cost;
    if cost > LONG_WORK_S {
        let whats: Vec<&str> = work
            .iter()
            .filter(|w| w.runs > 0 && w.samples > 0)
            .map(|w| w.what.as_str())
            .collect();
        let simulated: f64 = work.iter().map(Work::simulated_s).sum();
        out.warnings.push(format!(
            "{} will take about {} ({} sub-steps for {} of simulated time)",
            join_and(&whats),
            duration(cost),
            count(out.substeps),
            duration(simulated)
        ));
    }
    out
}

/// One phase of the integration: its scheme, the settings' step and the finger's.
#[derive(Debug, Clone, Copy)]
struct Phase {
    scheme: OdeMethod,
    nominal: f64,
    effective: f64,
    name: &'static str,
}

impl Phase {
    /// The mode this phase's step does not resolve, in words (None when it does, or when
    /// the refinement it needs is below [`REFINEMENT_WARN`]).
    fn finding(&self, mode_phase: Option<f64>, f1: f64, fmax: f64) -> Option<String> {
        let two_pi = 2.0 * std::f64::consts::PI;
        let factor = self.nominal / self.effective;
        match (self.scheme, mode_phase) {
            (OdeMethod::SymplecticEuler, _) => (fmax > 1.0 / (two_pi * self.nominal)
                && factor >= REFINEMENT_WARN)
                .then(|| {
                    format!(
                        "the finger's fastest mode, {}, is beyond what the {} {} resolves ({}: symplectic Euler needs ω·h ≤ 1): it steps at {} instead ({:.0}× finer)",
                        hz(fmax),
                        secs(self.nominal),
                        self.name,
                        hz(1.0 / (two_pi * self.nominal)),
                        secs(self.effective),
                        factor
                    )
                }),
            (_, Some(m)) => (f1 > m / (two_pi * self.nominal) && factor >= REFINEMENT_WARN)
                .then(|| {
                    format!(
                        "the finger's first mode, {}, is beyond what the {} {} resolves ({} at ω₁·h ≤ {m}): it steps at {} instead ({:.0}× finer)",
                        hz(f1),
                        secs(self.nominal),
                        self.name,
                        hz(m / (two_pi * self.nominal)),
                        secs(self.effective),
                        factor
                    )
                }),
            (_, None) => {
                let wh = two_pi * f1 * self.nominal;
                let rule = if self.scheme == OdeMethod::ImplicitMidpoint {
                    "the midpoint rule"
                } else {
                    "the trapezoidal rule"
                };
                (wh > 1.0).then(|| {
                    format!(
                        "the finger's first mode, {}, is beyond what the {} {} resolves ({} at ω₁·h ≤ 1) and the settings do not refine the step (no mode_phase): at ω₁·h = {wh:.2} {rule} does not follow that mode and the results are not to be trusted",
                        hz(f1),
                        secs(self.nominal),
                        self.name,
                        hz(1.0 / (two_pi * self.nominal)),
                    )
                })
            }
        }
    }
}

/// Sub-steps per sample of `ts` with the largest sub-step `h` (as the finger divides it).
fn substeps_per_sample(ts: f64, h: f64) -> f64 {
    if !(h.is_finite() && h > 0.0) {
        return 1.0;
    }
    ((ts / h) - 1e-9).ceil().max(1.0)
}

/// `x` to three significant digits, trailing zeros dropped.
fn sig3(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = x.abs().log10().floor() as i32;
    let prec = (2 - digits).max(0) as usize;
    let s = format!("{x:.prec$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A frequency: "14930 Hz", "6.37 Hz".
fn hz(f: f64) -> String {
    if f >= 1000.0 {
        format!("{f:.0} Hz")
    } else {
        format!("{} Hz", sig3(f))
    }
}

/// A step length: "1.25 ms", "100 µs", "533 ns".
fn secs(h: f64) -> String {
    if h >= 1.0 {
        format!("{} s", sig3(h))
    } else if h >= 1e-3 {
        format!("{} ms", sig3(h * 1e3))
    } else if h >= 1e-6 {
        format!("{} µs", sig3(h * 1e6))
    } else {
        format!("{} ns", sig3(h * 1e9))
    }
}

/// A wall or simulated duration: "22 s", "12 min", "3.4 h".
fn duration(s: f64) -> String {
    if s < 120.0 {
        format!("{} s", sig3(s))
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{} h", sig3(s / 3600.0))
    }
}

/// A count: "22.1 million", "4500".
fn count(n: f64) -> String {
    if n >= 1e9 {
        format!("{} billion", sig3(n / 1e9))
    } else if n >= 1e6 {
        format!("{} million", sig3(n / 1e6))
    } else {
        format!("{n:.0}")
    }
}

/// "a", "a and b", "a, b and c".
fn join_and(items: &[&str]) -> String {
    match items {
        [] => "the work".to_string(),
        [a] => a.to_string(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_as_a_person_writes_them() {
        assert_eq!(hz(14930.15), "14930 Hz");
        assert_eq!(hz(6.3662), "6.37 Hz");
        assert_eq!(hz(127.32), "127 Hz");
        assert_eq!(secs(1.25e-3), "1.25 ms");
        assert_eq!(secs(1e-4), "100 µs");
        assert_eq!(secs(5.33e-7), "533 ns");
        assert_eq!(duration(22.14), "22.1 s");
        assert_eq!(duration(600.0), "10 min");
        assert_eq!(count(22_146_780.0), "22.1 million");
        assert_eq!(join_and(&["a", "b", "c"]), "a, b and c");
    }

    #[test]
    fn sub_steps_per_sample_divide_as_the_finger_does() {
        assert_eq!(substeps_per_sample(0.01, 1.25e-3), 8.0);
        assert_eq!(substeps_per_sample(0.01, 1e-4), 100.0);
        assert_eq!(substeps_per_sample(0.01, 0.02), 1.0);
    }
}
