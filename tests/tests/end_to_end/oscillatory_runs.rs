//! End-to-end: the reduced oscillatory case (`configs/oscillatory/channel1-I4U3r3-ci.toml`,
//! the I4 U3 r3 pilot on Nv = 500, h = 0.5 µm, T = 10 ms, two periods) through `rbc run`
//! and `rbc report`: `results.propulsion` at T/5, T, 2T against the bounds of a cell
//! carried by a duct's Poiseuille flow, a periodic travel, the migration toward the axis;
//! `results.shapes`, and the same classes from the run's VTK frames (`rbc shapes`).

use std::process::Command;

use workspace_tests::{bin, out_dir, scene};

fn rbc() -> Command {
    let mut c = Command::new(bin("rbc"));
    c.env("RBC_FLUID_PROC", bin("fluid-proc")).env("RBC_CELL_PROC", bin("cell-proc"));
    c
}

#[test]
fn the_reduced_oscillatory_case_travels_periodically_and_is_reported() {
    let dir = out_dir("oscillatory-ci");
    let case = dir.join("study").join("I4U3r3-ci");
    // With a VTK frame at every series row (every 10 steps), for the shape check below.
    let vtk = case.join("vtk");
    let r = rbc()
        .args([
            "run",
            &scene("oscillatory/channel1-I4U3r3-ci.toml"),
            "--out",
            &case.to_string_lossy(),
            "--vtk",
            &vtk.to_string_lossy(),
            "--set",
            "output.record_every=10",
        ])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(0), "{}{}", String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(case.join("summary.json")).unwrap()).unwrap();
    let p = &s["results"]["propulsion"];
    assert_eq!(p["period_s"].as_f64(), Some(0.01));
    let labels: Vec<&String> = p["at"].as_object().unwrap().keys().collect();
    assert_eq!(labels, ["2T", "T", "T/5", "end"], "{p}");
    let at = |l: &str, k: usize| p["at"][l]["displacement_m"][k].as_f64().unwrap();
    let xp = |l: &str| p["at"][l]["plasma_displacement_m"].as_f64().unwrap();
    // The cell moves with the plasma, faster than its mean and slower than the duct's
    // centreline (u_max/U = 2.09 for a 12 × 10 µm duct, the series solution): 1 < k < 2.1.
    let k = at("T", 0) / xp("T");
    assert!(k > 1.0 && k < 2.1, "Δx_c(T)/X_p(T) = {k}");
    // The second period repeats the first: a regression guard (measured 0.1 %).
    let step = p["per_period_step_m"][0].as_f64().unwrap();
    assert!((step / at("T", 0) - 1.0).abs() < 0.05, "per-period step {step} against Δx_c(T) {}", at("T", 0));
    // Off the axis (r3 = 0.7 µm) the cell migrates toward it (non-inertial migration toward
    // the centreline, Coupier et al. 2008); measured 0.548 µm at 2T.
    let r0 = p["at"]["T/5"]["lateral_offset_m"].as_f64().unwrap();
    let r2 = p["at"]["2T"]["lateral_offset_m"].as_f64().unwrap();
    assert!(r2 < r0 && r0 < 0.7e-6 + 1e-9, "lateral offset {r0} at T/5, {r2} at 2T");
    // Its shapes: every series row classified (shape_series.csv beside cell_series.csv),
    // the first row the rest disc, and the frames of the export, measured after the run by
    // `rbc shapes --from-frames`, classified as the rows of the same steps.
    let shapes = &s["results"]["shapes"];
    assert_eq!(shapes["first_appearance_s"]["discocyte"].as_f64(), Some(0.0), "{shapes}");
    let rows = |f: &str| std::fs::read_to_string(case.join(f)).unwrap().lines().skip(1).map(String::from).collect::<Vec<_>>();
    let by_row = rows("shape_series.csv");
    assert_eq!(by_row.len(), rows("cell_series.csv").len());
    let r = rbc().args(["shapes", &case.to_string_lossy(), "--from-frames", "--draw-frames"]).output().unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let frames = std::fs::read_to_string(case.join("plots/frames/frames.csv")).unwrap();
    let row_class: std::collections::BTreeMap<String, String> = by_row
        .iter()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (format!("{:.6e}", f[0].parse::<f64>().unwrap()), f[1].to_string())
        })
        .collect();
    // The rows' concavity by time, to compare the descriptors themselves (printed to 5 decimals).
    let series = std::fs::read_to_string(case.join("cell_series.csv")).unwrap();
    let [t_s, cv]: [Vec<f64>; 2] = coupling::series::read_columns(&series, &["t_s", "convex_volume_ratio"]).unwrap().try_into().unwrap();
    let row_cv: std::collections::BTreeMap<String, f64> = t_s.iter().zip(&cv).map(|(t, c)| (format!("{t:.6e}"), *c)).collect();
    let mut matched = 0;
    for line in frames.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let t = format!("{:.6e}", f[1].parse::<f64>().unwrap());
        if let Some(class) = row_class.get(&t) {
            assert_eq!(class, f[2], "frame {} at t = {}: rows say {class}, the frame {}", f[0], f[1], f[2]);
            let frame_cv: f64 = f[7].parse().unwrap();
            assert!((frame_cv - row_cv[&t]).abs() <= 1e-5, "frame {}: V/V_hull {frame_cv} against the row's {}", f[0], row_cv[&t]);
            matched += 1;
        }
    }
    assert!(matched >= 10, "{matched} frames at the time of a series row");
    assert!(case.join("plots/frames/frame-00000.png").exists());
    // The report lists it (not a paper case: T = 10 ms).
    let out = dir.join("report");
    let r = rbc()
        .args(["report", &dir.join("study").to_string_lossy(), "--out", &out.to_string_lossy(), "--streamlines", &case.to_string_lossy()])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    // Its shapes in the report, and its co-moving streamlines (at least the discocyte's).
    assert!(md.contains("| I4U3r3-ci | rows | discocyte 0.00"), "{md}");
    assert!(md.contains("## Co-moving streamlines") && out.join("figures/streamlines-I4U3r3-ci-discocyte.png").exists(), "{md}");
    // Lines were traced: of the 48 seeds (16 heights at 3 stations) most give a line of
    // many points; the membrane's section is two-point segments, not counted here.
    let svg = std::fs::read_to_string(out.join("figures/streamlines-I4U3r3-ci-discocyte.svg")).unwrap();
    let traced = svg.split("points=\"").skip(1).filter(|p| p.split('"').next().unwrap_or("").split_whitespace().count() >= 10).count();
    assert!(traced >= 24, "{traced} traced streamlines of 48 seeds");
    assert!(md.contains("1 case folders, 0 of them paper cases; 1 ok"), "{md}");
    assert!(md.contains("| I4U3r3-ci | — | ok | 2.00"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}
