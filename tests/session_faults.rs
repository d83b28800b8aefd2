//! Interrupted saves never lose the previous session.
//!
//! * Fault injection: a save that fails at any stage (creating, writing, syncing the
//!   temporary file, keeping the backup, renaming, syncing the directory) leaves the previous
//!   file intact and loadable, and no temporary file behind.
//! * A real `kill -9`: a child process (this test binary, re-run with an environment
//!   variable) saves a large session in a loop; it is killed at random moments, 60 times;
//!   after each kill the file loads and is one of the two versions being written.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::time::Duration;

use softpid::session::Session;
use softpid::session::store::{self, Stage};

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/sessions/example.json");
const CHILD_ENV: &str = "SOFTPID_KILL9_CHILD_PATH";

fn example() -> Session {
    Session::load(EXAMPLE).unwrap().0
}

fn only_expected_files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_save_failing_at_any_stage_leaves_the_previous_file_intact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.json");
    let old = example();
    old.save(&path).unwrap();
    let old_bytes = std::fs::read(&path).unwrap();
    let mut new = old.clone();
    new.notes = "a newer version".into();
    let new_text = new.to_json_string().unwrap();
    for stage in Stage::ALL {
        let mut hook = stage.fail_at();
        let r = store::write_atomic_with(&path, new_text.as_bytes(), &mut hook);
        let e = r.expect_err("the injected fault must surface as an error");
        assert!(e.to_string().contains("injected failure"), "{e}");
        if stage == Stage::SyncDir {
            // The rename happened: the new file is complete, the old one is the backup.
            assert_eq!(std::fs::read_to_string(&path).unwrap(), new_text);
            assert_eq!(std::fs::read(store::backup_path(&path)).unwrap(), old_bytes);
            // Put the old file back for the next stage.
            std::fs::write(&path, &old_bytes).unwrap();
        } else {
            assert_eq!(
                std::fs::read(&path).unwrap(),
                old_bytes,
                "{stage:?} changed the file"
            );
        }
        let (back, _) = Session::load(&path).unwrap();
        assert_eq!(back, old, "{stage:?}");
        let files = only_expected_files(dir.path());
        assert!(
            files.iter().all(|f| f == "s.json" || f == "s.json.bak"),
            "{stage:?} left {files:?}"
        );
    }
}

#[test]
fn a_first_save_failing_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("new.json");
    let text = example().to_json_string().unwrap();
    for stage in [
        Stage::CreateTemp,
        Stage::Write,
        Stage::SyncFile,
        Stage::Rename,
    ] {
        let mut hook = stage.fail_at();
        assert!(store::write_atomic_with(&path, text.as_bytes(), &mut hook).is_err());
        assert!(!path.exists(), "{stage:?}");
        assert!(only_expected_files(dir.path()).is_empty(), "{stage:?}");
    }
}

#[test]
fn save_keeps_the_previous_version_as_bak_and_creates_the_directory() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sessions").join("a.json");
    let mut s = example();
    s.save(&path).unwrap();
    let v1 = std::fs::read(&path).unwrap();
    s.notes = "second".into();
    s.save(&path).unwrap();
    assert_eq!(std::fs::read(store::backup_path(&path)).unwrap(), v1);
    assert_eq!(Session::load(&path).unwrap().0.notes, "second");
}

/// A large session: the example with a 10× longer (imported) dataset, ≈ 4.5 MB of JSON.
fn big_session() -> Session {
    let mut big = example();
    let ds = big.experiment.dataset.as_mut().unwrap();
    let n = ds.len();
    for _ in 0..9 {
        let k0 = ds.t.len();
        for k in 0..n {
            ds.t.push((k0 + k) as f64 * ds.ts);
            ds.u.push(ds.u[k]);
            ds.y.push(ds.y[k]);
            for c in &mut ds.channels {
                c.values.push(c.values[k]);
            }
        }
    }
    big.experiment.source = softpid::session::DataSource::Imported {
        path: "synthetic".into(),
        held_before: false,
    };
    big
}

fn ready_marker(path: &Path) -> std::path::PathBuf {
    path.with_extension("ready")
}

/// The child side of the kill -9 test: save two alternating versions forever.
#[test]
fn kill9_child_saves_forever() {
    let Some(path) = std::env::var_os(CHILD_ENV) else {
        return; // only meaningful as the child of the kill -9 test
    };
    let path = std::path::PathBuf::from(path);
    let mut a = big_session();
    let mut b = a.clone();
    a.notes = "version A".into();
    b.notes = "version B".into();
    let (ta, tb) = (a.to_json_string().unwrap(), b.to_json_string().unwrap());
    // Tell the parent the saves start now (so its kill lands among them, not in the set-up).
    std::fs::write(ready_marker(&path), b"").unwrap();
    loop {
        for t in [&ta, &tb] {
            store::write_atomic_with(&path, t.as_bytes(), &mut |_| Ok(())).unwrap();
        }
    }
}

#[test]
fn kill_9_during_large_saves_never_corrupts_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big.json");
    let mut big = big_session();
    big.notes = "version A".into();
    let text = big.to_json_string().unwrap();
    assert!(text.len() > 3_000_000, "{}", text.len());
    std::fs::write(&path, &text).unwrap();
    let mut mid_save = 0;
    let exe = std::env::current_exe().unwrap();
    let iterations = 60;
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    for i in 0..iterations {
        let mut child = std::process::Command::new(&exe)
            .args([
                "--exact",
                "kill9_child_saves_forever",
                "--nocapture",
                "--test-threads",
                "1",
            ])
            .env(CHILD_ENV, &path)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        let marker = ready_marker(&path);
        let t0 = std::time::Instant::now();
        while !marker.exists() {
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "the child never started saving"
            );
            std::thread::sleep(Duration::from_millis(2));
        }
        let wait_ms = seed % 150;
        std::thread::sleep(Duration::from_millis(wait_ms));
        child.kill().unwrap(); // SIGKILL on Unix
        child.wait().unwrap();
        let (s, _) = Session::load(&path)
            .unwrap_or_else(|e| panic!("iteration {i} (killed after {wait_ms} ms): {e}"));
        assert!(
            s.notes == "version A" || s.notes == "version B",
            "iteration {i}: {}",
            s.notes
        );
        std::fs::remove_file(&marker).unwrap();
        // A temporary file left behind means the kill landed inside a save.
        let files = only_expected_files(dir.path());
        if files.iter().any(|f| f.contains(".tmp-")) {
            mid_save += 1;
        }
        for f in files.iter().filter(|f| f.starts_with('.')) {
            std::fs::remove_file(dir.path().join(f)).unwrap();
        }
    }
    println!("kill -9: {iterations} iterations, {mid_save} killed in the middle of a save");
    assert!(
        mid_save >= iterations / 4,
        "only {mid_save} kills landed inside a save"
    );
    // Stale temporary files of killed saves may remain; the session file is never one.
    for f in only_expected_files(dir.path()) {
        assert!(
            f == "big.json" || f == "big.json.bak" || f.starts_with(".big.json."),
            "{f}"
        );
    }
}
