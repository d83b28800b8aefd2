//! What a front end can ask of the app ([`Action`]), and what the app shows besides the
//! steps: the status line ([`Status`]), a one-line text prompt ([`Prompt`], edited as a
//! shell line: [`LineEdit`], see [`super::line`]) and a yes/no [`Dialog`] (the quit
//! question also offers "save and quit"; a long or implausible job asks before it starts).
//!
//! Actions carry no units of their own: a typed value is text in the field's units (see
//! [`super::fields`]), a root-locus gain K is dimensionless or the varied gain's unit.

use std::path::PathBuf;

use super::{FieldId, JobKind, Step};
use crate::ident::Model;

/// Everything a front end can ask the app to do.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Go to a step.
    GoTo(Step),
    /// Next step (wraps).
    NextStep,
    /// Previous step (wraps).
    PrevStep,
    /// Move the selection up (previous field or table row; in the Open and Save-as
    /// prompts, the previous listed session file).
    Up,
    /// Move the selection down (in the Open and Save-as prompts, the next listed file).
    Down,
    /// Select the field or table row at this position of the current screen's list (in the
    /// Open and Save-as prompts, the listed session file at this position).
    Select(usize),
    /// Change the selected field by one step: `dir` = ±1, `coarse` for a 10× step.
    Adjust {
        /// Direction, +1 or −1.
        dir: i32,
        /// Coarse (10×) instead of fine step.
        coarse: bool,
    },
    /// Enter: run a button, cycle a choice, flip a toggle, start typing a number, choose a
    /// table row, or confirm the open prompt.
    Activate,
    /// Start typing a value for the selected field.
    Edit,
    /// A typed character for the open prompt: inserted at the cursor, or replacing the
    /// selected old value.
    Input(char),
    /// Delete the character before the cursor (or the selected old value).
    Backspace,
    /// Move the cursor of the open prompt or delete part of its text, as in a shell line.
    EditLine(LineEdit),
    /// Esc: close the prompt, help or dialog, or cancel the running job.
    Cancel,
    /// Set a field from text, as if typed (rejected with a message when invalid).
    SetField(FieldId, String),
    /// Save the session (to its file, or ask for a path).
    Save,
    /// Quit (asks first when there are unsaved changes).
    Quit,
    /// Save the session, then quit once it is written (the quit question's third answer);
    /// a failed save does not quit and says why.
    SaveAndQuit,
    /// Answer the open yes/no dialog.
    Confirm(bool),
    /// Use this model for the Tune step (e.g. loaded from a model file).
    UseModel(Box<Model>),
    /// Pause or resume the live simulation.
    Pause,
    /// Restart the live simulation.
    Restart,
    /// Show or hide the baseline in the Simulate step.
    ToggleBaseline,
    /// Cycle the live simulation speed 1× → 10× → max.
    CycleSpeed,
    /// Drain job messages and advance the live simulation display.
    Tick,
    /// Put the closed-loop poles where the root locus has the varied gain K (the GUI's
    /// pole drag): kp, ki or kd becomes K, or, for the overall gain, all three are scaled
    /// by K. Rejected with a message when K is negative or the controller invalid.
    SetLocusGain(f64),
    /// Replace the open prompt's text (a front end with its own text box or file dialog).
    PromptText(String),
}

/// Severity of the status line message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Plain information.
    Info,
    /// Something worth a look.
    Warn,
    /// A rejected value or a failed job.
    Error,
}

/// The status line.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    /// Message text.
    pub text: String,
    /// Severity.
    pub level: Level,
}

/// What an open prompt will do with its text.
#[derive(Debug, Clone, PartialEq)]
pub enum PromptTarget {
    /// Set this field.
    Field(FieldId),
    /// Import a dataset CSV from this path.
    ImportCsv,
    /// Save the session to this path.
    SaveAs,
    /// Open the session at this path.
    Open,
    /// Export the report into this directory.
    ExportReport,
    /// Export the C controller into this file.
    ExportC,
    /// The external plant's command (the Finger step's `plant` field).
    PlantCommand,
}

/// A one-line text prompt.
#[derive(Debug, Clone, PartialEq)]
pub struct Prompt {
    /// What the text is for.
    pub target: PromptTarget,
    /// The question shown.
    pub title: String,
    /// Typed text.
    pub buffer: String,
    /// The cursor, in characters from the start of [`Prompt::buffer`] (clamped to its
    /// length wherever it is used, so a front end may replace the text freely).
    pub cursor: usize,
    /// The whole text is selected (a field's old value when the prompt opens): the first
    /// typed character replaces it, a deleting key removes it, a cursor key deselects it.
    pub selected: bool,
}

/// One editing key of a prompt, as in a shell line (readline's emacs keys).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineEdit {
    /// ← : one character left.
    Left,
    /// → : one character right.
    Right,
    /// Home, Ctrl-A: to the start.
    Home,
    /// End, Ctrl-E: to the end.
    End,
    /// Delete: the character under the cursor.
    Delete,
    /// Ctrl-U: everything before the cursor.
    KillToStart,
    /// Ctrl-K: everything from the cursor on.
    KillToEnd,
    /// Ctrl-W: the word before the cursor (back to a space or `/`).
    KillWord,
}

/// A yes/no dialog.
#[derive(Debug, Clone, PartialEq)]
pub enum Dialog {
    /// Quit with unsaved changes? (Also offers [`Action::SaveAndQuit`].)
    ConfirmQuit,
    /// Recover the session from this autosave or recovery file?
    Recover(PathBuf),
    /// This job's finger work is implausible or long (`crate::sim::plausibility`, the
    /// warning in words): run it anyway? (See [`super::plausibility`].)
    LongJob {
        /// The job asked about.
        kind: JobKind,
        /// The warnings, one sentence.
        warning: String,
    },
}
