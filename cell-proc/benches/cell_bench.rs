//! Benchmarks of the cell solver's hot paths (not timed tests): membrane force evaluation
//! in ns per vertex for each term, DPD pair updates per second on 1 and 2 threads, and a
//! whole solver step of the shipped stretching scene. Run with
//! `cargo bench --bench cell_bench` (release profile); each figure is the median of
//! repeated runs, reported with the baseline it is compared with. The last section is the
//! coupled DPD cytosol: one coupled step of the Nv = 500 membrane with and without its
//! 300-particle cytosol (t_ν = 0.2 ms, the default `coupling.cytosol_relaxation_time`) and
//! each part of a sub-step (particle pairs, particle–membrane cross forces, bounce-back with
//! its own grid and on the coupled step's grid, as the run does) on
//! the state the step reached; the membrane is driven by a prescribed flow (2 mm/s plus a
//! shear of 200 s⁻¹) with the harness scene's coupled step of 1.73 µs.

use std::path::Path;
use std::time::Instant;

use cell_proc::containment::{self, Wall};
use cell_proc::coupled::CoupledMembrane;
use cell_proc::dpd::{self, DpdParams, Space};
use cell_proc::geometry::Vec3;
use cell_proc::model::CellModel;
use cell_proc::solver::CellSolver;

/// One part of a sub-step, timed on its own.
type Part<'a> = Box<dyn Fn() + Sync + 'a>;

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
    coupled_cytosol();
}

/// The harness scene's coupled step (s): `configs/coupled/rbc-periodic-channel1-U3.toml`.
const DT_S: f64 = 1.7261714e-6;
/// The cytosol's relaxation time (s), `coupling.cytosol_relaxation_time`'s default.
const T_NU_S: f64 = 2e-4;

/// The Nv = 500 cell of the stretching scene (300 particles, 6 mPa s) with or without its
/// cytosol, at the coupled particle mass.
fn cell(cytosol: bool) -> CoupledMembrane {
    let mut s = scene_with(500, cytosol);
    s.stretch = None;
    let mut model = CellModel::from_scene(&s).expect("shipped scene builds");
    if let Some(cy) = model.cytosol.take() {
        let m = cy.mass_for_relaxation_time(T_NU_S / model.units.time_s, model.membrane.v0);
        model.cytosol = Some(cy.with_particle_mass(m).expect("a positive mass"));
    }
    CoupledMembrane::new(model, [20e-6, 6e-6, 5e-6], 0.05).expect("the cell builds")
}

/// The prescribed plasma velocity at `x` (m/s): 2 mm/s along x plus a shear of 200 s⁻¹.
fn flow(x: &[f64; 3]) -> [f64; 3] {
    [2e-3 + 200.0 * (x[2] - 5e-6), 0.0, 0.0]
}

fn step(c: &mut CoupledMembrane) {
    let u: Vec<[f64; 3]> = c.positions_m().iter().map(flow).collect();
    c.advance(&u, DT_S).expect("the driven cell stays stable");
}

