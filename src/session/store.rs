//! Saving and loading session files.
//!
//! **Save** ([`save`]): the session is validated and serialised first (nothing is written if
//! that fails); if `path` already exists it must load as a session, otherwise the save is
//! refused ([`SessionError::WouldOverwrite`]) — a file that failed to load is never
//! overwritten. The bytes are then written by [`crate::fsio`]: to a temporary file in the same
//! directory (`.NAME.json.tmp-PID-N`), which is fsynced; the current file is hard-linked (or copied)
//! to `NAME.json.bak`; the temporary file is renamed over `path` and the directory is
//! fsynced. A crash or a failure at any point leaves `path` either the old or the new
//! complete file (rename is atomic on POSIX file systems). [`write_atomic_with`] takes a
//! fault hook called at every [`Stage`], for fault-injection tests.
//!
//! **Load** ([`load`]): size cap ([`MAX_FILE_BYTES`]), empty file, JSON syntax (with line and
//! column), `format` tag, `schema_version` (newer → refused, older → [`super::migrate`]),
//! then typed deserialisation that reports the JSON path of a mistyped or missing field,
//! then [`super::validate`] on every value. Unknown fields are dropped with a [`Warning`].

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::fsio::{self, Backup};
pub use crate::fsio::{Stage, backup_path};

use super::error::escape_controls;
use super::{FORMAT, SCHEMA_VERSION, Session, SessionError, Warning, migrate, validate};

/// Where sessions are saved by default (relative to the working directory).
pub const DEFAULT_DIR: &str = "sessions";

/// The largest session file softpid reads (a 10-million-sample dataset is about this size).
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// Retries of the typed parse after dropping an unknown field of a strict struct.
const MAX_UNKNOWN_FIELDS: usize = 64;

fn shown(path: &Path) -> String {
    path.display().to_string()
}

fn io_err(path: &Path, action: &'static str) -> impl FnOnce(io::Error) -> SessionError {
    let file = shown(path);
    move |source| SessionError::Io {
        file,
        action,
        source,
    }
}

/// The file contents of a session: validated, pretty JSON with a trailing newline.
pub fn to_json_string(s: &Session) -> Result<String, SessionError> {
    validate::session(s, "<in memory>")?;
    let mut text = serde_json::to_string_pretty(s).map_err(|e| SessionError::Serialise {
        file: "<in memory>".into(),
        msg: e.to_string(),
    })?;
    text.push('\n');
    Ok(text)
}

/// Save `s` to `path` atomically (see the module header).
pub fn save(s: &Session, path: &Path) -> Result<(), SessionError> {
    let text = to_json_string(s)?;
    refuse_to_clobber(path)?;
    write_atomic_with(path, text.as_bytes(), &mut |_| Ok(()))
}

/// Refuse when `path` exists and does not load as a session.
fn refuse_to_clobber(path: &Path) -> Result<(), SessionError> {
    match fs::symlink_metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io_err(path, "inspect the existing file")(e)),
        Ok(_) => match load(path) {
            Ok(_) => Ok(()),
            Err(e) => Err(SessionError::WouldOverwrite {
                file: shown(path),
                reason: e.to_string(),
            }),
        },
    }
}

/// Write `bytes` to `path` atomically, keeping the previous file as `NAME.json.bak`
/// ([`crate::fsio::write_atomic_with`] with [`Backup::Keep`]), after creating the directory;
/// `fault(stage)` is called before each [`Stage`] (fault-injection tests).
pub fn write_atomic_with(
    path: &Path,
    bytes: &[u8],
    fault: &mut dyn FnMut(Stage) -> io::Result<()>,
) -> Result<(), SessionError> {
    if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(dir).map_err(io_err(dir, "create the directory"))?;
    }
    fsio::write_atomic_with(path, bytes, Backup::Keep, fault).map_err(|e| SessionError::Io {
        file: shown(&e.file),
        action: e.action,
        source: e.source,
    })
}

/// Load, migrate and validate the session file at `path`.
pub fn load(path: &Path) -> Result<(Session, Vec<Warning>), SessionError> {
    let file = shown(path);
    let meta = fs::metadata(path).map_err(io_err(path, "read"))?;
    if meta.is_dir() {
        return Err(SessionError::Io {
            file,
            action: "read",
            source: io::Error::other("it is a directory"),
        });
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(SessionError::TooLarge {
            file,
            bytes: meta.len(),
            max: MAX_FILE_BYTES,
        });
    }
    let bytes = fs::read(path).map_err(io_err(path, "read"))?;
    let text = String::from_utf8(bytes).map_err(|e| SessionError::Syntax {
        file: file.clone(),
        at: None,
        line: 0,
        column: 0,
        msg: format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ),
    })?;
    from_json_str(&text, &file)
}

