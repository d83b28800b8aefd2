//! `softpid report sessions/example.json --out DIR` writes the full report — HTML with
//! inline SVG and CSS, Markdown with the same sections, every figure as an SVG file with
//! axis titles and a caption, and the C controller — in under 2 s.
#![allow(clippy::unwrap_used)]

use std::process::Command;
use std::time::Instant;

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sessions/example.json");

const FIGURES: [&str; 12] = [
    "fig-prbs.svg",
    "fig-spectrum.svg",
    "fig-orders.svg",
    "fig-pzmap.svg",
    "fig-bode.svg",
    "fig-residual-acf.svg",
    "fig-rlocus.svg",
    "fig-loop-bode.svg",
    "fig-model-step.svg",
    "fig-model-ramp.svg",
    "fig-tracking.svg",
    "fig-checks.svg",
];

#[test]
fn report_of_the_example_session_is_complete_and_fast() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("report");
    let t0 = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_softpid"))
        .args(["report", EXAMPLE, "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    let elapsed = t0.elapsed();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    println!("softpid report took {elapsed:?}");
    assert!(elapsed.as_secs_f64() < 2.0, "report took {elapsed:?}");
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    let md = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(html.contains("<style>"));
    for f in FIGURES {
        let svg =
            std::fs::read_to_string(out_dir.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(svg.starts_with("<svg") && svg.contains("<text"), "{f}");
        assert!(
            md.contains(&format!("]({f})")),
            "report.md does not show {f}"
        );
        assert!(
            html.contains(&format!("<figure id=\"{}\">", f.trim_end_matches(".svg"))),
            "report.html lacks {f}"
        );
    }
    assert_eq!(
        html.matches("<svg").count(),
        FIGURES.len(),
        "every figure inline, once"
    );
    assert_eq!(html.matches("<figcaption>").count(), FIGURES.len());
    // Axis titles with units on the time plots.
    let prbs = std::fs::read_to_string(out_dir.join("fig-prbs.svg")).unwrap();
    assert!(prbs.contains("time t (s)") && prbs.contains("output ΔR (cm)"));
    // Same sections in both formats.
    for heading in [
        "Finger",
        "Experiment",
        "Identification",
        "Order table",
        "Controller",
        "C implementation",
        "Closed loop on the finger",
        "Robustness",
    ] {
        assert!(
            html.contains(&format!(">{heading}</h")),
            "html lacks {heading}"
        );
        assert!(md.contains(&format!(" {heading}\n")), "md lacks {heading}");
    }
    assert!(
        html.contains("class=\"marked\""),
        "recommended order row not marked"
    );
    let c = std::fs::read_to_string(out_dir.join("softpid_controller.c")).unwrap();
    assert!(c.contains("double softpid_pid_step(softpid_pid_state *s, double r, double y)"));
    assert!(html.contains("softpid_pid_step"));
}
