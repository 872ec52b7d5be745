//! Coupled-run benchmarks on the paper's croissant (`configs/paper/croissant-I0U3r1-ci.toml`):
//!
//! 1. **Transport overhead**: the same scene (shortened to `RBC_BENCH_MS` ms, default 6)
//!    run by `rbc run` (two processes over iceoryx2) and by direct calls in this process
//!    ([`coupling::run_in_process`]), alternated `RBC_BENCH_REPEATS`
//!    times (default 3); the wall times, their ratio, and that both ends agree bit for bit
//!    on the final centroid.
//! 2. **Work–precision** (`RBC_BENCH_LADDER=1`): the croissant at constant 2 mm/s after a
//!    2 ms ramp, 10 ms, on a ladder of (Nv, h) and of Δt (coupling.safety), each run in
//!    process; the centroid velocity at the end and the thinnest principal length against
//!    the finest run, with wall times; the velocity errors also go to
//!    `RBC_BENCH_OUT/work_precision.csv` (default: the working directory) for `rbc plot`.
//!
//! 3. **Cost slopes** (`RBC_BENCH_SLOPES=1`): the wall per coupled step against the grid's
//!    cells (Nv = 1000; five grids of the croissant's box, in process, from the difference of
//!    a 10-step and a 40-step run so that the set-up drops out), and the cell side's wall per
//!    step against Nv (500 to 4000: `forces_n` + `advance` in a shear flow u = γ̇ z x̂ of
//!    600 1/s, the membrane viscosity's solve included), each with its log–log exponent.
//!
//! Run: `cargo bench -p rbc --bench coupled_bench` (build the binaries first:
//! `cargo build --release`). Figures: docs/coupling.md.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use coupling::run_in_process;
use workspace_tests::{bin as target_bin, env_or, repo_root as repo};

fn load(path: &Path, sets: &[String]) -> scene::Scene {
    scene::load_scene(path, sets).unwrap_or_else(|e| panic!("{e}"))
}

