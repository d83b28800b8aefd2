//! The app's one error type: why an action of the guided walk was refused or a job failed.
//!
//! Every fallible step of [`crate::app`] returns `Result<_, AppError>`; the front ends show
//! its `Display` (one sentence) on the status line. Core errors convert with one `From` each
//! and keep their own wording; a typed value a field does not take becomes
//! [`AppError::Field`], which names the field as the screen labels it ("kp: `x` is not a
//! number"). No error here carries units of its own: the sentences quote the core's.

use thiserror::Error;

/// Why an action was refused, or a job failed.
#[derive(Debug, Error)]
pub enum AppError {
    /// A value the field does not take (the field's label, then why).
    #[error("{field}: {reason}")]
    Field {
        /// The field's label as the screen shows it.
        field: &'static str,
        /// Why the value was refused.
        reason: String,
    },
    /// A value refused before the field's label is known (the field machinery adds it).
    #[error("{0}")]
    Rejected(String),
    /// The walk is not there yet: the sentence says which step comes first.
    #[error("{0}")]
    NotReady(&'static str),
    /// Something failed while doing `what` ("cannot save sessions/a.json").
    #[error("{what}: {source}")]
    Failed {
        /// What was being done.
        what: String,
        /// Why it failed.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A job was cancelled (or the app that started it is gone).
    #[error("cancelled")]
    Cancelled,
    /// The finger definition.
    #[error(transparent)]
    Finger(#[from] crate::plant::FingerError),
    /// The finger simulation.
    #[error(transparent)]
    Plant(#[from] crate::plant::PlantError),
    /// An external plant process (docs/architecture.md §3.11).
    #[error(transparent)]
    External(#[from] crate::external::ExternalError),
    /// The PRBS design.
    #[error(transparent)]
    Prbs(#[from] crate::experiment::DesignError),
    /// Running the experiment.
    #[error(transparent)]
    Experiment(#[from] crate::experiment::RunError),
    /// A dataset.
    #[error(transparent)]
    Dataset(#[from] crate::experiment::DatasetError),
    /// Identification.
    #[error(transparent)]
    Ident(#[from] crate::ident::IdentError),
    /// A model.
    #[error(transparent)]
    Model(#[from] crate::ident::ModelError),
    /// Control analysis or a controller.
    #[error(transparent)]
    Control(#[from] crate::control::ControlError),
    /// The design workflow (ultimate point, tuning rule, optimiser).
    #[error(transparent)]
    Design(#[from] crate::control::design::DesignError),
    /// Closed-loop simulation.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
    /// A step of the session pipeline.
    #[error(transparent)]
    Step(#[from] crate::session::pipeline::StepError),
    /// Reading or writing a session.
    #[error(transparent)]
    Session(#[from] crate::session::SessionError),
    /// Writing the report or the C controller.
    #[error(transparent)]
    Report(#[from] crate::report::ReportError),
}

impl AppError {
    /// A refusal with its reason (the caller's field adds its label).
    pub fn rejected(reason: impl Into<String>) -> Self {
        Self::Rejected(reason.into())
    }

    /// `source` as the failure of `what`.
    pub fn failed(
        what: impl Into<String>,
        source: impl Into<Box<dyn std::error::Error + Send + Sync>>,
    ) -> Self {
        Self::Failed {
            what: what.into(),
            source: source.into(),
        }
    }

    /// This error as the refusal of the field labelled `field`.
    pub fn for_field(self, field: &'static str) -> Self {
        match self {
            Self::Field { .. } => self,
            Self::Rejected(reason) => Self::Field { field, reason },
            e => Self::Field {
                field,
                reason: e.to_string(),
            },
        }
    }
}
