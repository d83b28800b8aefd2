//! The dispatcher: [`App::apply`] routes an [`Action`] (modal states — a dialog, a prompt —
//! take their keys first), and the job messages drained on [`Action::Tick`] are
//! written back into the app's data. Field edits go to [`super::fields`]; everything a step
//! does lives in that step's file. After every action on the Tune step, the plant preview
//! follows the working controller (`super::tune`'s preview: a new one starts when it changed).
//!
//! In a prompt, typed characters and [`super::LineEdit`] keys edit its line
//! ([`super::line`]); in the Open and Save-as prompts ↑/↓ (and [`Action::Select`]) pick a
//! listed session file into the line. "Save and quit" ([`Action::SaveAndQuit`], the quit
//! question's third answer) quits when its save job reports the file written; a failed or
//! cancelled save, or a cancelled Save-as prompt, does not quit and says why.

use std::path::PathBuf;
use std::time::Duration;

use super::report::Pick;
use super::{
    Action, App, Dialog, JobEvent, JobKind, JobOutput, Level, Prompt, PromptTarget, SaveThenQuit,
    Step,
};

impl App {
    /// Apply one action. Never blocks: long work is started as a job.
    pub fn apply(&mut self, action: Action) {
        self.route(action);
        if self.step == Step::Tune {
            self.refresh_plant_preview();
        }
    }

