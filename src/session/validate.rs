//! Validation of every field of a [`Session`], with the JSON path of the first bad one.
//!
//! Field-level checks come first (so the message names the exact field, e.g.
//! `experiment.design.hold: expected a positive number, found -1`), then the domain
//! validators of each layer ([`FingerDef::validate`], [`PrbsDesign::validate`],
//! [`Dataset::validate`], [`Model::validate`], [`PidConfig::validate`]) for the constraints
//! between fields, their errors mapped to paths. Sizes are capped so a hostile file cannot
//! make a later step allocate without bound.

use super::{
    ControllerResult, ControllerSettings, DataSource, FORMAT, IdentSettings, SCHEMA_VERSION,
    Session, SessionError, TuningMethod,
};
use crate::control::{AntiWindup, ControlError, Derivative, PidConfig};
use crate::experiment::{Dataset, DatasetError, PrbsDesign, PrbsKind};
use crate::ident::order_table::OrderTable;
use crate::ident::{Model, ModelError};
use crate::plant::{FingerDef, FingerError, SimSettings};

/// Largest identification order accepted (na, nb, nc).
pub const MAX_ORDER: usize = 50;
/// Largest input delay accepted, samples.
pub const MAX_DELAY: usize = 10_000;
/// Largest number of identification trials per order.
pub const MAX_TRIALS: usize = 1_000;
/// Longest name, notes or path, in bytes.
pub const MAX_TEXT: usize = 1 << 20;
/// Most points of the optimiser's trade-off curve, and most exported files recorded.
pub const MAX_LIST: usize = 1_000;

/// The checker: the file name for messages.
struct Check<'a> {
    file: &'a str,
}

type R = Result<(), SessionError>;

impl Check<'_> {
    fn err(&self, path: impl Into<String>, msg: impl Into<String>) -> SessionError {
        SessionError::Field {
            file: self.file.to_string(),
            path: path.into(),
            msg: msg.into(),
        }
    }

    fn finite(&self, path: &str, v: f64) -> R {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.err(path, format!("expected a finite number, found {v}")))
        }
    }

    fn positive(&self, path: &str, v: f64) -> R {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.err(path, format!("expected a positive number, found {v}")))
        }
    }

    fn nonneg(&self, path: &str, v: f64) -> R {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.err(path, format!("expected a number ≥ 0, found {v}")))
        }
    }

    fn opt_positive(&self, path: &str, v: Option<f64>) -> R {
        v.map_or(Ok(()), |v| self.positive(path, v))
    }

    fn opt_finite(&self, path: &str, v: Option<f64>) -> R {
        v.map_or(Ok(()), |v| self.finite(path, v))
    }

    fn text(&self, path: &str, s: &str) -> R {
        if s.len() > MAX_TEXT {
            Err(self.err(
                path,
                format!(
                    "text of {} bytes is longer than the {MAX_TEXT} allowed",
                    s.len()
                ),
            ))
        } else {
            Ok(())
        }
    }

    fn timestamp(&self, path: &str, s: &Option<String>) -> R {
        let Some(s) = s else { return Ok(()) };
        let b = s.as_bytes();
        let digits =
            |r: std::ops::Range<usize>| r.clone().all(|i| b.get(i).is_some_and(u8::is_ascii_digit));
        let ok = b.len() >= 20
            && b.len() <= 40
            && digits(0..4)
            && b[4] == b'-'
            && digits(5..7)
            && b[7] == b'-'
            && digits(8..10)
            && b[10] == b'T'
            && digits(11..13)
            && b[13] == b':'
            && digits(14..16)
            && b[16] == b':'
            && digits(17..19);
        if ok {
            Ok(())
        } else {
            Err(self.err(
                path,
                format!("expected an RFC 3339 time such as \"2026-12-12T09:30:00Z\", found {s:?}"),
            ))
        }
    }
}

