//! The workflow shared by the front ends (docs/architecture.md §2): steps, editable parameters,
//! [`Action`]s, background jobs and results.
//!
//! [`App`] is one state machine over the eight steps of the guided walk (Finger, Experiment,
//! Identify, Validate, Tune, Verify, Simulate, Report). A front end renders `&App` and turns
//! keys or clicks into [`Action`]s fed to [`App::apply`], the only way state changes.
//! Anything that may take longer than ~50 ms (the experiment, identification, the optimiser,
//! the plant verification, the live simulation, sweeps, exports) runs on a worker thread
//! ([`jobs`]) and reports progress over a channel that [`Action::Tick`] drains; results are
//! written back into the app's data.
//!
//! Units follow docs/architecture.md §3: ts in s, u in actuation units, y = ΔR in cm, gains of the
//! parallel PID C(z) = kp + ki·Ts/(z−1) + kd·(z−1)/Ts. No UI toolkit types appear here.

pub mod fields;
pub mod geometry;
pub mod ident;
pub mod jobs;
mod sessions;
pub mod simulate;
pub mod text;
pub mod tune;
pub mod verify;

use std::path::PathBuf;
use std::time::Duration;

use crate::control::{LocusGain, PidConfig, Tf, TuningRule};
use crate::experiment::{CheckParams, Dataset, DesignWarning, Spectrum, check_design, welch};
use crate::ident::Model;
use crate::plant::FingerDef;
use crate::plant::chain::Chain;
use crate::session::{Autosave, Session, TuningMethod};

/// File name of the autosave (and crash-recovery) file inside the sessions folder.
pub const AUTOSAVE_FILE: &str = ".autosave.json";

pub use fields::{Field, FieldId, FieldKind};
pub use ident::ValidateView;
pub use jobs::{JobCtx, JobEvent, JobKind, RunningJob, Waker};
pub use simulate::{SimOutput, SimView, Speed};
pub use tune::{LocusPoint, TuneView};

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

/// Everything a front end can ask the app to do.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Go to a step.
    GoTo(Step),
    /// Next step (wraps).
    NextStep,
    /// Previous step (wraps).
    PrevStep,
    /// Move the selection up (previous field or table row).
    Up,
    /// Move the selection down.
    Down,
    /// Select the field or table row at this position of the current screen's list.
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
    /// A typed character for the open prompt.
    Input(char),
    /// Delete the last typed character.
    Backspace,
    /// Esc: close the prompt, help or dialog, or cancel the running job.
    Cancel,
    /// Set a field from text, as if typed (rejected with a message when invalid).
    SetField(FieldId, String),
    /// Show or hide the help overlay.
    ToggleHelp,
    /// Save the session (to its file, or ask for a path).
    Save,
    /// Quit (asks first when there are unsaved changes).
    Quit,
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
}

/// A yes/no dialog.
#[derive(Debug, Clone, PartialEq)]
pub enum Dialog {
    /// Quit with unsaved changes?
    ConfirmQuit,
    /// Recover the session from this autosave or recovery file?
    Recover(PathBuf),
}

/// Outputs of background jobs.
#[derive(Debug)]
pub enum JobOutput {
    /// The experiment's dataset.
    Dataset(Dataset),
    /// Optimised gains with the trade-off curve (Ms bound, ramp RMSE or None).
    Optimised {
        /// Gains found.
        gains: crate::control::Gains,
        /// Model ramp RMSE of the result, cm.
        rmse: f64,
        /// Ms of the result.
        ms: f64,
        /// (Ms bound, best RMSE) points; None where infeasible.
        tradeoff: Vec<(f64, Option<f64>)>,
    },
    /// The order table, the recommended order and its exact refit.
    Table(
        Box<crate::ident::order_table::OrderTable>,
        usize,
        Box<Model>,
    ),
    /// The model of the chosen order.
    Model(usize, Box<Model>),
    /// Live simulation or sweep output.
    Sim(SimOutput),
    /// The plant verification's candidate table.
    Verification(Box<crate::sim::Verification>),
    /// Files were written (report, C source).
    Written(Vec<PathBuf>),
    /// The session was saved to this file; the number is the edit generation saved.
    Saved(PathBuf, u64),
}

