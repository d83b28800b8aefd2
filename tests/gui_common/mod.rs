//! Helpers of the headless GUI tests: a kittest harness on the window, frames that let the
//! background jobs finish, and clicks and typing by accessible label.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::Path;
use std::time::{Duration, Instant};

use egui_kittest::Harness;
use egui_kittest::kittest::{Queryable, by};
use softpid::app::App;
use softpid::gui::GuiApp;

#[path = "../common/mod.rs"]
mod common;

pub use common::root;

/// A reference model from `tests/data/reference/closedloop/NAME.json` (located by
/// `tests/common`, the one place that finds test data).
pub fn model(name: &str) -> softpid::ident::Model {
    common::closedloop_model(name)
}

/// The app on the default scenario, sessions (and the autosave) in `dir`.
pub fn app_in(dir: &Path) -> App {
    App::with_assets(root().join("assets/fingers"), dir.join("sessions"))
}

/// A 1400×950 harness on the window, one frame drawn.
pub fn harness(app: App) -> Harness<'static, GuiApp> {
    let mut h = Harness::builder()
        .with_size([1400.0, 950.0])
        .build_ui_state(|ui, g: &mut GuiApp| g.show(ui), GuiApp::new(app));
    frames(&mut h, 2);
    h
}

/// Run `n` frames.
pub fn frames(h: &mut Harness<'_, GuiApp>, n: usize) {
    for _ in 0..n {
        h.step();
    }
}

/// Run frames until no job runs (true) or `timeout` passes (false).
pub fn settle(h: &mut Harness<'_, GuiApp>, timeout: Duration) -> bool {
    let end = Instant::now() + timeout;
    loop {
        h.step();
        if !h.state().app.busy() {
            frames(h, 2);
            return true;
        }
        if Instant::now() >= end {
            return false;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Click the widget labelled exactly `label`, then draw two frames.
pub fn click(h: &mut Harness<'_, GuiApp>, label: &str) {
    h.get_by_label(label).click();
    frames(h, 2);
}

/// Click the widget whose label contains `part`.
pub fn click_containing(h: &mut Harness<'_, GuiApp>, part: &str) {
    h.get_by_label_contains(part).click();
    frames(h, 2);
}

/// Type `text` into the text box labelled `label` (as a screen reader sets a value), then
/// draw two frames.
pub fn type_into(h: &mut Harness<'_, GuiApp>, label: &str, text: &str) {
    h.get(by().role(egui::accesskit::Role::TextInput).label(label))
        .set_text_value_accesskit(text);
    frames(h, 2);
}
