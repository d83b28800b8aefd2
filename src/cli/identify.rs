//! `softpid identify DATA.csv…`: the ARX/ARMAX order table (or one model) on measured or
//! simulated data, with a recommended order, and the model file of docs/architecture.md §5.
//!
//! Each DATA file is one trial (an independent experiment); all trials are cut into the same
//! estimation rows (`--est-range`, default: the rows after the warm-up) and, when asked,
//! validation rows (`--val-range`) or a separate validation record (`--validation`). Rows are
//! 0-based, end exclusive, counted after `--held-before` has shifted the input. The warm-up is
//! the file's `# warmup_rows`, else `--warmup` seconds, else the design default 2.5 s.
//! u and y are detrended (estimation means removed) unless `--no-detrend`: on the PyBullet
//! records, raw-data ARMAX fits need a pole–zero pair near z = 1 to mimic the offset, which
//! the cancellation test (rightly) rejects, and lose up to 13 points of validation fit.
//! The table's ARMAX cells use the conditional likelihood (fast); the reported and saved model
//! of the chosen order is refit on the first trial by the exact likelihood.

use std::io::IsTerminal;
use std::ops::Range;
use std::path::{Path, PathBuf};

use clap::ValueEnum;
use serde::Serialize;

use super::CliError;
use crate::experiment::{self, Dataset, DatasetError, ReadOptions};
use crate::ident::order_table::{self, NcMode, OrderRow, OrderTable, TableSpec};
use crate::ident::validation::{self, Root};
use crate::ident::{IdentError, Model, Structure};

/// The design's default warm-up (docs/architecture.md §3), used when a file does not state its own.
pub const DEFAULT_WARMUP_S: f64 = 2.5;

/// `--structure`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum StructureArg {
    /// A y = B u + C e (prediction error).
    Armax,
    /// A y = B u + e (least squares).
    Arx,
}

/// `--nc-mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NcModeArg {
    /// nc = n.
    Equal,
    /// nc = 1.
    One,
}

/// `softpid identify`'s flags, boxed so the subcommand enum stays small.
pub type Args = super::Boxed<Flags>;

/// Flags of `softpid identify` (docs/architecture.md §5).
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    softpid identify prbs_seed1.csv --held-before --est-range 251..810 --val-range 811..1050\n  \
    softpid identify a.csv b.csv c.csv --orders 1..6 --nc-mode one --json\n  \
    softpid identify data.csv --na 2 --nb 2 --nc 1 --nk 0 --model-out armax2.json")]
