//! Atomic file writes: the one way softpid writes a file (sessions, CSV and MAT datasets,
//! reports and their figures, the controller's C source).
//!
//! [`write_atomic`] writes the bytes to a temporary file in the target's directory
//! (`.NAME.tmp-PID-N`, created exclusively), fsyncs it, renames it over the target and fsyncs
//! the directory. Rename within one directory is atomic on POSIX file systems, so a crash or
//! an error at any point leaves the target either the old or the new complete file, never a
//! half-written one; on error the temporary file is removed and the target is untouched
//! unless the final rename happened. With [`Backup::Keep`] the previous file is kept as
//! `NAME.bak` ([`backup_path`]) — hard-linked (or copied and fsynced) to a temporary name,
//! then renamed — before the new file replaces it.
//!
//! The directory must exist (callers create it when they mean to). [`write_atomic_with`]
//! calls a fault hook before every [`Stage`], for fault-injection tests.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The points of an atomic write at which a fault hook is called (before the step).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Creating the temporary file.
    CreateTemp,
    /// Half the bytes are written; writing the rest.
    Write,
    /// fsync of the temporary file.
    SyncFile,
    /// Keeping the previous file as `NAME.bak` (only with [`Backup::Keep`] and an existing
    /// target).
    Backup,
    /// Renaming the temporary file over the target.
    Rename,
    /// fsync of the directory.
    SyncDir,
}

impl Stage {
    /// Every stage, in order.
    pub const ALL: [Stage; 6] = [
        Stage::CreateTemp,
        Stage::Write,
        Stage::SyncFile,
        Stage::Backup,
        Stage::Rename,
        Stage::SyncDir,
    ];

    /// A fault hook that fails with "injected failure at STAGE" at this stage and lets the
    /// others pass (for the fault-injection tests of the writers).
    pub fn fail_at(self) -> impl FnMut(Stage) -> io::Result<()> {
        move |s| {
            if s == self {
                Err(io::Error::other(format!("injected failure at {s:?}")))
            } else {
                Ok(())
            }
        }
    }
}

/// Whether the previous version of the target is kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backup {
    /// Replace the target; no backup.
    None,
    /// Keep the previous target as `NAME.bak` ([`backup_path`]).
    Keep,
}

/// A failed atomic write: the file concerned (the temporary file, the backup, the target or
/// its directory), the step that failed in words and the OS error.
#[derive(Debug, thiserror::Error)]
#[error("cannot {action} {}: {source}", file.display())]
pub struct WriteError {
    /// The file the failing step worked on.
    pub file: PathBuf,
    /// The step, as a verb phrase (`rename the temporary file over it`).
    pub action: &'static str,
    /// The OS error.
    #[source]
    pub source: io::Error,
}

/// The backup of `path`: `NAME.bak` next to it (`session.json` → `session.json.bak`).
pub fn backup_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".bak");
    path.with_file_name(name)
}

/// Write `bytes` to `path` atomically (see the module header), without a backup.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic_with(path, bytes, Backup::None, &mut |_| Ok(()))
}

/// Write `bytes` to `path` atomically, calling `fault(stage)` before each [`Stage`]; an
/// error from the hook aborts the write there, as a real failure would. The temporary files
/// are removed on failure; `path` is untouched unless the final rename happened.
pub fn write_atomic_with(
    path: &Path,
    bytes: &[u8],
    backup: Backup,
    fault: &mut dyn FnMut(Stage) -> io::Result<()>,
) -> Result<(), WriteError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = temp_path(path, "tmp");
    let bak_tmp = temp_path(path, "bak-tmp");
    let result = write_steps(path, &dir, &tmp, &bak_tmp, bytes, backup, fault);
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
        let _ = fs::remove_file(&bak_tmp);
    }
    result
}

fn temp_path(path: &Path, what: &str) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".into());
    path.with_file_name(format!(".{name}.{what}-{}-{n}", std::process::id()))
}

fn err(file: &Path, action: &'static str) -> impl FnOnce(io::Error) -> WriteError {
    let file = file.to_path_buf();
    move |source| WriteError {
        file,
        action,
        source,
    }
}

fn write_steps(
    path: &Path,
    dir: &Path,
    tmp: &Path,
    bak_tmp: &Path,
    bytes: &[u8],
    backup: Backup,
    fault: &mut dyn FnMut(Stage) -> io::Result<()>,
) -> Result<(), WriteError> {
    fault(Stage::CreateTemp).map_err(err(tmp, "create the temporary file"))?;
    let mut f = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(tmp)
        .map_err(err(tmp, "create the temporary file"))?;
    let half = bytes.len() / 2;
    f.write_all(&bytes[..half])
        .map_err(err(tmp, "write the temporary file"))?;
    fault(Stage::Write).map_err(err(tmp, "write the temporary file"))?;
    f.write_all(&bytes[half..])
        .map_err(err(tmp, "write the temporary file"))?;
    fault(Stage::SyncFile).map_err(err(tmp, "sync the temporary file"))?;
    f.sync_all().map_err(err(tmp, "sync the temporary file"))?;
    drop(f);
    if backup == Backup::Keep && path.exists() {
        let bak = backup_path(path);
        let _ = fs::remove_file(bak_tmp);
        if fs::hard_link(path, bak_tmp).is_err() {
            fs::copy(path, bak_tmp).map_err(err(&bak, "keep the previous version"))?;
            File::open(bak_tmp)
                .and_then(|f| f.sync_all())
                .map_err(err(&bak, "keep the previous version"))?;
        }
        fault(Stage::Backup).map_err(err(&bak, "keep the previous version"))?;
        fs::rename(bak_tmp, &bak).map_err(err(&bak, "keep the previous version"))?;
    }
    fault(Stage::Rename).map_err(err(path, "rename the temporary file over it"))?;
    fs::rename(tmp, path).map_err(err(path, "rename the temporary file over it"))?;
    fault(Stage::SyncDir).map_err(err(dir, "sync the directory"))?;
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(err(dir, "sync the directory"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.csv");
        fs::write(&path, b"old").unwrap();
        for stage in [
            Stage::CreateTemp,
            Stage::Write,
            Stage::SyncFile,
            Stage::Rename,
        ] {
            let mut hook = stage.fail_at();
            let e = write_atomic_with(&path, b"new", Backup::None, &mut hook).unwrap_err();
            assert!(e.to_string().contains("injected"), "{e}");
            assert_eq!(fs::read(&path).unwrap(), b"old");
            assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1, "{stage:?}");
        }
        write_atomic(&path, b"new").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert!(!backup_path(&path).exists());
    }

    #[test]
    fn keep_backup_keeps_the_previous_version() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.json");
        write_atomic_with(&path, b"v1", Backup::Keep, &mut |_| Ok(())).unwrap();
        assert!(!backup_path(&path).exists());
        write_atomic_with(&path, b"v2", Backup::Keep, &mut |_| Ok(())).unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"v2");
        assert_eq!(fs::read(backup_path(&path)).unwrap(), b"v1");
    }

    #[test]
    fn a_missing_directory_is_an_error_naming_the_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/x.c");
        let e = write_atomic(&path, b"x").unwrap_err();
        assert_eq!(e.action, "create the temporary file");
        assert!(e.file.starts_with(dir.path().join("no/such")));
    }
}
