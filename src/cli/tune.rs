//! `softpid tune`: ultimate point, tuning rule or optimiser, and loop analysis of a discrete
//! PID on a model file (docs/architecture.md §5).
//!
//! The ultimate point (ku, ωu in rad/s, Pu in s) is that of the P-only loop kp·G, or
//! kp·Ts/(z−1)·G with `--extra-integrator` (the thesis workflow). The chosen rule turns it
//! into gains in the parallel form C = kp + ki·Ts/(z−1) + kd·(z−1)/Ts; `--gains` overrides
//! the rule. The report covers the loop L = C·G (times Ts/(z−1) with the extra integrator)
//! exactly as the closed-loop runner simulates it; `stable_gain_factors` lists the open
//! intervals of a factor K on the whole loop (K = 1 is the design) with a stable closed
//! loop, `[lo, null]` meaning unbounded. In `--json`, `null` stands for an
//! infinite or absent value (no finite ultimate gain, infinite margin or error constant);
//! the `notes` array says which.

use std::path::PathBuf;

use serde_json::{Value, json};

use super::CliError;
use crate::control::design::{
    ControllerSettings, DesignError, RAMP_SLOPE, STEP_SECONDS, TuningMethod, analyse, design,
    p_only_loop, tradeoff_bounds,
};
use crate::control::optimise::{OptimiseOptions, tradeoff};
use crate::control::response::step_metrics;
use crate::control::robust::robust_check;
use crate::control::{Derivative, Gains, Integrator, LocusProblem, Pid, Tf, TuningRule};
use crate::ident::Model;

/// Flags of `softpid tune`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (JSON: structure, ts, nk, a, b, c).
    #[arg(long, value_name = "MODEL.json")]
    pub model: PathBuf,
    /// Tuning method: zn, zn-pi, zn-p, tyreus-luyben, tyreus-luyben-pi, pessen,
    /// some-overshoot, no-overshoot, optimise (alias optimize).
    #[arg(long, default_value = "zn")]
    pub method: String,
    /// Add the extra integrator Ts/(z−1) (type-2 loop, zero ramp error).
    #[arg(long)]
    pub extra_integrator: bool,
    /// Use these gains instead of a rule: kp,ki,kd.
    #[arg(long, value_name = "KP,KI,KD", allow_hyphen_values = true)]
    pub gains: Option<String>,
    /// Derivative discretisation: forward (needs --extra-integrator; the default with it),
    /// backward (the default without it) or filtered.
    #[arg(long)]
    pub derivative: Option<String>,
    /// Filter coefficient N (rad/s) of the filtered derivative.
    #[arg(long, default_value_t = 100.0)]
    pub filter_n: f64,
    /// Integrator discretisation: forward, backward or trapezoidal.
    #[arg(long, default_value = "forward")]
    pub integrator: String,
    /// Ms bound of the optimiser (default: the Ms of the Ziegler–Nichols gains).
    #[arg(long)]
    pub ms_max: Option<f64>,
    /// Other models (comma-separated files) to check the design against: fraction of
    /// stable closed loops and worst Ms; with `--method optimise` they are also constraints.
    #[arg(long, value_name = "M1.json,M2.json", value_delimiter = ',')]
    pub robust_models: Vec<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A finite number or null.
fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn opt(x: Option<f64>) -> Value {
    x.map_or(Value::Null, num)
}

/// Read, parse and validate a model file; every failure names the file.
pub fn load_model(path: &std::path::Path) -> Result<Model, CliError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::bad(format!("cannot read model file {shown}: {e}")))?;
    model_from_json_str(&text, &shown)
}