/// Parse, migrate and validate a session from JSON text; `file` names it in errors.
pub fn from_json_str(text: &str, file: &str) -> Result<(Session, Vec<Warning>), SessionError> {
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(SessionError::TooLarge {
            file: file.into(),
            bytes: text.len() as u64,
            max: MAX_FILE_BYTES,
        });
    }
    if text.trim().is_empty() {
        return Err(SessionError::Empty { file: file.into() });
    }
    let mut value: Value = super::json::parse(text).map_err(|e| SessionError::Syntax {
        file: file.into(),
        at: syntax_path(text),
        line: e.line,
        column: e.column,
        msg: e.msg,
    })?;
    let obj = value.as_object().ok_or_else(|| SessionError::NotASession {
        file: file.into(),
        found: format!("absent (the file holds {}, not an object)", kind(&value)),
    })?;
    match obj.get("format") {
        Some(Value::String(s)) if s == FORMAT => {}
        Some(other) => {
            return Err(SessionError::NotASession {
                file: file.into(),
                found: short(other),
            });
        }
        None => {
            return Err(SessionError::NotASession {
                file: file.into(),
                found: "missing".into(),
            });
        }
    }
    let version = match obj.get("schema_version") {
        Some(v) => v.as_u64().ok_or_else(|| SessionError::Field {
            file: file.into(),
            path: "schema_version".into(),
            msg: format!("expected a whole number ≥ 0, found {}", short(v)),
        })?,
        None => {
            return Err(SessionError::Field {
                file: file.into(),
                path: "schema_version".into(),
                msg: "required field is missing".into(),
            });
        }
    };
    if version > u64::from(SCHEMA_VERSION) {
        return Err(SessionError::FutureVersion {
            file: file.into(),
            found: version,
            supported: SCHEMA_VERSION,
        });
    }
    let mut warnings = Vec::new();
    if version < u64::from(SCHEMA_VERSION) {
        value = migrate::migrate(value, version, file, &mut warnings)?;
    }
    let session = typed(value, file, &mut warnings)?;
    validate::session(&session, file)?;
    Ok((session, warnings))
}

/// Typed deserialisation with JSON paths; unknown fields are dropped with a warning.
fn typed(
    mut value: Value,
    file: &str,
    warnings: &mut Vec<Warning>,
) -> Result<Session, SessionError> {
    for _ in 0..=MAX_UNKNOWN_FIELDS {
        let mut ignored: Vec<String> = Vec::new();
        let mut cb = |p: serde_ignored::Path<'_>| ignored.push(escape_controls(&p.to_string()));
        let de = serde_ignored::Deserializer::new(&value, &mut cb);
        match serde_path_to_error::deserialize::<_, Session>(de) {
            Ok(s) => {
                for p in ignored {
                    warnings.push(unknown_field_warning(p));
                }
                return Ok(s);
            }
            Err(e) => {
                let path = escape_controls(&e.path().to_string());
                let msg = escape_controls(&e.inner().to_string());
                // Strict structs (the finger definition) reject unknown fields: drop the
                // field and retry, so a newer file still loads with a warning.
                if let Some(name) = unknown_field_name(&msg) {
                    // serde_path_to_error's path ends with the unknown key itself.
                    let parent = if path == "." || path == name {
                        String::new()
                    } else if let Some(p) = path.strip_suffix(&format!(".{name}")) {
                        p.to_string()
                    } else {
                        path.clone()
                    };
                    let full = if parent.is_empty() {
                        name.clone()
                    } else {
                        format!("{parent}.{name}")
                    };
                    if remove_at(&mut value, &parent, &name) {
                        warnings.push(unknown_field_warning(full));
                        continue;
                    }
                    return Err(SessionError::Field {
                        file: file.into(),
                        path: full,
                        msg: "unknown field".into(),
                    });
                }
                return Err(field_error(file, &path, &msg));
            }
        }
    }
    Err(SessionError::Field {
        file: file.into(),
        path: ".".into(),
        msg: format!(
            "more than {MAX_UNKNOWN_FIELDS} unknown fields; is this a session of a much newer softpid?"
        ),
    })
}

/// Where a streaming typed parse of `text` stops: the JSON path of a syntax error (a
/// truncated file, an out-of-range number, `NaN`), when the error is inside a field.
fn syntax_path(text: &str) -> Option<String> {
    let mut de = serde_json::Deserializer::from_str(text);
    match serde_path_to_error::deserialize::<_, Session>(&mut de) {
        Ok(_) => None,
        Err(e) => {
            let p = escape_controls(&e.path().to_string());
            (p != ".").then_some(p)
        }
    }
}

fn unknown_field_warning(path: String) -> Warning {
    Warning {
        message: "unknown field (from a newer softpid?) ignored; it will not be kept when the session is saved".into(),
        path,
    }
}

