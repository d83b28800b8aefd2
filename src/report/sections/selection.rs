//! "Controller selection": the stored plant verification — every candidate's ramp RMSE
//! after the first flip (cm), hold peak-to-peak (cm), hunting frequency (Hz), step check and
//! verdict — which controller the session carries and how it was chosen, and the thesis
//! Ziegler–Nichols design beside it.

use crate::report::document::{Block, h, p, table};
use crate::report::text::fmt_num;
use crate::session::Session;
use crate::sim::CandidateResult;

/// "Controller selection": the candidate table on the plant, the verdicts in words, which
/// controller the session carries and how it was chosen, the thesis ZN design beside it.
pub(crate) fn section(s: &Session, b: &mut Vec<Block>) {
    h(b, "Controller selection");
    let Some(v) = &s.verification.result else {
        p(
            b,
            "The controller has not been verified on the plant in this session (no candidate table): the controller below is NOT VERIFIED.",
        );
        return;
    };
    let adopted = s.verification.adopted.as_ref();
    let chosen = adopted
        .and_then(|a| a.candidate)
        .and_then(|i| v.candidates.get(i));
    let mut verdict = super::verdict::sentence(s);
    if let Some(c) = chosen {
        let g = &c.candidate.config;
        verdict.push_str(&format!(
            " Gains kp = {}, ki = {}, kd = {} (exact), dead-band {} cm, {}{}.",
            g.kp,
            g.ki,
            g.kd,
            g.dead_band,
            if g.extra_integrator {
                "with the extra integrator"
            } else {
                "without the extra integrator"
            },
            if g.feed_forward.is_some() {
                ", with the reference feed-forward"
            } else {
                ""
            }
        ));
    }
    p(b, verdict);
    if let Some(zn) = v.thesis_zn() {
        p(
            b,
            format!(
                "The thesis design, {}: {}.",
                zn.candidate.name,
                super::verdict::candidate_clauses(zn)
            ),
        );
    }
    p(
        b,
        format!(
            "Each candidate ran on the nonlinear finger (rest ΔR {} cm at u₀ = {}, static gain {} cm per unit): the thesis ramp (0.1 cm/s, flips every 5 s, 30 s), a 10 s hold and a 0.25 cm step. A candidate qualifies when its loop is stable on its design model and on the recommended model, it ran stably on the finger, holds still in the hold (the hold's dominant line has 2A ≤ 0.005 cm, half the 0.01 cm hunting threshold), survives steps of +0.25 and −0.25 cm from the rest and +0.25 cm from the ramp's top, and recovers from a tip contact (a tip force that moves the finger 0.1 cm open-loop) to within 0.005 cm in 2 s — on the nominal finger and on every plant case: joint friction ×0.5 and ×2, stiffness ×0.85 and ×1.15, a 10 g tip mass, measurement noise 0.002 cm with two seeds, and the operating inputs u₀ = 20 and 35. The recommended one has the lowest worst-case ramp RMSE after the first flip (over the nominal finger and the noise-free cases).",
            fmt_num(v.rest_delta_r),
            fmt_num(s.simulation.settings.u0),
            fmt_num(v.static_gain)
        ),
    );
    let rows: Vec<Vec<String>> = v
        .candidates
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let m = &c.metrics;
            let mut mark = String::new();
            if v.recommended == Some(i) {
                mark.push('★');
            }
            if adopted.and_then(|a| a.candidate) == Some(i) {
                mark.push('✔');
            }
            vec![
                mark,
                c.candidate.name.clone(),
                c.candidate.model.clone(),
                fmt_num(m.after_first_flip.rmse),
                c.worst_cell(),
                // 2A to 0.1 µm: the threshold is 0.005 cm; round-off residue reads as 0.0000.
                m.hold
                    .map_or("—".into(), |h| format!("{:.4}", h.line_ptp())),
                m.hold
                    .filter(|h| !h.holds_still())
                    .map_or("—".into(), |h| format!("{:.2}", h.freq_y_hz)),
                if m.step_ok() {
                    "ok".into()
                } else {
                    "fails".into()
                },
                c.verdict().text(),
            ]
        })
        .collect();
    table(
        b,
        "Candidates on the plant (★ recommended, ✔ adopted)",
        &[
            "",
            "candidate",
            "design model",
            "ramp RMSE after 1st flip (cm)",
            "worst case (cm)",
            "hold 2A (cm)",
            "oscillation (Hz)",
            "step",
            "verdict",
        ],
        rows,
        None,
    );
    robust_table(v, b);
    if !v.skipped.is_empty() {
        p(b, format!("Designs not made: {}.", v.skipped.join("; ")));
    }
    on_plant_table(s, b);
}