/// One finger definition the Finger step offers.
#[derive(Debug, Clone, PartialEq)]
pub struct Preset {
    /// Display name (file stem).
    pub name: String,
    /// Source file, None for the built-in default.
    pub path: Option<PathBuf>,
}

/// The Finger step's derived view.
#[derive(Debug, Clone, Default)]
pub struct FingerView {
    /// Chain points at rest (u = 0), cm.
    pub rest: Vec<(f64, f64)>,
    /// Chain points at the preview input, cm.
    pub at_input: Vec<(f64, f64)>,
    /// Static map: (u, ΔR at equilibrium in cm).
    pub static_map: Vec<(f64, f64)>,
    /// Modal frequencies at the preview input, Hz.
    pub modes_hz: Vec<f64>,
    /// ΔR at the preview input, cm.
    pub delta_r_at_input: Option<f64>,
    /// Why the preview could not be computed.
    pub error: Option<String>,
}

/// The Experiment step's derived view (the design preview).
#[derive(Debug, Clone, Default)]
pub struct ExperimentView {
    /// Input samples of the design, (t, u).
    pub input: Vec<(f64, f64)>,
    /// Welch spectrum of the excitation.
    pub spectrum: Option<Spectrum>,
    /// The spectrum as (f in Hz, power in dB) points.
    pub spectrum_db: Vec<(f64, f64)>,
    /// Design warnings.
    pub warnings: Vec<String>,
    /// Why the design is invalid.
    pub error: Option<String>,
}

/// A dataset as chart series: u and y against t, and the warm-up rows as shading bars
/// reaching the top of each chart.
#[derive(Debug, Clone, Default)]
pub struct DatasetView {
    /// (t, u).
    pub u: Vec<(f64, f64)>,
    /// (t, y).
    pub y: Vec<(f64, f64)>,
    /// Warm-up shading for the u chart.
    pub shade_u: Vec<(f64, f64)>,
    /// Warm-up shading for the y chart.
    pub shade_y: Vec<(f64, f64)>,
}

impl DatasetView {
    /// The series of `d`.
    pub fn of(d: &Dataset) -> Self {
        let t = |k: usize| d.t.get(k).copied().unwrap_or(k as f64 * d.ts);
        let u: Vec<(f64, f64)> = d.u.iter().enumerate().map(|(k, &v)| (t(k), v)).collect();
        let y: Vec<(f64, f64)> = d.y.iter().enumerate().map(|(k, &v)| (t(k), v)).collect();
        let top = |s: &[(f64, f64)]| {
            let lo = s.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            let hi = s.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            hi + 0.05 * (hi - lo).max(1e-6)
        };
        let (tu, ty) = (top(&u), top(&y));
        let w = d.warmup.min(d.len());
        Self {
            shade_u: (0..w).map(|k| (t(k), tu)).collect(),
            shade_y: (0..w).map(|k| (t(k), ty)).collect(),
            u,
            y,
        }
    }
}

/// Finger-step view settings (the definition itself is in the session).
#[derive(Debug, Clone)]
pub struct FingerSettings {
    /// Index into [`App::presets`] of the definition last loaded.
    pub preset: usize,
    /// Input at which the chain is drawn, actuation units.
    pub preview_u: f64,
}

/// Tune-step inputs.
#[derive(Debug, Clone)]
pub struct TuneSettings {
    /// The controller: gains, discretisation, extra integrator.
    pub cfg: PidConfig,
    /// Which gain the root locus varies.
    pub locus_gain: LocusGain,
    /// Index into [`TuningRule::ALL`] of the rule offered.
    pub rule: usize,
    /// Ms bound of the optimiser.
    pub ms_max: f64,
    /// How the gains were obtained ("zn", "optimise", "manual", …).
    pub method: String,
}