fn overhead(path: &Path) {
    let ms: f64 = env_or("RBC_BENCH_MS", 6.0);
    let repeats: usize = env_or("RBC_BENCH_REPEATS", 3);
    let sets = vec![format!("fluid.duration={ms} ms"), "fluid.inflow.relax_time=0 ms".into(), "fluid.inflow.ramp_time=1 ms".into()];
    let scene = load(path, &sets);
    let out = std::env::temp_dir().join(format!("rbc-coupled-bench-{}", std::process::id()));
    let (mut across, mut inside) = (Vec::new(), Vec::new());
    for r in 0..repeats {
        let _ = std::fs::remove_dir_all(&out);
        let mut cmd = Command::new(target_bin("rbc"));
        cmd.args(["run", &path.to_string_lossy(), "--out", &out.to_string_lossy()]);
        for s in &sets {
            cmd.args(["--set", s]);
        }
        let t = Instant::now();
        let status = cmd.env("RBC_CELL_PROC", target_bin("cell-proc")).env("RBC_FLUID_PROC", target_bin("fluid-proc")).output().unwrap();
        let wall = t.elapsed().as_secs_f64();
        assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
        let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        let c_ipc: Vec<f64> = summary["results"]["cell-proc"]["final_centroid_m"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let t = Instant::now();
        let run = run_in_process(&scene, path).unwrap();
        let wall_in = t.elapsed().as_secs_f64();
        run.outcome.as_ref().unwrap();
        let c_in = run.membrane.summary().centroid_m;
        let same = c_ipc.iter().zip(&c_in).all(|(a, b)| a == b);
        println!(
            "repeat {r}: {} steps of {:.3} us: rbc run (2 processes, iceoryx2) {wall:.2} s, in process {wall_in:.2} s, ratio {:.3}; final centroid bit-identical: {same}",
            run.plan.steps,
            run.plan.dt_s * 1e6,
            wall / wall_in
        );
        assert!(same, "the two paths differ: {c_ipc:?} vs {c_in:?}");
        across.push(wall);
        inside.push(wall_in);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (a, i) = (median(&mut across), median(&mut inside));
    println!("median: across processes {a:.2} s, in process {i:.2} s: the transport and the two processes add {:+.1} % (includes process start, the handshake and the files)", 100.0 * (a / i - 1.0));
    let _ = std::fs::remove_dir_all(&out);
}

/// One 10 ms run in process: the centroid velocity at the end (the mean marker velocity,
/// m/s), the thinnest principal length (m), the wall time (s) and the steps.
fn measure(path: &Path, sets: &[String]) -> (f64, f64, f64, u64) {
    let mut sets = sets.to_vec();
    sets.push("fluid.duration=10 ms".into());
    let t = Instant::now();
    let run = run_in_process(&load(path, &sets), path).unwrap();
    let wall = t.elapsed().as_secs_f64();
    run.outcome.as_ref().unwrap();
    let solver = run.membrane.solver();
    let nv = run.membrane.marker_count();
    let to_si = solver.model.units.length_m / solver.model.units.time_s;
    let v = solver.state.v[..nv].iter().map(|v| v[0]).sum::<f64>() / nv as f64 * to_si;
    let x: Vec<cell_proc::geometry::Vec3> = run.membrane.positions_m().into_iter().map(cell_proc::geometry::Vec3::from).collect();
    let thin = cell_proc::shape::extents(&x).lengths[2];
    (v, thin, wall, run.plan.steps)
}

fn ladder(path: &Path) {
    let base = vec!["fluid.inflow.relax_time=0 ms".to_string(), "fluid.inflow.ramp_time=2 ms".to_string()];
    let runs: Vec<(&str, Vec<String>)> = vec![
        ("Nv 500, h 0.5 um", vec!["cell.vertices=500".into(), "fluid.cells=[48,24,20]".into()]),
        ("Nv 1000, h 0.4 um", vec![]),
        ("Nv 1000, h 0.4 um, dt/2", vec!["coupling.safety=0.25".into()]),
        ("Nv 2000, h 0.3 um", vec!["cell.vertices=2000".into(), "fluid.cells=[80,40,33]".into()]),
    ];
    let mut rows = Vec::new();
    for (name, extra) in &runs {
        let mut sets = base.clone();
        sets.extend(extra.iter().cloned());
        let (v, thin, wall, steps) = measure(path, &sets);
        println!("{name}: {steps} steps, {wall:.1} s, centroid velocity {:.5} mm/s, thinnest length {:.4} um", v * 1e3, thin * 1e6);
        rows.push((name, v, thin, wall));
    }
    let (_, v_ref, t_ref, _) = *rows.last().unwrap();
    println!("| run | wall (s) | centroid velocity error | thinnest-length error |");
    println!("|---|---|---|---|");
    // The table also as `work_precision.csv` (the finest run, the reference, left out) for
    // `rbc plot DIR`, in RBC_BENCH_OUT (default: the working directory).
    let mut csv = String::from("label,wall_time_s,error\n");
    for (name, v, thin, wall) in &rows {
        println!("| {name} | {wall:.1} | {:+.2e} | {:+.2e} |", v / v_ref - 1.0, thin / t_ref - 1.0);
    }
    for (name, v, _, wall) in &rows[..rows.len() - 1] {
        csv.push_str(&format!("{},{wall:.3},{:e}\n", name.replace(',', ""), v / v_ref - 1.0));
    }
    let out = PathBuf::from(std::env::var("RBC_BENCH_OUT").unwrap_or_else(|_| ".".into())).join("work_precision.csv");
    match std::fs::write(&out, csv) {
        Ok(()) => println!("centroid-velocity errors written to {} (`rbc plot` draws them)", out.display()),
        Err(e) => eprintln!("cannot write {}: {e}", out.display()),
    }
}

/// Least-squares slope of ln y against ln x.
fn loglog_slope(x: &[f64], y: &[f64]) -> f64 {
    let (lx, ly): (Vec<f64>, Vec<f64>) = (x.iter().map(|v| v.ln()).collect(), y.iter().map(|v| v.ln()).collect());
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// Wall (s) of an in-process run of `steps` coupled steps of the scene with `sets`.
fn wall_of_steps(path: &Path, sets: &[String], steps: u64) -> f64 {
    let dt = coupling::derive(&load(path, sets), path).unwrap().plan.dt_s;
    let mut sets = sets.to_vec();
    sets.push(format!("fluid.duration={:e} s", dt * steps as f64));
    let t = Instant::now();
    let run = run_in_process(&load(path, &sets), path).unwrap();
    let wall = t.elapsed().as_secs_f64();
    run.outcome.as_ref().unwrap();
    assert_eq!(run.plan.steps, steps, "the duration rounds to the asked steps");
    wall
}

fn slopes(path: &Path) {
    let base = vec!["fluid.inflow.relax_time=0 ms".to_string(), "fluid.inflow.ramp_time=1 ms".to_string()];
    println!("| grid | cells | wall per coupled step (ms) | per cell (ns) |");
    println!("|---|---|---|---|");
    let (mut cells, mut per_step) = (Vec::new(), Vec::new());
    for grid in [[48, 24, 20], [72, 36, 30], [96, 48, 40], [120, 60, 50], [144, 72, 60]] {
        let mut sets = base.clone();
        sets.push(format!("fluid.cells=[{}, {}, {}]", grid[0], grid[1], grid[2]));
        let (short, long) = (wall_of_steps(path, &sets, 10), wall_of_steps(path, &sets, 40));
        let n = (grid[0] * grid[1] * grid[2]) as f64;
        let step = (long - short) / 30.0;
        println!("| {grid:?} | {n} | {:.2} | {:.1} |", step * 1e3, step / n * 1e9);
        cells.push(n);
        per_step.push(step);
    }
    println!("wall per step against cells: exponent {:.3} (N log N over this range: {:.3})", loglog_slope(&cells, &per_step), {
        let nlogn: Vec<f64> = cells.iter().map(|n| n * n.ln()).collect();
        loglog_slope(&cells, &nlogn)
    });
    println!("| Nv | cell side per step (ms) | viscous CG iterations (max) |");
    println!("|---|---|---|");
    let (mut nvs, mut cell_step) = (Vec::new(), Vec::new());
    for nv in [500usize, 1000, 2000, 4000] {
        let mut sets = base.clone();
        sets.push(format!("cell.vertices={nv}"));
        let scene = load(path, &sets);
        let coupling::Derived { plan, mut membrane } = coupling::derive(&scene, path).unwrap();
        let centre = membrane.summary().centroid_m;
        let shear = 600.0;
        let step = |m: &mut cell_proc::coupled::CoupledMembrane| {
            let _ = m.forces_n();
            let u: Vec<[f64; 3]> = m.positions_m().iter().map(|x| [shear * (x[2] - centre[2]), 0.0, 0.0]).collect();
            m.advance(&u, plan.dt_s).unwrap();
        };
        for _ in 0..5 {
            step(&mut membrane);
        }
        let steps = 40;
        let t = Instant::now();
        for _ in 0..steps {
            step(&mut membrane);
        }
        let wall = t.elapsed().as_secs_f64() / steps as f64;
        println!("| {nv} | {:.2} | {} |", wall * 1e3, membrane.max_viscous_iterations());
        nvs.push(nv as f64);
        cell_step.push(wall);
    }
    println!("cell side per step against Nv: exponent {:.3}", loglog_slope(&nvs, &cell_step));
}

fn main() {
    let path = repo().join("configs/paper/croissant-I0U3r1-ci.toml");
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    if std::env::var("RBC_BENCH_SLOPES").is_ok_and(|v| v == "1") {
        slopes(&path);
        return;
    }
    overhead(&path);
    if std::env::var("RBC_BENCH_LADDER").is_ok_and(|v| v == "1") {
        ladder(&path);
    }
}
