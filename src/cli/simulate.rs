//! `softpid simulate`: one controller in closed loop on the finger (or on its model as
//! plant), scored on a reference, with the hold and step checks, optionally against the
//! ARX + ZN-PI baseline and over the robustness sweep (docs/architecture.md §5).
//!
//! The loop starts from the finger at rest at `--u0` (default 27.5) with a bumpless controller;
//! references start from the rest ΔR: `ramp` (the thesis ramp), `step` (0.25 cm at 1 s, 10 s),
//! `sine` (±0.25 cm at 0.1 Hz, 30 s) or a CSV file `t,r` (absolute ΔR in cm, from t = 0).
//! After the reference come a 10 s hold and a 0.25 cm step (`--no-checks` drops them). The
//! model is always simulated too (noise-free, about the same operating point) to show what it
//! predicted. In `--json`, `null` stands for a value that does not exist (no hold result after
//! a divergence, no settling).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use super::CliError;
use super::tune::load_model;
use crate::control::{AntiWindup, Gains, Pid, PidConfig, Tf};
use crate::external::ProcessPlant;
use crate::ident::Model;
use crate::plant::FingerDef;
use crate::sim::candidates::baseline_config;
use crate::sim::sweep::default_variations;
use crate::sim::{
    Evaluation, FingerSetup, Reference, RunMetrics, Scenario, SweepRow, Trace, simulate_model,
    sweep,
};

/// Flags of `softpid simulate`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    softpid simulate --model armax2.json --gains 66.58,816.4,1.357 --extra-integrator\n  \
    softpid simulate --model armax2.json --gains 66.58,816.4,1.357 --extra-integrator --dead-band 0.002 --baseline --baseline-model arx2.json\n  \
    softpid simulate --finger tip-mass.toml --model m.json --gains 40,300,0.5 --extra-integrator --reference step --out trace.csv --json")]
pub struct Args {
    /// A saved session: simulate its controller on its finger (see `run_session`).
    #[arg(long, value_name = "S.json")]
    pub session: Option<PathBuf>,
    /// Finger definition (TOML); default: the built-in somo-finger.toml.
    #[arg(long, value_name = "F.toml")]
    pub finger: Option<PathBuf>,
    /// Override one finger field, e.g. `joints.friction=0.2` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The identified model (JSON) the controller was designed on.
    #[arg(long, value_name = "M.json", required_unless_present = "session")]
    pub model: Option<PathBuf>,
    /// Controller gains kp,ki,kd (parallel form).
    #[arg(
        long,
        value_name = "KP,KI,KD",
        allow_hyphen_values = true,
        required_unless_present = "session"
    )]
    pub gains: Option<String>,
    /// Add the extra integrator Ts/(z−1) (the thesis controller; forward derivative).
    #[arg(long)]
    pub extra_integrator: bool,
    /// Integrator dead-band in cm (the integrators stop while |e| is below it).
    #[arg(long, default_value_t = 0.0)]
    pub dead_band: f64,
    /// Output limits lo,hi of the controller, or `none` to run it unlimited on purpose
    /// [default: the finger's input range (an external plant's: the tighter of the two)].
    #[arg(long, value_name = "LO,HI|none", allow_hyphen_values = true)]
    pub limits: Option<String>,
    /// Anti-windup with the limits: none, clamping or back-calculation (tracking time --tt).
    #[arg(long, default_value = "back-calculation")]
    pub anti_windup: String,
    /// Tracking time of back-calculation, s [default: √(Ti·Td), Ti without a derivative].
    #[arg(long)]
    pub tt: Option<f64>,
    /// Operating input u0 (the loop starts from the finger at rest there).
    #[arg(long, default_value_t = 27.5, allow_negative_numbers = true)]
    pub u0: f64,
    /// Reference: ramp, step, sine, or a CSV file `t,r`.
    #[arg(long, default_value = "ramp")]
    pub reference: String,
    /// Skip the hold and step checks after the reference.
    #[arg(long)]
    pub no_checks: bool,
    /// Plant: `finger`, `model` (the model itself, noise-free), or `exec:"COMMAND ARGS"`, a plant
    /// process speaking the plant protocol (docs/architecture.md §3.11).
    #[arg(long, value_name = "finger|model|exec:CMD", default_value = "finger")]
    pub plant: String,
    /// Longest wait for each reply of an external plant, s.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub plant_timeout: f64,
    /// With --session and an external plant: also run the session's candidates that qualified
    /// on the simulated finger there (the nominal scenario only).
    #[arg(long, requires = "session")]
    pub candidates: bool,
    /// With --candidates: run the candidates that did not qualify on the simulated finger too
    /// (on a real finger, only when you are sure it is safe).
    #[arg(long, requires = "candidates")]
    pub unqualified: bool,
    /// With --session and an external plant: qualify the session's controller on the plant as
    /// on the simulated finger (the thesis ramp, hold and +0.25 cm step; a contact and a
    /// −0.25 cm step; a +0.25 cm step from the ramp's top; docs/architecture.md §3.10), beside
    /// the same runs on the session's finger. The contact needs a plant that takes a tip force.
    #[arg(long, requires = "session", conflicts_with = "candidates")]
    pub qualify: bool,
    /// With --qualify: also the plant cases, `all` or a comma-separated list such as
    /// `friction-2,u0-20`; each starts the plant command with the case's finger overrides
    /// appended as `--set KEY=VALUE` (adapters built from a finger TOML take them) at the
    /// case's operating input.
    #[arg(long, requires = "qualify", value_name = "all|CASES")]
    pub cases: Option<String>,
    /// Compare with the baseline (ZN PI on an ARX model, type 1).
    #[arg(long)]
    pub baseline: bool,
    /// The ARX model of the baseline (JSON); default: ARX(2,2) fitted on the thesis PRBS
    /// experiment run on this finger.
    #[arg(long, value_name = "ARX.json")]
    pub baseline_model: Option<PathBuf>,
    /// Also run the robustness sweep (stiffness, tip mass, friction, noise) in parallel.
    #[arg(long)]
    pub sweep: bool,
    /// Write the trace as CSV (t,r,y,u,e,saturated; plus the baseline's y,u with --baseline).
    #[arg(long, value_name = "trace.csv")]
    pub out: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A finite number or null.