impl Default for TuneSettings {
    fn default() -> Self {
        Self {
            cfg: PidConfig::thesis(0.0, 0.0, 0.0, 0.01),
            locus_gain: LocusGain::Overall,
            rule: TuningRule::ALL
                .iter()
                .position(|r| *r == TuningRule::ZnPid)
                .unwrap_or(0),
            ms_max: 2.0,
            method: "manual".into(),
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
    /// Help overlay shown.
    pub help: bool,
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
    /// Tune inputs (the working copy of the controller; written into the session on every
    /// change).
    pub tune: TuneSettings,
    /// Tune view (None without a model).
    pub tune_view: Option<TuneView>,
    /// Optimiser trade-off curve (Ms bound, model ramp RMSE).
    pub tradeoff: Vec<(f64, Option<f64>)>,
    /// Where the session is saved (None: not yet).
    pub session_path: Option<PathBuf>,
    /// Directory for sessions (`sessions/`).
    pub sessions_dir: PathBuf,
    /// Running jobs.
    pub jobs: Vec<RunningJob>,
    /// The ζ/ωn grid of the z-plane (drawing only).
    pub zeta_grid: Vec<Vec<(f64, f64)>>,
    /// Files exported in this run (report, C controller), for the Report step.
    pub exports: Vec<String>,
    /// Counts edits, so a save that finishes after a later edit leaves the app dirty.
    pub generation: u64,
    /// Called by every job message (a front end's "redraw now"; none by default).
    pub waker: Waker,
    next_job: u64,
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
            help: false,
            should_quit: false,
            presets,
            finger: FingerSettings {
                preset: 0,
                preview_u,
            },
            finger_view: FingerView::default(),
            experiment_view: ExperimentView::default(),
            dataset_view: DatasetView::default(),
            chosen_order: None,
            validate_view: None,
            sim: SimView::default(),
            tune: TuneSettings::default(),
            tune_view: None,
            tradeoff: Vec::new(),
            session_path: path,
            sessions_dir,
            jobs: Vec::new(),
            zeta_grid: geometry::zeta_wn_grid(),
            exports: Vec::new(),
            generation: 0,
            waker: Waker::default(),
            next_job: 1,
        };
        app.load_session_state();
        app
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
        let ctl = &s.controller;
        let ts = s
            .identification
            .model
            .as_ref()
            .map_or(s.experiment.design.ts, |m| m.ts);
        let gains = ctl
            .result
            .as_ref()
            .map(|r| crate::control::Gains {
                kp: r.pid.kp,
                ki: r.pid.ki,
                kd: r.pid.kd,
            })
            .or(match &ctl.settings.method {
                TuningMethod::Manual { gains } => Some(*gains),
                _ => None,
            })
            .unwrap_or(crate::control::Gains {
                kp: 0.0,
                ki: 0.0,
                kd: 0.0,
            });
        self.tune.cfg = ctl.settings.pid_config(gains, ts);
        self.tune.method = match &ctl.settings.method {
            TuningMethod::Rule { rule } => rule.name().to_string(),
            TuningMethod::Optimise { .. } => "optimise".into(),
            TuningMethod::Manual { .. } => "manual".into(),
        };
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
        self.sim = s
            .simulation
            .result
            .as_ref()
            .map(SimView::of_result)
            .unwrap_or_default();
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

    /// True while any job runs.
    pub fn busy(&self) -> bool {
        !self.jobs.is_empty()
    }

    /// Start a job (one per kind: a running job of the same kind is cancelled first).
    pub fn spawn<F>(&mut self, kind: JobKind, control: u32, work: F)
    where
        F: FnOnce(&JobCtx) -> Result<JobOutput, String> + Send + 'static,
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
        self.dirty = true;
        self.generation += 1;
    }

