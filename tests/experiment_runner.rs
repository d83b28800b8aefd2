//! The runner plays designs and recordings into mock plants in the iddata timing convention.
#![allow(clippy::unwrap_used)]

use softpid::experiment::{
    Dataset, DatasetMeta, PrbsDesign, ReadOptions, RunError, parse_csv_str, play, replay,
    run_design, run_design_with_progress, to_csv_string,
};
use softpid::plant::{Plant, PlantError};

/// A discrete second-order system x_{k+1} = A x_k + B u_k, y = x1, channel `x2` = x2.
struct SecondOrder {
    x: [f64; 2],
    t: f64,
    steps: usize,
    fail_at: Option<usize>,
}

impl SecondOrder {
    fn new() -> Self {
        Self {
            x: [0.0, 0.0],
            t: 0.0,
            steps: 0,
            fail_at: None,
        }
    }
}

impl Plant for SecondOrder {
    fn channel_names(&self) -> Vec<String> {
        vec!["x2".into()]
    }
    fn measure(&mut self, channels: &mut Vec<f64>) -> f64 {
        channels.clear();
        channels.push(self.x[1]);
        self.x[0]
    }
    fn advance(&mut self, u: f64, ts: f64) -> Result<(), PlantError> {
        if !u.is_finite() {
            return Err(PlantError::BadInput(u));
        }
        if Some(self.steps) == self.fail_at {
            return Err(PlantError::Diverged { t: self.t });
        }
        let [x1, x2] = self.x;
        self.x = [1.5 * x1 - 0.7 * x2 + 0.01 * u, x1];
        self.t += ts;
        self.steps += 1;
        Ok(())
    }
    fn time(&self) -> f64 {
        self.t
    }
}

/// The same system simulated by hand in the iddata convention.
fn reference(u: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (mut x1, mut x2) = (0.0, 0.0);
    let (mut y, mut c) = (vec![], vec![]);
    for &uk in u {
        y.push(x1);
        c.push(x2);
        let n1 = 1.5 * x1 - 0.7 * x2 + 0.01 * uk;
        x2 = x1;
        x1 = n1;
    }
    (y, c)
}

#[test]
fn runner_logs_y_before_the_input_acts() {
    let design = PrbsDesign::default();
    let mut p = SecondOrder::new();
    let d = run_design(&mut p, &design, Some("second-order")).unwrap();
    let u = design.samples().unwrap();
    let (y, c) = reference(&u);
    assert_eq!(d.u, u);
    assert_eq!(d.y, y);
    assert_eq!(d.channel("x2").unwrap(), &c[..]);
    assert_eq!(d.warmup, 250);
    assert_eq!(d.t[1049], 1049.0 * 0.01);
    assert_eq!(p.steps, 1050, "advanced once per row");
    assert_eq!(d.meta.finger.as_deref(), Some("second-order"));
    assert_eq!(d.meta.seed, Some(1));
    assert!(
        d.meta
            .design
            .as_deref()
            .unwrap()
            .starts_with("random binary (seed 1), hold 0.1 s, levels 25/30")
    );
    d.validate().unwrap();
}

#[test]
fn same_seed_gives_bit_identical_datasets() {
    let a = run_design(&mut SecondOrder::new(), &PrbsDesign::default(), None).unwrap();
    let b = run_design(&mut SecondOrder::new(), &PrbsDesign::default(), None).unwrap();
    assert_eq!(to_csv_string(&a), to_csv_string(&b));
}

#[test]
fn progress_reports_to_completion() {
    let mut calls = vec![];
    run_design_with_progress(
        &mut SecondOrder::new(),
        &PrbsDesign::default(),
        None,
        &mut |d, n| calls.push((d, n)),
    )
    .unwrap();
    assert!(calls.len() >= 50 && calls.len() <= 101, "{}", calls.len());
    assert_eq!(*calls.last().unwrap(), (1050, 1050));
    assert!(calls.windows(2).all(|w| w[0].0 < w[1].0));
}

#[test]
fn plant_failure_names_the_sample() {
    let mut p = SecondOrder::new();
    p.fail_at = Some(300);
    let e = run_design(&mut p, &PrbsDesign::default(), None).unwrap_err();
    assert!(matches!(e, RunError::Plant { k: 300, .. }), "{e:?}");
    assert!(
        e.to_string()
            .starts_with("the plant failed at sample 300 (t = 3 s)"),
        "{e}"
    );
}

#[test]
fn invalid_design_is_an_error_before_anything_runs() {
    let mut p = SecondOrder::new();
    let e = run_design(
        &mut p,
        &PrbsDesign {
            hold: 0.0,
            ..PrbsDesign::default()
        },
        None,
    )
    .unwrap_err();
    assert!(matches!(e, RunError::Design(_)));
    assert_eq!(p.steps, 0);
}

#[test]
fn replay_plays_the_recorded_input() {
    let rec = run_design(&mut SecondOrder::new(), &PrbsDesign::default(), None).unwrap();
    let text = to_csv_string(&rec);
    let back = parse_csv_str(&text, "rec.csv", &ReadOptions::default()).unwrap();
    let d = replay(
        &mut SecondOrder::new(),
        &back,
        Some("again"),
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(d.u, rec.u);
    assert_eq!(d.y, rec.y);
    assert_eq!(d.warmup, rec.warmup);
    assert!(d.meta.design.unwrap().starts_with("replay of the input of"));
}

#[test]
fn replay_of_a_held_before_file_applies_each_level_one_sample_earlier() {
    // A held-before log: row k's u was held during (t_{k-1}, t_k].
    let text = "t,u,y\n0,0,0\n0.01,1,0\n0.02,1,0\n0.03,2,0\n";
    let opts = ReadOptions {
        held_before: true,
        ..ReadOptions::default()
    };
    let rec = parse_csv_str(text, "log.csv", &opts).unwrap();
    let d = replay(&mut SecondOrder::new(), &rec, None, &mut |_, _| {}).unwrap();
    assert_eq!(d.u, vec![1.0, 1.0, 2.0]);
    assert_eq!(d.y[1], 0.01, "the level 1 acts from t = 0");
}

#[test]
fn non_finite_output_is_reported() {
    struct Nan;
    impl Plant for Nan {
        fn channel_names(&self) -> Vec<String> {
            vec![]
        }
        fn measure(&mut self, c: &mut Vec<f64>) -> f64 {
            c.clear();
            f64::NAN
        }
        fn advance(&mut self, _: f64, _: f64) -> Result<(), PlantError> {
            Ok(())
        }
        fn time(&self) -> f64 {
            0.0
        }
    }
    let e = play(
        &mut Nan,
        &[1.0, 2.0],
        0.01,
        0,
        DatasetMeta::default(),
        &mut |_, _| {},
    )
    .unwrap_err();
    assert!(matches!(e, RunError::Dataset(_)), "{e:?}");
}

#[test]
fn works_through_a_trait_object() {
    let mut p: Box<dyn Plant> = Box::new(SecondOrder::new());
    let d: Dataset = run_design(p.as_mut(), &PrbsDesign::mls(5, 0.05, 0.0, 1.0), None).unwrap();
    assert_eq!(d.len(), 250 + 31 * 5);
    assert_eq!(d.meta.seed, None);
}
