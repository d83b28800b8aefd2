//! Display strings both front ends show the same way (one source of truth per table): the
//! designed-versus-baseline metrics of the Simulate step, the robustness-sweep cells, the
//! order table's settings line, the Tune step's plant preview and the Report step's session
//! summary. Values keep the units of docs/architecture.md §3 (ΔR and errors in cm, times in
//! s); a missing or non-finite value is "—".

use super::{App, Level, ValidateView};
use crate::ident::order_table::{OrderRow, OrderTable};
use crate::sim::metrics::RunMetrics;

/// A controller's structure in one line (the Verify step's detail of a candidate): gains,
/// dead-band in cm, the extra integrator and the derivative form.
pub fn controller_summary(g: &crate::control::PidConfig) -> String {
    format!(
        "kp {:.4}  ki {:.4}  kd {:.5}  dead-band {} cm  {}  derivative {}",
        g.kp,
        g.ki,
        g.kd,
        g.dead_band,
        if g.extra_integrator {
            "+ extra integrator"
        } else {
            "no extra integrator"
        },
        g.derivative.describe()
    ) + if g.feed_forward.is_some() {
        "  + reference feed-forward"
    } else {
        ""
    }
}

/// Headers of the order table's columns after the order itself (each front end draws the
/// order cell with its own marks): orders, the criteria (FPE ×10⁶, RMSE in mcm = 10⁻³ cm),
/// fit % on estimation and fresh data, stability, cancellations, whiteness, criteria picks.
pub const ORDER_COLUMNS: [&str; 11] = [
    "na/nb/nc/nk",
    "AIC",
    "BIC",
    "FPE e-6",
    "RMSE mcm",
    "fit %",
    "val %",
    "stable",
    "canc",
    "white",
    "picks",
];

/// The cells of one order-table row under [`ORDER_COLUMNS`] (means over the trials; picks:
/// how many trials each criterion chose this order, A = AIC, B = BIC, F = FPE, V = fresh fit).
pub fn order_cells(r: &OrderRow) -> [String; 11] {
    let st = |x: Option<crate::ident::order_table::Stat>, p: usize| fmt_opt(x.map(|s| s.mean), p);
    let yn = |b: bool| if b { "yes" } else { "no" }.to_string();
    let picks: String = [
        ("A", r.picks.aic),
        ("B", r.picks.bic),
        ("F", r.picks.fpe),
        ("V", r.picks.val_fit),
    ]
    .iter()
    .filter(|(_, n)| *n > 0)
    .map(|(k, n)| format!("{k}{n}"))
    .collect();
    [
        format!("{}/{}/{}/{}", r.na, r.nb, r.nc, r.nk),
        st(r.aic, 0),
        st(r.bic, 0),
        fmt_opt(r.fpe.map(|s| s.mean * 1e6), 3),
        fmt_opt(r.rmse.map(|s| s.mean * 1e3), 3),
        st(r.fit, 1),
        st(r.val_fit, 1),
        yn(r.stable),
        r.cancellations.to_string(),
        yn(r.white),
        picks,
    ]
}

/// The Validate step's summary line: which rows, fit %, simulation RMSE in cm, stability and
/// the Ljung–Box whiteness Q (None before a report exists).
pub fn validation_summary(v: &ValidateView) -> Option<String> {
    let r = v.report.as_ref()?;
    Some(format!(
        "{} rows {}..{}: fit {} %  RMSE {} cm  stable {}  whiteness Q = {:.1} ({})",
        if v.fresh {
            "fresh data"
        } else {
            "estimation data (no split)"
        },
        r.start,
        r.end,
        fmt_opt(r.scores.fit, 1),
        fmt_opt(Some(r.scores.rmse), 5),
        if r.stable { "yes" } else { "no" },
        r.whiteness.q,
        if r.whiteness.white {
            "white"
        } else {
            "not white"
        }
    ))
}

/// `v` with `prec` decimals, or "—" when absent or not finite.
pub fn fmt_opt(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.prec$}"),
        _ => "—".into(),
    }
}