    /// Apply one action. Never blocks: long work is started as a job.
    pub fn apply(&mut self, action: Action) {
        // Modal states take their keys first.
        if let Some(d) = self.dialog.clone() {
            match action {
                Action::Confirm(yes) => self.answer(d, yes),
                Action::Cancel => self.answer(d, false),
                Action::Tick => self.poll_jobs(),
                _ => {}
            }
            return;
        }
        if self.prompt.is_some() {
            match action {
                Action::Input(c) => {
                    if let Some(p) = &mut self.prompt {
                        p.buffer.push(c);
                    }
                }
                Action::Backspace => {
                    if let Some(p) = &mut self.prompt {
                        p.buffer.pop();
                    }
                }
                Action::PromptText(text) => {
                    if let Some(p) = &mut self.prompt {
                        p.buffer = text;
                    }
                }
                Action::Activate => {
                    if let Some(p) = self.prompt.take() {
                        self.submit_prompt(p);
                    }
                }
                Action::Cancel => {
                    self.prompt = None;
                    self.say(Level::Info, "cancelled");
                }
                Action::Tick => self.poll_jobs(),
                _ => {}
            }
            return;
        }
        if self.help {
            match action {
                Action::ToggleHelp | Action::Cancel => self.help = false,
                Action::Quit => {
                    self.help = false;
                    self.apply(Action::Quit);
                }
                Action::Tick => self.poll_jobs(),
                _ => {}
            }
            return;
        }
        let before = self.step;
        self.dispatch(action);
        if self.step != before && self.step == Step::Report {
            self.refresh_session_files();
        }
    }

    fn dispatch(&mut self, action: Action) {
        match action {
            Action::GoTo(s) => self.step = s,
            Action::NextStep => self.step = Step::from_index((self.step.index() + 1) % Step::COUNT),
            Action::PrevStep => {
                self.step = Step::from_index((self.step.index() + Step::COUNT - 1) % Step::COUNT)
            }
            Action::Up => {
                let i = self.step.index();
                self.selected[i] = self.selected[i].saturating_sub(1);
            }
            Action::Down => {
                let i = self.step.index();
                let n = self.list_len(self.step);
                if self.selected[i] + 1 < n {
                    self.selected[i] += 1;
                }
            }
            Action::Select(k) => {
                let i = self.step.index();
                if k < self.list_len(self.step) {
                    self.selected[i] = k;
                }
            }
            Action::Adjust { dir, coarse } => {
                if let Some(f) = self.selected_field() {
                    self.adjust(f.id, dir, coarse);
                }
            }
            Action::Activate => self.activate(),
            Action::Edit => {
                if let Some(f) = self.selected_field()
                    && f.kind == FieldKind::Number
                {
                    self.prompt = Some(Prompt {
                        target: PromptTarget::Field(f.id),
                        title: format!("{} =", f.label),
                        buffer: f.raw,
                    });
                }
            }
            Action::SetField(id, text) => match self.set_field(id, &text) {
                Ok(()) => {}
                Err(msg) => self.say(Level::Error, msg),
            },
            Action::Input(_) | Action::Backspace | Action::Confirm(_) | Action::PromptText(_) => {}
            Action::SetLocusGain(k) => {
                if let Err(msg) = self.set_locus_gain(k) {
                    self.say(Level::Error, msg);
                }
            }
            Action::Cancel => {
                let kind = self.jobs.last().map(|j| j.kind);
                if let Some(k) = kind {
                    self.cancel_job(k);
                    self.say(Level::Warn, format!("{} cancelled", k.name()));
                }
            }
            Action::ToggleHelp => self.help = true,
            Action::Save => self.save(),
            Action::Quit => {
                if self.dirty {
                    self.dialog = Some(Dialog::ConfirmQuit);
                } else {
                    self.should_quit = true;
                }
            }
            Action::UseModel(m) => self.use_model(*m),
            Action::Pause => {
                if self.job(JobKind::Simulate).is_some() {
                    self.sim.paused = !self.sim.paused;
                    self.sim_control();
                    self.say(
                        Level::Info,
                        if self.sim.paused { "paused" } else { "resumed" },
                    );
                } else if self.step == Step::Simulate {
                    self.start_simulation();
                }
            }
            Action::Restart => {
                if self.step == Step::Simulate {
                    self.sim.paused = false;
                    self.start_simulation();
                }
            }
            Action::ToggleBaseline => {
                if self.step == Step::Simulate {
                    self.sim.baseline_on = !self.sim.baseline_on;
                }
            }
            Action::CycleSpeed => {
                if self.step == Step::Simulate {
                    self.sim.speed = self.sim.speed.next();
                    self.sim_control();
                }
            }
            Action::Tick => self.poll_jobs(),
        }
    }

