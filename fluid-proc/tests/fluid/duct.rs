//! Fully developed flow in a 12 µm × 10 µm duct (NUMERICS §4): −μ L_h u = G on the 2-D
//! cross-section (one periodic cell in x, `DirichletFace` walls in y and z), against the
//! series solution. Asserts second order in the max-norm and u_max/u_mean → 2.0886.
//! The ladder goes to 192×160: the grid's u_max/u_mean (max over cell centres, which miss
//! the duct centre by h/2 on even grids, over the cell mean) converges like h² and is
//! 1.3e-3 low at 96×80, 3e-4 at 192×160.

use fluid_proc::reference::Duct;
use fluid_proc::{Bc, Grid, HelmholtzSolver};
use std::f64::consts::PI;

const W: f64 = 12e-6; // y extent, 2a
const H: f64 = 10e-6; // z extent, 2b
const MU: f64 = 1.2e-3;
const G: f64 = 2.89e5;

const DUCT: Duct = Duct { a: 0.5 * W, b: 0.5 * H, gradient: G, mu: MU };

fn u_exact(y: f64, z: f64) -> f64 {
    DUCT.velocity(y, z)
}

fn u_mean_exact() -> f64 {
    DUCT.mean_velocity()
}

/// The accelerated series agrees with the textbook one (summed directly to n ≈ 4·10⁵,
/// whose alternating n⁻³ tail is < 1e-17 relative).
#[test]
fn series_forms_agree() {
    let (a, b) = (0.5 * W, 0.5 * H);
    for (y, z) in [(0.0f64, 0.0f64), (2.1e-6, -3.3e-6), (-5.5e-6, 4.6e-6)] {
        let mut s = 0.0;
        for m in (0..200_000).rev() {
            let n = (2 * m + 1) as f64;
            let q = n * PI / (2.0 * a);
            let ratio = (q * (z.abs() - b)).exp() * (1.0 + (-2.0 * q * z.abs()).exp()) / (1.0 + (-2.0 * q * b).exp());
            let sign = if m % 2 == 0 { 1.0 } else { -1.0 };
            s += sign * (1.0 - ratio) * (q * y).cos() / (n * n * n);
        }
        let direct = 16.0 * a * a * G / (MU * PI.powi(3)) * s;
        let fast = u_exact(y, z);
        assert!((direct - fast).abs() <= 1e-13 * fast.abs(), "({y}, {z}): {direct} vs {fast}");
    }
}

#[test]
fn duct_flow_second_order_and_peak_ratio() {
    let (a, b) = (0.5 * W, 0.5 * H);
    let u_mean = u_mean_exact();
    let u_max = u_exact(0.0, 0.0);
    let ratio_exact = u_max / u_mean;
    println!("series: U_mean = {:.6} mm/s, u_max = {:.6} mm/s, u_max/u_mean = {ratio_exact:.6}", u_mean * 1e3, u_max * 1e3);
    assert!((ratio_exact - 2.0886).abs() < 1e-4, "series ratio {ratio_exact}");
    assert!((u_mean - 1e-3).abs() < 0.02e-3, "U_mean at G = 2.89e5 Pa/m: {u_mean}");

    let mut errors = Vec::new();
    let mut last_ratio = 0.0;
    for (ny, nz) in [(12usize, 10usize), (24, 20), (48, 40), (96, 80), (192, 160)] {
        let (hy, hz) = (W / ny as f64, H / nz as f64);
        let grid = Grid::new([1, ny, nz], [hy, hy, hz]).unwrap();
        let bc = [Bc::Periodic, Bc::DirichletFace, Bc::DirichletFace];
        let mut solver = HelmholtzSolver::new(grid, bc, 0.0, MU).unwrap();
        let f = vec![G; grid.len()];
        let mut u = vec![0.0; grid.len()];
        solver.solve(&f, &mut u);
        let mut err = 0.0f64;
        for k in 0..nz {
            for j in 0..ny {
                let c = grid.cell_centre(0, j, k);
                err = err.max((u[grid.idx(0, j, k)] - u_exact(c[1] - a, c[2] - b)).abs());
            }
        }
        let mean = u.iter().sum::<f64>() / u.len() as f64;
        let max = u.iter().fold(0.0f64, |m, &v| m.max(v));
        last_ratio = max / mean;
        println!(
            "{ny:3}×{nz:<3} h = {:.4} µm: max error {:.3e} m/s ({:.2e} of u_max), U_mean = {:.6} mm/s, u_max/u_mean = {last_ratio:.5}",
            hy * 1e6,
            err,
            err / u_max,
            mean * 1e3
        );
        errors.push(err);
    }
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!("observed order {order:.3}");
        assert!(order >= 1.8, "observed order {order}");
    }
    assert!((last_ratio - ratio_exact).abs() < 1e-3, "finest u_max/u_mean {last_ratio} vs {ratio_exact}");
    assert!((last_ratio - 2.0886).abs() < 1e-3);
}