/// The session's controller qualified on an external plant (`verification.on_plant`): per
/// plant one row on the plant process and one on its simulated twin, as the CLI prints them.
fn on_plant_table(s: &Session, b: &mut Vec<Block>) {
    use crate::external::check::{RESULT_HEAD, result_cells};
    let Some(c) = &s.verification.on_plant else {
        return;
    };
    crate::report::document::h3(b, "On the external plant");
    let range = c
        .rows
        .iter()
        .find_map(|r| r.input_range)
        .map_or(String::new(), |r| {
            format!(
                " The plant declares the input range {}; the twin and the controller take the tighter of it and the finger's.",
                crate::sim::reach::range_text(r)
            )
        });
    p(
        b,
        format!(
            "{} ran the same three runs on the plant process `{}` (each plant case restarts it with the case's finger overrides as `--set KEY=VALUE`), beside the same runs on the session's finger (the twin); the contact's force is sized on the twin (0.1 cm open-loop on its frictionless statics; the last column is how far it moved each open-loop in 4 s). {}.{range}",
            c.controller,
            c.command,
            c.summary()
        ),
    );
    let mut head = vec!["plant", "run on"];
    head.extend(RESULT_HEAD);
    head.push("contact open-loop (cm)");
    let mut rows = Vec::new();
    for r in &c.rows {
        for (who, res) in [("plant", &r.plant), ("twin", &r.twin)] {
            let mut row = vec![
                if who == "plant" {
                    if r.verdicts_agree() {
                        r.case.name.clone()
                    } else {
                        format!("{} (the verdicts differ)", r.case.name)
                    }
                } else {
                    String::new()
                },
                who.to_string(),
            ];
            row.extend(result_cells(res));
            let moved = if who == "plant" {
                r.contact_open_loop
            } else {
                r.twin_contact_open_loop
            };
            row.push(moved.map_or("—".to_string(), |m| format!("{m:.4}")));
            rows.push(row);
        }
    }
    let predictions: Vec<String> = c
        .rows
        .iter()
        .filter_map(|r| r.prediction().map(|p| format!("{}: {p}", r.case.name)))
        .collect();
    table(
        b,
        "The adopted controller on the external plant and on its twin (cm; rest, down, top: the step from the rest after the hold, the step after the contact and the step from the ramp's top, laid inside the reachable band (+0.25, −0.25, +0.25 cm where they fit); contact: largest |mean error| from 2 s after it)",
        &head,
        rows,
        None,
    );
    if !predictions.is_empty() {
        p(
            b,
            format!(
                "The twin's prediction error, plant by plant: {}.",
                predictions.join("; ")
            ),
        );
    }
}

/// The robust qualification per plant case: one row per candidate that ran the cases, the
/// ramp RMSE after the first flip (cm) per plant when it passes there, FAIL when a check
/// fails, — when not run; then the worst case.
fn robust_table(v: &crate::sim::Verification, b: &mut Vec<Block>) {
    let ran: Vec<&CandidateResult> = v
        .candidates
        .iter()
        .filter(|c| c.robust.as_ref().is_some_and(|r| !r.cases.is_empty()))
        .collect();
    let Some(cases) = ran
        .iter()
        .filter_map(|c| c.robust.as_ref())
        .max_by_key(|r| r.cases.len())
        .map(|r| {
            r.cases
                .iter()
                .map(|x| x.case.name.clone())
                .collect::<Vec<_>>()
        })
    else {
        return;
    };
    let mut header = vec!["candidate".to_string(), "nominal".to_string()];
    header.extend(cases.iter().cloned());
    header.push("worst case".into());
    let rows: Vec<Vec<String>> = ran
        .iter()
        .filter_map(|c| c.robust.as_ref().map(|r| (c, r)))
        .map(|(c, r)| {
            let mut row = vec![
                c.candidate.name.clone(),
                fmt_num(c.metrics.after_first_flip.rmse),
            ];
            for i in 0..cases.len() {
                row.push(match r.cases.get(i) {
                    Some(x) if x.passes() => x.rmse().map_or("—".into(), fmt_num),
                    Some(_) => "FAIL".into(),
                    None => "—".into(),
                });
            }
            row.push(fmt_num(r.worst_rmse));
            row
        })
        .collect();
    let cols: Vec<&str> = header.iter().map(String::as_str).collect();
    table(
        b,
        "Robust qualification: ramp RMSE after the first flip (cm) per plant case (FAIL: a check fails there; —: not run, the cases stop at the first failing pair)",
        &cols,
        rows,
        None,
    );
}