    fn answer(&mut self, d: Dialog, yes: bool) {
        self.dialog = None;
        match d {
            Dialog::ConfirmQuit => {
                if yes {
                    self.should_quit = true;
                } else {
                    self.say(Level::Info, "not quitting");
                }
            }
            Dialog::Recover(p) => {
                if yes {
                    self.recover(&p);
                } else {
                    self.say(
                        Level::Info,
                        "starting afresh; the autosave is kept until the next step completes",
                    );
                }
            }
        }
    }

    fn submit_prompt(&mut self, p: Prompt) {
        let text = p.buffer.trim().to_string();
        match p.target {
            PromptTarget::Field(id) => {
                if let Err(msg) = self.set_field(id, &text) {
                    self.say(Level::Error, msg);
                }
            }
            PromptTarget::ImportCsv => self.import_csv(&text),
            PromptTarget::SaveAs => {
                if text.is_empty() {
                    self.say(Level::Error, "no file given");
                } else {
                    self.save_to(PathBuf::from(text));
                }
            }
            PromptTarget::Open => self.open(&text),
            PromptTarget::ExportReport => self.export_report(PathBuf::from(text)),
            PromptTarget::ExportC => self.export_c(PathBuf::from(text)),
        }
    }

    /// Use `d` as the experiment's dataset (later steps become stale).
    pub fn set_dataset(&mut self, d: Dataset) {
        self.dataset_view = DatasetView::of(&d);
        self.session.experiment.dataset = Some(d);
        self.session.identification.order_table = None;
        self.session.identification.settings.order = None;
        self.chosen_order = None;
        self.invalidate_from(Step::Identify);
    }

    /// Use `m` as the design model: the Tune step starts from it, showing the selected
    /// rule's design (Ziegler–Nichols by default) unless the user typed gains of their own.
    pub fn use_model(&mut self, m: Model) {
        self.tune.cfg.ts = m.ts;
        self.session.identification.model = Some(m);
        self.tune_view = None;
        self.refresh_tune(true);
        let c = &self.tune.cfg;
        let untouched = c.kp == 0.0 && c.ki == 0.0 && c.kd == 0.0;
        let from_rule = crate::control::TuningRule::from_name(&self.tune.method).is_some();
        if untouched || from_rule {
            // No ultimate point: the gains stay as they are and Tune says why.
            let status = self.status.clone();
            if self.apply_rule().is_err() {
                self.status = status;
            }
        }
        self.invalidate_from(Step::Tune);
    }

    /// Wait until no job runs (or `timeout` passes), applying their messages. For headless
    /// drivers (tests, scripts); a front end calls [`Action::Tick`] from its event loop.
    pub fn wait_for_jobs(&mut self, timeout: Duration) -> bool {
        let end = std::time::Instant::now() + timeout;
        while !self.jobs.is_empty() {
            let now = std::time::Instant::now();
            if now >= end {
                return false;
            }
            let ev = self.jobs[0].recv_timeout((end - now).min(Duration::from_millis(20)));
            if let Some(ev) = ev {
                let (id, kind) = (self.jobs[0].id, self.jobs[0].kind);
                self.handle_event(id, kind, ev);
            }
            self.poll_jobs();
        }
        true
    }

