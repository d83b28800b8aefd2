//! The Validate step: the chosen model on fresh data (the rows after the estimation part;
//! the estimation rows when there is no split): fit in %, simulation RMSE in cm, the Bode
//! magnitude (dB) and phase (degrees) against log10 ω (rad/s), and the residual
//! autocorrelation and input–residual cross-correlation with their 99 % bands.

use std::ops::Range;

use super::fields::{FieldDef, FieldId};
use super::{App, Level, Step};
use crate::experiment::Dataset;
use crate::ident::Model;
use crate::ident::validation::{self, Report};

impl FieldId {
    /// Button: accept the model.
    pub const ACCEPT_MODEL: FieldId = FieldId::new("validate.accept");
}

/// The Validate step's fields (none before a model exists).
pub(super) static FIELDS: &[FieldDef] =
    &[
        FieldDef::button(FieldId::ACCEPT_MODEL, "[ Accept model ]", |a| {
            a.complete(Step::Validate);
            a.step = Step::Tune;
            a.say(Level::Info, "model accepted");
            Ok(())
        })
        .visible_if(|a| a.session.identification.model.is_some()),
    ];

/// The Validate step's view of the chosen model.
#[derive(Debug, Clone, Default)]
pub struct ValidateView {
    /// The validation report on fresh data (or on the estimation rows without a split).
    pub report: Option<Report>,
    /// The rows are fresh data (not used for estimation).
    pub fresh: bool,
    /// Bode magnitude (log10 ω in rad/s, dB).
    pub mag: Vec<(f64, f64)>,
    /// Bode phase (log10 ω, degrees).
    pub phase: Vec<(f64, f64)>,
    /// Residual autocorrelation (lag, value).
    pub acf: Vec<(f64, f64)>,
    /// Input–residual cross-correlation (lag, value).
    pub ccf: Vec<(f64, f64)>,
    /// Why validation failed.
    pub error: Option<String>,
}

/// Estimation and validation rows of `ds` for an estimation fraction (the session
/// pipeline's split, so the app and `softpid run` agree).
pub fn split_rows(ds: &Dataset, fraction: f64) -> (Range<usize>, Option<Range<usize>>) {
    crate::session::pipeline::split_rows(ds.len(), ds.warmup, fraction)
}

impl ValidateView {
    /// Validate `m` on `ds` with the session's split.
    pub fn compute(m: &Model, ds: &Dataset, fraction: f64) -> Self {
        let (est, val) = split_rows(ds, fraction);
        let fresh = val.is_some();
        let range = val.unwrap_or(est);
        match validation::validate(m, ds, range) {
            Ok(r) => {
                let f = &r.frequency;
                let lw = |w: f64| w.max(1e-12).log10();
                let mag =
                    f.w.iter()
                        .zip(&f.mag_db)
                        .filter(|(_, v)| v.is_finite())
                        .map(|(w, v)| (lw(*w), *v))
                        .collect();
                let phase =
                    f.w.iter()
                        .zip(&f.phase_deg)
                        .filter(|(_, v)| v.is_finite())
                        .map(|(w, v)| (lw(*w), *v))
                        .collect();
                let corr = |c: &validation::Correlation| {
                    c.lags
                        .iter()
                        .zip(&c.values)
                        .map(|(l, v)| (*l as f64, *v))
                        .collect()
                };
                ValidateView {
                    mag,
                    phase,
                    acf: corr(&r.acf),
                    ccf: corr(&r.ccf),
                    report: Some(r),
                    fresh,
                    error: None,
                }
            }
            Err(e) => ValidateView {
                error: Some(e.to_string()),
                ..ValidateView::default()
            },
        }
    }
}

impl App {
    /// Recompute the validation view of the session's model.
    pub(crate) fn refresh_validate(&mut self) {
        self.validate_view = match (
            &self.session.identification.model,
            &self.session.experiment.dataset,
        ) {
            (Some(m), Some(ds)) => Some(ValidateView::compute(
                m,
                ds,
                self.session.identification.settings.estimation_fraction,
            )),
            _ => None,
        };
    }
}
