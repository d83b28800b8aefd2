//! `softpid run`: the whole default pipeline, headless (docs/architecture.md §5), as the
//! steps of a session ([`crate::session::pipeline`]): PRBS experiment on the finger → ARMAX
//! order table → recommended model, its neighbours, ARX(2,2) → candidate controllers (ZN and
//! Tyreus–Luyben PID + extra integrator per model, stiffened, optimised, robust, the ZN-PI
//! baseline, each with and without integrator dead-band, and the tuned controller) → each on
//! the finger over the thesis ramp, a 10 s hold and a 0.25 cm step → the table, and the
//! recommended candidate adopted as the session's controller (none qualifying: the tuned
//! Ziegler–Nichols design, flagged NOT VERIFIED) → that controller simulated.
//!
//! The printed recommendation, `--json`, the saved session (`--session-out`), the report and
//! its C file (`--report`) are all the same session, so they carry the same controller.
//! In `--json` the top-level `metrics` are the recommended controller's (`null` when none
//! qualifies), `baseline` is the plain ARX + ZN-PI controller, `candidates` lists all of them.
//!
//! With `--plant exec:"CMD"` the experiment runs on that plant process
//! ([`pipeline::experiment_on_plant`], as the app's Experiment job does); the models, the
//! candidates and the verification are as ever on the finger of `--finger` (the twin), and the
//! adopted controller is then qualified on the plant itself ([`pipeline::qualify_on_plant`]:
//! the nominal plant, and the plant cases of `--cases`), stored as `verification.on_plant`.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use serde_json::{Value, json};

