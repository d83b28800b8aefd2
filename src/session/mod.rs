//! Sessions: the user's whole work in one serde struct, saved as one JSON file.
//!
//! A [`Session`] holds every step's inputs and results (docs/architecture.md §2): the finger definition
//! (an inline copy plus the path it came from) and its simulation settings, the experiment
//! design and seed with the dataset (generated or imported, inline), the identification
//! settings with the order table and the chosen model, the controller settings with the
//! tuning method, the gains and the loop analysis, the plant verification (the candidate
//! table on the finger and which controller was adopted, and why), the closed-loop simulation on the finger
//! (settings, the controller's and the baseline's traces and metrics, the robustness sweep),
//! the optimiser's trade-off curve and the files exported from the session (so a reopened
//! session shows them), notes, timestamps and the softpid version that wrote the file.
//!
//! File format (schema version [`SCHEMA_VERSION`]):
//!
//! * JSON, `"format": "softpid-session"`, `"schema_version": 3`, keys in the declaration
//!   order of the structs (no hash maps), so files diff cleanly and a second save of a
//!   loaded file is byte-identical;
//! * floats round-trip exactly (shortest representation on write, serde_json's correctly
//!   rounded `float_roundtrip` reader, [`json`]); duplicate keys are an error; NaN and ±∞
//!   are never written: [`Session::save`] validates first, and values that can be infinite
//!   or absent (margins, error constants) are `Option`s, written as `null`;
//! * units as everywhere in softpid: `ts` and times in s, `u` in actuation units, `y` = ΔR in
//!   cm, frequencies in rad/s, polynomials in q⁻¹.
//!
//! Sections added by later schema revisions are `#[serde(default)]`, so a file written
//! before a section existed still loads (the section is empty). Unknown fields — from a newer
//! softpid — are dropped with a [`Warning`] naming their JSON path; a file whose
//! `schema_version` is newer than [`SCHEMA_VERSION`] is refused. Older versions are
//! migrated on load ([`migrate`]).
//!
//! * [`store`] — atomic save (temp file, fsync, rename, `NAME.json.bak`), validated load,
//!   [`Autosave`].
//! * [`validate`] — every field checked, errors carry the JSON path
//!   (`experiment.design.hold: expected a positive number, found -1`).
//! * [`finite`] — the generic check that no number anywhere in a session is NaN or ±∞.
//! * [`json`] — the JSON reader: serde_json (`float_roundtrip`) plus one validating pass
//!   (duplicate keys rejected, nesting capped).
//! * [`migrate`] — schema migrations (v0 → v1 → v2 → v3).
//! * [`pipeline`] — re-run a session's steps from its settings and seeds (reproducibility,
//!   the example session).
//! * [`plausibility`] — the finger work of each step, for the warnings before long work.

use serde::{Deserialize, Serialize};

use crate::control::PidConfig;
use crate::control::design::Design;
use crate::experiment::{Dataset, PrbsDesign};
use crate::ident::order_table::{NcMode, OrderTable};
use crate::ident::{Model, Structure};
use crate::plant::{FingerDef, SimSettings};
use crate::sim::{Evaluation, RunMetrics, Scenario};

mod error;
pub mod finite;
pub mod json;
pub mod migrate;
pub mod pipeline;
pub mod plausibility;
pub mod store;
pub mod validate;

pub use error::{SessionError, Warning, escape_controls};
pub use store::{Autosave, DEFAULT_DIR, MAX_FILE_BYTES};

/// The value of the `format` field of every session file.
pub const FORMAT: &str = "softpid-session";

/// The schema version this softpid writes (and the newest it reads).
pub const SCHEMA_VERSION: u32 = 3;

