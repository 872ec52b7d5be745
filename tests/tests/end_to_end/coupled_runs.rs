//! End-to-end: `rbc run` on a coupled scene starts `cell-proc` and `fluid-proc`, which
//! meet over iceoryx2 under the run id; the joined series and the summary contract; a
//! participant killed mid-run stops the other and the run fails naming it, leaving no
//! shared memory behind; bad coupled scenes exit 2.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use workspace_tests::{bin, out_dir, scene};

const COUPLED: &str = "coupled/rbc-periodic-channel1-U3.toml";

fn rbc() -> Command {
    let mut c = Command::new(bin("rbc"));
    c.env("RBC_FLUID_PROC", bin("fluid-proc")).env("RBC_CELL_PROC", bin("cell-proc"));
    c
}

/// Distance of the cell's final centroid from Channel-1's axis (y = 6 µm, z = 5 µm), m.
fn off_axis_m(cell: &serde_json::Value) -> f64 {
    let c: Vec<f64> = cell["final_centroid_m"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    ((c[1] - 6e-6).powi(2) + (c[2] - 5e-6).powi(2)).sqrt()
}

/// `rbc run` of the harness scene into `out` with `sets` (`--set` each), waited for.
fn run_harness(out: &Path, sets: &[&str]) -> std::process::Output {
    let mut args = vec!["run".to_string(), scene(COUPLED), "--out".into(), out.to_string_lossy().into_owned()];
    for s in sets {
        args.extend(["--set".to_string(), s.to_string()]);
    }
    rbc().args(&args).output().unwrap()
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// Starts a 50 ms coupled run and returns once it is under way (the cell's series has
/// rows): the output folder, as a string, and the `rbc` child.
fn start_long_run(name: &str) -> (std::path::PathBuf, String, std::process::Child) {
    let out = out_dir(name);
    let o = out.to_string_lossy().into_owned();
    let run = rbc().args(["run", &scene(COUPLED), "--out", &o, "--set", "fluid.duration=50 ms"]).spawn().unwrap();
    let t0 = Instant::now();
    while std::fs::read_to_string(out.join("cell_series.csv")).map_or(0, |t| t.lines().count()) < 5 {
        assert!(t0.elapsed() < Duration::from_secs(60), "the coupled run did not start");
        std::thread::sleep(Duration::from_millis(50));
    }
    (out, o, run)
}

#[test]
fn a_coupled_scene_runs_both_participants_over_the_transport() {
    let out = out_dir("coupled-run");
    let r = rbc().args(["run", &scene(COUPLED), "--out", &out.to_string_lossy(), "--set", "fluid.duration=0.5 ms"]).output().unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    assert_eq!(s["status"], "ok");
    assert_eq!(s["processes"], serde_json::json!(["cell-proc", "fluid-proc"]));
    let (cell, fluid) = (&s["results"]["cell-proc"], &s["results"]["fluid-proc"]);
    assert_eq!(cell["dt_s"], fluid["dt_s"], "both sides use the agreed step");
    assert!(fluid["max_force_residual"].as_f64().unwrap() < 1e-12);
    // Shape descriptors: an RBC on the axis stays nearly mirror-symmetric about both
    // mid-planes (the Nv = 500 mesh's own floor is ≈ 0.06).
    let shape = &cell["shape"];
    for key in ["mirror_asymmetry_y", "mirror_asymmetry_z"] {
        let a = shape[key].as_f64().unwrap();
        assert!(a < 0.15, "{key} = {a}");
    }
    assert!(shape["deformation_index"].as_f64().unwrap().abs() < 0.1);
    assert_eq!(cell["tank_treading_hz"].as_array().unwrap().len(), 2);
    let text = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), coupling::series::SERIES_HEADER);
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    // 146 steps of 3.42 µs, a row every 10 steps, the first and the last.
    assert!(rows.len() >= 15, "{} rows", rows.len());
    let (first, last) = (&rows[0], rows.last().unwrap());
    assert!(last[2] > first[2], "the cell must move downstream");
    assert!((last[3] - 6e-6).abs() < 1e-8 && (last[4] - 5e-6).abs() < 1e-8, "the cell must stay near the axis");
    assert!(last[5].abs() < 0.01 && last[6].abs() < 0.01);
    // The phase-resolved travel (`results.propulsion`): an aperiodic drive has only `end`,
    // whose displacement is the series' last row less its first, and whose plasma
    // displacement is ∫U of the ramp to 2 mm/s over 0.5 ms: U t²/(2 t_ramp) up to t_ramp,
    // U (t − t_ramp/2) after (the run's whole steps end just past it).
    let p = &s["results"]["propulsion"];
    assert_eq!(p["period_s"], serde_json::Value::Null);
    assert_eq!(p["at"].as_object().unwrap().len(), 1, "{p}");
    let end = &p["at"]["end"];
    let t = end["t_s"].as_f64().unwrap();
    assert_eq!(t, last[0]);
    for k in 0..3 {
        let d = end["displacement_m"][k].as_f64().unwrap();
        assert!((d - (last[2 + k] - first[2 + k])).abs() < 1e-15, "axis {k}: {d}");
    }
    let xp = end["plasma_displacement_m"].as_f64().unwrap();
    let ramp = 0.5e-3;
    let exact = if t <= ramp { 2e-3 * t * t / (2.0 * ramp) } else { 2e-3 * (t - 0.5 * ramp) };
    assert!((xp - exact).abs() < 1e-15, "{xp} against {exact}");
    for f in ["cell_series.csv", "fluid_series.csv", "membrane_final.csv", "cell-proc.json", "fluid-proc.json"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn killing_a_participant_mid_run_stops_the_run_naming_it_and_leaves_no_shared_memory() {
    let (out, o, mut run) = start_long_run("coupled-kill");
    // The run is under way: kill the fluid.
    let pattern = format!("fluid-proc.*{o}");
    let killed = Command::new("pkill").args(["-KILL", "-f", &pattern]).status().unwrap();
    assert!(killed.success(), "no fluid-proc to kill");
    let killed_at = Instant::now();
    let status = run.wait().unwrap();
    let stopped = killed_at.elapsed();
    println!("rbc stopped {:.2} s after the kill", stopped.as_secs_f64());
    assert!(!status.success());
    assert!(stopped < Duration::from_secs(5), "took {stopped:?}");
    let s = summary(&out);
    assert_eq!(s["status"], "failed");
    let msg = s["message"].as_str().unwrap();
    assert!(!Command::new("pgrep").args(["-f", &format!("proc.*{o}")]).status().unwrap().success(), "a participant survived");
    assert!(msg.contains("fluid-proc") && msg.contains("without a report"), "{msg}");
    assert!(msg.contains("cell-proc") && msg.contains("fluid side") && msg.contains("last completed step"), "{msg}");
    // Nothing of the run is left in /dev/shm or the iceoryx2 root (the surviving cell side
    // cleans the dead peer's resources).
    let run_id = s["results"]["cell-proc"]["run_id"].as_str().unwrap().to_string();
    let names = ipc::transport::RunNames::new(&run_id, Path::new(ipc::transport::DEFAULT_ROOT_BASE)).unwrap();
    let left = names.leftovers();
    assert!(left.is_empty(), "run {run_id} left {left:?}");
    let _ = std::fs::remove_dir_all(&out);
}

/// A flow 250 times the scene's (0.5 m/s, switched on abruptly, with the step rule's flow
/// limit lifted by `strain_per_step = 1` so that the membrane's step applies) breaks the
/// fluid's advective limit at the first step: the fluid side stops on its CFL check and the
/// cell side then sees its peer leave. The run is `unstable` (exit 3), not `failed`, and the
/// summary names the fluid's check first.
#[test]
fn a_fluid_side_numerical_failure_ends_a_coupled_run_unstable_naming_the_check() {
    let out = out_dir("coupled-cfl");
    let r = run_harness(&out, &["fluid.duration=0.2 ms", "fluid.inflow.velocity=0.5 m/s", "fluid.inflow.ramp_time=0 ms", "coupling.strain_per_step=1"]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert_eq!(r.status.code(), Some(3), "stdout: {stdout}\nstderr: {}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    assert_eq!(s["status"], "unstable", "{s}");
    let message = s["message"].as_str().unwrap();
    let first = message.split("; ").next().unwrap();
    assert!(first.starts_with("fluid-proc:") && first.contains("CFL"), "the fluid's check is not named first: {message}");
    // With the step, the time and the place (the CFL check's detail names the face).
    assert!(first.contains("step ") && first.contains("t = ") && first.contains(" s:"), "no step and time: {first}");
    assert!(message.contains("cell-proc:"), "the cell side's report is missing: {message}");
    let _ = std::fs::remove_dir_all(&out);
}

/// A coupled step forced 64× above the membrane's stability estimate (`coupling.safety =
/// 64`, 221 µs on the harness scene, with the flow's limit lifted by `strain_per_step = 1`;
/// the measured limit is 16–32× the estimate, docs/notes/2026-12-18-stability-map.md) stops
/// `unstable` (exit 3) on a named check of the cell side, with the step and the time, and
/// the last good state is kept.
#[test]
fn a_step_forced_far_above_the_limit_stops_unstable_naming_the_check() {
    let out = out_dir("coupled-forced-step");
    let r = run_harness(&out, &["coupling.safety=64", "coupling.strain_per_step=1", "fluid.time_step=1 ms", "fluid.duration=6 ms"]);
    assert_eq!(r.status.code(), Some(3), "stderr: {}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    assert_eq!(s["status"], "unstable", "{s}");
    let message = s["message"].as_str().unwrap();
    let first = message.split("; ").next().unwrap();
    assert!(first.starts_with("cell-proc: cell side, step ") && first.contains("t = "), "{message}");
    assert!(["inverted triangle", "l/l_max", "step too large", "volume"].iter().any(|c| first.contains(c)), "no named check: {first}");
    assert!(
        out.join("checkpoints").read_dir().is_ok_and(|mut d| d.any(|e| e.is_ok_and(|e| e.file_name().to_string_lossy().starts_with("last-good-step-")))),
        "no last good state"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// The step rule (coupling::plan): the coupled step is the smallest of `coupling.safety` ×
/// the membrane's estimate, `coupling.strain_per_step` over the drive's peak shear rate
/// (γ̇ = U/L_z, the paper's) and `fluid.time_step`, and `rbc check` names the one that set
/// it. At U3 (γ̇ = 200/s) the membrane's 4× sets it; at U4 (600/s) the flow's 0.006/γ̇ =
/// 10 µs; with no flow there is no flow limit.
#[test]
fn the_step_rule_takes_the_smallest_of_the_membrane_the_flow_and_the_fluid_limits() {
    let path = scene(COUPLED);
    let plan = |sets: &[&str]| {
        coupling::derive(&scene::load_scene(Path::new(&path), &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap(), Path::new(&path)).unwrap().plan
    };
    let u3 = plan(&["coupling.safety=4", "fluid.time_step=100 us"]);
    assert_eq!(u3.dt_limit, coupling::plan::StepLimit::Cell);
    assert!((u3.peak_shear_rate_1_s - 2e-3 / 10e-6).abs() < 1e-9, "{}", u3.peak_shear_rate_1_s);
    assert!((u3.dt_s - 4.0 * u3.cell_estimate.step_s).abs() < 1e-18 && u3.dt_s < u3.flow_max_dt_s);
    let u4 = plan(&["coupling.safety=4", "fluid.time_step=100 us", "fluid.inflow.velocity=6 mm/s"]);
    assert_eq!(u4.dt_limit, coupling::plan::StepLimit::Flow);
    assert!((u4.dt_s - 0.006 / 600.0).abs() < 1e-15, "{}", u4.dt_s);
    let custom = plan(&["coupling.safety=4", "fluid.time_step=100 us", "fluid.inflow.velocity=6 mm/s", "coupling.strain_per_step=0.003"]);
    assert!((custom.dt_s - 0.003 / 600.0).abs() < 1e-15);
    let rest = plan(&["coupling.safety=4", "fluid.time_step=100 us", "fluid.inflow.velocity=0 m/s"]);
    assert!(rest.flow_max_dt_s.is_infinite() && rest.dt_limit == coupling::plan::StepLimit::Cell);
    let capped = plan(&["coupling.safety=4", "fluid.time_step=5 us"]);
    assert_eq!(capped.dt_limit, coupling::plan::StepLimit::Fluid);
    assert!((capped.dt_s - 5e-6).abs() < 1e-18, "{}", capped.dt_s);
    let r = rbc()
        .args(["check", &path, "--set", "fluid.inflow.velocity=6 mm/s", "--set", "coupling.safety=4", "--set", "fluid.time_step=100 us"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&r.stdout);
    assert!(text.contains("set by the flow") && text.contains("strain_per_step 0.006"), "{text}");
}

/// `rbc check` of a scene with the DPD cytosol says how many grid cells of plasma a particle
/// weighs (the mass it prints over ρh³ at the smallest spacing), and warns above
/// `CYTOSOL_MASS_WARNING_CELLS`: the harness's h = 0.5 µm (about 300) passes, the
/// croissant's h = 1/3 µm (about 1 000, where the run failed) warns, and a 4× shorter
/// relaxation time there (4× lighter particles) passes again.
#[test]
fn rbc_check_weighs_a_dpd_particle_in_grid_cells_and_warns_where_the_plasma_failed() {
    let path = scene(COUPLED);
    let check = |extra: &[&str]| -> String {
        let mut cmd = rbc();
        cmd.args(["check", &path, "--set", "cell.cytosol.enabled=true", "--set", "cell.cytosol.viscosity=4.8 mPa s"]);
        for e in extra {
            cmd.args(["--set", e]);
        }
        let r = cmd.output().unwrap();
        let text = String::from_utf8_lossy(&r.stdout).into_owned();
        assert_eq!(r.status.code(), Some(0), "{text}{}", String::from_utf8_lossy(&r.stderr));
        text
    };
    let number_after = |text: &str, before: &str| -> f64 {
        let at = text.find(before).unwrap_or_else(|| panic!("no `{before}` in {text}")) + before.len();
        text[at..].split_whitespace().next().unwrap().parse().unwrap()
    };
    for (extra, h, warned) in [
        (&[][..], 0.5e-6, false),
        (&["fluid.cells=[72, 36, 30]"][..], 1e-6 / 3.0, true),
        (&["fluid.cells=[72, 36, 30]", "coupling.cytosol_relaxation_time=0.05 ms"][..], 1e-6 / 3.0, false),
    ] {
        let text = check(extra);
        let mass = number_after(&text, "300 particles of ");
        let cells = number_after(&text, "a DPD particle weighs ");
        let expected = mass / (1000.0 * h * h * h);
        assert!((cells / expected - 1.0).abs() < 2e-3, "{cells} cells against {expected}: {text}");
        assert_eq!(text.contains("WARNING: above"), warned, "{extra:?}: {text}");
        assert_eq!(cells > coupling::plan::CYTOSOL_MASS_WARNING_CELLS, warned);
    }
}

/// A flow whose step rule asks more than `scene::MAX_STEPS` coupled steps (the inflow
/// 10^6 × the harness's: Δt = 0.006/γ̇ = 3e-11 s, 3e6 steps a ms) is refused by `rbc check`
/// and `rbc run` with exit 2, naming the file, `fluid.duration`, the step, the rule that set it
/// and the count, before any process starts; the unchanged scene passes.
#[test]
fn a_coupled_scene_whose_step_rule_asks_more_than_1e8_steps_is_refused_before_it_runs() {
    let path = scene(COUPLED);
    let fast = ["--set", "fluid.inflow.velocity=2000 m/s", "--set", "fluid.duration=50 ms"];
    let r = rbc().args(["check", &path]).args(fast).output().unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    for part in [COUPLED, "fluid.duration", "1e8", "strain_per_step", "1.667e9"] {
        assert!(err.contains(part), "missing {part}: {err}");
    }
    let out = out_dir("coupled-too-many-steps");
    let r = rbc().args(["run", &path, "--out", &out.to_string_lossy()]).args(fast).output().unwrap();
    assert_eq!(r.status.code(), Some(2), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(!out.join("summary.json").exists(), "a refused scene writes no summary");
    assert_eq!(rbc().args(["check", &path]).output().unwrap().status.code(), Some(0));
}

/// Every membrane modulus ×100 (shear, bending, global and local area, volume): a stiff
/// cell. Each limit of the explicit-coupling estimate scales with 1/modulus (NUMERICS §3),
/// so the plan's step falls 100× exactly; the run then completes `ok` within its checks
/// with the stiff cell's area and volume held (< 1e-5; measured 5e-8, 7e-8: a guard).
#[test]
fn a_cell_a_hundred_times_stiffer_runs_at_a_hundredth_of_the_step_within_its_checks() {
    let stiff = [
        "cell.shear_modulus=630 uN/m",
        "cell.bending_modulus=3.0e-17 J",
        "cell.global_area_modulus=2.36e-2 N/m",
        "cell.local_area_modulus=2.4e-2 N/m",
        "cell.volume_modulus=24850 Pa",
    ];
    let path = scene(COUPLED);
    let dt = |overrides: &[String]| coupling::derive(&scene::load_scene(Path::new(&path), overrides).unwrap(), Path::new(&path)).unwrap().plan.dt_s;
    let ratio = dt(&[]) / dt(&stiff.map(String::from));
    assert!((ratio / 100.0 - 1.0).abs() < 1e-9, "the step fell by {ratio}, not 100");
    let out = out_dir("coupled-stiff");
    let mut args = vec!["run".to_string(), path.clone(), "--out".into(), out.to_string_lossy().into(), "--set".into(), "fluid.duration=0.05 ms".into()];
    for s in stiff {
        args.extend(["--set".to_string(), s.to_string()]);
    }
    let r = rbc().args(&args).output().unwrap();
    assert_eq!(r.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    let cell = &s["results"]["cell-proc"];
    for key in ["final_area_rel_err", "final_volume_rel_err"] {
        let e = cell[key].as_f64().unwrap();
        assert!(e.abs() < 1e-5, "{key} = {e}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// A cell started as close to a wall as a run accepts (radial shift 1.45 µm on the harness:
/// 1.6 µm is refused, the next test): the run
/// ends `ok` within every check (no marker reaches a wall), keeps area and volume within
/// 1 % (measured 1.1e-3, 9e-4) and moves toward the axis, as deformable cells migrate away
/// from a wall in bounded Poiseuille flow (Coupier et al. 2008; measured 1.450 → 1.424 µm
/// in 2 ms).
#[test]
fn a_cell_started_next_to_a_wall_runs_within_its_checks_and_moves_away_from_it() {
    let out = out_dir("coupled-near-wall");
    let r = rbc().args(["run", &scene(COUPLED), "--out", &out.to_string_lossy(), "--set", "coupling.radial_shift=1.45 um"]).output().unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    assert_eq!(s["status"], "ok");
    let cell = &s["results"]["cell-proc"];
    for key in ["final_area_rel_err", "final_volume_rel_err"] {
        assert!(cell[key].as_f64().unwrap().abs() < 1e-2, "{key} = {}", cell[key]);
    }
    let offset = off_axis_m(cell);
    println!("near-wall cell: offset from the axis 1.450 -> {:.4} um", offset * 1e6);
    assert!(offset < 1.45e-6 - 0.005e-6, "the cell did not move away from the wall: {offset:e} m");
    let _ = std::fs::remove_dir_all(&out);
}

/// `coupling.initial_axis` turns the disc before the run: the membrane's thinnest principal
/// direction (the gyration tensor's smallest axis) is the asked axis (the default z), its
/// centroid where the scene puts it, its shape the same (principal lengths to 1e-9); the
/// shape classes' asymmetry floor stays the unturned mesh's (`coupling::shapes::rest_floor`,
/// 1e-9), below the tilted disc's own asymmetry about the z-plane by more than 0.1. A turn
/// that brings the disc within the kernel's support of a wall is refused before any process
/// starts (exit 2), naming the key: at r = 0.3 µm on the harness (h = 0.5 µm, support
/// 1 µm) the default disc clears the 10 µm height, one facing the flow ([1, 0, 0],
/// spanning 7.8 µm in z) does not.
#[test]
fn the_initial_axis_turns_the_disc_and_a_turn_into_a_wall_is_refused() {
    let path = scene(COUPLED);
    let load = |sets: &[&str]| scene::load_scene(Path::new(&path), &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>()).unwrap();
    let membrane = |sets: &[&str]| {
        let m = coupling::derive(&load(sets), Path::new(&path)).unwrap().membrane;
        let x: Vec<cell_proc::geometry::Vec3> = m.positions_m().into_iter().map(Into::into).collect();
        (x, m.solver().model.mesh.clone())
    };
    let extents = |sets: &[&str]| {
        let (x, _) = membrane(sets);
        (cell_proc::geometry::centroid(&x), cell_proc::shape::extents(&x))
    };
    let (c0, e0) = extents(&[]);
    let s2 = std::f64::consts::FRAC_1_SQRT_2;
    for (sets, axis) in
        [(vec![], [0.0, 0.0, 1.0]), (vec!["coupling.initial_axis=[0, 1, 0]"], [0.0, 1.0, 0.0]), (vec!["coupling.initial_axis=[1, 0, 1]"], [s2, 0.0, s2])]
    {
        let (c, e) = extents(&sets);
        let short = e.axes[2].dot(&cell_proc::geometry::Vec3::from(axis)).abs();
        assert!(short > 0.999, "{sets:?}: short axis {:?}", e.axes[2]);
        assert!((c - c0).norm() < 1e-12 && (c - cell_proc::geometry::Vec3::new(12e-6, 6e-6, 5e-6)).norm() < 1e-12, "{sets:?}: centroid {c:?}");
        for k in 0..3 {
            assert!((e.lengths[k] - e0.lengths[k]).abs() < 1e-9 * e0.lengths[k], "{sets:?}: lengths {:?} against {:?}", e.lengths, e0.lengths);
        }
    }
    // The shape classes' asymmetry floor is the unturned mesh's: the turned disc's own
    // asymmetry about the lab's z-plane is its tilt.
    let (x, t) = membrane(&[]);
    let own = coupling::shapes::asymmetry_floor(&coupling::shapes::measure(&x, &t));
    assert_eq!(coupling::shapes::rest_floor(&load(&[])).unwrap(), None);
    let floor = coupling::shapes::rest_floor(&load(&["coupling.initial_axis=[1, 0, 1]"])).unwrap().unwrap();
    assert!((floor[0] - own[0]).abs() < 1e-9 && (floor[1] - own[1]).abs() < 1e-9, "{floor:?} against {own:?}");
    let (x, t) = membrane(&["coupling.initial_axis=[1, 0, 1]"]);
    let tilted = coupling::shapes::measure(&x, &t).own_asymmetry;
    assert!(tilted[1] > floor[1] + 0.1, "the tilted disc's z-asymmetry {tilted:?} against the floor {floor:?}");
    let check = |sets: &[&str]| {
        let mut args = vec!["check".to_string(), path.clone()];
        for s in sets {
            args.extend(["--set".to_string(), s.to_string()]);
        }
        rbc().args(&args).output().unwrap()
    };
    let ok = check(&["coupling.radial_shift=0.3 um"]);
    assert_eq!(ok.status.code(), Some(0), "{}", String::from_utf8_lossy(&ok.stderr));
    assert!(String::from_utf8_lossy(&ok.stdout).contains("initial disc axis (0, 0, 1)"), "{}", String::from_utf8_lossy(&ok.stdout));
    let out = out_dir("coupled-axis-refused");
    let r = rbc()
        .args(["run", &path, "--out", &out.to_string_lossy(), "--set", "coupling.radial_shift=0.3 um", "--set", "coupling.initial_axis=[1, 0, 0]"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("coupling.initial_axis") && err.contains("kernel") && err.contains("accepted"), "{err}");
    assert!(!out.join("summary.json").exists());
}

/// A disc started on its axle in shear (`configs/shear/rbc-shear-rolling.toml` reduced:
/// Nv = 500, h = 0.5 µm, Ca = 0.1, λ = 5, 10 ms) rolls: every row is a rolling discocyte
/// (`results.shapes`: RD from t = 0, nothing else), its short axis stays on the vorticity
/// axis y (|cos| > 0.99), and its membrane turns the way the shear's vorticity turns (about
/// +y) at a mean rate between half and all of γ̇/2. The upper bound is physical: a rigid
/// body of revolution on its axle in shear spins at exactly γ̇/2 (Jeffery 1922) and a
/// deformable one, which the shear stretches into an ellipse, slower; the lower bound is a
/// regression guard (measured 0.84 γ̇/2, falling from 0.93 to 0.74 as the disc stretches).
#[test]
fn a_disc_on_its_axle_in_shear_rolls_slower_than_a_rigid_wheel() {
    let out = out_dir("coupled-rolling");
    let rate = 161.0;
    let r = rbc()
        .args(["run", &scene("shear/rbc-shear-rolling.toml"), "--out", &out.to_string_lossy()])
        .args(["--set", "cell.vertices=500", "--set", "fluid.cells=[40, 20, 24]", "--set", "fluid.shear.rate=161 1/s", "--set", "fluid.duration=10 ms"])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    let shapes = &s["results"]["shapes"];
    assert_eq!(shapes["first_appearance_s"].as_object().unwrap().keys().collect::<Vec<_>>(), ["rolling-discocyte"], "{shapes}");
    assert_eq!(shapes["paper_codes"]["RD"].as_f64(), Some(0.0), "{shapes}");
    // A smooth roll: no row's membrane folds beyond the kinked flag's 90° (`docs/shapes.md`).
    assert!(shapes["kinked_from_s"].is_null() && shapes["kinked_fraction"].as_f64() == Some(0.0), "{shapes}");
    let text = std::fs::read_to_string(out.join("cell_series.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<f64>> = text.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    for row in &rows {
        assert!(row[col("short_axis_y")].abs() > 0.99, "t = {} s: short axis y {}", row[col("t_s")], row[col("short_axis_y")]);
    }
    // The flow plane is x and z (the observer's), its normal x × z = −y: a turn about +y is negative.
    let turned: f64 = rows.windows(2).map(|w| w[1][col("membrane_turn_rate_rad_s")] * (w[1][col("t_s")] - w[0][col("t_s")])).sum();
    let mean = -turned / rows.last().unwrap()[col("t_s")];
    println!("rolling disc: mean spin {mean:.1} rad/s = {:.3} of the rigid wheel's gamma/2 = {:.1} rad/s", mean / (0.5 * rate), 0.5 * rate);
    assert!(mean > 0.5 * 0.5 * rate && mean < 0.5 * rate, "mean spin {mean} rad/s against gamma/2 = {}", 0.5 * rate);
    let _ = std::fs::remove_dir_all(&out);
}

/// A start too close to a wall is refused before any process starts (exit 2), naming the
/// keys, the marker and what is accepted.
#[test]
fn a_cell_overlapping_the_walls_kernel_support_is_refused() {
    let out = out_dir("coupled-wall-refused");
    let r = rbc().args(["run", &scene(COUPLED), "--out", &out.to_string_lossy(), "--set", "coupling.radial_shift=1.6 um"]).output().unwrap();
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("coupling.radial_shift") && err.contains("kernel") && err.contains("accepted"), "{err}");
    assert!(!out.join("summary.json").exists());
}

#[test]
fn bad_coupled_scenes_exit_2_naming_the_key() {
    let s = scene(COUPLED);
    for (set, key) in [
        ("coupling.cytosol_relaxation_time=1 ms", "coupling.cytosol_relaxation_time"),
        ("coupling.initial_x=30 um", "coupling.initial_x"),
        ("coupling.safety=100", "coupling.safety"),
        ("coupling.strain_per_step=0", "coupling.strain_per_step"),
        ("coupling.strain_per_step=2", "coupling.strain_per_step"),
        ("coupling.interior_viscosity=0 mPa s", "coupling.interior_viscosity"),
        ("coupling.radial_shift=3 um", "coupling.radial_shift"),
        ("coupling.initial_axis=[0, 0, 0]", "coupling.initial_axis"),
        ("coupling.initial_axis=[1, 0]", "coupling.initial_axis"),
        ("coupling.thermal_noise=loud", "coupling.thermal_noise"),
        ("coupling.volume_correction=sometimes", "coupling.volume_correction"),
    ] {
        let out = out_dir("coupled-bad");
        let r = rbc().args(["run", &s, "--out", &out.to_string_lossy(), "--set", set]).output().unwrap();
        assert_eq!(r.status.code(), Some(2), "{set}");
        let err = String::from_utf8(r.stderr).unwrap();
        assert!(err.contains(key) && err.contains("rbc-periodic-channel1-U3.toml"), "{set}: {err}");
        assert!(!out.join("summary.json").exists());
    }
}

#[test]
fn an_interrupt_stops_both_participants_and_still_writes_the_summary() {
    let (out, o, mut run) = start_long_run("coupled-interrupt");
    // SIGINT to rbc alone (a terminal's Ctrl-C reaches the whole group; this is harder).
    assert!(Command::new("kill").args(["-INT", &run.id().to_string()]).status().unwrap().success());
    let at = Instant::now();
    let status = run.wait().unwrap();
    println!("rbc stopped {:.2} s after SIGINT", at.elapsed().as_secs_f64());
    assert_eq!(status.code(), Some(1));
    assert!(at.elapsed() < Duration::from_secs(5));
    let s = summary(&out);
    assert_eq!(s["status"], "failed");
    assert!(s["message"].as_str().unwrap().contains("interrupted"), "{}", s["message"]);
    assert!(out.join("series.csv").exists() && out.join("cell_series.csv").exists(), "the files so far are kept");
    // No participant survives, and nothing of the run is left in shared memory.
    let pattern = format!("proc.*{o}");
    assert!(!Command::new("pgrep").args(["-f", &pattern]).status().unwrap().success(), "a participant is still running");
    let _ = std::fs::remove_dir_all(&out);
}

/// `scancel` and a terminal's Ctrl-C signal the whole process group, and the participants
/// may die of it before `rbc`'s own handler runs. Here only the participants get SIGTERM
/// (`rbc` never does): the run still reads "interrupted", which a study resumes or reruns,
/// and not a failure of the run, which it would keep.
#[test]
fn participants_stopped_by_sigterm_make_the_run_interrupted_not_failed() {
    let (out, o, mut run) = start_long_run("coupled-sigterm");
    let pattern = format!("proc.*{o}");
    assert!(Command::new("pkill").args(["-TERM", "-f", &pattern]).status().unwrap().success());
    let status = run.wait().unwrap();
    assert_eq!(status.code(), Some(1));
    let s = summary(&out);
    assert_eq!(s["status"], "failed");
    assert!(s["message"].as_str().unwrap().contains("interrupted"), "{}", s["message"]);
    assert!(!Command::new("pgrep").args(["-f", &pattern]).status().unwrap().success(), "a participant is still running");
    let _ = std::fs::remove_dir_all(&out);
}

/// The reduced paper croissant (I0 U3 r1 χ1 at Nv = 1000, h = 0.4 µm, λ = 5, membrane
/// viscosity, 25 ms): the cell stays on the channel axis and mirror-symmetric about both
/// mid-planes while it deforms (its thinnest principal length grows as it folds: +11 %
/// by 25 ms with the membrane viscosity, +17 % without) and travels faster than the bulk
/// but slower than the centreline; the membrane keeps its area and volume, and the
/// spreading conserves force.
#[test]
fn the_reduced_croissant_stays_symmetric_on_the_axis_while_it_deforms() {
    let out = out_dir("croissant-ci");
    let r = rbc().args(["run", &scene("paper/croissant-I0U3r1-ci.toml"), "--out", &out.to_string_lossy()]).output().unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    assert_eq!(s["status"], "ok");
    let (cell, fluid) = (&s["results"]["cell-proc"], &s["results"]["fluid-proc"]);
    assert!((fluid["viscosity_ratio"].as_f64().unwrap() - 5.0).abs() < 1e-12);
    assert!(fluid["max_force_residual"].as_f64().unwrap() < 1e-12);
    let off_axis = off_axis_m(cell);
    let (shape, initial) = (&cell["shape"], &cell["initial_shape"]);
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    let thickness = |v: &serde_json::Value| v["lengths_m"][2].as_f64().unwrap();
    println!(
        "croissant-ci: off axis {:.3} um, mirror asymmetry y {:.4} (initial {:.4}), z {:.4} (initial {:.4}), thinnest length {:.3} um (initial {:.3}), area {:.2e}, volume {:.2e}",
        off_axis * 1e6,
        f(shape, "mirror_asymmetry_y"),
        f(initial, "mirror_asymmetry_y"),
        f(shape, "mirror_asymmetry_z"),
        f(initial, "mirror_asymmetry_z"),
        thickness(shape) * 1e6,
        thickness(initial) * 1e6,
        f(cell, "final_area_rel_err"),
        f(cell, "final_volume_rel_err")
    );
    assert!(off_axis < 0.1e-6, "the croissant left the axis by {off_axis:e} m");
    for key in ["mirror_asymmetry_y", "mirror_asymmetry_z"] {
        // The mesh's own asymmetry sets the floor (≈ 0.046 at Nv = 1000).
        assert!(f(shape, key) < 1.5 * f(initial, key), "{key} = {} (initial {})", f(shape, key), f(initial, key));
    }
    assert!(thickness(shape) > 1.06 * thickness(initial), "the cell did not fold: {} vs {}", thickness(shape), thickness(initial));
    assert!(cell["membrane_viscosity"].as_bool().unwrap());
    assert!(f(cell, "final_area_rel_err").abs() < 5e-3 && f(cell, "final_volume_rel_err").abs() < 5e-3);
    // Cell speed over the last 2 ms, at U = 2 mm/s (centreline 2.08 U in Channel-1).
    let text = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let rows: Vec<Vec<f64>> = text.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let last = rows.last().unwrap();
    let earlier = rows.iter().rev().find(|r| r[0] < last[0] - 2e-3).unwrap();
    let speed = (last[2] - earlier[2]) / (last[0] - earlier[0]);
    println!("croissant-ci: cell speed {:.3} mm/s = {:.3} U", speed * 1e3, speed / 2e-3);
    assert!(speed > 1.3 * 2e-3 && speed < 2.09 * 2e-3, "cell speed {speed:e} m/s");
    let _ = std::fs::remove_dir_all(&out);
}

/// The reduced paper slipper (I0 U4 r3 χ1 at Nv = 1000, h = 1/3 µm, k_d = k_a, λ = 5,
/// 6 mm/s after a 2 + 8 ms ramp, 22 ms): unlike the croissant (0.009 µm) the cell stays
/// off the axis, and its membrane tank-treads: the two marked vertices turn the same way
/// about the centroid in the plane of the flow and the radial shift over the window after
/// the ramp (measured 1.42 and 0.40 rad, 21.4 and 5.0 Hz without noise: the second sits
/// near the rotation axis), the membrane as a whole turning 0.29 rad while its long axis
/// turns −0.14 rad; area and volume are kept within 2 %.
#[test]
fn the_reduced_slipper_leaves_the_axis_and_tank_treads() {
    let out = out_dir("slipper-ci");
    let r = rbc().args(["run", &scene("paper/slipper-I0U4r3-ci.toml"), "--out", &out.to_string_lossy()]).output().unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    assert_eq!(s["status"], "ok");
    let (cell, fluid) = (&s["results"]["cell-proc"], &s["results"]["fluid-proc"]);
    let off_axis = off_axis_m(cell);
    let turned: Vec<f64> = cell["tank_treading_turned_rad"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let hz: Vec<f64> = cell["tank_treading_hz"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let f = |k: &str| cell[k].as_f64().unwrap();
    println!(
        "slipper-ci: off axis {:.3} um, turned {:.3} / {:.3} rad, {:.2} / {:.2} Hz, area {:.2e}, volume {:.2e}, lengths {}",
        off_axis * 1e6,
        turned[0],
        turned[1],
        hz[0],
        hz[1],
        f("final_area_rel_err"),
        f("final_volume_rel_err"),
        cell["shape"]["lengths_m"]
    );
    assert!(off_axis > 0.2e-6, "the slipper went to the axis: {off_axis:e} m");
    assert!(turned[0].abs() > 1.0 && turned[1].abs() > 0.1 && turned[0] * turned[1] > 0.0, "no tank-treading: turned {turned:?} rad");
    assert!(hz.iter().all(|h| h.abs() > 1.0), "frequencies {hz:?}");
    // The membrane as a whole circulates about its centroid the way the marked vertices
    // turn, and more than its shape's long axis turns: not a tumbling body (a tumbling
    // cell's axes turn with its membrane). The window is short (12 ms): the full scene
    // tells tank-treading from swinging (docs/coupling.md).
    let circulation = &cell["circulation"];
    let (membrane, axis) = (circulation["membrane_turned_rad"].as_f64().unwrap(), circulation["long_axis_turned_rad"].as_f64().unwrap());
    println!("slipper-ci: membrane turned {membrane:.3} rad, long axis {axis:.3} rad ({})", circulation["motion"]);
    assert!(membrane * turned[0] > 0.0 && membrane.abs() > axis.abs(), "membrane {membrane} rad, long axis {axis} rad");
    assert!(f("final_area_rel_err").abs() < 2e-2 && f("final_volume_rel_err").abs() < 2e-2);
    assert!(fluid["max_force_residual"].as_f64().unwrap() < 1e-12);
    let _ = std::fs::remove_dir_all(&out);
}

/// A coupled run with the DPD cytosol (`cell.cytosol.enabled = true`, 4.8 mPa s on top of
/// the plasma's 1.2 inside: λ = 5): both processes run it through, the step is the one of
/// the grid's λ = 1 (the cytosol's share is not credited to the step), the cytosol is
/// sub-stepped, stays inside the membrane, keeps its temperature under its thermostat and
/// the volume within 1 %, and the spreading still conserves force.
#[test]
fn a_coupled_run_with_the_dpd_cytosol_runs_it_inside_the_membrane() {
    let out = out_dir("coupled-cytosol");
    let r = rbc()
        .args([
            "run",
            &scene(COUPLED),
            "--out",
            &out.to_string_lossy(),
            "--set",
            "cell.cytosol.enabled=true",
            "--set",
            "cell.cytosol.viscosity=4.8 mPa s",
            "--set",
            "fluid.duration=0.5 ms",
        ])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let s = summary(&out);
    let (cell, fluid) = (&s["results"]["cell-proc"], &s["results"]["fluid-proc"]);
    let cy = &cell["cytosol"];
    println!("cytosol: {cy}");
    assert!((fluid["viscosity_ratio"].as_f64().unwrap() - 5.0).abs() < 1e-12);
    // The grid's λ = 1 estimate (1.726 µs at Nv = 500, h = 0.5 µm, k_d = k_a), not the
    // 5.18 µs that λ = 5 on the grid would allow (`rbc check` with coupling.interior_viscosity).
    assert!((cell["dt_s"].as_f64().unwrap() - 1.726e-6).abs() < 0.001e-6, "dt {}", cell["dt_s"]);
    assert_eq!(cy["particles"], 300);
    assert!(cy["substeps_per_step"].as_u64().unwrap() >= 10);
    assert!(cy["inside_tests"].as_u64().unwrap() > 0);
    assert!((cy["temperature_ratio"].as_f64().unwrap() - 1.0).abs() < 0.25, "temperature {}", cy["temperature_ratio"]);
    // Volume kept within 1 % (−0.24 % measured over this 0.5 ms ramp to 2 mm/s).
    assert!(cell["final_volume_rel_err"].as_f64().unwrap().abs() < 1e-2, "volume {}", cell["final_volume_rel_err"]);
    assert!(fluid["max_force_residual"].as_f64().unwrap() < 1e-12);
    let _ = std::fs::remove_dir_all(&out);
}
