//! The Experiment step: the PRBS design (kind, levels in actuation units, hold/clock period,
//! duration and warm-up in s, seed or MLS register length), its preview (input, Welch
//! spectrum in dB, design warnings), running it on the finger as a job, or importing a
//! dataset CSV instead.
//!
//! An edit goes through `PrbsDesign::validate`, its refusals reworded for the screen (the
//! fields by their labels, `low level`, not the struct's `low`); the hold must be a whole
//! multiple of the sample time. Choosing an MLS sets the duration to one period of the sequence. Every later
//! step is stale after an edit.

use super::fields::{Bounds, Choice, FieldDef, FieldId, Number, names};
use super::{App, AppError, JobKind, JobOutput, Level, Prompt, PromptTarget, Step};
use crate::experiment::{
    CheckParams, Dataset, DesignError, DesignWarning, PrbsDesign, PrbsKind, Spectrum, check_design,
    welch,
};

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

impl FieldId {
    /// PRBS kind (random / MLS).
    pub const KIND: FieldId = FieldId::new("experiment.kind");
    /// Low level.
    pub const LOW: FieldId = FieldId::new("experiment.low");
    /// High level.
    pub const HIGH: FieldId = FieldId::new("experiment.high");
    /// Hold / clock period, s.
    pub const HOLD: FieldId = FieldId::new("experiment.hold");
    /// Duration after the warm-up, s.
    pub const DURATION: FieldId = FieldId::new("experiment.duration");
    /// Warm-up length, s.
    pub const WARMUP: FieldId = FieldId::new("experiment.warmup");
    /// Warm-up level.
    pub const WARMUP_LEVEL: FieldId = FieldId::new("experiment.warmup_level");
    /// Seed (random) or register length (MLS).
    pub const SEED_OR_REGISTER: FieldId = FieldId::new("experiment.seed");
    /// Button: run the experiment.
    pub const RUN_EXPERIMENT: FieldId = FieldId::new("experiment.run");
    /// Button: import a dataset CSV.
    pub const IMPORT_CSV: FieldId = FieldId::new("experiment.import");
}

/// The label of a design field (as [`DesignError`] names it) on the screen.
fn design_label(field: &str) -> &str {
    match field {
        "low" => "low level",
        "high" => "high level",
        "warmup" => "warm-up",
        "warmup_level" => "warm-up level",
        "ts" => "sample time",
        "register_length" => "register n",
        other => other,
    }
}

/// A design refusal in the screen's words, for an edit of the design field `edited` (the
/// field machinery puts its label in front; another field is named by its label).
fn design_refusal(e: DesignError, edited: &str) -> AppError {
    let named = |field: &str, value: String| {
        if field == edited {
            value
        } else {
            format!("{} = {value}", design_label(field))
        }
    };
    AppError::rejected(match e {
        DesignError::NotFinite { field, value } => {
            format!(
                "{} is not a finite number",
                named(field, format!("{value}"))
            )
        }
        DesignError::NotPositive { field, value } => {
            format!("{} must be positive", named(field, format!("{value} s")))
        }
        DesignError::OutsideRange {
            field,
            value,
            lo,
            hi,
        } => format!(
            "{} lies outside the finger's input range {lo}–{hi}",
            named(field, format!("{value}"))
        ),
        DesignError::Negative { field, value } => {
            format!(
                "{} must not be negative",
                named(field, format!("{value} s"))
            )
        }
        DesignError::NotMultipleOfTs { field, value, ts } => format!(
            "{} is not a whole multiple of the sample time {ts} s",
            named(field, format!("{value} s"))
        ),
        DesignError::LevelsNotOrdered { low, high } => match edited {
            "low" => format!("expected a number below the high level {high}, found {low}"),
            "high" => format!("expected a number above the low level {low}, found {high}"),
            _ => format!("the low level {low} must be below the high level {high}"),
        },
        DesignError::RegisterLength(n) => {
            format!(
                "{} must be between 2 and 31",
                named("register_length", format!("{n}"))
            )
        }
        DesignError::TooManySamples { samples, max } => format!(
            "the design would have {samples} samples; at most {max} are allowed (shorten the duration)"
        ),
    })
}

/// The design with one change to the field `edited` (as [`DesignError`] names it),
/// validated, then in use.
fn edit_design(
    app: &mut App,
    edited: &str,
    edit: impl FnOnce(&mut PrbsDesign),
) -> Result<(), AppError> {
    let mut d = app.session.experiment.design.clone();
    edit(&mut d);
    d.validate().map_err(|e| design_refusal(e, edited))?;
    d.check_range(app.session.finger.definition.input_range())
        .map_err(|e| design_refusal(e, edited))?;
    app.session.experiment.design = d;
    app.refresh_experiment();
    app.invalidate_from(Step::Experiment);
    Ok(())
}

/// A number field of the design: one f64 of [`PrbsDesign`].
macro_rules! design_number {
    ($id:expr, $label:expr, $field:ident, $bounds:expr, $unit:expr) => {
        FieldDef::number(
            $id,
            $label,
            Number::new(
                |a| Some(a.session.experiment.design.$field),
                |a, v| edit_design(a, stringify!($field), |d| d.$field = v),
            )
            .bounds($bounds)
            .linear(0.5, 5.0)
            .unit($unit),
        )
    };
}

