//! The Verify step: the candidate tournament on the finger and the adoption of one row as the
//! session's controller.
//!
//! The job runs [`crate::session::pipeline::verify_with`] on a snapshot of the session: every
//! candidate design ([`crate::sim::candidates`]: Ziegler–Nichols and Tyreus–Luyben PID + extra
//! integrator on the recommended model and its order-table neighbours, stiffened copies, the
//! optimised and robust designs, the ARX + ZN-PI baseline, each again with integrator
//! dead-bands) plus the Tune step's own controller (the last row,
//! [`crate::sim::candidates::USER_CANDIDATE`]), each on the nonlinear finger in the thesis
//! scenario (ramp, 10 s hold, 0.25 cm step) and on its design model. Its result replaces the
//! session's table (and clears the adoption); a cancelled job leaves the previous table as it
//! was. Adopting a row ([`crate::session::pipeline::adopt`]) makes its configuration the
//! session's controller and the Tune step's working copy, so Tune analyses it, Simulate runs
//! it and the report and the C export carry it.
//!
//! List of the step: the fields ([`App::fields`]), then one row per candidate.

use super::fields::{FieldDef, FieldId};
use super::tune::{GainSource, labels};
use super::{App, AppError, JobKind, JobOutput, Level, Step};
use crate::control::PidConfig;
use crate::session::AdoptionKind;
use crate::sim::Verification;

impl FieldId {
    /// Button: run the plant verification (every candidate on the finger).
    pub const RUN_VERIFICATION: FieldId = FieldId::new("verify.run");
    /// Button: adopt the recommended candidate.
    pub const ADOPT_RECOMMENDED: FieldId = FieldId::new("verify.adopt_recommended");
    /// Toggle: also tune the recommended design on the plant
    /// (`simulation.settings.tune_on_plant`, [`crate::sim::plant_tune`]).
    pub const TUNE_ON_PLANT: FieldId = FieldId::new("verify.tune_on_plant");
    /// Button: qualify the adopted controller on the external plant (nominal plant only).
    pub const QUALIFY_ON_PLANT: FieldId = FieldId::new("verify.qualify_on_plant");
    /// Button: the same, and on every plant case (the plant command restarted per case).
    pub const QUALIFY_ON_PLANT_CASES: FieldId = FieldId::new("verify.qualify_on_plant_cases");
}

/// The Verify step's fields (the candidate rows follow them in the list).
pub(super) static FIELDS: &[FieldDef] = &[
    FieldDef::button(FieldId::RUN_VERIFICATION, labels::RUN_VERIFICATION, |a| {
        a.run_verification();
        Ok(())
    }),
    FieldDef::button(FieldId::ADOPT_RECOMMENDED, labels::ADOPT_RECOMMENDED, |a| {
        if a.session.verification.result.is_none() {
            return Err(AppError::NotReady(
                "no candidate table yet: Run verification first",
            ));
        }
        a.adopt_candidate(None);
        Ok(())
    }),
    // Nelder–Mead on the worst-case plant ramp RMSE from the recommended design (about 10 s
    // more); the table it made no longer answers the setting, so Verify is due again.
    FieldDef::toggle(
        FieldId::TUNE_ON_PLANT,
        "tune on the plant (≈10 s more)",
        |a| a.session.simulation.settings.tune_on_plant,
        |a, on| {
            a.session.simulation.settings.tune_on_plant = on;
            a.invalidate_from(Step::Verify);
            Ok(())
        },
    ),
    FieldDef::button(
        FieldId::QUALIFY_ON_PLANT,
        "[ Qualify on the external plant ]",
        |a| a.run_plant_qualification(false),
    ),
    FieldDef::button(
        FieldId::QUALIFY_ON_PLANT_CASES,
        "[ … and on every plant case ]",
        |a| a.run_plant_qualification(true),
    ),
];

