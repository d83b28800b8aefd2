//! The order table: sensible recommendations on the reference data, determinism across
//! thread counts, progress reporting.
#![allow(clippy::unwrap_used)]

mod ident_common;

use ident_common::*;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use softpid::experiment::Dataset;
use softpid::ident::Structure;
use softpid::ident::order_table::{NcMode, OrderTable, TableSpec, order_table, order_table_with};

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

fn finger_spec(detrend: bool, nc_mode: NcMode) -> TableSpec {
    TableSpec {
        estimation: Some(251..810),
        validation: Some(811..1050),
        detrend,
        nc_mode,
        ..TableSpec::default()
    }
}

#[test]
fn finger_order_table_recommends_an_order_with_validation_fit_above_75_percent() {
    let ds = read_tuy(&reference("finger/prbs_seed1.csv"), true);
    for (detrend, mode) in [
        (false, NcMode::Equal),
        (true, NcMode::Equal),
        (true, NcMode::One),
    ] {
        let t = order_table(
            &finger_spec(detrend, mode),
            std::slice::from_ref(&ds),
            &|_| {},
        )
        .unwrap();
        let rec = t.recommended.clone().unwrap();
        let row = t.row(rec.n).unwrap();
        let val = row.val_fit.unwrap().mean;
        eprintln!(
            "detrend={detrend} {mode:?}: n = {} val fit {val:.1} %: {}",
            rec.n, rec.reason
        );
        assert_eq!(t.nk, 1, "held-before finger data have nk = 1");
        assert!(val >= 75.0, "{}", rec.reason);
        assert!(row.stable && row.cancellation_trials == 0);
        // Order 2 is clearly worse on fresh data, as the reference PEM found.
        assert!(t.row(2).unwrap().val_fit.unwrap().mean < 60.0);
    }
}

#[test]
fn order_table_on_the_armax_truth_recommends_order_2_and_flags_overfitting() {
    let trials: Vec<Dataset> = (1..=2)
        .map(|s| read_tuy(&reference(&format!("ident/armax_truth_seed{s}.csv")), false))
        .collect();
    let spec = TableSpec {
        orders: (1..=5).collect(),
        estimation: Some(250..800),
        validation: Some(800..1050),
        ..TableSpec::default()
    };
    let t = order_table(&spec, &trials, &|_| {}).unwrap();
    print(&t);
    let rec = t.recommended.clone().unwrap();
    assert_eq!(rec.n, 2, "{}", rec.reason);
    assert_eq!(t.nk, 0);
    assert_eq!(t.row(2).unwrap().picks.bic, 2);
    assert!(t.row(2).unwrap().white);
    assert!(
        t.row(5).unwrap().cancellations > 0,
        "order 5 over-fits: cancellations expected"
    );
}

#[test]
fn order_table_from_simulated_prbs_trials_recommends_the_true_order() {
    let spec = TableSpec {
        orders: (1..=4).collect(),
        nc_mode: NcMode::One,
        nk: Some(0),
        estimation: Some(250..800),
        validation: Some(800..1050),
        ..TableSpec::default()
    };
    let make = |i: usize| -> Result<Dataset, String> { Ok(make_record(100 + i as u64)) };
    let t = order_table_with(&spec, 6, &make, &|_| {}).unwrap();
    print(&t);
    assert_eq!(t.trials, 6);
    assert_eq!(t.recommended.as_ref().unwrap().n, 2);
    let r2 = t.row(2).unwrap();
    assert!(r2.bic.unwrap().std > 0.0 && r2.fitted == 6);
    assert!(r2.picks.bic >= 5);
}

#[test]
fn a_failing_trial_generator_is_reported_with_its_index() {
    let make = |i: usize| -> Result<Dataset, String> {
        if i == 2 {
            Err("plant diverged".into())
        } else {
            Ok(make_record(i as u64))
        }
    };
    let e = order_table_with(&TableSpec::default(), 3, &make, &|_| {}).unwrap_err();
    assert_eq!(e.to_string(), "trial 2: plant diverged");
}

fn table_json(threads: usize, trials: &[Dataset], spec: &TableSpec) -> (String, Vec<String>) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let t = pool.install(|| order_table(spec, trials, &|_| {})).unwrap();
    let models = t
        .cells
        .iter()
        .flatten()
        .map(|c| serde_json::to_string(&c.as_ref().unwrap().model).unwrap())
        .collect();
    (serde_json::to_string(&t).unwrap(), models)
}

#[test]
fn order_table_is_bit_identical_for_any_thread_count_and_run() {
    let trials: Vec<Dataset> = (1..=3).map(make_record).collect();
    let spec = TableSpec {
        orders: (1..=3).collect(),
        estimation: Some(250..800),
        validation: Some(800..1050),
        ..TableSpec::default()
    };
    let one = table_json(1, &trials, &spec);
    let two = table_json(2, &trials, &spec);
    let four = table_json(4, &trials, &spec);
    assert_eq!(one, two);
    assert_eq!(one, four);
    assert_eq!(one, table_json(2, &trials, &spec));
}

#[test]
fn progress_reports_every_cell_once() {
    let trials: Vec<Dataset> = (1..=2).map(make_record).collect();
    let spec = TableSpec {
        structure: Structure::Arx,
        orders: (1..=4).collect(),
        ..TableSpec::default()
    };
    let count = AtomicUsize::new(0);
    let seen = Mutex::new(Vec::new());
    let t = order_table(&spec, &trials, &|p| {
        count.fetch_add(1, Ordering::Relaxed);
        assert_eq!(p.total, 8);
        seen.lock().unwrap().push((p.n, p.trial, p.done));
    })
    .unwrap();
    assert_eq!(count.load(Ordering::Relaxed), 8);
    let mut s = seen.into_inner().unwrap();
    s.sort();
    assert_eq!(s.iter().map(|x| (x.0, x.1)).collect::<Vec<_>>().len(), 8);
    let mut done: Vec<usize> = s.iter().map(|x| x.2).collect();
    done.sort();
    assert_eq!(done, (1..=8).collect::<Vec<_>>());
    assert!(t.rows.iter().all(|r| r.nc == 0));
}

#[test]
fn empty_tables_and_bad_orders_are_errors() {
    let trials = vec![make_record(1)];
    let spec = TableSpec {
        orders: vec![],
        ..TableSpec::default()
    };
    assert!(order_table(&spec, &trials, &|_| {}).is_err());
    assert!(order_table(&TableSpec::default(), &[], &|_| {}).is_err());
    let spec = TableSpec {
        orders: vec![11],
        ..TableSpec::default()
    };
    assert!(order_table(&spec, &trials, &|_| {}).is_err());
}
