//! End-to-end: the real `rbc` and `fluid-proc` binaries on the fluid-only channel scenes.

use std::path::Path;
use std::process::Command;

use workspace_tests::{bin, out_dir, scene};

use fluid_proc::{Bc, Grid, HelmholtzSolver};


const I0: &str = "channel/periodic-channel1-I0U3.toml";
const I1: &str = "channel/periodic-channel1-I1U1.toml";

fn rbc(args: &[&str]) -> std::process::Output {
    Command::new(bin("rbc")).args(args).env("RBC_FLUID_PROC", bin("fluid-proc")).output().unwrap()
}

fn read_csv(path: &Path) -> (String, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    (header, rows)
}

/// u_max/u_mean of the discrete fully developed duct flow on the scene's cross-section:
/// −L_h u = 1 with no-slip walls, 24 × 20 cells of 0.5 µm.
fn grid_duct_ratio() -> f64 {
    let g = Grid::new([1, 24, 20], [3e-6, 0.5e-6, 0.5e-6]).unwrap();
    let mut solver = HelmholtzSolver::new(g, [Bc::Periodic, Bc::DirichletFace, Bc::DirichletFace], 0.0, 1.0).unwrap();
    let mut u = vec![0.0; g.len()];
    solver.solve(&vec![1.0; g.len()], &mut u);
    let mean = u.iter().sum::<f64>() / u.len() as f64;
    u.iter().fold(0.0f64, |m, &x| m.max(x)) / mean
}