pub fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn opt(x: Option<f64>) -> Value {
    x.map_or(Value::Null, num)
}

/// The `metrics` object of docs/architecture.md §5 (plus the details).
pub fn metrics_json(m: &RunMetrics) -> Value {
    let h = m.hold;
    let s = m.step;
    json!({
        "stable": m.stable,
        "diverged_at": opt(m.diverged_at),
        "rmse": num(m.main.rmse),
        "rmse_after_first_flip": num(m.after_first_flip.rmse),
        "iae": num(m.main.iae),
        "ise": num(m.main.ise),
        "max_abs_error": num(m.main.max_abs_error),
        "max_abs_error_after_first_flip": num(m.after_first_flip.max_abs_error),
        "control_effort": num(m.main.control_effort),
        "saturated_s": num(m.main.saturated_s),
        "hold_ptp": opt(h.map(|h| h.ptp_y)),
        "hold_ptp_u": opt(h.map(|h| h.ptp_u)),
        "hold_freq_hz": opt(h.map(|h| h.freq_y_hz)),
        "hold_freq_u_hz": opt(h.map(|h| h.freq_u_hz)),
        "hold_amplitude": opt(h.map(|h| h.amp_y)),
        "hunting": m.hunting(),
        "step_ok": m.step_ok(),
        "step_diverged": s.map(|s| s.diverged),
        "step_overshoot_pct": opt(s.map(|s| s.overshoot_pct)),
        "step_settling_s": opt(s.and_then(|s| s.settling_time)),
        "main_step_overshoot_pct": opt(m.main_step.map(|x| x.0)),
        "main_step_settling_s": opt(m.main_step.and_then(|x| x.1)),
        "segments": m.segments.iter().map(|g| json!({"start": num(g.start), "end": num(g.end), "mean_error": num(g.mean_error)})).collect::<Vec<_>>(),
    })
}

/// Gains as a JSON object.
pub fn gains_json(c: &PidConfig) -> Value {
    json!({"kp": num(c.kp), "ki": num(c.ki), "kd": num(c.kd)})
}

/// Parse `kp,ki,kd`.
pub fn parse_gains(s: &str) -> Result<Gains, CliError> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| CliError::bad(format!("--gains expects kp,ki,kd, got `{s}`")))?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        return Err(CliError::bad(format!(
            "--gains expects three finite numbers kp,ki,kd, got `{s}`"
        )));
    }
    Ok(Gains {
        kp: v[0],
        ki: v[1],
        kd: v[2],
    })
}

/// The finger of `--finger` and `--set` (default: the built-in SoMo finger).
pub fn finger_def(path: Option<&Path>, set: &[String]) -> Result<FingerDef, CliError> {
    let mut def = match path {
        Some(p) => FingerDef::load(p)?,
        None => FingerDef::default_finger(),
    };
    for kv in set {
        let (k, v) = kv.split_once('=').ok_or_else(|| {
            CliError::bad(format!(
                "--set {kv}: expected KEY=VALUE, e.g. joints.friction=0.2"
            ))
        })?;
        def.set(k.trim(), v.trim())?;
    }
    Ok(def)
}

fn reference_from(arg: &str, start: f64) -> Result<(Reference, String), CliError> {
    Ok(match arg {
        "ramp" => (Reference::thesis_ramp(start), "ramp".into()),
        "step" => (Reference::default_step(start, 0.25), "step".into()),
        "sine" => (Reference::default_sine(start), "sine".into()),
        f if f.to_ascii_lowercase().ends_with(".csv") => (
            Reference::load_csv(Path::new(f))
                .map_err(|e| CliError::bad(format!("--reference {e}")))?,
            f.to_string(),
        ),
        other => {
            return Err(CliError::bad(format!(
                "--reference must be ramp, step, sine or a .csv file, got `{other}`"
            )));
        }
    })
}

fn trace_csv(t: &Trace, base: Option<&Trace>) -> String {
    let mut s = String::with_capacity(t.samples.len() * 64);
    s.push_str("t,r,y,u,e,saturated");
    if base.is_some() {
        s.push_str(",y_baseline,u_baseline");
    }
    s.push('\n');
    for (k, x) in t.samples.iter().enumerate() {
        let _ = write!(
            s,
            "{},{},{},{},{},{}",
            x.t,
            x.r,
            x.y,
            x.u,
            x.e,
            u8::from(x.saturated)
        );
        if let Some(b) = base {
            match b.samples.get(k) {
                Some(bx) => {
                    let _ = write!(s, ",{},{}", bx.y, bx.u);
                }
                None => s.push_str(",,"),
            }
        }
        s.push('\n');
    }
    s
}