/// The softpid version compiled into this binary (written to `softpid_version`).
pub const SOFTPID_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The user's whole work: every step's inputs and results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Session {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`SCHEMA_VERSION`] in memory (older files are migrated on load).
    pub schema_version: u32,
    /// The softpid version that last modified the session.
    pub softpid_version: String,
    /// Session name (also the default file stem in `sessions/`).
    pub name: String,
    /// Free-form notes of the user.
    #[serde(default)]
    pub notes: String,
    /// Creation and modification times.
    #[serde(default)]
    pub timestamps: Timestamps,
    /// The finger and how it is simulated.
    pub finger: FingerStep,
    /// The excitation experiment and its dataset.
    pub experiment: ExperimentStep,
    /// Identification settings and results.
    #[serde(default)]
    pub identification: IdentStep,
    /// Controller settings and the tuned controller.
    #[serde(default)]
    pub controller: ControllerStep,
    /// The plant verification: the candidate table and which controller was adopted
    /// (schema version 2).
    #[serde(default)]
    pub verification: VerificationStep,
    /// The closed loop on the nonlinear finger: settings and results.
    #[serde(default)]
    pub simulation: SimulationStep,
    /// What was exported from the session as it is (written only when something was).
    #[serde(default, skip_serializing_if = "ReportStep::is_empty")]
    pub report: ReportStep,
}

/// Creation and modification times, RFC 3339 in UTC (`2026-12-12T09:30:00Z`); `None` in
/// generated files that must be reproducible (the example session).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Timestamps {
    /// When the session was created.
    pub created: Option<String>,
    /// When the session was last modified ([`Session::touch`]).
    pub modified: Option<String>,
}

/// The finger step: the definition used (inline) and the simulation settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FingerStep {
    /// The file the definition was loaded from (`assets/fingers/somo-finger.toml`), or
    /// `None` for the built-in default. The inline copy is what the session uses.
    pub source: Option<String>,
    /// The finger definition (same fields as the TOML file).
    pub definition: FingerDef,
    /// Integration settings of the finger simulation.
    pub sim: SimSettings,
    /// An external plant process the experiment and the simulation run on instead of this
    /// finger: its command line (the `exec:` plant of docs/architecture.md §3.11); `None`: this
    /// finger, simulated. The definition stays the simulated model (the plant verification's
    /// candidates qualify on it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<String>,
    /// Where the definition's input range (`actuation.u_min/u_max`) comes from (schema 3).
    #[serde(default, skip_serializing_if = "RangeSource::is_finger")]
    pub range_source: RangeSource,
    /// The nominal definition the calibration started from, once the twin is calibrated
    /// (`definition` is then the calibrated one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal: Option<FingerDef>,
    /// The calibration the twin comes from (`session::pipeline::calibrate_finger`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<CalibrationRecord>,
}

/// A calibration of the twin: the fit, from which data, and its held-out fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationRecord {
    /// The data's provenance in words (the plant, the files and their hashes).
    pub data: String,
    /// The fitted parameters, their uncertainty and the fit.
    pub result: crate::sim::calibrate::Calibration,
    /// NRMSE fit on held-out data, %.
    pub held_out_fit: Option<f64>,
}

impl CalibrationRecord {
    /// "twin: calibrated from <data> (fit 99.2 %, held out 99.0 %)".
    pub fn summary(&self) -> String {
        format!(
            "twin: calibrated from {} (fit {})",
            self.data,
            self.result.fit_text(self.held_out_fit, 1)
        )
    }
}

/// Where the session's input range comes from; the range itself is the finger definition's
/// `[actuation] u_min/u_max`, the one fact every step honours (docs/architecture.md §3.12).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RangeSource {
    /// The finger definition.
    #[default]
    Finger,
    /// An external plant declared a range that differs from the finger's: the tighter of the
    /// two is the session's.
    Plant {
        /// The plant's name, as its hello gives it.
        plant: String,
        /// The range the plant declared.
        declared: (f64, f64),
        /// The finger's own range before (`None`: it had none).
        finger: Option<(f64, f64)>,
    },
    /// A session written before input ranges existed (schema 2): the default finger's range
    /// was given on load.
    Migrated,
}

impl RangeSource {
    /// The range is the finger definition's own.
    pub fn is_finger(&self) -> bool {
        *self == RangeSource::Finger
    }
}

