//! Timing of one Navier–Stokes step (advection, three Helmholtz solves, one Poisson
//! solve, projection, rotational pressure update, the three stability checks) of the
//! `channel` backend on two grids of ≈ 1.5 M cells, on 1 and 2 threads:
//! - the paper's Channel-1 grid, 151×101×101 nodes = 150×100×100 cells over
//!   90 × 12 × 10 µm (h = 0.6 × 0.12 × 0.1 µm);
//! - a near-isotropic grid of the same channel, 450×60×50 cells (h = 0.2 µm).
//!
//! Each case also times the four transform solves of a step alone, the baseline the rest of
//! the step is measured against. Median of repeats, plain `std::time`; run with
//! `cargo bench -p fluid-proc --bench step_bench` (not part of the tests).

use std::time::Instant;

use fluid_proc::mac::{AxisKind, BoundaryValues, MacLayout};
use fluid_proc::ns::{NavierStokes, TimeScheme};
use fluid_proc::{Grid, HelmholtzSolver};

fn median(mut s: Vec<f64>) -> f64 {
    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
    s[s.len() / 2]
}

fn main() {
    let ext = [90e-6, 12e-6, 10e-6];
    let cases = [("Channel-1 paper grid 150x100x100", [150usize, 100, 100]), ("near-isotropic 450x60x50 (h = 0.2 um)", [450, 60, 50])];
    let repeats = 5;
    println!("step_bench: channel backend, plug inflow 2 mm/s, dt = 2 us, BDF2, median of {repeats} steps after 2 warm-up steps");
    for (name, n) in cases {
        let grid = Grid::new(n, [0, 1, 2].map(|a| ext[a] / n[a] as f64)).expect("grid");
        let layout = MacLayout::new(grid, [AxisKind::InflowOutflow, AxisKind::Walls, AxisKind::Walls]).expect("layout");
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
            pool.install(|| {
                let mut ns = NavierStokes::new(layout.clone(), 1.2e-6, 2e-6, TimeScheme::Bdf2).expect("solver");
                let mut bv = BoundaryValues::at_rest(&ns.layout);
                bv.inflow.iter_mut().for_each(|u| *u = 2e-3);
                for _ in 0..2 {
                    ns.step(&bv, None, None).expect("step");
                }
                let step_ms = median(
                    (0..repeats)
                        .map(|_| {
                            let t = Instant::now();
                            ns.step(&bv, None, None).expect("step");
                            t.elapsed().as_secs_f64() * 1e3
                        })
                        .collect(),
                );
                // The transform solves of a step alone (3 Helmholtz + 1 Poisson).
                let mut solvers: Vec<(HelmholtzSolver, Vec<f64>)> = (0..3)
                    .map(|c| {
                        (HelmholtzSolver::new(layout.component[c], layout.velocity_bc(c), 1.5 / 2e-6, 1.2e-6).unwrap(), vec![1.0; layout.component[c].len()])
                    })
                    .collect();
                solvers.push((HelmholtzSolver::new(layout.cells, layout.pressure_bc(), 0.0, 1.0).unwrap(), vec![1.0; layout.cells.len()]));
                let solve_ms = median(
                    (0..repeats)
                        .map(|_| {
                            let t = Instant::now();
                            for (s, f) in solvers.iter_mut() {
                                let mut out = vec![0.0; f.len()];
                                s.solve(f, &mut out);
                            }
                            t.elapsed().as_secs_f64() * 1e3
                        })
                        .collect(),
                );
                println!(
                    "  {name:<40} {threads} thread(s): {:8.1} ms/step ({:.0} ns/cell), of which the 4 transform solves {solve_ms:7.1} ms ({:.0} %)",
                    step_ms,
                    step_ms * 1e6 / grid.len() as f64,
                    100.0 * solve_ms / step_ms
                );
            });
        }
    }
}
