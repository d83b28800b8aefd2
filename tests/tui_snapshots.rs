//! Snapshot tests of every screen on ratatui's `TestBackend` at 100×30 and at the smallest
//! supported size 40×12, plus the help overlay, a prompt, the quit dialog and the
//! "terminal too small" message. The walk is the default scenario with fixed seeds (PRBS
//! seed 1 and its neighbours as trials), so the screens are deterministic. After an
//! intended change: `cargo insta review` (or `INSTA_UPDATE=always cargo test --test
//! tui_snapshots`) and commit the `.snap` files.
#![allow(clippy::unwrap_used)]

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

fn select(a: &mut App, id: FieldId) {
    let i = a.fields(a.step).iter().position(|f| f.id == id).unwrap();
    a.apply(Action::Select(i));
}

/// The default scenario walked through Experiment, Identify (orders 1–4, 2 trials), Tune
/// (Ziegler–Nichols) and, last, Verify, with a snapshot of every screen on the way.
#[test]
fn every_screen_at_100x30_and_40x12() {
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
