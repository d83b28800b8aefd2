//! Key and mouse bindings, and rendering at every terminal size from the 40×12 minimum up
//! (plus smaller ones, which get the "terminal too small" message), on every screen.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{
    KeyCode, KeyEvent, KeyModifiers, MouseButton, MouseEvent, MouseEventKind,
};
use softpid::app::{Action, App, Step};
use softpid::tui::{map_key, map_mouse};

fn app() -> App {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut a = App::with_assets(root.join("assets/fingers"), PathBuf::from("no-such-dir"));
    a.autosave_enabled = false;
    a
}

fn key(c: KeyCode) -> KeyEvent {
    KeyEvent::new(c, KeyModifiers::NONE)
}

#[test]
fn keys_map_to_actions_by_modal_state() {
    let mut a = app();
    assert_eq!(map_key(&a, key(KeyCode::Tab)), Some(Action::NextStep));
    assert_eq!(map_key(&a, key(KeyCode::BackTab)), Some(Action::PrevStep));
    assert_eq!(
        map_key(&a, key(KeyCode::Char('5'))),
        Some(Action::GoTo(Step::Tune))
    );
    assert_eq!(map_key(&a, key(KeyCode::Char('j'))), Some(Action::Down));
    assert_eq!(map_key(&a, key(KeyCode::Up)), Some(Action::Up));
    assert_eq!(
        map_key(&a, key(KeyCode::Char('l'))),
        Some(Action::Adjust {
            dir: 1,
            coarse: false
        })
    );
    assert_eq!(
        map_key(&a, KeyEvent::new(KeyCode::Left, KeyModifiers::SHIFT)),
        Some(Action::Adjust {
            dir: -1,
            coarse: true
        })
    );
    assert_eq!(
        map_key(&a, key(KeyCode::Char('?'))),
        Some(Action::ToggleHelp)
    );
    assert_eq!(map_key(&a, key(KeyCode::Char('s'))), Some(Action::Save));
    assert_eq!(map_key(&a, key(KeyCode::Char('q'))), Some(Action::Quit));
    // In a prompt, digits and letters are text.
    a.apply(Action::Select(2));
    a.apply(Action::Activate);
    assert!(a.prompt.is_some());
    assert_eq!(
        map_key(&a, key(KeyCode::Char('5'))),
        Some(Action::Input('5'))
    );
    assert_eq!(
        map_key(&a, key(KeyCode::Char('q'))),
        Some(Action::Input('q'))
    );
    assert_eq!(map_key(&a, key(KeyCode::Esc)), Some(Action::Cancel));
    a.apply(Action::Cancel);
    // In the quit dialog, y/n answer.
    a.dirty = true;
    a.apply(Action::Quit);
    assert_eq!(
        map_key(&a, key(KeyCode::Char('y'))),
        Some(Action::Confirm(true))
    );
    assert_eq!(
        map_key(&a, key(KeyCode::Char('n'))),
        Some(Action::Confirm(false))
    );
}

#[test]
fn clicks_on_the_stepper_and_on_fields_select_them() {
    let a = app();
    let click = |col, row| MouseEvent {
        kind: MouseEventKind::Down(MouseButton::Left),
        column: col,
        row,
        modifiers: KeyModifiers::NONE,
    };
    // Sidebar rows start below its top border.
    assert_eq!(
        map_mouse(&a, click(3, 5), 100, 30),
        Some(Action::GoTo(Step::Tune))
    );
    assert_eq!(
        map_mouse(&a, click(3, 1), 100, 30),
        Some(Action::GoTo(Step::Finger))
    );
    // The field list is right of the sidebar.
    assert_eq!(
        map_mouse(&a, click(20, 3), 100, 30),
        Some(Action::Select(2))
    );
    assert_eq!(
        map_mouse(&a, click(20, 3), 30, 10),
        None,
        "too small: nothing to click"
    );
}

#[test]
fn every_screen_renders_at_every_size_without_panicking() {
    let mut a = app();
    a.apply(Action::UseModel(Box::new(
        serde_json::from_str(
            &std::fs::read_to_string(
                PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/reference/closedloop/armax2.json"),
            )
            .unwrap(),
        )
        .unwrap(),
    )));
    for step in Step::ALL {
        a.apply(Action::GoTo(step));
        for (w, h) in [
            (20, 5),
            (39, 12),
            (40, 11),
            (40, 12),
            (41, 13),
            (60, 16),
            (80, 24),
            (100, 30),
            (160, 50),
            (250, 70),
        ] {
            let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
            t.draw(|f| f.render_widget(&a, f.area())).unwrap();
            let text = format!("{}", t.backend());
            if w < 40 || h < 12 {
                assert!(text.contains("terminal too small"), "{w}×{h}");
            } else {
                assert!(text.contains(step.title()), "{step:?} at {w}×{h}:\n{text}");
            }
        }
    }
}
