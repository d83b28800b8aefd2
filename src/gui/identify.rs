//! Steps 3 and 4, Identify and Validate: the order table as a selectable grid (a click on a
//! row chooses that order's model, as Enter on the row does in the terminal), and the chosen
//! model's checks: pole–zero map, Bode magnitude and phase, coefficients ± one standard
//! deviation, residual autocorrelation and input–residual cross-correlation with their 99 %
//! bounds.

use egui::RichText;
use egui_plot::{Legend, MarkerShape, Plot, Points};

use super::widgets::{self, StepUi, color};
use crate::app::{JobKind, Step, text};

/// Draw the Identify step.
pub fn show_identify(ui: &mut egui::Ui, s: &mut StepUi<'_>) {
    egui::Panel::left("softpid-identify-fields")
        .resizable(false)
        .exact_size(290.0)
        .show(ui, |ui| widgets::field_list(ui, s));
    let app = s.app;
    if let Some(j) = app.job(JobKind::Identify) {
        ui.add(
            egui::ProgressBar::new(j.progress.clamp(0.0, 1.0) as f32)
                .text(format!("identifying: {}", j.label)),
        );
    }
    let (Some(_), table) = (
        &app.session.experiment.dataset,
        &app.session.identification.order_table,
    ) else {
        widgets::unavailable(ui, "No dataset yet: run the experiment in step 2.");
        return;
    };
    let Some(t) = table else {
        ui.label("Run identification fits the order table.");
        return;
    };
    if let Some(r) = &t.recommended {
        ui.label(
            RichText::new(format!("recommended n = {} *", r.n))
                .color(color::OUTPUT)
                .strong(),
        );
        ui.label(&r.reason);
    }
    ui.label(format!("{:?}  {}", t.structure, text::table_settings(t)));
    if let Some(n) = app.chosen_order {
        ui.label(format!("chosen model: n = {n} (click a row to change)"));
    }
    ui.add_space(6.0);
    let start = app.identify_rows_start();
    let sel = app.selected[Step::Identify.index()];
    let rec = t.recommended.as_ref().map(|r| r.n);
    egui::ScrollArea::vertical().show(ui, |ui| {
        egui::Grid::new("softpid-order-table")
            .striped(true)
            .spacing([14.0, 4.0])
            .show(ui, |ui| {
                for h in std::iter::once("order").chain(crate::app::text::ORDER_COLUMNS) {
                    ui.label(RichText::new(h).strong());
                }
                ui.end_row();
                for (i, r) in t.rows.iter().enumerate() {
                    let chosen = app.chosen_order == Some(r.n);
                    let mark = if Some(r.n) == rec { " *" } else { "" };
                    let chosen_mark = if chosen { " (chosen)" } else { "" };
                    let row = ui.selectable_label(
                        chosen || start + i == sel,
                        format!("order {}{mark}{chosen_mark}", r.n),
                    );
                    if row.clicked() {
                        s.activate(start + i);
                    }
                    for cell in crate::app::text::order_cells(r) {
                        ui.label(cell);
                    }
                    ui.end_row();
                }
            });
        ui.label(
            "* recommended, (chosen) the session's model; picks: trials choosing the order by AIC / BIC / FPE / validation fit",
        );
    });
}

