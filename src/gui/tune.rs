//! Step 5, Tune: the controller's fields (gains, extra integrator, derivative with its filter
//! N, integrator dead-band, output limits, anti-windup with its tracking time Tt: the app's
//! field list, each row sending the `SetField` / `Adjust` the terminal's keys send) with
//! sliders for kp, ki and kd; the root locus in
//! the z-plane, where dragging a closed-loop pole (■) along its branch sets the varied gain
//! K ([`Action::SetLocusGain`], as MATLAB's Control System Designer does); the loop analysis
//! (ultimate point, margins, ramp error), the plant preview beside the model's ramp RMSE (the
//! nominal finger's ramp RMSE after the first flip in cm and its hunting verdict, run in the
//! background after every change: [`crate::app::text::plant_preview`]) and the model's step
//! and ramp responses.
//!
//! The locus view starts on the unit circle (|re|, |im| ≤ 1.3) and never rescales itself
//! when the locus changes, so a drag never moves the plot under the pointer; the scroll
//! wheel, a right-button box, "Zoom to the poles" and "Whole circle" change it (with
//! ts = 10 ms the dominant poles crowd near z = 1, where a zoomed view is needed to drag).

use egui::RichText;
use egui_plot::{Legend, MarkerShape, Plot, PlotBounds, PlotPoint, Points};

use super::identify::unit_circle;
use super::widgets::{self, StepUi, color};
use crate::app::{Action, FieldId, Level, TuneView};

/// The ζ/ωn grid of the z-plane (drawing only, the same every frame).
static ZETA_GRID: std::sync::LazyLock<Vec<Vec<(f64, f64)>>> =
    std::sync::LazyLock::new(crate::app::geometry::zeta_wn_grid);

/// What the controller-structure fields do (the terminal shows the same in its status line
/// when a field that does not apply is edited).
const STRUCTURE_HELP: &str = "filter N: the filtered derivative only (— otherwise). \
Tt: back-calculation only. Output limits (default: the finger's input range), anti-windup \
and the dead-band act in the simulation; the loop analysis is of the linear loop.";

/// Pointer distance (points) within which a press grabs a closed-loop pole.
pub const GRAB_RADIUS: f32 = 14.0;

/// Draw the Tune step.
pub fn show(ui: &mut egui::Ui, s: &mut StepUi<'_>) {
    let app = s.app;
    let Some(v) = &app.tune_view else {
        widgets::unavailable(
            ui,
            "No model yet: identify one in step 3 (or open a session with a model).",
        );
        return;
    };
    egui::Panel::left("softpid-tune-fields")
        .resizable(false)
        .exact_size(300.0)
        .show(ui, |ui| {
            // The list is long (17 rows): scroll in a short window rather than clip.
            egui::ScrollArea::vertical()
                .id_salt("softpid-tune-fields-scroll")
                .show(ui, |ui| {
                    widgets::field_list(ui, s);
                    ui.label(RichText::new(STRUCTURE_HELP).weak().small());
                    ui.separator();
                    ui.strong("gain sliders");
                    sliders(ui, s, v);
                });
        });
    let h = ui.available_height();
    let side = (0.62 * h).min(0.5 * ui.available_width()).max(200.0);
    ui.horizontal_top(|ui| {
        ui.vertical(|ui| {
            ui.label(format!(
                "root locus: {} (K = {:.4}) — drag a ■ along its branch",
                app.tune.locus_gain.name(),
                v.locus_k
            ));
            ui.horizontal(|ui| {
                if ui.button("Zoom to the poles").clicked() {
                    s.view.locus_view = Some(pole_view(v));
                }
                if ui.button("Whole circle").clicked() {
                    s.view.locus_view = Some(PlotBounds::from_min_max([-1.3, -1.3], [1.3, 1.3]));
                }
            });
            locus(ui, s, v, side);
        });
        ui.vertical(|ui| analysis(ui, s, v));
    });
    let h2 = ui.available_height() - 4.0;
    let curve: Vec<(f64, f64)> = app
        .tradeoff
        .iter()
        .filter_map(|(b, r)| r.map(|r| (*b, r)))
        .collect();
    ui.columns(2, |cols| {
        if curve.len() >= 2 {
            widgets::chart(
                &mut cols[0],
                "softpid-tune-tradeoff",
                h2,
                "Ms bound",
                "ramp RMSE cm",
                vec![widgets::line("trade-off RMSE(Ms)", &curve, color::SECOND)],
            );
        } else {
            widgets::chart(
                &mut cols[0],
                "softpid-tune-step",
                h2,
                "t s",
                "y",
                vec![widgets::line("model step response", &v.step, color::OUTPUT)],
            );
        }
        widgets::chart(
            &mut cols[1],
            "softpid-tune-ramp",
            h2,
            "t s",
            "cm",
            vec![
                widgets::line("ramp reference", &v.ramp_r, color::REFERENCE),
                widgets::line("model ramp response", &v.ramp_y, color::INPUT),
            ],
        );
    });
}

