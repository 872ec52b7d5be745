//! End-to-end: the real `rbc` and `cell-proc` binaries on the stretching scenes.

use std::path::{Path, PathBuf};
use std::process::Command;

use workspace_tests::{bin, out_dir, scene};

const SHORT: [&str; 6] = ["--set", "stretch.levels=3", "--set", "stretch.relax_time=0.5 s", "--set", "stretch.average_time=0.2 s"];

/// Runs `program` (`rbc run` or `cell-proc`) on the short Nv = 500 stretch with `extra`
/// arguments; returns the exit code and the output directory.
fn run_short(name: &str, program: &str, extra: &[&str], cell_proc: &Path) -> (Option<i32>, PathBuf) {
    let out = out_dir(name);
    let (out_s, scene_s) = (out.to_string_lossy().into_owned(), scene("stretch/nv500.toml"));
    let mut args: Vec<&str> = match program {
        "rbc" => vec!["run", &scene_s, "--out", &out_s],
        _ => vec!["--scene", &scene_s, "--out", &out_s],
    };
    args.extend(SHORT);
    args.extend(extra);
    let st = Command::new(bin(program)).args(&args).env("RBC_CELL_PROC", cell_proc).status().unwrap();
    (st.code(), out)
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary.json exists")).unwrap()
}

#[test]
fn rbc_run_starts_cell_proc_alone_and_writes_the_summary_contract() {
    let (code, out) = run_short("ok", "rbc", &[], &bin("cell-proc"));
    assert_eq!(code, Some(0));
    let s = summary(&out);
    assert_eq!(s["status"], "ok");
    assert_eq!(s["processes"], serde_json::json!(["cell-proc"]));
    assert!(s["steps"].as_u64().unwrap() > 0);
    assert!(s["wall_time_s"].as_f64().unwrap() > 0.0);
    assert!(s["message"].as_str().unwrap().contains("completed"));
    // The resolved scene carries the overrides, in SI.
    assert_eq!(s["scene"]["stretch"]["levels"], 3);
    assert_eq!(s["scene"]["stretch"]["relax_time"], "5e-1 s");
    let csv = std::fs::read_to_string(out.join("stretch.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines.next().unwrap().starts_with("force_pN,axial_um,transverse_um"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 3);
    assert!((rows[2][0] - 200.0).abs() < 1e-9);
    assert!(rows[2][1] > rows[0][1] + 5.0 && rows[2][2] < rows[0][2] - 2.0, "the cell did not stretch: {rows:?}");
    assert_eq!(s["results"]["cell-proc"]["counters"]["escaped"], 0);
    assert!(out.join("final_state.bin").exists());
}

#[test]
fn an_unstable_run_exits_3_names_the_check_and_keeps_the_last_good_state() {
    let (code, out) = run_short("unstable", "rbc", &["--set", "run.time_step=20 ms"], &bin("cell-proc"));
    assert_eq!(code, Some(3));
    let s = summary(&out);
    assert_eq!(s["status"], "unstable");
    let msg = s["message"].as_str().unwrap();
    assert!(msg.contains("step") && msg.contains("time step too large"), "{msg}");
    assert!(out.join("last_good_state.bin").exists());
    assert!(!out.join("final_state.bin").exists(), "an unstable run must not present a final state");
}

#[test]
fn cell_proc_by_hand_runs_the_same_scene_and_writes_its_own_summary() {
    let (code, out) = run_short("by-hand", "cell-proc", &[], &bin("cell-proc"));
    assert_eq!(code, Some(0));
    let s = summary(&out);
    assert_eq!(s["status"], "ok");
    assert_eq!(s["processes"], serde_json::json!(["cell-proc"]));
    assert!(out.join("stretch.csv").exists());
}

#[test]
fn a_missing_participant_binary_is_a_failed_run_with_a_summary() {
    let (code, out) = run_short("missing", "rbc", &[], Path::new("/nonexistent/cell-proc"));
    assert_eq!(code, Some(1));
    let s = summary(&out);
    assert_eq!(s["status"], "failed");
    assert!(s["message"].as_str().unwrap().contains("could not start"), "{}", s["message"]);
}
