//! Command-line interface (docs/architecture.md §5): `softpid [SUBCOMMAND]`.
//!
//! Each subcommand lives in its own file (parse flags, call the core, print) and returns
//! `Result<(), CliError>`; core errors convert with one `From` each, and one rule
//! ([`CliError::exit_code`]) maps the result to the process exit code: 0 success, 2 bad input
//! (one sentence naming the file, line or field), 1 internal failure.

use std::ffi::OsString;
use std::fmt;

use clap::{Parser, Subcommand};

use crate::app::AppError;

pub mod calibrate;
pub mod experiment;
pub mod gui;
pub mod identify;
pub mod plant;
pub mod plausibility;
pub mod report;
pub mod run;
pub mod simulate;
pub mod tui;
pub mod tune;

/// What went wrong in a subcommand: a sentence of the CLI's own about a flag, or a typed
/// error of the core (through [`AppError`], the one list of them: one `From` per error kind).
/// [`CliError::exit_code`] is the one exit-code rule.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A flag or its value is wrong (the sentence names the flag).
    #[error("{0}")]
    Usage(String),
    /// Something failed inside softpid that no input can fix.
    #[error("{0}")]
    Internal(String),
    /// A typed error of the core or of the guided walk.
    #[error(transparent)]
    Core(#[from] AppError),
}

/// `From` for each core error, through [`AppError`].
macro_rules! from_core {
    ($($t:ty),* $(,)?) => {
        $(impl From<$t> for CliError {
            fn from(e: $t) -> Self {
                Self::Core(AppError::from(e))
            }
        })*
    };
}

from_core!(
    crate::session::SessionError,
    crate::plant::FingerError,
    crate::plant::PlantError,
    crate::external::ExternalError,
    crate::experiment::DesignError,
    crate::experiment::RunError,
    crate::experiment::DatasetError,
    crate::ident::IdentError,
    crate::ident::ModelError,
    crate::control::ControlError,
    crate::control::design::DesignError,
    crate::sim::SimError,
    crate::session::pipeline::StepError,
    crate::report::ReportError,
);

impl CliError {
    /// A usage error from anything printable (one sentence naming the flag).
    pub fn bad(msg: impl fmt::Display) -> Self {
        Self::Usage(msg.to_string())
    }

    /// An internal error from anything printable.
    pub fn internal(msg: impl fmt::Display) -> Self {
        Self::Internal(msg.to_string())
    }

    /// The error is softpid's own, not the input's: serialising our own data failed, a
    /// numerical routine broke down, a figure could not be rendered.
    pub fn is_internal(&self) -> bool {
        use crate::ident::IdentError;
        use crate::report::ReportError;
        match self {
            Self::Internal(_) => true,
            Self::Usage(_) => false,
            Self::Core(e) => match e {
                AppError::Session(e) | AppError::Report(ReportError::Session(e)) => {
                    !e.is_bad_input()
                }
                AppError::Report(ReportError::Render(_)) => true,
                AppError::Ident(IdentError::Numerical(_)) => true,
                _ => false,
            },
        }
    }

    /// The process exit code, the one rule of every subcommand: 1 for an internal failure,
    /// 2 for everything the input can fix (a file, flag, field or number).
    pub fn exit_code(&self) -> i32 {
        if self.is_internal() { 1 } else { 2 }
    }
}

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
    /// Fit the finger's physical parameters to data measured on the plant (the twin).
    Calibrate(calibrate::Args),
    /// Serve the built-in finger or an identified model over the plant protocol (stdin/stdout),
    /// for `--plant exec:` runs and tests of softpid's error handling.
    Plant(plant::Args),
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
            let kind = if e.is_internal() {
                "internal error"
            } else {
                "error"
            };
            eprintln!("{kind}: {e}");
            e.exit_code()
        }
    }
}

/// A subcommand's flags behind a box, so the [`Command`] enum stays small.
#[derive(Debug, clap::Args)]
pub struct Boxed<F: clap::Args> {
    /// The flags.
    #[command(flatten)]
    pub flags: Box<F>,
}

/// Load the session at `path` for a subcommand: the one loader of `simulate --session`,
/// `report`, `tui` and `gui`, so a bad file gets the same sentence and exit code from each
/// ([`CliError::exit_code`]); load warnings (fields this version ignores) go to stderr.
pub fn load_session(path: &std::path::Path) -> Result<crate::session::Session, CliError> {
    let (s, warnings) = crate::session::Session::load(path)?;
    for w in &warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(s)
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
        Some(Command::Calibrate(args)) => calibrate::run(args),
        Some(Command::Plant(args)) => plant::run(args),
        Some(Command::Report(args)) => report::run(args),
    }
}