/// The coupled cytosol's section (module docs).
fn coupled_cytosol() {
    let pools: Vec<rayon::ThreadPool> = [1, 2].map(|n| rayon::ThreadPoolBuilder::new().num_threads(n).build().expect("a thread pool")).into();
    println!("\n# coupled DPD cytosol: one coupled step of {:.3} us, Nv = 500, t_nu = {} ms (median of 30 steps after 20)", DT_S * 1e6, T_NU_S * 1e3);
    println!("(below coupled::cytosol::SERIAL_SUBSTEPS_BELOW particles the sub-steps run on a thread of their own in both columns)");
    println!("{:>10} {:>14} {:>14}", "cytosol", "1 thread ms", "2 threads ms");
    let mut warm = None;
    for cytosol in [false, true] {
        let mut per = [0.0; 2];
        for (p, pool) in pools.iter().enumerate() {
            let mut c = cell(cytosol);
            pool.install(|| {
                for _ in 0..20 {
                    step(&mut c);
                }
                per[p] = median_time(30, || step(&mut c));
            });
            if cytosol {
                warm = Some(c);
            }
        }
        println!("{cytosol:>10} {:>14.3} {:>14.3}", per[0] * 1e3, per[1] * 1e3);
    }
    let c = warm.expect("the cytosol run");
    let cy = c.cytosol().expect("a cytosol");
    let units = c.solver().model.units;
    let dt = DT_S / units.time_s;
    let n_sub = cy.substeps_for(dt);
    let h = dt / n_sub as f64;
    println!("\n# parts of one sub-step ({n_sub} sub-steps a coupled step, {} particles), us", cy.positions().len());
    println!("{:>14} {:>14} {:>14} {:>22}", "part", "1 thread", "2 threads", "pairs or candidates");
    let (x, v) = (cy.positions().to_vec(), cy.velocities().to_vec());
    let xm = c.solver().state.x[..c.solver().model.mesh.vertices.len()].to_vec();
    let vm: Vec<Vec3> = c.positions_m().iter().map(|p| Vec3::from(flow(p)) * (units.time_s / units.length_m)).collect();
    let xm_next: Vec<Vec3> = xm.iter().zip(&vm).map(|(x, v)| x + v * h).collect();
    let tri = &c.solver().model.mesh.triangles;
    let rc = cy.params.dpd.rc;
    let space = Space::enclosing(&x, &xm, rc);
    // The coupled step's grid, which every sub-step of the step searches.
    let xm_end: Vec<Vec3> = xm.iter().zip(&vm).map(|(x, v)| x + v * (n_sub as f64 * h)).collect();
    let step_grid = containment::TriangleGrid::swept(&xm, &xm_end, tri);
    let x_new: Vec<Vec3> = x.iter().zip(&v).map(|(x, v)| x + v * h).collect();
    let counts = {
        let (mut f, mut fm) = (vec![Vec3::zeros(); x.len()], vec![Vec3::zeros(); xm.len()]);
        let pairs = dpd::add_pair_forces(&cy.params.dpd, &x, &v, &mut f, &space, 1, 7, h).pairs;
        let cross = dpd::add_cross_forces(&cy.params.membrane_dpd, &x, &v, &mut f, &xm, &vm, &mut fm, &space, 1, 7, h, x.len()).pairs;
        let (mut p, mut vel, mut imp) = (x_new.clone(), v.clone(), vec![Vec3::zeros(); xm.len()]);
        let candidates =
            containment::bounce_back(&x, &mut p, &mut vel, cy.params.dpd.mass, &xm, &xm_next, Wall::Prescribed { impulses: &mut imp }, tri, h).candidates;
        [pairs, cross, candidates, candidates]
    };
    let parts: [(&str, Part); 4] = [
        (
            "pairs",
            Box::new(|| {
                let mut f = vec![Vec3::zeros(); x.len()];
                dpd::add_pair_forces(&cy.params.dpd, &x, &v, &mut f, &space, 1, 7, h);
            }),
        ),
        (
            "cross",
            Box::new(|| {
                let (mut f, mut fm) = (vec![Vec3::zeros(); x.len()], vec![Vec3::zeros(); xm.len()]);
                dpd::add_cross_forces(&cy.params.membrane_dpd, &x, &v, &mut f, &xm, &vm, &mut fm, &space, 1, 7, h, x.len());
            }),
        ),
        (
            "bounce-back",
            Box::new(|| {
                let (mut p, mut vel, mut imp) = (x_new.clone(), v.clone(), vec![Vec3::zeros(); xm.len()]);
                containment::bounce_back(&x, &mut p, &mut vel, cy.params.dpd.mass, &xm, &xm_next, Wall::Prescribed { impulses: &mut imp }, tri, h);
            }),
        ),
        (
            "on step grid",
            Box::new(|| {
                let (mut p, mut vel, mut imp) = (x_new.clone(), v.clone(), vec![Vec3::zeros(); xm.len()]);
                let wall = Wall::Prescribed { impulses: &mut imp };
                containment::bounce_back_on_grid(&step_grid, &x, &mut p, &mut vel, cy.params.dpd.mass, &xm, &xm_next, wall, tri, h);
            }),
        ),
    ];
    for ((name, f), count) in parts.iter().zip(counts) {
        let t: Vec<f64> = pools.iter().map(|pool| pool.install(|| median_time(200, f))).collect();
        println!("{name:>14} {:>14.1} {:>14.1} {count:>22}", t[0] * 1e6, t[1] * 1e6);
    }
}
