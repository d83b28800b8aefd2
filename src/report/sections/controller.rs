//! "Controller": the tuning method, the stored gains and ultimate point, C(z) and its
//! difference equation, the stored loop analysis of L = C·G (stability, loop type, ramp
//! error at 0.1 cm/s in cm, margins, closed-loop poles with ζ and ωn in rad/s), the root
//! locus in the overall gain K, the Bode plot of G, C and L, the model's step and ramp
//! responses, and the C implementation.
//!
//! Stored values are shown as stored; the session does not hold the root locus nor the
//! model responses, which are computed here from the stored model and controller.

use std::fmt::Write as _;

use crate::control::design::analyse;
use crate::control::rlocus::{AdaptiveOptions, LocusProblem};
use crate::control::{C64, ClosedLoopPole, Pid, Tf};
use crate::report::document::{Block, figure, h, h3, p, render_err, table};
use crate::report::figures::{self, Figure, Panel, Series, Style};
use crate::report::text::{fmt_num, fmt_opt, poly_z};
use crate::report::{ReportError, ccode};
use crate::session::{Session, TuningMethod};

use super::bode_panels;

/// The zoom window of the root locus near z = 1: the box around z = 1 and the closed-loop
/// poles within 0.45 of it (the slow, dominant ones; the nearest one when none is that
/// close), with a quarter of its extent as margin (x range, y range).
fn zoom_box(poles: &[(f64, f64)]) -> ((f64, f64), (f64, f64)) {
    let d = |q: &(f64, f64)| (q.0 - 1.0).hypot(q.1);
    let mut near: Vec<(f64, f64)> = poles.iter().copied().filter(|q| d(q) <= 0.45).collect();
    if near.is_empty()
        && let Some(q) = poles
            .iter()
            .copied()
            .filter(|q| q.0.is_finite() && q.1.is_finite())
            .min_by(|a, b| d(a).total_cmp(&d(b)))
    {
        near.push(q);
    }
    near.push((1.0, 0.0));
    let x0 = near.iter().map(|q| q.0).fold(f64::INFINITY, f64::min);
    let x1 = near.iter().map(|q| q.0).fold(f64::NEG_INFINITY, f64::max);
    let ym = near.iter().map(|q| q.1.abs()).fold(0.0, f64::max);
    let ext = (x1 - x0).max(2.0 * ym).clamp(0.02, 1.0);
    let pad = 0.25 * ext;
    ((x0 - pad, x1 + pad), (-(ym + pad), ym + pad))
}

