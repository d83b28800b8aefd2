//! Key and mouse bindings, and rendering at every terminal size from the 40×12 minimum up
//! (plus smaller ones, which get the "terminal too small" message), on every screen.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::PathBuf;

use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::crossterm::event::{
    KeyCode, KeyEvent, KeyModifiers, MouseButton, MouseEvent, MouseEventKind,
};
use softpid::app::{Action, App, Step};
use softpid::tui::{help_key, map_key, map_mouse};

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
    // `?` opens the help overlay (view state of the terminal UI); `?`, Esc and Enter close it.
    assert_eq!(help_key(&a, false, key(KeyCode::Char('?'))), Some(true));
    assert_eq!(map_key(&a, key(KeyCode::Char('?'))), None);
    for c in [KeyCode::Char('?'), KeyCode::Esc, KeyCode::Enter] {
        assert_eq!(help_key(&a, true, key(c)), Some(false), "{c:?}");
    }
    assert_eq!(help_key(&a, true, key(KeyCode::Tab)), None);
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
    a.apply(Action::UseModel(Box::new(common::closedloop_model(
        "armax2",
    ))));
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

#[test]
fn digits_go_to_all_eight_steps_and_a_click_on_a_candidate_row_selects_it() {
    let a = app();
    assert_eq!(
        map_key(&a, key(KeyCode::Char('6'))),
        Some(Action::GoTo(Step::Verify))
    );
    assert_eq!(
        map_key(&a, key(KeyCode::Char('8'))),
        Some(Action::GoTo(Step::Report))
    );
    assert_eq!(map_key(&a, key(KeyCode::Char('9'))), None);

    // The example session carries a candidate table (and its adoption).
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let (s, _) = softpid::session::Session::load(root.join("sessions/example.json")).unwrap();
    let mut a = App::with_session(
        s,
        None,
        root.join("assets/fingers"),
        PathBuf::from("no-such-dir"),
    );
    a.autosave_enabled = false;
    a.apply(Action::GoTo(Step::Verify));
    let n = a
        .session
        .verification
        .result
        .as_ref()
        .unwrap()
        .candidates
        .len();
    assert_eq!(a.list_len(Step::Verify), a.verify_rows_start() + n);
    let click = |col, row| MouseEvent {
        kind: MouseEventKind::Down(MouseButton::Left),
        column: col,
        row,
        modifiers: KeyModifiers::NONE,
    };
    let l = softpid::tui::view::layout(ratatui::layout::Rect::new(0, 0, 100, 30), &a).unwrap();
    let (rows, first) = softpid::tui::view::verify_table_rows(&l, &a).unwrap();
    assert!(rows.height >= 5, "{rows:?}");
    let start = a.verify_rows_start();
    assert_eq!(
        map_mouse(&a, click(rows.x + 3, rows.y + 2), 100, 30),
        Some(Action::Select(start + first + 2))
    );
    // The selected row stays on screen as the selection walks the whole table.
    a.apply(Action::Select(start));
    for _ in 0..n + 2 {
        a.apply(Action::Down);
        let (rows, first) = softpid::tui::view::verify_table_rows(&l, &a).unwrap();
        if let Some(i) = a.selected_candidate() {
            assert!(
                i >= first && i < first + rows.height as usize,
                "row {i} not in {first}..+{}",
                rows.height
            );
            let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
            t.draw(|f| f.render_widget(&a, f.area())).unwrap();
            let text = format!("{}", t.backend());
            assert!(
                text.contains(&format!("{} of {n} candidates", i + 1)),
                "{text}"
            );
        }
    }
    assert_eq!(a.selected_candidate(), Some(n - 1));
    // Every size renders the table without panicking.
    for (w, h) in [(40, 12), (60, 16), (80, 24), (160, 50), (250, 70)] {
        let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
        t.draw(|f| f.render_widget(&a, f.area())).unwrap();
        assert!(format!("{}", t.backend()).contains("Verify"), "{w}×{h}");
    }
}