/// Width of the name column of [`table_row`] and [`table_header`].
pub const NAME_WIDTH: usize = 38;

/// One line of the text table for a run.
pub fn table_row(name: &str, m: &RunMetrics) -> String {
    table_row_width(name, m, NAME_WIDTH)
}

/// [`table_row`] with a name column `w` characters wide.
pub fn table_row_width(name: &str, m: &RunMetrics, w: usize) -> String {
    let f = |x: Option<f64>| x.map_or("—".to_string(), |v| format!("{v:.5}"));
    format!(
        "{name:<w$} {:>7} {:>9} {:>9} {:>9} {:>9} {:>7} {:>8} {:>6}",
        if m.stable { "yes" } else { "NO" },
        f(Some(m.main.rmse)),
        f(Some(m.after_first_flip.rmse)),
        f(Some(m.main.max_abs_error)),
        f(m.hold.map(|h| h.line_ptp())),
        // The dominant line of a residual that is not there means nothing.
        m.hold
            .filter(|h| h.line_ptp() >= 0.1 * crate::sim::HUNT_2A)
            .map_or("—".to_string(), |h| format!("{:.2}", h.freq_y_hz)),
        if m.hunting() {
            "HUNTS"
        } else if !m.holds_still() {
            "margin"
        } else {
            "no"
        },
        if m.step_ok() { "ok" } else { "FAILS" },
    )
}

/// The robust qualification as a text table: one row per candidate that reached it, one
/// column per plant (the nominal finger first): the ramp RMSE after the first flip (cm) when
/// the plant passes, `FAIL` when it fails, `—` when not run; then the worst case.
pub fn robust_table(cands: &[crate::sim::CandidateResult]) -> String {
    use std::fmt::Write as _;
    let rows: Vec<_> = cands
        .iter()
        .filter_map(|c| c.robust.as_ref().map(|r| (c, r)))
        .filter(|(_, r)| r.nominal.is_some())
        .collect();
    let Some(cases) = rows
        .iter()
        .map(|(_, r)| &r.cases)
        .max_by_key(|c| c.len())
        .map(|c| c.iter().map(|x| x.case.name.clone()).collect::<Vec<_>>())
    else {
        return "robust qualification: no candidate passed the nominal finger".into();
    };
    let w = rows
        .iter()
        .map(|(c, _)| c.candidate.name.chars().count())
        .max()
        .unwrap_or(0)
        .max(NAME_WIDTH);
    let mut s = String::from(
        "robust qualification (ramp RMSE after the first flip, cm; FAIL: a check fails there; —: not run)\n",
    );
    let _ = write!(s, "{:<w$} {:>10}", "controller", "nominal");
    for c in &cases {
        let _ = write!(s, " {:>10}", case_header(c));
    }
    let _ = writeln!(s, " {:>10}", "worst");
    for (c, r) in rows {
        let cell = |pass: bool, rmse: Option<f64>| match (pass, rmse) {
            (true, Some(v)) => format!("{v:.5}"),
            (false, Some(_)) => "FAIL".to_string(),
            _ => "—".to_string(),
        };
        let nominal_pass = r.nominal.as_ref().is_some_and(|n| n.passes());
        let _ = write!(
            s,
            "{:<w$} {:>10}",
            c.candidate.name,
            cell(nominal_pass, Some(c.metrics.after_first_flip.rmse))
        );
        for i in 0..cases.len() {
            let v = r
                .cases
                .get(i)
                .map_or("—".to_string(), |x| cell(x.passes(), x.rmse()));
            let _ = write!(s, " {v:>10}");
        }
        let _ = writeln!(
            s,
            " {:>10}",
            if r.cases.is_empty() {
                "—".to_string()
            } else {
                format!("{:.5}", r.worst_rmse)
            }
        );
    }
    s
}

/// The header of [`table_row`].
pub fn table_header() -> String {
    table_header_width(NAME_WIDTH)
}

/// [`table_header`] over a name column `w` characters wide.
pub fn table_header_width(w: usize) -> String {
    format!(
        "{:<w$} {:>7} {:>9} {:>9} {:>9} {:>9} {:>7} {:>8} {:>6}\n{}",
        "controller",
        "stable",
        "rmse",
        "rmse>flip",
        "max|e|",
        "hold 2A",
        "hold Hz",
        "hunting",
        "step",
        "-".repeat(w + 74)
    )
}

