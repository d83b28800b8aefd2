//! A panic on purpose, for the panic-injection test (`tests/tui_tmux.rs`): proves the crash
//! path of [`super::run`] — terminal restored, session written to the recovery file, offered
//! at the next start — with a real panic.
//!
//! Compiled only in debug builds (`cfg(debug_assertions)`, as `cargo test` builds the binary
//! the integration tests run): a release build contains no code of it and never reads the
//! variable. With `SOFTPID_TEST_PANIC=event` the key F12 panics in the event loop (while a
//! key is handled); with `SOFTPID_TEST_PANIC=draw` it panics on the next frame, inside
//! `terminal.draw` with the frame half drawn. Any other value, or none, arms nothing.

use ratatui::crossterm::event::{KeyCode, KeyEvent};

/// The environment variable that arms the injection.
pub const ENV: &str = "SOFTPID_TEST_PANIC";

/// The key that fires it.
pub const KEY: KeyCode = KeyCode::F(12);

/// Where the armed panic happens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Where {
    /// In the event loop, handling the key.
    Event,
    /// Inside the next frame's drawing.
    Draw,
}

/// The injection's state for one run of the event loop.
#[derive(Debug, Default)]
pub struct Injector {
    armed: Option<Where>,
    fire_in_draw: bool,
}

impl Injector {
    /// Armed from [`ENV`] (`event` or `draw`), else inert.
    pub fn from_env() -> Self {
        let armed = match std::env::var(ENV).as_deref() {
            Ok("event") => Some(Where::Event),
            Ok("draw") => Some(Where::Draw),
            _ => None,
        };
        Self {
            armed,
            fire_in_draw: false,
        }
    }

    /// A key was pressed: [`KEY`] panics now (`event`) or on the next frame (`draw`).
    pub fn on_key(&mut self, k: &KeyEvent) {
        if k.code != KEY {
            return;
        }
        match self.armed {
            Some(Where::Event) => panic!("{ENV}=event: the injected panic (F12 pressed)"),
            Some(Where::Draw) => self.fire_in_draw = true,
            None => {}
        }
    }

    /// Called inside `terminal.draw`, after part of the frame is drawn.
    pub fn in_draw(&self) {
        if self.fire_in_draw {
            panic!("{ENV}=draw: the injected panic while drawing");
        }
    }
}
