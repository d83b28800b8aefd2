//! `softpid run`: the whole default pipeline, headless (DESIGN.md §5, [`crate::sim::pipeline`]):
//! PRBS experiment on the finger → ARMAX order table → recommended model and neighbours,
//! ARX(2,2) → candidate controllers (ZN PID + extra integrator per model, optimised, robust,
//! the ZN-PI baseline, each with and without integrator dead-band) → each on the finger over
//! the thesis ramp, a 10 s hold and a 0.25 cm step → a table and the recommendation.
//!
//! In `--json` the top-level `metrics` are the recommended controller's (`null` when none
//! qualifies), `baseline` is the plain ARX + ZN-PI controller, `candidates` lists all of them.

use std::io::IsTerminal;
use std::path::PathBuf;

use serde_json::{Value, json};

use super::CliError;
use super::simulate::{
    finger_def, gains_json, measured_ramp_error, metrics_json, num, table_header, table_row,
};
use crate::sim::FingerSetup;
use crate::sim::pipeline::{PipelineOptions, run_pipeline};

/// Flags of `softpid run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Finger definition (TOML); default: the built-in somo-finger.toml.
    #[arg(long, value_name = "F.toml")]
    pub finger: Option<PathBuf>,
    /// Override one finger field, e.g. `joints.friction=0.2` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Also run the default scenario as a session and save it there.
    #[arg(long, value_name = "S.json")]
    pub session_out: Option<PathBuf>,
    /// Also write that session's report (HTML, Markdown, SVG figures, C controller) into DIR.
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<(), CliError> {
    let def = finger_def(args.finger.as_deref(), &args.set)?;
    let with_session = args.session_out.is_some() || args.report.is_some();
    let setup = FingerSetup::new(def.clone());
    let live = !args.json && !with_session && std::io::stderr().is_terminal();
    // The session (and its report) and the candidate pipeline are independent: run them
    // side by side on the worker pool.
    let (saved, res) = rayon::join(
        || {
            if with_session {
                save_session_and_report(&args, &def)
            } else {
                Ok(())
            }
        },
        || {
            run_pipeline(&setup, &PipelineOptions::default(), &|stage, d, n| {
                if live {
                    eprint!("\r{stage} {d}/{n}          ");
                }
            })
        },
    );
    saved?;
    let res = res.map_err(CliError::bad)?;
    if live {
        eprintln!();
    }
    let rec = res.recommended.map(|i| &res.candidates[i]);
    let base = res
        .candidates
        .iter()
        .find(|c| c.candidate.baseline && c.candidate.config.dead_band == 0.0);
    let g = res.static_gain;
    let base_err = base.map(|b| {
        (
            measured_ramp_error(&b.metrics),
            0.1 / (b.candidate.config.ki * g),
        )
    });
    if args.json {
        let cand: Vec<Value> = res
            .candidates
            .iter()
            .map(|c| {
                json!({
                    "name": c.candidate.name,
                    "model": c.candidate.model,
                    "gains": gains_json(&c.candidate.config),
                    "extra_integrator": c.candidate.config.extra_integrator,
                    "dead_band": num(c.candidate.config.dead_band),
                    "baseline": c.candidate.baseline,
                    "metrics": metrics_json(&c.metrics),
                    "model_metrics": c.model_metrics.as_ref().map(metrics_json),
                    "model_loop_stable": c.model_loop_stable,
                    "qualifies": c.qualifies(),
                })
            })
            .collect();
        let doc = json!({
            "finger": setup.def.name,
            "u0": num(setup.u0),
            "rest_delta_r": num(res.rest_delta_r),
            "static_gain": num(g),
            "identification": {
                "recommended": res.table.recommended.as_ref().map(|r| json!({"n": r.n, "reason": r.reason})),
                "nk": res.table.nk,
                "detrend": res.table.detrend,
                "models": {
                    "recommended": &res.models.recommended,
                    "neighbours": &res.models.neighbours,
                    "baseline": &res.models.baseline,
                },
            },
            "stable": rec.is_some_and(|r| r.metrics.stable),
            "metrics": rec.map(|r| metrics_json(&r.metrics)),
            "recommended": rec.map(|r| r.candidate.name.clone()),
            "baseline": base.map(|b| json!({
                "name": b.candidate.name,
                "gains": gains_json(&b.candidate.config),
                "metrics": metrics_json(&b.metrics),
                "ramp_error": base_err.and_then(|e| e.0).map(num),
                "ramp_error_predicted": base_err.map(|e| num(e.1)),
            })),
            "candidates": cand,
            "skipped": res.skipped,
            "timings": res.timings.iter().map(|(k, v)| json!({"stage": k, "seconds": num(*v)})).collect::<Vec<_>>(),
        });
        let s = serde_json::to_string_pretty(&doc).map_err(CliError::internal)?;
        println!("{s}");
        return Ok(());
    }
    println!(
        "finger {}: rest ΔR {:.4} cm at u0 = {}, static gain {:.5} cm/unit",
        setup.def.name, res.rest_delta_r, setup.u0, g
    );
    if let Some(r) = &res.table.recommended {
        println!(
            "identification: ARMAX order table n = 1..10 (detrended, nk = {}): recommended n = {}",
            res.table.nk, r.n
        );
    }
    println!(
        "candidates on the finger: thesis ramp (0.1 cm/s, flips every 5 s, 30 s), 10 s hold, 0.25 cm step\n"
    );
    println!("{}", table_header());
    for c in &res.candidates {
        let mark = if rec.is_some_and(|r| std::ptr::eq(r, c)) {
            "*"
        } else {
            " "
        };
        let unstable_on_model = if c.model_loop_stable == Some(false) {
            "  (unstable on its model)"
        } else {
            ""
        };
        println!(
            "{}{unstable_on_model}",
            table_row(&format!("{mark}{}", c.candidate.name), &c.metrics)
        );
    }
    println!();
    match rec {
        Some(r) => println!(
            "recommended: {} (kp = {:.4}, ki = {:.4}, kd = {:.4}, dead-band {} cm): RMSE after the first flip {:.5} cm, hold p-p {:.5} cm, survives the step",
            r.candidate.name,
            r.candidate.config.kp,
            r.candidate.config.ki,
            r.candidate.config.kd,
            r.candidate.config.dead_band,
            r.metrics.after_first_flip.rmse,
            r.metrics.hold_ptp().unwrap_or(f64::NAN)
        ),
        None => println!("recommended: none — every candidate hunts, diverges or fails the step"),
    }
    if let Some((Some(m), p)) = base_err {
        println!(
            "baseline ramp error on the finger {m:.6} cm vs slope/(ki·g) = {p:.6} cm ({:+.2} %)",
            100.0 * (m - p) / p
        );
    }
    for s in &res.skipped {
        println!("skipped: {s}");
    }
    let total: f64 = res.timings.iter().map(|t| t.1).sum();
    println!(
        "time: {} (total {total:.2} s)",
        res.timings
            .iter()
            .map(|(k, v)| format!("{k} {v:.2} s"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

/// `--session-out` / `--report`: the default thesis scenario on this finger run as a session
/// (experiment → identification → tuning → simulation, the steps of [`crate::session`]),
/// saved atomically and/or rendered by [`crate::report::write_report`].
fn save_session_and_report(args: &Args, def: &crate::plant::FingerDef) -> Result<(), CliError> {
    let mut s = crate::session::Session::default_scenario();
    s.finger.definition = def.clone();
    s.finger.source = args
        .finger
        .as_ref()
        .map(|p| p.display().to_string())
        .or(s.finger.source);
    crate::session::pipeline::run_all(&mut s).map_err(CliError::bad)?;
    s.touch();
    if let Some(p) = &args.session_out {
        s.save(p).map_err(CliError::bad)?;
        eprintln!("saved the session to {}", p.display());
    }
    if let Some(dir) = &args.report {
        let w = crate::report::write_report(&s, dir).map_err(CliError::bad)?;
        eprintln!("wrote the report to {}", w.html.display());
    }
    Ok(())
}