/// Validate a whole session; `file` names it in errors.
pub fn session(s: &Session, file: &str) -> Result<(), SessionError> {
    let c = Check { file };
    if s.format != FORMAT {
        return Err(c.err(
            "format",
            format!("expected \"{FORMAT}\", found {:?}", s.format),
        ));
    }
    if s.schema_version != SCHEMA_VERSION {
        return Err(c.err(
            "schema_version",
            format!("expected {SCHEMA_VERSION}, found {}", s.schema_version),
        ));
    }
    c.text("softpid_version", &s.softpid_version)?;
    if s.name.trim().is_empty() {
        return Err(c.err("name", "must not be empty"));
    }
    c.text("name", &s.name)?;
    c.text("notes", &s.notes)?;
    c.timestamp("timestamps.created", &s.timestamps.created)?;
    c.timestamp("timestamps.modified", &s.timestamps.modified)?;
    if let Some(src) = &s.finger.source {
        c.text("finger.source", src)?;
    }
    finger(&c, "finger.definition", &s.finger.definition)?;
    sim_settings(&c, "finger.sim", &s.finger.sim)?;
    if let DataSource::Imported { path, .. } = &s.experiment.source {
        c.text("experiment.source.path", path)?;
    }
    if let DataSource::External { plant } = &s.experiment.source {
        c.text("experiment.source.plant", plant)?;
    }
    if let Some(cmd) = &s.finger.plant {
        c.text("finger.plant", cmd)?;
    }
    design(&c, "experiment.design", &s.experiment.design)?;
    if let Some(d) = &s.experiment.dataset {
        dataset(&c, "experiment.dataset", d)?;
    }
    ident_settings(&c, "identification.settings", &s.identification.settings)?;
    if let Some(t) = &s.identification.order_table {
        order_table(&c, "identification.order_table", t)?;
    }
    if let Some(m) = &s.identification.model {
        model(&c, "identification.model", m)?;
    }
    controller_settings(&c, "controller.settings", &s.controller.settings)?;
    if let Some(r) = &s.controller.result {
        controller_result(&c, "controller.result", r)?;
    }
    tradeoff(&c, "controller.tradeoff", &s.controller.tradeoff)?;
    simulation(&c, "simulation", &s.simulation)?;
    let exported = &s.report.exported;
    if exported.len() > MAX_LIST {
        return Err(c.err(
            "report.exported",
            format!("{} files, more than the {MAX_LIST} allowed", exported.len()),
        ));
    }
    for (i, f) in exported.iter().enumerate() {
        c.text(&format!("report.exported[{i}]"), f)?;
    }
    // Every other number (result tables, traces): finite, so the file can be read back.
    super::finite::check(s).map_err(|e| c.err(e.path, e.msg))
}

fn finger(c: &Check<'_>, at: &str, f: &FingerDef) -> R {
    if f.links.count > 1000 {
        return Err(c.err(
            format!("{at}.links.count"),
            format!("expected at most 1000 links, found {}", f.links.count),
        ));
    }
    f.validate("").map_err(|e| match e {
        FingerError::Field { field, msg, .. } => c.err(format!("{at}.{field}"), msg),
        other => c.err(at, other.to_string()),
    })
}

fn sim_settings(c: &Check<'_>, at: &str, s: &SimSettings) -> R {
    c.positive(&format!("{at}.max_step"), s.max_step)?;
    c.nonneg(&format!("{at}.start_duration"), s.start_duration)?;
    c.positive(&format!("{at}.start_step"), s.start_step)?;
    c.opt_positive(&format!("{at}.mode_phase"), s.mode_phase)?;
    s.validate().map_err(|e| match e {
        FingerError::Field { field, msg, .. } => c.err(format!("{at}.{field}"), msg),
        other => c.err(at, other.to_string()),
    })
}

