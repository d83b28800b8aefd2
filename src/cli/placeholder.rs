//! Subcommands whose work has not landed yet: they accept any arguments and exit 2 with a
//! sentence saying so, rather than printing output that would look real.

use super::CliError;

/// Accepts and ignores every argument of a subcommand that is not available yet.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Ignored until the subcommand is available.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    pub rest: Vec<String>,
}

/// The error every unavailable subcommand returns (exit code 2).
pub fn not_available(what: &str) -> Result<(), CliError> {
    Err(CliError::bad(format!(
        "{what} is not available yet in this version of softpid; see README.md for the subcommands that are"
    )))
}
