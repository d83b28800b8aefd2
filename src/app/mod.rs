//! The workflow shared by the front ends (docs/architecture.md §2): steps, editable parameters,
//! [`Action`]s, background jobs and results.
//!
//! [`App`] is one state machine over the eight steps of the guided walk (Finger, Experiment,
//! Identify, Validate, Tune, Verify, Simulate, Report). A front end renders `&App` and turns
//! keys or clicks into [`Action`]s fed to [`App::apply`], the only way state changes.
//! Anything that may take longer than ~50 ms (the experiment, identification, the optimiser,
//! the plant verification, the live simulation, sweeps, exports) and the Tune step's plant
//! preview (a 40 s run on the finger after every edit) runs on a worker thread ([`jobs`])
//! and reports progress over a channel that [`Action::Tick`] drains; results are written back
//! into the app's data.
//!
//! One room per step: each step's file declares its fields (see [`fields`]), its actions and
//! its refresh — [`finger`], [`experiment`], [`identify`], [`validate`], [`tune`],
//! [`verify`], [`simulate`], [`report`]; [`action`] holds what front ends send, `dispatch`
//! routes actions and job messages, [`error`] the one error type, [`line`] the prompt's
//! one-line editor.
//!
//! Units follow docs/architecture.md §3: ts in s, u in actuation units, y = ΔR in cm, gains of the
//! parallel PID C(z) = kp + ki·Ts/(z−1) + kd·(z−1)/Ts. No UI toolkit types appear here.

pub mod action;
mod dispatch;
pub mod error;
pub mod experiment;
pub mod external_run;
pub mod fields;
pub mod finger;
pub mod geometry;
pub mod identify;
pub mod jobs;
pub mod line;
pub mod plausibility;
pub mod report;
pub mod simulate;
pub mod text;
pub mod tune;
pub mod validate;
pub mod verify;

use std::path::PathBuf;

use crate::control::Gains;
use crate::plant::FingerDef;
use crate::session::{Autosave, Session, TuningMethod};

/// File name of the autosave (and crash-recovery) file inside the sessions folder.
pub const AUTOSAVE_FILE: &str = ".autosave.json";

pub use action::{Action, Dialog, Level, LineEdit, Prompt, PromptTarget, Status};
pub use error::AppError;
pub use experiment::{DatasetView, ExperimentView};
pub use fields::{Field, FieldId, FieldKind};
pub use finger::{FingerSettings, FingerView, Preset};
pub use jobs::{JobCtx, JobEvent, JobKind, JobOutput, RunningJob, Waker};
pub use simulate::{SimOutput, SimView, Speed};
pub use tune::{GainSource, LocusPoint, PlantPreview, TuneSettings, TuneView};
pub use validate::ValidateView;

/// The eight steps of the guided walk, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Step {
    /// Pick or edit the finger definition.
    Finger,
    /// Design and run the PRBS experiment (or import a CSV).
    Experiment,
    /// ARX/ARMAX order table and model choice.
    Identify,
    /// Check the chosen model.
    Validate,
    /// Design the discrete PID.
    Tune,
    /// Run the candidate controllers (and the Tune one) on the finger; adopt one.
    Verify,
    /// Live ramp tracking on the nonlinear finger.
    Simulate,
    /// Save the session, export the report and the C controller.
    Report,
}

impl Step {
    /// Number of steps.
    pub const COUNT: usize = 8;

    /// All steps in order.
    pub const ALL: [Step; Step::COUNT] = [
        Step::Finger,
        Step::Experiment,
        Step::Identify,
        Step::Validate,
        Step::Tune,
        Step::Verify,
        Step::Simulate,
        Step::Report,
    ];

    /// 0-based position.
    pub fn index(self) -> usize {
        Self::ALL.iter().position(|s| *s == self).unwrap_or(0)
    }

    /// The step at 0-based position `i` (clamped).
    pub fn from_index(i: usize) -> Step {
        Self::ALL[i.min(Self::ALL.len() - 1)]
    }

    /// Title shown in the stepper.
    pub fn title(self) -> &'static str {
        match self {
            Step::Finger => "Finger",
            Step::Experiment => "Experiment",
            Step::Identify => "Identify",
            Step::Validate => "Validate",
            Step::Tune => "Tune",
            Step::Verify => "Verify",
            Step::Simulate => "Simulate",
            Step::Report => "Report",
        }
    }
}

