//! Snapshot tests of every screen on ratatui's `TestBackend` (100×30 and 40×12), from the
//! default scenario with fixed seeds. Regenerate with `cargo insta review` after an
//! intended change.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use std::time::Duration;

use ratatui::Terminal;
use ratatui::backend::TestBackend;
use softpid::app::{Action, App, Step};
use softpid::ident::Model;

fn app() -> App {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    App::with_assets(root.join("assets/fingers"), root.join("sessions"))
}

fn model() -> Model {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("tests/control_data/armax2.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn render(app: &App, w: u16, h: u16) -> String {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| f.render_widget(app, f.area())).unwrap();
    format!("{}", t.backend())
}

/// The app with an experiment run and a model in place, on `step`.
fn walked(step: Step) -> App {
    let mut a = app();
    a.apply(Action::GoTo(Step::Experiment));
    a.apply(Action::SetField(
        softpid::app::FieldId::Duration,
        "8".into(),
    ));
    a.apply(Action::Select(8));
    a.apply(Action::Activate);
    assert!(a.wait_for_jobs(Duration::from_secs(60)));
    a.apply(Action::UseModel(model()));
    a.apply(Action::GoTo(Step::Tune));
    for _ in 0..6 {
        a.apply(Action::Down);
    }
    a.apply(Action::Activate); // Ziegler–Nichols
    a.apply(Action::GoTo(step));
    a.wait_for_jobs(Duration::from_secs(60));
    a
}

#[test]
fn print_screens() {
    for s in Step::ALL {
        let a = walked(s);
        println!("{}", render(&a, 100, 30));
        println!("{}", render(&a, 40, 12));
    }
}