impl App {
    /// Start the qualification of the adopted controller on the Finger step's external plant
    /// ([`crate::session::pipeline::qualify_on_plant`]): the nominal plant, and with
    /// `cases` every plant case; two plants at a time, each beside the simulated finger.
    /// Only a controller verified on the simulated finger is run on an external plant.
    pub(crate) fn run_plant_qualification(&mut self, cases: bool) -> Result<(), AppError> {
        let Some(cmd) = self.session.finger.plant.clone() else {
            return Err(AppError::NotReady(
                "the finger's plant is the simulated one: choose an external plant in step 1 (Verify already qualified on the simulated finger)",
            ));
        };
        if !self
            .session
            .verification
            .adopted
            .as_ref()
            .is_some_and(|a| a.verified)
        {
            return Err(AppError::NotReady(
                "adopt a qualified candidate first: only a controller verified on the simulated finger runs on an external plant",
            ));
        }
        if self.job(JobKind::PlantQualify).is_some() {
            self.say(
                Level::Warn,
                "the qualification on the external plant is already running (Esc cancels it)",
            );
            return Ok(());
        }
        let mut snapshot = self.session.clone();
        snapshot.simulation.result = None;
        let n = if cases {
            1 + crate::sim::qualify::qualification_set(&crate::session::pipeline::finger_setup(
                &snapshot,
            ))
            .len()
        } else {
            1
        };
        self.spawn(JobKind::PlantQualify, 0, move |ctx| {
            ctx.progress(0.0, format!("0/{n} plants (starting the plant)"));
            let done = |k: usize, n: usize, case: &str| {
                ctx.progress(
                    k as f64 / n.max(1) as f64,
                    format!("{k}/{n} plants ({case} done)"),
                );
            };
            let cancelled = || ctx.cancelled();
            let opts = crate::external::ExternalOptions {
                step_timeout: super::external_run::STEP_TIMEOUT,
                echo_stderr: false,
                ..Default::default()
            };
            let check = crate::session::pipeline::qualify_on_plant(
                &snapshot,
                &cmd,
                &opts,
                cases.then_some("all"),
                &done,
                &cancelled,
            )?;
            Ok(JobOutput::PlantCheck(Box::new(check)))
        });
        Ok(())
    }

    /// The qualification on the external plant: into the session (the report shows it), its
    /// summary in the status line.
    pub(crate) fn plant_check_done(&mut self, c: crate::external::check::PlantCheck) {
        let current = self
            .session
            .controller
            .result
            .as_ref()
            .is_some_and(|r| r.pid == c.config);
        if !current {
            self.say(
                Level::Warn,
                "the qualification on the external plant finished for a controller the session no longer carries: dropped",
            );
            return;
        }
        let level = if c.all_pass() {
            Level::Info
        } else {
            Level::Warn
        };
        let msg = format!("on the external plant: {}", c.summary());
        self.session.verification.on_plant = Some(c);
        self.dirty = true;
        self.generation += 1;
        self.autosave_now();
        self.say(level, msg);
    }

    /// Enter on candidate row `i`: adopt it.
    pub(crate) fn activate_candidate_row(&mut self, i: usize) {
        if i < self.candidate_count() {
            self.adopt_candidate(Some(i));
        }
    }

    /// Start the verification job on the session's finger, dataset and model, with the Tune
    /// controller as the last row.
    pub(crate) fn run_verification(&mut self) {
        if self.job(JobKind::Verify).is_some() {
            self.say(
                Level::Warn,
                "the verification is already running (Esc cancels it)",
            );
            return;
        }
        if self.session.experiment.dataset.is_none() {
            self.say(Level::Error, "no dataset yet: run the experiment in step 2");
            return;
        }
        if self.session.identification.model.is_none() {
            self.say(Level::Error, "no model yet: identify one in step 3");
            return;
        }
        if !self.may_start(JobKind::Verify) {
            return;
        }
        let mut snapshot = self.session.clone();
        // Not needed by the tournament: no point copying the live run's samples around.
        snapshot.simulation.result = None;
        let user = snapshot.controller.result.as_ref().map(|r| r.pid.clone());
        self.spawn(JobKind::Verify, 0, move |ctx| {
            // Designing the candidates (fitting the neighbour and baseline models, the
            // optimiser) comes before the first candidate runs: say so at once.
            ctx.progress(0.0, "designing candidates");
            let progress = |done: usize, total: usize| {
                ctx.progress(
                    0.1 + 0.9 * done as f64 / total.max(1) as f64,
                    format!("{done}/{total} candidates"),
                );
            };
            let cancelled = || ctx.cancelled();
            crate::session::pipeline::verify_with(
                &mut snapshot,
                user.as_ref(),
                &progress,
                &cancelled,
            )?;
            let v = snapshot
                .verification
                .result
                .take()
                .ok_or(AppError::rejected("the verification stored no table"))?;
            Ok(JobOutput::Verification(Box::new(v)))
        });
    }

