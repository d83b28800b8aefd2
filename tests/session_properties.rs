//! Round-trip property: any valid session saves and loads to an equal value, and the file
//! is byte-identical after a second save. Sessions are drawn by varying every kind of field
//! of the example (floats over the whole finite range including subnormals and −0, seeds
//! over all of u64, texts with any characters, optional sections present or absent).
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use softpid::control::{AntiWindup, Derivative, Gains, Integrator};
use softpid::experiment::PrbsKind;
use softpid::session::{Session, TuningMethod};

fn example() -> Session {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/sessions/example.json"
    ))
    .unwrap();
    Session::from_json_str(&text, "example.json").unwrap().0
}

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
        Just(-0.0),
        Just(f64::MIN_POSITIVE / 3.0),
        Just(f64::MAX),
        -1e3..1e3f64,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn valid_sessions_round_trip_exactly_and_resave_byte_identically(
        name in "[^\u{0}]{1,40}",
        notes in any::<String>(),
        seed in any::<u64>(),
        ys in proptest::collection::vec(finite(), 1..50),
        gains in (finite(), finite(), finite()),
        lim in proptest::option::of((-1e6..0.0f64, 0.0..1e6f64)),
        deriv in 0..3u8,
        integ in 0..3u8,
        aw in 0..3u8,
        n in 1e-3..1e4f64,
        with_result in any::<bool>(),
        created in proptest::option::of(0u64..4_000_000_000),
    ) {
        prop_assume!(!name.trim().is_empty());
        let mut s = example();
        s.name = name;
        s.notes = notes;
        s.timestamps.created = created.map(softpid::session::store::rfc3339_from_unix);
        s.experiment.design.kind = PrbsKind::Random { seed };
        let ds = s.experiment.dataset.as_mut().unwrap();
        let len = ds.y.len();
        for (k, y) in ys.iter().enumerate() {
            ds.y[k * 7 % len] = *y;
        }
        let set = &mut s.controller.settings;
        set.method = TuningMethod::Manual { gains: Gains { kp: gains.0, ki: gains.1, kd: gains.2 } };
        set.limits = lim.filter(|(a, b)| a < b);
        set.integrator = [Integrator::ForwardEuler, Integrator::BackwardEuler, Integrator::Trapezoidal][integ as usize];
        set.derivative = [Derivative::Forward, Derivative::Backward, Derivative::Filtered { n }][deriv as usize];
        // The forward derivative exists only with the extra integrator (whatever the example
        // session's controller is).
        set.extra_integrator |= set.derivative == Derivative::Forward;
        set.anti_windup = [AntiWindup::None, AntiWindup::Clamping, AntiWindup::BackCalculation { tt: n }][aw as usize];
        if !with_result {
            s.controller.result = None;
        } else if let Some(r) = s.controller.result.as_mut() {
            r.pid.kp = gains.0;
            r.pid.ki = gains.1;
            r.pid.kd = gains.2;
        }
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.json");
        s.save(&p).unwrap();
        let first = std::fs::read(&p).unwrap();
        let (back, warnings) = Session::load(&p).unwrap();
        prop_assert!(warnings.is_empty());
        prop_assert_eq!(&back, &s);
        // Bit-exact floats (PartialEq would accept 0.0 == −0.0).
        let (a, b) = (&back.experiment.dataset.as_ref().unwrap().y, &s.experiment.dataset.as_ref().unwrap().y);
        prop_assert!(a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits()));
        back.save(&p).unwrap();
        prop_assert_eq!(std::fs::read(&p).unwrap(), first);
    }
}
