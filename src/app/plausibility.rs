//! Asking before long work: a job whose finger work [`crate::sim::plausibility`] warns about
//! (a step that does not resolve the finger's modes, a run that will take more than about
//! ten seconds) opens a yes/no dialog, [`Dialog::LongJob`], with the warning in words and
//! "run anyway?"; yes starts the job, no (or Esc) leaves everything as it was. The experiment,
//! the identification's extra trials, the plant verification, the live simulation and the
//! robustness sweep ask; a running job stays cancellable with Esc, as every job. The Tune
//! step's plant preview, which starts by itself after every edit, is not run at all when it
//! would warn: it says why instead (the Simulate step runs the same controller on request).

use super::{App, Dialog, JobKind, Level};
use crate::session::plausibility as work;
use crate::sim::plausibility::Work;

impl App {
    /// The finger work of starting the job `kind` now (empty for jobs without any).
    fn job_work(&self, kind: JobKind) -> Vec<Work> {
        let s = &self.session;
        // On an external plant the experiment and the live run are the plant's own work.
        let external = s.finger.plant.is_some();
        match kind {
            JobKind::Experiment | JobKind::Simulate if external => Vec::new(),
            JobKind::Experiment => work::experiment(s),
            JobKind::Identify => work::identification(s),
            JobKind::Verify => work::verification(s),
            JobKind::Simulate => work::simulation(s, false),
            JobKind::Sweep => work::sweep(s),
            JobKind::PlantPreview => vec![Work::closed_loop(
                "the plant preview",
                &crate::sim::preview_scenario(0.0),
                self.tune.cfg.ts,
                1,
            )],
            // The plant's own work (its twin runs beside it, as the verification's cases do).
            JobKind::Optimise | JobKind::Export | JobKind::PlantQualify => Vec::new(),
        }
    }

    /// The plausibility warnings of starting the job `kind` now, as one sentence (None when
    /// there are none).
    pub fn job_warning(&self, kind: JobKind) -> Option<String> {
        let w = self.job_work(kind);
        if w.is_empty() {
            return None;
        }
        let p = work::check(&self.session, &w);
        (!p.warnings.is_empty()).then(|| p.sentence())
    }

    /// Whether the job `kind` may start now: yes when nothing warns or the user just said
    /// "run anyway"; otherwise the confirmation dialog opens and the caller starts nothing.
    pub(crate) fn may_start(&mut self, kind: JobKind) -> bool {
        if self.confirmed.take() == Some(kind) {
            return true;
        }
        match self.job_warning(kind) {
            None => true,
            Some(warning) => {
                self.say(
                    Level::Warn,
                    format!("{} not started yet: run anyway? (y/n)", kind.name()),
                );
                self.dialog = Some(Dialog::LongJob { kind, warning });
                false
            }
        }
    }

    /// The answer to [`Dialog::LongJob`]: yes starts the job (without asking again), no
    /// leaves everything as it was.
    pub(crate) fn answer_long_job(&mut self, kind: JobKind, yes: bool) {
        if !yes {
            self.say(Level::Info, format!("{} not started", kind.name()));
            return;
        }
        self.confirmed = Some(kind);
        match kind {
            JobKind::Experiment => self.run_experiment(),
            JobKind::Identify => self.run_identify(),
            JobKind::Verify => self.run_verification(),
            JobKind::Simulate => self.start_simulation(),
            JobKind::Sweep => self.start_sweep(),
            JobKind::Optimise | JobKind::Export | JobKind::PlantPreview | JobKind::PlantQualify => {
            }
        }
        self.confirmed = None;
    }
}