impl FingerStep {
    /// The session's input range and where it comes from, in words: "input range 0–40 (the
    /// finger definition)", "input range 0–35: the plant `…` declares 0–35, tighter than the
    /// finger's 0–40", or "no input range: the controller is not limited".
    pub fn range_words(&self) -> String {
        use crate::sim::reach::range_text;
        let Some(r) = self.definition.input_range() else {
            return "no input range (the finger sets no actuation.u_min/u_max): the controller is not limited".into();
        };
        match &self.range_source {
            RangeSource::Finger => format!("input range {} (the finger definition)", range_text(r)),
            RangeSource::Plant {
                plant,
                declared,
                finger,
            } => match finger {
                Some(_) if r != *declared => format!(
                    "input range {}: the finger's, tighter than the {} the plant `{plant}` declares",
                    range_text(r),
                    range_text(*declared)
                ),
                Some(f) => format!(
                    "input range {}: the plant `{plant}` declares it, tighter than the finger's {}",
                    range_text(r),
                    range_text(*f)
                ),
                None => format!(
                    "input range {}: the plant `{plant}` declares it (the finger sets none)",
                    range_text(r)
                ),
            },
            RangeSource::Migrated => format!(
                "input range {}: the default finger's, given to this session written before input ranges",
                range_text(r)
            ),
        }
    }

    /// Take an external plant's declared input range: when it differs from the definition's,
    /// the tighter of the two (their intersection; the declared one when they do not overlap
    /// or the finger has none) becomes the definition's range and [`RangeSource::Plant`]
    /// records why. Returns whether the range changed.
    pub fn take_plant_range(&mut self, plant: &str, declared: (f64, f64)) -> bool {
        let finger = self.definition.input_range();
        let tighter = FingerDef::tighter_range(finger, declared);
        if finger == Some(tighter) && finger == Some(declared) {
            return false;
        }
        let changed = finger != Some(tighter);
        self.definition.actuation.u_min = Some(tighter.0);
        self.definition.actuation.u_max = Some(tighter.1);
        self.range_source = RangeSource::Plant {
            plant: plant.to_string(),
            declared,
            finger,
        };
        changed
    }
}

/// Where the experiment's dataset comes from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum DataSource {
    /// Simulated on the session's finger with the session's design (reproducible).
    Generated,
    /// Measured on an external plant process (docs/architecture.md §3.11): `plant` is its
    /// provenance (name, command, whether a rerun reproduces it); kept inline, not re-run.
    External {
        /// The plant's provenance.
        plant: String,
    },
    /// Imported from a file (kept inline; cannot be re-run).
    Imported {
        /// The file as given.
        path: String,
        /// The file was logged with the input held before the sample (`--held-before`).
        held_before: bool,
    },
}

/// The experiment step: the PRBS design (with its seed) and the logged dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentStep {
    /// Where the dataset comes from.
    pub source: DataSource,
    /// The excitation design (the seed is inside `kind`).
    pub design: PrbsDesign,
    /// The dataset, once the experiment has run (or a file was imported).
    pub dataset: Option<Dataset>,
}

/// Identification settings: what the order table estimates and which order is chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentSettings {
    /// ARX or ARMAX.
    pub structure: Structure,
    /// How nc follows n in an ARMAX table (nc = n or nc = 1).
    #[serde(default = "default_nc_mode")]
    pub nc_mode: NcMode,
    /// Smallest order n of the table (na = nb = n).
    pub min_order: usize,
    /// Largest order n of the table.
    pub max_order: usize,
    /// Input delay nk in samples; `None`: estimated from the data.
    pub nk: Option<usize>,
    /// Independent experiments in the table: trial 0 is the session's dataset; trials
    /// 1, 2, … re-run the session's random design with PRBS seed + 1, + 2, … on the finger
    /// (only for generated data; imported data always has one trial).
    pub trials: usize,
    /// Remove the estimation means of u and y before estimation.
    pub detrend: bool,
    /// Fraction of the record after the warm-up used for estimation; the rest validates.
    pub estimation_fraction: f64,
    /// The order chosen by the user; `None`: the table's recommendation.
    #[serde(default)]
    pub order: Option<usize>,
}

fn default_nc_mode() -> NcMode {
    NcMode::Equal
}

impl Default for IdentSettings {
    /// The thesis workflow: ARMAX (nc = n) of orders 1–6, delay from the data, one trial,
    /// detrended, 70 % of the record after the warm-up for estimation and 30 % for validation,
    /// the recommended order.
    fn default() -> Self {
        Self {
            structure: Structure::Armax,
            nc_mode: NcMode::Equal,
            min_order: 1,
            max_order: 6,
            nk: None,
            trials: 1,
            detrend: true,
            estimation_fraction: 0.7,
            order: None,
        }
    }
}

