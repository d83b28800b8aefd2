//! The order table: sensible recommendations on the reference data, determinism across
//! thread counts, progress reporting.
#![allow(clippy::unwrap_used)]

mod ident_common;

use ident_common::*;
use softpid::ident::Structure;
use softpid::ident::order_table::{NcMode, OrderTable, TableSpec, order_table};

fn print(t: &OrderTable) {
    eprintln!("nk = {} detrend = {}", t.nk, t.detrend);
    for r in &t.rows {
        eprintln!(
            "n={:2} aic={:9.1} bic={:9.1} rmse={:.5} fit={:6.2} val={:6.2} stable={} canc={}/{} white={}/{} picks={:?} nc={} fail={} {:?}",
            r.n,
            r.aic.map_or(f64::NAN, |s| s.mean),
            r.bic.map_or(f64::NAN, |s| s.mean),
            r.rmse.map_or(f64::NAN, |s| s.mean),
            r.fit.map_or(f64::NAN, |s| s.mean),
            r.val_fit.map_or(f64::NAN, |s| s.mean),
            r.stable,
            r.cancellations,
            r.cancellation_trials,
            r.white_trials,
            r.fitted,
            r.picks,
            r.not_converged,
            r.failures,
            r.error
        );
    }
    eprintln!("{:?}", t.recommended);
}

#[test]
#[ignore]
fn explore_finger() {
    let ds = read_tuy(&reference("finger/prbs_seed1.csv"), true);
    for det in [false, true] {
        for mode in [NcMode::Equal, NcMode::One] {
            let spec = TableSpec {
                estimation: Some(251..810),
                validation: Some(811..1050),
                detrend: det,
                nc_mode: mode,
                ..TableSpec::default()
            };
            let t0 = std::time::Instant::now();
            let t = order_table(&spec, std::slice::from_ref(&ds), &|_| {}).unwrap();
            eprintln!("{mode:?} {:?}", t0.elapsed());
            print(&t);
        }
    }
    let spec = TableSpec { structure: Structure::Arx, estimation: Some(251..810), validation: Some(811..1050), ..TableSpec::default() };
    print(&order_table(&spec, std::slice::from_ref(&ds), &|_| {}).unwrap());
}

#[test]
#[ignore]
fn explore_truth() {
    let trials: Vec<_> = (1..=2).map(|s| read_tuy(&reference(&format!("ident/armax_truth_seed{s}.csv")), false)).collect();
    for det in [false, true] {
        let spec = TableSpec { estimation: Some(250..800), validation: Some(800..1050), detrend: det, ..TableSpec::default() };
        print(&order_table(&spec, &trials, &|_| {}).unwrap());
    }
    let sim: Vec<_> = (1..=10).map(make_record).collect();
    let spec = TableSpec { estimation: Some(250..800), validation: Some(800..1050), ..TableSpec::default() };
    let t0 = std::time::Instant::now();
    let t = order_table(&spec, &sim, &|_| {}).unwrap();
    eprintln!("{:?}", t0.elapsed());
    print(&t);
}