    /// The verification job's table: into the session (any adoption cleared: the table is
    /// new), the recommended row selected, the recommendation in the status line.
    pub(crate) fn verification_done(&mut self, v: Verification) {
        let n = v.candidates.len();
        let msg = match v.recommended() {
            Some(c) => (
                Level::Info,
                format!(
                    "verified {n} candidates on the finger: recommended {} (ramp RMSE {:.4} cm after the 1st flip) — Enter adopts the selected row",
                    c.candidate.name, c.metrics.after_first_flip.rmse
                ),
            ),
            None => match &v.reach {
                // The ramp itself is beyond the actuator: say so, with the u₀ that centres it.
                Some(why) => (
                    Level::Warn,
                    format!(
                        "verified {n} candidates on the finger: none can track inside the actuator range: {why}; set operating u₀ in step 7 and verify again"
                    ),
                ),
                None => (
                    Level::Warn,
                    format!(
                        "verified {n} candidates on the finger: none qualifies (all hunt, diverge, saturate, fail a step or are unstable on their model); [Adopt recommended] keeps the Tune controller, NOT VERIFIED"
                    ),
                ),
            },
        };
        self.session.verification.result = Some(v);
        self.session.verification.adopted = None;
        self.session.verification.on_plant = None;
        self.done[Step::Verify.index()] = false;
        self.dirty = true;
        self.generation += 1;
        self.select_verification_row();
        self.autosave_now();
        let mut msg = msg;
        if self.session.finger.plant.is_some() {
            // The candidates ran on the simulated finger: an external plant has no finger
            // edits to make plant cases from (docs/architecture.md §3.11).
            msg.1.push_str(
                "; on the simulated finger, not the external plant: Simulate runs the adopted one there, `softpid simulate --session S --plant exec:… --candidates` the qualified ones",
            );
        }
        self.say(msg.0, msg.1);
    }

    /// Adopt row `choice` of the table (`None`: the recommended one, or record that none
    /// qualified): the session's controller and the Tune working copy become it, Verify is
    /// done and the later steps are stale.
    pub(crate) fn adopt_candidate(&mut self, choice: Option<usize>) {
        if self.job(JobKind::Verify).is_some() {
            self.say(
                Level::Error,
                "the verification is still running: wait for the table (or Esc to cancel)",
            );
            return;
        }
        let before = self.session.controller.clone();
        if let Err(e) = crate::session::pipeline::adopt(&mut self.session, choice) {
            // A failed re-tune must not leave the settings half adopted.
            self.session.controller = before;
            self.say(Level::Error, e.to_string());
            return;
        }
        let Some(a) = self.session.verification.adopted.clone() else {
            return;
        };
        if a.kind != AdoptionKind::NoneQualified
            && let Some(r) = &self.session.controller.result
        {
            // The working copy Tune edits is the adopted configuration, kept as manual
            // gains (so a model change does not re-tune it away).
            self.tune.cfg = r.pid.clone();
            self.tune.method = GainSource::Manual;
            self.set_tradeoff(Vec::new());
            self.refresh_tune(true);
            self.done[Step::Tune.index()] = self
                .session
                .controller
                .result
                .as_ref()
                .is_some_and(|r| r.stable);
            // The controller changed: what Simulate ran and the report are stale.
            self.invalidate_from(Step::Simulate);
        }
        self.select_verification_row();
        self.complete(Step::Verify);
        let msg = match a.kind {
            AdoptionKind::NoneQualified => (
                Level::Warn,
                format!(
                    "none qualified: the session keeps {}, NOT VERIFIED on the plant",
                    a.name
                ),
            ),
            _ => {
                let mut text = format!("adopted {}: {}", a.name, a.verdict);
                // A candidate designed on a neighbour model may not be stable on the
                // session's own: say so (Tune shows that loop).
                let unstable = self
                    .session
                    .controller
                    .result
                    .as_ref()
                    .is_some_and(|r| !r.stable);
                if unstable && let Some(m) = &self.session.identification.model {
                    text.push_str(&format!(
                        " (its loop on the session's model {} is unstable: see Tune)",
                        crate::session::pipeline::model_name(m)
                    ));
                }
                (
                    if a.verified && !unstable {
                        Level::Info
                    } else {
                        Level::Warn
                    },
                    text,
                )
            }
        };
        self.say(msg.0, msg.1);
    }