/// Parse and validate the text of a model file; `file` names the source in errors (what
/// [`load_model`] does after reading the file).
///
/// ```
/// use softpid::cli::tune::model_from_json_str;
/// let text = r#"{"structure":"arx","ts":0.01,"nk":1,"a":[1,-0.9],"b":[0.1]}"#;
/// assert_eq!(model_from_json_str(text, "m.json").unwrap().na(), 1);
/// let e = model_from_json_str("{}", "m.json").unwrap_err().to_string();
/// assert!(e.starts_with("model file m.json is not a valid model"), "{e}");
/// ```
pub fn model_from_json_str(text: &str, file: &str) -> Result<Model, CliError> {
    let m: Model = serde_json::from_str(text).map_err(|e| {
        // serde_json quotes a wrong string as it is (`unknown variant `…``): control
        // characters in it are escaped, so the refusal stays one line.
        let msg = crate::session::escape_controls(&e.to_string());
        CliError::bad(format!("model file {file} is not a valid model: {msg}"))
    })?;
    m.validate()
        .map_err(|e| CliError::bad(format!("model file {file}: {e}")))?;
    // At most the delay a session file may hold: the transfer function pads b with nk
    // zeros, so `"nk": 1e18` would allocate until memory runs out.
    let max = crate::session::validate::MAX_DELAY;
    if m.nk > max {
        return Err(CliError::bad(format!(
            "model file {file}: `nk` must be a delay of at most {max} samples, found {}",
            m.nk
        )));
    }
    Ok(m)
}

