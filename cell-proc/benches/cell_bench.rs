//! Benchmarks of the cell solver's hot paths (not timed tests): membrane force evaluation
//! in ns per vertex for each term, DPD pair updates per second on 1 and 2 threads, and a
//! whole solver step of the shipped stretching scene. Run with
//! `cargo bench --bench cell_bench` (release profile); each figure is the median of
//! repeated runs, reported with the baseline it is compared with.

use std::path::Path;
use std::time::Instant;

use cell_proc::dpd::{self, DpdParams, Space};
use cell_proc::geometry::Vec3;
use cell_proc::model::CellModel;
use cell_proc::solver::CellSolver;

/// Median wall time in seconds of `reps` calls of `f`.
fn median_time(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn scene_with(nv: usize, cytosol: bool) -> scene::Scene {
    let path = Path::new(&std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR when it runs tests and benches"))
        .join("../configs/stretch/nv500.toml");
    let o = vec![format!("cell.vertices={nv}"), format!("cell.cytosol.enabled={cytosol}")];
    scene::load_scene(&path, &o).expect("shipped scene loads")
}

fn main() {
    println!("# membrane force evaluation (one thread), ns per vertex per evaluation");
    println!(
        "{:>6} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "Nv", "wlc_pow", "bending", "glob_area", "loc_area", "volume", "contact", "viscosity", "total"
    );
    for nv in [500, 1000, 3000, 10000] {
        let model = CellModel::from_scene(&scene_with(nv, false)).unwrap();
        let solver = CellSolver::new(model, 20, 0.05).unwrap();
        let x = solver.state.membrane().to_vec();
        let v = vec![Vec3::new(0.01, 0.0, 0.0); x.len()];
        let mut f = vec![Vec3::zeros(); x.len()];
        let reps = (200_000 / nv).max(20);
        let mut row = Vec::new();
        for term in &solver.terms {
            let t = median_time(reps, || {
                term.add_forces(&x, &mut f);
            });
            row.push(t * 1e9 / nv as f64);
        }
        let visc = cell_proc::forces::MembraneViscosity {
            edges: solver.model.mesh.edges.clone(),
            gamma_t: solver.model.membrane.gamma_t,
            gamma_c: solver.model.membrane.gamma_c,
            kbt: solver.model.membrane.kbt,
        };
        let t = median_time(reps, || visc.add_forces(&x, &v, &mut f, 1, 1, 1e-3));
        row.push(t * 1e9 / nv as f64);
        let total: f64 = row.iter().sum();
        print!("{nv:>6}");
        for r in &row {
            print!(" {r:>10.1}");
        }
        println!(" {total:>10.1}");
    }

    println!("\n# DPD pair forces, 3000 particles at n = 3 (a = 25, gamma = 4.5, rc = 1) in a periodic box");
    let params = DpdParams::groot_warren();
    let l = (3000.0f64 / 3.0).cbrt();
    let space = Space::periodic_box(Vec3::repeat(l));
    let mut s = 12345u64;
    let mut rnd = || {
        s = cell_proc::noise::mix64(s);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let x: Vec<Vec3> = (0..3000).map(|_| Vec3::new(rnd() * l, rnd() * l, rnd() * l)).collect();
    let v = vec![Vec3::zeros(); x.len()];
    let mut f = vec![Vec3::zeros(); x.len()];
    let pairs = dpd::add_pair_forces(&params, &x, &v, &mut f, &space, 1, 1, 0.01).pairs;
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let t = pool.install(|| {
            median_time(30, || {
                dpd::add_pair_forces(&params, &x, &v, &mut f, &space, 1, 1, 0.01);
            })
        });
        println!("threads {threads}: {:.3} ms per evaluation, {pairs} pairs, {:.2e} pair updates/s", t * 1e3, pairs as f64 / t);
    }

    println!("\n# whole solver step of the shipped scene (configs/stretch/nv500.toml with cell.vertices set; 300 cytosol particles)");
    println!("{:>6} {:>8} {:>12} {:>12} {:>8}", "Nv", "cytosol", "1 thread ms", "2 threads ms", "speed-up");
    for nv in [500, 3000] {
        for cytosol in [false, true] {
            let mut per_step = Vec::new();
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                let t = pool.install(|| {
                    let model = CellModel::from_scene(&scene_with(nv, cytosol)).unwrap();
                    let mut solver = CellSolver::new(model, 20, 0.05).unwrap();
                    median_time(5, || {
                        for _ in 0..50 {
                            solver.step().unwrap();
                        }
                    }) / 50.0
                });
                per_step.push(t);
            }
            println!("{nv:>6} {cytosol:>8} {:>12.3} {:>12.3} {:>8.2}", per_step[0] * 1e3, per_step[1] * 1e3, per_step[0] / per_step[1]);
        }
    }
}