/// The application state.
#[derive(Debug)]
pub struct App {
    /// Everything saved: the one source of truth for every step's inputs and results.
    pub session: Session,
    /// Autosave after each completed step (also the crash-recovery file).
    pub autosave: Autosave,
    /// Autosave enabled (tests that must not write files turn it off).
    pub autosave_enabled: bool,
    /// Session files found in [`App::sessions_dir`] (for the Open prompt).
    pub session_files: Vec<PathBuf>,
    /// Current step.
    pub step: Step,
    /// Steps completed (and not invalidated by a later edit upstream).
    pub done: [bool; Step::COUNT],
    /// Unsaved changes.
    pub dirty: bool,
    /// Status line.
    pub status: Status,
    /// Selected row of each step's list (fields, then table rows).
    pub selected: [usize; Step::COUNT],
    /// Open text prompt.
    pub prompt: Option<Prompt>,
    /// Open yes/no dialog.
    pub dialog: Option<Dialog>,
    /// The front end should exit.
    pub should_quit: bool,
    /// Finger definitions offered by the Finger step.
    pub presets: Vec<Preset>,
    /// Finger inputs.
    pub finger: FingerSettings,
    /// Finger preview.
    pub finger_view: FingerView,
    /// Design preview.
    pub experiment_view: ExperimentView,
    /// The dataset as chart series.
    pub dataset_view: DatasetView,
    /// Order of the chosen model in the table.
    pub chosen_order: Option<usize>,
    /// Validation view of the chosen model.
    pub validate_view: Option<ValidateView>,
    /// The Simulate step (live run, baseline, sweep).
    pub sim: SimView,
    /// The last complete run while a restart runs (back on Esc or a failure; None otherwise).
    pub(crate) sim_last: Option<Box<SimView>>,
    /// Tune inputs (the working copy of the controller; written into the session on every
    /// change).
    pub tune: TuneSettings,
    /// Tune view (None without a model).
    pub tune_view: Option<TuneView>,
    /// Optimiser trade-off curve (Ms bound, model ramp RMSE), as stored in the session's
    /// `controller.tradeoff` (rebuilt from it when a session opens).
    pub tradeoff: Vec<(f64, Option<f64>)>,
    /// The Tune step's plant preview: the working controller on the nominal finger (None
    /// until the Tune step first asks for it).
    pub plant_preview: Option<PlantPreview>,
    /// Where the session is saved (None: not yet).
    pub session_path: Option<PathBuf>,
    /// Directory for sessions (`sessions/`).
    pub sessions_dir: PathBuf,
    /// Running jobs (one per kind; the plant preview has its own slot).
    pub jobs: Vec<RunningJob>,
    /// Files exported (report, C controller), for the Report step: those of this run, after
    /// those the opened session records (`report.exported`).
    pub exports: Vec<String>,
    /// Counts edits, so a save that finishes after a later edit leaves the app dirty.
    pub generation: u64,
    /// Called by every job message (a front end's "redraw now"; none by default).
    pub waker: Waker,
    /// The plant preview's job, apart from [`App::jobs`]: not listed with them, not cancelled
    /// by Esc, never cancelling them.
    preview_job: Option<RunningJob>,
    /// Quit once this save is written ("save and quit").
    save_then_quit: SaveThenQuit,
    /// The user said "run anyway" to this job's warning: its start function runs it without
    /// asking again ([`plausibility`]).
    confirmed: Option<JobKind>,
    next_job: u64,
}

/// Where a "save and quit" stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SaveThenQuit {
    /// Not asked for.
    No,
    /// The Save-as prompt is open (the session has no file yet).
    AwaitingPath,
    /// The save job with this id runs.
    Job(u64),
}

impl App {
    /// The default scenario: the built-in SoMo finger, the thesis PRBS design, presets from
    /// `assets/fingers/` (when that folder exists beside the working directory), sessions in
    /// `sessions/`.
    pub fn new() -> Self {
        Self::with_assets(PathBuf::from("assets/fingers"), PathBuf::from("sessions"))
    }

    /// As [`App::new`] with explicit folders for finger definitions and sessions.
    pub fn with_assets(fingers_dir: PathBuf, sessions_dir: PathBuf) -> Self {
        Self::with_session(Session::default_scenario(), None, fingers_dir, sessions_dir)
    }