fn design(c: &Check<'_>, at: &str, d: &PrbsDesign) -> R {
    c.finite(&format!("{at}.low"), d.low)?;
    c.finite(&format!("{at}.high"), d.high)?;
    c.positive(&format!("{at}.hold"), d.hold)?;
    c.positive(&format!("{at}.duration"), d.duration)?;
    c.nonneg(&format!("{at}.warmup"), d.warmup)?;
    c.finite(&format!("{at}.warmup_level"), d.warmup_level)?;
    c.positive(&format!("{at}.ts"), d.ts)?;
    if let PrbsKind::Mls { register_length } = d.kind
        && !(2..=31).contains(&register_length)
    {
        return Err(c.err(
            format!("{at}.kind.register_length"),
            format!("expected a register length from 2 to 31, found {register_length}"),
        ));
    }
    d.validate().map_err(|e| c.err(at, e.to_string()))
}

fn dataset(c: &Check<'_>, at: &str, d: &Dataset) -> R {
    c.positive(&format!("{at}.ts"), d.ts)?;
    let col = |name: &str| -> String {
        match name {
            "t" | "u" | "y" => format!("{at}.{name}"),
            other => match d.channels.iter().position(|ch| ch.name == other) {
                Some(i) => format!("{at}.channels[{i}].values"),
                None => format!("{at}.channels"),
            },
        }
    };
    d.validate().map_err(|e| match e {
        DatasetError::LengthMismatch { ref name, .. } => c.err(col(name), e.to_string()),
        DatasetError::TooShort(_) => c.err(format!("{at}.t"), e.to_string()),
        DatasetError::NotFinite { ref name, row } => {
            c.err(format!("{}[{row}]", col(name)), "expected a finite number")
        }
        DatasetError::NonUniform { row, .. } => c.err(format!("{at}.t[{row}]"), e.to_string()),
        DatasetError::BadSampleTime(_) => c.err(format!("{at}.ts"), e.to_string()),
        DatasetError::WarmupTooLong { .. } => c.err(format!("{at}.warmup"), e.to_string()),
        other => c.err(at, other.to_string()),
    })
}

fn ident_settings(c: &Check<'_>, at: &str, s: &IdentSettings) -> R {
    if s.min_order < 1 || s.min_order > MAX_ORDER {
        return Err(c.err(
            format!("{at}.min_order"),
            format!(
                "expected an order from 1 to {MAX_ORDER}, found {}",
                s.min_order
            ),
        ));
    }
    if s.max_order < s.min_order || s.max_order > MAX_ORDER {
        return Err(c.err(
            format!("{at}.max_order"),
            format!(
                "expected an order from min_order = {} to {MAX_ORDER}, found {}",
                s.min_order, s.max_order
            ),
        ));
    }
    if let Some(nk) = s.nk
        && nk > MAX_DELAY
    {
        return Err(c.err(
            format!("{at}.nk"),
            format!("expected a delay of at most {MAX_DELAY} samples, found {nk}"),
        ));
    }
    if s.trials < 1 || s.trials > MAX_TRIALS {
        return Err(c.err(
            format!("{at}.trials"),
            format!("expected 1 to {MAX_TRIALS} trials, found {}", s.trials),
        ));
    }
    if let Some(n) = s.order
        && (n < s.min_order || n > s.max_order)
    {
        return Err(c.err(
            format!("{at}.order"),
            format!(
                "expected an order from min_order = {} to max_order = {}, found {n}",
                s.min_order, s.max_order
            ),
        ));
    }
    let f = s.estimation_fraction;
    if !(f.is_finite() && f > 0.0 && f <= 1.0) {
        return Err(c.err(
            format!("{at}.estimation_fraction"),
            format!("expected a fraction in (0, 1], found {f}"),
        ));
    }
    Ok(())
}

