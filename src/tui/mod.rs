//! The terminal front end: renders `&App` with ratatui ([`view`], one file per step) and turns
//! key presses and mouse clicks into [`Action`]s. No math here; all state lives in
//! [`crate::app`] except what only drawing needs ([`view::ViewState`]).
//!
//! The event loop draws, waits up to [`FRAME`] for an event, applies the mapped action, then
//! applies [`Action::Tick`] so background jobs report progress even without input. Only key
//! *presses* are handled (Windows terminals also report releases). The terminal is restored
//! on every exit path: `ratatui::init` installs a panic hook that restores it, and a panic in
//! the loop also writes the session to a recovery file before it is re-raised. Debug builds
//! can panic on purpose to prove it ([`inject`]: `SOFTPID_TEST_PANIC`, then F12).

#[cfg(debug_assertions)]
pub mod inject;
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
///
/// On a panic the hook restores the terminal before the message prints: mouse reporting
/// off, then `ratatui::init`'s own hook (raw mode off, alternate screen left). The terminal
/// is not restored a second time after the unwind: leaving the alternate screen again would
/// move the cursor back to where the UI started, over the panic message.
pub fn run(mut app: App) -> io::Result<()> {
    let mut terminal = ratatui::init();
    let restore_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let _ = execute!(io::stdout(), DisableMouseCapture);
        restore_hook(info);
    }));
    let _ = execute!(io::stdout(), EnableMouseCapture);
    let res = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        event_loop(&mut terminal, &mut app)
    }));
    match res {
        Ok(r) => {
            let _ = execute!(io::stdout(), DisableMouseCapture);
            ratatui::restore();
            app.remove_autosave();
            r
        }
        Err(panic) => {
            // Restored by the hook; raw mode off again in case another hook replaced it.
            let _ = ratatui::crossterm::terminal::disable_raw_mode();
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
    #[cfg(debug_assertions)]
    let mut injector = inject::Injector::from_env();
    loop {
        terminal.draw(|f| {
            view::render(app, &view_state, f.area(), f.buffer_mut());
            #[cfg(debug_assertions)]
            injector.in_draw();
        })?;
        if app.should_quit {
            return Ok(());
        }
        if event::poll(FRAME)? {
            match event::read()? {
                Event::Key(k) if k.kind == KeyEventKind::Press => {
                    #[cfg(debug_assertions)]
                    injector.on_key(&k);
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