    fn poll_jobs(&mut self) {
        let mut evs = Vec::new();
        for j in &self.jobs {
            for ev in j.drain() {
                evs.push((j.id, j.kind, ev));
            }
        }
        for (id, kind, ev) in evs {
            self.handle_event(id, kind, ev);
        }
    }

    fn handle_event(&mut self, id: u64, kind: JobKind, ev: JobEvent) {
        let Some(pos) = self.jobs.iter().position(|j| j.id == id) else {
            return;
        };
        match ev {
            JobEvent::Progress(f, label) => {
                self.jobs[pos].progress = f;
                self.jobs[pos].label = label;
            }
            JobEvent::Partial(out) => self.job_output(kind, out, false),
            JobEvent::Done(out) => {
                self.jobs.remove(pos);
                self.job_output(kind, out, true);
            }
            JobEvent::Failed(msg) => {
                self.jobs.remove(pos);
                self.say(Level::Error, format!("{} failed: {msg}", kind.name()));
            }
        }
    }

    fn job_output(&mut self, kind: JobKind, out: JobOutput, finished: bool) {
        match (kind, out) {
            (JobKind::Experiment, JobOutput::Dataset(d)) => {
                let n = d.len();
                self.set_dataset(d);
                self.session.experiment.source = crate::session::DataSource::Generated;
                self.complete(Step::Experiment);
                self.say(Level::Info, format!("experiment done: {n} samples"));
            }
            (
                JobKind::Optimise,
                JobOutput::Optimised {
                    gains,
                    rmse,
                    ms,
                    tradeoff,
                },
            ) => {
                self.tune.cfg.kp = gains.kp;
                self.tune.cfg.ki = gains.ki;
                self.tune.cfg.kd = gains.kd;
                self.tune.method = "optimise".into();
                self.tradeoff = tradeoff;
                self.refresh_tune(false);
                self.invalidate_from(Step::Tune);
                self.say(
                    Level::Info,
                    format!("optimised: model ramp RMSE {rmse:.5} cm, Ms {ms:.3}"),
                );
            }
            (JobKind::Identify, JobOutput::Table(t, n, m)) => {
                let rows = self.identify_rows_start();
                if let Some(i) = t.rows.iter().position(|r| r.n == n) {
                    self.selected[Step::Identify.index()] = rows + i;
                }
                self.session.identification.order_table = Some(*t);
                self.model_chosen(n, *m);
                let why = self
                    .session
                    .identification
                    .order_table
                    .as_ref()
                    .and_then(|t| t.recommended.as_ref())
                    .map(|r| r.reason.clone())
                    .unwrap_or_default();
                self.say(Level::Info, format!("recommended order {n}: {why}"));
            }
            (JobKind::Identify, JobOutput::Model(n, m)) => self.model_chosen(n, *m),
            (JobKind::Verify, JobOutput::Verification(v)) => self.verification_done(*v),
            (JobKind::Simulate | JobKind::Sweep, JobOutput::Sim(o)) => self.sim_output(o),
            (_, JobOutput::Written(files)) => {
                let shown: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
                self.say(Level::Info, format!("written {}", shown.join(", ")));
                self.exports.extend(shown);
                self.done[Step::Report.index()] = true;
            }
            (_, JobOutput::Saved(p, generation)) => {
                self.session_path = Some(p.clone());
                if generation == self.generation {
                    self.dirty = false;
                }
                self.done[Step::Report.index()] = true;
                self.refresh_session_files();
                self.say(Level::Info, format!("session saved to {}", p.display()));
            }
            (k, _) => {
                if finished {
                    self.say(Level::Warn, format!("{} finished", k.name()));
                }
            }
        }
    }

