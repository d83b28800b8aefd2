//! Regression: Ms of the thesis PID loop on the anchor plant was reported as 2.1232 instead
//! of 2.6259, and with the backward derivative as 2.8636 instead of 2.9165. The stationary-point polynomial
//! A′B − AB′ in x = cos θ is ill-conditioned when closed-loop poles sit close to the circle
//! (|z| = 0.993 here, a resonance peak ~0.007 rad wide): its computed roots were off by
//! ~3e-4 in x or came out as a complex pair, and a 128-point guard grid stepped over the
//! peak. Now the candidates only seed a climb on the exact derivative of ln|S| evaluated in z.
#![allow(clippy::unwrap_used)]

mod control_common;

use control_common::{anchor_plant, rel};
use softpid::control::margins::margins;
use softpid::control::{C64, Derivative, Pid, PidConfig};

#[test]
fn narrow_sensitivity_peak_of_a_lightly_damped_loop_is_found() {
    for (cfg, want) in [
        (
            PidConfig::thesis(148.95, 1325.45, 4.19, 0.01),
            2.625904618831657,
        ),
        (
            PidConfig {
                derivative: Derivative::Backward,
                ..PidConfig::thesis(148.95, 1325.45, 4.19, 0.01)
            },
            2.916498031472952,
        ),
    ] {
        let l = Pid::new(cfg)
            .unwrap()
            .tf()
            .unwrap()
            .series(&anchor_plant())
            .unwrap();
        let m = margins(&l).unwrap();
        assert!(rel(m.ms.unwrap(), want) < 1e-9, "{:?} vs {want}", m.ms);
        // It is a stationary point: |S| falls off on both sides.
        let s = l.sensitivity().unwrap();
        let th = m.wms.unwrap() * 0.01;
        let at = |t: f64| s.eval(C64::from_polar(1.0, t)).norm();
        assert!(at(th) >= at(th + 1e-4) && at(th) >= at(th - 1e-4));
    }
}
