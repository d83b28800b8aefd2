//! The whole default pipeline, headless (`softpid run`): PRBS experiment on the finger →
//! ARMAX order table → recommended model and its neighbours, ARX(2,2) for the baseline →
//! candidate controllers → each simulated on the finger (thesis ramp, 10 s hold, 0.25 cm step)
//! → the recommendation, verified on the plant.
//!
//! Defaults (the thesis workflow, DESIGN.md §3): the thesis PRBS design (2.5 s warm-up at 27.5,
//! random binary 25/30, hold 0.1 s, 8 s, seed 1, ts = 0.01 s) on the finger from straight;
//! ARMAX na = nb = nc = n for n = 1…10 on the detrended estimation rows after the warm-up, nk
//! estimated; the recommended order refit by the exact likelihood; its neighbours n ± 1 from
//! the table; ARX(2,2) with the same nk by least squares on the same detrended rows. The loop
//! runs about the operating input 27.5 from the finger at rest there.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::SimError;
use super::candidates::{
    CandidateModels, CandidateResult, NamedModel, default_candidates, evaluate_candidates,
    recommend,
};
use super::evaluate::FingerSetup;
use crate::experiment::{PrbsDesign, run_design};
use crate::ident::order_table::{OrderTable, TableSpec, order_table};
use crate::ident::{ArxSpec, FitOptions, Structure};
use crate::plant::Finger;

/// Options of [`run_pipeline`].
#[derive(Debug, Clone, PartialEq)]
pub struct PipelineOptions {
    /// The PRBS experiment.
    pub design: PrbsDesign,
    /// ARMAX orders of the table.
    pub orders: Vec<usize>,
    /// Remove the estimation means before fitting.
    pub detrend: bool,
    /// (na, nb) of the baseline ARX model.
    pub arx: (usize, usize),
}

impl Default for PipelineOptions {
    fn default() -> Self {
        Self {
            design: PrbsDesign::default(),
            orders: (1..=10).collect(),
            detrend: true,
            arx: (2, 2),
        }
    }
}

/// Everything the pipeline produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PipelineResult {
    /// The order table (rows and recommendation).
    pub table: OrderTable,
    /// The models the candidates were designed on.
    pub models: CandidateModels,
    /// Every candidate with its results on the finger (and on its model).
    pub candidates: Vec<CandidateResult>,
    /// Index of the recommended candidate (`None`: none qualifies).
    pub recommended: Option<usize>,
    /// Designs that could not be made, one sentence each.
    pub skipped: Vec<String>,
    /// Rest ΔR at the operating input, cm.
    pub rest_delta_r: f64,
    /// The finger's static gain there, cm per input unit.
    pub static_gain: f64,
    /// Wall time of each stage in s (experiment, identification, design, simulation).
    pub timings: Vec<(String, f64)>,
}

/// The baseline's ARX model from a fresh run of `opts.design` on `setup`'s finger: ARX(na, nb)
/// of `opts.arx` by least squares on the (detrended, per `opts.detrend`) rows after the
/// warm-up, with delay `nk`, or the delay estimated from the data when `None`.
pub fn baseline_arx(
    setup: &FingerSetup,
    opts: &PipelineOptions,
    nk: Option<usize>,
) -> Result<NamedModel, SimError> {
    let mut finger = Finger::new(&setup.def, &setup.settings)?;
    let data = run_design(&mut finger, &opts.design, Some(&setup.def.name))
        .map_err(|e| SimError::Design(format!("the experiment failed: {e}")))?;
    let ident = |e: crate::ident::IdentError| SimError::Design(format!("identification: {e}"));
    let nk = match nk {
        Some(nk) => nk,
        None => {
            crate::ident::delay::estimate_delay(
                &data,
                &crate::ident::delay::DelayOptions::default(),
            )
            .map_err(ident)?
            .nk
        }
    };
    let model = ArxSpec {
        na: opts.arx.0,
        nb: opts.arx.1,
        nk,
    }
    .fit_with(
        &data,
        &FitOptions {
            detrend: opts.detrend,
            ..FitOptions::default()
        },
    )
    .map_err(ident)?;
    Ok(NamedModel {
        name: format!("ARX({},{})", opts.arx.0, opts.arx.1),
        model,
    })
}

