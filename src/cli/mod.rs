//! Command-line interface (docs/architecture.md §5): `softpid [SUBCOMMAND]`.
//!
//! Each subcommand lives in its own file and returns `Result<(), CliError>`; this module maps
//! the result to the process exit code: 0 success, 2 bad input (one sentence naming the file,
//! line or field), 1 internal failure.

use std::ffi::OsString;
use std::fmt;

use clap::{Parser, Subcommand};

pub mod experiment;
pub mod gui;
pub mod identify;
pub mod report;
pub mod run;
pub mod simulate;
pub mod tui;
pub mod tune;

/// What went wrong in a subcommand, split by who can fix it.
#[derive(Debug)]
pub enum CliError {
    /// The user's input (a file, flag, field or number) is wrong: exit code 2.
    BadInput(String),
    /// Something failed inside softpid: exit code 1.
    Internal(String),
}

impl CliError {
    /// A bad-input error from anything printable.
    pub fn bad(msg: impl fmt::Display) -> Self {
        Self::BadInput(msg.to_string())
    }

    /// An internal error from anything printable.
    pub fn internal(msg: impl fmt::Display) -> Self {
        Self::Internal(msg.to_string())
    }

    /// The process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            Self::BadInput(_) => 2,
            Self::Internal(_) => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadInput(m) => write!(f, "error: {m}"),
            Self::Internal(m) => write!(f, "internal error: {m}"),
        }
    }
}

impl std::error::Error for CliError {}

/// softpid: soft finger → PRBS experiment → ARX/ARMAX model → tuned discrete PID → verified
/// ramp tracking on the nonlinear finger.
#[derive(Debug, Parser)]
#[command(
    name = "softpid",
    version,
    about = "softpid: a soft robotic finger from simulation or measured data to a tuned, plant-verified discrete PID.\n\
             Walks the steps: PRBS experiment, ARX/ARMAX identification, root locus and tuning, ramp tracking on the finger.\n\
             `softpid` alone opens the terminal UI on the default finger; `cargo test` in a checkout runs every test.",
    long_about = None
)]
pub struct Cli {
    /// The step to run; without one, the terminal UI opens on the default finger and the
    /// thesis scenario.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands of docs/architecture.md §5.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Terminal UI on a session file.
    Tui(tui::Args),
    /// Desktop window (built with `--features gui`).
    Gui(gui::Args),
    /// Run a PRBS experiment on a finger and write the dataset.
    Experiment(experiment::Args),
    /// Estimate ARX/ARMAX models over a range of orders and recommend one.
    Identify(identify::Args),
    /// Tune a discrete PID on a model (ultimate point, Ziegler–Nichols and variants).
    Tune(tune::Args),
    /// Closed-loop simulation of a controller on the finger or on a model.
    Simulate(simulate::Args),
    /// The whole pipeline, headless.
    Run(run::Args),
    /// Render a session to an HTML/Markdown report with figures.
    Report(report::Args),
}

/// Parse `args` (including the program name), run, print errors, and return the exit code.
pub fn main_with_args<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help/version to stdout (exit 0) and usage errors to stderr (exit 2).
            let code = e.exit_code();
            let _ = e.print();
            return code;
        }
    };
    match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("{e}");
            e.exit_code()
        }
    }
}

/// Dispatch a parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        None => tui::run(tui::Args::default()),
        Some(Command::Tui(args)) => tui::run(args),
        Some(Command::Gui(args)) => gui::run(args),
        Some(Command::Experiment(args)) => experiment::run(args),
        Some(Command::Identify(args)) => identify::run(args),
        Some(Command::Tune(args)) => tune::run(args),
        Some(Command::Simulate(args)) => simulate::run(args),
        Some(Command::Run(args)) => run::run(args),
        Some(Command::Report(args)) => report::run(args),
    }
}