fn yes_no(x: Option<bool>, yes: &str, no: &str) -> String {
    match x {
        Some(true) => yes.to_string(),
        Some(false) => no.to_string(),
        None => "—".into(),
    }
}

/// The Simulate step's metrics table: (name, designed, baseline) per row.
pub fn metric_rows(
    designed: Option<&RunMetrics>,
    baseline: Option<&RunMetrics>,
) -> Vec<(&'static str, String, String)> {
    let (d, b) = (designed, baseline);
    let num = |name, prec, get: fn(&RunMetrics) -> Option<f64>| {
        (
            name,
            fmt_opt(d.and_then(get), prec),
            fmt_opt(b.and_then(get), prec),
        )
    };
    let flag = |name, yes, no, get: fn(&RunMetrics) -> bool| {
        (
            name,
            yes_no(d.map(get), yes, no),
            yes_no(b.map(get), yes, no),
        )
    };
    vec![
        num("RMSE", 4, |m| Some(m.main.rmse)),
        num("RMSE* flip", 4, |m| Some(m.after_first_flip.rmse)),
        num("IAE", 3, |m| Some(m.main.iae)),
        num("max |e|", 4, |m| Some(m.main.max_abs_error)),
        num("effort", 1, |m| Some(m.main.control_effort)),
        num("saturated s", 2, |m| Some(m.main.saturated_s)),
        num("hold ptp", 4, RunMetrics::hold_ptp),
        flag("hunting", "HUNTS", "no", RunMetrics::hunting),
        flag("step", "ok", "FAIL", RunMetrics::step_ok),
        flag("stable", "yes", "NO", |m| m.stable),
    ]
}

/// Column headers of [`sweep_cells`] (after the variation's name).
pub const SWEEP_HEADERS: [&str; 6] = [
    "variation",
    "stable",
    "RMSE*",
    "hold ptp",
    "hunting",
    "step",
];

/// One robustness-sweep row after the variation's name: stable, RMSE after the first flip,
/// hold peak-to-peak, hunting, step.
pub fn sweep_cells(m: &RunMetrics) -> [String; 5] {
    [
        if m.stable { "yes" } else { "no" }.into(),
        fmt_opt(Some(m.after_first_flip.rmse), 4),
        fmt_opt(m.hold_ptp(), 4),
        if m.hunting() { "HUNTS" } else { "no" }.into(),
        if m.step_ok() { "ok" } else { "FAIL" }.into(),
    ]
}

/// The order table's settings: nk, trials, detrending and the row ranges.
pub fn table_settings(t: &OrderTable) -> String {
    format!(
        "nk = {}  trials {}  {}  estimation rows {}..{}{}",
        t.nk,
        t.trials,
        if t.detrend {
            "detrended"
        } else {
            "not detrended"
        },
        t.estimation.start,
        t.estimation.end,
        t.validation
            .as_ref()
            .map(|v| format!(", validation {}..{}", v.start, v.end))
            .unwrap_or_default()
    )
}

