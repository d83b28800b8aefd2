//! The Report step and the app's side of sessions: save / save as / open, exporting the
//! report (HTML, Markdown, SVG figures) and the C controller, the autosave after each
//! completed step (also the crash-recovery file) and the recovery offer at start-up.
//!
//! Files go through [`crate::session`] (atomic write, `.bak`, validated load). Saving runs
//! as a background job on a snapshot of the session; opening and the autosave are a few
//! milliseconds of JSON and run inline. "Save and quit" saves, then quits once the file is
//! written (see `dispatch`).
//!
//! An export is recorded in the session (`report.exported`, cleared by any later edit), so a
//! reopened session shows the Report step's ✓ and its exported files; when the session's file
//! is up to date, the export job re-saves it with the record, so it stays up to date.

use std::path::{Path, PathBuf};

use super::fields::{FieldDef, FieldId};
use super::{App, AppError, Dialog, JobKind, JobOutput, Level, Prompt, PromptTarget, SaveThenQuit};
use crate::session::{ReportStep, Session};

impl FieldId {
    /// Button: save the session.
    pub const SAVE: FieldId = FieldId::new("report.save");
    /// Button: save the session to a new path.
    pub const SAVE_AS: FieldId = FieldId::new("report.save_as");
    /// Button: open a session.
    pub const OPEN: FieldId = FieldId::new("report.open");
    /// Button: export the report.
    pub const EXPORT_REPORT: FieldId = FieldId::new("report.export");
    /// Button: export the C controller.
    pub const EXPORT_C: FieldId = FieldId::new("report.export_c");
}

/// The Report step's fields.
pub(super) static FIELDS: &[FieldDef] = &[
    FieldDef::button(FieldId::SAVE, "[ Save ]", |a| {
        a.save();
        Ok(())
    }),
    FieldDef::button(FieldId::SAVE_AS, "[ Save as… ]", |a| {
        a.prompt_save_as();
        Ok(())
    }),
    FieldDef::button(FieldId::OPEN, "[ Open… ]", |a| {
        a.prompt_open();
        Ok(())
    }),
    FieldDef::button(FieldId::EXPORT_REPORT, "[ Export report… ]", |a| {
        a.prompt = Some(Prompt::new(
            PromptTarget::ExportReport,
            "export the report into folder:",
            "report",
        ));
        Ok(())
    }),
    FieldDef::button(FieldId::EXPORT_C, "[ Export C controller… ]", |a| {
        if a.session.controller.result.is_none() {
            return Err(AppError::NotReady("no controller yet: tune one in step 5"));
        }
        a.prompt = Some(Prompt::new(
            PromptTarget::ExportC,
            "export the C controller to file:",
            "softpid_controller.c",
        ));
        Ok(())
    }),
];

/// Which listed session file a prompt's ↑/↓ (or a click) picks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Pick {
    /// The one after the current (the first when none is current).
    Next,
    /// The one before the current (the last when none is current).
    Previous,
    /// This position of the list.
    At(usize),
}

/// Add `files` (as shown) to the session's record of exports, each once.
fn record_exports(report: &mut ReportStep, files: &[String]) {
    for f in files {
        if !report.exported.contains(f) {
            report.exported.push(f.clone());
        }
    }
}

/// In an export job: save `snapshot` with `files` recorded to `resave`'s file, if any.
fn resave_with_exports(
    mut snapshot: Session,
    files: &[PathBuf],
    resave: Option<(PathBuf, u64)>,
) -> Result<Option<(PathBuf, u64)>, AppError> {
    let Some((path, generation)) = resave else {
        return Ok(None);
    };
    let shown: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    record_exports(&mut snapshot.report, &shown);
    snapshot.save(&path).map_err(|e| {
        AppError::failed(
            format!("written, but cannot record it in {}", path.display()),
            e,
        )
    })?;
    Ok(Some((path, generation)))
}

impl App {
    /// Save now: to the session's file, or ask for a path when it has none.
    pub(crate) fn save(&mut self) {
        match self.session_path.clone() {
            Some(p) => self.save_to(p),
            None => self.prompt_save_as(),
        }
    }

    /// Open the Save-as prompt with the default path `sessions/NAME.json`.
    pub(crate) fn prompt_save_as(&mut self) {
        let default = self.sessions_dir.join(format!(
            "{}.json",
            crate::session::store::file_stem(&self.session.name)
        ));
        self.refresh_session_files();
        self.prompt = Some(Prompt::new(
            PromptTarget::SaveAs,
            "save session as (path):",
            default.display().to_string(),
        ));
    }

