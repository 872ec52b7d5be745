//! A free cell at rest: the constraints keep area and volume, the thermal noise of the
//! membrane viscosity reaches the set temperature (fluctuation–dissipation), and a run is
//! bitwise reproducible for a seed whatever the number of threads.

use crate::common;

use cell_proc::geometry::area_and_volume;
use cell_proc::model::CellModel;
use cell_proc::solver::CellSolver;

fn free_cell(overrides: &[&str]) -> CellSolver {
    let mut o = vec!["run.duration=1 s"];
    o.extend_from_slice(overrides);
    let mut s = common::scene("stretch/nv500.toml", &o);
    s.stretch = None;
    CellSolver::new(CellModel::from_scene(&s).unwrap(), 20, 0.05).unwrap()
}

#[test]
fn relaxed_cell_keeps_area_and_volume() {
    let mut solver = free_cell(&[]);
    solver.advance(3000, |_| {}).unwrap();
    let mb = &solver.model.membrane;
    let (a, v) = area_and_volume(solver.state.membrane(), &solver.model.mesh.triangles);
    let (ea, ev) = ((a - mb.a0).abs() / mb.a0, (v - mb.v0).abs() / mb.v0);
    println!("after 3000 steps (11.8 tau): area error {ea:.2e}, volume error {ev:.2e}");
    // Thermal fluctuations at k_BT = 0.091 move both by ~1e-3; the stated tolerance is 0.5 %.
    assert!(ea < 5e-3, "area error {ea}");
    assert!(ev < 5e-3, "volume error {ev}");
    assert!(ea > 0.0 && ev > 0.0, "a thermal membrane never sits exactly on its targets");
    assert_eq!(solver.counters.escaped, 0);
}

#[test]
fn membrane_noise_reaches_the_set_temperature() {
    let mut solver = free_cell(&["cell.cytosol.enabled=false", "run.time_step=0.5 ms"]);
    let kbt = solver.model.membrane.kbt;
    solver.advance(1000, |_| {}).unwrap();
    let mut sum = 0.0;
    let mut n = 0;
    solver
        .advance(4000, |s| {
            sum += s.membrane_temperature();
            n += 1;
        })
        .unwrap();
    let t = sum / n as f64;
    println!("membrane kinetic temperature {t:.5} vs k_BT {kbt:.5} ({:+.2} %)", (t / kbt - 1.0) * 100.0);
    assert!((t / kbt - 1.0).abs() < 0.03, "membrane temperature {t} vs {kbt}");
}

/// Runs `steps` steps on `threads` threads and returns the final state.
fn run_on(threads: usize, steps: u64, overrides: &[&str]) -> cell_proc::solver::CellState {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut solver = free_cell(overrides);
        solver.advance(steps, |_| {}).unwrap();
        solver.state
    })
}

#[test]
fn same_seed_gives_bitwise_identical_runs_on_one_and_two_threads() {
    // Nv = 500: serial membrane terms, parallel DPD; Nv = 2000: membrane terms in parallel.
    for (nv, steps) in [("cell.vertices=500", 200), ("cell.vertices=2000", 40)] {
        let (a, b) = (run_on(1, steps, &[nv]), run_on(2, steps, &[nv]));
        assert!(a.step == steps && a.n_membrane >= 500);
        assert_eq!(a.x, b.x, "{nv}");
        assert_eq!(a.v, b.v, "{nv}");
    }
    let (a, c) = (run_on(2, 200, &[]), run_on(2, 200, &["run.seed=2"]));
    assert_ne!(a.x, c.x, "a different seed must give a different trajectory");
}