    /// Recompute the finger preview (chain drawings, static map, modes).
    pub(crate) fn refresh_finger(&mut self) {
        let mut v = FingerView::default();
        match Chain::new(&self.session.finger.definition) {
            Ok(chain) => {
                let n = chain.n;
                v.rest = geometry::chain_points(&chain, &vec![0.0; n]);
                match chain.equilibrium(0.0) {
                    Ok(q) => v.rest = geometry::chain_points(&chain, &q),
                    Err(e) => v.error = Some(e.to_string()),
                }
                match chain.equilibrium(self.finger.preview_u) {
                    Ok(q) => {
                        v.at_input = geometry::chain_points(&chain, &q);
                        v.delta_r_at_input = Some(chain.delta_r(&q));
                    }
                    Err(e) => v.error = Some(e.to_string()),
                }
                let (lo, hi) = self
                    .session
                    .finger
                    .definition
                    .input_range()
                    .unwrap_or((0.0, 40.0));
                for i in 0..=20 {
                    let u = lo + (hi - lo) * i as f64 / 20.0;
                    if let Ok(q) = chain.equilibrium(u) {
                        v.static_map.push((u, chain.delta_r(&q)));
                    }
                }
                match chain.modal_frequencies_hz(self.finger.preview_u) {
                    Ok(f) => v.modes_hz = f,
                    Err(e) => v.error = Some(e.to_string()),
                }
            }
            Err(e) => v.error = Some(e.to_string()),
        }
        self.finger_view = v;
    }

    /// Recompute the design preview (input, spectrum, warnings).
    pub(crate) fn refresh_experiment(&mut self) {
        let mut v = ExperimentView::default();
        let d = &self.session.experiment.design;
        match d.samples() {
            Ok(u) => {
                v.input = u
                    .iter()
                    .enumerate()
                    .map(|(k, &x)| (k as f64 * d.ts, x))
                    .collect();
                if let Ok(w) = d.warmup_samples()
                    && w < u.len()
                {
                    v.spectrum = welch(&u[w..], d.ts, None).ok();
                    if let Some(sp) = &v.spectrum {
                        v.spectrum_db = sp
                            .freq_hz
                            .iter()
                            .zip(&sp.power_db)
                            .filter(|(_, p)| p.is_finite())
                            .map(|(f, p)| (*f, *p))
                            .collect();
                    }
                }
            }
            Err(e) => v.error = Some(e.to_string()),
        }
        let timescale = self
            .finger_view
            .modes_hz
            .first()
            .copied()
            .filter(|f| *f > 0.0)
            .map(|f| 1.0 / f);
        let params = CheckParams {
            timescale_s: timescale,
            model_order: Some(10),
            input_range: self.session.finger.definition.input_range(),
        };
        match check_design(d, &params) {
            Ok(ws) => v.warnings = ws.iter().map(DesignWarning::to_string).collect(),
            Err(e) => v.error = Some(e.to_string()),
        }
        self.experiment_view = v;
    }

    /// Recompute the Tune view; `ultimate_too` when the plant or extra integrator changed.
    pub(crate) fn refresh_tune(&mut self, ultimate_too: bool) {
        let Some(m) = &self.session.identification.model else {
            self.tune_view = None;
            return;
        };
        let plant = match Tf::from_model(m) {
            Ok(p) => p,
            Err(e) => {
                self.tune_view = Some(TuneView {
                    error: Some(e.to_string()),
                    ..TuneView::default()
                });
                return;
            }
        };
        let keep = if ultimate_too {
            None
        } else {
            self.tune_view.as_ref().map(|v| v.ultimate)
        };
        self.tune_view = Some(TuneView::compute(
            &plant,
            &self.tune.cfg,
            self.tune.locus_gain,
            keep,
        ));
        self.store_controller();
    }

