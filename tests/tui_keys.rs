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

fn ctrl(c: char) -> KeyEvent {
    KeyEvent::new(KeyCode::Char(c), KeyModifiers::CONTROL)
}

/// Press `k` as the terminal UI does: map it, apply the action.
fn press(a: &mut App, k: KeyEvent) {
    if let Some(action) = map_key(a, k) {
        a.apply(action);
    }
}

fn type_keys(a: &mut App, text: &str) {
    for c in text.chars() {
        press(a, key(KeyCode::Char(c)));
    }
}

fn buffer(a: &App) -> String {
    a.prompt.as_ref().unwrap().buffer.clone()
}

fn select_field(a: &mut App, id: softpid::app::FieldId) {
    let i = a.fields(a.step).iter().position(|f| f.id == id).unwrap();
    a.apply(Action::Select(i));
}

#[test]
fn typing_after_e_replaces_the_old_value_and_the_prompt_edits_as_a_shell_line() {
    use softpid::app::FieldId;
    let mut a = app();
    select_field(&mut a, FieldId::GRAVITY);
    // `e` opens the prompt on the old value, selected: typing replaces it (not `196.29.8`).
    press(&mut a, key(KeyCode::Char('e')));
    assert_eq!(buffer(&a), "196.2");
    assert!(a.prompt.as_ref().unwrap().selected);
    type_keys(&mut a, "9.8");
    assert_eq!(buffer(&a), "9.8");
    press(&mut a, key(KeyCode::Enter));
    assert_eq!(a.session.finger.definition.environment.gravity, 9.8);

    // A cursor key first deselects and keeps the old value for editing.
    press(&mut a, key(KeyCode::Char('e')));
    press(&mut a, key(KeyCode::End));
    type_keys(&mut a, "1");
    assert_eq!(buffer(&a), "9.81");
    press(&mut a, key(KeyCode::Home));
    type_keys(&mut a, "1");
    assert_eq!(buffer(&a), "19.81");
    press(&mut a, key(KeyCode::Delete));
    assert_eq!(buffer(&a), "1.81");
    press(&mut a, ctrl('e'));
    press(&mut a, key(KeyCode::Backspace));
    assert_eq!(buffer(&a), "1.8");
    press(&mut a, ctrl('a'));
    press(&mut a, ctrl('k'));
    assert_eq!(buffer(&a), "");
    type_keys(&mut a, "12.5");
    press(&mut a, key(KeyCode::Left));
    press(&mut a, key(KeyCode::Left));
    // Ctrl-U deletes everything before the cursor.
    press(&mut a, ctrl('u'));
    assert_eq!(buffer(&a), ".5");
    assert_eq!(a.prompt.as_ref().unwrap().cursor(), 0);
    press(&mut a, key(KeyCode::End));
    press(&mut a, ctrl('u'));
    assert_eq!(buffer(&a), "", "Ctrl-U at the end clears the line");
    type_keys(&mut a, "20");
    press(&mut a, key(KeyCode::Enter));
    assert_eq!(a.session.finger.definition.environment.gravity, 20.0);

    // Backspace (or Ctrl-U) on the selected old value deletes all of it.
    press(&mut a, key(KeyCode::Char('e')));
    press(&mut a, key(KeyCode::Backspace));
    assert_eq!(buffer(&a), "");
    press(&mut a, key(KeyCode::Esc));
    assert!(a.prompt.is_none());
    assert_eq!(a.session.finger.definition.environment.gravity, 20.0);

    // Ctrl-W deletes the word before the cursor, back to a space or a `/`.
    select_field(&mut a, FieldId::FRICTION);
    press(&mut a, key(KeyCode::Char('e')));
    press(&mut a, ctrl('u'));
    assert_eq!(buffer(&a), "", "Ctrl-U on the selection clears it");
    type_keys(&mut a, "sessions/old/run.json");
    press(&mut a, ctrl('w'));
    assert_eq!(buffer(&a), "sessions/old/");
    press(&mut a, ctrl('w'));
    assert_eq!(buffer(&a), "sessions/");
    type_keys(&mut a, "0.1 0.2");
    press(&mut a, ctrl('w'));
    assert_eq!(buffer(&a), "sessions/0.1 ");
    press(&mut a, ctrl('w'));
    press(&mut a, ctrl('w'));
    assert_eq!(buffer(&a), "");
    press(&mut a, ctrl('w'));
    assert_eq!(buffer(&a), "", "nothing left: no panic");
    press(&mut a, key(KeyCode::Left));
    press(&mut a, key(KeyCode::Delete));
    press(&mut a, key(KeyCode::Backspace));
    // Multi-byte text: the cursor counts characters.
    type_keys(&mut a, "ΔR→x");
    press(&mut a, key(KeyCode::Left));
    press(&mut a, key(KeyCode::Backspace));
    assert_eq!(buffer(&a), "ΔRx");
    press(&mut a, key(KeyCode::Esc));
}

