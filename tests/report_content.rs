//! What the report says, on `sessions/example.json` (the default scenario with every step
//! run): the verdict sentence at the top for the recommended controller and for a hunting
//! controller chosen by the user (its numbers read from the session), the order table's marks
//! (★ recommended, ✔ the session's model) and precision, the finger "modified from
//! somo-finger.toml" with every parameter that differs, and captions without raw markup.
#![allow(clippy::unwrap_used)]

use softpid::report::{Block, render, to_html, to_markdown, verdict};
use softpid::session::{Session, pipeline};

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sessions/example.json");

fn example() -> Session {
    Session::load(std::path::Path::new(EXAMPLE)).unwrap().0
}

fn candidate_index(s: &Session, name: &str) -> usize {
    let v = s.verification.result.as_ref().unwrap();
    v.candidates
        .iter()
        .position(|c| c.candidate.name == name)
        .unwrap_or_else(|| panic!("no candidate {name}"))
}

/// The paragraph after the heading `heading`.
fn para_after(blocks: &[Block], heading: &str) -> String {
    let i = blocks
        .iter()
        .position(|b| matches!(b, Block::Heading { text, .. } if text == heading))
        .unwrap_or_else(|| panic!("no heading {heading}"));
    match &blocks[i + 1] {
        Block::Para(t) => t.clone(),
        b => panic!("after {heading}: {b:?}"),
    }
}

#[test]
fn verdict_of_the_default_session_names_the_recommended_controller_and_its_plant_results() {
    let s = example();
    let expected = "Chosen controller: robust PID Ms 1.6 ARMAX(4) + FF (recommended: it qualifies on the plant with the lowest worst-case ramp RMSE) — tracks the ramp at 0.00040 cm RMSE after the first flip (worst case 0.0037 cm over the plant cases); no hunting; survives the 0.25 cm step.";
    assert_eq!(verdict(&s), expected);
    // At the top of the report: the first heading, right after the introduction.
    let r = render(&s).unwrap();
    assert!(
        matches!(&r.blocks[1], Block::Heading { text, .. } if text == "Verdict"),
        "{:?}",
        r.blocks[1]
    );
    assert_eq!(para_after(&r.blocks, "Verdict"), expected);
    assert!(to_markdown(&r).contains(expected));
    assert!(to_html(&r).contains(expected));
}

#[test]
fn verdict_numbers_come_from_the_stored_verification() {
    let mut s = example();
    let i = candidate_index(&s, "robust PID Ms 1.6 ARMAX(4) + FF");
    let v = s.verification.result.as_mut().unwrap();
    v.candidates[i].metrics.after_first_flip.rmse = 0.012345;
    v.candidates[i].robust.as_mut().unwrap().worst_rmse = 0.0456;
    let text = verdict(&s);
    assert!(
        text.contains("tracks the ramp at 0.012 cm RMSE after the first flip (worst case 0.046 cm over the plant cases)"),
        "{text}"
    );
}

#[test]
fn verdict_of_a_hunting_controller_chosen_by_the_user_says_not_recommended_with_its_frequency() {
    let mut s = example();
    let i = candidate_index(&s, "ZN PID+I ARMAX(4)");
    pipeline::adopt(&mut s, Some(i)).unwrap();
    let c = &s.verification.result.as_ref().unwrap().candidates[i];
    let hold = c.metrics.hold.unwrap();
    // The figures the sentence carries, as stored.
    assert!(hold.hunting);
    assert_eq!(format!("{:.2}", hold.freq_y_hz), "0.75");
    assert!((hold.amp_y - 0.056).abs() < 0.0005, "A = {}", hold.amp_y);
    let expected = "Chosen controller: ZN PID+I ARMAX(4) (chosen by the user) — tracks the ramp at 0.020 cm RMSE after the first flip; hunts at 0.75 Hz, ±0.056 cm; survives the 0.25 cm step: not recommended. The recommended candidate is robust PID Ms 1.6 ARMAX(4) + FF (0.00040 cm RMSE after the first flip).";
    assert_eq!(verdict(&s), expected);
    let r = render(&s).unwrap();
    assert_eq!(para_after(&r.blocks, "Verdict"), expected);
}

#[test]
fn verdict_without_a_verification_says_not_verified() {
    let mut s = example();
    s.verification = Default::default();
    let text = verdict(&s);
    assert!(
        text.starts_with(
            "The controller has NOT been verified on the plant (no candidate table); on the finger it tracks the ramp at"
        ),
        "{text}"
    );
}

fn order_table(r: &softpid::report::Report) -> softpid::report::Table {
    r.blocks
        .iter()
        .find_map(|b| match b {
            Block::Table(t) if t.head.iter().any(|h| h == "[na nb nc nk]") => Some(t.clone()),
            _ => None,
        })
        .unwrap()
}