    /// Open the Open prompt (the sessions folder is listed beside it).
    pub(crate) fn prompt_open(&mut self) {
        self.refresh_session_files();
        self.prompt = Some(Prompt::new(
            PromptTarget::Open,
            "open session (path):",
            self.sessions_dir.display().to_string() + "/",
        ));
    }

    /// Save, then quit once the file is written: to the session's file, or after the
    /// Save-as prompt when it has none.
    pub(crate) fn save_and_quit(&mut self) {
        self.save();
        if self
            .prompt
            .as_ref()
            .is_some_and(|p| p.target == PromptTarget::SaveAs)
        {
            self.save_then_quit = SaveThenQuit::AwaitingPath;
            self.say(
                Level::Info,
                "save the session as (path); softpid quits once it is written",
            );
        } else {
            self.await_save_then_quit();
        }
    }

    /// The save job just started: quit when it reports the file written.
    pub(crate) fn await_save_then_quit(&mut self) {
        self.save_then_quit = match self.job(JobKind::Export) {
            Some(j) => SaveThenQuit::Job(j.id),
            None => SaveThenQuit::No,
        };
        if let SaveThenQuit::Job(_) = self.save_then_quit {
            self.say(Level::Info, "saving, then quitting…");
        }
    }

    /// Put the listed session file `pick` (of [`App::session_files`]) into the Open or
    /// Save-as prompt's line; other prompts ignore it. The file the line names is the
    /// current one: the next and previous wrap around the list.
    pub(crate) fn pick_listed(&mut self, pick: Pick) {
        let n = self.session_files.len();
        let Some(p) = self.prompt.as_mut() else {
            return;
        };
        if n == 0 || !matches!(p.target, PromptTarget::Open | PromptTarget::SaveAs) {
            return;
        }
        let cur = self
            .session_files
            .iter()
            .position(|f| f.display().to_string() == p.buffer);
        let i = match pick {
            Pick::Next => cur.map_or(0, |i| (i + 1) % n),
            Pick::Previous => cur.map_or(n - 1, |i| (i + n - 1) % n),
            Pick::At(i) if i < n => i,
            Pick::At(_) => return,
        };
        p.set_text(self.session_files[i].display().to_string());
    }

    /// The listed session file the open prompt's line names (for the front ends' listing).
    pub fn picked_session_file(&self) -> Option<usize> {
        let p = self.prompt.as_ref()?;
        if !matches!(p.target, PromptTarget::Open | PromptTarget::SaveAs) {
            return None;
        }
        self.session_files
            .iter()
            .position(|f| f.display().to_string() == p.buffer)
    }

    /// Save a snapshot of the session to `path` in the background.
    pub(crate) fn save_to(&mut self, path: PathBuf) {
        self.session.touch();
        let snapshot = self.session.clone();
        let generation = self.generation;
        self.spawn(JobKind::Export, 0, move |ctx| {
            ctx.progress(0.1, format!("saving {}", path.display()));
            snapshot
                .save(&path)
                .map_err(|e| AppError::failed(format!("cannot save {}", path.display()), e))?;
            Ok(JobOutput::Saved(path, generation))
        });
    }

    /// Export the report (HTML, Markdown, SVG figures, C source) into `dir` in the
    /// background.
    pub(crate) fn export_report(&mut self, dir: PathBuf) {
        if dir.as_os_str().is_empty() {
            self.say(Level::Error, "no folder given");
            return;
        }
        let resave = self.resave_after_export();
        let snapshot = self.session.clone();
        self.spawn(JobKind::Export, 0, move |ctx| {
            ctx.progress(0.1, "rendering the report");
            let w = crate::report::write_report(&snapshot, &dir)
                .map_err(|e| AppError::failed("cannot export the report", e))?;
            let mut files = vec![w.html, w.markdown];
            files.extend(w.c_source);
            let resaved = resave_with_exports(snapshot, &files, resave)?;
            Ok(JobOutput::Written(files, resaved))
        });
    }

    /// Where the export job re-saves the session with its record (the session's file and
    /// the edit generation), when that file is up to date; the session is touched first, so
    /// the file and the session in memory stay equal.
    fn resave_after_export(&mut self) -> Option<(PathBuf, u64)> {
        let path = self.session_path.clone().filter(|_| !self.dirty)?;
        self.session.touch();
        Some((path, self.generation))
    }

