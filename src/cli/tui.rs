//! `softpid` (no subcommand) and `softpid tui [SESSION]`: the terminal UI (docs/architecture.md §5).
//!
//! Without a session the UI opens on the built-in default finger and the thesis scenario;
//! with one, on that session file.

use std::path::{Path, PathBuf};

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
    let app = load_app(args.session.as_deref())?;
    let res = crate::tui::run(app);
    res.map_err(|e| CliError::internal(format!("terminal error: {e}")))
}

/// The app on the session at `path` (a bad file is exit 2, reported before any UI starts),
/// or on the default scenario with the crash-recovery offer; shared with `softpid gui`.
pub fn load_app(path: Option<&Path>) -> Result<App, CliError> {
    let fingers = PathBuf::from("assets/fingers");
    let sessions = PathBuf::from(crate::session::DEFAULT_DIR);
    let mut app = match path {
        Some(p) => {
            let s = super::load_session(p)?;
            App::with_session(s, Some(p.to_path_buf()), fingers, sessions)
        }
        None => {
            let mut app = App::with_assets(fingers, sessions);
            app.check_recovery();
            app
        }
    };
    app.refresh_session_list();
    Ok(app)
}
