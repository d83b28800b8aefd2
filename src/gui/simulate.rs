//! Step 7, Simulate: the live ramp tracking on the nonlinear finger (reference, ΔR and the
//! baseline; the error; the control input), a drawing of the finger moving as the samples
//! stream in, the metrics of the designed controller against the baseline, and the
//! robustness sweep's table.

use egui::RichText;
use egui_plot::{Legend, Line, Plot};

use super::widgets::{self, StepUi, color};
use crate::app::text;
use crate::sim::RunOutcome;

/// Draw the Simulate step.
pub fn show(ui: &mut egui::Ui, s: &mut StepUi<'_>) {
    let app = s.app;
    if app.session.identification.model.is_none() {
        widgets::unavailable(
            ui,
            "No controller yet: identify a model (step 3) and tune (step 5).",
        );
        return;
    }
    let v = &app.sim;
    egui::Panel::left("softpid-sim-fields")
        .resizable(false)
        .exact_size(240.0)
        .show(ui, |ui| {
            widgets::field_list(ui, s);
            ui.separator();
            metrics(ui, s);
        });
    egui::Panel::right("softpid-sim-finger")
        .resizable(false)
        .exact_size(300.0)
        .show(ui, |ui| {
            let t_now = v.samples.last().map_or(0.0, |x| x.t);
            ui.label(format!("finger at t = {t_now:.2} s"));
            let now: &[(f64, f64)] = if v.chain.is_empty() {
                &app.finger_view.rest
            } else {
                &v.chain
            };
            widgets::chain_plot(
                ui,
                "softpid-sim-chain",
                300.0,
                &[
                    ("rest", &app.finger_view.rest, color::FAINT),
                    ("now", now, color::INPUT),
                ],
            );
        });
    let ts = app.tune.cfg.ts;
    let t_end = if v.total > 0 {
        v.total as f64 * ts
    } else {
        v.y.last().map_or(30.0, |p| p.0)
    };
    let status = match &v.status {
        Some(RunOutcome::Finished) => "finished".to_string(),
        Some(RunOutcome::Running) | None if app.job(crate::app::JobKind::Simulate).is_some() => {
            format!(
                "running {} {}",
                v.speed.name(),
                if v.paused { "(paused)" } else { "" }
            )
        }
        Some(RunOutcome::Diverged { t, reason, .. }) => {
            format!("stopped at t = {t:.2} s: {reason:?}")
        }
        Some(RunOutcome::Failed { t, .. }) => format!(
            "the external plant failed at t = {t:.2} s: {}",
            v.failure.as_deref().unwrap_or("no reason given")
        ),
        _ => "not run yet: Run ▶ starts the live simulation".to_string(),
    };
    ui.label(format!(
        "ramp tracking on the finger — {status} — {}/{} samples",
        v.samples.len().max(v.y.len()),
        v.total.max(v.y.len())
    ));
    if app.sim_stale() {
        ui.label(
            egui::RichText::new(
                "STALE: the controller or the finger changed since this run — Run ▶ again",
            )
            .color(egui::Color32::YELLOW),
        );
    }
    let base = v.baseline_on && !v.baseline_y.is_empty();
    let sweep_h = if v.sweep.is_empty() { 0.0 } else { 170.0 };
    let h = (ui.available_height() - sweep_h - 12.0).max(180.0);
    let mut tracking = vec![
        widgets::line("reference r", &v.r, color::REFERENCE),
        widgets::line("ΔR", &v.y, color::INPUT),
    ];
    // The baseline dashed: told apart from the designed controller's line where they overlap.
    let dashed = |name: &str, pts: &[(f64, f64)]| {
        widgets::line(name, pts, color::SECOND).style(egui_plot::LineStyle::dashed_loose())
    };
    if base {
        tracking.push(dashed("baseline ΔR", &v.baseline_y));
    }
    timed(ui, "softpid-sim-track", 0.45 * h, t_end, "cm", tracking);
    let mut err = vec![widgets::line("error e = r − ΔR", &v.e, color::ERROR)];
    if base {
        err.push(dashed("baseline e", &v.baseline_e));
    }
    timed(ui, "softpid-sim-error", 0.28 * h, t_end, "cm", err);
    let mut u = vec![widgets::line("control u", &v.u, color::THIRD)];
    if base {
        u.push(dashed("baseline u", &v.baseline_u));
    }
    timed(ui, "softpid-sim-u", 0.27 * h - 8.0, t_end, "u", u);
    if !v.sweep.is_empty() {
        sweep(ui, s);
    }
}

/// A chart over the whole run, 0 … `t_end` s, linked in x with the other Simulate charts.
fn timed(ui: &mut egui::Ui, id: &str, h: f32, t_end: f64, y: &str, series: Vec<Line<'static>>) {
    Plot::new(id)
        .height(h.max(60.0))
        .legend(Legend::default())
        .x_axis_label("t s")
        .y_axis_label(y)
        .include_x(0.0)
        .include_x(t_end)
        .link_axis(egui::Id::unique("softpid-sim"), [true, false])
        .allow_scroll(false)
        .show(ui, |p| {
            for l in series {
                p.line(l);
            }
        });
}

fn metrics(ui: &mut egui::Ui, s: &StepUi<'_>) {
    let v = &s.app.sim;
    let d = v.metrics.as_ref();
    let b = v.baseline.as_ref().map(|e| &e.metrics);
    ui.strong("metrics, cm");
    match &v.baseline_error {
        Some(e) => widgets::error_label(ui, &format!("baseline: {e}")),
        None => {
            ui.label("baseline: ARX(2,2) + ZN PI");
        }
    }
    egui::Grid::new("softpid-sim-metrics")
        .striped(true)
        .show(ui, |ui| {
            for h in ["", "designed", "baseline"] {
                ui.label(RichText::new(h).strong());
            }
            ui.end_row();
            let rows = text::metric_rows(d, b);
            for (name, a, c) in rows {
                ui.label(name);
                ui.label(a);
                ui.label(c);
                ui.end_row();
            }
        });
}

fn sweep(ui: &mut egui::Ui, s: &StepUi<'_>) {
    ui.strong("robustness sweep (RMSE* after the first flip, cm)");
    egui::ScrollArea::vertical()
        .id_salt("softpid-sweep")
        .max_height(150.0)
        .show(ui, |ui| {
            egui::Grid::new("softpid-sweep-table")
                .striped(true)
                .show(ui, |ui| {
                    for h in text::SWEEP_HEADERS {
                        ui.label(RichText::new(h).strong());
                    }
                    ui.end_row();
                    for r in &s.app.sim.sweep {
                        ui.label(&r.variation.name);
                        match &r.result {
                            Ok(m) => {
                                for c in text::sweep_cells(m) {
                                    ui.label(c);
                                }
                            }
                            Err(e) => {
                                ui.label(e);
                            }
                        }
                        ui.end_row();
                    }
                });
        });
}
