//! "Identification": the settings, the stored order table (criteria and fits against the
//! order n), the chosen model's polynomials in q⁻¹, its pole–zero map and Bode plot
//! (ω in rad/s up to π/Ts, magnitude in dB, phase in degrees), and the residual
//! autocorrelation of its one-step predictions with the 99 % white-noise bounds
//! ±2.576/√N (the session stores the model and the table, not the residuals, so they are
//! computed here from the stored model and dataset).

use crate::control::{C64, Tf};
use crate::ident::order_table::{NcMode, OrderTable, Stat};
use crate::ident::validation;
use crate::report::ReportError;
use crate::report::document::{Block, figure, h, h3, p, render_err, table};
use crate::report::figures::{self, Figure, Panel, Series, Style};
use crate::report::text::{fmt_fixed, fmt_num, fmt_sci, fmt_sig, poly_q};
use crate::session::Session;

use super::bode_panels;

/// The identification section.
pub(crate) fn section(s: &Session, b: &mut Vec<Block>) -> Result<(), ReportError> {
    h(b, "Identification");
    let st = &s.identification.settings;
    p(
        b,
        format!(
            "{} models (nc {}) of orders {} to {}, delay {}, {} trial(s), {}, {} % of the record after the warm-up for estimation, the rest for validation; order {}.",
            st.structure.name().to_uppercase(),
            match st.nc_mode {
                NcMode::Equal => "= n",
                NcMode::One => "= 1",
            },
            st.min_order,
            st.max_order,
            st.nk
                .map_or("estimated from the data".to_string(), |k| format!(
                    "nk = {k}"
                )),
            st.trials,
            if st.detrend {
                "u and y detrended (means removed)"
            } else {
                "no detrending"
            },
            fmt_num(100.0 * st.estimation_fraction),
            st.order.map_or("as recommended".to_string(), |n| format!(
                "n = {n} chosen by the user"
            ))
        ),
    );
    match &s.identification.order_table {
        Some(t) => order_table_section(t, s.identification.model.as_ref(), b)?,
        None => p(b, "The order table has not been computed in this session."),
    }
    let Some(m) = &s.identification.model else {
        p(b, "No model has been identified yet in this session.");
        return Ok(());
    };
    h3(b, "Chosen model");
    b.push(Block::Code {
        lang: "text".into(),
        text: format!(
            "{}  na = {}, nb = {}, nc = {}, nk = {}, ts = {} s, noise variance λ = {}\nA(q) = {}\nB(q) = {}\nC(q) = {}",
            m.structure.name().to_uppercase(),
            m.na(),
            m.nb(),
            m.nc(),
            m.nk,
            fmt_num(m.ts),
            fmt_num(m.noise_variance),
            poly_q(&m.a, 0),
            poly_q(&m.b, m.nk),
            poly_q(&m.c, 0)
        ),
    });
    let g = Tf::from_model(m).map_err(render_err)?;
    let poles = g.poles().map_err(render_err)?;
    let zeros = g.zeros().map_err(render_err)?;
    let pz = |v: &[C64]| v.iter().map(|z| (z.re, z.im)).collect::<Vec<_>>();
    let mut pzp = Panel::new("real part", "imaginary part")
        .with(figures::unit_circle(5))
        .with(Series::line("poles", pz(&poles), 1).styled(Style::Cross))
        .with(Series::line("zeros", pz(&zeros), 0).styled(Style::Circle));
    pzp.equal = true;
    figure(
        b,
        "fig-pzmap.svg",
        "Pole–zero map of the model G(z) = q⁻ⁿᵏB/A in the z-plane, with the unit circle (stability boundary).",
        &Figure {
            title: "Model poles and zeros".into(),
            panels: vec![pzp],
            width: 560,
            panel_height: 500,
            columns: 1,
        },
    )?;
    figure(
        b,
        "fig-bode.svg",
        "Bode plot of the model's frequency response G(z) on the unit circle, z = exp(jωTs), up to the Nyquist frequency π/Ts.",
        &Figure {
            title: "Model frequency response".into(),
            panels: bode_panels(&[("G", &g)], m.ts),
            width: 820,
            panel_height: 260,
            columns: 1,
        },
    )?;
    if let Some(ds) = &s.experiment.dataset {
        // Residuals on the validation rows when there are any (fresh data), else on the
        // estimation rows.
        let (est, val) =
            crate::session::pipeline::split_rows(ds.len(), ds.warmup, st.estimation_fraction);
        let (range, which) = match val {
            Some(v) if v.len() > 30 => (v, "validation"),
            _ => (est, "estimation"),
        };
        let (r0, r1) = (range.start, range.end);
        let rep = validation::validate(m, ds, range).map_err(render_err)?;
        let acf = &rep.acf;
        let mut pa = Panel::new("lag τ (samples)", "residual autocorrelation r(τ)/r(0)").with(
            Series::line(
                "r(τ)/r(0)",
                acf.lags
                    .iter()
                    .zip(&acf.values)
                    .map(|(k, v)| (*k as f64, *v))
                    .collect(),
                0,
            )
            .styled(Style::Dot),
        );
        pa.hlines.push((acf.bound, 1));
        pa.hlines.push((-acf.bound, 1));
        pa.hlines.push((0.0, 5));
        figure(
            b,
            "fig-residual-acf.svg",
            &format!(
                "Autocorrelation of the one-step prediction residuals on the {which} rows {r0}..{r1}, with the 99 % bounds ±2.576/√N = ±{} of white noise; {} of {} lags outside; Ljung–Box Q = {} ({}).",
                fmt_num(acf.bound),
                acf.outside,
                acf.lags.len().saturating_sub(1),
                fmt_num(rep.whiteness.q),
                if rep.whiteness.white {
                    "white at 99 %"
                } else {
                    "not white at 99 %"
                }
            ),
            &Figure {
                title: "Residual autocorrelation".into(),
                panels: vec![pa],
                width: 820,
                panel_height: 300,
                columns: 1,
            },
        )?;
    }
    Ok(())
}

