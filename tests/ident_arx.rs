//! ARX least squares: exact recovery, nk = 0, errors on bad data, and no panic for any order
//! on the reference files.
#![allow(clippy::unwrap_used)]

mod ident_common;

use ident_common::*;
use rayon::prelude::*;
use softpid::experiment::Dataset;
use softpid::ident::{ArmaxSpec, ArxSpec, FitOptions, IdentError, Model, Structure};

fn noise_free(a: &[f64], b: &[f64], nk: usize) -> Dataset {
    make_record_with(7, a, b, &[1.0], nk, 0.0)
}

#[test]
fn arx_recovers_noise_free_parameters_to_1e_9() {
    let a = [1.0, -1.2, 0.5, -0.1];
    let b = [0.3, -0.1, 0.05];
    for nk in [0, 1, 3] {
        let ds = noise_free(&a, &b, nk);
        let m = ArxSpec { na: 3, nb: 3, nk }.fit(&ds).unwrap();
        for (x, y) in m.a.iter().zip(&a) {
            assert!((x - y).abs() < 1e-9, "nk={nk} a {:?}", m.a);
        }
        for (x, y) in m.b.iter().zip(&b) {
            assert!((x - y).abs() < 1e-9, "nk={nk} b {:?}", m.b);
        }
        assert!(m.loss.unwrap() < 1e-20);
    }
}

#[test]
fn armax_on_noise_free_arx_data_recovers_the_parameters() {
    let a = [1.0, -1.498, 0.728];
    let b = [0.0065, 0.0053];
    let ds = noise_free(&a, &b, 0);
    let m = ArmaxSpec {
        na: 2,
        nb: 2,
        nc: 1,
        nk: 0,
    }
    .fit(&ds)
    .unwrap();
    for (x, y) in m.a.iter().zip(&a) {
        assert!((x - y).abs() < 1e-7, "a {:?}", m.a);
    }
    for (x, y) in m.b.iter().zip(&b) {
        assert!((x - y).abs() < 1e-9, "b {:?}", m.b);
    }
}

#[test]
fn arx_model_carries_statistics_and_round_trips_through_json() {
    let ds = make_record(3);
    let m = ArxSpec {
        na: 2,
        nb: 2,
        nk: 0,
    }
    .fit(&ds)
    .unwrap();
    let info = m.estimation.as_ref().unwrap();
    assert_eq!((info.start, info.end), (250, 1050));
    assert!(info.converged && info.detrend.is_none());
    assert_eq!(m.covariance.len(), 4);
    let std = m.std.as_ref().unwrap();
    assert!((std.a[1] - m.covariance[0][0].sqrt()).abs() < 1e-15);
    let json = serde_json::to_string(&m).unwrap();
    let back: Model = serde_json::from_str(&json).unwrap();
    // serde_json parses floats to within an ulp or so (no `float_roundtrip` feature).
    let close = |x: &[f64], y: &[f64]| {
        x.iter()
            .zip(y)
            .all(|(p, q)| approx::relative_eq!(p, q, max_relative = 1e-15))
    };
    assert!(close(&back.a, &m.a) && close(&back.b, &m.b));
    for (r, s) in back.covariance.iter().zip(&m.covariance) {
        assert!(close(r, s));
    }
    assert_eq!(back.estimation, m.estimation);
}

#[test]
fn minimal_model_file_still_deserialises() {
    let m: Model = serde_json::from_str(
        r#"{"structure":"armax","ts":0.01,"nk":0,"a":[1,-1.498,0.728],"b":[0.0065,0.0053],"c":[1,0.945]}"#,
    )
    .unwrap();
    m.validate().unwrap();
    assert!(m.std.is_none() && m.covariance.is_empty() && m.estimation.is_none());
    assert_eq!(m.structure, Structure::Armax);
}

#[test]
fn detrending_is_recorded_in_the_model() {
    let ds = make_record(4);
    let opts = FitOptions {
        detrend: true,
        ..FitOptions::default()
    };
    let m = ArxSpec {
        na: 2,
        nb: 2,
        nk: 0,
    }
    .fit_with(&ds, &opts)
    .unwrap();
    let o = m.offsets().unwrap();
    assert!(
        (o.u - 27.5).abs() < 1.0 && (o.y - 1.41).abs() < 0.1,
        "{o:?}"
    );
}

#[test]
fn constant_input_is_reported_as_not_exciting_with_the_order() {
    let mut ds = make_record(5);
    ds.u.iter_mut().for_each(|v| *v = 27.5);
    let e = ArxSpec {
        na: 2,
        nb: 2,
        nk: 1,
    }
    .fit(&ds)
    .unwrap_err();
    assert_eq!(
        e,
        IdentError::NotExciting {
            nb: 2,
            needed: 2,
            found: 0,
            start: 250,
            end: 1050
        }
    );
    assert!(e.to_string().contains("nb = 2"), "{e}");
    let e = ArmaxSpec {
        na: 2,
        nb: 2,
        nc: 1,
        nk: 0,
    }
    .fit(&ds)
    .unwrap_err();
    assert!(matches!(e, IdentError::NotExciting { found: 0, .. }), "{e}");
}