#[test]
fn constant_inflow_runs_fluid_proc_alone_with_the_imposed_flow_rate_and_the_duct_profile() {
    let out = out_dir("fluid-i0");
    let o = out.to_string_lossy().into_owned();
    let r = rbc(&["run", &scene(I0), "--out", &o]);
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "ok");
    assert_eq!(summary["processes"], serde_json::json!(["fluid-proc"]));
    assert_eq!(summary["steps"], 100);

    let (header, rows) = read_csv(&out.join("series.csv"));
    assert_eq!(header, "t_s,inflow_velocity_m_s,flow_rate_m3_s,pressure_drop_pa,max_divergence");
    assert_eq!(rows.len(), 100);
    let area = 12e-6 * 10e-6;
    for row in &rows {
        let q = row[1] * area;
        assert!(((row[2] - q) / q).abs() < 1e-10, "flow rate {} vs U L_y L_z = {q} at t = {}", row[2], row[0]);
        assert!(row[4] < 1e-9, "max divergence {} 1/s at t = {}", row[4], row[0]);
    }
    // Developed flow at 2 mm/s: Δp = G L_x with the duct series G = 2.89e5 Pa/m per mm/s
    // (μ = 1.2 mPa s); the 0.5 µm grid is 0.8 % low (second order).
    let dp = rows.last().unwrap()[3];
    let dp_series = 2.0 * 2.89e5 * 24e-6;
    assert!(((dp - dp_series) / dp_series).abs() < 0.02, "Δp = {dp} Pa vs {dp_series} Pa");

    let (header, profile) = read_csv(&out.join("profile.csv"));
    assert_eq!(header, "y_m,z_m,u_m_s");
    assert_eq!(profile.len(), 24 * 20);
    let mean = profile.iter().map(|r| r[2]).sum::<f64>() / profile.len() as f64;
    assert!(((mean - 2e-3) / 2e-3).abs() < 1e-10, "profile mean {mean}");
    let ratio = profile.iter().fold(0.0f64, |m, r| m.max(r[2])) / mean;
    let duct = grid_duct_ratio();
    assert!((ratio - duct).abs() < 1e-3, "u_max/u_mean = {ratio}, grid duct value {duct}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn sinusoidal_inflow_runs_by_hand_and_follows_the_waveform() {
    let out = out_dir("fluid-i1");
    let o = out.to_string_lossy().into_owned();
    let st = Command::new(bin("fluid-proc")).args(["--scene", &scene(I1), "--out", &o]).status().unwrap();
    assert_eq!(st.code(), Some(0));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["processes"], serde_json::json!(["fluid-proc"]));
    let (_, rows) = read_csv(&out.join("series.csv"));
    assert_eq!(rows.len(), 100);
    // Peak forward at t = 10 ms: U = 1 mm/s; backward peak at 40 ms: −1 mm/s.
    let at = |t: f64| rows.iter().find(|r| (r[0] - t).abs() < 1e-9).unwrap().clone();
    assert!((at(0.010)[1] - 1e-3).abs() < 1e-12 && (at(0.040)[1] + 1e-3).abs() < 1e-12);
    assert!(at(0.010)[3] > 0.0 && at(0.040)[3] < 0.0, "pressure drop follows the flow direction");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn check_prints_the_fluid_numbers_and_bad_fluid_scenes_exit_2_naming_the_key() {
    let r = rbc(&["check", &scene(I0)]);
    assert!(r.status.success());
    let text = String::from_utf8(r.stdout).unwrap();
    for needle in ["processes: fluid-proc", "peak shear rate U/L_z = 200 s^-1", "Re = U L_y/nu = 0.02", "viscous time L_z^2/nu = 0.08333 ms", "24 x 20 cells"] {
        assert!(text.contains(needle), "`rbc check` lacks `{needle}`:\n{text}");
    }
    assert!(!text.contains("cell-proc"));
    let s = scene(I0);
    for (set, key, value) in [
        ("fluid.height=-10 um", "fluid.height", "e-6 m is not accepted: a positive"),
        ("fluid.backend=shear", "fluid.backend", "not implemented yet"),
        ("fluid.backend=channel", "fluid.backend", "not implemented yet"),
        ("fluid.cells=[8, 1, 20]", "fluid.cells", "[8, 1, 20]"),
        ("fluid.inflow.amplitude=1 mm/s", "fluid.inflow.amplitude", "not a key"),
        ("fluid.density=1000", "fluid.density", "kg/m^3"),
    ] {
        for cmd in ["check", "run"] {
            let out = out_dir("fluid-bad");
            let o = out.to_string_lossy().into_owned();
            let args: Vec<&str> = if cmd == "run" { vec!["run", &s, "--out", &o, "--set", set] } else { vec!["check", &s, "--set", set] };
            let r = rbc(&args);
            assert_eq!(r.status.code(), Some(2), "{cmd} {set}");
            let err = String::from_utf8(r.stderr).unwrap();
            assert!(err.contains("periodic-channel1-I0U3.toml") && err.contains(key) && err.contains(value), "{set}: {err}");
        }
    }
}

#[test]
fn a_scene_with_both_cell_and_fluid_is_refused_until_the_coupling_issue() {
    let stretch = std::fs::read_to_string(scene("stretch/nv500.toml")).unwrap();
    let fluid = std::fs::read_to_string(scene(I0)).unwrap();
    let fluid = &fluid[fluid.find("[fluid]").unwrap()..];
    let dir = out_dir("fluid-coupled");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("coupled.toml");
    std::fs::write(&path, format!("{stretch}\n{fluid}")).unwrap();
    let p = path.to_string_lossy().into_owned();
    let o = dir.join("out").to_string_lossy().into_owned();
    for args in [vec!["run", p.as_str(), "--out", o.as_str()], vec!["check", p.as_str()]] {
        let r = rbc(&args);
        assert_eq!(r.status.code(), Some(2), "rbc {}", args[0]);
        let err = String::from_utf8(r.stderr).unwrap();
        assert!(err.contains("coupled run, which arrives with the coupling issue") && err.contains("coupled.toml"), "{err}");
    }
    assert!(!dir.join("out").join("summary.json").exists());
    let st = Command::new(bin("fluid-proc")).args(["--scene", &p, "--out", &o]).status().unwrap();
    assert_eq!(st.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}
