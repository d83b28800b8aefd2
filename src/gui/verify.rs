//! Step 6, Verify: every candidate controller (and the Tune one) run on the finger. The
//! buttons are the app's fields (Run verification, Adopt recommended); the candidate table is
//! a grid whose rows are clickable (* recommended, √ adopted) — a click adopts that row, as
//! Enter on it does in the terminal. Above it: which controller the session carries (verified
//! or NOT VERIFIED) and the selected row's gains and verdict in full. A progress bar shows
//! the running job; the grid scrolls to the selected row when the selection moves.

use egui::RichText;

use super::widgets::{self, StepUi, color};
use crate::app::JobKind;

/// The label of candidate row `name` in the grid: `*` marks the recommended row, `√` the
/// adopted one (the bundled fonts have no ★ ✔; tests and screen readers find a row by it).
pub fn row_label(name: &str, recommended: bool, adopted: bool) -> String {
    let mut mark = String::new();
    if recommended {
        mark.push('*');
    }
    if adopted {
        mark.push('√');
    }
    if mark.is_empty() {
        name.to_string()
    } else {
        format!("{mark} {name}")
    }
}

/// Draw the Verify step.
pub fn show(ui: &mut egui::Ui, s: &mut StepUi<'_>) {
    egui::Panel::left("softpid-verify-fields")
        .resizable(false)
        .exact_size(290.0)
        .show(ui, |ui| {
            widgets::field_list(ui, s);
            ui.separator();
            ui.label(
                "Each candidate runs on the nonlinear finger: the thesis ramp (0.1 cm/s, flips every 5 s), a 10 s hold and a 0.25 cm step. It qualifies when it is stable on its design model and on the finger, holds still in the hold (2A ≤ 0.005 cm), survives the steps (+0.25 and −0.25 cm from the rest, +0.25 cm from the ramp's top) and recovers from a tip contact, on the nominal finger and on every plant case (friction ×0.5/×2, stiffness ×0.85/×1.15, a 10 g tip mass, noise, u₀ = 20 and 35); the recommended one (*) has the lowest worst-case ramp RMSE after the first flip. Tune on the plant adds a Nelder–Mead search from it (about 10 s more).",
            );
        });
    let app = s.app;
    let ss = &app.session;
    if ss.identification.model.is_none() || ss.experiment.dataset.is_none() {
        widgets::unavailable(
            ui,
            "No model yet: run the experiment (step 2), identify a model (step 3) and tune (step 5).",
        );
        return;
    }
    if let Some(j) = app.job(JobKind::Verify) {
        ui.add(
            egui::ProgressBar::new(j.progress.clamp(0.0, 1.0) as f32)
                .text(format!("verifying on the finger: {}", j.label)),
        );
    }
    let Some(v) = &ss.verification.result else {
        ui.label(
            "Run verification on the finger tries every candidate design and your Tune controller.",
        );
        return;
    };
    match v.recommended() {
        Some(c) => ui.label(
            RichText::new(format!(
                "recommended: {} (ramp RMSE {} cm after the first flip)",
                c.candidate.name,
                widgets::fmt(Some(c.metrics.after_first_flip.rmse), 4)
            ))
            .color(color::OUTPUT)
            .strong(),
        ),
        None => ui.label(
            RichText::new("no candidate qualifies on the finger")
                .color(color::ERROR)
                .strong(),
        ),
    };
    if let Some(why) = &v.reach {
        widgets::error_label(ui, why);
    }
    if let Some(c) = &app.session.finger.calibration {
        ui.label(c.summary());
    }
    ui.label(v.count_line());
    if let Some(c) = &ss.verification.on_plant {
        ui.label(
            RichText::new(format!("on the external plant: {}", c.summary())).color(
                if c.all_pass() {
                    color::OUTPUT
                } else {
                    color::THIRD
                },
            ),
        );
    }
    let verified = ss.verification.adopted.as_ref().is_some_and(|a| a.verified);
    ui.label(
        RichText::new(app.adoption_line())
            .strong()
            .color(if verified {
                color::OUTPUT
            } else {
                color::THIRD
            }),
    );
    // The selected (else the recommended) row in full.
    let sel = app.selected_candidate();
    if let Some(c) = sel.or(v.recommended).and_then(|i| v.candidates.get(i)) {
        let g = &c.candidate.config;
        let verdict = c.verdict();
        ui.label(format!(
            "{}: {}",
            c.candidate.name,
            crate::app::text::controller_summary(g)
        ));
        if let Some(r) = c.robust_summary() {
            ui.label(r);
        }
        ui.label(RichText::new(format!("verdict: {}", verdict.text())).color(
            if verdict.qualifies {
                color::OUTPUT
            } else {
                color::ERROR
            },
        ));
    }
    ui.add_space(6.0);
    let start = app.verify_rows_start();
    let adopted = ss.verification.adopted.as_ref().and_then(|a| a.candidate);
    egui::ScrollArea::both()
        .id_salt("softpid-verify-scroll")
        .show(ui, |ui| {
            egui::Grid::new("softpid-verify-table")
                .striped(true)
                .spacing([14.0, 4.0])
                .show(ui, |ui| {
                    for h in [
                        "candidate (click to adopt)",
                        "design model",
                        "RMSE after 1st flip (cm)",
                        "worst case (cm)",
                        "hold 2A (cm)",
                        "oscillation (Hz)",
                        "step",
                        "verdict",
                    ] {
                        ui.label(RichText::new(h).strong());
                    }
                    ui.end_row();
                    for (i, c) in v.candidates.iter().enumerate() {
                        let m = &c.metrics;
                        let label = row_label(
                            &c.candidate.name,
                            v.recommended == Some(i),
                            adopted == Some(i),
                        );
                        let r = ui
                            .selectable_label(sel == Some(i) || adopted == Some(i), label)
                            .on_hover_text("adopt this controller as the session's");
                        if sel == Some(i) && s.view.verify_scrolled != sel {
                            // The table follows the selection (the recommended row after a
                            // run, the adopted one after opening a session).
                            r.scroll_to_me(Some(egui::Align::Center));
                            s.view.verify_scrolled = sel;
                        }
                        if r.clicked() {
                            s.activate(start + i);
                        }
                        let verdict = c.verdict();
                        for cell in [
                            c.candidate.model.clone(),
                            widgets::fmt(Some(m.after_first_flip.rmse), 4),
                            c.worst_cell(),
                            widgets::fmt(m.hold.map(|h| h.line_ptp()), 4),
                            m.hold
                                .filter(|_| !m.holds_still())
                                .map_or("—".to_string(), |h| format!("{:.2}", h.freq_y_hz)),
                            if m.step_ok() { "ok" } else { "fails" }.to_string(),
                        ] {
                            ui.label(cell);
                        }
                        ui.label(RichText::new(verdict.text()).color(if verdict.qualifies {
                            color::OUTPUT
                        } else {
                            color::ERROR
                        }));
                        ui.end_row();
                    }
                });
            if !v.skipped.is_empty() {
                ui.label(format!("designs not made: {}", v.skipped.join("; ")));
            }
        });
}