/// The controller section; returns the C source when the session has a controller.
pub(crate) fn section(s: &Session, b: &mut Vec<Block>) -> Result<Option<String>, ReportError> {
    h(b, "Controller");
    let set = &s.controller.settings;
    let method = match &set.method {
        TuningMethod::Rule { rule } => format!("tuning rule {} on the ultimate point", rule.name()),
        TuningMethod::Optimise { ms_max } => format!(
            "optimiser (ramp RMSE subject to Ms ≤ {})",
            ms_max.map_or("the Ziegler–Nichols Ms".into(), fmt_num)
        ),
        TuningMethod::Manual { .. } => "gains entered by hand".into(),
    };
    p(
        b,
        format!(
            "Method: {method}; {}.",
            if set.extra_integrator {
                "with the extra integrator Ts/(z−1) (type-2 loop, zero ramp error)"
            } else {
                "without the extra integrator"
            }
        ),
    );
    let (Some(r), Some(m)) = (&s.controller.result, &s.identification.model) else {
        p(b, "The controller has not been tuned yet in this session.");
        return Ok(None);
    };
    let cfg = &r.pid;
    let pid = Pid::new(cfg.clone()).map_err(render_err)?;
    let c = pid.tf().map_err(render_err)?;
    let g = Tf::from_model(m).map_err(render_err)?;
    // The one analysis of the controller on its model (what Tune and `softpid tune` show),
    // for what the session does not store: the open loop L and the model responses. The
    // stored result (margins, poles, stability) is what the tables show.
    let ld = analyse(&g, cfg).map_err(render_err)?;
    let l = &ld.open_loop;
    let mut rows = vec![
        // Exact (shortest round-trip) gains: the numbers the C file and the session hold.
        vec!["kp".into(), format!("{}", cfg.kp)],
        vec!["ki (1/s)".into(), format!("{}", cfg.ki)],
        vec!["kd (s)".into(), format!("{}", cfg.kd)],
        vec![
            "integrator dead-band (cm)".into(),
            format!("{}", cfg.dead_band),
        ],
        vec!["ts (s)".into(), fmt_num(cfg.ts)],
        vec![
            "output limits".into(),
            match cfg.limits {
                Some(l) => format!("{} (actuation units)", crate::sim::reach::range_text(l)),
                None if s.finger.definition.input_range().is_some() => format!(
                    "none: removed on purpose, although the finger's {}",
                    s.finger.range_words()
                ),
                None => "none (the finger declares no input range)".into(),
            },
        ],
        vec![
            "anti-windup".into(),
            if cfg.limits.is_some() {
                cfg.anti_windup.describe()
            } else {
                "inactive without output limits".into()
            },
        ],
    ];
    if let Some(u) = &r.ultimate {
        rows.push(vec!["ultimate gain ku".into(), fmt_num(u.ku)]);
        rows.push(vec!["ωu (rad/s)".into(), fmt_num(u.wu)]);
        rows.push(vec!["Pu (s)".into(), fmt_opt(u.pu)]);
    }
    table(
        b,
        "Gains and ultimate point",
        &["quantity", "value"],
        rows,
        None,
    );
    h3(b, "Transfer function and difference equation");
    let (bq, aq) = c.difference_equation().map_err(render_err)?;
    let mut de = String::from("u_k =");
    let mut first = true;
    let mut term = |coef: f64, name: String, de: &mut String| {
        if coef == 0.0 {
            return;
        }
        let sign = if coef < 0.0 {
            " − "
        } else if first {
            " "
        } else {
            " + "
        };
        let _ = write!(de, "{sign}{}·{name}", fmt_num(coef.abs()));
        first = false;
    };
    for (j, a) in aq.iter().enumerate().skip(1) {
        term(-a, format!("u_(k−{j})"), &mut de);
    }
    for (j, bb) in bq.iter().enumerate() {
        term(
            *bb,
            if j == 0 {
                "e_k".into()
            } else {
                format!("e_(k−{j})")
            },
            &mut de,
        );
    }
    b.push(Block::Code {
        lang: "text".into(),
        text: format!(
            "C(z) = ({}) / ({})\n\n{de}\n(e_k = r_k − y_k; before the output limits, anti-windup and dead-band)",
            poly_z(c.num().coeffs()),
            poly_z(c.den().coeffs())
        ),
    });
    h3(b, "Loop analysis");
    let mg = &r.margins;
    table(
        b,
        "Loop L = C·G with negative unity feedback",
        &["quantity", "value"],
        vec![
            vec![
                "closed loop stable".into(),
                if r.stable { "yes".into() } else { "no".into() },
            ],
            vec!["loop type (integrators)".into(), r.loop_type.to_string()],
            vec!["ramp error at 0.1 cm/s (cm)".into(), fmt_opt(r.ramp_ess)],
            vec!["gain margin".into(), fmt_opt(mg.gm)],
            vec!["phase margin (deg)".into(), fmt_opt(mg.pm)],
            vec!["gain crossover ω (rad/s)".into(), fmt_opt(mg.wgc)],
            vec!["phase crossover ω (rad/s)".into(), fmt_opt(mg.wpc)],
            vec!["peak sensitivity Ms".into(), fmt_opt(mg.ms)],
        ],
        None,
    );
    table(
        b,
        "Closed-loop poles",
        &["z", "|z|", "ζ", "ωn (rad/s)"],
        r.closed_loop_poles
            .iter()
            .map(|&[re, im]| ClosedLoopPole::new(C64::new(re, im), l.ts()))
            .map(|q| {
                vec![
                    format!(
                        "{} {} {}j",
                        fmt_num(q.re),
                        if q.im < 0.0 { "−" } else { "+" },
                        fmt_num(q.im.abs())
                    ),
                    fmt_num(q.abs),
                    fmt_opt(q.zeta),
                    fmt_opt(q.wn),
                ]
            })
            .collect(),
        None,
    );
    // Root locus in the overall gain K (K = 1: the design).
    let lp = LocusProblem::of_loop(l);
    let k_max = lp
        .stable_intervals()
        .ok()
        .and_then(|iv| {
            iv.iter()
                .filter_map(|v| v.hi)
                .fold(None, |m: Option<f64>, h| Some(m.map_or(h, |m| m.max(h))))
        })
        .map_or(4.0, |h| (2.0 * h).clamp(2.0, 100.0));
    let locus = lp
        .adaptive_locus(&AdaptiveOptions::up_to(k_max))
        .map_err(render_err)?;
    let opoles = l.poles().map_err(render_err)?;
    let ozeros = l.zeros().map_err(render_err)?;
    let cl: Vec<(f64, f64)> = r.closed_loop_poles.iter().map(|q| (q[0], q[1])).collect();
    let locus_panel = |legend: bool| -> Panel {
        let lab = |t: &'static str| if legend { t } else { "" };
        let mut rl = Panel::new("real part", "imaginary part").with(figures::unit_circle(5));
        rl.series[0].label = lab("unit circle").into();
        for (i, br) in locus.branches.iter().enumerate() {
            // One line per branch, in the order of the gain.
            let pts: Vec<(f64, f64)> = br.iter().map(|z| (z.re, z.im)).collect();
            rl.series.push(Series::line(
                if i == 0 {
                    lab("locus, K from 0 to the limit")
                } else {
                    ""
                },
                pts,
                0,
            ));
        }
        rl.series.push(
            Series::line(
                lab("open-loop poles"),
                opoles.iter().map(|z| (z.re, z.im)).collect(),
                5,
            )
            .styled(Style::Cross),
        );
        rl.series.push(
            Series::line(
                lab("open-loop zeros"),
                ozeros.iter().map(|z| (z.re, z.im)).collect(),
                5,
            )
            .styled(Style::Circle),
        );
        rl.series
            .push(Series::line(lab("closed-loop poles (K = 1)"), cl.clone(), 1).styled(Style::Dot));
        rl.equal = true;
        rl
    };
    // Whole z-plane: the unit circle and what lies within |Re|, |Im| ≤ 1.5.
    let mut whole = locus_panel(true).titled("whole z-plane");
    let fit = |v: f64| v.clamp(-1.5, 1.5);
    let (mut lo, mut hi) = ((-1.05f64, -1.05f64), (1.05f64, 1.05f64));
    for s in &whole.series {
        for q in &s.points {
            if q.0.is_finite() && q.1.is_finite() {
                lo = (lo.0.min(fit(q.0)), lo.1.min(fit(q.1)));
                hi = (hi.0.max(fit(q.0)), hi.1.max(fit(q.1)));
            }
        }
    }
    whole.x_range = Some((lo.0, hi.0));
    // Room above the circle for the legend.
    whole.y_range = Some((lo.1, hi.1 + 0.8));
    let (zx, zy) = zoom_box(&cl);
    let mut zoom = locus_panel(false).titled("zoom near z = 1 (dominant poles)");
    zoom.x_range = Some(zx);
    zoom.y_range = Some(zy);
    figure(
        b,
        "fig-rlocus.svg",
        &format!(
            "Root locus of 1 + K·L(z) for the overall gain K from 0 to {} (K = 1 is the design): the whole z-plane with the unit circle (left) and the region near z = 1 where the slow, dominant closed-loop poles lie (right; real {} to {}). Lines: the locus branches; ×: open-loop poles; ○: open-loop zeros; ●: the closed-loop poles of the design.",
            fmt_num(k_max),
            fmt_num(zx.0),
            fmt_num(zx.1)
        ),
        &Figure {
            title: "Root locus".into(),
            panels: vec![whole, zoom],
            width: 900,
            panel_height: 470,
            columns: 2,
        },
    )?;
    figure(
        b,
        "fig-loop-bode.svg",
        "Bode plot of the model G, the controller C and the loop L = C·G.",
        &Figure {
            title: "Loop frequency response".into(),
            panels: bode_panels(&[("G", &g), ("C", &c), ("L = C·G", l)], m.ts),
            width: 820,
            panel_height: 260,
            columns: 1,
        },
    )?;
    // Present exactly when the stored loop is stable.
    if let Some(resp) = ld.responses.as_ref().filter(|_| r.stable) {
        let ts = m.ts;
        let ystep = &resp.step;
        let t = |k: usize| k as f64 * ts;
        let mut ps =
            Panel::new("time t (s)", "output y (cm per cm of reference)").with(Series::line(
                "y",
                ystep.iter().enumerate().map(|(k, v)| (t(k), *v)).collect(),
                0,
            ));
        ps.hlines.push((1.0, 5));
        figure(
            b,
            "fig-model-step.svg",
            "Closed-loop unit-step response on the model (linear, no limits).",
            &Figure {
                title: "Model step response".into(),
                panels: vec![ps],
                width: 820,
                panel_height: 300,
                columns: 1,
            },
        )?;
        let rr = &resp.ramp_r;
        let yr = &resp.ramp_y;
        let pr = Panel::new("time t (s)", "ΔR relative to the start (cm)")
            .with(
                Series::line(
                    "reference r",
                    rr.iter().enumerate().map(|(k, v)| (t(k), *v)).collect(),
                    5,
                )
                .styled(Style::Dashed),
            )
            .with(Series::line(
                "output y",
                yr.iter().enumerate().map(|(k, v)| (t(k), *v)).collect(),
                0,
            ));
        let pe = Panel::new("time t (s)", "error r − y (cm)").with(Series::line(
            "e",
            rr.iter()
                .zip(yr)
                .enumerate()
                .map(|(k, (a, y))| (t(k), a - y))
                .collect(),
            1,
        ));
        figure(
            b,
            "fig-model-ramp.svg",
            "Closed-loop tracking of the thesis ramp (0.1 cm/s, direction flips every 5 s) on the model: reference and output (top), error (bottom).",
            &Figure {
                title: "Model ramp response".into(),
                panels: vec![pr, pe],
                width: 820,
                panel_height: 260,
                columns: 1,
            },
        )?;
    } else {
        p(
            b,
            "The closed loop is unstable on the model: no step or ramp response is shown.",
        );
    }
    h3(b, "C implementation");
    p(
        b,
        "Ready to paste: the same difference equation, saturation and anti-windup as the simulated controller (softpid_controller.c next to this report). Call softpid_pid_step every SOFTPID_TS seconds.",
    );
    let src = ccode::session_source(s).unwrap_or_else(|| ccode::c_source(cfg, &s.name));
    b.push(Block::Code {
        lang: "c".into(),
        text: src.clone(),
    });
    Ok(Some(src))
}

/// "Exports": the MATLAB and python-control lines of [`crate::report::exports`], as written
/// to `softpid_controller.m` and `softpid_controller.py`.
pub(crate) fn exports_section(matlab: Option<&str>, python: Option<&str>, b: &mut Vec<Block>) {
    if matlab.is_none() && python.is_none() {
        return;
    }
    h3(b, "MATLAB and python-control");
    p(
        b,
        "The model and the controller's linear part, to paste into MATLAB (System Identification and Control System Toolboxes; softpid_controller.m next to this report) or Python (python-control; softpid_controller.py). The transfer function C(z) is exactly the linear controller the C file implements (the extra integrator and the derivative filter included); the comments name what is not linear.",
    );
    if let Some(m) = matlab {
        b.push(Block::Code {
            lang: "matlab".into(),
            text: m.trim_end().into(),
        });
    }
    if let Some(py) = python {
        b.push(Block::Code {
            lang: "python".into(),
            text: py.trim_end().into(),
        });
    }
}