fn order_table(c: &Check<'_>, at: &str, t: &OrderTable) -> R {
    if t.rows.len() > MAX_ORDER {
        return Err(c.err(
            format!("{at}.rows"),
            format!("expected at most {MAX_ORDER} rows, found {}", t.rows.len()),
        ));
    }
    if t.nk > MAX_DELAY {
        return Err(c.err(
            format!("{at}.nk"),
            format!(
                "expected a delay of at most {MAX_DELAY} samples, found {}",
                t.nk
            ),
        ));
    }
    if t.estimation.start > t.estimation.end {
        return Err(c.err(
            format!("{at}.estimation"),
            format!(
                "expected start ≤ end, found {}..{}",
                t.estimation.start, t.estimation.end
            ),
        ));
    }
    if let Some(v) = &t.validation
        && v.start > v.end
    {
        return Err(c.err(
            format!("{at}.validation"),
            format!("expected start ≤ end, found {}..{}", v.start, v.end),
        ));
    }
    for (i, r) in t.rows.iter().enumerate() {
        let stats = [
            ("aic", r.aic),
            ("bic", r.bic),
            ("fpe", r.fpe),
            ("rmse", r.rmse),
            ("fit", r.fit),
            ("val_rmse", r.val_rmse),
            ("val_fit", r.val_fit),
        ];
        for (name, st) in stats {
            if let Some(st) = st {
                c.finite(&format!("{at}.rows[{i}].{name}.mean"), st.mean)?;
                c.nonneg(&format!("{at}.rows[{i}].{name}.std"), st.std)?;
            }
        }
        if r.na > MAX_ORDER || r.nb > MAX_ORDER || r.nc > MAX_ORDER || r.nk > MAX_DELAY {
            return Err(c.err(
                format!("{at}.rows[{i}]"),
                format!(
                    "orders (na, nb, nc, nk) = ({}, {}, {}, {}) are out of range",
                    r.na, r.nb, r.nc, r.nk
                ),
            ));
        }
        if let Some(e) = &r.error {
            c.text(&format!("{at}.rows[{i}].error"), e)?;
        }
    }
    if let Some(rec) = &t.recommended {
        if !t.rows.iter().any(|r| r.n == rec.n) {
            return Err(c.err(
                format!("{at}.recommended.n"),
                format!("order {} is not a row of the table", rec.n),
            ));
        }
        c.text(&format!("{at}.recommended.reason"), &rec.reason)?;
    }
    Ok(())
}

fn model(c: &Check<'_>, at: &str, m: &Model) -> R {
    if let Some(sd) = &m.std {
        for (name, v) in [("a", &sd.a), ("b", &sd.b), ("c", &sd.c)] {
            if let Some(i) = v.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
                return Err(c.err(
                    format!("{at}.std.{name}[{i}]"),
                    format!("expected a standard deviation ≥ 0, found {}", v[i]),
                ));
            }
        }
    }
    if m.covariance.len() > 3 * MAX_ORDER + 1 {
        return Err(c.err(
            format!("{at}.covariance"),
            format!(
                "expected at most {} rows, found {}",
                3 * MAX_ORDER + 1,
                m.covariance.len()
            ),
        ));
    }
    for (i, row) in m.covariance.iter().enumerate() {
        if let Some(j) = row.iter().position(|x| !x.is_finite()) {
            return Err(c.err(
                format!("{at}.covariance[{i}][{j}]"),
                "expected a finite number",
            ));
        }
    }
    c.opt_finite(&format!("{at}.loss"), m.loss)?;
    if let Some(e) = &m.estimation {
        c.text(&format!("{at}.estimation.method"), &e.method)?;
        if e.start > e.end {
            return Err(c.err(
                format!("{at}.estimation.end"),
                format!("expected end ≥ start = {}, found {}", e.start, e.end),
            ));
        }
        if let Some(o) = &e.detrend {
            c.finite(&format!("{at}.estimation.detrend.u"), o.u)?;
            c.finite(&format!("{at}.estimation.detrend.y"), o.y)?;
        }
    }
    for (name, p) in [("a", &m.a), ("b", &m.b), ("c", &m.c)] {
        if p.len() > MAX_ORDER + 1 {
            return Err(c.err(
                format!("{at}.{name}"),
                format!(
                    "expected at most {} coefficients, found {}",
                    MAX_ORDER + 1,
                    p.len()
                ),
            ));
        }
        if let Some(i) = p.iter().position(|v| !v.is_finite()) {
            return Err(c.err(format!("{at}.{name}[{i}]"), "expected a finite number"));
        }
    }
    if m.a.is_empty() {
        return Err(c.err(
            format!("{at}.a"),
            "expected [1, a₁, …], found an empty list",
        ));
    }
    if m.c.is_empty() {
        return Err(c.err(
            format!("{at}.c"),
            "expected [1, c₁, …], found an empty list",
        ));
    }
    if m.nk > MAX_DELAY {
        return Err(c.err(
            format!("{at}.nk"),
            format!(
                "expected a delay of at most {MAX_DELAY} samples, found {}",
                m.nk
            ),
        ));
    }
    c.nonneg(&format!("{at}.noise_variance"), m.noise_variance)?;
    m.validate().map_err(|e| match e {
        ModelError::NotMonic { field, .. } => c.err(format!("{at}.{field}[0]"), e.to_string()),
        ModelError::EmptyB => c.err(format!("{at}.b"), e.to_string()),
        ModelError::NotFinite { field } => c.err(format!("{at}.{field}"), e.to_string()),
        ModelError::BadSampleTime(_) => c.err(format!("{at}.ts"), e.to_string()),
        ModelError::ArxWithC(_) => c.err(format!("{at}.c"), e.to_string()),
        other => c.err(at, other.to_string()),
    })
}