/// Stage names passed to the progress callback.
pub const STAGES: [&str; 4] = ["experiment", "identification", "design", "simulation"];

/// Run the pipeline on `setup`'s finger. `progress(stage, done, total)` reports each stage's
/// start (0 of 1) and the simulation's candidates as they finish.
pub fn run_pipeline(
    setup: &FingerSetup,
    opts: &PipelineOptions,
    progress: &(dyn Fn(&str, usize, usize) + Sync),
) -> Result<PipelineResult, SimError> {
    let mut timings = Vec::new();
    let mut clock = Instant::now();
    let mut lap = |name: &str, timings: &mut Vec<(String, f64)>| {
        timings.push((name.to_string(), clock.elapsed().as_secs_f64()));
        clock = Instant::now();
    };
    progress(STAGES[0], 0, 1);
    let mut finger = Finger::new(&setup.def, &setup.settings)?;
    let data = run_design(&mut finger, &opts.design, Some(&setup.def.name))
        .map_err(|e| SimError::Design(format!("the experiment failed: {e}")))?;
    lap(STAGES[0], &mut timings);

    progress(STAGES[1], 0, 1);
    let ident = |e: crate::ident::IdentError| SimError::Design(format!("identification: {e}"));
    let spec = TableSpec {
        structure: Structure::Armax,
        orders: opts.orders.clone(),
        detrend: opts.detrend,
        ..TableSpec::default()
    };
    let table = order_table(&spec, std::slice::from_ref(&data), &|_| {}).map_err(ident)?;
    let n = table
        .recommended
        .as_ref()
        .map(|r| r.n)
        .ok_or_else(|| SimError::Design("identification: no order could be fitted".into()))?;
    let exact = TableSpec {
        exact: true,
        tolerance: FitOptions::default().tolerance,
        ..spec.clone()
    };
    let rec_model = exact.fit(n, table.nk, &data).map_err(ident)?;
    let neighbours: Vec<NamedModel> = [n.checked_sub(1), Some(n + 1)]
        .into_iter()
        .flatten()
        .filter_map(|k| {
            table.model(k, 0).map(|m| NamedModel {
                name: format!("ARMAX({k})"),
                model: m.clone(),
            })
        })
        .collect();
    let arx = ArxSpec {
        na: opts.arx.0,
        nb: opts.arx.1,
        nk: table.nk,
    }
    .fit_with(
        &data,
        &FitOptions {
            detrend: opts.detrend,
            ..FitOptions::default()
        },
    )
    .map_err(ident)?;
    let models = CandidateModels {
        recommended: NamedModel {
            name: format!("ARMAX({n})"),
            model: rec_model,
        },
        neighbours,
        baseline: Some(NamedModel {
            name: format!("ARX({},{})", opts.arx.0, opts.arx.1),
            model: arx,
        }),
    };
    lap(STAGES[1], &mut timings);

    progress(STAGES[2], 0, 1);
    let (cands, skipped) = default_candidates(&models);
    lap(STAGES[2], &mut timings);

    let scenario = setup.thesis_scenario()?;
    let total = cands.len();
    progress(STAGES[3], 0, total);
    let results = evaluate_candidates(setup, &models, &cands, &scenario, &|d, t| {
        progress(STAGES[3], d, t)
    })?;
    lap(STAGES[3], &mut timings);
    let recommended = recommend(&results);
    Ok(PipelineResult {
        table,
        models,
        candidates: results,
        recommended,
        skipped,
        rest_delta_r: setup.rest_delta_r()?,
        static_gain: setup.static_gain()?,
        timings,
    })
}
