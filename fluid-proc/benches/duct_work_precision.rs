//! Work–precision of the duct case (NUMERICS §4–5): fully developed flow at U = 1 mm/s in
//! the 12 × 10 µm cross-section of Channel-1, against the series solution, on a ladder of
//! near-isotropic grids (h = 1, 0.5, 0.25, 0.125 µm; periodic length 4 µm), two ways:
//! - `ns`: the periodic-channel Navier–Stokes step from rest to steady state (BDF2,
//!   Δt = 10 µs, 100 steps = 12 viscous times L_z²/ν), the cost of a real run;
//! - `2-D`: the steady cross-section problem −μ L_h u = G solved once by the transform
//!   solver, the cheapest route to the same discrete profile.
//!
//! Prints the max-norm velocity error over the series peak, the relative error of the
//! pressure drop, the wall time, and the observed orders in h and in wall time. Run with
//! `cargo bench -p fluid-proc --bench duct_work_precision` (not part of the tests).

use std::time::Instant;

use fluid_proc::mac::{AxisKind, BoundaryValues, MacLayout};
use fluid_proc::ns::{NavierStokes, TimeScheme};
use fluid_proc::reference::Duct;
use fluid_proc::{Bc, Grid, HelmholtzSolver};

const W: f64 = 12e-6;
const H: f64 = 10e-6;
const LX: f64 = 4e-6;
const MU: f64 = 1.2e-3;
const RHO: f64 = 1000.0;
const U: f64 = 1e-3;

struct Row {
    h: f64,
    cells: usize,
    err_u: f64,
    err_dp: f64,
    seconds: f64,
}

fn main() {
    let duct = Duct { a: 0.5 * W, b: 0.5 * H, gradient: 1.0, mu: MU }.with_mean_velocity(U);
    let u_peak = duct.velocity(0.0, 0.0);
    let dp_exact = duct.gradient * LX;
    let ladder = [(4usize, 12usize, 10usize), (8, 24, 20), (16, 48, 40), (32, 96, 80)];
    let mut ns_rows = Vec::new();
    let mut direct_rows = Vec::new();
    for (nx, ny, nz) in ladder {
        let grid = Grid::new([nx, ny, nz], [LX / nx as f64, W / ny as f64, H / nz as f64]).unwrap();
        let error_of = |u_at: &dyn Fn(usize, usize) -> f64| {
            let mut e = 0.0f64;
            for k in 0..nz {
                for j in 0..ny {
                    let c = grid.cell_centre(0, j, k);
                    e = e.max((u_at(j, k) - duct.velocity(c[1] - 0.5 * W, c[2] - 0.5 * H)).abs());
                }
            }
            e / u_peak
        };

        // Navier–Stokes to steady state.
        let t = Instant::now();
        let layout = MacLayout::new(grid, [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls]).unwrap();
        let mut ns = NavierStokes::new(layout, MU / RHO, 1e-5, TimeScheme::Bdf2).unwrap();
        let bv = BoundaryValues::at_rest(&ns.layout);
        for _ in 0..100 {
            ns.step(&bv, Some(U * W * H), None).expect("step");
        }
        let seconds = t.elapsed().as_secs_f64();
        let g = ns.layout.component[0];
        let err_u = error_of(&|j, k| ns.vel[0][g.idx(0, j, k)]);
        let err_dp = (ns.pressure_drop(RHO) / dp_exact - 1.0).abs();
        ns_rows.push(Row { h: grid.h[1], cells: grid.len(), err_u, err_dp, seconds });

        // The 2-D steady solve, scaled to the same mean velocity.
        let t = Instant::now();
        let plane = Grid::new([1, ny, nz], grid.h).unwrap();
        let mut solver = HelmholtzSolver::new(plane, [Bc::Periodic, Bc::DirichletFace, Bc::DirichletFace], 0.0, MU).unwrap();
        let mut u = vec![0.0; ny * nz];
        solver.solve(&vec![1.0; ny * nz], &mut u);
        let mean = u.iter().sum::<f64>() / u.len() as f64;
        let gradient = U / mean;
        u.iter_mut().for_each(|v| *v *= gradient);
        let seconds = t.elapsed().as_secs_f64();
        let err_u = error_of(&|j, k| u[j + ny * k]);
        let err_dp = (gradient * LX / dp_exact - 1.0).abs();
        direct_rows.push(Row { h: grid.h[1], cells: ny * nz, err_u, err_dp, seconds });
    }
    for (name, rows) in [("ns (3-D Navier-Stokes, 100 BDF2 steps to steady)", &ns_rows), ("2-D (one steady transform solve)", &direct_rows)] {
        println!("\n{name}");
        println!(
            "| h (um) | unknowns | max error of u over u_max | order in h | error of the pressure drop | order in h | wall time (s) | slope of error vs time |"
        );
        println!("|---|---|---|---|---|---|---|---|");
        for (i, r) in rows.iter().enumerate() {
            let (oh, odp, ot) = if i == 0 {
                ("-".to_string(), "-".to_string(), "-".to_string())
            } else {
                let p = &rows[i - 1];
                let lh = (p.h / r.h).ln();
                (
                    format!("{:.2}", (p.err_u / r.err_u).ln() / lh),
                    format!("{:.2}", (p.err_dp / r.err_dp).ln() / lh),
                    format!("{:.2}", (r.err_u / p.err_u).ln() / (r.seconds / p.seconds).ln()),
                )
            };
            println!("| {:.3} | {} | {:.3e} | {oh} | {:.3e} | {odp} | {:.4} | {ot} |", r.h * 1e6, r.cells, r.err_u, r.err_dp, r.seconds);
        }
    }
}