/// A plant case's name in at most 10 characters, for a column header
/// (`friction ×0.5` → `fric-0.5`, `noise 0.002 cm, seed 1` → `noise-s1`, `u₀ = 20` → `u0-20`).
fn case_header(name: &str) -> String {
    let slug = crate::sim::qualify::PlantCase {
        name: name.to_string(),
        ..crate::sim::qualify::PlantCase::nominal()
    }
    .slug();
    let short = slug
        .replace("friction", "fric")
        .replace("stiffness", "stiff")
        .replace("tip-mass-", "tip-")
        .replace("-g", "g")
        .replace("noise-0.002-cm-seed-", "noise-s");
    short.chars().take(10).collect()
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<(), CliError> {
    let external = args.plant.trim().starts_with("exec:");
    if external && (args.sweep || args.finger.is_some() || !args.set.is_empty()) {
        return Err(CliError::bad(format!(
            "--sweep, --finger and --set apply to the built-in finger, not to --plant {}",
            args.plant
        )));
    }
    if args.candidates && !external {
        return Err(CliError::bad(
            "--candidates runs the session's candidates on an external plant: give --plant exec:…",
        ));
    }
    if args.qualify && !external {
        return Err(CliError::bad(
            "--qualify runs the robust qualification on an external plant: give --plant exec:… (`softpid run` qualifies on the simulated finger)",
        ));
    }
    if let Some(path) = &args.session {
        if external && args.qualify {
            return run_session_qualify(&args, path);
        }
        if external {
            return run_session_external(&args, path);
        }
        return run_session(&args, path);
    }
    let model_path = args
        .model
        .as_ref()
        .ok_or_else(|| CliError::bad("--model is required without --session"))?;
    let model = load_model(model_path)?;
    if model.nk == 0 {
        return Err(CliError::bad(format!(
            "model file {}: nk = 0 (direct feedthrough) cannot close a sampled loop; models of the finger have nk ≥ 1 (docs/architecture.md §3)",
            model_path.display()
        )));
    }
    let gains = parse_gains(
        args.gains
            .as_deref()
            .ok_or_else(|| CliError::bad("--gains is required without --session"))?,
    )?;
    if !(args.dead_band.is_finite() && args.dead_band >= 0.0) {
        return Err(CliError::bad(format!(
            "--dead-band must be a number ≥ 0 (cm), got {}",
            args.dead_band
        )));
    }
    let limits = match args.limits.as_deref().map(str::trim) {
        None | Some("none") => None,
        Some(s) => {
            let v: Vec<f64> = s
                .split(',')
                .map(|t| t.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| CliError::bad(format!("--limits expects lo,hi, got `{s}`")))?;
            if v.len() != 2 || !(v[0].is_finite() && v[1].is_finite() && v[0] < v[1]) {
                return Err(CliError::bad(format!(
                    "--limits expects two finite numbers lo < hi, got `{s}`"
                )));
            }
            Some((v[0], v[1]))
        }
    };
    if let Some(tt) = args.tt
        && !(tt.is_finite() && tt > 0.0)
    {
        return Err(CliError::bad(format!(
            "--tt must be a positive number of seconds, got {tt}"
        )));
    }
    let anti_windup =
        AntiWindup::from_name(&args.anti_windup, args.tt.unwrap_or(1.0)).ok_or_else(|| {
            CliError::bad(format!(
                "--anti-windup must be one of {}, got `{}`",
                AntiWindup::NAMES.join(", "),
                args.anti_windup
            ))
        })?;
    let on_model = match args.plant.as_str() {
        "finger" => false,
        "model" => true,
        _ if external => false,
        other => {
            return Err(CliError::bad(format!(
                "--plant must be finger, model or exec:\"COMMAND ARGS\", got `{other}`"
            )));
        }
    };
    if !args.u0.is_finite() {
        return Err(CliError::bad("--u0 must be a finite number"));
    }
    let base = if args.extra_integrator {
        PidConfig::thesis(gains.kp, gains.ki, gains.kd, model.ts)
    } else {
        PidConfig::new(gains.kp, gains.ki, gains.kd, model.ts)
    };
    let mut cfg = PidConfig {
        dead_band: args.dead_band,
        limits,
        anti_windup,
        ..base
    };
    if args.tt.is_none()
        && let AntiWindup::BackCalculation { .. } = cfg.anti_windup
    {
        cfg.anti_windup = AntiWindup::BackCalculation {
            tt: cfg.default_tracking_time(),
        };
    }
    let pid = Pid::new(cfg.clone()).map_err(|e| CliError::bad(format!("--gains: {e}")))?;
    let baseline_model: Option<Model> = match (&args.baseline, &args.baseline_model) {
        (false, _) => None,
        (true, Some(p)) => Some(load_model(p)?),
        (true, None) => None,
    };
    if external {
        if args.baseline {
            return Err(CliError::bad(
                "--baseline runs on the built-in finger or the model; run the baseline's gains on the external plant with --gains",
            ));
        }
        return run_external(&args, &pid, &model);
    }
    let def = finger_def(args.finger.as_deref(), &args.set)?;
    // Without --limits the controller meets the finger's input range.
    let pid = limited(&args, pid, def.input_range())?;
    let setup = FingerSetup {
        u0: args.u0,
        ..FingerSetup::new(def)
    };
    super::plausibility::simulate(&args, &setup, model.ts);
    // Without --baseline-model, the baseline's ARX(2,2) comes from the thesis experiment run
    // on this finger now, with the design model's delay.
    let baseline_model = match (args.baseline, baseline_model) {
        (true, None) => Some(
            crate::sim::candidates::baseline_from_finger(
                &setup,
                &crate::experiment::PrbsDesign::default(),
                (2, 2),
                Some(model.nk),
                true,
            )?
            .model,
        ),
        (_, m) => m,
    };
    let y0 = setup.rest_delta_r()?;
    let (main, ref_name) = reference_from(&args.reference, y0)?;
    let scenario = if args.no_checks {
        Scenario::plain(main)
    } else {
        Scenario::with_checks(main)
    };
    scenario
        .validate()
        .map_err(|e| CliError::bad(format!("--reference: {e}")))?;
    // A reference the actuator cannot reach is refused, with the operating point that centres it.
    let (scenario, laid) = setup.lay_checks(&scenario)?;
    if !on_model
        && let Err(u) = setup.check_reach(
            &scenario,
            &format!(
                "--reference {} from u₀ = {}",
                args.reference,
                crate::sim::reach::short(args.u0)
            ),
        )?
    {
        return Err(CliError::bad(u.to_string()));
    }

    let run_one = |pid: &Pid, m: &Model| -> Result<Evaluation, CliError> {
        if on_model {
            simulate_model(m, setup.u0, y0, pid, &scenario).map_err(CliError::bad)
        } else {
            setup.simulate(pid, &scenario).map_err(CliError::bad)
        }
    };
    let ev = run_one(&pid, &model)?;
    let predicted = simulate_model(&model, setup.u0, y0, &pid, &scenario)?;
    let g_static = setup.static_gain()?;

    let mut notes: Vec<String> = Vec::new();
    let baseline = match &baseline_model {
        None => None,
        Some(arx) => {
            let bcfg = baseline_config(arx, "the baseline model")?;
            let bpid = Pid::new(bcfg.clone()).map_err(CliError::internal)?;
            let bev = run_one(&bpid, arx)?;
            let g1 = Tf::from_model(arx)?.dc_gain().unwrap_or(f64::NAN);
            let slope = match scenario.main {
                Reference::Ramp { slope, .. } => Some(slope.abs()),
                _ => None,
            };
            let predicted_err = slope.map(|v| {
                if on_model {
                    v / (bcfg.ki * g1)
                } else {
                    v / (bcfg.ki * g_static)
                }
            });
            let measured = bev.metrics.measured_ramp_error();
            let on_model_err = slope.map(|v| v / (bcfg.ki * g1));
            Some((bcfg, bev, predicted_err, measured, on_model_err))
        }
    };
    notes.extend(laid);
    if let Some((lo, hi)) = pid.config().limits {
        notes.push(format!(
            "output limited to {} with {}",
            crate::sim::reach::range_text((lo, hi)),
            pid.config().anti_windup.describe()
        ));
    } else if setup.def.input_range().is_some() {
        notes.push("output limits removed on purpose (--limits none): the finger clamps its input to its range while the controller's integrator runs free".into());
    }
    if ev.trace.diverged() {
        notes.push(format!(
            "the loop diverged at t = {:.2} s ({:?})",
            ev.trace.divergence_time().unwrap_or(f64::NAN),
            ev.trace.status
        ));
    }
    let sweep_rows: Option<Vec<SweepRow>> = if args.sweep {
        let vars = default_variations(&setup);
        let quiet = args.json;
        let rows = sweep(
            &setup,
            &pid,
            &scenario,
            &vars,
            &|d, n| {
                if !quiet {
                    eprint!("\rsweep {d}/{n}");
                }
            },
            &|| false,
        )?;
        if !quiet {
            eprintln!();
        }
        Some(rows)
    } else {
        None
    };

    if let Some(out) = &args.out {
        let text = trace_csv(&ev.trace, baseline.as_ref().map(|b| &b.1.trace));
        crate::experiment::write_atomic(out, text.as_bytes())
            .map_err(|e| CliError::bad(format!("--out {}: {e}", out.display())))?;
    }

    let plant_name = if on_model {
        format!("model {}", model_path.display())
    } else {
        setup.def.name.clone()
    };
    if args.json {
        let doc = json!({
            "plant": plant_name,
            "model": model_path.display().to_string(),
            "reference": ref_name,
            "u0": num(setup.u0),
            "rest_delta_r": num(y0),
            "static_gain": num(g_static),
            "gains": gains_json(&cfg),
            "extra_integrator": cfg.extra_integrator,
            "dead_band": num(cfg.dead_band),
            "stable": ev.metrics.stable,
            "metrics": metrics_json(&ev.metrics),
            "model_prediction": metrics_json(&predicted.metrics),
            "baseline": baseline.as_ref().map(|(c, b, pe, me, pm)| json!({
                "gains": gains_json(c),
                "stable": b.metrics.stable,
                "metrics": metrics_json(&b.metrics),
                "ramp_error": opt(*me),
                "ramp_error_predicted": opt(*pe),
                "ramp_error_on_model_slope_over_kv": opt(*pm),
            })),
            "sweep": sweep_rows.as_ref().map(|rows| rows.iter().map(|r| json!({
                "variation": r.variation.name,
                "metrics": r.result.as_ref().ok().map(metrics_json),
                "error": r.result.as_ref().err(),
            })).collect::<Vec<_>>()),
            "out": args.out.as_ref().map(|p| p.display().to_string()),
            "notes": notes,
        });
        let s = serde_json::to_string_pretty(&doc).map_err(CliError::internal)?;
        println!("{s}");
        return Ok(());
    }
    println!(
        "plant {plant_name}, operating input {} (rest ΔR {y0:.4} cm, static gain {g_static:.5} cm/unit), reference {ref_name}{}",
        setup.u0,
        if args.no_checks {
            ""
        } else {
            " + 10 s hold + 0.25 cm step"
        }
    );
    println!(
        "controller kp = {:.6}  ki = {:.6}  kd = {:.6}  extra integrator: {}  dead-band: {} cm",
        cfg.kp, cfg.ki, cfg.kd, cfg.extra_integrator, cfg.dead_band
    );
    println!();
    println!("{}", table_header());
    println!("{}", table_row("controller", &ev.metrics));
    println!(
        "{}",
        table_row("  same, predicted on its model", &predicted.metrics)
    );
    if let Some((c, b, pe, me, _)) = &baseline {
        println!(
            "{}",
            table_row(
                &format!("baseline ZN PI ({:.3}, {:.3})", c.kp, c.ki),
                &b.metrics
            )
        );
        if let (Some(p), Some(m)) = (pe, me) {
            println!(
                "\nbaseline ramp error {m:.6} cm vs slope/(ki·g) = {p:.6} cm ({:+.2} %)",
                100.0 * (m - p) / p
            );
        }
    }
    if let Some(rows) = &sweep_rows {
        println!("\nrobustness sweep\n{}", table_header());
        for r in rows {
            match &r.result {
                Ok(m) => println!("{}", table_row(&r.variation.name, m)),
                Err(e) => println!("{:<38} error: {e}", r.variation.name),
            }
        }
    }
    for n in notes {
        println!("note: {n}");
    }
    if let Some(out) = &args.out {
        println!("wrote {}", out.display());
    }
    Ok(())
}

/// `--session S.json`: the session's own controller, model and finger (the finger can be
/// replaced with `--finger` or edited with `--set`), run by the session's simulation step
/// (thesis ramp, hold and step checks, the session's baseline and robustness settings;
/// `--sweep` turns the robustness table on). The session file is not modified.
fn run_session(args: &Args, path: &Path) -> Result<(), CliError> {
    let mut s = super::load_session(path)?;
    if args.finger.is_some() || !args.set.is_empty() {
        let def = match &args.finger {
            Some(p) => finger_def(Some(p), &args.set)?,
            None => {
                let mut def = s.finger.definition.clone();
                for kv in &args.set {
                    let (k, v) = kv.split_once('=').ok_or_else(|| {
                        CliError::bad(format!(
                            "--set {kv}: expected KEY=VALUE, e.g. joints.friction=0.2"
                        ))
                    })?;
                    def.set(k.trim(), v.trim())?;
                }
                def
            }
        };
        s.finger.definition = def;
        if let Some(p) = &args.finger {
            s.finger.source = Some(p.display().to_string());
        }
    }
    if args.sweep {
        s.simulation.settings.robustness = true;
    }
    let work = crate::session::plausibility::simulation(&s, s.simulation.settings.robustness);
    super::plausibility::session(&s, &work);
    crate::session::pipeline::simulate(&mut s)
        .map_err(|e| CliError::bad(format!("session {}: {e}", path.display())))?;
    let r = s
        .simulation
        .result
        .as_ref()
        .ok_or_else(|| CliError::internal("the simulation step stored no result"))?;
    if args.json {
        let pid = s.controller.result.as_ref().map(|c| &c.pid);
        let adopted = s.verification.adopted.as_ref();
        let doc = json!({
            "session": path.display().to_string(),
            "controller": adopted.map_or("the Tune step's controller (not verified on the plant)".to_string(), |a| a.name.clone()),
            "verified": adopted.is_some_and(|a| a.verified),
            "gains": pid.map(gains_json),
            "extra_integrator": pid.map(|p| p.extra_integrator),
            "dead_band": pid.map(|p| num(p.dead_band)),
            "stable": r.controller.metrics.stable,
            "metrics": metrics_json(&r.controller.metrics),
            "baseline": r.baseline.as_ref().map(|b| metrics_json(&b.evaluation.metrics)),
            "sweep": r.robustness.iter().map(|row| json!({
                "name": row.name,
                "metrics": row.metrics.as_ref().map(metrics_json),
                "error": row.error,
            })).collect::<Vec<_>>(),
        });
        println!("{doc}");
    } else {
        println!(
            "session {}: rest ΔR {:.4} cm, static gain {:.5} cm/unit",
            path.display(),
            r.rest_delta_r,
            r.static_gain
        );
        if let Some(c) = &s.controller.result {
            let a = s.verification.adopted.as_ref();
            println!(
                "controller: {} (kp = {}, ki = {}, kd = {}, dead-band {} cm){}",
                a.map_or("the Tune step's", |a| a.name.as_str()),
                c.pid.kp,
                c.pid.ki,
                c.pid.kd,
                c.pid.dead_band,
                if a.is_some_and(|a| a.verified) {
                    ""
                } else {
                    " — NOT VERIFIED on the plant"
                }
            );
        }
        println!("{}", table_header());
        println!("{}", table_row("session controller", &r.controller.metrics));
        if let Some(b) = &r.baseline {
            println!("{}", table_row("baseline", &b.evaluation.metrics));
        }
        for row in &r.robustness {
            match &row.metrics {
                Some(m) => println!("{}", table_row(&row.name, m)),
                None => println!("{:<38} {}", row.name, row.error.as_deref().unwrap_or("—")),
            }
        }
    }
    Ok(())
}

/// Start the external plant of `--plant exec:…` for a loop at sample time `ts`.
fn start_external(args: &Args, ts: f64) -> Result<ProcessPlant, CliError> {
    super::experiment::external_plant(&args.plant, args.plant_timeout, ts, args.u0)?
        .ok_or_else(|| CliError::internal("external plant expected"))
}

/// Print one JSON document or the metrics table of a run on an external plant; a plant
/// failure is an error (exit 2) after the table.
fn finish_external(
    args: &Args,
    plant: &ProcessPlant,
    u0: f64,
    rest: f64,
    rows: &[(String, &RunMetrics)],
    failure: Option<&str>,
    doc: serde_json::Value,
) -> Result<(), CliError> {
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).map_err(CliError::internal)?
        );
    } else {
        println!(
            "plant {} (external), operating input {} (rest ΔR {rest:.4} cm), input clamped {} times",
            plant.describe(),
            u0,
            plant.clamped()
        );
        println!("{}", table_header());
        for (name, m) in rows {
            println!("{}", table_row(name, m));
        }
    }
    match failure {
        Some(f) => Err(CliError::bad(f)),
        None => Ok(()),
    }
}

