//! Step 8, Report: save / save as / open the session, export the report and the C
//! controller (each asks for a path in a prompt with a Browse… button for the desktop file
//! dialog), and a summary of the session and of what was exported.

use egui::RichText;

use super::widgets::{self, StepUi};

/// Draw the Report step.
pub fn show(ui: &mut egui::Ui, s: &mut StepUi<'_>) {
    egui::Panel::left("softpid-report-fields")
        .resizable(false)
        .exact_size(240.0)
        .show(ui, |ui| widgets::field_list(ui, s));
    let app = s.app;
    let ss = &app.session;
    let sum = app.session_summary();
    ui.heading(format!("session {}", ss.name));
    egui::Grid::new("softpid-report-summary")
        .num_columns(2)
        .spacing([16.0, 4.0])
        .show(ui, |ui| {
            for (k, v) in [
                ("file", sum.saved),
                ("autosave", app.autosave.path().display().to_string()),
                ("finger", ss.finger.definition.name.clone()),
                ("dataset", sum.dataset),
                ("model", sum.model),
                ("controller", sum.controller),
            ] {
                ui.label(RichText::new(k).strong());
                ui.label(v);
                ui.end_row();
            }
        });
    ui.add_space(10.0);
    if app.exports.is_empty() {
        ui.label("nothing exported yet");
    } else {
        ui.strong("exported");
        for e in &app.exports {
            ui.label(format!("  {e}"));
        }
    }
    ui.add_space(10.0);
    ui.strong(format!("sessions in {}", app.sessions_dir.display()));
    if app.session_files.is_empty() {
        ui.label("  (none)");
    }
    for f in &app.session_files {
        ui.label(format!("  {}", f.display()));
    }
}
