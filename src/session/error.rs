//! Session errors and load warnings. Every message is one sentence naming the file and,
//! where one is at fault, the field by its JSON path (`experiment.design.hold`).

use thiserror::Error;

/// Why a session could not be loaded or saved.
#[derive(Debug, Error)]
pub enum SessionError {
    /// Reading, writing, syncing or renaming failed.
    #[error("session file {file}: cannot {action}: {source}")]
    Io {
        /// The file.
        file: String,
        /// What was being done (`read`, `write the temporary file`, …).
        action: &'static str,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The file is empty.
    #[error("session file {file} is empty")]
    Empty {
        /// The file.
        file: String,
    },
    /// The file is larger than [`super::MAX_FILE_BYTES`].
    #[error("session file {file} is {bytes} bytes, more than the {max} a session may have")]
    TooLarge {
        /// The file.
        file: String,
        /// Its size.
        bytes: u64,
        /// The cap.
        max: u64,
    },
    /// The file is not JSON, or is truncated.
    #[error("session file {file} is not valid JSON{} (line {line}, column {column}): {msg}", at.as_ref().map(|p| format!(" at {p}")).unwrap_or_default())]
    Syntax {
        /// The file.
        file: String,
        /// JSON path where the parser stopped, when known (`experiment.dataset.u[512]`).
        at: Option<String>,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        msg: String,
    },
    /// The `format` field is missing or not `softpid-session`.
    #[error(
        "session file {file} is not a softpid session: `format` is {found}, expected \"softpid-session\""
    )]
    NotASession {
        /// The file.
        file: String,
        /// What was found (JSON text, or `missing`).
        found: String,
    },
    /// The file was written by a newer softpid with a schema this one cannot read.
    #[error(
        "session file {file} has schema_version {found}; this softpid reads versions up to {supported}: update softpid to open it"
    )]
    FutureVersion {
        /// The file.
        file: String,
        /// The version found.
        found: u64,
        /// The newest this build reads.
        supported: u32,
    },
    /// A field is missing, mistyped or out of range.
    #[error("session file {file}: {path}: {msg}")]
    Field {
        /// The file (`<in memory>` when validating before a save).
        file: String,
        /// JSON path of the field, e.g. `experiment.design.hold` or `finger.definition.links.mass`.
        path: String,
        /// What is wrong, e.g. `expected a positive number, found -1`.
        msg: String,
    },
    /// A save would overwrite a file that is not a loadable session (it is kept).
    #[error(
        "refusing to overwrite {file}: it is not a loadable session ({reason}); move it away or save under another name"
    )]
    WouldOverwrite {
        /// The file.
        file: String,
        /// Why it does not load.
        reason: String,
    },
    /// Serialising failed (not expected for a validated session).
    #[error("session file {file}: cannot serialise the session: {msg}")]
    Serialise {
        /// The file.
        file: String,
        /// The serialiser's message.
        msg: String,
    },
}

impl SessionError {
    /// True for errors in the file's contents (exit code 2), false for I/O and internal
    /// failures.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, SessionError::Serialise { .. })
    }

    /// The JSON path at fault, when the error is about one field.
    pub fn path(&self) -> Option<&str> {
        match self {
            SessionError::Field { path, .. } => Some(path),
            _ => None,
        }
    }
}

/// Something a load accepted but the user should know (e.g. a field this version ignores).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    /// JSON path of the field concerned.
    pub path: String,
    /// The sentence to show.
    pub message: String,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

/// `s` with its control characters escaped (`\n`, `\u{7}`): JSON keys and strings quoted in
/// a refusal (a path such as `finger.definition.links.⏎`, serde's `unknown variant `…``) keep
/// it one line, as every refusal is (docs/architecture.md §6).
pub fn escape_controls(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}