pub struct Flags {
    /// Dataset CSV files (`t,u,y[,…]`); each one is a trial.
    #[arg(required = true, value_name = "DATA.csv")]
    pub data: Vec<PathBuf>,
    /// Model structure.
    #[arg(long, value_enum, default_value = "armax")]
    pub structure: StructureArg,
    /// Orders n of the table (na = nb = n; nc per --nc-mode): `N` or `A..B` (inclusive).
    #[arg(long, default_value = "1..10", value_name = "A..B")]
    pub orders: String,
    /// How nc follows n in an ARMAX table.
    #[arg(long, value_enum, default_value = "equal")]
    pub nc_mode: NcModeArg,
    /// Shorthand for `--nc-mode one`.
    #[arg(long)]
    pub nc1: bool,
    /// One model instead of a table: the order of A (nb, nc default to na; nc = 0 for ARX).
    #[arg(long)]
    pub na: Option<usize>,
    /// Number of B coefficients of a single model (needs --na).
    #[arg(long, requires = "na")]
    pub nb: Option<usize>,
    /// Order of C of a single ARMAX model (needs --na).
    #[arg(long, requires = "na")]
    pub nc: Option<usize>,
    /// Input delay in samples; estimated from the data (MATLAB `delayest`) when absent.
    #[arg(long)]
    pub nk: Option<usize>,
    /// Number of trials; must equal the number of DATA files (PRBS trials on the plant are
    /// run with `softpid experiment --seed …` first).
    #[arg(long)]
    pub trials: Option<usize>,
    /// Remove the estimation means of u and y (the default; stated in the output and the
    /// model). Soft-finger records sit at an operating point with an offset (gravity droop,
    /// ΔR(0) ≠ 0) that an ARMAX model without an intercept cannot represent.
    #[arg(long, overrides_with = "no_detrend")]
    pub detrend: bool,
    /// Fit the raw data (no mean removal), as MATLAB `armax` does on data not detrended.
    #[arg(long, overrides_with = "detrend")]
    pub no_detrend: bool,
    /// Estimation rows START..END (0-based, end exclusive); default: after the warm-up.
    #[arg(long, alias = "range", value_name = "START..END")]
    pub est_range: Option<String>,
    /// Validation rows START..END of each trial (or of --validation).
    #[arg(long, alias = "validation-range", value_name = "START..END")]
    pub val_range: Option<String>,
    /// A separate validation record (fresh data).
    #[arg(long, value_name = "FILE.csv")]
    pub validation: Option<PathBuf>,
    /// Warm-up in s excluded from estimation (overrides the file's `# warmup_rows`).
    #[arg(long, value_name = "SECONDS")]
    pub warmup: Option<f64>,
    /// The files hold in row k the input held during (t_{k−1}, t_k] (PyBullet/SoMo logs).
    #[arg(long)]
    pub held_before: bool,
    /// Report and save the model of this order instead of the recommended one.
    #[arg(long, value_name = "N")]
    pub order: Option<usize>,
    /// Iteration cap of the ARMAX optimiser.
    #[arg(long, default_value_t = 100)]
    pub max_iterations: usize,
    /// Print one JSON document on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write the model file (docs/architecture.md §5) of the recommended or --order model.
    #[arg(long, alias = "save-model", value_name = "MODEL.json")]
    pub model_out: Option<PathBuf>,
}

/// Parse `A..B` (end exclusive) for row ranges.
fn parse_rows(flag: &str, s: &str) -> Result<Range<usize>, CliError> {
    let bad = || {
        CliError::bad(format!(
            "{flag} `{s}` is not a row range START..END (0-based, end exclusive, e.g. 250..800)"
        ))
    };
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let a: usize = a.trim().parse().map_err(|_| bad())?;
    let b: usize = b.trim().parse().map_err(|_| bad())?;
    if a >= b {
        return Err(bad());
    }
    Ok(a..b)
}

/// Parse `N`, `A..B` or `A..=B` (inclusive) for orders.
fn parse_orders(s: &str) -> Result<Vec<usize>, CliError> {
    let bad = || {
        CliError::bad(format!(
            "--orders `{s}` is not an order N or an inclusive range A..B with 1 ≤ A ≤ B ≤ 10"
        ))
    };
    let (a, b) = match s.split_once("..") {
        Some((a, b)) => (a, b.trim_start_matches('=')),
        None => (s, s),
    };
    let a: usize = a.trim().parse().map_err(|_| bad())?;
    let b: usize = b.trim().parse().map_err(|_| bad())?;
    if a == 0 || a > b || b > crate::ident::MAX_ORDER {
        return Err(bad());
    }
    Ok((a..=b).collect())
}

fn load(path: &Path, args: &Flags) -> Result<Dataset, CliError> {
    let opts = ReadOptions {
        held_before: args.held_before,
        warmup_s: args.warmup,
        ..ReadOptions::default()
    };
    let mut ds = experiment::read_csv(path, &opts).map_err(|e| match e {
        DatasetError::File { .. } => CliError::bad(e),
        other => CliError::bad(format!("{}: {other}", path.display())),
    })?;
    if args.warmup.is_none() && ds.warmup == 0 {
        let rows = (DEFAULT_WARMUP_S / ds.ts).round() as usize;
        if 2 * rows < ds.len() {
            ds.warmup = rows;
        }
    }
    Ok(ds)
}

fn ident_err(context: &str, e: IdentError) -> CliError {
    match e {
        IdentError::Numerical(_) => CliError::internal(format!("{context}: {e}")),
        _ => CliError::bad(format!("{context}: {e}")),
    }
}

