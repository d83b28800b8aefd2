//! Snapshot tests of every screen on ratatui's `TestBackend` at 80×24, 120×40, 100×30 and
//! the smallest supported size 40×12, plus the help overlay, a prompt, the quit dialog and the
//! "terminal too small" message; and explicit checks that the Identify reason and every label
//! of the Tune analysis are whole at 80×24 and 120×40 (a snapshot records whatever is cut). The walk is the default scenario with fixed seeds (PRBS
//! seed 1 and its neighbours as trials), so the screens are deterministic. After an
//! intended change: `cargo insta review` (or `INSTA_UPDATE=always cargo test --test
//! tui_snapshots`) and commit the `.snap` files.
#![allow(clippy::unwrap_used)]

mod common;

use common::select;
use std::path::PathBuf;
use std::time::Duration;

use ratatui::Terminal;
use ratatui::backend::TestBackend;
use softpid::app::{Action, App, FieldId, Step};

fn render(app: &App, w: u16, h: u16) -> String {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| f.render_widget(app, f.area())).unwrap();
    format!("{}", t.backend())
}

/// The screen with the help overlay open (view state of the terminal UI).
fn render_help(app: &App, w: u16, h: u16) -> String {
    let mut view = softpid::tui::view::ViewState::new();
    view.help = true;
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| softpid::tui::view::render(app, &view, f.area(), f.buffer_mut()))
        .unwrap();
    format!("{}", t.backend())
}

/// The text inside the bordered box titled `title` on a rendered `screen` (as `render`
/// returns it), rows joined and whitespace collapsed: what a reader of the box gets, wrapped
/// or not. Panics naming the box when it is not on screen.
fn box_text(screen: &str, title: &str) -> String {
    let rows: Vec<Vec<char>> = screen
        .lines()
        .map(|l| l.trim_matches('"').chars().collect())
        .collect();
    let t: Vec<char> = title.chars().collect();
    let (r, c) = rows
        .iter()
        .enumerate()
        .find_map(|(r, row)| {
            (0..row.len())
                .find(|&c| row[c..].starts_with(&t))
                .map(|c| (r, c))
        })
        .unwrap_or_else(|| panic!("no box titled {title:?} on\n{screen}"));
    let left = (0..=c).rev().find(|&x| rows[r][x] == '┌').unwrap();
    let right = (c..rows[r].len()).find(|&x| rows[r][x] == '┐').unwrap();
    let bottom = (r + 1..rows.len())
        .find(|&y| rows[y].get(left) == Some(&'└'))
        .unwrap();
    let inner: Vec<String> = rows[r + 1..bottom]
        .iter()
        .map(|row| row[left + 1..right].iter().collect())
        .collect();
    flat(&inner.join(" "))
}

