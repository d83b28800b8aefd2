//! `softpid calibrate`: fit the finger definition's physical parameters to data measured on
//! the plant (docs/architecture.md §3.13) and write the calibrated finger as a TOML file whose
//! opening comment says where it came from: every fitted value ± its standard deviation beside
//! the nominal one, the fit, the parameters the data cannot separate and the data's hashes.
//!
//! The data: CSV files (`t,u,y`, as `softpid experiment` writes them), or with `--plant
//! exec:"CMD"` the calibration experiment played on that plant process (a staircase across its
//! range, then a fast PRBS; [`crate::session::pipeline::calibration_on_plant`]) and held out,
//! a second run with the next PRBS seed. `--validation V.csv` holds out a file instead.

use std::path::PathBuf;

use serde_json::json;

use super::CliError;
use super::simulate::{finger_def, num};
use crate::experiment::{Dataset, ReadOptions, read_csv};
use crate::sim::calibrate::{Calibration, CalibrationOptions, Param, calibrate, held_out_fit};

/// Flags of `softpid calibrate`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    softpid experiment --plant exec:\"softpid plant --set joints.stiffness=200\" --out e1.csv\n  \
    softpid calibrate e1.csv --out my-finger.toml\n  \
    softpid calibrate --plant exec:\"python3 examples/plants/pybullet_finger.py\" --out my-finger.toml --json")]
pub struct Args {
    /// Datasets measured on the plant (CSV `t,u,y`).
    #[arg(value_name = "DATA.csv", required_unless_present = "plant")]
    pub data: Vec<PathBuf>,
    /// Run the calibration experiment on this plant process instead (`exec:"COMMAND ARGS"`).
    #[arg(long, value_name = "exec:CMD", conflicts_with = "data")]
    pub plant: Option<String>,
    /// Longest wait for each reply of the plant, s.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub plant_timeout: f64,
    /// The nominal finger definition (TOML); default: the built-in somo-finger.toml.
    #[arg(long, value_name = "F.toml")]
    pub finger: Option<PathBuf>,
    /// Override one nominal finger field, e.g. `tip.mass=0.005` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The parameters to fit, comma-separated (stiffness, stiffness-slope, friction, damping,
    /// gain, lag, delay, neutral-angle, tip-mass) [default: stiffness, friction, damping, gain,
    /// lag, delay, tip-mass].
    #[arg(long, value_name = "LIST")]
    pub params: Option<String>,
    /// Starts of the multi-start search.
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub starts: usize,
    /// A dataset held out for the fit on fresh data.
    #[arg(long, value_name = "V.csv")]
    pub validation: Option<PathBuf>,
    /// The operating input of the calibration experiment on `--plant`.
    #[arg(long, value_name = "U", default_value_t = crate::sim::evaluate::DEFAULT_U0, allow_negative_numbers = true)]
    pub u0: f64,
    /// Write the calibrated finger definition here (TOML).
    #[arg(long, value_name = "F.toml")]
    pub out: Option<PathBuf>,
    /// Print one JSON document on stdout.
    #[arg(long)]
    pub json: bool,
}

/// FNV-1a 64-bit hash of `bytes`, as 16 hex digits: the data's fingerprint in the provenance.
fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn read(path: &std::path::Path) -> Result<(Dataset, String), CliError> {
    let d = read_csv(path, &ReadOptions::default())?;
    let bytes = std::fs::read(path)
        .map_err(|e| CliError::bad(format!("cannot read {}: {e}", path.display())))?;
    Ok((d, format!("{} (fnv1a {})", path.display(), fnv1a(&bytes))))
}

/// The parameters of `--params`.
pub fn parse_params(list: Option<&str>) -> Result<Vec<Param>, CliError> {
    let Some(list) = list else {
        return Ok(Param::DEFAULT.to_vec());
    };
    let mut out = Vec::new();
    for w in list.split(',').map(str::trim).filter(|w| !w.is_empty()) {
        let p = Param::from_name(w).ok_or_else(|| {
            CliError::bad(format!(
                "--params: no parameter `{w}`; the parameters are {}",
                Param::ALL.map(Param::name).join(", ")
            ))
        })?;
        if !out.contains(&p) {
            out.push(p);
        }
    }
    if out.is_empty() {
        return Err(CliError::bad("--params: give at least one parameter"));
    }
    Ok(out)
}