fn pid_parts(
    c: &Check<'_>,
    at: &str,
    derivative: Derivative,
    extra_integrator: bool,
    limits: Option<(f64, f64)>,
    anti_windup: AntiWindup,
    dead_band: f64,
) -> R {
    if let Derivative::Filtered { n } = derivative {
        c.positive(&format!("{at}.derivative.filtered.n"), n)?;
    }
    if derivative == Derivative::Forward && !extra_integrator {
        return Err(c.err(
            format!("{at}.derivative"),
            ControlError::ImproperController.to_string(),
        ));
    }
    if let Some((lo, hi)) = limits {
        c.finite(&format!("{at}.limits[0]"), lo)?;
        c.finite(&format!("{at}.limits[1]"), hi)?;
        if lo >= hi {
            return Err(c.err(
                format!("{at}.limits"),
                format!("expected u_min < u_max, found [{lo}, {hi}]"),
            ));
        }
    }
    if let AntiWindup::BackCalculation { tt } = anti_windup {
        c.positive(&format!("{at}.anti_windup.back_calculation.tt"), tt)?;
    }
    c.nonneg(&format!("{at}.dead_band"), dead_band)
}

fn controller_settings(c: &Check<'_>, at: &str, s: &ControllerSettings) -> R {
    match &s.method {
        TuningMethod::Rule { .. } => {}
        TuningMethod::Optimise { ms_max } => {
            if let Some(m) = ms_max
                && !(m.is_finite() && *m >= 1.0)
            {
                return Err(c.err(
                    format!("{at}.method.ms_max"),
                    format!("expected a number ≥ 1, found {m}"),
                ));
            }
        }
        TuningMethod::Manual { gains } => {
            c.finite(&format!("{at}.method.gains.kp"), gains.kp)?;
            c.finite(&format!("{at}.method.gains.ki"), gains.ki)?;
            c.finite(&format!("{at}.method.gains.kd"), gains.kd)?;
        }
    }
    pid_parts(
        c,
        at,
        s.derivative,
        s.extra_integrator,
        s.limits,
        s.anti_windup,
        s.dead_band,
    )
}

fn pid_config(c: &Check<'_>, at: &str, p: &PidConfig) -> R {
    c.finite(&format!("{at}.kp"), p.kp)?;
    c.finite(&format!("{at}.ki"), p.ki)?;
    c.finite(&format!("{at}.kd"), p.kd)?;
    c.positive(&format!("{at}.ts"), p.ts)?;
    pid_parts(
        c,
        at,
        p.derivative,
        p.extra_integrator,
        p.limits,
        p.anti_windup,
        p.dead_band,
    )?;
    p.validate().map_err(|e| c.err(at, e.to_string()))
}