use super::CliError;
use super::simulate::{finger_def, gains_json, metrics_json, num};
use crate::session::pipeline;
use crate::session::{AdoptionKind, Session};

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
    /// Also tune the recommended design on the plant (Nelder–Mead on the worst-case ramp
    /// RMSE over the finger and its plant cases; about 10 s more) and qualify the result.
    #[arg(long)]
    pub tune_on_plant: bool,
    /// Run the experiment on this plant process (`exec:"COMMAND ARGS"`, the plant protocol of
    /// docs/architecture.md §3.11) and qualify the adopted controller on it; the verification
    /// runs on `--finger` as its twin.
    #[arg(long, value_name = "exec:CMD")]
    pub plant: Option<String>,
    /// Longest wait for each reply of the plant, s.
    #[arg(long, value_name = "S", default_value_t = 5.0, requires = "plant")]
    pub plant_timeout: f64,
    /// With --plant: also qualify on the plant cases (`all` or a list such as
    /// `friction-2,u0-20`; the plant command restarted per case with `--set KEY=VALUE`).
    #[arg(long, value_name = "all|CASES", requires = "plant")]
    pub cases: Option<String>,
    /// With --plant: keep the nominal finger as the twin instead of calibrating it to the plant
    /// (by default the calibration experiment runs on the plant after the PRBS and the twin
    /// becomes the calibrated finger, docs/architecture.md §3.13).
    #[arg(long, requires = "plant")]
    pub no_calibrate: bool,
    /// The operating input u₀ [default: 27.5]: the PRBS runs at u₀ ± 2.5 after a warm-up at
    /// u₀, and every closed loop starts from the finger at rest there (a finger too stiff for
    /// the thesis ramp inside its input range is told which u₀ centres it).
    #[arg(long, value_name = "U", allow_negative_numbers = true)]
    pub u0: Option<f64>,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<(), CliError> {
    let def = finger_def(args.finger.as_deref(), &args.set)?;
    let live = !args.json && std::io::stderr().is_terminal();
    let mut s = Session::default_scenario();
    s.finger.definition = def;
    if let Some(u0) = args.u0 {
        s.set_operating_input(u0)
            .map_err(|e| CliError::bad(format!("--u0 {u0}: {e}")))?;
    }
    s.simulation.settings.tune_on_plant = args.tune_on_plant;
    s.finger.source = args
        .finger
        .as_ref()
        .map(|p| p.display().to_string())
        .or(s.finger.source);
    let plant = match &args.plant {
        None => None,
        Some(spec) => {
            let crate::external::PlantSource::Exec(cmd) = crate::external::PlantSource::parse(spec)
                .map_err(|e| CliError::bad(format!("--plant {e}")))?
            else {
                return Err(CliError::bad(format!(
                    "--plant {spec}: give exec:\"COMMAND ARGS\" (without --plant the experiment runs on the finger)"
                )));
            };
            if !(args.plant_timeout.is_finite() && args.plant_timeout > 0.0) {
                return Err(CliError::bad(format!(
                    "--plant-timeout {}: give a positive number of seconds",
                    args.plant_timeout
                )));
            }
            if let Some(sel) = &args.cases {
                let set = crate::sim::qualify::qualification_set(&pipeline::finger_setup(&s));
                crate::sim::qualify::select_cases(&set, sel)
                    .map_err(|e| CliError::bad(format!("--cases {sel}: {e}")))?;
            }
            s.finger.plant = Some(cmd.line.clone());
            Some((
                cmd.line,
                crate::external::ExternalOptions {
                    step_timeout: std::time::Duration::from_secs_f64(args.plant_timeout),
                    echo_stderr: !args.json,
                    ..Default::default()
                },
            ))
        }
    };
    super::plausibility::session(&s, &crate::session::plausibility::pipeline(&s));
    let mut timings: Vec<(String, f64)> = Vec::new();
    let mut lap = |name: &str,
                   s: &mut Session,
                   step: &dyn Fn(&mut Session) -> Result<(), pipeline::StepError>|
     -> Result<(), CliError> {
        if live {
            eprint!("\r{name}…                    ");
        }
        let t0 = Instant::now();
        step(s)?;
        timings.push((name.to_string(), t0.elapsed().as_secs_f64()));
        Ok(())
    };
    match &plant {
        None => lap("experiment", &mut s, &pipeline::run_experiment)?,
        Some((cmd, opts)) => lap("experiment on the plant", &mut s, &|s: &mut Session| {
            let design = s.experiment.design.clone();
            let run = pipeline::experiment_on_plant(&design, cmd, opts, &|| false, &mut |_, _| {})
                .map_err(|e| pipeline::StepError::Failed {
                    step: "experiment",
                    msg: e.to_string(),
                })?;
            let d = run.map_err(|e| pipeline::StepError::Failed {
                step: "experiment",
                msg: e.to_string(),
            })?;
            s.experiment.source = crate::session::DataSource::External {
                plant: d.meta.plant.clone().unwrap_or_else(|| cmd.clone()),
            };
            pipeline::take_plant_range(s, &d);
            s.experiment.dataset = Some(d);
            Ok(())
        })?,
    }
    if let (Some((cmd, opts)), false) = (&plant, args.no_calibrate) {
        lap("calibration on the plant", &mut s, &|s: &mut Session| {
            let range = s.finger.definition.input_range();
            let u0 = s.simulation.settings.u0;
            let d = pipeline::calibration_on_plant(cmd, opts, range, u0, 1).map_err(|e| {
                pipeline::StepError::Failed {
                    step: "calibration",
                    msg: e.to_string(),
                }
            })??;
            let name = d.meta.finger.clone().unwrap_or_else(|| cmd.clone());
            let held = s.experiment.dataset.clone();
            pipeline::calibrate_finger(
                s,
                &[d],
                held.as_ref(),
                &format!("the calibration experiment on `{name}` (held out: the PRBS experiment)"),
            )
        })?;
    }
    lap("identification", &mut s, &pipeline::identify)?;
    lap("design", &mut s, &pipeline::tune)?;
    lap("verification", &mut s, &|s: &mut Session| {
        let user = s.controller.result.as_ref().map(|r| r.pid.clone());
        pipeline::verify_with(
            s,
            user.as_ref(),
            &|d, n| {
                if live {
                    eprint!("\rverification {d}/{n}          ");
                }
            },
            &|| false,
        )?;
        pipeline::adopt(s, None)
    })?;
    // A thesis ramp beyond the actuator's reach: the adoption's verdict says why (NOT VERIFIED)
    // and names the u₀ that centres it; the simulation would refuse it.
    if s.verification
        .result
        .as_ref()
        .is_none_or(|v| v.reach.is_none())
    {
        lap("simulation", &mut s, &pipeline::simulate)?;
    }
    if let Some((cmd, opts)) = &plant {
        lap("qualification on the plant", &mut s, &|s: &mut Session| {
            if !s.verification.adopted.as_ref().is_some_and(|a| a.verified) {
                // Only a controller verified on the twin goes to the plant.
                return Ok(());
            }
            let check = pipeline::qualify_on_plant(
                s,
                cmd,
                opts,
                args.cases.as_deref(),
                &|k, n, case| {
                    if live {
                        eprint!("\rqualification on the plant {k}/{n} ({case})          ");
                    }
                },
                &|| false,
            )?;
            s.verification.on_plant = Some(check);
            Ok(())
        })?;
    }
    if live {
        eprintln!();
    }
    s.touch();
    if let Some(p) = &args.session_out {
        s.save(p)?;
        eprintln!("saved the session to {}", p.display());
    }
    if let Some(dir) = &args.report {
        let w = crate::report::write_report(&s, dir)?;
        eprintln!("wrote the report to {}", w.html.display());
    }
    print_result(&s, &timings, args.json)
}