    /// An export job wrote `files` (as shown): the session records them; it stays clean
    /// when the job re-saved its file at the current generation (`resaved`).
    pub(crate) fn exports_written(&mut self, files: &[String], resaved: Option<(PathBuf, u64)>) {
        record_exports(&mut self.session.report, files);
        let saved = resaved.is_some_and(|(p, g)| {
            g == self.generation && self.session_path.as_deref() == Some(p.as_path())
        });
        if !saved {
            self.dirty = true;
            self.generation += 1;
        }
    }

    /// Export the controller as a C source file.
    pub(crate) fn export_c(&mut self, file: PathBuf) {
        let Some(src) = crate::report::ccode::session_source(&self.session) else {
            self.say(Level::Error, "no controller yet: tune one in step 5");
            return;
        };
        if file.as_os_str().is_empty() {
            self.say(Level::Error, "no file given");
            return;
        }
        let resave = self.resave_after_export();
        let snapshot = resave.as_ref().map(|_| self.session.clone());
        self.spawn(JobKind::Export, 0, move |_| {
            crate::fsio::write_atomic(&file, src.as_bytes()).map_err(|e| {
                AppError::failed(format!("cannot write {}", file.display()), e.source)
            })?;
            let files = vec![file];
            let resaved = match snapshot {
                Some(s) => resave_with_exports(s, &files, resave)?,
                None => None,
            };
            Ok(JobOutput::Written(files, resaved))
        });
    }

    /// Replace the session with the file at `path` (errors leave everything as it was).
    pub(crate) fn open(&mut self, path: &str) {
        if path.is_empty() {
            self.say(Level::Error, "no file given");
            return;
        }
        match Session::load(path) {
            Ok((s, warnings)) => {
                self.session = s;
                self.session_path = Some(PathBuf::from(path));
                self.load_session_state();
                let msg = if warnings.is_empty() {
                    format!("opened {path}")
                } else {
                    format!(
                        "opened {path} ({} warning(s): {})",
                        warnings.len(),
                        warnings
                            .iter()
                            .map(|w| format!("{}: {}", w.path, w.message))
                            .collect::<Vec<_>>()
                            .join("; ")
                    )
                };
                self.say(Level::Info, msg);
            }
            Err(e) => self.say(Level::Error, format!("cannot open: {e}")),
        }
    }

    /// Re-read the list of session files (see [`App::session_files`]).
    pub fn refresh_session_list(&mut self) {
        self.refresh_session_files();
    }

    /// Files `*.json` in the sessions folder, sorted (the autosave excluded).
    pub(crate) fn refresh_session_files(&mut self) {
        let mut v: Vec<PathBuf> = std::fs::read_dir(&self.sessions_dir)
            .map(|rd| {
                rd.filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| {
                        p.extension().is_some_and(|x| x == "json")
                            && !p
                                .file_name()
                                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
                    })
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        self.session_files = v;
    }

    /// Write the autosave file (after a completed step); failures only warn.
    pub(crate) fn autosave_now(&mut self) {
        if !self.autosave_enabled {
            return;
        }
        if let Err(e) = std::fs::create_dir_all(&self.sessions_dir) {
            self.say(Level::Warn, format!("autosave skipped: {e}"));
            return;
        }
        if let Err(e) = self.autosave.after_step(&self.session) {
            self.say(Level::Warn, format!("autosave failed: {e}"));
        }
    }

    /// After a crash: write the session to the recovery (autosave) file, returning its path
    /// (None when the write failed).
    pub fn write_recovery(&self) -> Option<PathBuf> {
        let _ = std::fs::create_dir_all(&self.sessions_dir);
        let p = self.autosave.path().to_path_buf();
        self.session.save(&p).ok().map(|_| p)
    }

    /// At start-up: when an autosave from an earlier run exists, ask whether to recover it.
    pub fn check_recovery(&mut self) {
        let p = self.autosave.path().to_path_buf();
        if p.is_file() {
            self.dialog = Some(Dialog::Recover(p));
        }
    }

    /// Remove the autosave (after a clean quit with everything saved).
    pub fn remove_autosave(&self) {
        if !self.dirty {
            let _ = std::fs::remove_file(self.autosave.path());
        }
    }

    pub(crate) fn recover(&mut self, p: &Path) {
        match Session::load(p) {
            Ok((s, _)) => {
                self.session = s;
                self.session_path = None;
                self.load_session_state();
                self.dirty = true;
                self.say(
                    Level::Info,
                    format!("recovered the session from {}; save it with s", p.display()),
                );
            }
            Err(e) => self.say(Level::Error, format!("cannot recover {}: {e}", p.display())),
        }
    }
}
