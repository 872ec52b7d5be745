//! Recording overhead: the reduced croissant (`configs/paper/croissant-I0U3r1-ci.toml`,
//! its whole 25 ms, or `RBC_BENCH_MS` ms with a 1 ms ramp) by `rbc run`, with and without
//! `--record` (and `--vtk` when `RBC_BENCH_VTK=1`) at the default cadence (100 frames
//! over the run), alternated `RBC_BENCH_REPEATS` times (default 2). Prints each
//! wall time, the median ratio recorded / plain (the goal: at most 1.03), the `.rrd` size
//! per simulated ms, and checks that both runs end on the same membrane, byte for byte.
//!
//! Run: `cargo bench -p recorder --bench record_bench` (it uses the release binaries next
//! to it: `cargo build --release` first). Figures: docs/recording.md.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use workspace_tests::{bin as target_bin, env_or, repo_root as repo};

/// One `rbc run`; returns the wall time (s) and the output folder.
fn run(scene: &Path, sets: &[String], out: &Path, record: bool, vtk: bool) -> f64 {
    let _ = std::fs::remove_dir_all(out);
    let mut cmd = Command::new(target_bin("rbc"));
    cmd.args(["run", &scene.to_string_lossy(), "--out", &out.to_string_lossy()]);
    for s in sets {
        cmd.args(["--set", s]);
    }
    if record {
        cmd.args(["--record", &out.join("run.rrd").to_string_lossy()]);
    }
    if vtk {
        cmd.args(["--vtk", &out.join("vtk").to_string_lossy()]);
    }
    cmd.env("RBC_CELL_PROC", target_bin("cell-proc")).env("RBC_FLUID_PROC", target_bin("fluid-proc")).env("RBC_RBC_RECORDER", target_bin("rbc-recorder"));
    let t = Instant::now();
    let r = cmd.output().unwrap();
    let wall = t.elapsed().as_secs_f64();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    wall
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // The whole reduced croissant (25 ms) unless RBC_BENCH_MS shortens it (with a 1 ms ramp).
    let ms: f64 = env_or("RBC_BENCH_MS", 0.0);
    let repeats: usize = env_or("RBC_BENCH_REPEATS", 2);
    let vtk = env_or("RBC_BENCH_VTK", 0) == 1;
    let scene = repo().join("configs/paper/croissant-I0U3r1-ci.toml");
    let sets =
        if ms > 0.0 { vec![format!("fluid.duration={ms} ms"), "fluid.inflow.relax_time=0 ms".into(), "fluid.inflow.ramp_time=1 ms".into()] } else { vec![] };
    let ms = if ms > 0.0 { ms } else { scene::load_scene(&scene, &[]).unwrap().fluid.unwrap().duration.si() * 1e3 };
    let base = std::env::temp_dir().join(format!("rbc-record-bench-{}", std::process::id()));
    let (plain_out, rec_out) = (base.join("plain"), base.join("recorded"));
    let (mut plain, mut recorded, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..repeats {
        let a = run(&scene, &sets, &plain_out, false, false);
        let b = run(&scene, &sets, &rec_out, true, vtk);
        println!("repeat {r}: plain {a:.2} s, recorded {b:.2} s, ratio {:.4}", b / a);
        assert_eq!(
            std::fs::read(plain_out.join("membrane_final.csv")).unwrap(),
            std::fs::read(rec_out.join("membrane_final.csv")).unwrap(),
            "recording changed the result"
        );
        plain.push(a);
        recorded.push(b);
        ratios.push(b / a);
    }
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(rec_out.join("summary.json")).unwrap()).unwrap();
    let rec = &summary["results"]["rbc-recorder"];
    let bytes = rec["rrd"]["bytes"].as_f64().unwrap();
    println!(
        "recording overhead on {ms:.1} ms of the reduced croissant ({} frames per stream, {} lost): median plain {:.2} s, recorded {:.2} s, median ratio {:.4} (goal <= 1.03)",
        rec["streams"]["cell"]["received"], rec["frames_lost"], median(&mut plain), median(&mut recorded), median(&mut ratios)
    );
    println!(".rrd: {:.2} MB, {:.3} MB per simulated ms; results identical with and without recording", bytes / 1e6, bytes / 1e6 / ms);
    if vtk {
        println!("vtk: {} files", rec["vtk"]["files"]);
    }
    let _ = std::fs::remove_dir_all(&base);
}
