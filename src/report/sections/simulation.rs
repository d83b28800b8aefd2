//! "Closed loop on the finger": the stored closed-loop run of the session's controller (and
//! the baseline) on the nonlinear finger — tracking metrics (RMSE and max |e| in cm, IAE in
//! cm·s, saturated time in s), the stored traces of the ramp, hold and step (ΔR and e in cm,
//! u in actuation units, t in s) and the robustness sweep.

use crate::report::ReportError;
use crate::report::document::{Block, figure, h, h3, p, table};
use crate::report::figures::{Figure, Panel, Series, Style};
use crate::report::text::{fmt_num, fmt_opt};
use crate::session::Session;
use crate::sim::RunMetrics;

fn metrics_rows(m: &RunMetrics) -> Vec<String> {
    vec![
        if m.stable { "yes".into() } else { "no".into() },
        fmt_num(m.main.rmse),
        fmt_num(m.after_first_flip.rmse),
        fmt_num(m.main.iae),
        fmt_num(m.main.max_abs_error),
        fmt_num(m.main.control_effort),
        fmt_num(m.main.saturated_s),
        fmt_opt(m.hold_ptp()),
        if m.hunting() {
            "yes".into()
        } else {
            "no".into()
        },
        if m.step_ok() {
            "yes".into()
        } else {
            "no".into()
        },
    ]
}

const METRIC_HEAD: [&str; 10] = [
    "stable",
    "RMSE (cm)",
    "RMSE after 1st flip (cm)",
    "IAE (cm·s)",
    "max |e| (cm)",
    "control effort",
    "saturated (s)",
    "hold ptp (cm)",
    "hunting",
    "step ok",
];

