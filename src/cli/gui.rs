//! `softpid gui [SESSION]`: the egui desktop window (docs/architecture.md §5), built with
//! `cargo build --release --features gui`.
//!
//! The session is loaded exactly as `softpid tui` loads it ([`super::tui::load_app`]), so a
//! bad file is the same exit-2 sentence. Without the `gui` feature the subcommand says how
//! to build it and exits 2. The hidden flags drive the README screenshots
//! (`scripts/gui_screenshot.sh`): open on a step, optionally start the live simulation, save
//! a PNG of the window after a delay and quit.

use std::path::PathBuf;

use super::CliError;

/// Arguments of `softpid gui`.
#[derive(Debug, Default, clap::Args)]
pub struct Args {
    /// Session file to open.
    #[arg(value_name = "SESSION")]
    pub session: Option<PathBuf>,
    /// Open on this step (finger, experiment, identify, validate, tune, verify, simulate, report).
    #[arg(long, value_name = "STEP", hide = true)]
    pub step: Option<String>,
    /// Start the live simulation at once (with `--step simulate`).
    #[arg(long, hide = true)]
    pub live: bool,
    /// Save a PNG of the window to this file after `--screenshot-delay` seconds, then quit.
    #[arg(long, value_name = "PNG", hide = true)]
    pub screenshot: Option<PathBuf>,
    /// Seconds to wait before the screenshot.
    #[arg(long, value_name = "S", default_value_t = 2.0, hide = true)]
    pub screenshot_delay: f64,
}

/// Open the window until the user closes it.
#[cfg(feature = "gui")]
pub fn run(args: Args) -> Result<(), CliError> {
    use crate::app::{Action, Step};
    let step = match args.step.as_deref() {
        None => None,
        Some(name) => Some(
            Step::ALL
                .into_iter()
                .find(|s| s.title().eq_ignore_ascii_case(name))
                .ok_or_else(|| {
                    CliError::bad(format!(
                        "--step: expected one of finger, experiment, identify, validate, tune, verify, simulate, report; found `{name}`"
                    ))
                })?,
        ),
    };
    if !args.screenshot_delay.is_finite() || args.screenshot_delay < 0.0 {
        return Err(CliError::bad(format!(
            "--screenshot-delay: expected seconds ≥ 0, found {}",
            args.screenshot_delay
        )));
    }
    let mut app = super::tui::load_app(args.session.as_deref())?;
    if let Some(s) = step {
        app.apply(Action::GoTo(s));
        if args.live && s == Step::Simulate {
            app.apply(Action::CycleSpeed);
            app.apply(Action::Pause);
        }
    }
    let opts = crate::gui::RunOptions {
        screenshot: args.screenshot.map(|path| crate::gui::Screenshot {
            path,
            delay_s: args.screenshot_delay,
        }),
    };
    crate::gui::run(app, opts).map_err(|e| CliError::internal(format!("window error: {e}")))
}

/// Without the `gui` feature: say how to build the window (exit 2).
#[cfg(not(feature = "gui"))]
pub fn run(_args: Args) -> Result<(), CliError> {
    Err(CliError::bad(
        "this softpid was built without the desktop window; build it with `cargo build --release --features gui`",
    ))
}