fn parse_gains(s: &str) -> Result<Gains, CliError> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    let bad = || {
        CliError::bad(format!(
            "--gains expects three finite numbers kp,ki,kd, got `{s}`"
        ))
    };
    if v.len() != 3 {
        return Err(bad());
    }
    let mut g = [0.0; 3];
    for (gi, t) in g.iter_mut().zip(&v) {
        *gi = t.parse::<f64>().map_err(|_| bad())?;
        if !gi.is_finite() {
            return Err(bad());
        }
    }
    Ok(Gains {
        kp: g[0],
        ki: g[1],
        kd: g[2],
    })
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<(), CliError> {
    let model = load_model(&args.model)?;
    let shown = args.model.display().to_string();
    let plant =
        Tf::from_model(&model).map_err(|e| CliError::bad(format!("model file {shown}: {e}")))?;
    let ts = plant.ts();

    let mut robust_set: Vec<Tf> = Vec::with_capacity(args.robust_models.len());
    for p in &args.robust_models {
        let m = load_model(p)?;
        if (m.ts - ts).abs() > 1e-12 * ts {
            return Err(CliError::bad(format!(
                "model file {}: ts = {} s differs from the design model's {ts} s",
                p.display(),
                m.ts
            )));
        }
        robust_set.push(
            Tf::from_model(&m)
                .map_err(|e| CliError::bad(format!("model file {}: {e}", p.display())))?,
        );
    }

    let integrator = Integrator::from_name(&args.integrator).ok_or_else(|| {
        CliError::bad(format!(
            "--integrator must be one of {}, got `{}`",
            Integrator::NAMES.join(", "),
            args.integrator
        ))
    })?;
    let derivative = match args.derivative.as_deref() {
        None if args.extra_integrator => Derivative::Forward,
        None => Derivative::Backward,
        Some(name) => Derivative::from_kind_name(name, args.filter_n).ok_or_else(|| {
            CliError::bad(format!(
                "--derivative must be one of {}, got `{name}`",
                Derivative::KIND_NAMES.join(", ")
            ))
        })?,
    };
    let method = args.method.as_str();
    let optimising = matches!(method, "optimise" | "optimize");
    let rule = if optimising {
        None
    } else {
        Some(TuningRule::from_name(method).ok_or_else(|| {
            CliError::bad(format!(
                "--method must be one of zn, zn-pi, zn-p, tyreus-luyben, tyreus-luyben-pi, pessen, some-overshoot, no-overshoot, optimise; got `{method}`"
            ))
        })?)
    };
    if let Some(m) = args.ms_max
        && !(m.is_finite() && m >= 1.0)
    {
        return Err(CliError::bad(format!(
            "--ms-max must be a finite number ≥ 1, got {m}"
        )));
    }

    let settings = ControllerSettings {
        method: match (&args.gains, rule) {
            (Some(g), _) => TuningMethod::Manual {
                gains: parse_gains(g)?,
            },
            (None, Some(rule)) => TuningMethod::Rule { rule },
            (None, None) => TuningMethod::Optimise {
                ms_max: args.ms_max,
            },
        },
        extra_integrator: args.extra_integrator,
        integrator,
        derivative,
        ..ControllerSettings::default()
    };
    // An invalid controller structure is the user's input (exit 2), checked before the design.
    let template = Pid::new(settings.pid_config(
        Gains {
            kp: 0.0,
            ki: 0.0,
            kd: 0.0,
        },
        ts,
    ))?;
    // The one design of softpid (the session pipeline and the app's Tune call it too).
    let d = design(&plant, &settings, &robust_set).map_err(|e| match e {
        DesignError::Control(c) => CliError::internal(c),
        e @ (DesignError::NoUltimatePoint { .. } | DesignError::NoUltimatePeriod { .. }) => {
            CliError::bad(format!("model file {shown}: {e} (pass --gains kp,ki,kd)"))
        }
        e @ DesignError::NoMsBound => {
            CliError::bad(format!("model file {shown}: {e} (pass --ms-max)"))
        }
    })?;
    let up = d.ultimate;
    let mut notes: Vec<String> = Vec::new();
    let p_loop = p_only_loop(args.extra_integrator);
    match &up {
        None => notes.push(format!(
            "ku, wu, pu are null: the P-only loop {p_loop} never reaches the unit circle (no finite ultimate gain)"
        )),
        Some(u) if u.at_minus_one => notes.push(format!(
            "the P-only loop {p_loop} reaches the unit circle at z = −1 (Nyquist frequency): Pu = 2·ts"
        )),
        Some(u) if u.pu.is_none() => notes.push(format!(
            "the P-only loop {p_loop} reaches the unit circle at z = 1: pu is null (no oscillation)"
        )),
        _ => {}
    }
    let mut optimiser_report = Value::Null;
    if let Some(o) = &d.optimiser {
        let zn_rmse = analyse(&plant, &settings.pid_config(o.start, ts))
            .map_err(CliError::internal)?
            .responses
            .map(|r| r.ramp_rmse);
        let opt_opts = OptimiseOptions {
            robust_set: robust_set.clone(),
            max_iter: 120,
            ..OptimiseOptions::new(o.ms_max)
        };
        let curve: Vec<Value> = tradeoff(
            &template,
            &plant,
            o.start,
            &tradeoff_bounds(o.ms_max),
            &opt_opts,
        )
        .into_iter()
        .map(|(b, r)| match r {
            Some(r) => json!({"ms_max": num(b), "ramp_rmse": num(r.rmse), "ms": num(r.ms),
                              "gains": {"kp": num(r.gains.kp), "ki": num(r.gains.ki), "kd": num(r.gains.kd)}}),
            None => json!({"ms_max": num(b), "ramp_rmse": Value::Null, "ms": Value::Null, "gains": Value::Null}),
        })
        .collect();
        if curve.iter().any(|p| p["ramp_rmse"].is_null()) {
            notes.push("optimiser.tradeoff entries with null ramp_rmse: no stable gains found within that Ms bound".into());
        }
        optimiser_report = json!({
            "tradeoff": curve,
            "objective": "ramp_rmse",
            "ms_max": num(o.ms_max),
            "start": {"kp": num(o.start.kp), "ki": num(o.start.ki), "kd": num(o.start.kd)},
            "start_ramp_rmse": opt(zn_rmse),
            "ramp_rmse": num(o.result.rmse),
            "ms": num(o.result.ms),
            "evaluations": o.result.evaluations,
        });
    }
    let gains = Gains {
        kp: d.config.kp,
        ki: d.config.ki,
        kd: d.config.kd,
    };
    let pid = Pid::new(d.config.clone())?;
    let l = d.loop_design.open_loop.clone();
    let an = &d.loop_design.analysis;
    let k = an.constants;
    let ramp_slope = RAMP_SLOPE;
    let ramp_ess = d.loop_design.ramp_ess;
    if an.margins.gm.is_none() {
        notes.push(
            "margins.gm is null: infinite gain margin (no phase crossover with K > 1)".into(),
        );
    }
    if an.margins.pm.is_none() {
        notes.push("margins.pm is null: |L| never equals 1 (infinite phase margin)".into());
    }
    if an.margins.ms.is_none() {
        notes.push(
            "margins.ms is null: a closed-loop pole is on the unit circle (Ms infinite)".into(),
        );
    }
    if !an.stable {
        notes.push("the closed loop is unstable: ramp_ess and the responses are null".into());
    }
    if an.stable && ramp_ess.is_none() {
        notes.push(
            "ramp_ess is null: the loop is type 0, the ramp error grows without bound".into(),
        );
    }
    if k.kv.is_none() {
        notes.push("a null error constant is infinite".into());
    }
    let (step_json, ramp_json) = match &d.loop_design.responses {
        Some(r) => {
            let sm = step_metrics(&r.step, 1.0, ts);
            (
                json!({"overshoot_pct": num(sm.overshoot_pct), "peak_time": num(sm.peak_time),
                       "rise_time": opt(sm.rise_time), "settling_time": opt(sm.settling_time),
                       "duration": STEP_SECONDS}),
                json!({"rmse": num(r.ramp_rmse), "max_abs_error": num(r.ramp_max_abs_error),
                       "slope": ramp_slope, "half_period": 5.0, "duration": 30.0}),
            )
        }
        None => (Value::Null, Value::Null),
    };
    // Every factor K on the whole loop (K = 1: the design) that keeps the loop stable.
    let intervals: Vec<Value> = LocusProblem::of_loop(&l)
        .stable_intervals()
        .map_err(CliError::internal)?
        .iter()
        .map(|v| json!([num(v.lo), opt(v.hi)]))
        .collect();
    let robust = if robust_set.is_empty() {
        Value::Null
    } else {
        let r = robust_check(&pid, &robust_set).map_err(CliError::internal)?;
        if r.worst_ms.is_none() {
            notes.push(
                "robust.worst_ms is null: at least one of the --robust-models loops is unstable"
                    .into(),
            );
        }
        json!({"models": args.robust_models.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
               "n_models": r.n_models, "n_stable": r.n_stable,
               "fraction_stable": num(r.fraction_stable), "worst_ms": opt(r.worst_ms)})
    };
    let m = &an.margins;
    let doc = json!({
        "robust": robust,
        "stable_gain_factors": intervals,
        "model": shown,
        "method": if args.gains.is_some() { "gains".to_string() } else { method.to_string() },
        "ku": opt(up.map(|u| u.ku)),
        "wu": opt(up.map(|u| u.wu)),
        "pu": opt(up.and_then(|u| u.pu)),
        "ultimate_at_minus_one": up.map(|u| u.at_minus_one),
        "ultimate_loop": p_loop,
        "gains": {"kp": num(gains.kp), "ki": num(gains.ki), "kd": num(gains.kd)},
        "extra_integrator": args.extra_integrator,
        "integrator": args.integrator,
        "derivative": derivative.kind_name(),
        "loop_type": k.loop_type,
        "error_constants": {"kp": opt(k.kp), "kv": opt(k.kv), "ka": opt(k.ka)},
        "step_ess": if an.stable { num(k.step_error()) } else { Value::Null },
        "ramp_slope": ramp_slope,
        "ramp_ess": opt(ramp_ess),
        "margins": {"gm": opt(m.gm), "gm_db": opt(m.gm_db), "wpc": opt(m.wpc), "gm_lower": opt(m.gm_lower),
                    "pm": opt(m.pm), "wgc": opt(m.wgc), "ms": opt(m.ms), "wms": opt(m.wms)},
        "closed_loop_poles": an.poles.iter().map(|p| json!([num(p.re), num(p.im)])).collect::<Vec<_>>(),
        "closed_loop_pole_details": an.poles.iter().map(|p| json!({"abs": num(p.abs), "zeta": opt(p.zeta), "wn": opt(p.wn)})).collect::<Vec<_>>(),
        "stable": an.stable,
        "step_response": step_json,
        "ramp_response": ramp_json,
        "optimiser": optimiser_report,
        "notes": notes,
    });
    if args.json {
        let s = serde_json::to_string_pretty(&doc).map_err(CliError::internal)?;
        println!("{s}");
        return Ok(());
    }
    print_text(&doc);
    Ok(())
}