/// One controller on an external plant (`--plant exec:…` with `--model` and `--gains`): the
/// reference starts at the plant's own rest ΔR at `--u0`; the model's prediction beside it.
/// `pid` with the output limits of the input `range` when `--limits` is not given (its
/// anti-windup as the flags say); unchanged with `--limits LO,HI` or `--limits none`.
fn limited(args: &Args, pid: Pid, range: Option<(f64, f64)>) -> Result<Pid, CliError> {
    match (args.limits.is_none(), range) {
        (true, Some(r)) => Pid::new(PidConfig {
            limits: Some(r),
            ..pid.config().clone()
        })
        .map_err(|e| CliError::bad(format!("--gains: {e}"))),
        _ => Ok(pid),
    }
}

fn run_external(args: &Args, pid: &Pid, model: &Model) -> Result<(), CliError> {
    let mut plant = start_external(args, model.ts)?;
    let hello = &plant.hello().input;
    let pid = &limited(args, pid.clone(), Some((hello.min, hello.max)))?;
    // Validate the reference before the plant moves.
    reference_from(&args.reference, 0.0)?;
    let scenario_at = |r0: f64| {
        let (main, _) = reference_from(&args.reference, r0)
            .unwrap_or_else(|_| (Reference::thesis_ramp(r0), "ramp".to_string()));
        if args.no_checks {
            Scenario::plain(main)
        } else {
            Scenario::with_checks(main)
        }
    };
    let (ev, rest) =
        crate::external::run_closed_loop(&mut plant, pid, args.u0, &scenario_at, &mut |_, _| {})?;
    plant.close();
    let predicted = simulate_model(model, args.u0, rest, pid, &scenario_at(rest))?;
    if let Some(out) = &args.out {
        let text = trace_csv(&ev.trace, None);
        crate::experiment::write_atomic(out, text.as_bytes())
            .map_err(|e| CliError::bad(format!("--out {}: {e}", out.display())))?;
    }
    let doc = json!({
        "plant": plant.describe(),
        "external": true,
        "rest_delta_r": num(rest),
        "gains": gains_json(pid.config()),
        "stable": ev.metrics.stable,
        "metrics": metrics_json(&ev.metrics),
        "model_prediction": metrics_json(&predicted.metrics),
        "clamped": plant.clamped(),
        "failure": ev.trace.failure,
    });
    finish_external(
        args,
        &plant,
        args.u0,
        rest,
        &[
            ("controller".to_string(), &ev.metrics),
            (
                "  same, predicted on its model".to_string(),
                &predicted.metrics,
            ),
        ],
        ev.trace.failure.as_deref(),
        doc,
    )
}