/// The style of the cell at column `col` of `row`.
fn style_at(t: &Terminal<TestBackend>, row: u16, col: u16) -> ratatui::style::Style {
    t.backend().buffer()[(col, row)].style()
}

fn find(t: &Terminal<TestBackend>, text: &str) -> Option<(u16, u16)> {
    let b = t.backend().buffer();
    for y in 0..b.area.height {
        let line: String = (0..b.area.width).map(|x| b[(x, y)].symbol()).collect();
        if let Some(byte) = line.find(text) {
            let col = line[..byte].chars().count() as u16;
            return Some((col, y));
        }
    }
    None
}

#[test]
fn the_prompt_draws_the_selected_old_value_and_the_cursor() {
    use ratatui::style::Color;
    use softpid::app::FieldId;
    let mut a = app();
    select_field(&mut a, FieldId::GRAVITY);
    press(&mut a, key(KeyCode::Char('e')));
    let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
    t.draw(|f| f.render_widget(&a, f.area())).unwrap();
    // The prompt's line (the field list shows `196.20`).
    let (x, y) = find(&t, "196.2 ").unwrap();
    assert_eq!(style_at(&t, y, x).bg, Some(Color::Cyan), "selected");
    assert_eq!(style_at(&t, y, x + 4).bg, Some(Color::Cyan));
    assert_eq!(style_at(&t, y, x + 5).bg, Some(Color::Yellow), "cursor");
    assert!(format!("{}", t.backend()).contains("type to replace"));
    // ← deselects: the cursor is on the first character, the rest plain.
    press(&mut a, key(KeyCode::Left));
    t.draw(|f| f.render_widget(&a, f.area())).unwrap();
    let (x, y) = find(&t, "196.2 ").unwrap();
    assert_eq!(style_at(&t, y, x).bg, Some(Color::Yellow), "cursor on `1`");
    assert_ne!(style_at(&t, y, x + 1).bg, Some(Color::Cyan));
    // A line longer than the box scrolls to keep the cursor in view.
    press(&mut a, key(KeyCode::End));
    type_keys(&mut a, &"7".repeat(120));
    type_keys(&mut a, "END");
    t.draw(|f| f.render_widget(&a, f.area())).unwrap();
    let (x, y) = find(&t, "END").unwrap();
    assert_eq!(style_at(&t, y, x + 3).bg, Some(Color::Yellow));
    for (w, h) in [(40, 12), (60, 16)] {
        let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
        t.draw(|f| f.render_widget(&a, f.area())).unwrap();
        assert!(format!("{}", t.backend()).contains("END"), "{w}×{h}");
    }
}

