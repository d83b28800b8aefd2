//! Pieces every step panel uses: the field list (the app's [`Field`]s as text boxes,
//! cycling buttons, check boxes and buttons, each sending the TUI's actions), chart helpers
//! for egui_plot, and the finger chain drawing (cm, undistorted).

use egui::{Color32, RichText};
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};

use super::ViewState;
use crate::app::{Action, App, Field, FieldId, FieldKind};

/// Colours of the chart series (the TUI's palette, readable on the dark theme).
pub mod color {
    use egui::Color32;
    /// Inputs u.
    pub const INPUT: Color32 = Color32::from_rgb(80, 200, 220);
    /// Outputs ΔR.
    pub const OUTPUT: Color32 = Color32::from_rgb(110, 200, 110);
    /// References.
    pub const REFERENCE: Color32 = Color32::from_rgb(170, 170, 170);
    /// Errors and closed-loop poles.
    pub const ERROR: Color32 = Color32::from_rgb(230, 90, 80);
    /// Warnings (the status line's, a hunting or diverging plant preview).
    pub const WARN: Color32 = Color32::from_rgb(220, 170, 40);
    /// Second series (baseline, phase, spectra).
    pub const SECOND: Color32 = Color32::from_rgb(210, 110, 210);
    /// Control effort, zeros.
    pub const THIRD: Color32 = Color32::from_rgb(230, 190, 70);
    /// Background lines (unit circle, rest pose).
    pub const FAINT: Color32 = Color32::from_rgb(95, 95, 95);
}

/// What a step panel draws from and writes to: the app (read-only), the view state, and the
/// actions to apply after the frame.
pub struct StepUi<'a> {
    /// The core, read-only while drawing.
    pub app: &'a App,
    /// View-only state.
    pub view: &'a mut ViewState,
    /// Actions to apply after drawing, in order.
    pub out: &'a mut Vec<Action>,
}

impl StepUi<'_> {
    /// Select field `i` of the current step and press Enter on it.
    pub fn activate(&mut self, i: usize) {
        self.out.push(Action::Select(i));
        self.out.push(Action::Activate);
    }

    /// Select field `i` and step it by `dir`.
    pub fn adjust(&mut self, i: usize, dir: i32) {
        self.out.push(Action::Select(i));
        self.out.push(Action::Adjust { dir, coarse: false });
    }
}

/// `(t, v)` points as egui_plot points.
pub fn pts(v: &[(f64, f64)]) -> PlotPoints<'static> {
    v.iter().map(|p| [p.0, p.1]).collect()
}

/// A named line.
pub fn line(name: &str, v: &[(f64, f64)], c: Color32) -> Line<'static> {
    Line::new(name, pts(v)).color(c)
}

/// A number at fixed precision, or "—".
pub use crate::app::text::fmt_opt as fmt;

/// A chart of one series filling the rest of the panel (less a margin for the status).
pub fn last_chart(ui: &mut egui::Ui, id: &str, axes: (&str, &str), series: Line<'static>) {
    let h = ui.available_height() - 4.0;
    chart(ui, id, h, axes.0, axes.1, vec![series]);
}

/// A chart of `series` against `x_label`, `height` points tall.
pub fn chart(
    ui: &mut egui::Ui,
    id: &str,
    height: f32,
    x_label: &str,
    y_label: &str,
    series: Vec<Line<'static>>,
) {
    Plot::new(id)
        .height(height.max(60.0))
        .legend(Legend::default())
        .x_axis_label(x_label)
        .y_axis_label(y_label)
        .allow_scroll(false)
        .show(ui, |p| {
            for s in series {
                p.line(s);
            }
        });
}

/// A message in place of a step's content.
pub fn unavailable(ui: &mut egui::Ui, text: &str) {
    ui.add_space(40.0);
    ui.vertical_centered(|ui| ui.label(RichText::new(text).size(16.0)));
}

/// Error text in red.
pub fn error_label(ui: &mut egui::Ui, text: &str) {
    ui.label(RichText::new(text).color(color::ERROR));
}

/// One chain to draw: legend name, points (cm), colour.
pub type Chain<'a> = (&'a str, &'a [(f64, f64)], Color32);