    fn route(&mut self, action: Action) {
        // Modal states take their keys first.
        if let Some(d) = self.dialog.clone() {
            match action {
                Action::Confirm(yes) => self.answer(d, yes),
                Action::Cancel => self.answer(d, false),
                Action::SaveAndQuit if d == Dialog::ConfirmQuit => {
                    self.dialog = None;
                    self.save_and_quit();
                }
                Action::Tick => self.poll_jobs(),
                _ => {}
            }
            return;
        }
        if let Some(p) = self.prompt.as_mut() {
            match action {
                Action::Input(c) => p.insert(c),
                Action::Backspace => p.backspace(),
                Action::EditLine(e) => p.edit(e),
                Action::PromptText(text) => p.set_text(text),
                Action::Up => self.pick_listed(Pick::Previous),
                Action::Down => self.pick_listed(Pick::Next),
                Action::Select(i) => self.pick_listed(Pick::At(i)),
                Action::Activate => {
                    if let Some(p) = self.prompt.take() {
                        self.submit_prompt(p);
                    }
                }
                Action::Cancel => {
                    self.prompt = None;
                    if self.save_then_quit == SaveThenQuit::AwaitingPath {
                        self.save_then_quit = SaveThenQuit::No;
                        self.say(Level::Info, "not saved, not quitting");
                    } else {
                        self.say(Level::Info, "cancelled");
                    }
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
            Action::Edit => self.edit_selected(),
            Action::SetField(id, text) => {
                if let Err(e) = self.set_field(id, &text) {
                    self.say(Level::Error, e.to_string());
                }
            }
            Action::Input(_)
            | Action::Backspace
            | Action::EditLine(_)
            | Action::Confirm(_)
            | Action::PromptText(_) => {}
            Action::SetLocusGain(k) => {
                if let Err(e) = self.set_locus_gain(k) {
                    self.say(Level::Error, e.to_string());
                }
            }
            Action::Cancel => {
                let kind = self.jobs.last().map(|j| j.kind);
                if let Some(k) = kind {
                    self.cancel_job(k);
                    if k == JobKind::Export && matches!(self.save_then_quit, SaveThenQuit::Job(_)) {
                        self.save_then_quit = SaveThenQuit::No;
                        self.say(Level::Warn, "save cancelled: not quitting");
                    } else {
                        self.say(Level::Warn, format!("{} cancelled", k.name()));
                    }
                }
            }
            Action::Save => self.save(),
            Action::SaveAndQuit => self.save_and_quit(),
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
            Dialog::LongJob { kind, .. } => self.answer_long_job(kind, yes),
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
                if let Err(e) = self.set_field(id, &text) {
                    self.say(Level::Error, e.to_string());
                }
            }
            PromptTarget::ImportCsv => self.import_csv(&text),
            PromptTarget::PlantCommand => self.set_plant_command(&text),
            PromptTarget::SaveAs => {
                if text.is_empty() {
                    if self.save_then_quit == SaveThenQuit::AwaitingPath {
                        self.save_then_quit = SaveThenQuit::No;
                        self.say(Level::Error, "no file given: not saved, not quitting");
                    } else {
                        self.say(Level::Error, "no file given");
                    }
                } else {
                    self.save_to(PathBuf::from(text));
                    if self.save_then_quit == SaveThenQuit::AwaitingPath {
                        self.await_save_then_quit();
                    }
                }
            }
            PromptTarget::Open => self.open(&text),
            PromptTarget::ExportReport => self.export_report(PathBuf::from(text)),
            PromptTarget::ExportC => self.export_c(PathBuf::from(text)),
        }
    }

    /// Wait until no job runs (or `timeout` passes), applying their messages. For headless
    /// drivers (tests, scripts); a front end calls [`Action::Tick`] from its event loop.
    pub fn wait_for_jobs(&mut self, timeout: Duration) -> bool {
        let end = std::time::Instant::now() + timeout;
        while self.busy() {
            let now = std::time::Instant::now();
            if now >= end {
                return false;
            }
            let wait = (end - now).min(Duration::from_millis(20));
            if let Some(j) = self.jobs.first() {
                let (id, kind) = (j.id, j.kind);
                if let Some(ev) = j.recv_timeout(wait) {
                    self.handle_event(id, kind, ev);
                }
            } else if let Some(j) = &self.preview_job {
                let id = j.id;
                if let Some(ev) = j.recv_timeout(wait) {
                    self.preview_event(id, ev);
                }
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
        let preview: Vec<_> = self
            .preview_job
            .iter()
            .flat_map(|j| j.drain().into_iter().map(|ev| (j.id, ev)))
            .collect();
        for (id, ev) in preview {
            self.preview_event(id, ev);
        }
    }

    /// A message of the plant preview's job `id` (ignored unless it is the current one).
    fn preview_event(&mut self, id: u64, ev: JobEvent) {
        if self.preview_job.as_ref().is_none_or(|j| j.id != id) {
            return;
        }
        match ev {
            JobEvent::Progress(..) | JobEvent::Partial(_) => {}
            JobEvent::Done(JobOutput::PlantPreview(out)) => {
                self.preview_job = None;
                self.plant_preview_done(Ok(*out));
            }
            JobEvent::Done(_) => {
                self.preview_job = None;
                self.plant_preview_done(Err("the job returned something else".into()));
            }
            JobEvent::Failed(msg) => {
                self.preview_job = None;
                self.plant_preview_done(Err(msg));
            }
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
                let saved = matches!(out, JobOutput::Saved(..));
                self.job_output(kind, out, true);
                if self.save_then_quit == SaveThenQuit::Job(id) {
                    self.save_then_quit = SaveThenQuit::No;
                    if saved && !self.dirty {
                        self.should_quit = true;
                    } else {
                        self.say(
                            Level::Warn,
                            "the session changed while it was saved: not quitting",
                        );
                    }
                }
            }
            JobEvent::Failed(msg) => {
                self.jobs.remove(pos);
                if kind == JobKind::Simulate {
                    self.restore_last_run();
                }
                if self.save_then_quit == SaveThenQuit::Job(id) {
                    self.save_then_quit = SaveThenQuit::No;
                    self.say(Level::Error, format!("{msg}; not quitting"));
                } else {
                    self.say(Level::Error, format!("{} failed: {msg}", kind.name()));
                }
            }
        }
    }

    fn job_output(&mut self, kind: JobKind, out: JobOutput, finished: bool) {
        match (kind, out) {
            (JobKind::Experiment, JobOutput::Dataset(d)) => {
                let n = d.len();
                let plant = d.meta.plant.clone();
                let partial = d.meta.partial.clone();
                // An external plant's declared range: the tighter one is the session's.
                let range_note = match &plant {
                    Some(_) => crate::session::pipeline::take_plant_range(&mut self.session, &d),
                    None => None,
                };
                self.set_dataset(*d);
                self.session.experiment.source = match plant {
                    Some(plant) => crate::session::DataSource::External { plant },
                    None => crate::session::DataSource::Generated,
                };
                self.complete(Step::Experiment);
                if let Some(words) = range_note {
                    self.load_range_into_tune();
                    self.say(Level::Warn, words);
                }
                match partial {
                    Some(why) => self.say(
                        Level::Warn,
                        format!("experiment kept {n} samples (partial): {why}"),
                    ),
                    None => self.say(Level::Info, format!("experiment done: {n} samples")),
                }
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
                let mut cfg = self.tune.cfg.clone();
                self.follow_tracking_time(&mut cfg);
                self.tune.cfg = cfg;
                self.tune.method = super::GainSource::Optimise;
                self.set_tradeoff(tradeoff);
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
                // The reason is long: it is shown whole in the step's summary box.
                self.say(
                    Level::Info,
                    // No ★ here: the GUI's fonts draw the status line and have no such glyph.
                    format!(
                        "identified: recommended order {n}, chosen (the reason is in the order selection box)"
                    ),
                );
            }
            (JobKind::Identify, JobOutput::Model(n, m)) => self.model_chosen(n, *m),
            (JobKind::Verify, JobOutput::Verification(v)) => self.verification_done(*v),
            (JobKind::PlantQualify, JobOutput::PlantCheck(c)) => self.plant_check_done(*c),
            (JobKind::Simulate | JobKind::Sweep, JobOutput::Sim(o)) => self.sim_output(o),
            (_, JobOutput::Written(files, resaved)) => {
                let shown: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
                self.say(Level::Info, format!("written {}", shown.join(", ")));
                for f in &shown {
                    if !self.exports.contains(f) {
                        self.exports.push(f.clone());
                    }
                }
                self.exports_written(&shown, resaved);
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
}