#[test]
fn the_open_prompt_picks_a_listed_session_with_arrows_and_tab() {
    use softpid::app::FieldId;
    use softpid::session::Session;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("sessions");
    for name in ["alpha", "beta", "gamma"] {
        let mut s = Session::default_scenario();
        s.name = name.into();
        s.save(dir.join(format!("{name}.json"))).unwrap();
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut a = App::with_assets(root.join("assets/fingers"), dir.clone());
    a.autosave_enabled = false;
    a.apply(Action::GoTo(Step::Report));
    select_field(&mut a, FieldId::OPEN);
    press(&mut a, key(KeyCode::Enter));
    assert_eq!(a.session_files.len(), 3);
    let file = |n: &str| dir.join(format!("{n}.json")).display().to_string();
    // ↓ picks the first, then the next; ↑ the previous; Tab / Shift-Tab too, wrapping.
    assert_eq!(map_key(&a, key(KeyCode::Tab)), Some(Action::Down));
    press(&mut a, key(KeyCode::Down));
    assert_eq!(buffer(&a), file("alpha"));
    press(&mut a, key(KeyCode::Down));
    assert_eq!(buffer(&a), file("beta"));
    press(&mut a, key(KeyCode::Up));
    assert_eq!(buffer(&a), file("alpha"));
    press(&mut a, key(KeyCode::BackTab));
    assert_eq!(buffer(&a), file("gamma"), "wraps to the last");
    press(&mut a, key(KeyCode::Tab));
    assert_eq!(buffer(&a), file("alpha"), "wraps to the first");
    press(&mut a, key(KeyCode::Tab));
    assert_eq!(buffer(&a), file("beta"));
    // The picked one is marked in the listing.
    let mut t = Terminal::new(TestBackend::new(100, 30)).unwrap();
    t.draw(|f| f.render_widget(&a, f.area())).unwrap();
    let screen = format!("{}", t.backend());
    assert!(screen.contains("▸ "), "{screen}");
    let marked = screen.lines().find(|l| l.contains("▸ ")).unwrap();
    assert!(marked.contains("beta.json"), "{marked}");
    assert!(screen.contains("↑↓ Tab pick"), "{screen}");
    // Enter opens the picked one.
    press(&mut a, key(KeyCode::Enter));
    assert!(a.prompt.is_none());
    assert_eq!(a.session.name, "beta", "{:?}", a.status);
    assert_eq!(
        a.session_path.as_deref(),
        Some(dir.join("beta.json").as_path())
    );

    // Typing a name still works: after the offered folder, or over a picked file.
    select_field(&mut a, FieldId::OPEN);
    press(&mut a, key(KeyCode::Enter));
    assert_eq!(buffer(&a), format!("{}/", dir.display()));
    type_keys(&mut a, "gamma.json");
    press(&mut a, key(KeyCode::Enter));
    assert_eq!(a.session.name, "gamma", "{:?}", a.status);
    select_field(&mut a, FieldId::OPEN);
    press(&mut a, key(KeyCode::Enter));
    press(&mut a, key(KeyCode::Down));
    press(&mut a, ctrl('w'));
    type_keys(&mut a, "beta.json");
    press(&mut a, key(KeyCode::Enter));
    assert_eq!(a.session.name, "beta", "{:?}", a.status);
}

#[test]
fn the_quit_question_offers_save_and_quit() {
    let mut a = app();
    a.dirty = true;
    a.apply(Action::Quit);
    assert_eq!(
        map_key(&a, key(KeyCode::Char('s'))),
        Some(Action::SaveAndQuit)
    );
    let mut t = Terminal::new(TestBackend::new(40, 12)).unwrap();
    t.draw(|f| f.render_widget(&a, f.area())).unwrap();
    let screen = format!("{}", t.backend());
    assert!(screen.contains("s save and quit"), "{screen}");
    // Not in the recovery question.
    let mut b = app();
    b.dialog = Some(softpid::app::Dialog::Recover(PathBuf::from("x.json")));
    assert_eq!(map_key(&b, key(KeyCode::Char('s'))), None);
}