/// The Tune step's plant-preview line and how to show it (warning when the finger hunts or
/// diverges, error when the run failed): "plant: ramp RMSE 0.01813 cm · no hunting", "plant:
/// ramp RMSE 0.01860 cm · hunts at 0.75 Hz, 2A 0.097 cm" (RMSE after the first flip in cm,
/// the hold's dominant frequency in Hz and twice its amplitude in cm), "plant: simulating…",
/// or why there is no result.
pub fn plant_preview(app: &App) -> (Level, String) {
    let Some(p) = &app.plant_preview else {
        return (Level::Info, "plant: not simulated yet".into());
    };
    if !app.plant_preview_current() {
        return (
            Level::Warn,
            "plant: stale (the controller or the finger changed since)".into(),
        );
    }
    if p.running {
        return (Level::Info, "plant: simulating…".into());
    }
    if let Some(e) = &p.error {
        return (Level::Error, format!("plant: failed: {e}"));
    }
    let Some(m) = &p.metrics else {
        return (Level::Warn, "plant: no result".into());
    };
    if !m.stable {
        return (
            Level::Warn,
            format!("plant: DIVERGED at t = {} s", fmt_opt(m.diverged_at, 2)),
        );
    }
    let rmse = fmt_opt(Some(m.after_first_flip.rmse), 5);
    match m.hold {
        Some(h) if h.hunting => (
            Level::Warn,
            format!(
                "plant: ramp RMSE {rmse} cm · hunts at {} Hz, 2A {} cm",
                fmt_opt(Some(h.freq_y_hz), 2),
                fmt_opt(Some(2.0 * h.amp_y), 3)
            ),
        ),
        Some(h) if !h.holds_still() => (
            Level::Warn,
            format!(
                "plant: ramp RMSE {rmse} cm · oscillates at {} Hz, 2A {} cm (over the {} cm margin)",
                fmt_opt(Some(h.freq_y_hz), 2),
                fmt_opt(Some(h.line_ptp()), 4),
                crate::sim::QUALIFY_2A
            ),
        ),
        Some(_) => (
            Level::Info,
            format!("plant: ramp RMSE {rmse} cm · no hunting"),
        ),
        None => (
            Level::Info,
            format!("plant: ramp RMSE {rmse} cm · no hold check"),
        ),
    }
}

/// The Report step's summary of the session, one string per item.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionSummary {
    /// Where the session is saved and whether it has unsaved changes.
    pub saved: String,
    /// The dataset's length and warm-up, or "none".
    pub dataset: String,
    /// The chosen model's structure and orders, or "none".
    pub model: String,
    /// The controller's gains and loop stability, or "none".
    pub controller: String,
}

impl App {
    /// The session summary shown on the Report step.
    pub fn session_summary(&self) -> SessionSummary {
        let s = &self.session;
        let saved = match (&self.session_path, self.dirty) {
            (Some(p), false) => format!("saved to {}", p.display()),
            (Some(p), true) => format!("{} (unsaved changes)", p.display()),
            (None, _) => "not saved yet".to_string(),
        };
        let dataset = s
            .experiment
            .dataset
            .as_ref()
            .map_or("none".to_string(), |d| {
                format!("{} samples, warm-up {}", d.len(), d.warmup)
            });
        let model = s
            .identification
            .model
            .as_ref()
            .map_or("none".to_string(), |m| {
                format!(
                    "{:?} na={} nb={} nc={} nk={}",
                    m.structure,
                    m.na(),
                    m.nb(),
                    m.nc(),
                    m.nk
                )
            });
        let controller = s
            .controller
            .result
            .as_ref()
            .map_or("none".to_string(), |r| {
                let extra = if r.pid.extra_integrator {
                    " + extra integrator"
                } else {
                    ""
                };
                let stable = if r.stable { "stable" } else { "unstable" };
                let (kp, ki, kd) = (r.pid.kp, r.pid.ki, r.pid.kd);
                format!("kp {kp:.4} ki {ki:.4} kd {kd:.5}{extra} — {stable}")
            });
        SessionSummary {
            saved,
            dataset,
            model,
            controller,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_or_non_finite_values_show_a_dash_and_both_columns_have_every_row() {
        assert_eq!(fmt_opt(Some(0.012345), 4), "0.0123");
        assert_eq!(fmt_opt(Some(f64::NAN), 4), "—");
        assert_eq!(fmt_opt(None, 2), "—");
        let rows = metric_rows(None, None);
        assert_eq!(rows.len(), 10);
        assert!(rows.iter().all(|(_, d, b)| d == "—" && b == "—"));
        assert_eq!(rows[1].0, "RMSE* flip");
    }

    #[test]
    fn a_new_app_summarises_an_unsaved_session_without_a_model() {
        let app = App::new();
        let s = app.session_summary();
        assert_eq!(s.saved, "not saved yet");
        assert_eq!(s.model, "none");
    }
}