    /// Index of the first candidate row in the Verify list.
    pub fn verify_rows_start(&self) -> usize {
        self.field_count(Step::Verify)
    }

    /// The candidate row selected in the Verify list (None: a field is selected, or no table).
    pub fn selected_candidate(&self) -> Option<usize> {
        self.selected[Step::Verify.index()]
            .checked_sub(self.verify_rows_start())
            .filter(|i| *i < self.candidate_count())
    }

    /// Rows of the candidate table (0 before the verification ran).
    pub fn candidate_count(&self) -> usize {
        self.session
            .verification
            .result
            .as_ref()
            .map_or(0, |v| v.candidates.len())
    }

    /// Select the adopted row, else the recommended one (else leave the selection).
    pub(crate) fn select_verification_row(&mut self) {
        let Some(v) = &self.session.verification.result else {
            return;
        };
        let adopted = self
            .session
            .verification
            .adopted
            .as_ref()
            .and_then(|a| a.candidate);
        if let Some(i) = adopted
            .or(v.recommended)
            .filter(|i| *i < v.candidates.len())
        {
            self.selected[Step::Verify.index()] = self.verify_rows_start() + i;
        }
    }

    /// The session carries an adoption from its current table that still describes its
    /// controller (the adopted row's configuration, or — none qualifying — the controller
    /// kept then): the Verify step is done.
    pub fn verification_adopted(&self) -> bool {
        let v = &self.session.verification;
        v.result.is_some()
            && v.adopted.is_some()
            && self
                .session
                .controller
                .result
                .as_ref()
                .is_none_or(|r| self.adoption_holds(&r.pid))
    }

    /// `cfg` is still the controller the session's adoption names (true without one).
    pub(crate) fn adoption_holds(&self, cfg: &PidConfig) -> bool {
        let ver = &self.session.verification;
        let Some(a) = &ver.adopted else {
            return true;
        };
        match a.candidate {
            Some(i) => ver
                .result
                .as_ref()
                .and_then(|v| v.candidates.get(i))
                .is_some_and(|c| c.candidate.config == *cfg),
            None => self
                .session
                .controller
                .result
                .as_ref()
                .is_none_or(|r| r.pid == *cfg),
        }
    }

    /// What the Tune step says about the adoption (None: nothing adopted).
    pub fn tune_adoption_note(&self) -> Option<String> {
        let a = self.session.verification.adopted.as_ref()?;
        Some(match a.kind {
            AdoptionKind::NoneQualified => {
                "Verify: no candidate qualified, this controller is NOT VERIFIED on the plant"
                    .into()
            }
            _ => format!(
                "adopted in Verify: {} ({})",
                a.name,
                if a.verified {
                    "verified on the plant"
                } else {
                    "NOT VERIFIED"
                }
            ),
        })
    }

    /// The session's controller as the Verify step describes it: which row it is and
    /// whether it is verified on the plant.
    pub fn adoption_line(&self) -> String {
        let ver = &self.session.verification;
        if self.session.controller.result.is_none() {
            return "session controller: none yet (tune one in step 5)".into();
        }
        match &ver.adopted {
            Some(a) if a.kind == AdoptionKind::NoneQualified => format!(
                "session controller: {} (none qualified), NOT VERIFIED",
                a.name
            ),
            Some(a) => format!(
                "session controller: {} ({}), {}",
                a.name,
                match a.kind {
                    AdoptionKind::Recommended => "recommended",
                    _ => "chosen by you",
                },
                if a.verified {
                    "verified"
                } else {
                    "NOT VERIFIED"
                }
            ),
            None => "session controller: the Tune step's own (not adopted), NOT VERIFIED".into(),
        }
    }
}
