//! `softpid run`: the whole default pipeline, headless (DESIGN.md §5).

use std::path::PathBuf;

use super::CliError;

/// Flags of `softpid run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Finger definition (TOML); default: the built-in somo-finger.toml.
    #[arg(long, value_name = "F.toml")]
    pub finger: Option<PathBuf>,
    /// Save the session (not available yet).
    #[arg(long, value_name = "S.json")]
    pub session_out: Option<PathBuf>,
    /// Write a report (not available yet).
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<(), CliError> {
    if args.session_out.is_some() {
        return Err(CliError::bad(
            "--session-out is not available yet in this version of softpid (sessions have not landed)",
        ));
    }
    if args.report.is_some() {
        return Err(CliError::bad(
            "--report is not available yet in this version of softpid (reports have not landed)",
        ));
    }
    Err(CliError::bad(
        "softpid run is not available yet in this build: it needs the identification module",
    ))
}