fn analysis(ui: &mut egui::Ui, s: &StepUi<'_>, v: &TuneView) {
    let an = v.analysis.as_ref();
    let m = an.map(|a| &a.margins);
    let u = v.ultimate.as_ref();
    ui.horizontal(|ui| {
        ui.label("closed loop");
        match an.map(|a| a.stable) {
            Some(true) => ui.label(RichText::new("stable").color(color::OUTPUT).strong()),
            Some(false) => ui.label(RichText::new("UNSTABLE").color(color::ERROR).strong()),
            None => ui.label("—"),
        };
        ui.label(format!(
            "loop type {}",
            an.map_or("—".into(), |a| a.constants.loop_type.to_string())
        ));
    });
    let f = widgets::fmt;
    ui.label(format!(
        "ku {}   ωu {} rad/s   Pu {} s",
        f(u.map(|u| u.ku), 4),
        f(u.map(|u| u.wu), 3),
        f(u.and_then(|u| u.pu), 4)
    ));
    ui.label(format!(
        "GM {}   PM {}°   Ms {}",
        f(m.and_then(|m| m.gm), 3),
        f(m.and_then(|m| m.pm), 1),
        f(m.and_then(|m| m.ms), 3)
    ));
    ui.label(format!(
        "ramp e_ss {} cm   model ramp RMSE {} cm",
        f(v.ramp_ess, 5),
        f(v.ramp_rmse, 5)
    ));
    let (level, plant) = crate::app::text::plant_preview(s.app);
    match level {
        Level::Info => {
            ui.label(plant);
        }
        Level::Warn => {
            ui.label(RichText::new(plant).color(color::WARN));
        }
        Level::Error => widgets::error_label(ui, &plant),
    }
    let c = &s.app.tune.cfg;
    ui.label(format!(
        "kp {:.4}   ki {:.4}   kd {:.5}{}",
        c.kp,
        c.ki,
        c.kd,
        if c.extra_integrator {
            "   + extra integrator"
        } else {
            ""
        }
    ));
    ui.label(format!("gains by {}", s.app.tune.method));
    if let Some(note) = s.app.tune_adoption_note() {
        ui.label(RichText::new(note).color(color::OUTPUT));
    }
    if let Some(e) = &v.error {
        widgets::error_label(ui, e);
    }
    if !s.app.tradeoff.is_empty() {
        let t: Vec<String> = s
            .app
            .tradeoff
            .iter()
            .map(|(b, r)| format!("Ms≤{b:.2}: {}", f(*r, 4)))
            .collect();
        ui.label(format!("trade-off {}", t.join("  ")));
    }
}

/// Sliders for kp, ki, kd: each sends `SetField` as it moves. The range is three times the
/// value (fixed while the slider is held, so it does not run away under the pointer).
fn sliders(ui: &mut egui::Ui, s: &mut StepUi<'_>, v: &TuneView) {
    let c = &s.app.tune.cfg;
    let ku = v.ultimate.map_or(1.0, |u| u.ku);
    for (id, name, value, fallback) in [
        (FieldId::KP, "kp", c.kp, ku),
        (FieldId::KI, "ki", c.ki, ku),
        (FieldId::KD, "kd", c.kd, 0.01 * ku),
    ] {
        let auto = if value > 0.0 { 3.0 * value } else { fallback };
        let max = *s.view.slider_max.entry(id).or_insert(auto);
        let mut x = value;
        let r = ui.add(egui::Slider::new(&mut x, 0.0..=max.max(value)).text(name));
        // Only a user's move counts: drawing a slider may round or clamp the value shown.
        let by_user = r.dragged() || r.has_focus() || r.clicked();
        if by_user && r.changed() && x != value {
            s.out.push(Action::SetField(id, format!("{x}")));
        }
        if !r.dragged() && !r.has_focus() {
            s.view.slider_max.insert(id, auto);
        }
    }
}