/// The identification step.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct IdentStep {
    /// What to estimate.
    pub settings: IdentSettings,
    /// The order table (per-order criteria over the trials, with the recommendation).
    #[serde(default)]
    pub order_table: Option<OrderTable>,
    /// The chosen model: the chosen order refit on trial 0 by the exact likelihood (or a
    /// model loaded by the user).
    pub model: Option<Model>,
}

pub use crate::control::design::{ControllerSettings, TuningMethod};

/// The ultimate point of the P-only loop (kp·G, or kp·Ts/(z−1)·G with the extra integrator).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ultimate {
    /// Ultimate gain ku.
    pub ku: f64,
    /// ωu in rad/s.
    pub wu: f64,
    /// Pu in s; `None` for a crossing at z = 1.
    pub pu: Option<f64>,
}

/// Stability margins of the designed loop; `None` = infinite or absent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MarginsRecord {
    /// Gain margin (factor).
    pub gm: Option<f64>,
    /// Phase-crossover frequency, rad/s.
    pub wpc: Option<f64>,
    /// Phase margin, degrees.
    pub pm: Option<f64>,
    /// Gain-crossover frequency, rad/s.
    pub wgc: Option<f64>,
    /// Peak sensitivity Ms.
    pub ms: Option<f64>,
}

/// The tuned controller and the analysis of its loop L = C·G.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerResult {
    /// The ultimate point the rule used (`None` without a finite one).
    pub ultimate: Option<Ultimate>,
    /// The controller exactly as simulated (gains, ts, discretisation, limits).
    pub pid: PidConfig,
    /// Closed loop stable.
    pub stable: bool,
    /// Number of integrators in L.
    pub loop_type: usize,
    /// Steady-state error to the thesis ramp (0.1 cm/s), cm; `None` if unbounded.
    pub ramp_ess: Option<f64>,
    /// Stability margins.
    pub margins: MarginsRecord,
    /// Closed-loop poles as `[re, im]`.
    pub closed_loop_poles: Vec<[f64; 2]>,
}

impl ControllerResult {
    /// The record of a design ([`crate::control::design::design`]): the controller as
    /// designed and its loop analysis; values that are not finite numbers become `None`.
    pub fn of_design(d: &Design) -> Self {
        let an = &d.loop_design.analysis;
        let fin = |v: Option<f64>| v.filter(|x| x.is_finite());
        Self {
            ultimate: d.ultimate.map(|u| Ultimate {
                ku: u.ku,
                wu: u.wu,
                pu: u.pu,
            }),
            pid: d.config.clone(),
            stable: an.stable,
            loop_type: an.constants.loop_type,
            ramp_ess: fin(d.loop_design.ramp_ess),
            margins: MarginsRecord {
                gm: fin(an.margins.gm),
                wpc: fin(an.margins.wpc),
                pm: fin(an.margins.pm),
                wgc: fin(an.margins.wgc),
                ms: fin(an.margins.ms),
            },
            closed_loop_poles: an
                .poles
                .iter()
                .filter(|p| p.re.is_finite() && p.im.is_finite())
                .map(|p| [p.re, p.im])
                .collect(),
        }
    }
}

/// The controller step.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerStep {
    /// Settings.
    pub settings: ControllerSettings,
    /// The tuned controller, once tuned.
    pub result: Option<ControllerResult>,
    /// The optimiser's trade-off curve on the model, when the app's optimiser computed one
    /// (written only when not empty).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tradeoff: Vec<TradeoffPoint>,
}

/// One point of the optimiser's trade-off curve: the best model ramp RMSE under an Ms bound.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TradeoffPoint {
    /// The bound on the peak sensitivity Ms.
    pub ms_max: f64,
    /// The optimised model ramp RMSE in cm; `None` when no stable gains meet the bound.
    pub ramp_rmse: Option<f64>,
}

/// The Report step: the files exported from the session as it is now (an edit of any step
/// clears the list: those files no longer show this session).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ReportStep {
    /// The files written (report HTML and Markdown, C source), as given.
    #[serde(default)]
    pub exported: Vec<String>,
}

impl ReportStep {
    /// Nothing exported.
    pub fn is_empty(&self) -> bool {
        self.exported.is_empty()
    }
}