/// `--session S.json --plant exec:…`: the session's controller on the external plant (the
/// thesis scenario from the plant's rest), beside its result on the session's finger; with
/// `--candidates`, the session's candidates too (the qualified ones, or all with
/// `--unqualified`), each with its verdict there and on the simulated finger.
fn run_session_external(args: &Args, path: &Path) -> Result<(), CliError> {
    let s = super::load_session(path)?;
    let c = s.controller.result.as_ref().ok_or_else(|| {
        CliError::bad(format!(
            "session {}: it has no tuned controller to run",
            path.display()
        ))
    })?;
    let pid = Pid::new(c.pid.clone())
        .map_err(|e| CliError::bad(format!("session {}: {e}", path.display())))?;
    let u0 = s.simulation.settings.u0;
    let mut plant = start_external(args, pid.config().ts)?;
    let (ev, rest) =
        crate::external::run_closed_loop(&mut plant, &pid, u0, &Scenario::thesis, &mut |_, _| {})?;
    let name = s
        .verification
        .adopted
        .as_ref()
        .map_or("the Tune step's controller".to_string(), |a| a.name.clone());
    let cands = match (&s.verification.result, args.candidates) {
        (Some(v), true) if ev.trace.failure.is_none() => crate::external::check_candidates(
            &mut plant,
            &v.candidates,
            u0,
            args.unqualified,
            &mut |d, n| {
                if !args.json {
                    eprint!("\rcandidates on the plant {d}/{n}");
                }
            },
        ),
        (None, true) => {
            return Err(CliError::bad(format!(
                "session {}: --candidates needs the plant verification step run",
                path.display()
            )));
        }
        _ => Vec::new(),
    };
    if args.candidates && !args.json {
        eprintln!();
    }
    plant.close();
    let finger = s.simulation.result.as_ref().map(|r| &r.controller.metrics);
    let doc = json!({
        "session": path.display().to_string(),
        "plant": plant.describe(),
        "external": true,
        "controller": name,
        "rest_delta_r": num(rest),
        "stable": ev.metrics.stable,
        "metrics": metrics_json(&ev.metrics),
        "verdict": crate::external::check::verdict(&ev.metrics, ev.trace.failure.as_deref()),
        "on_the_session_finger": finger.map(metrics_json),
        "candidates": cands.iter().map(|r| json!({
            "name": r.name,
            "qualified_in_simulation": r.qualified_in_simulation,
            "passes": r.passes,
            "verdict": r.verdict,
            "metrics": r.metrics.as_ref().map(metrics_json),
        })).collect::<Vec<_>>(),
        "clamped": plant.clamped(),
        "failure": ev.trace.failure,
    });
    let mut rows = vec![(format!("{name} on the plant"), &ev.metrics)];
    if let Some(m) = finger {
        rows.push(("  same on the session's finger".to_string(), m));
    }
    let result = finish_external(
        args,
        &plant,
        u0,
        rest,
        &rows,
        ev.trace.failure.as_deref(),
        doc,
    );
    if !args.json && !cands.is_empty() {
        println!(
            "\ncandidates on the plant (nominal scenario; ✓: qualified on the simulated finger)"
        );
        let mut held_back = 0;
        for r in &cands {
            if r.metrics.is_none() && !r.qualified_in_simulation && !args.unqualified {
                held_back += 1;
                continue;
            }
            println!(
                "  {} {:<40} {}",
                if r.qualified_in_simulation {
                    "✓"
                } else {
                    " "
                },
                r.name,
                r.verdict
            );
        }
        if held_back > 0 {
            println!(
                "  {held_back} more did not qualify on the simulated finger and were not run (--unqualified runs them)"
            );
        }
    }
    result
}