    /// The app on `session` (loaded from `path`, if any).
    pub fn with_session(
        session: Session,
        path: Option<PathBuf>,
        fingers_dir: PathBuf,
        sessions_dir: PathBuf,
    ) -> Self {
        let mut presets = vec![Preset {
            name: "somo-finger (built-in)".into(),
            path: None,
        }];
        if let Ok(rd) = std::fs::read_dir(&fingers_dir) {
            let mut files: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .collect();
            files.sort();
            for p in files {
                let name = p
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                presets.push(Preset {
                    name,
                    path: Some(p),
                });
            }
        }
        let preview_u = session.experiment.design.warmup_level;
        let autosave = Autosave::new(sessions_dir.join(AUTOSAVE_FILE));
        let mut app = App {
            session,
            autosave,
            autosave_enabled: true,
            session_files: Vec::new(),
            step: Step::Finger,
            done: [false; Step::COUNT],
            dirty: false,
            status: Status {
                text: "Welcome: walk the steps with Tab, change values with ←/→, Enter to run, ? for help".into(),
                level: Level::Info,
            },
            selected: [0; Step::COUNT],
            prompt: None,
            dialog: None,
            should_quit: false,
            presets,
            finger: FingerSettings {
                preset: 0,
                preview_u,
                range: None,
            },
            finger_view: FingerView::default(),
            experiment_view: ExperimentView::default(),
            dataset_view: DatasetView::default(),
            chosen_order: None,
            validate_view: None,
            sim: SimView::default(),
            sim_last: None,
            tune: TuneSettings::default(),
            tune_view: None,
            tradeoff: Vec::new(),
            plant_preview: None,
            session_path: path,
            sessions_dir,
            jobs: Vec::new(),
            exports: Vec::new(),
            generation: 0,
            waker: Waker::default(),
            preview_job: None,
            save_then_quit: SaveThenQuit::No,
            confirmed: None,
            next_job: 1,
        };
        app.load_session_state();
        app
    }

    /// The finger's input range changed (a new finger, a plant's tighter range): the working
    /// controller's limits follow it unless they were removed on purpose.
    pub(crate) fn load_range_into_tune(&mut self) {
        let range = self.session.finger.definition.input_range();
        if self.session.controller.settings.unlimited {
            return;
        }
        let mut cfg = self.tune.cfg.clone();
        cfg.limits = None;
        let cfg = cfg.limited_to(range);
        if cfg.validate().is_ok() {
            self.tune.cfg = cfg;
            self.refresh_tune(false);
        }
    }