/// One row of the JSON `orders` array.
#[derive(Debug, Serialize)]
struct JsonRow {
    n: usize,
    na: usize,
    nb: usize,
    nc: usize,
    nk: usize,
    aic: Option<f64>,
    bic: Option<f64>,
    fpe: Option<f64>,
    rmse: Option<f64>,
    fit: Option<f64>,
    val_fit: Option<f64>,
    val_rmse: Option<f64>,
    aic_std: Option<f64>,
    bic_std: Option<f64>,
    rmse_std: Option<f64>,
    fit_std: Option<f64>,
    val_fit_std: Option<f64>,
    stable: bool,
    cancellations: usize,
    cancellation_trials: usize,
    white: bool,
    white_trials: usize,
    fitted: usize,
    failures: usize,
    not_converged: usize,
    error: Option<String>,
    picks: order_table::Picks,
}

impl From<&OrderRow> for JsonRow {
    fn from(r: &OrderRow) -> Self {
        let m = |s: Option<order_table::Stat>| s.map(|s| s.mean);
        let sd = |s: Option<order_table::Stat>| s.map(|s| s.std);
        Self {
            n: r.n,
            na: r.na,
            nb: r.nb,
            nc: r.nc,
            nk: r.nk,
            aic: m(r.aic),
            bic: m(r.bic),
            fpe: m(r.fpe),
            rmse: m(r.rmse),
            fit: m(r.fit),
            val_fit: m(r.val_fit),
            val_rmse: m(r.val_rmse),
            aic_std: sd(r.aic),
            bic_std: sd(r.bic),
            rmse_std: sd(r.rmse),
            fit_std: sd(r.fit),
            val_fit_std: sd(r.val_fit),
            stable: r.stable,
            cancellations: r.cancellations,
            cancellation_trials: r.cancellation_trials,
            white: r.white,
            white_trials: r.white_trials,
            fitted: r.fitted,
            failures: r.failures,
            not_converged: r.not_converged,
            error: r.error.clone(),
            picks: r.picks,
        }
    }
}

#[derive(Debug, Serialize)]
struct JsonRange {
    start: usize,
    end: usize,
}

#[derive(Debug, Serialize)]
struct JsonDoc<'a> {
    files: Vec<String>,
    structure: Structure,
    nc_mode: NcMode,
    detrend: bool,
    nk: usize,
    nk_estimated: bool,
    trials: usize,
    warmup_rows: usize,
    estimation: JsonRange,
    validation: Option<JsonRange>,
    validation_file: Option<String>,
    orders: Vec<JsonRow>,
    recommended: Option<&'a order_table::Recommendation>,
    selected: usize,
    model: &'a Model,
    /// Criteria of `model` (the exact refit) on the first trial's estimation rows.
    model_scores: crate::ident::criteria::Scores,
    /// Criteria of `model` on the validation rows or file.
    model_val_scores: Option<crate::ident::criteria::Scores>,
    poles: Vec<[f64; 2]>,
    zeros: Vec<[f64; 2]>,
    noise_zeros: Vec<[f64; 2]>,
    cancellations: usize,
    /// Validation of `model` on the validation rows (estimation rows without them): poles
    /// and zeros with confidence, frequency response, residual ACF/CCF, whiteness, scores.
    report: &'a validation::Report,
}

fn pairs(r: &[Root]) -> Vec<[f64; 2]> {
    r.iter().map(|z| [z.re, z.im]).collect()
}

