//! The Tune step of the desktop window, headless (egui_kittest, no GPU): a gain typed into
//! its field and a closed-loop pole dragged along its root-locus branch both change the
//! controller through the app's actions, and the drag lands on the gain of the point where
//! the pointer let go.
#![cfg(feature = "gui")]
#![allow(clippy::unwrap_used)]

mod gui_common;

use std::time::Duration;

use egui_kittest::kittest::Queryable;
use gui_common::{app_in, click, frames, harness, settle, type_into};
use softpid::app::{Action, Step};
use softpid::ident::Model;

/// The window on the Tune step with the ARMAX(2) test model and Ziegler–Nichols gains.
fn tuned(dir: &std::path::Path) -> egui_kittest::Harness<'static, softpid::gui::GuiApp> {
    let m: Model = gui_common::model("armax2");
    let mut app = app_in(dir);
    app.autosave_enabled = false;
    app.apply(Action::UseModel(Box::new(m)));
    app.apply(Action::GoTo(Step::Tune));
    let mut h = harness(app);
    click(&mut h, "Apply rule");
    assert!(h.state().app.tune.cfg.kp > 0.0);
    h
}

#[test]
fn typing_kp_into_its_field_sets_the_gain() {
    let tmp = tempfile::tempdir().unwrap();
    let mut h = tuned(tmp.path());
    type_into(&mut h, "kp", "0.25");
    assert_eq!(h.state().app.tune.cfg.kp, 0.25);
    assert_eq!(h.state().app.tune.method.to_string(), "manual");
    let r = h.state().app.session.controller.result.as_ref().unwrap();
    assert_eq!(r.pid.kp, 0.25);
    // The plant preview of the typed controller runs in the background, then shows beside
    // the model's ramp RMSE.
    assert!(settle(&mut h, Duration::from_secs(60)));
    let p = h.state().app.plant_preview.clone().unwrap();
    assert_eq!(p.config, h.state().app.tune.cfg);
    assert!(p.metrics.is_some(), "{p:?}");
    let (_, line) = softpid::app::text::plant_preview(&h.state().app);
    assert!(line.starts_with("plant: "), "{line}");
    assert!(
        h.query_by_label(&line).is_some(),
        "no `{line}` on the Tune screen"
    );
    // A value the app rejects leaves the gain alone and says why.
    type_into(&mut h, "kp", "abc");
    assert_eq!(h.state().app.tune.cfg.kp, 0.25);
    assert_eq!(h.state().app.status.level, softpid::app::Level::Error);
}