fn unknown_field_name(msg: &str) -> Option<String> {
    let rest = msg.strip_prefix("unknown field `")?;
    let end = rest.find('`')?;
    Some(rest[..end].to_string())
}

/// Turn serde's message into `path: sentence` with the missing field in the path.
fn field_error(file: &str, path: &str, msg: &str) -> SessionError {
    let base = if path == "." { "" } else { path };
    if let Some(rest) = msg.strip_prefix("missing field `")
        && let Some(end) = rest.find('`')
    {
        let name = &rest[..end];
        let full = if base.is_empty() {
            name.to_string()
        } else {
            format!("{base}.{name}")
        };
        return SessionError::Field {
            file: file.into(),
            path: full,
            msg: "required field is missing".into(),
        };
    }
    // serde_json's Value deserialiser has no positions; keep the message one line.
    let msg = msg.lines().next().unwrap_or(msg).to_string();
    SessionError::Field {
        file: file.into(),
        path: if base.is_empty() {
            ".".into()
        } else {
            base.into()
        },
        msg,
    }
}

/// Remove key `name` from the object at dotted `parent` (with `[i]` indices).
fn remove_at(root: &mut Value, parent: &str, name: &str) -> bool {
    let mut node = root;
    if !parent.is_empty() {
        for seg in parent.split('.') {
            let (key, idx) = match seg.find('[') {
                Some(i) => (&seg[..i], Some(&seg[i..])),
                None => (seg, None),
            };
            if !key.is_empty() {
                node = match node.get_mut(key) {
                    Some(n) => n,
                    None => return false,
                };
            }
            if let Some(mut idx) = idx {
                while let Some(close) = idx.find(']') {
                    let Ok(i) = idx[1..close].parse::<usize>() else {
                        return false;
                    };
                    node = match node.get_mut(i) {
                        Some(n) => n,
                        None => return false,
                    };
                    idx = &idx[close + 1..];
                }
            }
        }
    }
    node.as_object_mut()
        .is_some_and(|o| o.remove(name).is_some())
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// A JSON value for a message, cut to 60 characters.
pub(crate) fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 60 {
        format!("{}…", s.chars().take(60).collect::<String>())
    } else {
        s
    }
}

/// Saves a session after each completed step when its contents changed (for front ends).
///
/// The first save checks, as every save does, that an existing file at the path loads as a
/// session; a file that failed to load is never overwritten.
#[derive(Debug, Clone)]
pub struct Autosave {
    path: PathBuf,
    last: Option<u64>,
}

impl Autosave {
    /// Autosave to `path`.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            last: None,
        }
    }

    /// Autosave to the session's default path (`sessions/NAME.json`).
    pub fn for_session(s: &Session) -> Self {
        Self::new(s.default_path())
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Call after each completed step: saves when the serialised session differs from the
    /// last one saved by this autosave; returns whether it wrote the file.
    pub fn after_step(&mut self, s: &Session) -> Result<bool, SessionError> {
        use std::hash::{Hash, Hasher};
        let text = to_json_string(s)?;
        let mut h = std::collections::hash_map::DefaultHasher::new();
        text.hash(&mut h);
        let digest = h.finish();
        if self.last == Some(digest) {
            return Ok(false);
        }
        refuse_to_clobber(&self.path)?;
        write_atomic_with(&self.path, text.as_bytes(), &mut |_| Ok(()))?;
        self.last = Some(digest);
        Ok(true)
    }
}

/// A file stem from a session name: letters, digits, `-`, `_` kept, the rest `_`
/// (`session` when nothing is left).
pub fn file_stem(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.trim_matches('_').is_empty() {
        "session".into()
    } else {
        s
    }
}

/// The current time as RFC 3339 UTC with seconds (`2026-12-12T09:30:00Z`).
pub fn now_rfc3339() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    rfc3339_from_unix(secs)
}

/// Unix seconds as RFC 3339 UTC (civil-from-days, proleptic Gregorian calendar).
pub fn rfc3339_from_unix(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_matches_known_instants() {
        assert_eq!(rfc3339_from_unix(0), "1970-01-01T00:00:00Z");
        assert_eq!(rfc3339_from_unix(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(rfc3339_from_unix(1_797_067_800), "2026-12-12T09:30:00Z");
    }

    #[test]
    fn file_stems_are_safe() {
        assert_eq!(file_stem("thesis"), "thesis");
        assert_eq!(file_stem("../x y"), "___x_y");
        assert_eq!(file_stem(""), "session");
    }

    #[test]
    fn unknown_field_names_are_extracted() {
        assert_eq!(
            unknown_field_name("unknown field `colour`, expected one of `a`").as_deref(),
            Some("colour")
        );
    }
}