/// Run `softpid identify`.
pub fn run(args: Args) -> Result<(), CliError> {
    let args = *args.flags;
    let orders = parse_orders(&args.orders)?;
    let est = args
        .est_range
        .as_deref()
        .map(|s| parse_rows("--est-range", s))
        .transpose()?;
    let val = args
        .val_range
        .as_deref()
        .map(|s| parse_rows("--val-range", s))
        .transpose()?;
    if let Some(w) = args.warmup.filter(|w| !(w.is_finite() && *w >= 0.0)) {
        return Err(CliError::bad(format!(
            "--warmup {w} must be a non-negative number of seconds"
        )));
    }
    if let Some(n) = args.trials.filter(|&n| n != args.data.len()) {
        return Err(CliError::bad(format!(
            "--trials {n} does not match the {} DATA file(s) given: each file is one trial \
             (run `softpid experiment --seed K` once per trial to make them)",
            args.data.len()
        )));
    }
    let structure = match args.structure {
        StructureArg::Armax => Structure::Armax,
        StructureArg::Arx => Structure::Arx,
    };
    if structure == Structure::Arx && args.nc.is_some_and(|c| c > 0) {
        return Err(CliError::bad(
            "--nc is not allowed with --structure arx (C = 1)",
        ));
    }
    let trials: Vec<Dataset> = args
        .data
        .iter()
        .map(|p| load(p, &args))
        .collect::<Result<_, _>>()?;
    for (p, d) in args.data.iter().zip(&trials) {
        if (d.ts - trials[0].ts).abs() > 1e-9 * trials[0].ts {
            return Err(CliError::bad(format!(
                "{}: sample time {} s differs from {} s of {}",
                p.display(),
                d.ts,
                trials[0].ts,
                args.data[0].display()
            )));
        }
    }
    let validation_data = args
        .validation
        .as_deref()
        .map(|p| load(p, &args))
        .transpose()?;
    let nc_mode = if args.nc1 || args.nc_mode == NcModeArg::One {
        NcMode::One
    } else {
        NcMode::Equal
    };
    let shape = args.na.map(|na| {
        let nb = args.nb.unwrap_or(na.max(1));
        let nc = match structure {
            Structure::Arx => 0,
            Structure::Armax => args.nc.unwrap_or(match nc_mode {
                NcMode::Equal => na,
                NcMode::One => 1,
            }),
        };
        (na, nb, nc)
    });
    let spec = TableSpec {
        structure,
        orders,
        nc_mode,
        nk: args.nk,
        shape,
        estimation: est,
        validation: val,
        validation_data,
        detrend: !args.no_detrend,
        max_iterations: args.max_iterations,
        ..TableSpec::default()
    };
    let first = args.data[0].display().to_string();
    let progress = |p: order_table::Progress| {
        if std::io::stderr().is_terminal() {
            eprint!(
                "\rfitting {}/{} (n = {}, trial {})   ",
                p.done, p.total, p.n, p.trial
            );
            if p.done == p.total {
                eprintln!();
            }
        }
    };
    let table =
        order_table::order_table(&spec, &trials, &progress).map_err(|e| ident_err(&first, e))?;
    let selected = match args.order {
        Some(n) => {
            if table.row(n).is_none() {
                return Err(CliError::bad(format!(
                    "--order {n} is not in the table (orders {})",
                    table
                        .rows
                        .iter()
                        .map(|r| r.n.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
            n
        }
        None => table.recommended.as_ref().map(|r| r.n).ok_or_else(|| {
            CliError::bad(format!(
                "{first}: no order could be fitted ({})",
                table
                    .rows
                    .iter()
                    .find_map(|r| r.error.clone())
                    .unwrap_or_else(|| "no detail".into())
            ))
        })?,
    };
    // The reported model: the selected order refit on the first trial by the exact
    // likelihood — the one refit of softpid (the app and `softpid run` call it too).
    let model = crate::session::pipeline::refit(&spec, selected, table.nk, &trials[0])
        .map_err(|e| ident_err(&first, e))?;
    let pz = validation::poles_zeros(&model).map_err(|e| ident_err(&first, e))?;
    let model_est = crate::ident::criteria::scores(&model, &trials[0], table.estimation.clone())
        .map_err(|e| ident_err(&first, e))?;
    // Residual tests, frequency response and scores on fresh data when there are some (a
    // validation file, or the validation rows), else on the estimation rows.
    let fresh = match (&spec.validation_data, &spec.validation) {
        (Some(vd), r) => Some((
            vd,
            r.clone().unwrap_or_else(|| crate::ident::default_range(vd)),
        )),
        (None, Some(r)) => Some((&trials[0], r.clone())),
        (None, None) => None,
    };
    let report = match &fresh {
        Some((d, r)) => validation::validate(&model, d, r.clone()),
        None => validation::validate(&model, &trials[0], table.estimation.clone()),
    }
    .map_err(|e| ident_err(&first, e))?;
    let model_val = fresh.as_ref().map(|_| report.scores);
    let canc = validation::cancellations(&pz, validation::CANCELLATION_DISTANCE);
    if let Some(path) = &args.model_out {
        let text = serde_json::to_string_pretty(&model).map_err(CliError::internal)?;
        crate::fsio::write_atomic(path, (text + "\n").as_bytes()).map_err(|e| {
            CliError::bad(format!(
                "--model-out {}: cannot write the file: {}",
                path.display(),
                e.source
            ))
        })?;
    }
    if args.json {
        let doc = JsonDoc {
            files: args.data.iter().map(|p| p.display().to_string()).collect(),
            structure,
            nc_mode,
            detrend: !args.no_detrend,
            nk: table.nk,
            nk_estimated: args.nk.is_none(),
            trials: table.trials,
            warmup_rows: trials[0].warmup,
            estimation: JsonRange {
                start: table.estimation.start,
                end: table.estimation.end,
            },
            validation: spec
                .validation
                .clone()
                .or_else(|| {
                    spec.validation_data
                        .as_ref()
                        .map(crate::ident::default_range)
                })
                .map(|r| JsonRange {
                    start: r.start,
                    end: r.end,
                }),
            validation_file: args.validation.as_ref().map(|p| p.display().to_string()),
            orders: table.rows.iter().map(JsonRow::from).collect(),
            recommended: table.recommended.as_ref(),
            selected,
            model: &model,
            model_scores: model_est,
            model_val_scores: model_val,
            poles: pairs(&pz.poles),
            zeros: pairs(&pz.zeros),
            noise_zeros: pairs(&pz.noise_zeros),
            cancellations: canc.len(),
            report: &report,
        };
        let text = serde_json::to_string_pretty(&doc).map_err(CliError::internal)?;
        println!("{text}");
    } else {
        print!(
            "{}",
            render(
                &args,
                &table,
                &trials[0],
                selected,
                &model,
                &pz,
                (&model_est, model_val.as_ref()),
                &report,
            )
        );
    }
    Ok(())
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.prec$}"))
}

#[allow(clippy::too_many_arguments)]
fn render(
    args: &Flags,
    t: &OrderTable,
    first: &Dataset,
    selected: usize,
    m: &Model,
    pz: &validation::PoleZero,
    (est, val): (
        &crate::ident::criteria::Scores,
        Option<&crate::ident::criteria::Scores>,
    ),
    rep: &validation::Report,
) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let files: Vec<String> = args.data.iter().map(|p| p.display().to_string()).collect();
    let _ = writeln!(
        s,
        "identify {} ({} trial{}): {} {}, nk = {} ({}), {}",
        files.join(", "),
        t.trials,
        if t.trials == 1 { "" } else { "s" },
        match t.structure {
            Structure::Arx => "ARX",
            Structure::Armax => "ARMAX",
        },
        match (t.structure, t.nc_mode) {
            (Structure::Arx, _) => "na = nb = n",
            (_, NcMode::Equal) => "na = nb = nc = n",
            (_, NcMode::One) => "na = nb = n, nc = 1",
        },
        t.nk,
        if args.nk.is_some() {
            "given"
        } else {
            "estimated"
        },
        if t.detrend {
            "detrended (means removed)"
        } else {
            "raw data (not detrended)"
        },
    );
    let _ = writeln!(
        s,
        "estimation rows {}..{} (warm-up {} rows = {:.2} s excluded), validation {}",
        t.estimation.start,
        t.estimation.end,
        first.warmup,
        first.warmup as f64 * first.ts,
        match (&args.validation, &t.validation) {
            (Some(p), r) => format!(
                "{} rows {}",
                p.display(),
                r.as_ref().map_or("after warm-up".into(), |r| format!(
                    "{}..{}",
                    r.start, r.end
                ))
            ),
            (None, Some(r)) => format!("rows {}..{}", r.start, r.end),
            (None, None) => "none".into(),
        }
    );
    let _ = writeln!(
        s,
        "{:>3} {:>9} {:>9} {:>9} {:>10} {:>7} {:>7} {:>6} {:>5} {:>5} {:>9}",
        "n",
        "na,nb,nc",
        "AIC",
        "BIC",
        "RMSE",
        "fit%",
        "val%",
        "stable",
        "canc",
        "white",
        "picks A/B"
    );
    for r in &t.rows {
        let _ = writeln!(
            s,
            "{:>3} {:>9} {:>9} {:>9} {:>10} {:>7} {:>7} {:>6} {:>5} {:>5} {:>9}{}",
            r.n,
            format!("{},{},{}", r.na, r.nb, r.nc),
            opt(r.aic.map(|v| v.mean), 1),
            opt(r.bic.map(|v| v.mean), 1),
            opt(r.rmse.map(|v| v.mean), 6),
            opt(r.fit.map(|v| v.mean), 1),
            opt(r.val_fit.map(|v| v.mean), 1),
            if r.stable { "yes" } else { "NO" },
            r.cancellations,
            format!("{}/{}", r.white_trials, r.fitted),
            format!("{}/{}", r.picks.aic, r.picks.bic),
            if r.failures > 0 {
                format!(
                    "  ({} failed: {})",
                    r.failures,
                    r.error.clone().unwrap_or_default()
                )
            } else if r.not_converged > 0 {
                format!("  ({} not converged)", r.not_converged)
            } else {
                String::new()
            }
        );
    }
    if let Some(rec) = &t.recommended {
        let _ = writeln!(s, "recommended: {}", rec.reason);
    }
    let info = m.estimation.as_ref();
    let _ = writeln!(
        s,
        "model n = {selected} (exact-likelihood refit on {}): loss V = {}, λ = {:.4e}, {} iterations, {}",
        files[0],
        m.loss.map_or_else(|| "-".into(), |v| format!("{v:.4e}")),
        m.noise_variance,
        info.map_or(0, |i| i.iterations),
        if info.is_none_or(|i| i.converged) {
            "converged"
        } else {
            "NOT converged"
        }
    );
    let _ = writeln!(
        s,
        "  RMSE {:.6}, AIC {:.1}, BIC {:.1}, fit {} % on the estimation rows; {}",
        est.rmse,
        est.aic,
        est.bic,
        opt(est.fit, 1),
        match val {
            Some(v) => format!("validation fit {} %", opt(v.fit, 1)),
            None => "no validation data".into(),
        }
    );
    let poly = |name: &str, c: &[f64], sd: Option<&Vec<f64>>| {
        let terms: Vec<String> = c
            .iter()
            .enumerate()
            .map(
                |(i, v)| match sd.and_then(|d| d.get(i)).filter(|d| **d > 0.0) {
                    Some(d) => format!("{v:.6} (±{d:.2e})"),
                    None => format!("{v:.6}"),
                },
            )
            .collect();
        format!("  {name} = [{}]\n", terms.join(", "))
    };
    let std = m.std.as_ref();
    s.push_str(&poly("a", &m.a, std.map(|d| &d.a)));
    s.push_str(&poly("b", &m.b, std.map(|d| &d.b)));
    if m.structure == Structure::Armax {
        s.push_str(&poly("c", &m.c, std.map(|d| &d.c)));
    }
    let roots = |r: &[Root]| {
        r.iter()
            .map(|z| format!("{:.4}{:+.4}i", z.re, z.im))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let _ = writeln!(s, "  poles: {}", roots(&pz.poles));
    let _ = writeln!(s, "  zeros: {}", roots(&pz.zeros));
    let _ = writeln!(
        s,
        "  residuals on rows {}..{}: Ljung–Box Q = {:.1} vs {:.1} (99 %, {} lags): {}; ACF outside ±{:.3}: {} of {} lags; input–residual CCF outside: {} of {}",
        rep.start,
        rep.end,
        rep.whiteness.q,
        rep.whiteness.threshold,
        rep.whiteness.lags,
        if rep.whiteness.white {
            "white"
        } else {
            "NOT white"
        },
        rep.acf.bound,
        rep.acf.outside,
        rep.acf.values.len() - 1,
        rep.ccf.outside,
        rep.ccf.values.len()
    );
    if let Some(p) = &args.model_out {
        let _ = writeln!(s, "model written to {}", p.display());
    }
    s
}