#[test]
fn dragging_a_closed_loop_pole_along_its_branch_sets_the_gain() {
    let tmp = tempfile::tempdir().unwrap();
    let mut h = tuned(tmp.path());
    // The poles crowd near z = 1 (ts = 10 ms): zoom in first, as a user would.
    click(&mut h, "Zoom to the poles");
    frames(&mut h, 2);
    let (kp0, ki0, kd0) = {
        let c = &h.state().app.tune.cfg;
        (c.kp, c.ki, c.kd)
    };
    // The pole and the point of its branch (at an overall gain K between 0.05 and 2.9)
    // that are farthest apart on screen, inside the plot's fixed view.
    let g = h.state();
    let v = g.app.tune_view.as_ref().unwrap();
    let bounds = g.locus_bounds().unwrap();
    let inside = |re: f64, im: f64| {
        let (x, y) = (bounds.range_x(), bounds.range_y());
        let (mx, my) = (0.1 * (x.end() - x.start()), 0.1 * (y.end() - y.start()));
        re > x.start() + mx && re < x.end() - mx && im > y.start() + my && im < y.end() - my
    };
    let mut best: Option<(f32, egui::Pos2, egui::Pos2, usize, f64)> = None;
    for (re, im) in v.closed_loop_poles() {
        let b = v.nearest_on_locus(re, im, None).unwrap().branch;
        let from = g.locus_screen_pos(re, im).unwrap();
        for (j, &k) in v.locus_gains.iter().enumerate() {
            let (tr, ti) = v.branches[b][j];
            if !(0.05..=2.9).contains(&k) || !inside(tr, ti) {
                continue;
            }
            let to = g.locus_screen_pos(tr, ti).unwrap();
            let d = from.distance(to);
            if best.is_none_or(|(bd, ..)| d > bd) {
                best = Some((d, from, to, b, k));
            }
        }
    }
    let (_, start, target, branch, k_target) = best.unwrap();
    assert!(
        start.distance(target) > 12.0,
        "the drag must move the pointer noticeably: {start:?} → {target:?}"
    );
    // Press on the pole, move along in a few steps, let go on the target point.
    h.hover_at(start);
    h.step();
    h.drag_at(start);
    h.step();
    for i in 1..=8 {
        let s = i as f32 / 8.0;
        h.hover_at(start + s * (target - start));
        h.step();
    }
    h.drop_at(target);
    frames(&mut h, 3);

    let c = &h.state().app.tune.cfg;
    let scale = c.kp / kp0;
    assert!(
        (scale - k_target).abs() < 0.03 * k_target,
        "overall gain after the drag {scale}, expected ≈ {k_target} (branch {branch})"
    );
    // The overall gain scales the three gains together: the PID zeros stay put.
    for (now, before) in [(c.ki, ki0), (c.kd, kd0)] {
        assert!(
            (now - scale * before).abs() <= 1e-9 * before.abs(),
            "{now} is not {scale} × {before}"
        );
    }
    assert_eq!(h.state().app.tune.method.to_string(), "manual");
    // The closed-loop pole now sits where the pointer let go.
    let v = h.state().app.tune_view.as_ref().unwrap();
    let (tr, ti) = {
        let g = h.state();
        let p = g.locus_screen_pos(0.0, 0.0).unwrap();
        let _ = p;
        let t = target;
        // Back to the z-plane through the nearest pole on screen.
        v.closed_loop_poles()
            .into_iter()
            .min_by(|a, b| {
                g.locus_screen_pos(a.0, a.1)
                    .unwrap()
                    .distance(t)
                    .total_cmp(&g.locus_screen_pos(b.0, b.1).unwrap().distance(t))
            })
            .unwrap()
    };
    let landed = h.state().locus_screen_pos(tr, ti).unwrap();
    assert!(
        landed.distance(target) < 6.0,
        "a pole landed at {landed:?}, the pointer let go at {target:?}"
    );
}

#[test]
fn a_press_away_from_every_pole_does_not_change_the_gain() {
    let tmp = tempfile::tempdir().unwrap();
    let mut h = tuned(tmp.path());
    let kp0 = h.state().app.tune.cfg.kp;
    // The plot's corner (|z| ≈ 1.8): no pole there.
    let a = h.state().locus_screen_pos(-1.25, 1.25).unwrap();
    let b = h.state().locus_screen_pos(-0.5, 0.5).unwrap();
    h.hover_at(a);
    h.step();
    h.drag_at(a);
    h.step();
    for i in 1..=4 {
        h.hover_at(a + (i as f32 / 4.0) * (b - a));
        h.step();
    }
    h.drop_at(b);
    frames(&mut h, 2);
    assert_eq!(h.state().app.tune.cfg.kp, kp0);
}

#[test]
fn the_tune_panel_shows_the_dead_band_field_and_typing_into_it_sets_the_dead_band() {
    use egui_kittest::kittest::{Queryable, by};
    let tmp = tempfile::tempdir().unwrap();
    let mut h = tuned(tmp.path());
    assert_eq!(h.state().app.tune.cfg.dead_band, 0.0);
    // Shown: the field's label and its text box, with the app's value.
    h.get(
        by().role(egui::accesskit::Role::Label)
            .label("dead-band (cm)"),
    );
    let value = h
        .get(
            by().role(egui::accesskit::Role::TextInput)
                .label("dead-band (cm)"),
        )
        .value();
    assert_eq!(value.as_deref(), Some("0"));
    type_into(&mut h, "dead-band (cm)", "0.002");
    let app = &h.state().app;
    assert_eq!(app.tune.cfg.dead_band, 0.002);
    assert_eq!(app.session.controller.settings.dead_band, 0.002);
    assert_eq!(
        app.session
            .controller
            .result
            .as_ref()
            .unwrap()
            .pid
            .dead_band,
        0.002
    );
    // A negative dead-band is refused with the field's name and changes nothing.
    type_into(&mut h, "dead-band (cm)", "-0.001");
    let app = &h.state().app;
    assert_eq!(app.tune.cfg.dead_band, 0.002);
    assert_eq!(app.status.level, softpid::app::Level::Error);
    assert!(
        app.status.text.starts_with("dead-band (cm): "),
        "{}",
        app.status.text
    );
}
