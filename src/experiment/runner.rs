//! The experiment runner: plays an input sequence into a [`Plant`] and logs a [`Dataset`].
//!
//! Timing (docs/architecture.md §3, zero-order hold): for k = 0 … N−1 the runner measures
//! y_k = y(t_k) (and the plant's extra channels), takes the design's u_k, logs the row
//! (t_k, u_k, y_k, channels), then holds u_k for one sample (`advance(u_k, ts)`), so that y_k
//! never depends on u_k. Times are t_k = t_0 + k·ts with t_0 the plant's time at the start
//! (computed, not accumulated, so they carry no round-off drift). The design's warm-up rows
//! are marked in [`Dataset::warmup`].
//!
//! A plant that fails (an external plant process: late reply, process gone) stops the run with
//! [`RunError::Plant`], which carries the rows recorded so far as a dataset marked partial
//! ([`DatasetMeta::partial`]), so nothing measured is lost.
//!
//! [`replay`] plays the input column of a recorded dataset instead of a design (for
//! `softpid experiment --input-from`): same timing, same warm-up rows.

use thiserror::Error;

use super::dataset::{Channel, Dataset, DatasetError, DatasetMeta};
use super::prbs::{DesignError, PrbsDesign};
use crate::plant::{Plant, PlantError};

/// Errors while running an experiment.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RunError {
    /// The design is invalid.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// The plant failed while advancing from sample `k`.
    #[error("the plant failed at sample {k} (t = {t} s): {source}")]
    Plant {
        /// Sample index.
        k: usize,
        /// Time of the sample in s.
        t: f64,
        /// The plant's error.
        source: PlantError,
        /// The rows recorded before the failure (0..=k), marked partial in their metadata;
        /// `None` when not even one row is valid.
        partial: Option<Box<Dataset>>,
    },
    /// The plant returned a different number of channels than it names.
    #[error("the plant named {named} channels but measured {measured} at sample {k}")]
    ChannelCount {
        /// Channels named by `channel_names`.
        named: usize,
        /// Channels written by `measure`.
        measured: usize,
        /// Sample index.
        k: usize,
    },
    /// The logged data is not a valid dataset (e.g. a non-finite output).
    #[error("the logged data is not a valid dataset: {0}")]
    Dataset(#[from] DatasetError),
}

/// How often the progress callback is called: about this many times per run (and at the end).
pub const PROGRESS_STEPS: usize = 100;

