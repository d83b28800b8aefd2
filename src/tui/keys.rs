//! Key and mouse bindings: terminal events → [`Action`]s, depending only on which modal
//! state (prompt, dialog) the app is in; [`help_key`] opens and closes the help overlay, view
//! state of the terminal UI. [`help_lines`] lists every key of a screen, [`PROMPT_KEYS`] the
//! keys of a prompt (a shell line: ← → Home End, Ctrl-A/E/U/K/W, Backspace, Delete; ↑ ↓ Tab
//! pick a listed session file).

use ratatui::crossterm::event::{
    KeyCode, KeyEvent, KeyModifiers, MouseButton, MouseEvent, MouseEventKind,
};

use super::view;
use crate::app::{Action, App, Dialog, LineEdit, Step};

/// Whether the help overlay is open after key `k`, when the key opens or closes it (`?`
/// opens it outside prompts and dialogs; `?`, Esc or Enter close it). While it is open the
/// other keys do nothing but `q`, which quits (the event loop closes the overlay first).
pub fn help_key(app: &App, open: bool, k: KeyEvent) -> Option<bool> {
    if app.dialog.is_some() || app.prompt.is_some() {
        return None;
    }
    match (open, k.code) {
        (false, KeyCode::Char('?')) => Some(true),
        (true, KeyCode::Char('?') | KeyCode::Esc | KeyCode::Enter) => Some(false),
        _ => None,
    }
}

/// The action of a key press in the current state, if any (the help overlay's keys are
/// [`help_key`]'s).
pub fn map_key(app: &App, k: KeyEvent) -> Option<Action> {
    let ctrl = k.modifiers.contains(KeyModifiers::CONTROL);
    if ctrl && k.code == KeyCode::Char('c') {
        return Some(Action::Quit);
    }
    if let Some(d) = &app.dialog {
        return match k.code {
            KeyCode::Char('y') | KeyCode::Char('Y') | KeyCode::Enter => Some(Action::Confirm(true)),
            KeyCode::Char('n') | KeyCode::Char('N') | KeyCode::Esc => Some(Action::Confirm(false)),
            KeyCode::Char('s') | KeyCode::Char('S') if *d == Dialog::ConfirmQuit => {
                Some(Action::SaveAndQuit)
            }
            _ => None,
        };
    }
    if app.prompt.is_some() {
        return prompt_key(k);
    }
    let shift = k.modifiers.contains(KeyModifiers::SHIFT);
    Some(match k.code {
        KeyCode::Char('q') => Action::Quit,
        KeyCode::Char('s') => Action::Save,
        KeyCode::Tab => Action::NextStep,
        KeyCode::BackTab => Action::PrevStep,
        KeyCode::Char(c @ '1'..='8') => Action::GoTo(Step::from_index(c as usize - '1' as usize)),
        KeyCode::Up | KeyCode::Char('k') => Action::Up,
        KeyCode::Down | KeyCode::Char('j') => Action::Down,
        KeyCode::Left | KeyCode::Char('h') => Action::Adjust {
            dir: -1,
            coarse: shift,
        },
        KeyCode::Right | KeyCode::Char('l') => Action::Adjust {
            dir: 1,
            coarse: shift,
        },
        KeyCode::Char('H') | KeyCode::PageDown => Action::Adjust {
            dir: -1,
            coarse: true,
        },
        KeyCode::Char('L') | KeyCode::PageUp => Action::Adjust {
            dir: 1,
            coarse: true,
        },
        KeyCode::Enter => Action::Activate,
        KeyCode::Char('e') => Action::Edit,
        KeyCode::Esc => Action::Cancel,
        KeyCode::Char(' ') => Action::Pause,
        KeyCode::Char('r') => Action::Restart,
        KeyCode::Char('b') => Action::ToggleBaseline,
        KeyCode::Char('x') => Action::CycleSpeed,
        _ => return None,
    })
}

/// A key in a prompt: a shell line's editing keys; ↑ ↓ Tab Shift-Tab pick a listed file.
fn prompt_key(k: KeyEvent) -> Option<Action> {
    let ctrl = k.modifiers.contains(KeyModifiers::CONTROL);
    let edit = |e| Some(Action::EditLine(e));
    match k.code {
        KeyCode::Enter => Some(Action::Activate),
        KeyCode::Esc => Some(Action::Cancel),
        KeyCode::Backspace => Some(Action::Backspace),
        KeyCode::Delete => edit(LineEdit::Delete),
        KeyCode::Left => edit(LineEdit::Left),
        KeyCode::Right => edit(LineEdit::Right),
        KeyCode::Home => edit(LineEdit::Home),
        KeyCode::End => edit(LineEdit::End),
        KeyCode::Up | KeyCode::BackTab => Some(Action::Up),
        KeyCode::Down | KeyCode::Tab => Some(Action::Down),
        KeyCode::Char(c) if ctrl => match c.to_ascii_lowercase() {
            'a' => edit(LineEdit::Home),
            'e' => edit(LineEdit::End),
            'b' => edit(LineEdit::Left),
            'f' => edit(LineEdit::Right),
            'd' => edit(LineEdit::Delete),
            'h' => Some(Action::Backspace),
            'u' => edit(LineEdit::KillToStart),
            'k' => edit(LineEdit::KillToEnd),
            'w' => edit(LineEdit::KillWord),
            _ => None,
        },
        KeyCode::Char(c) => Some(Action::Input(c)),
        _ => None,
    }
}