#[test]
fn order_table_marks_recommended_and_chosen_orders_with_aic_to_a_tenth() {
    let s = example();
    let t = order_table(&render(&s).unwrap());
    // n = 4 is both recommended and the session's model.
    let row4 = t.rows.iter().position(|r| r[1] == "4").unwrap();
    assert_eq!(t.rows[row4][0], "★✔");
    assert_eq!(t.marked, Some(row4));
    assert_eq!(t.rows[row4][2], "[4 4 4 1]");
    let aic = &s.identification.order_table.as_ref().unwrap().rows[row4]
        .aic
        .unwrap()
        .mean;
    assert_eq!(t.rows[row4][3], format!("−{:.1}", aic.abs()));
    assert_eq!(t.rows[row4][3], "−5355.1");
    // Every AIC and BIC cell has one decimal.
    for r in &t.rows {
        for c in [&r[3], &r[4]] {
            let dec = c.rsplit('.').next().unwrap();
            assert_eq!(dec.len(), 1, "{c}");
        }
    }
    // A model of another order (the user's choice): ✔ moves there, ★ stays on n = 4.
    let mut s3 = s.clone();
    let ds = s3.experiment.dataset.clone().unwrap();
    let nk = s3.identification.model.as_ref().unwrap().nk;
    let spec = pipeline::table_spec(&s3, &ds);
    s3.identification.model = Some(pipeline::refit(&spec, 3, nk, &ds).unwrap());
    let r3 = render(&s3).unwrap();
    let t3 = order_table(&r3);
    let row3 = t3.rows.iter().position(|r| r[1] == "3").unwrap();
    assert_eq!(t3.rows[row3][0], "✔");
    assert_eq!(t3.rows[row4][0], "★");
    assert_eq!(t3.marked, Some(row3));
    assert!(
        to_markdown(&r3).contains("The session's model has the order n = 3, chosen by the user")
    );
}

#[test]
fn finger_modified_from_its_preset_lists_every_changed_parameter() {
    let mut s = example();
    let f = &mut s.finger.definition;
    f.set("joints.friction", "0.8").unwrap();
    f.set("tip.mass", "0.01").unwrap();
    f.set("measurement.noise_std", "0.002").unwrap();
    let md = to_markdown(&render(&s).unwrap());
    assert!(
        md.contains("As used: modified from somo-finger.toml (assets/fingers/somo-finger.toml): 3 parameters differ"),
        "{}",
        md.lines().find(|l| l.contains("As used")).unwrap_or("")
    );
    for row in [
        "| joints.friction | 0.4 | 0.8 |",
        "| tip.mass | 0 | 0.01 |",
        "| measurement.noise_std | 0 | 0.002 |",
    ] {
        assert!(md.contains(row), "missing {row}");
    }
    // Unmodified: said so, no difference table.
    let md0 = to_markdown(&render(&example()).unwrap());
    assert!(md0.contains(
        "As used: the definition of somo-finger.toml (assets/fingers/somo-finger.toml), unmodified"
    ));
    assert!(!md0.contains("Parameters that differ"));
}

#[test]
fn captions_and_headings_carry_no_raw_markup() {
    let r = render(&example()).unwrap();
    for b in &r.blocks {
        let text = match b {
            Block::Figure { caption, .. } => caption.clone(),
            Block::Table(t) => format!("{} {}", t.caption, t.head.join(" ")),
            Block::Heading { text, .. } => text.clone(),
            Block::Para(p) => p.clone(),
            Block::Code { .. } => continue,
        };
        for raw in ["^{", "_{", "\\omega", "$", "e^{j", "**", "<sub>", "<sup>"] {
            assert!(!text.contains(raw), "raw markup {raw:?} in: {text}");
        }
    }
}

#[test]
fn the_report_and_the_exports_carry_the_fingers_input_range_and_the_anti_windup() {
    let s = example();
    let md = to_markdown(&render(&s).unwrap());
    assert!(
        md.contains("Actuator: input range 0–40 (the finger definition). At the operating input u₀ = 27.5: reachable ΔR −0.010 to 1.791 cm at u 2–38"),
        "{}",
        md.lines().find(|l| l.contains("Actuator")).unwrap_or("")
    );
    assert!(
        md.contains("| output limits | 0–40 (actuation units) |"),
        "limits row"
    );
    assert!(
        md.contains("| anti-windup | back-calculation anti-windup, Tt = 0.0235 s |"),
        "{}",
        md.lines()
            .find(|l| l.contains("| anti-windup"))
            .unwrap_or("")
    );
    let cfg = &s.controller.result.as_ref().unwrap().pid;
    let m = softpid::report::exports::controller_matlab(cfg).unwrap();
    let py = softpid::report::exports::controller_python(cfg).unwrap();
    for (text, c) in [(&m, "%"), (&py, "#")] {
        assert!(text.contains("u_min = 0"), "{text}");
        assert!(text.contains("u_max = 40"), "{text}");
        assert!(
            text.contains("Tt = 0.0235") && text.contains(&format!("{c} back-calculation")),
            "{text}"
        );
    }
}

#[test]
fn a_controller_whose_limits_were_removed_on_purpose_says_so_in_the_report() {
    let mut s = example();
    let r = s.controller.result.as_mut().unwrap();
    r.pid.limits = None;
    s.controller.settings.limits = None;
    s.controller.settings.unlimited = true;
    let md = to_markdown(&render(&s).unwrap());
    assert!(
        md.contains("| output limits | none: removed on purpose, although the finger's input range 0–40 (the finger definition) |"),
        "{}",
        md.lines().find(|l| l.contains("| output limits")).unwrap_or("")
    );
}