/// The TOML text of the calibrated finger with its provenance comment.
pub fn calibrated_toml(
    c: &Calibration,
    data: &str,
    held_out: Option<f64>,
) -> Result<String, CliError> {
    let mut head = String::new();
    head.push_str(&format!(
        "# Calibrated by softpid {} (softpid calibrate, docs/architecture.md §3.13) from\n# {data}.\n",
        crate::session::SOFTPID_VERSION
    ));
    head.push_str(&format!(
        "# Fit {}; simulation RMSE {:.5} cm; {} finger simulations.\n# parameter: nominal -> fitted ± std\n",
        c.fit_text(held_out, 2),
        c.rmse,
        c.evaluations
    ));
    for f in &c.params {
        head.push_str(&format!(
            "#   {}: {} -> {} ± {} ({})\n",
            f.param.name(),
            f.nominal,
            f.value,
            f.std.map_or("—".to_string(), |s| format!("{s:.3e}")),
            f.param.unit()
        ));
    }
    head.push_str(&format!("#   measurement noise: {:.5} cm\n", c.noise_std));
    for w in c.warnings() {
        head.push_str(&format!("# warning: {w}\n"));
    }
    let body = c
        .definition
        .to_toml_string()
        .map_err(|e| CliError::internal(format!("the calibrated finger as TOML: {e}")))?;
    Ok(format!("{head}{body}"))
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<(), CliError> {
    let nominal = finger_def(args.finger.as_deref(), &args.set)?;
    let params = parse_params(args.params.as_deref())?;
    if args.starts == 0 {
        return Err(CliError::bad("--starts must be at least 1"));
    }
    let (data, held, provenance): (Vec<Dataset>, Option<Dataset>, String) = match &args.plant {
        Some(spec) => {
            if !(args.plant_timeout.is_finite() && args.plant_timeout > 0.0) {
                return Err(CliError::bad(format!(
                    "--plant-timeout {}: give a positive number of seconds",
                    args.plant_timeout
                )));
            }
            let crate::external::PlantSource::Exec(cmd) = crate::external::PlantSource::parse(spec)
                .map_err(|e| CliError::bad(format!("--plant {e}")))?
            else {
                return Err(CliError::bad(format!(
                    "--plant {spec}: give exec:\"COMMAND ARGS\""
                )));
            };
            let opts = crate::external::ExternalOptions {
                step_timeout: std::time::Duration::from_secs_f64(args.plant_timeout),
                echo_stderr: !args.json,
                ..Default::default()
            };
            let range = nominal.input_range();
            let play = |seed| {
                crate::session::pipeline::calibration_on_plant(
                    &cmd.line, &opts, range, args.u0, seed,
                )
                .map_err(CliError::from)
                .and_then(|r| r.map_err(|e| CliError::bad(e.to_string())))
            };
            let d = play(1)?;
            let h = play(2)?;
            let name = d.meta.finger.clone().unwrap_or_else(|| cmd.line.clone());
            (
                vec![d],
                Some(h),
                format!("the calibration experiment on `{name}` (held out: its PRBS seed 2)"),
            )
        }
        None => {
            let mut data = Vec::new();
            let mut names = Vec::new();
            for p in &args.data {
                let (d, name) = read(p)?;
                data.push(d);
                names.push(name);
            }
            let held = match &args.validation {
                Some(p) => {
                    let (d, name) = read(p)?;
                    names.push(format!("held out: {name}"));
                    Some(d)
                }
                None => None,
            };
            (data, held, names.join(", "))
        }
    };
    let opts = CalibrationOptions {
        params,
        starts: args.starts,
        ..CalibrationOptions::default()
    };
    let t0 = std::time::Instant::now();
    let c = calibrate(&nominal, &data, &opts).map_err(|e| CliError::bad(e.to_string()))?;
    let seconds = t0.elapsed().as_secs_f64();
    let held_out = match &held {
        Some(d) => Some(
            held_out_fit(&c.definition, &opts.settings, d)
                .map_err(|e| CliError::bad(format!("the held-out data: {e}")))?,
        ),
        None => None,
    };
    if let Some(out) = &args.out {
        let text = calibrated_toml(&c, &provenance, held_out)?;
        crate::fsio::write_atomic(out, text.as_bytes())
            .map_err(|e| CliError::bad(format!("--out {}: {e}", out.display())))?;
        if !args.json {
            eprintln!("wrote the calibrated finger to {}", out.display());
        }
    }
    if args.json {
        let doc = json!({
            "data": provenance,
            "params": c.params.iter().map(|f| json!({
                "name": f.param.name(),
                "unit": f.param.unit(),
                "nominal": num(f.nominal),
                "value": num(f.value),
                "std": f.std.map(num),
                "bounds": [num(f.bounds.0), num(f.bounds.1)],
            })).collect::<Vec<_>>(),
            "noise_std": num(c.noise_std),
            "rmse": num(c.rmse),
            "fit_percent": c.fit_percent.iter().map(|f| num(*f)).collect::<Vec<_>>(),
            "held_out_fit": held_out.map(num),
            "warnings": c.warnings(),
            "evaluations": c.evaluations,
            "seconds": num(seconds),
            "out": args.out.as_ref().map(|p| p.display().to_string()),
        });
        println!("{doc}");
        return Ok(());
    }
    println!("calibrated from {provenance}");
    println!(
        "{:<16} {:>12} {:>12} {:>12}  unit",
        "parameter", "nominal", "fitted", "± std"
    );
    for f in &c.params {
        println!(
            "{:<16} {:>12.6} {:>12.6} {:>12}  {}",
            f.param.name(),
            f.nominal,
            f.value,
            f.std.map_or("—".to_string(), |s| format!("{s:.2e}")),
            f.param.unit()
        );
    }
    println!(
        "measurement noise {:.5} cm; simulation RMSE {:.5} cm",
        c.noise_std, c.rmse
    );
    println!(
        "fit {}; {} finger simulations in {seconds:.1} s",
        c.fit_text(held_out, 2),
        c.evaluations
    );
    for w in c.warnings() {
        println!("warning: {w}");
    }
    Ok(())
}