/// The order table: one row per order, ★ on the recommended order and ✔ on the order of the
/// session's model (the highlighted row); AIC and BIC to 0.1, FPE (cm², scientific) and RMSE
/// (cm) to three significant digits, fits in % to 0.1.
fn order_table_section(
    t: &OrderTable,
    model: Option<&crate::ident::Model>,
    b: &mut Vec<Block>,
) -> Result<(), ReportError> {
    h3(b, "Order table");
    let stat =
        |s: &Option<Stat>, f: &dyn Fn(f64) -> String| s.map_or("—".to_string(), |v| f(v.mean));
    let fixed1 = |v: f64| fmt_fixed(v, 1);
    let sig3 = |v: f64| fmt_sig(v, 3);
    let recommended = t
        .recommended
        .as_ref()
        .and_then(|r| t.rows.iter().position(|row| row.n == r.n));
    let chosen = model.and_then(|m| {
        t.rows
            .iter()
            .position(|r| (r.na, r.nb, r.nc, r.nk) == (m.na(), m.nb(), m.nc(), m.nk))
    });
    let rows: Vec<Vec<String>> = t
        .rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let mut mark = String::new();
            if recommended == Some(i) {
                mark.push('★');
            }
            if chosen == Some(i) {
                mark.push('✔');
            }
            vec![
                mark,
                r.n.to_string(),
                format!("[{} {} {} {}]", r.na, r.nb, r.nc, r.nk),
                stat(&r.aic, &fixed1),
                stat(&r.bic, &fixed1),
                stat(&r.fpe, &|v| fmt_sci(v, 3)),
                stat(&r.rmse, &sig3),
                stat(&r.fit, &fixed1),
                stat(&r.val_fit, &fixed1),
                if r.stable { "yes".into() } else { "no".into() },
                r.cancellations.to_string(),
                if r.white { "yes".into() } else { "no".into() },
            ]
        })
        .collect();
    table(
        b,
        &format!(
            "{} orders over {} trial(s), estimation rows {}..{}{}, {} (★ recommended, ✔ the order of the session's model, highlighted; cancel.: near pole–zero cancellations; white: residuals white at 99 %)",
            t.structure.name().to_uppercase(),
            t.trials,
            t.estimation.start,
            t.estimation.end,
            t.validation.as_ref().map_or(String::new(), |v| format!(
                ", validation rows {}..{}",
                v.start, v.end
            )),
            if t.detrend {
                "u and y detrended"
            } else {
                "not detrended"
            }
        ),
        &[
            "",
            "n",
            "[na nb nc nk]",
            "AIC",
            "BIC",
            "FPE (cm²)",
            "RMSE (cm)",
            "fit %",
            "val. fit %",
            "stable",
            "cancel.",
            "white",
        ],
        rows,
        chosen.or(recommended),
    );
    if chosen.is_some() && chosen != recommended {
        p(
            b,
            format!(
                "The session's model has the order n = {}, chosen by the user (✔); the recommended order is marked ★.",
                chosen.map_or(0, |i| t.rows[i].n)
            ),
        );
    }
    if let Some(r) = &t.recommended {
        p(b, format!("Recommended order n = {}: {}", r.n, r.reason));
    }
    let pick =
        |f: &dyn Fn(&crate::ident::order_table::OrderRow) -> Option<Stat>| -> Vec<(f64, f64)> {
            t.rows
                .iter()
                .filter_map(|r| f(r).map(|s| (r.n as f64, s.mean)))
                .collect()
        };
    let mut crit = Panel::new("order n", "criterion (N·ln V + penalty)")
        .with(Series::line("AIC", pick(&|r| r.aic), 0))
        .with(Series::line("BIC", pick(&|r| r.bic), 1))
        .with(Series::line("AIC", pick(&|r| r.aic), 0).styled(Style::Dot))
        .with(Series::line("", pick(&|r| r.bic), 1).styled(Style::Dot));
    crit.series[2].label.clear();
    let mut fit = Panel::new("order n", "simulation fit (%)")
        .with(Series::line("estimation", pick(&|r| r.fit), 2))
        .with(Series::line("validation", pick(&|r| r.val_fit), 3))
        .with(Series::line("", pick(&|r| r.fit), 2).styled(Style::Dot))
        .with(Series::line("", pick(&|r| r.val_fit), 3).styled(Style::Dot));
    if let Some(r) = &t.recommended {
        crit.vlines.push((r.n as f64, 5));
        fit.vlines.push((r.n as f64, 5));
    }
    figure(
        b,
        "fig-orders.svg",
        "Order table: information criteria (top) and simulation fit (bottom) against the order; the dashed line marks the recommended order.",
        &Figure {
            title: "Order selection".into(),
            panels: vec![crit, fit],
            width: 820,
            panel_height: 250,
            columns: 1,
        },
    )?;
    Ok(())
}
