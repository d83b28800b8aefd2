//! The report in a real browser: headless Chromium (Debian package `chromium`, installed by
//! `.ci/run`) opens `report.html` from disk with the network disabled and takes a
//! screenshot, which must show the report: mostly white page with a substantial amount of
//! drawn (non-white) pixels in several colours. Without Chromium it fails under `CI` and,
//! elsewhere, returns early after printing why (`tests/common::tool_present_or_skip`).
#![allow(clippy::unwrap_used)]

use std::process::Command;

mod session_common;

use session_common::common;

fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|c| {
            Command::new(c)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
}

#[test]
fn headless_chromium_renders_the_report_non_blank() {
    let browser = chromium();
    if !common::tool_present_or_skip(
        browser.is_some(),
        "headless Chromium",
        "the browser check did not run (apt-get install chromium)",
    ) {
        return;
    }
    let Some(browser) = browser else { return };
    let dir = tempfile::tempdir().unwrap();
    let s = session_common::full_session();
    let w = softpid::report::write_report(&s, dir.path()).unwrap();
    let html = std::fs::read_to_string(&w.html).unwrap();
    for forbidden in ["<script", "<link", "src=\"http", "href=\"http", "@import"] {
        assert!(
            !html.contains(forbidden),
            "report.html references {forbidden}"
        );
    }
    let shot = dir.path().join("shot.png");
    let profile = tempfile::tempdir().unwrap();
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--window-size=1000,3000",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", w.html.display()))
        .output()
        .unwrap();
    assert!(
        shot.exists(),
        "no screenshot; chromium said:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    assert!(px >= 3, "unexpected PNG colour type {:?}", info.color_type);
    let pixels: Vec<&[u8]> = buf[..info.buffer_size()].chunks(px).collect();
    let non_white = pixels
        .iter()
        .filter(|p| p[0] < 240 || p[1] < 240 || p[2] < 240)
        .count();
    let blue = pixels.iter().filter(|p| p[2] > 150 && p[0] < 100).count();
    let red = pixels
        .iter()
        .filter(|p| p[0] > 180 && p[1] < 90 && p[2] < 90)
        .count();
    let frac = non_white as f64 / pixels.len() as f64;
    println!(
        "screenshot {}×{}: {:.1} % non-white, {blue} blue and {red} red pixels",
        info.width,
        info.height,
        100.0 * frac
    );
    assert!(
        frac > 0.02 && frac < 0.9,
        "screenshot looks blank or broken: {:.2} % drawn",
        100.0 * frac
    );
    assert!(
        blue > 500 && red > 200,
        "figures (blue and red series) are not visible: {blue} blue, {red} red"
    );
}
