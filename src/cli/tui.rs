//! `softpid` (no subcommand) and `softpid tui [SESSION]`: the terminal UI (DESIGN.md §5).
//!
//! Without a session the UI opens on the built-in default finger and the thesis scenario;
//! with one, on that session file.

use std::path::PathBuf;

use super::CliError;
use crate::app::App;

/// Arguments of `softpid tui`.
#[derive(Debug, Default, clap::Args)]
pub struct Args {
    /// Session file to open.
    #[arg(value_name = "SESSION")]
    pub session: Option<PathBuf>,
}

/// Run the terminal UI until the user quits.
pub fn run(args: Args) -> Result<(), CliError> {
    let app = App::new();
    if let Some(p) = &args.session {
        return Err(CliError::bad(format!(
            "cannot open {}: sessions are not available yet in this version",
            p.display()
        )));
    }
    crate::tui::run(app).map_err(|e| CliError::internal(format!("terminal error: {e}")))
}
