//! Command-line interface (docs/architecture.md §5): `softpid [SUBCOMMAND]`.
//!
//! Each subcommand lives in its own file (parse flags, call the core, print) and returns
//! `Result<(), CliError>`; core errors convert with one `From` each, and one rule
//! ([`CliError::exit_code`]) maps the result to the process exit code: 0 success, 2 bad input
//! (one sentence naming the file, line or field), 1 internal failure.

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

/// What went wrong in a subcommand: a sentence of the CLI's own about a flag, or the core's
/// typed error (one `From` each). [`CliError::exit_code`] is the one exit-code rule.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A flag or its value is wrong (the sentence names the flag).
    #[error("{0}")]
    Usage(String),
    /// Something failed inside softpid that no input can fix.
    #[error("{0}")]
    Internal(String),
    /// A session file.
    #[error(transparent)]
    Session(#[from] crate::session::SessionError),
    /// A finger definition.
    #[error(transparent)]
    Finger(#[from] crate::plant::FingerError),
    /// The finger simulation.
    #[error(transparent)]
    Plant(#[from] crate::plant::PlantError),
    /// A PRBS design.
    #[error(transparent)]
    Prbs(#[from] crate::experiment::DesignError),
    /// Running or replaying an experiment.
    #[error(transparent)]
    Experiment(#[from] crate::experiment::RunError),
    /// A dataset file.
    #[error(transparent)]
    Dataset(#[from] crate::experiment::DatasetError),
    /// Identification.
    #[error(transparent)]
    Ident(#[from] crate::ident::IdentError),
    /// A model file or model.
    #[error(transparent)]
    Model(#[from] crate::ident::ModelError),
    /// Control analysis or a controller.
    #[error(transparent)]
    Control(#[from] crate::control::ControlError),
    /// The design workflow (ultimate point, rule, optimiser).
    #[error(transparent)]
    Design(#[from] crate::control::design::DesignError),
    /// Closed-loop simulation.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
    /// A step of the session pipeline.
    #[error(transparent)]
    Step(#[from] crate::session::pipeline::StepError),
    /// Writing the report.
    #[error(transparent)]
    Report(#[from] crate::report::ReportError),
    /// The guided walk (the terminal UI or the window on a session).
    #[error(transparent)]
    App(#[from] crate::app::AppError),
}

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
            Self::Session(e) | Self::Report(ReportError::Session(e)) => !e.is_bad_input(),
            Self::Report(ReportError::Render(_)) => true,
            Self::Ident(IdentError::Numerical(_)) => true,
            _ => false,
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
        Some(Command::Report(args)) => report::run(args),
    }
}
