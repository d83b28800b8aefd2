//! Root locus: python-control's root_locus_map points, branch continuity, adaptive
//! sampling near breakaway points, and the loci in kp, ki and kd.
#![allow(clippy::unwrap_used)]

mod control_common;

use control_common::{anchor_plant, load_model, rel};
use softpid::control::rlocus::AdaptiveOptions;
use softpid::control::{C64, LocusGain, LocusProblem, Pid, PidConfig, Poly, Tf};

fn sorted(mut v: Vec<C64>) -> Vec<C64> {
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    v
}

#[test]
fn locus_points_match_python_control_root_locus_map() {
    // python-control 0.10.2 root_locus_map(Ts/(z−1)·G, gains = [0, 50, 100, 200, 400]).
    let l = Tf::integrator(0.01)
        .unwrap()
        .series(&anchor_plant())
        .unwrap();
    let p = LocusProblem::of_loop(&l);
    let gains = [0.0, 50.0, 100.0, 200.0, 400.0];
    let py: [[(f64, f64); 3]; 5] = [
        [
            (0.9480999999999967, -0.27295858660243416),
            (0.9480999999999967, 0.27295858660243416),
            (1.0000000000000093, 0.0),
        ],
        [
            (0.9507586736090561, -0.2733650038235615),
            (0.9507586736090561, 0.2733650038235615),
            (0.9946826527818868, 0.0),
        ],
        [
            (0.953416672355593, -0.27384835296984944),
            (0.953416672355593, 0.27384835296984944),
            (0.9893666552888166, 0.0),
        ],
        [
            (0.9587069102620998, -0.27504565502970507),
            (0.9587069102620998, 0.27504565502970507),
            (0.9787861794757972, 0.0),
        ],
        [
            (0.9581493814966314, 0.0),
            (0.969025309251686, -0.27832058601819176),
            (0.969025309251686, 0.27832058601819176),
        ],
    ];
    let rl = p.locus(&gains).unwrap();
    assert_eq!(rl.branches.len(), 3);
    for (i, row) in py.iter().enumerate() {
        let ours: Vec<C64> = rl.branches.iter().map(|b| b[i]).collect();
        for (re, im) in row {
            // python-control's own K = 0 point carries 9e-15 of round-off.
            let want = C64::new(*re, *im);
            let d = ours
                .iter()
                .map(|z| (z - want).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(d < 1e-9, "K = {}: {want} missing ({d})", gains[i]);
        }
    }
}

#[test]
fn branches_are_continuous_on_a_fine_grid() {
    let l = Tf::integrator(0.01)
        .unwrap()
        .series(&anchor_plant())
        .unwrap();
    let p = LocusProblem::of_loop(&l);
    let gains: Vec<f64> = (0..1000).map(|i| 500.0 * i as f64 / 999.0).collect();
    let rl = p.locus(&gains).unwrap();
    for b in &rl.branches {
        for w in b.windows(2) {
            assert!((w[1] - w[0]).norm() < 0.01, "jump {} → {}", w[0], w[1]);
        }
    }
    // The real branch starts at the integrator pole z = 1 and moves inside.
    let real = rl
        .branches
        .iter()
        .find(|b| b[0].im == 0.0 && (b[0].re - 1.0).abs() < 1e-9)
        .unwrap();
    assert!(real[1].re < 1.0);
}

#[test]
fn adaptive_sampling_refines_breakaway_points_and_includes_the_crossings() {
    // 1 + K/((z − 0.5)(z − 0.7)): poles meet at z = 0.6 for K = 0.01 and split into a pair
    // with |z|² = 0.35 + K, which reaches the circle at K = 0.65.
    let l = Tf::new(Poly::constant(1.0), Poly::new(vec![0.35, -1.2, 1.0]), 0.01).unwrap();
    let p = LocusProblem::of_loop(&l);
    let u = p.ultimate().unwrap().unwrap();
    assert!(rel(u.ku, 0.65) < 1e-12);
    let opt = AdaptiveOptions::up_to(2.0);
    let rl = p.adaptive_locus(&opt).unwrap();
    assert!(rl.gains.len() < opt.max_points);
    assert!(rl.gains.windows(2).all(|w| w[0] < w[1]));
    assert!(rl.gains.contains(&u.ku));
    // Around the breakaway (poles move like √(K − 0.01)) the gain steps are much finer than
    // at K ≈ 0.5, where the pair moves linearly.
    let step_near = |k0: f64, w: f64| {
        rl.gains
            .windows(2)
            .filter(|s| (s[0] - k0).abs() < w)
            .map(|s| s[1] - s[0])
            .fold(f64::INFINITY, f64::min)
    };
    let (fine, coarse) = (step_near(0.01, 1e-3), step_near(0.5, 0.05));
    assert!(fine < 0.05 * coarse, "breakaway step {fine} vs {coarse}");
    for b in &rl.branches {
        for w in b.windows(2) {
            assert!((w[1] - w[0]).norm() / w[0].norm().max(1.0) <= opt.max_step + 1e-12);
        }
    }
}

#[test]
fn single_gain_loci_pass_through_the_design_poles() {
    let g = Tf::from_model(&load_model("armax2")).unwrap();
    let pid = Pid::new(PidConfig::thesis(66.6, 816.4, 1.357, 0.01)).unwrap();
    let design = LocusProblem::of_pid(&pid, &g, LocusGain::Overall).unwrap();
    let want = sorted(design.char_poly(1.0).roots().unwrap());
    for (gain, k) in [
        (LocusGain::Kp, 66.6),
        (LocusGain::Ki, 816.4),
        (LocusGain::Kd, 1.357),
    ] {
        let p = LocusProblem::of_pid(&pid, &g, gain).unwrap();
        let got = sorted(p.char_poly(k).roots().unwrap());
        assert_eq!(got.len(), want.len());
        for (a, b) in got.iter().zip(&want) {
            assert!((a - b).norm() < 1e-9, "{gain:?}: {a} vs {b}");
        }
        // The kp-locus at kp = 0 still has the ki and kd terms.
        assert!(p.stable_intervals().is_ok());
    }
}

#[test]
fn stable_intervals_of_the_design_contain_the_design_gain() {
    let g = Tf::from_model(&load_model("armax2")).unwrap();
    let pid = Pid::new(PidConfig::thesis(66.6, 816.4, 1.357, 0.01)).unwrap();
    let p = LocusProblem::of_pid(&pid, &g, LocusGain::Overall).unwrap();
    let iv = p.stable_intervals().unwrap();
    assert!(
        iv.iter()
            .any(|v| v.lo < 1.0 && v.hi.is_some_and(|h| h > 1.0))
    );
    // The upper end of that interval is the gain margin.
    let gm = softpid::control::margins::margins(&pid.tf().unwrap().series(&g).unwrap())
        .unwrap()
        .gm
        .unwrap();
    assert!(iv.iter().any(|v| v.hi.is_some_and(|h| rel(h, gm) < 1e-12)));
}