/// How the session's controller was chosen from the verification table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdoptionKind {
    /// The recommended candidate (qualified, lowest worst-case ramp RMSE after the first flip).
    Recommended,
    /// A row the user chose (it may not qualify: its verdict says why).
    ChosenByUser,
    /// No candidate qualified: the controller is the tuned design, NOT VERIFIED on the plant.
    NoneQualified,
}

/// Which controller of the verification table the session carries, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Adoption {
    /// How it was chosen.
    pub kind: AdoptionKind,
    /// Index into the table's candidates (`None` with [`AdoptionKind::NoneQualified`]).
    pub candidate: Option<usize>,
    /// The candidate's name (or the tuned design's method when none qualified).
    pub name: String,
    /// The adopted row qualifies on the plant (stable on its model and on the finger, no
    /// hunting, survives the step).
    pub verified: bool,
    /// The verdict in words ("qualifies" or why not).
    pub verdict: String,
}

/// The plant-verification step: the candidate tournament on the finger and the adoption.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct VerificationStep {
    /// The candidate table, once run.
    pub result: Option<crate::sim::Verification>,
    /// The controller the session carries from it (`None`: not adopted yet; the controller
    /// is then the Tune step's own).
    pub adopted: Option<Adoption>,
    /// The session's controller qualified on an external plant
    /// (`session::pipeline::qualify_on_plant`); cleared when the table, the adoption or the
    /// controller changes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub on_plant: Option<crate::external::check::PlantCheck>,
}

/// Settings of the closed-loop check on the finger (the thesis scenario: ramp 0.1 cm/s
/// flipping every 5 s for 30 s from the rest ΔR at u₀, then a 10 s hold and a 0.25 cm step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulationSettings {
    /// Operating input u₀ (the finger starts at rest there; bumpless start).
    pub u0: f64,
    /// (na, nb) of the ARX model of the baseline (ZN PI, type-1 loop); `None`: no baseline.
    pub baseline_arx: Option<(usize, usize)>,
    /// Run the robustness sweep (stiffness, tip mass, friction, noise variations).
    pub robustness: bool,
    /// The verification also tunes the recommended design on the plant (Nelder–Mead on the
    /// worst-case ramp RMSE, `sim::plant_tune`; about 10 s more).
    #[serde(default)]
    pub tune_on_plant: bool,
}

impl Default for SimulationSettings {
    /// u₀ = 27.5 (the PRBS warm-up level), ARX(2,2) baseline, robustness sweep on, no
    /// plant tuning.
    fn default() -> Self {
        Self {
            u0: crate::sim::evaluate::DEFAULT_U0,
            baseline_arx: Some((2, 2)),
            robustness: true,
            tune_on_plant: false,
        }
    }
}

/// The baseline: an ARX model of the session's data with a Ziegler–Nichols PI controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaselineResult {
    /// The ARX model (fitted on the rows after the warm-up of the session's dataset).
    pub model: Model,
    /// Its controller.
    pub pid: PidConfig,
    /// The run on the finger.
    pub evaluation: Evaluation,
}

/// One finger variation of the robustness sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobustnessRow {
    /// Shown name (`stiffness ×0.7`).
    pub name: String,
    /// `(key, TOML value)` overrides of the finger definition.
    pub overrides: Vec<(String, String)>,
    /// The controller's metrics on the varied finger.
    pub metrics: Option<RunMetrics>,
    /// Why the variation could not run (or its metrics are not finite).
    pub error: Option<String>,
}

/// Results of the closed-loop check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulationResult {
    /// Rest ΔR at u₀, cm (where the ramp starts).
    pub rest_delta_r: f64,
    /// Static gain of the finger at u₀, cm per input unit.
    pub static_gain: f64,
    /// The scenario run.
    pub scenario: Scenario,
    /// The session's controller on the finger.
    pub controller: Evaluation,
    /// The baseline on the finger.
    pub baseline: Option<BaselineResult>,
    /// The session's controller on finger variations.
    pub robustness: Vec<RobustnessRow>,
    /// The external plant the controller ran on (its provenance, docs/architecture.md §3.11),
    /// `None`: the session's finger.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<String>,
}

/// The simulation step.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SimulationStep {
    /// Settings.
    pub settings: SimulationSettings,
    /// Results, once run.
    pub result: Option<SimulationResult>,
}

