//! The Identify step: the ARX/ARMAX order table over a range of orders (AIC, BIC, fit RMSE
//! in cm on estimation and fresh data, over PRBS trials), the recommended order, and
//! choosing a row's model.
//!
//! Trials: trial 0 is the session's dataset; for a generated dataset, trials 1… rerun the
//! same design with seeds seed+1, seed+2, … on the session's finger (an imported dataset has
//! one trial). Rows: estimation on the first `estimation_fraction` of the rows after the
//! warm-up, validation (fresh data) on the rest. The chosen model is the selected order refit
//! on trial 0 by the exact likelihood, as `softpid identify` reports it.
//!
//! List of the step: the fields, then one row per order.

use super::fields::{Bounds, Choice, FieldDef, FieldId, Number};
use super::{App, AppError, JobKind, JobOutput, Level, Step};
use crate::experiment::Dataset;
use crate::ident::order_table::{self, NcMode, TableSpec};
use crate::ident::{MAX_ORDER, Model, Structure};
use crate::session::IdentSettings;
use crate::session::pipeline::{refit, sanitise_table};

impl FieldId {
    /// ARX or ARMAX.
    pub const STRUCTURE: FieldId = FieldId::new("identify.structure");
    /// Smallest order of the table.
    pub const MIN_ORDER: FieldId = FieldId::new("identify.min_order");
    /// Largest order of the table.
    pub const MAX_ORDER: FieldId = FieldId::new("identify.max_order");
    /// nc rule.
    pub const NC_MODE: FieldId = FieldId::new("identify.nc_mode");
    /// Trials (PRBS seeds) per order.
    pub const TRIALS: FieldId = FieldId::new("identify.trials");
    /// Remove the means.
    pub const DETREND: FieldId = FieldId::new("identify.detrend");
    /// Fraction of the record for estimation.
    pub const EST_FRACTION: FieldId = FieldId::new("identify.estimation_fraction");
    /// Button: run the order table.
    pub const RUN_IDENTIFY: FieldId = FieldId::new("identify.run");
}

/// Change the identification settings: the table and everything after it are stale.
fn edit_settings(app: &mut App, edit: impl FnOnce(&mut IdentSettings)) -> Result<(), AppError> {
    edit(&mut app.session.identification.settings);
    app.invalidate_from(Step::Identify);
    Ok(())
}

/// A count from 1 to `max`, stepped by one.
const fn counter(
    id: FieldId,
    label: &'static str,
    get: fn(&App) -> Option<f64>,
    set: fn(&mut App, f64) -> Result<(), AppError>,
    max: f64,
) -> FieldDef {
    FieldDef::number(
        id,
        label,
        Number::new(get, set)
            .bounds(Bounds::whole(1.0, max))
            .linear(1.0, 1.0)
            .prec(0),
    )
}

/// One end of the table's order range; the other end follows when they would cross.
macro_rules! order_bound {
    ($id:expr, $label:expr, $this:ident, $other:ident, $follow:ident) => {
        counter(
            $id,
            $label,
            |a| Some(a.session.identification.settings.$this as f64),
            |a, v| {
                edit_settings(a, |st| {
                    st.$this = v as usize;
                    st.$other = st.$other.$follow(st.$this);
                })
            },
            MAX_ORDER as f64,
        )
    };
}

/// The Identify step's fields.
pub(super) static FIELDS: &[FieldDef] = &[
    FieldDef::choice(
        FieldId::STRUCTURE,
        "structure",
        Choice::new(
            |_| {
                Structure::ALL
                    .iter()
                    .map(|s| s.name().to_string())
                    .collect()
            },
            |a| {
                let s = a.session.identification.settings.structure;
                Structure::ALL.iter().position(|x| *x == s).unwrap_or(0)
            },
            |a, i| edit_settings(a, |st| st.structure = Structure::ALL[i % 2]),
        ),
    ),
    order_bound!(FieldId::MIN_ORDER, "min order", min_order, max_order, max),
    order_bound!(FieldId::MAX_ORDER, "max order", max_order, min_order, min),
    FieldDef::choice(
        FieldId::NC_MODE,
        "ARMAX nc",
        Choice::new(
            |_| NcMode::ALL.iter().map(|m| m.name().to_string()).collect(),
            |a| {
                let m = a.session.identification.settings.nc_mode;
                NcMode::ALL.iter().position(|x| *x == m).unwrap_or(0)
            },
            |a, i| edit_settings(a, |st| st.nc_mode = NcMode::ALL[i % 2]),
        ),
    ),
    counter(
        FieldId::TRIALS,
        "trials",
        |a| Some(a.session.identification.settings.trials as f64),
        |a, v| edit_settings(a, |st| st.trials = v as usize),
        32.0,
    ),
    FieldDef::toggle(
        FieldId::DETREND,
        "detrend",
        |a| a.session.identification.settings.detrend,
        |a, on| edit_settings(a, |st| st.detrend = on),
    ),
    FieldDef::number(
        FieldId::EST_FRACTION,
        "estimation part",
        Number::new(
            |a| Some(a.session.identification.settings.estimation_fraction),
            |a, v| edit_settings(a, |st| st.estimation_fraction = v),
        )
        .bounds(Bounds::within(0.1, 1.0))
        .linear(0.05, 0.1)
        .quantum(0.01),
    ),
    FieldDef::button(FieldId::RUN_IDENTIFY, "[ Run identification ]", |a| {
        a.run_identify();
        Ok(())
    }),
];