fn print_result(s: &Session, timings: &[(String, f64)], json_out: bool) -> Result<(), CliError> {
    let v = s
        .verification
        .result
        .as_ref()
        .ok_or_else(|| CliError::internal("the verification left no table"))?;
    let adopted = s.verification.adopted.as_ref();
    let rec = v.recommended();
    let base = v.baseline();
    let g = v.static_gain;
    let base_err = base.map(|b| {
        (
            b.metrics.measured_ramp_error(),
            0.1 / (b.candidate.config.ki * g),
        )
    });
    let table = s.identification.order_table.as_ref();
    let u0 = s.simulation.settings.u0;
    if json_out {
        let cand: Vec<Value> = v
            .candidates
            .iter()
            .map(|c| {
                json!({
                    "name": c.candidate.name,
                    "model": c.candidate.model,
                    "gains": gains_json(&c.candidate.config),
                    "extra_integrator": c.candidate.config.extra_integrator,
                    "derivative": c.candidate.config.derivative,
                    "integrator": c.candidate.config.integrator,
                    "dead_band": num(c.candidate.config.dead_band),
                    "baseline": c.candidate.baseline,
                    "metrics": metrics_json(&c.metrics),
                    "model_metrics": c.model_metrics.as_ref().map(metrics_json),
                    "model_loop_stable": c.model_loop_stable,
                    "qualifies": c.qualifies(),
                    "verdict": c.verdict().text(),
                    "feed_forward": c.candidate.config.feed_forward.is_some(),
                    "worst_rmse": c.robust.as_ref().filter(|r| !r.cases.is_empty()).map(|r| num(r.worst_rmse)),
                    "plant_cases": c.robust.as_ref().map(|r| r.cases.iter().map(|x| json!({
                        "name": x.case.name,
                        "passes": x.passes(),
                        "rmse_after_first_flip": x.rmse().map(num),
                        "verdict": x.verdict(),
                    })).collect::<Vec<_>>()),
                })
            })
            .collect();
        let doc = json!({
            "finger": s.finger.definition.name,
            "u0": num(u0),
            "rest_delta_r": num(v.rest_delta_r),
            "static_gain": num(g),
            "identification": {
                "recommended": table.and_then(|t| t.recommended.as_ref()).map(|r| json!({"n": r.n, "reason": r.reason})),
                "nk": table.map(|t| t.nk),
                "detrend": table.map(|t| t.detrend),
                "models": {
                    "recommended": &v.models.recommended,
                    "neighbours": &v.models.neighbours,
                    "baseline": &v.models.baseline,
                },
            },
            "stable": rec.is_some_and(|r| r.metrics.stable),
            "metrics": rec.map(|r| metrics_json(&r.metrics)),
            "recommended": rec.map(|r| r.candidate.name.clone()),
            "adopted": adopted.map(|a| json!({
                "kind": a.kind,
                "name": a.name,
                "candidate": a.candidate,
                "verified": a.verified,
                "verdict": a.verdict,
            })),
            "controller": s.controller.result.as_ref().map(|r| json!({
                "gains": gains_json(&r.pid),
                "extra_integrator": r.pid.extra_integrator,
                "derivative": r.pid.derivative,
                "integrator": r.pid.integrator,
                "dead_band": num(r.pid.dead_band),
            })),
            "baseline": base.map(|b| json!({
                "name": b.candidate.name,
                "gains": gains_json(&b.candidate.config),
                "metrics": metrics_json(&b.metrics),
                "ramp_error": base_err.and_then(|e| e.0).map(num),
                "ramp_error_predicted": base_err.map(|e| num(e.1)),
            })),
            "candidates": cand,
            "plant_tuning": v.plant_tuning.as_ref().map(|t| json!({
                "start_cost": num(t.start_cost),
                "cost": num(t.cost),
                "evaluations": t.evaluations,
                "gains": gains_json(&t.config),
            })),
            "skipped": v.skipped,
            "input_range": s.finger.definition.input_range(),
            "range": s.finger.range_words(),
            "calibration": s.finger.calibration.as_ref().map(|c| json!({
                "data": c.data,
                "summary": c.summary(),
                "params": c.result.params.iter().map(|f| json!({
                    "name": f.param.name(),
                    "nominal": num(f.nominal),
                    "value": num(f.value),
                    "std": f.std.map(num),
                })).collect::<Vec<_>>(),
                "noise_std": num(c.result.noise_std),
                "fit_percent": c.result.fit_percent.iter().map(|f| num(*f)).collect::<Vec<_>>(),
                "held_out_fit": c.held_out_fit.map(num),
                "warnings": c.result.warnings(),
            })),
            "reach": v.reach,
            "steps": v.steps,
            "plant": s.finger.plant,
            "on_plant": s.verification.on_plant.as_ref().map(|c| json!({
                "controller": c.controller,
                "summary": c.summary(),
                "all_pass": c.all_pass(),
                "plants": serde_json::to_value(&c.rows).unwrap_or(Value::Null),
            })),
            "timings": timings.iter().map(|(k, v)| json!({"stage": k, "seconds": num(*v)})).collect::<Vec<_>>(),
        });
        let text = serde_json::to_string_pretty(&doc).map_err(CliError::internal)?;
        println!("{text}");
        return Ok(());
    }
    println!(
        "finger {}: rest ΔR {:.4} cm at u0 = {u0}, static gain {g:.5} cm/unit",
        s.finger.definition.name, v.rest_delta_r
    );
    if let Some((t, r)) = table.and_then(|t| t.recommended.as_ref().map(|r| (t, r))) {
        let set = &s.identification.settings;
        println!(
            "identification: ARMAX order table n = {}..{} ({}, nk = {}): recommended n = {}",
            set.min_order,
            set.max_order,
            if t.detrend { "detrended" } else { "raw" },
            t.nk,
            r.n
        );
    }
    println!("{}", s.finger.range_words());
    match &s.finger.calibration {
        Some(c) => {
            println!("{}", c.summary());
            for f in &c.result.params {
                println!(
                    "  {:<14} nominal {:>10.5}  fitted {:>10.5} ± {}",
                    f.param.name(),
                    f.nominal,
                    f.value,
                    f.std.map_or("—".to_string(), |x| format!("{x:.1e}"))
                );
            }
            for w in c.result.warnings() {
                println!("  warning: {w}");
            }
        }
        None if s.finger.plant.is_some() => {
            println!("twin: the nominal finger, not calibrated to the plant (--no-calibrate)");
        }
        None => {}
    }
    if let Some(why) = &v.reach {
        println!("{why}");
    }
    for n in &v.steps {
        println!("{n}");
    }
    println!(
        "candidates on the finger: thesis ramp (0.1 cm/s, flips every 5 s, 30 s), 10 s hold, 0.25 cm step{}\n",
        v.range.map_or(String::new(), |r| format!(
            "; every candidate limited to {} with back-calculation anti-windup",
            crate::sim::reach::range_text(r)
        ))
    );
    let w = v
        .candidates
        .iter()
        .map(|c| c.candidate.name.chars().count() + 1)
        .max()
        .unwrap_or(0)
        .max(super::simulate::NAME_WIDTH);
    let header = super::simulate::table_header_width(w);
    let (names, rule) = header.split_once('\n').unwrap_or((&header, ""));
    println!("{names}  {:>9}\n{rule}{}", "worst", "-".repeat(11));
    for (i, c) in v.candidates.iter().enumerate() {
        let mark = if v.recommended == Some(i) { "*" } else { " " };
        let verdict = c.verdict();
        let why = if verdict.qualifies {
            String::new()
        } else {
            format!("  ({})", verdict.text())
        };
        let worst = c
            .robust
            .as_ref()
            .filter(|r| !r.cases.is_empty())
            .map_or("—".to_string(), |r| format!("{:.5}", r.worst_rmse));
        println!(
            "{}  {worst:>9}{why}",
            super::simulate::table_row_width(&format!("{mark}{}", c.candidate.name), &c.metrics, w)
        );
    }
    println!("\n{}", super::simulate::robust_table(&v.candidates));
    println!("{}", v.count_line());
    println!();
    match rec {
        Some(r) => println!(
            "recommended: {} (kp = {:.4}, ki = {:.4}, kd = {:.4}, dead-band {} cm{}): RMSE after the first flip {:.5} cm (worst case {:.5} cm), hold 2A {:.5} cm, survives the steps and the contact on the nominal finger and all {} plant cases",
            r.candidate.name,
            r.candidate.config.kp,
            r.candidate.config.ki,
            r.candidate.config.kd,
            r.candidate.config.dead_band,
            if r.candidate.config.feed_forward.is_some() {
                ", reference feed-forward"
            } else {
                ""
            },
            r.metrics.after_first_flip.rmse,
            r.worst_rmse(),
            r.metrics.hold.map_or(0.0, |h| h.line_ptp()),
            r.robust.as_ref().map_or(0, |x| x.n_cases)
        ),
        None => println!(
            "recommended: none — every candidate hunts, diverges, saturates or fails a step"
        ),
    }
    if let Some(a) = adopted {
        match a.kind {
            AdoptionKind::NoneQualified => println!(
                "session controller: {} — NOT VERIFIED on the plant ({})",
                a.name, a.verdict
            ),
            _ => println!("session controller: {} ({})", a.name, a.verdict),
        }
    }
    if let Some((Some(m), p)) = base_err {
        println!(
            "baseline ramp error on the finger {m:.6} cm vs slope/(ki·g) = {p:.6} cm ({:+.2} %)",
            100.0 * (m - p) / p
        );
    }
    if let Some(t) = &v.plant_tuning {
        println!(
            "plant tuning: worst-case ramp RMSE (nominal finger and noise-free plant cases, every check passed) {:.5} cm → {:.5} cm in {} evaluations (kp {:.4}, ki {:.4}, kd {:.4})",
            t.start_cost, t.cost, t.evaluations, t.config.kp, t.config.ki, t.config.kd
        );
    }
    for sk in &v.skipped {
        println!("skipped: {sk}");
    }
    if let Some(c) = &s.verification.on_plant {
        println!("\n{}", crate::external::check::qualification_table(c));
    } else if let Some(p) = &s.finger.plant {
        println!(
            "\nnot qualified on the plant `{p}`: no controller verified on the finger to send there"
        );
    }
    let total: f64 = timings.iter().map(|t| t.1).sum();
    println!(
        "time: {} (total {total:.2} s)",
        timings
            .iter()
            .map(|(k, v)| format!("{k} {v:.2} s"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
