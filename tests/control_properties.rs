//! Properties over random plants and controllers: the exact crossings really put a pole on
//! the circle and delimit the stable gain intervals; the PID difference equation equals its
//! C(z) for any gains; exact margins satisfy their defining conditions.
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use softpid::control::margins::margins;
use softpid::control::rlocus::LocusProblem;
use softpid::control::{C64, Derivative, Integrator, Pid, PidConfig, Poly, Tf};

/// A random stable plant: 1–3 poles (real or a pair) inside |z| < 0.98, one or two zeros,
/// positive DC gain or not, a delay of one sample.
fn plant() -> impl Strategy<Value = Tf> {
    (
        prop::collection::vec(-0.95f64..0.97, 1..3),
        prop::option::of((0.3f64..0.98, 0.05f64..2.5)),
        prop::collection::vec(-1.5f64..0.9, 0..2),
        0.01f64..2.0,
    )
        .prop_map(|(real, pair, zeros, gain)| {
            let mut poles: Vec<C64> = real.into_iter().map(|x| C64::new(x, 0.0)).collect();
            if let Some((r, th)) = pair {
                poles.push(C64::from_polar(r, th));
                poles.push(C64::from_polar(r, -th));
            }
            let zs: Vec<C64> = zeros.into_iter().map(|x| C64::new(x, 0.0)).collect();
            let zs = if zs.len() >= poles.len() {
                zs[..poles.len() - 1].to_vec()
            } else {
                zs
            };
            let num = Poly::from_roots(&zs).scale(gain);
            Tf::new(num, Poly::from_roots(&poles), 0.01).unwrap()
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn crossings_are_exact_and_delimit_the_stable_intervals(g in plant(), extra in any::<bool>()) {
        let l = if extra { Tf::integrator(0.01).unwrap().series(&g).unwrap() } else { g };
        let p = LocusProblem::of_loop(&l);
        let cs = p.crossings().unwrap();
        for c in &cs {
            let r = p.char_poly(c.k).roots().unwrap();
            let d = r.iter().map(|z| (z.norm() - 1.0).abs()).fold(f64::INFINITY, f64::min);
            prop_assert!(d < 1e-7, "K = {}: nearest |z| − 1 = {}", c.k, d);
        }
        let iv = p.stable_intervals().unwrap();
        let top = cs.last().map_or(10.0, |c| c.k) * 2.0;
        for i in 1..200 {
            let k = top * i as f64 / 200.0;
            if cs.iter().any(|c| (k - c.k).abs() < 1e-6 * c.k) { continue; }
            let inside = iv.iter().any(|v| k > v.lo && v.hi.is_none_or(|h| k < h));
            prop_assert_eq!(p.is_stable(k), inside, "K = {}", k);
        }
    }

    #[test]
    fn pid_difference_equation_equals_its_transfer_function(
        kp in 0.0f64..50.0, ki in 0.0f64..500.0, kd in 0.0f64..2.0, n in 5.0f64..500.0,
        integ in 0usize..3, der in 0usize..3, extra in any::<bool>(),
    ) {
        let integrator = [Integrator::ForwardEuler, Integrator::BackwardEuler, Integrator::Trapezoidal][integ];
        let derivative = [Derivative::Forward, Derivative::Backward, Derivative::Filtered { n }][der];
        let cfg = PidConfig { integrator, derivative, extra_integrator: extra, ..PidConfig::new(kp, ki, kd, 0.01) };
        match Pid::new(cfg.clone()) {
            Err(_) => prop_assert!(der == 0 && !extra),
            Ok(mut pid) => {
                let s = pid.tf().unwrap().series_expansion(120).unwrap();
                let scale = s.iter().fold(1.0f64, |m, x| m.max(x.abs()));
                for (k, want) in s.iter().enumerate() {
                    let got = pid.step_error(if k == 0 { 1.0 } else { 0.0 });
                    prop_assert!((got - want).abs() <= 1e-10 * scale, "{:?} k = {}", cfg, k);
                }
            }
        }
    }

    #[test]
    fn exact_margins_satisfy_their_defining_conditions(g in plant(), kp in 0.1f64..20.0, ki in 0.0f64..50.0) {
        let pid = Pid::new(PidConfig::new(kp, ki, 0.0, 0.01)).unwrap();
        let l = pid.tf().unwrap().series(&g).unwrap();
        let m = margins(&l).unwrap();
        for &(w, _) in &m.gain_crossovers {
            prop_assert!((l.freq_response(w).norm() - 1.0).abs() < 1e-8);
        }
        for c in &m.phase_crossovers {
            let v = l.freq_response(c.w);
            prop_assert!(v.re < 0.0 && (v.re + 1.0 / c.k).abs() < 1e-8 * (1.0 / c.k));
        }
        if let Some(ms) = m.ms {
            let s = l.sensitivity().unwrap();
            let grid = (0..=2000).map(|i| s.eval(C64::from_polar(1.0, std::f64::consts::PI * i as f64 / 2000.0)).norm()).fold(0.0, f64::max);
            prop_assert!(ms >= grid * (1.0 - 1e-9), "Ms {} below grid {}", ms, grid);
        }
    }
}