fn tradeoff(c: &Check<'_>, at: &str, points: &[super::TradeoffPoint]) -> R {
    if points.len() > MAX_LIST {
        return Err(c.err(
            at,
            format!("{} points, more than the {MAX_LIST} allowed", points.len()),
        ));
    }
    for (i, p) in points.iter().enumerate() {
        c.positive(&format!("{at}[{i}].ms_max"), p.ms_max)?;
        if let Some(r) = p.ramp_rmse {
            c.nonneg(&format!("{at}[{i}].ramp_rmse"), r)?;
        }
    }
    Ok(())
}

fn controller_result(c: &Check<'_>, at: &str, r: &ControllerResult) -> R {
    if let Some(u) = &r.ultimate {
        c.positive(&format!("{at}.ultimate.ku"), u.ku)?;
        c.nonneg(&format!("{at}.ultimate.wu"), u.wu)?;
        c.opt_positive(&format!("{at}.ultimate.pu"), u.pu)?;
    }
    pid_config(c, &format!("{at}.pid"), &r.pid)?;
    if r.loop_type > 10 {
        return Err(c.err(
            format!("{at}.loop_type"),
            format!("expected at most 10 integrators, found {}", r.loop_type),
        ));
    }
    c.opt_finite(&format!("{at}.ramp_ess"), r.ramp_ess)?;
    let m = &r.margins;
    c.opt_positive(&format!("{at}.margins.gm"), m.gm)?;
    c.opt_finite(&format!("{at}.margins.wpc"), m.wpc)?;
    c.opt_finite(&format!("{at}.margins.pm"), m.pm)?;
    c.opt_finite(&format!("{at}.margins.wgc"), m.wgc)?;
    c.opt_positive(&format!("{at}.margins.ms"), m.ms)?;
    if r.closed_loop_poles.len() > 4 * MAX_ORDER + 10 {
        return Err(c.err(
            format!("{at}.closed_loop_poles"),
            format!(
                "expected at most {} poles, found {}",
                4 * MAX_ORDER + 10,
                r.closed_loop_poles.len()
            ),
        ));
    }
    for (i, p) in r.closed_loop_poles.iter().enumerate() {
        c.finite(&format!("{at}.closed_loop_poles[{i}][0]"), p[0])?;
        c.finite(&format!("{at}.closed_loop_poles[{i}][1]"), p[1])?;
    }
    Ok(())
}

/// Longest closed-loop trace accepted, samples (≈ 28 h at 10 ms).
pub const MAX_TRACE: usize = 10_000_000;

fn simulation(c: &Check<'_>, at: &str, s: &super::SimulationStep) -> R {
    c.finite(&format!("{at}.settings.u0"), s.settings.u0)?;
    if let Some((na, nb)) = s.settings.baseline_arx
        && (na < 1 || nb < 1 || na > MAX_ORDER || nb > MAX_ORDER)
    {
        return Err(c.err(
            format!("{at}.settings.baseline_arx"),
            format!("expected ARX orders from 1 to {MAX_ORDER}, found [{na}, {nb}]"),
        ));
    }
    let Some(r) = &s.result else { return Ok(()) };
    r.scenario
        .validate()
        .map_err(|e| c.err(format!("{at}.result.scenario"), e.to_string()))?;
    let traces = std::iter::once(("controller.trace", &r.controller.trace)).chain(
        r.baseline
            .iter()
            .map(|b| ("baseline.evaluation.trace", &b.evaluation.trace)),
    );
    for (name, t) in traces {
        c.positive(&format!("{at}.result.{name}.ts"), t.ts)?;
        if t.samples.len() > MAX_TRACE || t.planned > MAX_TRACE {
            return Err(c.err(
                format!("{at}.result.{name}.samples"),
                format!(
                    "expected at most {MAX_TRACE} samples, found {}",
                    t.samples.len().max(t.planned)
                ),
            ));
        }
    }
    if let Some(b) = &r.baseline {
        model(c, &format!("{at}.result.baseline.model"), &b.model)?;
        pid_config(c, &format!("{at}.result.baseline.pid"), &b.pid)?;
    }
    if r.robustness.len() > 10_000 {
        return Err(c.err(
            format!("{at}.result.robustness"),
            format!("expected at most 10000 rows, found {}", r.robustness.len()),
        ));
    }
    Ok(())
}
