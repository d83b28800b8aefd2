//! `softpid report SESSION.json --out DIR`: render a session to `DIR/report.html`,
//! `DIR/report.md`, the SVG figures, `DIR/softpid_controller.c` and the MATLAB and
//! python-control exports `DIR/softpid_controller.m`, `DIR/softpid_controller.py`
//! (docs/architecture.md §5).
//!
//! A session that does not load exits 2 with the loader's sentence, which names the file and
//! the JSON path of the bad field; load warnings (unknown fields) go to stderr.

use std::io::Write;
use std::path::PathBuf;

use super::CliError;
use crate::report::write_report;

/// Flags of `softpid report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The session file.
    #[arg(value_name = "SESSION.json")]
    pub session: PathBuf,
    /// Directory to write the report into (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<(), CliError> {
    let session = super::load_session(&args.session)?;
    let written = write_report(&session, &args.out)?;
    // A closed pipe (`| head`) is not an error of the report.
    let mut out = std::io::stdout().lock();
    let mut files = vec![written.html, written.markdown];
    files.extend(written.figures);
    files.extend(written.c_source);
    files.extend(written.exports);
    for f in &files {
        if writeln!(out, "wrote {}", f.display()).is_err() {
            break;
        }
    }
    Ok(())
}