impl App {
    fn table_spec(&self, ds: &Dataset) -> TableSpec {
        crate::session::pipeline::table_spec(&self.session, ds)
    }

    /// Start the order-table job (then the exact refit of the recommended order).
    pub(crate) fn run_identify(&mut self) {
        let Some(ds) = self.session.experiment.dataset.clone() else {
            self.say(Level::Error, "no dataset yet: run the experiment in step 2");
            return;
        };
        let st = self.session.identification.settings.clone();
        if st.min_order < 1 || st.max_order < st.min_order {
            self.say(Level::Error, "orders: need 1 ≤ min ≤ max");
            return;
        }
        if !self.may_start(JobKind::Identify) {
            return;
        }
        let spec = self.table_spec(&ds);
        let snapshot = self.session.clone();
        let chosen = st.order;
        self.spawn(JobKind::Identify, 0, move |ctx| {
            ctx.progress(0.0, format!("{} trial(s)", st.trials.max(1)));
            // A cancel stops the extra trials' experiments too, not only the UI.
            let trials =
                crate::session::pipeline::trial_datasets_until(&snapshot, &|| ctx.cancelled())?;
            let progress = |p: order_table::Progress| {
                ctx.progress(
                    0.95 * p.done as f64 / p.total.max(1) as f64,
                    format!(
                        "fitted {}/{} (n = {}, trial {})",
                        p.done, p.total, p.n, p.trial
                    ),
                );
            };
            let mut table = order_table::order_table(&spec, &trials, &progress)?;
            let n = match chosen.filter(|n| table.row(*n).is_some()) {
                Some(n) => n,
                None => table
                    .recommended
                    .as_ref()
                    .map(|r| r.n)
                    .ok_or(AppError::rejected("no order could be fitted"))?,
            };
            ctx.progress(0.97, format!("refitting n = {n} (exact likelihood)"));
            let model = refit(&spec, n, table.nk, &ds)?;
            sanitise_table(&mut table);
            Ok(JobOutput::Table(Box::new(table), n, Box::new(model)))
        });
    }

    /// Choose the model of table row `n` (refit in the background).
    pub(crate) fn choose_order(&mut self, n: usize) {
        self.session.identification.settings.order = Some(n);
        let (Some(ds), Some(t)) = (
            self.session.experiment.dataset.clone(),
            &self.session.identification.order_table,
        ) else {
            return;
        };
        let spec = self.table_spec(&ds);
        let nk = t.nk;
        self.spawn(JobKind::Identify, 0, move |ctx| {
            ctx.progress(0.2, format!("refitting n = {n} (exact likelihood)"));
            let m = refit(&spec, n, nk, &ds)?;
            Ok(JobOutput::Model(n, Box::new(m)))
        });
    }

    /// A model for the design: into the session, Tune and Validate refreshed.
    pub(crate) fn model_chosen(&mut self, n: usize, m: Model) {
        self.chosen_order = Some(n);
        self.use_model(m);
        self.refresh_validate();
        self.complete(Step::Identify);
        self.say(Level::Info, format!("model of order {n} chosen"));
    }

    /// Index of the first table row in the Identify list.
    pub fn identify_rows_start(&self) -> usize {
        self.field_count(Step::Identify)
    }

    /// Enter on order-table row `i`: choose its model.
    pub(crate) fn activate_order_row(&mut self, i: usize) {
        let n = self
            .session
            .identification
            .order_table
            .as_ref()
            .and_then(|t| t.rows.get(i))
            .map(|r| r.n);
        if let Some(n) = n {
            self.choose_order(n);
        }
    }
}