impl Session {
    /// The default thesis scenario on the built-in `somo-finger.toml`: the thesis PRBS
    /// design (seed 1), ARMAX orders 1–6, Ziegler–Nichols PID with the extra integrator.
    /// Inputs only: no step has run yet (see [`pipeline::run_all`]).
    pub fn default_scenario() -> Self {
        Self {
            format: FORMAT.to_string(),
            schema_version: SCHEMA_VERSION,
            softpid_version: SOFTPID_VERSION.to_string(),
            name: "thesis".to_string(),
            notes: String::new(),
            timestamps: Timestamps::default(),
            finger: FingerStep {
                source: Some("assets/fingers/somo-finger.toml".to_string()),
                definition: FingerDef::default_finger(),
                sim: SimSettings::default(),
                plant: None,
                range_source: RangeSource::Finger,
                nominal: None,
                calibration: None,
            },
            experiment: ExperimentStep {
                source: DataSource::Generated,
                design: PrbsDesign::default(),
                dataset: None,
            },
            identification: IdentStep::default(),
            controller: ControllerStep {
                settings: ControllerSettings::for_range(FingerDef::default_finger().input_range()),
                ..ControllerStep::default()
            },
            verification: VerificationStep::default(),
            simulation: SimulationStep::default(),
            report: ReportStep::default(),
        }
    }

    /// Move the session's operating point to the input `u0`: the loops start from the finger
    /// at rest there, and the PRBS runs at u0 ± 2.5 (the thesis design's half-swing) after a
    /// warm-up at u0. Refused when those levels leave the finger's input range.
    pub fn set_operating_input(&mut self, u0: f64) -> Result<(), String> {
        if !u0.is_finite() {
            return Err("the operating input must be a finite number".into());
        }
        let half = 0.5 * (self.experiment.design.high - self.experiment.design.low);
        let mut d = self.experiment.design.clone();
        d.low = u0 - half;
        d.high = u0 + half;
        d.warmup_level = u0;
        d.check_range(self.finger.definition.input_range())
            .map_err(|e| e.to_string())?;
        self.experiment.design = d;
        self.simulation.settings.u0 = u0;
        Ok(())
    }

    /// Mark the session as modified now by this softpid (sets `timestamps.modified`, and
    /// `created` when unset, and `softpid_version`).
    pub fn touch(&mut self) {
        let now = store::now_rfc3339();
        if self.timestamps.created.is_none() {
            self.timestamps.created = Some(now.clone());
        }
        self.timestamps.modified = Some(now);
        self.softpid_version = SOFTPID_VERSION.to_string();
    }

    /// The default file of this session: `sessions/NAME.json` (the name reduced to
    /// letters, digits, `-` and `_`).
    pub fn default_path(&self) -> std::path::PathBuf {
        std::path::Path::new(DEFAULT_DIR).join(format!("{}.json", store::file_stem(&self.name)))
    }

    /// Save atomically to `path` (see [`store::save`]): validated first, written to a
    /// temporary file in the same directory, fsynced and renamed over `path`; the previous
    /// file is kept as `NAME.json.bak`. Refuses to overwrite a file that is not a loadable
    /// session. Parent directories are created.
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<(), SessionError> {
        store::save(self, path.as_ref())
    }

    /// Save to [`Session::default_path`] (creating `sessions/`); returns the path.
    pub fn save_default(&self) -> Result<std::path::PathBuf, SessionError> {
        let p = self.default_path();
        self.save(&p)?;
        Ok(p)
    }

    /// Load, migrate and validate a session file; unknown fields come back as warnings.
    pub fn load(
        path: impl AsRef<std::path::Path>,
    ) -> Result<(Session, Vec<Warning>), SessionError> {
        store::load(path.as_ref())
    }

    /// Parse, migrate and validate a session from JSON text (`file` names it in errors).
    pub fn from_json_str(text: &str, file: &str) -> Result<(Session, Vec<Warning>), SessionError> {
        store::from_json_str(text, file)
    }

    /// The file contents [`Session::save`] writes (pretty JSON, trailing newline), after
    /// validation.
    pub fn to_json_string(&self) -> Result<String, SessionError> {
        store::to_json_string(self)
    }

    /// Check every field (see [`validate`]); the error names the JSON path.
    pub fn validate(&self) -> Result<(), SessionError> {
        validate::session(self, "<in memory>")
    }
}
