//! End-to-end: the real `rbc` and `fluid-proc` binaries on the fluid-only channel scenes.

use std::path::Path;
use std::process::Command;

use workspace_tests::{bin, out_dir, scene};

use fluid_proc::scene_run::SERIES_HEADER;
use fluid_proc::{Bc, Grid, HelmholtzSolver};

const I0: &str = "channel/periodic-channel1-I0U3.toml";
const I1: &str = "channel/periodic-channel1-I1U1.toml";
const CHANNEL1: &str = "channel/channel1-I0U3.toml";
const SHEAR: &str = "channel/shear-steady.toml";

/// Columns of `series.csv`.
const T: usize = 0;
const U_IN: usize = 1;
const Q_IN: usize = 2;
const Q_OUT: usize = 3;
const DP: usize = 4;
const DIV: usize = 5;

/// `rbc run` on the shipped scene `rel` with `--set` overrides; asserts exit 0 and returns
/// the output folder and its summary.
fn run_ok(tag: &str, rel: &str, sets: &[&str]) -> (std::path::PathBuf, serde_json::Value) {
    let out = out_dir(tag);
    let o = out.to_string_lossy().into_owned();
    let mut args = vec!["run".to_string(), scene(rel), "--out".to_string(), o];
    for s in sets {
        args.extend(["--set".to_string(), s.to_string()]);
    }
    let r = rbc(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    (out, s)
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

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
    let (out, s) = run_ok("fluid-i0", I0, &[]);
    assert_eq!(s["status"], "ok");
    assert_eq!(s["processes"], serde_json::json!(["fluid-proc"]));
    assert_eq!(s["steps"], 100);

    let (header, rows) = read_csv(&out.join("series.csv"));
    assert_eq!(header, SERIES_HEADER);
    assert_eq!(rows.len(), 100);
    let area = 12e-6 * 10e-6;
    for row in &rows {
        let q = row[U_IN] * area;
        assert!(((row[Q_IN] - q) / q).abs() < 1e-10, "flow rate {} vs U L_y L_z = {q} at t = {}", row[Q_IN], row[T]);
        assert!(row[DIV] < 1e-9, "max divergence {} 1/s at t = {}", row[DIV], row[T]);
    }
    // Developed flow at 2 mm/s: Δp = G L_x with the duct series G = 2.89e5 Pa/m per mm/s
    // (μ = 1.2 mPa s); the 0.5 µm grid is 0.8 % low (second order).
    let dp = rows.last().unwrap()[DP];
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
    assert_eq!(summary(&out)["processes"], serde_json::json!(["fluid-proc"]));
    let (_, rows) = read_csv(&out.join("series.csv"));
    assert_eq!(rows.len(), 100);
    // Peak forward at t = 10 ms: U = 1 mm/s; backward peak at 40 ms: −1 mm/s.
    let at = |t: f64| rows.iter().find(|r| (r[0] - t).abs() < 1e-9).unwrap().clone();
    assert!((at(0.010)[U_IN] - 1e-3).abs() < 1e-12 && (at(0.040)[U_IN] + 1e-3).abs() < 1e-12);
    assert!(at(0.010)[DP] > 0.0 && at(0.040)[DP] < 0.0, "pressure drop follows the flow direction");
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
    assert!(text.contains("advective limit") && !text.contains("WARNING"), "{text}");
    // A time step beyond the advective limit is announced before the run.
    let r = rbc(&["check", &scene(CHANNEL1), "--set", "fluid.inflow.velocity=1 m/s"]);
    let text = String::from_utf8(r.stdout).unwrap();
    assert!(r.status.success() && text.contains("WARNING") && text.contains("check `CFL`"), "{text}");
    let s = scene(I0);
    for (set, key, value) in [
        ("fluid.height=-10 um", "fluid.height", "e-6 m is not accepted: a positive"),
        ("fluid.length=0 um", "fluid.length", "a positive"),
        ("fluid.viscosity=0 Pa s", "fluid.viscosity", "a positive"),
        ("fluid.backend=shear", "fluid.inflow", "not a key of backend = \"shear\""),
        ("fluid.backend=tube", "fluid.backend", "periodic-channel"),
        ("fluid.inflow_profile=plug", "fluid.inflow_profile", "channel"),
        ("fluid.series_every=0", "fluid.series_every", "≥ 1"),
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
fn a_scene_with_both_cell_and_fluid_but_no_coupling_table_is_refused() {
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
        assert!(err.contains("key `coupling`") && err.contains("needs [coupling]") && err.contains("coupled.toml"), "{err}");
    }
    assert!(!dir.join("out").join("summary.json").exists());
    let st = Command::new(bin("fluid-proc")).args(["--scene", &p, "--out", &o]).status().unwrap();
    assert_eq!(st.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn channel1_with_plug_inflow_conserves_flux_develops_and_has_the_duct_pressure_drop() {
    let (out, s) = run_ok("fluid-channel1", CHANNEL1, &[]);
    assert_eq!(s["processes"], serde_json::json!(["fluid-proc"]));
    let res = &s["results"]["fluid-proc"];
    assert_eq!(res["backend"], "channel");
    let (header, rows) = read_csv(&out.join("series.csv"));
    assert_eq!(header, SERIES_HEADER);
    assert_eq!(rows.len(), 100);
    let area = 12e-6 * 10e-6;
    for row in &rows {
        // The inflow face carries U L_y L_z exactly; the outflow carries the same to round-off.
        let q = row[U_IN] * area;
        assert!((row[Q_IN] - q).abs() <= 1e-12 * q.abs().max(1e-15), "inflow {} vs {q}", row[Q_IN]);
        assert!((row[Q_OUT] - row[Q_IN]).abs() <= 1e-12 * 2e-3 * area, "outflow {} vs inflow {} at t = {}", row[Q_OUT], row[Q_IN], row[T]);
    }
    // Developed at 2 mm/s over 90 µm: G L = 52.0 Pa from the duct series; the plug's
    // entrance adds a few per cent and the 0.5 µm grid takes 0.8 % off.
    let dp = rows.last().unwrap()[DP];
    let gl = 2.0 * 2.89e5 * 90e-6;
    println!("channel-1 pressure drop {dp:.3} Pa vs developed G L = {gl:.3} Pa");
    assert!(dp > gl && dp < 1.08 * gl, "Δp = {dp} Pa vs G L = {gl} Pa");
    // The centreline: the plug accelerates over the first ≈ 7 µm, then stays developed.
    let (header, line) = read_csv(&out.join("centreline.csv"));
    assert_eq!(header, "x_m,u_m_s");
    assert_eq!(line.len(), 180);
    let far = line.iter().filter(|r| r[0] > 20e-6).map(|r| r[1]).collect::<Vec<_>>();
    let spread = far.iter().fold(0.0f64, |m, u| m.max((u - far[0]).abs())) / far[0];
    assert!(spread < 1e-4, "the centreline beyond 20 µm varies by {spread:e}");
    assert!(line[0][1] < 0.9 * far[0], "the plug must start below the developed centreline");
    let (_, profile) = read_csv(&out.join("profile.csv"));
    let mean = profile.iter().map(|r| r[2]).sum::<f64>() / profile.len() as f64;
    let ratio = profile.iter().fold(0.0f64, |m, r| m.max(r[2])) / mean;
    assert!((ratio - grid_duct_ratio()).abs() < 1e-4, "mid-channel u_max/u_mean = {ratio}");
    for f in ["series.csv", "profile.csv", "centreline.csv", "final_state.bin"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let state: fluid_proc::scene_run::FluidState = bincode::deserialize(&std::fs::read(out.join("final_state.bin")).unwrap()).unwrap();
    assert_eq!((state.cells, state.u_m_s.len(), state.v_m_s.len()), ([180, 24, 20], 180 * 24 * 20, 180 * 23 * 20));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn shear_box_runs_alone_and_its_profile_is_linear() {
    let (out, s) = run_ok("fluid-shear", SHEAR, &["fluid.duration=5 ms"]);
    assert_eq!(s["processes"], serde_json::json!(["fluid-proc"]));
    let (_, profile) = read_csv(&out.join("profile.csv"));
    // γ̇ = 100 1/s, L_z = 10 µm: u = γ̇ (z − L_z/2).
    let worst = profile.iter().map(|r| (r[2] - 100.0 * (r[1] - 5e-6)).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-9 * 5e-4, "shear profile off the line by {worst:e} m/s");
    let _ = std::fs::remove_dir_all(&out);
}

/// Extreme inputs on Channel-1: each completes correctly or stops `unstable` (exit 3)
/// naming the check, with the last good state kept.
#[test]
fn extreme_inputs_complete_or_stop_unstable_naming_the_check() {
    let s = scene(CHANNEL1);
    let run = |name: &str, sets: &[&str]| {
        let out = out_dir(name);
        let o = out.to_string_lossy().into_owned();
        let mut args = vec!["run", s.as_str(), "--out", o.as_str()];
        for set in sets {
            args.extend(["--set", set]);
        }
        let r = rbc(&args);
        (r.status.code(), summary(&out), out)
    };
    // 1 m/s (Re ≈ 8 on the width) switched on abruptly, with a step within the advective
    // limit: completes, flux conserved.
    let (code, sm, out) = run("fluid-1ms", &["fluid.inflow.velocity=1 m/s", "fluid.inflow.ramp_time=0 ms", "fluid.time_step=0.1 us", "fluid.duration=20 us"]);
    assert_eq!(code, Some(0), "{}", sm["message"]);
    let res = &sm["results"]["fluid-proc"];
    assert!(res["max_flow_rate_error_over_peak"].as_f64().unwrap() < 1e-12);
    assert!(res["max_courant"].as_f64().unwrap() < 1.0);
    let _ = std::fs::remove_dir_all(&out);
    // The same flow at the scene's 20 µs step: far beyond the advective limit.
    let (code, sm, out) = run("fluid-1ms-dt", &["fluid.inflow.velocity=1 m/s", "fluid.inflow.ramp_time=0 ms"]);
    assert_eq!(code, Some(3));
    assert_eq!(sm["status"], "unstable");
    let msg = sm["message"].as_str().unwrap();
    assert!(msg.contains("check `CFL` failed") && msg.contains("at step 1") && msg.contains("index"), "{msg}");
    assert!(out.join("last_good_state.bin").exists() && out.join("last_good_profile.csv").exists());
    assert!(!out.join("final_state.bin").exists());
    let _ = std::fs::remove_dir_all(&out);
    // Abrupt waveform steps: a stepwise waveform without ramps reverses instantly.
    let (code, sm, out) = run(
        "fluid-abrupt",
        &["fluid.inflow={kind = \"stepwise\", forward_velocity = \"4.35 mm/s\", period = \"1 ms\", ramp_time = \"0 ms\"}", "fluid.duration=2 ms"],
    );
    assert_eq!(code, Some(0), "{}", sm["message"]);
    let (_, rows) = read_csv(&out.join("series.csv"));
    assert!(rows.iter().all(|r| (r[Q_OUT] - r[Q_IN]).abs() < 1e-12 * 4.35e-3 * 120e-12));
    assert!(rows.iter().any(|r| r[U_IN] < 0.0) && rows.iter().any(|r| r[U_IN] > 0.0));
    let _ = std::fs::remove_dir_all(&out);
    // Four cells across: completes, and the section mean is the inflow velocity.
    let (code, sm, out) = run("fluid-4cells", &["fluid.cells=[45, 4, 4]"]);
    assert_eq!(code, Some(0), "{}", sm["message"]);
    let (_, profile) = read_csv(&out.join("profile.csv"));
    assert_eq!(profile.len(), 16);
    let mean = profile.iter().map(|r| r[2]).sum::<f64>() / 16.0;
    assert!((mean / 2e-3 - 1.0).abs() < 1e-10, "4-cell section mean {mean}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_waveform_table_out_of_order_exits_2_naming_the_file() {
    let dir = out_dir("fluid-table");
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("bad.csv");
    std::fs::write(&table, "time_s,velocity_m_s\n0,0\n0.002,0.001\n0.001,0.002\n").unwrap();
    let set = format!("fluid.inflow={{kind = \"table\", file = \"{}\"}}", table.display());
    let o = dir.join("out").to_string_lossy().into_owned();
    let r = rbc(&["run", &scene(CHANNEL1), "--out", &o, "--set", &set]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8(r.stderr).unwrap();
    assert!(err.contains("fluid.inflow.file") && err.contains("bad.csv") && err.contains("strictly increasing"), "{err}");
    assert!(!dir.join("out").join("summary.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_shipped_channel_scene_passes_rbc_check() {
    let dir = Path::new(&std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR when it runs tests and benches")).join("../configs/channel");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let r = rbc(&["check", &path.to_string_lossy()]);
            assert!(r.status.success(), "{}: {}", path.display(), String::from_utf8_lossy(&r.stderr));
            let text = String::from_utf8(r.stdout).unwrap();
            assert!(text.contains("processes: fluid-proc") && !text.contains("cell-proc"), "{text}");
            n += 1;
        }
    }
    assert!(n >= 13, "only {n} channel scenes");
}
