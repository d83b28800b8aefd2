//! Step 7, Report: save / save as / open the session, export the report and the C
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
    let saved = match (&app.session_path, app.dirty) {
        (Some(p), false) => format!("saved to {}", p.display()),
        (Some(p), true) => format!("{} (unsaved changes)", p.display()),
        (None, _) => "not saved yet".to_string(),
    };
    let ds = ss
        .experiment
        .dataset
        .as_ref()
        .map_or("none".to_string(), |d| {
            format!("{} samples, warm-up {}", d.len(), d.warmup)
        });
    let model = ss
        .identification
        .model
        .as_ref()
        .map_or("none".to_string(), |m| {
            format!(
                "{:?} na={} nb={} nc={} nk={}",
                m.structure,
                m.na(),
                m.nb(),
                m.nc(),
                m.nk
            )
        });
    let ctl = ss
        .controller
        .result
        .as_ref()
        .map_or("none".to_string(), |r| {
            format!(
                "kp {:.4} ki {:.4} kd {:.5}{} — {}",
                r.pid.kp,
                r.pid.ki,
                r.pid.kd,
                if r.pid.extra_integrator {
                    " + extra integrator"
                } else {
                    ""
                },
                if r.stable { "stable" } else { "unstable" }
            )
        });
    ui.heading(format!("session {}", ss.name));
    egui::Grid::new("softpid-report-summary")
        .num_columns(2)
        .spacing([16.0, 4.0])
        .show(ui, |ui| {
            for (k, v) in [
                ("file", saved),
                ("autosave", app.autosave.path().display().to_string()),
                ("finger", ss.finger.definition.name.clone()),
                ("dataset", ds),
                ("model", model),
                ("controller", ctl),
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