/// Whitespace runs collapsed to one space.
fn flat(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The default scenario walked through Experiment, Identify (orders 1–4, 2 trials), Tune
/// (Ziegler–Nichols) and, last, Verify, with a snapshot of every screen on the way.
#[test]
fn every_screen_at_80x24_120x40_100x30_and_40x12_with_the_long_labels_whole() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    // A sessions folder that does not exist: nothing is listed, nothing written.
    let mut a = App::with_assets(
        root.join("assets/fingers"),
        PathBuf::from("no-such-dir/sessions"),
    );
    a.autosave_enabled = false;
    let both = |a: &App| {
        [(80, 24), (120, 40), (100, 30), (40, 12)]
            .iter()
            .map(|&(w, h)| render(a, w, h))
            .collect::<Vec<_>>()
            .join("\n")
    };
    insta::assert_snapshot!("finger", both(&a));
    select(&mut a, FieldId::USE_FINGER);
    a.apply(Action::Activate);
    insta::assert_snapshot!("experiment_design", both(&a));
    select(&mut a, FieldId::RUN_EXPERIMENT);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    insta::assert_snapshot!("experiment_run", both(&a));
    a.apply(Action::GoTo(Step::Identify));
    a.apply(Action::SetField(FieldId::MAX_ORDER, "4".into()));
    a.apply(Action::SetField(FieldId::TRIALS, "2".into()));
    insta::assert_snapshot!("identify_settings", both(&a));
    select(&mut a, FieldId::RUN_IDENTIFY);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(300)));
    assert!(a.session.identification.model.is_some(), "{:?}", a.status);
    insta::assert_snapshot!("identify_table", both(&a));
    // The recommendation's reason whole at both sizes (a snapshot records whatever is cut).
    let reason = a
        .session
        .identification
        .order_table
        .as_ref()
        .unwrap()
        .recommended
        .as_ref()
        .unwrap()
        .reason
        .clone();
    for (w, h) in [(80, 24), (120, 40)] {
        let b = box_text(&render(&a, w, h), "order selection");
        assert!(
            b.contains(&flat(&reason)),
            "the reason is cut at {w}×{h}: {b}\nreason: {reason}"
        );
    }
    a.apply(Action::GoTo(Step::Validate));
    insta::assert_snapshot!("validate", both(&a));
    select(&mut a, FieldId::ACCEPT_MODEL);
    a.apply(Action::Activate);
    select(&mut a, FieldId::RULE);
    a.apply(Action::Activate);
    // The plant preview of the rule's controller runs in the background: shown once done.
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    assert!(
        a.plant_preview
            .as_ref()
            .is_some_and(|p| p.metrics.is_some()),
        "{:?}",
        a.plant_preview
    );
    insta::assert_snapshot!("tune", both(&a));
    // Every label of the loop analysis whole at both sizes.
    {
        use softpid::app::text::fmt_opt as f;
        let v = a.tune_view.as_ref().unwrap();
        let u = v.ultimate.as_ref();
        let m = v.analysis.as_ref().map(|x| &x.margins);
        let want = [
            "closed loop stable loop type 2".to_string(),
            format!(
                "ku {} ωu {} rad/s Pu {} s",
                f(u.map(|u| u.ku), 4),
                f(u.map(|u| u.wu), 3),
                f(u.and_then(|u| u.pu), 4)
            ),
            format!(
                "GM {} PM {}° Ms {}",
                f(m.and_then(|m| m.gm), 3),
                f(m.and_then(|m| m.pm), 1),
                f(m.and_then(|m| m.ms), 3)
            ),
            format!(
                "model ramp RMSE {} cm e_ss {} cm",
                f(v.ramp_rmse, 5),
                f(v.ramp_ess, 5)
            ),
            flat(&softpid::app::text::plant_preview(&a).1),
            "gains by zn".to_string(),
        ];
        for (w, h) in [(80, 24), (120, 40)] {
            let b = box_text(&render(&a, w, h), "loop analysis");
            for l in &want {
                assert!(b.contains(l.as_str()), "`{l}` is cut at {w}×{h}: {b}");
            }
        }
    }
    a.apply(Action::GoTo(Step::Simulate));
    insta::assert_snapshot!("simulate", both(&a));
    a.apply(Action::CycleSpeed);
    a.apply(Action::CycleSpeed);
    select(&mut a, FieldId::SIM_RUN);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(120)));
    a.apply(Action::ToggleBaseline);
    insta::assert_snapshot!("simulate_done", both(&a));
    a.apply(Action::GoTo(Step::Report));
    insta::assert_snapshot!("report", both(&a));

    // Overlays: help, a prompt, the quit dialog; and below the minimum size.
    a.apply(Action::GoTo(Step::Tune));
    insta::assert_snapshot!("tune_help", render_help(&a, 100, 30));
    select(&mut a, FieldId::KP);
    a.apply(Action::Edit);
    a.apply(Action::Input('x'));
    insta::assert_snapshot!("tune_prompt", render(&a, 100, 30));
    a.apply(Action::Cancel);
    a.apply(Action::Quit);
    insta::assert_snapshot!("quit_dialog", render(&a, 40, 12));
    insta::assert_snapshot!("too_small", render(&a, 39, 11));

    // Verify last (the screens above keep the Tune step's controller): the candidate table
    // on the finger, the recommended row adopted with Enter.
    a.apply(Action::Confirm(false));
    a.apply(Action::GoTo(Step::Verify));
    select(&mut a, FieldId::RUN_VERIFICATION);
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(300)));
    assert!(a.selected_candidate().is_some(), "{:?}", a.status);
    a.apply(Action::Activate);
    assert!(a.session.verification.adopted.is_some(), "{:?}", a.status);
    insta::assert_snapshot!("verify", both(&a));
}

#[test]
fn the_long_job_question_wraps_its_warning_whole_inside_the_dialog_at_80x24_and_40x12() {
    let mut a = App::new();
    a.autosave_enabled = false;
    a.apply(Action::SetField(FieldId::STIFFNESS, "1e9".into()));
    a.apply(Action::GoTo(Step::Experiment));
    select(&mut a, FieldId::RUN_EXPERIMENT);
    a.apply(Action::Activate);
    let Some(softpid::app::Dialog::LongJob { warning, .. }) = a.dialog.clone() else {
        panic!("no question: {:?}", a.status);
    };
    let s = render(&a, 80, 24);
    insta::assert_snapshot!("long_job_dialog", s);
    let inside = flat(&s.replace(['│', '"'], " "));
    assert!(inside.contains(&flat(&warning)), "the warning whole:\n{s}");
    assert!(
        inside.contains("Run the experiment anyway? (y/n, Esc cancels)"),
        "{s}"
    );
    // On the smallest screen the dialog is cut to the screen, never beyond it.
    let small = render(&a, 40, 12);
    assert!(
        small
            .lines()
            .all(|l| l.trim_matches('"').chars().count() <= 40)
    );
}