#[test]
fn nan_in_the_window_is_reported_with_its_row() {
    let mut ds = make_record(6);
    ds.u[400] = f64::NAN;
    let e = ArxSpec {
        na: 2,
        nb: 2,
        nk: 1,
    }
    .fit(&ds)
    .unwrap_err();
    assert_eq!(
        e,
        IdentError::NotFinite {
            signal: "u",
            row: 400
        }
    );
    ds.u[400] = 27.5;
    ds.y[401] = f64::INFINITY;
    let e = ArmaxSpec {
        na: 2,
        nb: 2,
        nc: 1,
        nk: 1,
    }
    .fit(&ds)
    .unwrap_err();
    assert_eq!(
        e,
        IdentError::NotFinite {
            signal: "y",
            row: 401
        }
    );
}

#[test]
fn too_short_windows_and_too_many_parameters_are_errors() {
    let ds = make_record(8);
    let short = FitOptions {
        range: Some(250..253),
        ..FitOptions::default()
    };
    let e = ArxSpec {
        na: 2,
        nb: 2,
        nk: 0,
    }
    .fit_with(&ds, &short)
    .unwrap_err();
    assert!(
        matches!(e, IdentError::NotEnoughSamples { found: 3, .. }),
        "{e}"
    );
    let small = FitOptions {
        range: Some(250..275),
        ..FitOptions::default()
    };
    let e = ArmaxSpec {
        na: 10,
        nb: 10,
        nc: 10,
        nk: 0,
    }
    .fit_with(&ds, &small)
    .unwrap_err();
    assert!(matches!(e, IdentError::TooManyParameters { .. }), "{e}");
    let e = ArxSpec {
        na: 11,
        nb: 2,
        nk: 0,
    }
    .fit(&ds)
    .unwrap_err();
    assert!(
        matches!(
            e,
            IdentError::InvalidOrder {
                what: "na",
                value: 11,
                ..
            }
        ),
        "{e}"
    );
    let e = ArxSpec {
        na: 2,
        nb: 0,
        nk: 0,
    }
    .fit(&ds)
    .unwrap_err();
    assert!(
        matches!(e, IdentError::InvalidOrder { what: "nb", .. }),
        "{e}"
    );
    let bad = FitOptions {
        range: Some(900..2000),
        ..FitOptions::default()
    };
    let e = ArxSpec {
        na: 2,
        nb: 2,
        nk: 0,
    }
    .fit_with(&ds, &bad)
    .unwrap_err();
    assert_eq!(
        e,
        IdentError::BadRange {
            start: 900,
            end: 2000,
            len: 1050
        }
    );
}

#[test]
fn constant_output_is_rank_deficient_not_nan() {
    let mut ds = make_record(9);
    ds.y.iter_mut().for_each(|v| *v = 1.0);
    let e = ArxSpec {
        na: 2,
        nb: 2,
        nk: 1,
    }
    .fit(&ds)
    .unwrap_err();
    assert!(matches!(e, IdentError::RankDeficient { .. }), "{e}");
}

/// Fit ARX and ARMAX (na = nb = nc = n, nk = 1) for n = 1..=10 on every reference `t,u,y`
/// file; errors are fine (reported), panics and non-finite models are not. `ramp_rows` limits
/// the 8201-row ramp record (the full record takes ~1 min in the dev profile).
fn no_panic_on_reference_files(ramp_rows: Option<usize>) {
    let files = [
        ("ident/armax_truth_seed1.csv", false),
        ("ident/armax_truth_seed2.csv", false),
        ("finger/prbs_seed1.csv", true),
        ("finger/prbs_seed1_q.csv", false),
        ("finger/step_response.csv", true),
        ("finger/step_response.csv", false),
        ("finger/ramp.csv", false),
    ];
    let jobs: Vec<(usize, usize, bool)> = (0..files.len())
        .flat_map(|f| (1..=10).flat_map(move |n| [(f, n, false), (f, n, true)]))
        .collect();
    let data: Vec<Dataset> = files
        .iter()
        .map(|(f, hb)| {
            let mut d = read_tuy(&reference(f), *hb);
            if let (Some(r), true) = (ramp_rows, f.contains("ramp")) {
                d.t.truncate(r);
                d.u.truncate(r);
                d.y.truncate(r);
            }
            d
        })
        .collect();
    let outcomes: Vec<String> = jobs
        .par_iter()
        .map(|&(f, n, armax)| {
            let ds = &data[f];
            let r = if armax {
                ArmaxSpec {
                    na: n,
                    nb: n,
                    nc: n,
                    nk: 1,
                }
                .fit(ds)
            } else {
                ArxSpec {
                    na: n,
                    nb: n,
                    nk: 1,
                }
                .fit(ds)
            };
            match r {
                Ok(m) => {
                    m.validate().unwrap();
                    assert!(m.theta().iter().all(|v| v.is_finite()));
                    assert!(m.loss.unwrap().is_finite());
                    serde_json::to_string(&m).unwrap();
                    format!("{} n={n} armax={armax}: ok", files[f].0)
                }
                Err(e) => format!("{} n={n} armax={armax}: {e}", files[f].0),
            }
        })
        .collect();
    for o in &outcomes {
        eprintln!("{o}");
    }
}

#[test]
fn no_order_1_to_10_panics_or_returns_non_finite_on_the_reference_files() {
    no_panic_on_reference_files(Some(1500));
}

#[test]
// Not in the plain `cargo test` (about a minute); CI runs it: `.ci/run` calls
// `cargo test --test ident_arx -- --ignored`.
#[ignore = "about a minute: the whole 8201-row ramp record at every ARMAX order"]
fn no_order_1_to_10_panics_on_the_whole_ramp_record() {
    no_panic_on_reference_files(None);
}