/// Draw the Validate step.
pub fn show_validate(ui: &mut egui::Ui, s: &mut StepUi<'_>) {
    let app = s.app;
    let (Some(v), Some(m)) = (&app.validate_view, &app.session.identification.model) else {
        widgets::unavailable(ui, "No model yet: run the identification in step 3.");
        return;
    };
    ui.horizontal(|ui| {
        widgets::field_list(ui, s);
        if let Some(line) = crate::app::text::validation_summary(v) {
            ui.label(line);
        }
    });
    if let Some(e) = &v.error {
        widgets::error_label(ui, e);
    }
    let h = 0.5 * (ui.available_height() - 10.0);
    ui.horizontal(|ui| {
        // Pole–zero map in the unit circle.
        ui.vertical(|ui| {
            ui.set_width(h.min(320.0));
            Plot::new("softpid-validate-pz")
                .height(h)
                .view_aspect(1.0)
                .data_aspect(1.0)
                .legend(Legend::default())
                .include_x(-1.2)
                .include_x(1.2)
                .include_y(-1.2)
                .include_y(1.2)
                .allow_scroll(false)
                .show(ui, |p| {
                    p.line(widgets::line("unit circle", &unit_circle(), color::FAINT));
                    if let Some(pz) = v.report.as_ref().map(|r| &r.pole_zero) {
                        let c = |z: &[crate::ident::validation::Root]| -> Vec<[f64; 2]> {
                            z.iter().map(|z| [z.re, z.im]).collect()
                        };
                        p.points(
                            Points::new("zeros", c(&pz.zeros))
                                .shape(MarkerShape::Circle)
                                .radius(5.0)
                                .color(color::THIRD),
                        );
                        p.points(
                            Points::new("noise zeros", c(&pz.noise_zeros))
                                .shape(MarkerShape::Circle)
                                .radius(4.0)
                                .color(color::SECOND),
                        );
                        p.points(
                            Points::new("poles", c(&pz.poles))
                                .shape(MarkerShape::Cross)
                                .radius(6.0)
                                .color(color::ERROR),
                        );
                    }
                });
        });
        ui.vertical(|ui| {
            let w = (ui.available_width() - 260.0).max(200.0);
            ui.set_width(w);
            widgets::chart(
                ui,
                "softpid-validate-mag",
                0.5 * h - 4.0,
                "log10 ω (rad/s)",
                "dB",
                vec![widgets::line("|G| dB", &v.mag, color::INPUT)],
            );
            widgets::chart(
                ui,
                "softpid-validate-phase",
                0.5 * h - 4.0,
                "log10 ω (rad/s)",
                "deg",
                vec![widgets::line("phase °", &v.phase, color::SECOND)],
            );
        });
        ui.vertical(|ui| {
            ui.strong(format!("coefficients (nk = {})", m.nk));
            let sd = m.std.as_ref();
            egui::ScrollArea::vertical()
                .id_salt("softpid-coefs")
                .max_height(h)
                .show(ui, |ui| {
                    let mut coef = |name: &str,
                                    vals: &[f64],
                                    std: Option<&Vec<f64>>,
                                    skip_first: bool| {
                        for (i, x) in vals.iter().enumerate() {
                            if skip_first && i == 0 {
                                continue;
                            }
                            let sd = std.and_then(|s| s.get(i)).copied();
                            ui.monospace(format!("{name}{i} {x:>+10.5} ± {}", widgets::fmt(sd, 5)));
                        }
                    };
                    coef("a", &m.a, sd.map(|s| &s.a), true);
                    coef("b", &m.b, sd.map(|s| &s.b), false);
                    coef("c", &m.c, sd.map(|s| &s.c), true);
                });
        });
    });
    if let Some(r) = &v.report {
        let band = |c: &[(f64, f64)], b: f64| {
            let (lo, hi) = (
                c.first().map_or(0.0, |p| p.0),
                c.last().map_or(1.0, |p| p.0),
            );
            (vec![(lo, b), (hi, b)], vec![(lo, -b), (hi, -b)])
        };
        let (a_hi, a_lo) = band(&v.acf, r.acf.bound);
        let (c_hi, c_lo) = band(&v.ccf, r.ccf.bound);
        let h2 = ui.available_height() - 4.0;
        ui.columns(2, |cols| {
            widgets::chart(
                &mut cols[0],
                "softpid-validate-acf",
                h2,
                &format!("lag ({} outside the bounds)", r.acf.outside),
                "residual ACF",
                vec![
                    widgets::line("ACF", &v.acf, color::INPUT),
                    widgets::line("99 %", &a_hi, color::ERROR),
                    widgets::line("99 %", &a_lo, color::ERROR),
                ],
            );
            widgets::chart(
                &mut cols[1],
                "softpid-validate-ccf",
                h2,
                &format!("lag ({} outside the bounds)", r.ccf.outside),
                "input–residual CCF",
                vec![
                    widgets::line("CCF", &v.ccf, color::OUTPUT),
                    widgets::line("99 %", &c_hi, color::ERROR),
                    widgets::line("99 %", &c_lo, color::ERROR),
                ],
            );
        });
    }
}

/// The unit circle, for z-plane plots.
pub fn unit_circle() -> Vec<(f64, f64)> {
    (0..=128)
        .map(|i| {
            let a = std::f64::consts::TAU * f64::from(i) / 128.0;
            (a.cos(), a.sin())
        })
        .collect()
}