/// `--session S.json --plant exec:… --qualify [--cases …]`: the session's controller through
/// the robust qualification's runs on plant processes (`session::pipeline::qualify_on_plant`),
/// each plant beside its simulated twin. Checks that fail are a result (exit 0); a plant that
/// could not run is an error (exit 2) after the table. The session file is not modified.
fn run_session_qualify(args: &Args, path: &Path) -> Result<(), CliError> {
    let s = super::load_session(path)?;
    if !(args.plant_timeout.is_finite() && args.plant_timeout > 0.0) {
        return Err(CliError::bad(format!(
            "--plant-timeout {}: give a positive number of seconds",
            args.plant_timeout
        )));
    }
    if let Some(sel) = &args.cases {
        // Refuse a bad selector before any plant starts.
        let set =
            crate::sim::qualify::qualification_set(&crate::session::pipeline::finger_setup(&s));
        crate::sim::qualify::select_cases(&set, sel)
            .map_err(|e| CliError::bad(format!("--cases {sel}: {e}")))?;
    }
    let crate::external::PlantSource::Exec(cmd) = crate::external::PlantSource::parse(&args.plant)
        .map_err(|e| CliError::bad(format!("--plant {e}")))?
    else {
        return Err(CliError::internal("external plant expected"));
    };
    let opts = crate::external::ExternalOptions {
        step_timeout: std::time::Duration::from_secs_f64(args.plant_timeout),
        echo_stderr: !args.json,
        ..Default::default()
    };
    let json_out = args.json;
    if !json_out {
        eprintln!(
            "qualifying the session's controller on `{}`, two plants at a time",
            cmd.line
        );
    }
    let check = crate::session::pipeline::qualify_on_plant(
        &s,
        &cmd.line,
        &opts,
        args.cases.as_deref(),
        &|k, n, case| {
            if !json_out {
                eprintln!("  {k}/{n} done: {case}");
            }
        },
        &|| false,
    )
    .map_err(|e| CliError::bad(format!("session {}: {e}", path.display())))?;
    let failed: Vec<String> = check
        .rows
        .iter()
        .filter_map(|r| {
            r.plant
                .as_ref()
                .err()
                .map(|e| format!("{}: {e}", r.case.name))
        })
        .collect();
    if json_out {
        let doc = json!({
            "session": path.display().to_string(),
            "controller": check.controller,
            "plant_command": check.command,
            "plants": serde_json::to_value(&check.rows).map_err(CliError::internal)?,
            "all_pass": check.all_pass(),
            "verdicts_agree": check.rows.iter().all(crate::external::check::PlantQualification::verdicts_agree),
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).map_err(CliError::internal)?
        );
    } else {
        print!("{}", crate::external::check::qualification_table(&check));
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(CliError::bad(format!(
            "session {}: the qualification could not run on every plant ({})",
            path.display(),
            failed.join("; ")
        )))
    }
}