fn fmt(v: &Value) -> String {
    match v {
        Value::Null => "—".into(),
        Value::Number(n) => n
            .as_f64()
            .map_or_else(|| n.to_string(), |x| format!("{x:.6}")),
        other => other.to_string(),
    }
}

fn print_text(d: &Value) {
    println!("model            {}", d["model"].as_str().unwrap_or(""));
    println!(
        "ultimate point   ku = {}  ωu = {} rad/s  Pu = {} s   (P-only loop {})",
        fmt(&d["ku"]),
        fmt(&d["wu"]),
        fmt(&d["pu"]),
        d["ultimate_loop"].as_str().unwrap_or("")
    );
    let g = &d["gains"];
    println!(
        "gains ({})  kp = {}  ki = {}  kd = {}   extra integrator: {}",
        d["method"].as_str().unwrap_or(""),
        fmt(&g["kp"]),
        fmt(&g["ki"]),
        fmt(&g["kd"]),
        d["extra_integrator"]
    );
    let k = &d["error_constants"];
    println!(
        "loop type {}      Kp = {}  Kv = {} 1/s  Ka = {} 1/s²  (— = ∞)",
        d["loop_type"],
        fmt(&k["kp"]),
        fmt(&k["kv"]),
        fmt(&k["ka"])
    );
    println!(
        "ramp e_ss        {} (slope {} per s)",
        fmt(&d["ramp_ess"]),
        fmt(&d["ramp_slope"])
    );
    let m = &d["margins"];
    println!(
        "margins          GM = {} at {} rad/s   PM = {}° at {} rad/s   Ms = {} at {} rad/s",
        fmt(&m["gm"]),
        fmt(&m["wpc"]),
        fmt(&m["pm"]),
        fmt(&m["wgc"]),
        fmt(&m["ms"]),
        fmt(&m["wms"])
    );
    println!("closed loop      stable: {}", d["stable"]);
    if let Some(iv) = d["stable_gain_factors"].as_array() {
        let parts: Vec<String> = iv
            .iter()
            .map(|v| {
                format!(
                    "({}, {})",
                    fmt(&v[0]),
                    if v[1].is_null() {
                        "∞".into()
                    } else {
                        fmt(&v[1])
                    }
                )
            })
            .collect();
        println!(
            "stable for K·L   K ∈ {}",
            if parts.is_empty() {
                "none".into()
            } else {
                parts.join(" ∪ ")
            }
        );
    }
    if let (Some(p), Some(det)) = (
        d["closed_loop_poles"].as_array(),
        d["closed_loop_pole_details"].as_array(),
    ) {
        for (z, x) in p.iter().zip(det) {
            println!(
                "  pole {:>10} {:>+10}j   |z| = {}  ζ = {}  ωn = {} rad/s",
                fmt(&z[0]),
                fmt(&z[1]),
                fmt(&x["abs"]),
                fmt(&x["zeta"]),
                fmt(&x["wn"])
            );
        }
    }
    let s = &d["step_response"];
    if !s.is_null() {
        println!(
            "step response    overshoot {} %  rise {} s  settling (2 %) {} s",
            fmt(&s["overshoot_pct"]),
            fmt(&s["rise_time"]),
            fmt(&s["settling_time"])
        );
        let r = &d["ramp_response"];
        println!(
            "thesis ramp      RMSE {}  max |e| {}",
            fmt(&r["rmse"]),
            fmt(&r["max_abs_error"])
        );
    }
    let o = &d["optimiser"];
    if !o.is_null() {
        println!(
            "optimiser        ramp RMSE {} (start {}), Ms {} ≤ {}, {} evaluations",
            fmt(&o["ramp_rmse"]),
            fmt(&o["start_ramp_rmse"]),
            fmt(&o["ms"]),
            fmt(&o["ms_max"]),
            o["evaluations"]
        );
        if let Some(c) = o["tradeoff"].as_array() {
            for p in c {
                println!(
                    "  trade-off      Ms ≤ {}: ramp RMSE {}",
                    fmt(&p["ms_max"]),
                    fmt(&p["ramp_rmse"])
                );
            }
        }
    }
    let r = &d["robust"];
    if !r.is_null() {
        println!(
            "robust check     {} of {} models stable, worst Ms {}",
            r["n_stable"],
            r["n_models"],
            fmt(&r["worst_ms"])
        );
    }
    if let Some(n) = d["notes"].as_array() {
        for x in n {
            println!("note: {}", x.as_str().unwrap_or(""));
        }
    }
}
