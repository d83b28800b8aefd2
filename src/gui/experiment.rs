//! Step 2, Experiment: the PRBS design's fields, its preview (input and excitation
//! spectrum) or, once run, the dataset (u and ΔR against t, the warm-up shaded), and the
//! design checks.

use egui_plot::{Legend, Plot, Polygon};

use super::widgets::{self, StepUi, color};
use crate::app::JobKind;

/// Draw the Experiment step.
pub fn show(ui: &mut egui::Ui, s: &mut StepUi<'_>) {
    egui::Panel::left("softpid-experiment-fields")
        .resizable(false)
        .exact_size(290.0)
        .show(ui, |ui| widgets::field_list(ui, s));
    let app = s.app;
    let v = &app.experiment_view;
    if let Some(j) = app.job(JobKind::Experiment) {
        ui.add(
            egui::ProgressBar::new(j.progress.clamp(0.0, 1.0) as f32)
                .text(format!("running the experiment: {}", j.label)),
        );
    }
    if let Some(e) = &v.error {
        widgets::error_label(ui, e);
    }
    for w in &v.warnings {
        ui.label(egui::RichText::new(format!("! {w}")).color(color::THIRD));
    }
    let h = 0.5 * (ui.available_height() - 8.0);
    if let Some(d) = &app.session.experiment.dataset {
        let dv = &app.dataset_view;
        ui.label(format!(
            "dataset: {} samples, warm-up {} (shaded)",
            d.len(),
            d.warmup.min(d.len())
        ));
        shaded(
            ui,
            "softpid-exp-u",
            h,
            "u",
            &dv.u,
            &dv.shade_u,
            color::INPUT,
        );
        shaded(
            ui,
            "softpid-exp-y",
            h,
            "ΔR cm",
            &dv.y,
            &dv.shade_y,
            color::OUTPUT,
        );
    } else {
        ui.label("design preview (not run yet)");
        widgets::chart(
            ui,
            "softpid-exp-preview",
            h,
            "t s",
            "u",
            vec![widgets::line("input u", &v.input, color::INPUT)],
        );
        widgets::last_chart(
            ui,
            "softpid-exp-spectrum",
            ("f Hz", "dB"),
            widgets::line("excitation spectrum", &v.spectrum_db, color::SECOND),
        );
    }
}

/// A series with the warm-up rows shaded (a band up to the shading's top).
fn shaded(
    ui: &mut egui::Ui,
    id: &str,
    height: f32,
    y_label: &str,
    series: &[(f64, f64)],
    shade: &[(f64, f64)],
    c: egui::Color32,
) {
    let lo = series.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    Plot::new(id)
        .height(height.max(60.0))
        .legend(Legend::default())
        .x_axis_label("t s")
        .y_axis_label(y_label)
        .allow_scroll(false)
        .show(ui, |p| {
            if let (Some(a), Some(b)) = (shade.first(), shade.last())
                && lo.is_finite()
            {
                p.polygon(
                    Polygon::new(
                        "warm-up",
                        vec![[a.0, lo], [b.0, lo], [b.0, b.1], [a.0, a.1]],
                    )
                    .fill_color(egui::Color32::from_rgba_unmultiplied(120, 120, 120, 40))
                    .stroke(egui::Stroke::NONE),
                );
            }
            p.line(widgets::line(y_label, series, c));
        });
}