/// Play `u` (one value per sample, held for `ts` s) into `plant` and log the dataset; the first
/// `warmup` rows are marked as warm-up. `progress(done, total)` is called about
/// [`PROGRESS_STEPS`] times and once at the end. `meta` is stored as given.
pub fn play<P: Plant + ?Sized>(
    plant: &mut P,
    u: &[f64],
    ts: f64,
    warmup: usize,
    meta: DatasetMeta,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Dataset, RunError> {
    if !(ts.is_finite() && ts > 0.0) {
        return Err(DatasetError::BadSampleTime(ts).into());
    }
    let n = u.len();
    let mut meta = meta;
    if meta.plant.is_none() {
        meta.plant = plant.provenance();
    }
    // An external plant's declared range goes with its data (a session takes the tighter one).
    if meta.input_range.is_none() && meta.plant.is_some() {
        meta.input_range = plant.input_range();
    }
    let names = plant.channel_names();
    let mut channels: Vec<Channel> = names
        .iter()
        .map(|name| Channel {
            name: name.clone(),
            values: Vec::with_capacity(n),
        })
        .collect();
    let mut y = Vec::with_capacity(n);
    let t0 = plant.time();
    let t: Vec<f64> = (0..n).map(|k| t0 + k as f64 * ts).collect();
    let every = n.div_ceil(PROGRESS_STEPS).max(1);
    let mut buf = Vec::with_capacity(names.len());
    for (k, &uk) in u.iter().enumerate() {
        y.push(plant.measure(&mut buf));
        if buf.len() != channels.len() {
            return Err(RunError::ChannelCount {
                named: channels.len(),
                measured: buf.len(),
                k,
            });
        }
        for (c, v) in channels.iter_mut().zip(&buf) {
            c.values.push(*v);
        }
        if let Err(source) = plant.advance(uk, ts) {
            let kept = k + 1;
            // A run stopped inside the warm-up keeps its rows too, all but the last marked as
            // warm-up (a dataset needs one row after it), and says so.
            let in_warmup = kept <= warmup;
            meta.partial = Some(format!(
                "stopped after {kept} of {n} rows{}: {source}",
                if in_warmup {
                    ", inside the warm-up"
                } else {
                    ""
                }
            ));
            let d = Dataset {
                ts,
                t: t[..kept].to_vec(),
                u: u[..kept].to_vec(),
                y,
                channels,
                warmup: warmup.min(kept - 1),
                meta,
            };
            let partial = d.validate().is_ok().then(|| Box::new(d));
            return Err(RunError::Plant {
                k,
                t: t[k],
                source,
                partial,
            });
        }
        if (k + 1) % every == 0 && k + 1 < n {
            progress(k + 1, n);
        }
    }
    progress(n, n);
    let d = Dataset {
        ts,
        t,
        u: u.to_vec(),
        y,
        channels,
        warmup,
        meta,
    };
    d.validate()?;
    Ok(d)
}

/// Run `design` on `plant`; `finger` names the plant for the metadata.
///
/// ```
/// use softpid::experiment::{PrbsDesign, run_design};
/// use softpid::plant::{Plant, PlantError};
///
/// /// y_{k+1} = 0.9·y_k + 0.1·u_k: a first-order lag.
/// struct Lag { y: f64, t: f64 }
/// impl Plant for Lag {
///     fn channel_names(&self) -> Vec<String> { vec![] }
///     fn measure(&mut self, ch: &mut Vec<f64>) -> f64 { ch.clear(); self.y }
///     fn advance(&mut self, u: f64, ts: f64) -> Result<(), PlantError> {
///         self.y = 0.9 * self.y + 0.1 * u;
///         self.t += ts;
///         Ok(())
///     }
///     fn time(&self) -> f64 { self.t }
/// }
///
/// let d = run_design(&mut Lag { y: 0.0, t: 0.0 }, &PrbsDesign::default(), Some("lag")).unwrap();
/// assert_eq!((d.len(), d.warmup), (1050, 250));
/// assert_eq!(d.y[0], 0.0); // y_0 is measured before u_0 acts
/// assert_eq!(d.y[1], 0.1 * 27.5);
/// assert_eq!(d.meta.seed, Some(1));
/// ```
pub fn run_design<P: Plant + ?Sized>(
    plant: &mut P,
    design: &PrbsDesign,
    finger: Option<&str>,
) -> Result<Dataset, RunError> {
    run_design_with_progress(plant, design, finger, &mut |_, _| {})
}

/// [`run_design`] with a progress callback `progress(done, total)` (see [`play`]).
pub fn run_design_with_progress<P: Plant + ?Sized>(
    plant: &mut P,
    design: &PrbsDesign,
    finger: Option<&str>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Dataset, RunError> {
    design.check_range(plant.input_range())?;
    let u = design.samples()?;
    let warmup = design.warmup_samples()?;
    let meta = DatasetMeta {
        source: "experiment".to_string(),
        finger: finger.map(str::to_string),
        seed: design.seed(),
        design: Some(design.describe()),
        ..DatasetMeta::default()
    };
    play(plant, &u, design.ts, warmup, meta, progress)
}

/// Play the input column of `recorded` into `plant` at its sample time, with its warm-up rows.
/// The metadata says which recording was replayed; `finger` names the plant.
pub fn replay<P: Plant + ?Sized>(
    plant: &mut P,
    recorded: &Dataset,
    finger: Option<&str>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Dataset, RunError> {
    recorded.validate()?;
    let source = if recorded.meta.source.is_empty() {
        "a recorded dataset".to_string()
    } else {
        recorded.meta.source.clone()
    };
    let meta = DatasetMeta {
        source: "experiment".to_string(),
        finger: finger.map(str::to_string),
        seed: recorded.meta.seed,
        design: Some(format!("replay of the input of {source}")),
        ..DatasetMeta::default()
    };
    play(
        plant,
        &recorded.u,
        recorded.ts,
        recorded.warmup,
        meta,
        progress,
    )
}
