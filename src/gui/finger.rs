//! Step 1, Finger: the definition's fields, the chain at rest and at the preview input
//! (cm), the static map ΔR(u) and the modal frequencies.

use super::widgets::{self, StepUi, color};

/// Draw the Finger step.
pub fn show(ui: &mut egui::Ui, s: &mut StepUi<'_>) {
    egui::Panel::left("softpid-finger-fields")
        .resizable(false)
        .exact_size(290.0)
        .show(ui, |ui| widgets::field_list(ui, s));
    let app = s.app;
    let v = &app.finger_view;
    let d = &app.session.finger.definition;
    ui.horizontal_wrapped(|ui| {
        ui.strong(&d.name);
        ui.label(format!("N = {} links", d.links.count));
        let modes: Vec<String> = v
            .modes_hz
            .iter()
            .take(3)
            .map(|m| format!("{m:.2}"))
            .collect();
        ui.label(format!("modes: {} Hz", modes.join(", ")));
        ui.label(format!(
            "ΔR at u = {:.2}: {} cm",
            app.finger.preview_u,
            widgets::fmt(v.delta_r_at_input, 3)
        ));
    });
    ui.label(&v.range);
    if let Some(r) = &v.reach {
        ui.label(r);
    }
    if let Some(e) = &v.error {
        widgets::error_label(ui, e);
    }
    let h = ui.available_height();
    widgets::chain_plot(
        ui,
        "softpid-finger-chain",
        0.55 * h,
        &[
            ("at rest", &v.rest, color::FAINT),
            ("at the preview input", &v.at_input, color::INPUT),
        ],
    );
    widgets::last_chart(
        ui,
        "softpid-finger-static",
        ("u", "ΔR cm"),
        widgets::line("static map ΔR(u)", &v.static_map, color::OUTPUT),
    );
}
