//! The terminal front end: renders `&App` with ratatui ([`view`], one file per step) and turns
//! key presses and mouse clicks into [`Action`]s. No math here; all state lives in
//! [`crate::app`] except what only drawing needs ([`view::ViewState`]).
//!
//! The event loop draws, waits up to [`FRAME`] for an event, applies the mapped action, then
//! applies [`Action::Tick`] so background jobs report progress even without input. Only key
//! *presses* are handled (Windows terminals also report releases). The terminal is restored
//! on every exit path: `ratatui::init` installs a panic hook that restores it, and a panic in
//! the loop also writes the session to a recovery file before it is re-raised.

pub mod keys;
pub mod view;

use std::io;
use std::time::Duration;

use ratatui::DefaultTerminal;
use ratatui::crossterm::event::{
    self, DisableMouseCapture, EnableMouseCapture, Event, KeyEventKind,
};
use ratatui::crossterm::execute;

use crate::app::{Action, App};
use view::ViewState;

pub use keys::{help_key, map_key, map_mouse};

/// Longest wait for input between two frames (the live simulation redraws at this rate).
pub const FRAME: Duration = Duration::from_millis(40);

/// Run the terminal UI on `app` until the user quits.
pub fn run(mut app: App) -> io::Result<()> {
    let mut terminal = ratatui::init();
    let _ = execute!(io::stdout(), EnableMouseCapture);
    let res = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        event_loop(&mut terminal, &mut app)
    }));
    let _ = execute!(io::stdout(), DisableMouseCapture);
    ratatui::restore();
    match res {
        Ok(r) => {
            app.remove_autosave();
            r
        }
        Err(panic) => {
            if let Some(p) = app.write_recovery() {
                eprintln!(
                    "softpid crashed; your session was written to {}",
                    p.display()
                );
            }
            std::panic::resume_unwind(panic)
        }
    }
}

fn event_loop(terminal: &mut DefaultTerminal, app: &mut App) -> io::Result<()> {
    let mut view_state = ViewState::new();
    loop {
        terminal.draw(|f| view::render(app, &view_state, f.area(), f.buffer_mut()))?;
        if app.should_quit {
            return Ok(());
        }
        if event::poll(FRAME)? {
            match event::read()? {
                Event::Key(k) if k.kind == KeyEventKind::Press => {
                    if let Some(open) = help_key(app, view_state.help, k) {
                        view_state.help = open;
                    } else if let Some(a) = map_key(app, k) {
                        // The help overlay takes the keys: only quitting passes.
                        if a == Action::Quit {
                            view_state.help = false;
                        }
                        if !view_state.help {
                            app.apply(a);
                        }
                    }
                }
                Event::Mouse(_) if view_state.help => {}
                Event::Mouse(m) => {
                    let size = terminal.size()?;
                    if let Some(a) = map_mouse(app, m, size.width, size.height) {
                        app.apply(a);
                    }
                }
                // A resize just redraws on the next pass.
                _ => {}
            }
        }
        app.apply(Action::Tick);
    }
}