    /// Start the experiment job on the current finger and design.
    pub(crate) fn run_experiment(&mut self) {
        if let Some(e) = &self.experiment_view.error {
            self.say(Level::Error, format!("cannot run: {e}"));
            return;
        }
        let def = self.session.finger.definition.clone();
        let sim = self.session.finger.sim.clone();
        let design = self.session.experiment.design.clone();
        // Named as the session pipeline names it, so a re-run reproduces the dataset.
        let name = self
            .session
            .finger
            .source
            .clone()
            .unwrap_or_else(|| def.name.clone());
        self.spawn(JobKind::Experiment, 0, move |ctx| {
            let mut finger = crate::plant::Finger::new(&def, &sim).map_err(|e| e.to_string())?;
            let d = crate::experiment::run_design_with_progress(
                &mut finger,
                &design,
                Some(&name),
                &mut |done, total| {
                    ctx.progress(
                        done as f64 / total.max(1) as f64,
                        format!("{done}/{total} samples"),
                    );
                },
            )
            .map_err(|e| e.to_string())?;
            Ok(JobOutput::Dataset(d))
        });
    }

    fn import_csv(&mut self, path: &str) {
        if path.is_empty() {
            self.say(Level::Error, "no file given");
            return;
        }
        match crate::experiment::read_csv(
            std::path::Path::new(path),
            &crate::experiment::ReadOptions::default(),
        ) {
            Ok(mut d) => {
                d.meta.source = path.to_string();
                let n = d.len();
                self.set_dataset(d);
                self.session.experiment.source = crate::session::DataSource::Imported {
                    path: path.to_string(),
                    held_before: false,
                };
                self.complete(Step::Experiment);
                self.say(Level::Info, format!("imported {path}: {n} samples"));
            }
            Err(e) => self.say(Level::Error, format!("cannot import: {e}")),
        }
    }

    /// Start the optimiser job from the current gains (or Ziegler–Nichols when all zero).
    pub(crate) fn run_optimiser(&mut self) {
        let Some(m) = &self.session.identification.model else {
            self.say(Level::Error, "no model to tune on yet");
            return;
        };
        let plant = match Tf::from_model(m) {
            Ok(p) => p,
            Err(e) => {
                self.say(Level::Error, e.to_string());
                return;
            }
        };
        let cfg = self.tune.cfg.clone();
        let start = crate::control::Gains {
            kp: cfg.kp,
            ki: cfg.ki,
            kd: cfg.kd,
        };
        if start.kp == 0.0 && start.ki == 0.0 && start.kd == 0.0 {
            self.say(
                Level::Error,
                "apply a tuning rule first: the optimiser starts from the current gains",
            );
            return;
        }
        let ms_max = self.tune.ms_max;
        self.spawn(JobKind::Optimise, 0, move |ctx| {
            use crate::control::optimise::{OptimiseOptions, optimise};
            let template = crate::control::Pid::new(cfg).map_err(|e| e.to_string())?;
            ctx.progress(0.05, "optimising");
            let opt = OptimiseOptions::new(ms_max);
            let res = optimise(&template, &plant, start, &opt).map_err(|e| e.to_string())?;
            let bounds = crate::control::design::tradeoff_bounds(ms_max);
            let mut curve = Vec::new();
            for (i, b) in bounds.iter().enumerate() {
                if ctx.cancelled() {
                    return Err("cancelled".into());
                }
                ctx.progress(0.2 + 0.8 * i as f64 / 5.0, format!("trade-off Ms ≤ {b:.2}"));
                let o = OptimiseOptions {
                    ms_max: *b,
                    max_iter: 120,
                    ..opt.clone()
                };
                curve.push((
                    *b,
                    optimise(&template, &plant, start, &o).ok().map(|r| r.rmse),
                ));
            }
            Ok(JobOutput::Optimised {
                gains: res.gains,
                rmse: res.rmse,
                ms: res.ms,
                tradeoff: curve,
            })
        });
    }
}

impl Default for App {
    fn default() -> Self {
        Self::new()
    }
}