pub(crate) fn section(s: &Session, b: &mut Vec<Block>) -> Result<(), ReportError> {
    h(b, "Closed loop on the finger");
    let Some(r) = &s.simulation.result else {
        p(
            b,
            "The closed loop has not been simulated on the finger yet in this session.",
        );
        return Ok(());
    };
    let set = &s.simulation.settings;
    if let Some(plant) = &r.plant {
        p(
            b,
            format!(
                "This run is on the external plant {plant} (docs/architecture.md §3.11), not on the simulated finger: the reference starts at that plant's rest ΔR, and the static gain below is the simulated finger's."
            ),
        );
    }
    p(
        b,
        format!(
            "The tuned controller on the nonlinear finger (bumpless start at rest at u₀ = {}, rest ΔR = {} cm, static gain {} cm per input unit): the thesis ramp (0.1 cm/s, direction flips every 5 s, 30 s), then a {} s hold and a {} cm step{}.",
            fmt_num(set.u0),
            fmt_num(r.rest_delta_r),
            fmt_num(r.static_gain),
            fmt_num(r.scenario.hold),
            r.scenario.step.map_or("—".into(), fmt_num),
            match &r.baseline {
                Some(_) => format!(
                    "; the baseline is Ziegler–Nichols PI on an ARX({},{}) model (type-1 loop, nonzero ramp error)",
                    set.baseline_arx.map_or(0, |o| o.0),
                    set.baseline_arx.map_or(0, |o| o.1)
                ),
                None => String::new(),
            }
        ),
    );
    let mut rows = vec![{
        let mut v = vec!["controller".to_string()];
        v.extend(metrics_rows(&r.controller.metrics));
        v
    }];
    if let Some(bl) = &r.baseline {
        let mut v = vec![format!(
            "baseline (kp = {}, ki = {})",
            fmt_num(bl.pid.kp),
            fmt_num(bl.pid.ki)
        )];
        v.extend(metrics_rows(&bl.evaluation.metrics));
        rows.push(v);
    }
    let mut head = vec!["run"];
    head.extend(METRIC_HEAD);
    table(
        b,
        "Tracking metrics on the finger (ramp window; hold and step checks)",
        &head,
        rows,
        None,
    );
    let win = r.scenario.windows(r.controller.trace.ts);
    let pick = |tr: &crate::sim::Trace,
                (a, z): (usize, usize),
                f: &dyn Fn(&crate::sim::Sample) -> f64|
     -> Vec<(f64, f64)> {
        tr.samples
            .get(a.min(tr.samples.len())..z.min(tr.samples.len()))
            .unwrap_or(&[])
            .iter()
            .map(|q| (q.t, f(q)))
            .collect()
    };
    let panels = |w: (usize, usize)| -> Vec<Panel> {
        let tr = &r.controller.trace;
        let mut py = Panel::new("time t (s)", "tip bending ΔR (cm)");
        let mut pe = Panel::new("time t (s)", "error e = r − y (cm)");
        let mut pu = Panel::new("time t (s)", "control signal u (actuation units)");
        // The baseline first, so the controller is drawn on top of it.
        if let Some(bl) = &r.baseline {
            let bt = &bl.evaluation.trace;
            py.series
                .push(Series::line("baseline y", pick(bt, w, &|q| q.y), 1));
            pe.series
                .push(Series::line("baseline", pick(bt, w, &|q| q.e), 1));
            pu.series
                .push(Series::line("baseline", pick(bt, w, &|q| q.u), 1));
        }
        py.series
            .push(Series::line("controller y", pick(tr, w, &|q| q.y), 0));
        py.series
            .push(Series::line("reference r", pick(tr, w, &|q| q.r), 5).styled(Style::Dashed));
        pe.series
            .push(Series::line("controller", pick(tr, w, &|q| q.e), 0));
        pu.series
            .push(Series::line("controller", pick(tr, w, &|q| q.u), 0));
        pe.hlines.push((0.0, 5));
        vec![py, pe, pu]
    };
    figure(
        b,
        "fig-tracking.svg",
        "Ramp tracking on the nonlinear finger: reference and output (top), tracking error (middle) and control signal (bottom), the controller against the baseline.",
        &Figure {
            title: "Finger ramp tracking".into(),
            panels: panels(win.main),
            width: 820,
            panel_height: 240,
            columns: 1,
        },
    )?;
    // Hold and step: one column per controller, each on its own scales, so a baseline that
    // fails the step does not flatten the controller's residual oscillation.
    let w = (win.hold.0, win.step.1);
    let own =
        |tr: &crate::sim::Trace, who: &str, c: usize| -> [Panel; 3] {
            let mut py = Panel::new("time t (s)", "tip bending ΔR (cm)").titled(who);
            py.series
                .push(Series::line("reference r", pick(tr, w, &|q| q.r), 5).styled(Style::Dashed));
            py.series
                .push(Series::line("output y", pick(tr, w, &|q| q.y), c));
            let mut pe = Panel::new("time t (s)", "error e = r − y (cm)").with(Series::line(
                "",
                pick(tr, w, &|q| q.e),
                c,
            ));
            pe.hlines.push((0.0, 5));
            let pu = Panel::new("time t (s)", "control signal u (actuation units)")
                .with(Series::line("", pick(tr, w, &|q| q.u), c));
            [py, pe, pu]
        };
    let [cy, ce, cu] = own(&r.controller.trace, "the session's controller", 0);
    let (panels_hs, columns, caption) = match &r.baseline {
        Some(bl) => {
            let [by, be, bu] = own(&bl.evaluation.trace, "the baseline (ZN PI on ARX)", 1);
            (
                vec![cy, by, ce, be, cu, bu],
                2,
                "After the ramp: the hold (hunting check: residual oscillation under dry friction) and the reference step (survival check); the session's controller (left) and the baseline (right), each on its own scales: reference and output (top), error (middle), control signal (bottom).",
            )
        }
        None => (
            vec![cy, ce, cu],
            1,
            "After the ramp: the hold (hunting check: residual oscillation under dry friction) and the reference step (survival check): reference and output (top), error (middle), control signal (bottom).",
        ),
    };
    figure(
        b,
        "fig-checks.svg",
        caption,
        &Figure {
            title: "Hold and step on the finger".into(),
            panels: panels_hs,
            width: if columns == 2 { 900 } else { 820 },
            panel_height: 230,
            columns,
        },
    )?;
    if !r.robustness.is_empty() {
        h3(b, "Robustness");
        let rows = r
            .robustness
            .iter()
            .map(|row| {
                let mut v = vec![row.name.clone()];
                match (&row.metrics, &row.error) {
                    (Some(m), _) => v.extend(metrics_rows(m)),
                    (None, e) => {
                        v.push(format!("not run: {}", e.as_deref().unwrap_or("unknown")));
                        v.extend(std::iter::repeat_n("—".to_string(), METRIC_HEAD.len() - 1));
                    }
                }
                v
            })
            .collect();
        let mut head = vec!["finger variation"];
        head.extend(METRIC_HEAD);
        table(
            b,
            "Robustness: the same controller on finger variations (one factor at a time), same scenario",
            &head,
            rows,
            None,
        );
    }
    Ok(())
}