/// The runs of a branch within |re|, |im| ≤ 4 (finite): branches heading to infinity would
/// otherwise give the plot points it cannot draw.
fn near_runs(b: &[(f64, f64)]) -> Vec<&[(f64, f64)]> {
    let near = |p: &(f64, f64)| p.0.abs() <= 4.0 && p.1.abs() <= 4.0;
    b.split(|p| !near(p)).filter(|r| r.len() >= 2).collect()
}

/// A square view around the closed-loop poles (at least ±0.05 around their centre).
fn pole_view(v: &TuneView) -> PlotBounds {
    let poles = v.closed_loop_poles();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (re, im) in &poles {
        x0 = x0.min(*re);
        x1 = x1.max(*re);
        y0 = y0.min(*im);
        y1 = y1.max(*im);
    }
    if poles.is_empty() {
        return PlotBounds::from_min_max([-1.3, -1.3], [1.3, 1.3]);
    }
    let half = (0.75 * (x1 - x0).max(y1 - y0)).max(0.05);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    PlotBounds::from_min_max([cx - half, cy - half], [cx + half, cy + half])
}

fn locus(ui: &mut egui::Ui, s: &mut StepUi<'_>, v: &TuneView, side: f32) {
    let poles = v.closed_loop_poles();
    let new_view = s.view.locus_view.take();
    let resp = Plot::new("softpid-locus")
        .width(side)
        .height(side)
        .data_aspect(1.0)
        .default_x_bounds(-1.3, 1.3)
        .default_y_bounds(-1.3, 1.3)
        .legend(Legend::default())
        .allow_drag(false)
        .allow_double_click_reset(true)
        .x_axis_label("Re z")
        .y_axis_label("Im z")
        .show(ui, |p| {
            if let Some(b) = new_view {
                p.set_plot_bounds(b);
            }
            for g in ZETA_GRID.iter() {
                p.line(widgets::line("", g, egui::Color32::from_gray(60)).width(0.7));
            }
            p.line(widgets::line("unit circle", &unit_circle(), color::FAINT));
            for b in &v.branches {
                for run in near_runs(b) {
                    p.line(widgets::line("root locus", run, color::INPUT).width(2.5));
                }
            }
            let arr =
                |z: &[(f64, f64)]| -> Vec<[f64; 2]> { z.iter().map(|p| [p.0, p.1]).collect() };
            p.points(
                Points::new("open-loop poles", arr(&v.ol_poles))
                    .shape(MarkerShape::Cross)
                    .radius(4.0)
                    .color(color::THIRD),
            );
            p.points(
                Points::new("open-loop zeros", arr(&v.ol_zeros))
                    .shape(MarkerShape::Circle)
                    .radius(4.0)
                    .color(color::THIRD),
            );
            p.points(
                Points::new("closed-loop poles", arr(&poles))
                    .shape(MarkerShape::Square)
                    .filled(true)
                    .radius(4.0)
                    .color(color::ERROR),
            );
        });
    let t = resp.transform;
    s.view.locus_transform = Some(t);
    let r = &resp.response;
    let screen = |re: f64, im: f64| t.position_from_point(&PlotPoint::new(re, im));
    let nearest_pole = |pos: egui::Pos2| {
        poles
            .iter()
            .map(|&(re, im)| (screen(re, im).distance(pos), re, im))
            .min_by(|a, b| a.0.total_cmp(&b.0))
    };
    if let Some(pos) = r.hover_pos()
        && nearest_pole(pos).is_some_and(|p| p.0 <= GRAB_RADIUS)
    {
        ui.ctx().set_cursor_icon(egui::CursorIcon::Grab);
    }
    if r.drag_started() {
        let origin = ui.input(|i| i.pointer.press_origin());
        s.view.drag_branch = origin
            .and_then(nearest_pole)
            .filter(|p| p.0 <= GRAB_RADIUS)
            .and_then(|(_, re, im)| v.nearest_on_locus(re, im, None))
            .map(|lp| lp.branch);
    }
    if let Some(b) = s.view.drag_branch {
        ui.ctx().set_cursor_icon(egui::CursorIcon::Grabbing);
        if let Some(pos) = r.interact_pointer_pos() {
            let z = t.value_from_position(pos);
            if let Some(lp) = v.nearest_on_locus(z.x, z.y, Some(b))
                && (lp.k - v.locus_k).abs() > 1e-9 * v.locus_k.abs().max(1e-12)
            {
                s.out.push(Action::SetLocusGain(lp.k));
            }
        }
        if r.drag_stopped() || !r.dragged() {
            s.view.drag_branch = None;
        }
    }
}
