//! "Verdict": the report's first words — which controller the session carries, how it was
//! chosen (the recommended candidate, chosen by the user, none qualified, not verified) and
//! what it does on the nonlinear finger, in one sentence built from the stored results:
//!
//! "Chosen controller: NAME (recommended: …) — tracks the ramp at R cm RMSE after the first
//! flip (worst case W cm over the plant cases); no hunting; survives the 0.25 cm step."
//!
//! or, for a controller that hunts, "… hunts at f Hz, ±A cm; …: not recommended (…)". R and W
//! are ramp RMSEs after the first flip in cm (two significant digits), f the dominant
//! frequency of the hold in Hz (two decimals) and A the amplitude of that line in cm (the
//! hunting threshold is 2A ≥ 0.01 cm, docs/architecture.md §3.10). Nothing is re-run: every
//! number comes from the session's verification table or, without one, its closed-loop run.

use crate::report::document::{Block, h, p};
use crate::report::text::fmt_sig;
use crate::session::{AdoptionKind, Session};
use crate::sim::{CandidateResult, RunMetrics, Scenario};

/// The plant clauses of one run: "tracks the ramp at 0.00040 cm RMSE after the first flip;
/// no hunting; survives the 0.25 cm step" (`step` is the step's height in cm, `None`: no
/// step check).
pub(crate) fn plant_clauses(m: &RunMetrics, worst: Option<f64>, step: Option<f64>) -> String {
    let mut out = format!(
        "tracks the ramp at {} cm RMSE after the first flip",
        fmt_sig(m.after_first_flip.rmse, 2)
    );
    if let Some(w) = worst {
        out.push_str(&format!(
            " (worst case {} cm over the plant cases)",
            fmt_sig(w, 2)
        ));
    }
    if !m.stable {
        out.push_str(&match m.diverged_at {
            Some(t) => format!("; diverges at t = {t:.1} s"),
            None => "; diverges".to_string(),
        });
        return out;
    }
    out.push_str(&match m.hold {
        None => "; no hold check".to_string(),
        Some(hc) if hc.holds_still() => "; no hunting".to_string(),
        Some(hc) if hc.hunting => format!(
            "; hunts at {:.2} Hz, ±{} cm",
            hc.freq_y_hz,
            fmt_sig(hc.amp_y, 2)
        ),
        Some(hc) => format!(
            "; oscillates at {:.2} Hz, ±{} cm in the hold (over the 0.005 cm margin for 2A)",
            hc.freq_y_hz,
            fmt_sig(hc.amp_y, 2)
        ),
    });
    if let (Some(h), Some(sc)) = (step, m.step) {
        let hs = fmt_sig(h, 2);
        out.push_str(&if sc.ok {
            format!("; survives the {hs} cm step")
        } else if sc.diverged {
            format!("; diverges after the {hs} cm step")
        } else {
            format!("; fails the {hs} cm step")
        });
    }
    out
}

/// A candidate's plant clauses and, when it does not qualify, ": not recommended" with the
/// reasons the clauses do not already say.
pub(crate) fn candidate_clauses(c: &CandidateResult) -> String {
    let step = Scenario::thesis(0.0).step;
    let worst = c
        .robust
        .as_ref()
        .filter(|r| !r.cases.is_empty())
        .map(|r| r.worst_rmse);
    let mut out = plant_clauses(&c.metrics, worst, step);
    let v = c.verdict();
    if !v.qualifies {
        // The hold, step and divergence clauses are said above.
        let said: Vec<String> = c.metrics.failure_clauses("0.25 cm step");
        let rest: Vec<String> = v
            .reasons
            .into_iter()
            .filter(|r| !said.contains(r))
            .collect();
        out.push_str(": not recommended");
        if !rest.is_empty() {
            out.push_str(&format!(" ({})", rest.join("; ")));
        }
    }
    out
}

/// The verdict sentence of the session (see the module header).
pub fn sentence(s: &Session) -> String {
    if s.controller.result.is_none() {
        return "No controller has been designed in this session yet.".into();
    }
    let v = s.verification.result.as_ref();
    let adopted = s.verification.adopted.as_ref();
    let chosen = adopted
        .and_then(|a| a.candidate)
        .and_then(|i| v.and_then(|v| v.candidates.get(i)));
    let recommended = v.and_then(|v| v.recommended.and_then(|i| v.candidates.get(i)));
    match (adopted, chosen) {
        (Some(a), Some(c)) => {
            let how = match a.kind {
                AdoptionKind::Recommended => {
                    "recommended: it qualifies on the plant with the lowest worst-case ramp RMSE"
                        .to_string()
                }
                _ => "chosen by the user".to_string(),
            };
            let mut out = format!(
                "Chosen controller: {} ({how}) — {}.",
                c.candidate.name,
                candidate_clauses(c)
            );
            if a.kind != AdoptionKind::Recommended
                && let Some(r) = recommended
                && r.candidate.name != c.candidate.name
            {
                out.push_str(&format!(
                    " The recommended candidate is {} ({} cm RMSE after the first flip).",
                    r.candidate.name,
                    fmt_sig(r.metrics.after_first_flip.rmse, 2)
                ));
            }
            out
        }
        (Some(a), None) => format!(
            "Chosen controller: {} (none qualified: the tuned design is kept, NOT VERIFIED on the plant) — {}.",
            a.name, a.verdict
        ),
        (None, _) => {
            let mut out = match v {
                Some(_) => {
                    "The controller is the Tune step's own, not adopted from the candidate table"
                        .to_string()
                }
                None => "The controller has NOT been verified on the plant (no candidate table)"
                    .to_string(),
            };
            match s.simulation.result.as_ref() {
                Some(r) => out.push_str(&format!(
                    "; on the finger it {}.",
                    plant_clauses(&r.controller.metrics, None, r.scenario.step)
                )),
                None => out.push('.'),
            }
            if let Some(r) = recommended {
                out.push_str(&format!(
                    " The recommended candidate is {} ({} cm RMSE after the first flip).",
                    r.candidate.name,
                    fmt_sig(r.metrics.after_first_flip.rmse, 2)
                ));
            }
            out
        }
    }
}

/// The verdict section: a heading and the sentence.
pub(crate) fn section(s: &Session, b: &mut Vec<Block>) {
    h(b, "Verdict");
    p(b, sentence(s));
}