/// The finger chain(s) in cm, undistorted: each `(name, points, colour)` joined base →
/// joints → tip, the joints marked.
pub fn chain_plot(ui: &mut egui::Ui, id: &str, height: f32, chains: &[Chain<'_>]) {
    let sets: Vec<&[(f64, f64)]> = chains.iter().map(|c| c.1).collect();
    let (xb, yb) = crate::app::geometry::bounds(&sets);
    Plot::new(id)
        .height(height.max(80.0))
        .data_aspect(1.0)
        .legend(Legend::default())
        .x_axis_label("x cm")
        .y_axis_label("y cm")
        .include_x(xb[0])
        .include_x(xb[1])
        .include_y(yb[0])
        .include_y(yb[1])
        .allow_scroll(false)
        .show(ui, |p| {
            for (name, c, col) in chains {
                p.line(line(name, c, *col).width(3.0));
                p.points(
                    Points::new(*name, pts(c))
                        .color(*col)
                        .radius(3.0)
                        .filled(true),
                );
            }
        });
}

/// The fields of the current step, in the app's order, each sending the actions the
/// terminal's keys would: a typed number is `SetField`, − / + are `Adjust`, a choice cycles
/// with `Adjust`, a toggle or button is `Select` + `Activate`.
pub fn field_list(ui: &mut egui::Ui, s: &mut StepUi<'_>) {
    let fields = s.app.fields(s.app.step);
    egui::Grid::new(("softpid-fields", s.app.step.index()))
        .num_columns(2)
        .spacing([8.0, 6.0])
        .show(ui, |ui| {
            for (i, f) in fields.iter().enumerate() {
                field_row(ui, s, i, f);
                ui.end_row();
            }
        });
}

/// Button text without the terminal's brackets.
pub fn button_text(label: &str) -> &str {
    label
        .trim()
        .trim_start_matches('[')
        .trim_end_matches(']')
        .trim()
}

fn field_row(ui: &mut egui::Ui, s: &mut StepUi<'_>, i: usize, f: &Field) {
    match f.kind {
        FieldKind::Button => {
            ui.label("");
            if ui.button(button_text(f.label)).clicked() {
                s.activate(i);
            }
        }
        FieldKind::Toggle => {
            ui.label("");
            let mut on = f.value == "on";
            if ui.checkbox(&mut on, f.label).clicked() {
                s.activate(i);
            }
        }
        FieldKind::Choice => {
            let label = f.label.trim_end_matches(" (Enter)");
            ui.label(label);
            ui.horizontal(|ui| {
                if ui.small_button("◀").on_hover_text("previous").clicked() {
                    s.adjust(i, -1);
                }
                if ui
                    .button(&f.value)
                    .on_hover_text(format!("{label}: click for the next value"))
                    .clicked()
                {
                    s.adjust(i, 1);
                }
                if f.id == FieldId::RULE
                    && ui
                        .button("Apply rule")
                        .on_hover_text("apply the rule to the ultimate point")
                        .clicked()
                {
                    s.activate(i);
                }
            });
        }
        FieldKind::Number => {
            ui.label(f.label);
            ui.horizontal(|ui| {
                number_box(ui, s, f, 90.0);
                if ui.small_button("−").clicked() {
                    s.adjust(i, -1);
                }
                if ui.small_button("+").clicked() {
                    s.adjust(i, 1);
                }
            });
        }
    }
}

/// A text box for a number field: shows the app's value unless it has the focus; Enter,
/// leaving the box, or a value set without focus (accessibility) sends `SetField`.
pub fn number_box(ui: &mut egui::Ui, s: &mut StepUi<'_>, f: &Field, width: f32) {
    let id = egui::Id::unique(("softpid-field", f.id));
    let focused = ui.memory(|m| m.has_focus(id));
    let buf = s.view.edits.entry(f.id).or_insert_with(|| f.raw.clone());
    if !focused {
        buf.clone_from(&f.raw);
    }
    let r = ui.name_inputs(f.label, |ui| {
        ui.add(egui::TextEdit::singleline(buf).id(id).desired_width(width))
    });
    let commit = r.lost_focus() || (r.changed() && !r.has_focus());
    if commit && buf.trim() != f.raw {
        s.out.push(Action::SetField(f.id, buf.trim().to_string()));
    }
}
