//! `softpid experiment`: run a PRBS design on a finger and write the dataset.

use super::CliError;

/// Flags of `softpid experiment` (DESIGN.md §5).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Ignored until the subcommand is available.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    pub rest: Vec<String>,
}

/// Run the subcommand.
pub fn run(_args: Args) -> Result<(), CliError> {
    super::placeholder::not_available("softpid experiment")
}