/// The canonical reference for the coupled membrane's thermal noise (docs/coupling.md,
/// "Thermal noise"): the stand-alone DPD membrane samples the Boltzmann distribution at
/// k_BT, so the variances of its principal lengths are the equipartition values of its
/// lowest shape modes. Prints them for the coupled harness's membrane (k_d = k_a, no
/// cytosol); ≈ 30 s. `cargo test --release -p cell-proc --test cell canonical -- --ignored --nocapture`
#[test]
#[ignore = "a measurement (docs/coupling.md): about 30 s"]
fn canonical_variances_of_the_principal_lengths() {
    let mut solver = free_cell(&["cell.cytosol.enabled=false", "cell.local_area_modulus=2.4e-4 N/m", "run.time_step=1 ms"]);
    solver.advance(5000, |_| {}).unwrap();
    let l_um = solver.model.units.length_m * 1e6;
    let rest = cell_proc::shape::extents(&solver.model.mesh.vertices).lengths.map(|l| l * l_um);
    let mut samples: Vec<[f64; 3]> = Vec::new();
    solver
        .advance(100_000, |s| {
            if s.state.step.is_multiple_of(20) {
                samples.push(cell_proc::shape::extents(s.state.membrane()).lengths.map(|l| l * l_um));
            }
        })
        .unwrap();
    let n = samples.len() as f64;
    for k in 0..3 {
        let mean = samples.iter().map(|s| s[k]).sum::<f64>() / n;
        let var = samples.iter().map(|s| (s[k] - mean).powi(2)).sum::<f64>() / n;
        // Block averages of 10 blocks: the spread of the mean says how many samples are independent.
        let block = samples.len() / 10;
        let means: Vec<f64> = samples.chunks(block).map(|c| c.iter().map(|s| s[k]).sum::<f64>() / c.len() as f64).collect();
        let spread = (means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / means.len() as f64).sqrt();
        println!(
            "length {k}: mean {mean:.4} um (rest {:.4}), variance {var:.4e} um^2, SD {:.4} um, block-mean spread {spread:.2e} um ({} samples)",
            rest[k],
            var.sqrt(),
            samples.len()
        );
        // Equilibrium at k_BT fluctuates about the stress-free rest shape: the mean within
        // 1 % of it (measured ≤ 0.22 %), the fluctuations small (SD < 1 %; measured
        // 0.15-0.3 %), and the samples decorrelate (the block means scatter less than one SD).
        assert!((mean / rest[k] - 1.0).abs() < 0.01, "mean {mean} against rest {}", rest[k]);
        assert!(var > 0.0 && var.sqrt() < 0.01 * rest[k] && spread < var.sqrt());
    }
}

/// A free cell with its cytosol and membrane noise (the shipped scene's), run 300 steps
/// with a checkpoint every 50, then continued from its checkpoint after step 250 in the
/// same folder (a resume): the final state is bit-identical to the straight run's, and a
/// checkpoint of a cell of another size is refused naming the counts.
#[test]
fn a_free_cell_continued_from_its_checkpoint_is_bit_identical() {
    use cell_proc::report::{run_cell_scene_observed, NoObserver};
    let mut s = common::scene("stretch/nv500.toml", &["run.duration=0.6 s", "output.checkpoint_every=50"]);
    s.stretch = None;
    let straight = common::out_dir("ckpt-free-straight");
    let r = run_cell_scene_observed(&s, &straight, &mut NoObserver, None).unwrap();
    assert_eq!((r.status, r.steps), (scene::Status::Ok, 300));
    assert_eq!(r.results["checkpoints"]["written"], 6);
    let resumed = common::out_dir("ckpt-free-resumed");
    run_cell_scene_observed(&s, &resumed, &mut NoObserver, None).unwrap();
    // The checkpoints kept: the last (300) and the one before (250).
    let ckpt = scene::checkpoint::step_dir(&resumed, 250);
    assert!(ckpt.join("cell.ckpt").exists());
    std::fs::remove_file(resumed.join("final_state.bin")).unwrap();
    let r = run_cell_scene_observed(&s, &resumed, &mut NoObserver, Some(&ckpt)).unwrap();
    assert_eq!((r.status, r.steps), (scene::Status::Ok, 300));
    // It read its state back and ran the last 50 steps only (a run from the start gives the
    // same bytes): one checkpoint written, after step 300.
    assert_eq!(r.results["checkpoints"]["continued_from_step"], 250);
    assert_eq!(r.results["checkpoints"]["written"], 1);
    assert!(std::fs::read(straight.join("final_state.bin")).unwrap() == std::fs::read(resumed.join("final_state.bin")).unwrap(), "the continued state differs");
    // Nothing left to run from the last checkpoint; another mesh is refused.
    let err = run_cell_scene_observed(&s, &resumed, &mut NoObserver, Some(&scene::checkpoint::step_dir(&resumed, 300))).unwrap_err().to_string();
    assert!(err.contains("nothing is left"), "{err}");
    let mut other = common::scene("stretch/nv500.toml", &["run.duration=0.6 s", "output.checkpoint_every=50", "cell.vertices=600"]);
    other.stretch = None;
    let err = run_cell_scene_observed(&other, &resumed, &mut NoObserver, Some(&ckpt)).unwrap_err().to_string();
    assert!(err.contains("cell.vertices"), "{err}");
    for d in [straight, resumed] {
        let _ = std::fs::remove_dir_all(d);
    }
}