    /// Rebuild the transient state (previews, working controller, done flags) from the
    /// session, after creating the app or opening a session.
    pub(crate) fn load_session_state(&mut self) {
        let s = &self.session;
        let src = s.finger.source.clone();
        self.finger.preset = self
            .presets
            .iter()
            .position(|p| {
                p.path.as_ref().map(|x| x.to_string_lossy().into_owned()) == src
                    || (p.path.is_none() && s.finger.definition == FingerDef::default_finger())
            })
            .unwrap_or(0);
        self.finger.preview_u = s.experiment.design.warmup_level;
        self.finger.range = s.finger.definition.input_range();
        let ctl = &s.controller;
        let ts = s
            .identification
            .model
            .as_ref()
            .map_or(s.experiment.design.ts, |m| m.ts);
        let gains = ctl
            .result
            .as_ref()
            .map(|r| Gains {
                kp: r.pid.kp,
                ki: r.pid.ki,
                kd: r.pid.kd,
            })
            .or(match &ctl.settings.method {
                TuningMethod::Manual { gains } => Some(*gains),
                _ => None,
            })
            .unwrap_or(Gains {
                kp: 0.0,
                ki: 0.0,
                kd: 0.0,
            });
        // The controller meets the finger's input range (docs/architecture.md §3.12).
        let range = s.finger.definition.input_range();
        self.tune.cfg = ctl.settings.clone().honouring(range).pid_config(gains, ts);
        self.tune.method = GainSource::of_method(&ctl.settings.method);
        if let TuningMethod::Optimise { ms_max: Some(m) } = ctl.settings.method {
            self.tune.ms_max = m;
        }
        self.done = [false; Step::COUNT];
        self.done[Step::Finger.index()] = self.session_path.is_some();
        self.done[Step::Experiment.index()] = s.experiment.dataset.is_some();
        self.done[Step::Identify.index()] = s.identification.model.is_some();
        self.done[Step::Validate.index()] = s.identification.model.is_some();
        self.done[Step::Tune.index()] = ctl.result.as_ref().is_some_and(|r| r.stable);
        self.done[Step::Simulate.index()] = s.simulation.result.is_some();
        // Report: the session records files exported from it as it is.
        self.done[Step::Report.index()] = !s.report.exported.is_empty();
        self.exports = s.report.exported.clone();
        self.tradeoff = s
            .controller
            .tradeoff
            .iter()
            .map(|p| (p.ms_max, p.ramp_rmse))
            .collect();
        self.sim = s
            .simulation
            .result
            .as_ref()
            .map(SimView::of_result)
            .unwrap_or_default();
        self.sim_last = None;
        self.dataset_view = s
            .experiment
            .dataset
            .as_ref()
            .map(DatasetView::of)
            .unwrap_or_default();
        self.refresh_finger();
        self.refresh_experiment();
        self.tune_view = None;
        self.refresh_tune(true);
        self.refresh_validate();
        let id = &self.session.identification;
        self.chosen_order = id.model.as_ref().and(
            id.settings.order.or(id
                .order_table
                .as_ref()
                .and_then(|t| t.recommended.as_ref())
                .map(|r| r.n)),
        );
        // After the Tune refresh: Verify is done while the session carries the adopted row.
        self.done[Step::Verify.index()] = self.verification_adopted();
        let vi = Step::Verify.index();
        self.selected[vi] = self.selected[vi].min(self.list_len(Step::Verify).saturating_sub(1));
        self.select_verification_row();
        self.dirty = false;
    }

    /// Set the status line.
    pub fn say(&mut self, level: Level, text: impl Into<String>) {
        self.status = Status {
            text: text.into(),
            level,
        };
    }

    /// The running job of this kind, if any.
    pub fn job(&self, kind: JobKind) -> Option<&RunningJob> {
        self.jobs.iter().find(|j| j.kind == kind)
    }

    /// True while any job runs (the plant preview's too).
    pub fn busy(&self) -> bool {
        !self.jobs.is_empty() || self.preview_job.is_some()
    }

    /// Start a job (one per kind: a running job of the same kind is cancelled first).
    pub fn spawn<F>(&mut self, kind: JobKind, control: u32, work: F)
    where
        F: FnOnce(&JobCtx) -> Result<JobOutput, AppError> + Send + 'static,
    {
        self.cancel_job(kind);
        let id = self.next_job;
        self.next_job += 1;
        self.jobs.push(RunningJob::spawn_with_waker(
            id,
            kind,
            control,
            self.waker.clone(),
            work,
        ));
        self.say(Level::Info, format!("{} running…", kind.name()));
    }

    /// Cancel and forget the job of this kind.
    pub fn cancel_job(&mut self, kind: JobKind) -> bool {
        if let Some(i) = self.jobs.iter().position(|j| j.kind == kind) {
            self.jobs[i].cancel();
            self.jobs.remove(i);
            if kind == JobKind::Simulate {
                self.restore_last_run();
            }
            return true;
        }
        false
    }

    /// Mark a step complete and autosave.
    pub(crate) fn complete(&mut self, step: Step) {
        self.done[step.index()] = true;
        self.dirty = true;
        self.autosave_now();
    }

    /// An input of `step` changed: it and every later step are no longer complete.
    pub(crate) fn invalidate_from(&mut self, step: Step) {
        for d in self.done.iter_mut().skip(step.index()) {
            *d = false;
        }
        if step == Step::Finger {
            // The adoption's verdict was about the finger the table ran on.
            self.session.verification.adopted = None;
        }
        if step.index() <= Step::Verify.index() {
            // It qualified the controller of the table and adoption that are now stale.
            self.session.verification.on_plant = None;
        }
        // Files exported before the edit no longer show the session.
        self.session.report.exported.clear();
        self.dirty = true;
        self.generation += 1;
    }
}

impl Default for App {
    fn default() -> Self {
        Self::new()
    }
}
