//! The participant binaries' command-line contract: arguments a scene cannot run with exit
//! 2 with a message naming what is missing, before any solver starts.
//!
//! This integration test also makes `cargo test --release --workspace` build `cell-proc`
//! and `fluid-proc` (cargo builds a package's binaries for its integration tests only):
//! the end-to-end tests in `tests/` and the recorder's tests run them from the target
//! directory, so without it a clean build would have none and a warm one stale ones.

use std::path::{Path, PathBuf};
use std::process::Command;

fn scene(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs").join(rel)
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rbc-participants-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs `bin` with `args`; returns (exit code, stderr).
fn run(bin: &str, args: &[&str]) -> (Option<i32>, String) {
    let r = Command::new(bin).args(args).output().expect("the participant binary runs");
    (r.status.code(), String::from_utf8_lossy(&r.stderr).into_owned())
}

#[test]
fn a_coupled_scene_without_a_run_id_is_refused_by_both_participants() {
    let s = scene("coupled/rbc-periodic-channel1-U3.toml");
    for bin in [env!("CARGO_BIN_EXE_cell-proc"), env!("CARGO_BIN_EXE_fluid-proc")] {
        let out = out_dir("no-run-id");
        let (code, err) = run(bin, &["--scene", &s.to_string_lossy(), "--out", &out.to_string_lossy()]);
        assert_eq!(code, Some(2), "{bin}: {err}");
        assert!(err.contains("--run-id"), "{bin}: {err}");
        assert!(!out.join("summary.json").exists(), "{bin} wrote a summary for a run it refused");
        let _ = std::fs::remove_dir_all(&out);
    }
}

#[test]
fn frames_without_a_run_id_and_a_missing_scene_exit_2_naming_them() {
    let out = out_dir("frames");
    let stretch = scene("stretch/nv500.toml");
    let (code, err) = run(env!("CARGO_BIN_EXE_cell-proc"), &["--scene", &stretch.to_string_lossy(), "--out", &out.to_string_lossy(), "--frames"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--frames needs --run-id"), "{err}");
    let missing = scene("no-such-scene.toml");
    let (code, err) = run(env!("CARGO_BIN_EXE_fluid-proc"), &["--scene", &missing.to_string_lossy(), "--out", &out.to_string_lossy()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("no-such-scene.toml"), "the error does not name the scene file: {err}");
    let _ = std::fs::remove_dir_all(&out);
}