/// The keys of a prompt, for the help overlay and the README.
pub const PROMPT_KEYS: &[(&str, &str)] = &[
    (
        "typing",
        "replaces the selected old value, else inserts at the cursor",
    ),
    (
        "← →  Ctrl-B Ctrl-F",
        "move the cursor (a first ← → keeps the old value)",
    ),
    ("Home End  Ctrl-A Ctrl-E", "to the start / end of the line"),
    (
        "Backspace  Delete  Ctrl-D",
        "delete before / under the cursor",
    ),
    (
        "Ctrl-U  Ctrl-K",
        "delete to the start / to the end of the line",
    ),
    (
        "Ctrl-W",
        "delete the word before the cursor (back to a space or /)",
    ),
    (
        "↑ ↓  Tab Shift-Tab",
        "Open / Save as: pick a listed session file",
    ),
    ("Enter  Esc", "confirm / cancel"),
];

/// The action of a mouse event on a `width`×`height` terminal: a left click on a step of the
/// sidebar goes there; a click on a row of the field list, the order table or the candidate
/// table selects it.
pub fn map_mouse(app: &App, m: MouseEvent, width: u16, height: u16) -> Option<Action> {
    if m.kind != MouseEventKind::Down(MouseButton::Left)
        || app.prompt.is_some()
        || app.dialog.is_some()
    {
        return None;
    }
    let l = view::layout(ratatui::layout::Rect::new(0, 0, width, height), app)?;
    let inside = |r: ratatui::layout::Rect| {
        m.column >= r.x && m.column < r.x + r.width && m.row >= r.y && m.row < r.y + r.height
    };
    if inside(l.sidebar) {
        let i = m.row.checked_sub(l.sidebar.y + 1)? as usize;
        return (i < Step::COUNT).then(|| Action::GoTo(Step::from_index(i)));
    }
    if inside(l.fields) {
        let i = m.row.checked_sub(l.fields.y + 1)? as usize;
        return (i < app.fields(app.step).len()).then_some(Action::Select(i));
    }
    // Rows of the order table or the candidate table (scrolled as drawn); the table's rows
    // follow the step's fields in its list.
    let (rows, first) = match app.step {
        Step::Identify => view::identify_table_rows(&l, app)?,
        Step::Verify => view::verify_table_rows(&l, app)?,
        _ => return None,
    };
    if !inside(rows) {
        return None;
    }
    let k = app.field_count(app.step) + first + (m.row - rows.y) as usize;
    (k < app.list_len(app.step)).then_some(Action::Select(k))
}

/// Every key of `step` as (keys, what they do), for the help overlay and the README.
pub fn help_lines(step: Step) -> Vec<(&'static str, &'static str)> {
    let mut v = vec![
        ("Tab / Shift-Tab", "next / previous step"),
        ("1 … 8", "go to step"),
        ("↑ ↓  k j", "select a field or table row"),
        ("← →  h l", "change the value (fine step)"),
        (
            "Shift-← →  H L  PgUp PgDn",
            "change the value (coarse step, 10×)",
        ),
        (
            "Enter",
            "run button / cycle choice / type a number / confirm",
        ),
        ("e", "type a new value for the selected number"),
        ("Esc", "close prompt or help; cancel the running job"),
        ("s", "save the session"),
        ("?", "this help"),
        ("q  Ctrl-C", "quit (asks: y, s save and quit, n stay)"),
        ("in a prompt", "shell keys: ← → Home End Ctrl-U/W/K"),
        ("mouse", "click a step or a field to select it"),
    ];
    match step {
        Step::Finger => v.push(("Enter on [Use this finger]", "accept and go to Experiment")),
        Step::Experiment => {
            v.push((
                "Enter on [Run experiment]",
                "simulate the PRBS experiment on the finger",
            ));
            v.push(("Enter on [Import CSV…]", "read a measured dataset instead"));
        }
        Step::Identify => v.push(("Enter on a table row", "choose that order's model")),
        Step::Validate => v.push(("Enter on [Accept model]", "go on to Tune")),
        Step::Tune => {
            v.push((
                "Enter on rule",
                "apply the tuning rule to the ultimate point",
            ));
            v.push((
                "Enter on [Optimise]",
                "optimise the gains under the Ms bound",
            ));
            v.push(("Enter on [Accept controller]", "go on to Verify"));
        }
        Step::Verify => {
            v.push((
                "Enter on [Run verification…]",
                "run every candidate and your controller on the finger",
            ));
            v.push(("Esc", "cancel the verification (the last table stays)"));
            v.push(("↑ ↓ on the table", "select a candidate (its verdict below)"));
            v.push((
                "Enter on a table row",
                "adopt it as the session's controller",
            ));
            v.push((
                "Enter on [Adopt recommended]",
                "adopt the ★ row (none qualifies: keep Tune's, NOT VERIFIED)",
            ));
        }
        Step::Simulate => {
            v.push(("Enter on [Run]", "start the live simulation"));
            v.push(("Space", "pause / resume"));
            v.push(("r", "restart"));
            v.push(("x", "speed 1× / 10× / max"));
            v.push(("b", "baseline overlay on / off"));
        }
        Step::Report => {
            v.push((
                "Enter on [Save as…] / [Open…]",
                "type a path (sessions/ listed)",
            ));
            v.push((
                "Enter on [Export report]",
                "write report.html and report.md",
            ));
            v.push(("Enter on [Export C]", "write the controller as C code"));
        }
    }
    v
}