/// The Experiment step's fields.
pub(super) static FIELDS: &[FieldDef] = &[
    FieldDef::choice(
        FieldId::KIND,
        "kind",
        Choice::new(
            |_| names(&["random", "mls"]),
            |a| {
                usize::from(matches!(
                    a.session.experiment.design.kind,
                    PrbsKind::Mls { .. }
                ))
            },
            |a, i| {
                let seed = a.session.experiment.design.seed().unwrap_or(1);
                edit_design(a, "kind", |d| {
                    d.kind = if i == 0 {
                        PrbsKind::Random { seed }
                    } else {
                        PrbsKind::Mls { register_length: 7 }
                    };
                    if let PrbsKind::Mls { .. } = d.kind
                        && let Some(p) = (PrbsDesign {
                            duration: 0.0,
                            ..d.clone()
                        })
                        .mls_period()
                    {
                        d.duration = p;
                    }
                })
            },
        ),
    ),
    design_number!(FieldId::LOW, "low level", low, Bounds::ANY, ""),
    design_number!(FieldId::HIGH, "high level", high, Bounds::ANY, ""),
    FieldDef::number(
        FieldId::HOLD,
        "hold",
        Number::new(
            |a| Some(a.session.experiment.design.hold),
            |a, v| {
                let ts = a.session.experiment.design.ts;
                let k = (v / ts).round();
                if (v / ts - k).abs() > 1e-9 {
                    return Err(AppError::rejected(format!(
                        "{v} s is not a whole multiple of the sample time {ts} s"
                    )));
                }
                edit_design(a, "hold", |d| d.hold = k * ts)
            },
        )
        .bounds(Bounds::above(0.0))
        .step_of(|a| a.session.experiment.design.ts)
        .prec(3)
        .unit("s"),
    ),
    design_number!(
        FieldId::DURATION,
        "duration",
        duration,
        Bounds::at_least(0.0),
        "s"
    ),
    design_number!(
        FieldId::WARMUP,
        "warm-up",
        warmup,
        Bounds::at_least(0.0),
        "s"
    ),
    design_number!(
        FieldId::WARMUP_LEVEL,
        "warm-up level",
        warmup_level,
        Bounds::ANY,
        ""
    ),
    FieldDef::number(
        FieldId::SEED_OR_REGISTER,
        "seed",
        Number::new(
            |a| {
                Some(match a.session.experiment.design.kind {
                    PrbsKind::Random { seed } => seed as f64,
                    PrbsKind::Mls { register_length } => register_length as f64,
                })
            },
            |a, v| {
                edit_design(a, "register_length", |d| match &mut d.kind {
                    PrbsKind::Random { seed } => *seed = v as u64,
                    PrbsKind::Mls { register_length } => {
                        *register_length = v as u32;
                        if let Some(p) = d.mls_period() {
                            d.duration = p;
                        }
                    }
                })
            },
        )
        .bounds(Bounds::whole(0.0, 9_007_199_254_740_992.0))
        .prec(0),
    )
    .label_of(|a| match a.session.experiment.design.kind {
        PrbsKind::Random { .. } => "seed",
        PrbsKind::Mls { .. } => "register n",
    }),
    FieldDef::button(FieldId::RUN_EXPERIMENT, "[ Run experiment ]", |a| {
        a.run_experiment();
        Ok(())
    }),
    FieldDef::button(FieldId::IMPORT_CSV, "[ Import CSV… ]", |a| {
        a.prompt = Some(Prompt::new(
            PromptTarget::ImportCsv,
            "import dataset CSV (path):",
            "",
        ));
        Ok(())
    }),
];

impl App {
    /// Use `d` as the experiment's dataset (later steps become stale).
    pub fn set_dataset(&mut self, d: Dataset) {
        self.dataset_view = DatasetView::of(&d);
        self.session.experiment.dataset = Some(d);
        self.session.identification.order_table = None;
        self.session.identification.settings.order = None;
        self.chosen_order = None;
        self.invalidate_from(Step::Identify);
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

    /// Start the experiment job on the current finger and design.
    pub(crate) fn run_experiment(&mut self) {
        if let Some(e) = &self.experiment_view.error {
            self.say(Level::Error, format!("cannot run: {e}"));
            return;
        }
        if !self.may_start(JobKind::Experiment) {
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
        if let Some(cmd) = self.session.finger.plant.clone() {
            self.spawn(JobKind::Experiment, 0, move |ctx| {
                let opts = crate::external::ExternalOptions {
                    step_timeout: super::external_run::STEP_TIMEOUT,
                    echo_stderr: false,
                    ..Default::default()
                };
                let run = crate::session::pipeline::experiment_on_plant(
                    &design,
                    &cmd,
                    &opts,
                    &|| ctx.cancelled(),
                    &mut |done, total| {
                        ctx.progress(
                            done as f64 / total.max(1) as f64,
                            format!("{done}/{total} samples on the plant"),
                        );
                    },
                )?;
                match run {
                    Ok(d) => Ok(JobOutput::Dataset(Box::new(d))),
                    // What was recorded is kept, marked partial (the status line says why).
                    Err(crate::experiment::RunError::Plant {
                        partial: Some(d), ..
                    }) => Ok(JobOutput::Dataset(d)),
                    Err(e) => Err(e.into()),
                }
            });
            return;
        }
        self.spawn(JobKind::Experiment, 0, move |ctx| {
            let mut finger = super::jobs::StopWhenCancelled {
                plant: crate::plant::Finger::new(&def, &sim)?,
                ctx,
            };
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
            )?;
            if ctx.cancelled() {
                return Err(AppError::Cancelled);
            }
            Ok(JobOutput::Dataset(Box::new(d)))
        });
    }

    pub(crate) fn import_csv(&mut self, path: &str) {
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
}
