//! The viscosity contrast in the shear box (periodic x and y, walls moving in x) against
//! Eshelby's inclusion: a sphere of viscosity λμ in a linear flow of a fluid of viscosity
//! μ, with no interface tension, deforms at the uniform strain rate E_in = 5/(2λ + 3) E_∞
//! and rotates with the flow's vorticity (Eshelby 1957 with the incompressible sphere's
//! shape tensor 2/5; the instantaneous flow of a spherical drop at zero capillary
//! resistance). Independent of the code: the reference is the theory, the flow is the
//! explicit split of `NavierStokes::set_viscosity_field` run to its steady state.

use fluid_proc::mac::{AxisKind, BoundaryValues, MacLayout};
use fluid_proc::ns::{NavierStokes, TimeScheme};
use fluid_proc::Grid;

const NU: f64 = 1.2e-6;

/// The steady shear flow (wall speed ±`wall` m/s at z = 0, L) around a sphere of radius
/// `a` (m) of kinematic viscosity λν at the box centre, on n³ cells of side `side` (m);
/// returns (E_in / E_∞, ω_in / ω_∞) measured on the xz-edges within 0.6 a of the centre.
fn inclusion(n: usize, side: f64, a: f64, lambda: f64, wall: f64) -> (f64, f64) {
    let h = side / n as f64;
    let lay = MacLayout::new(Grid::new([n; 3], [h; 3]).unwrap(), [AxisKind::Periodic, AxisKind::Periodic, AxisKind::Walls]).unwrap();
    let centre = 0.5 * side;
    let nu_cells: Vec<f64> = (0..lay.cells.len())
        .map(|m| {
            let [i, j, k] = lay.cells.ijk(m);
            let x = lay.cells.cell_centre(i, j, k);
            let r2: f64 = x.iter().map(|x| (x - centre).powi(2)).sum();
            if r2 < a * a {
                lambda * NU
            } else {
                NU
            }
        })
        .collect();
    // Quasi-static steps (Δt ≫ L²/ν): each is a fixed-point iteration of the split towards
    // the steady Stokes flow (Re = wall·L/ν ≈ 1e-5; the Courant check is for transients).
    let mut ns = NavierStokes::new(lay.clone(), NU, 1.0, TimeScheme::BackwardEuler).unwrap();
    ns.check_advective_limit = false;
    ns.set_viscosity_field(&nu_cells).unwrap();
    let mut bv = BoundaryValues::at_rest(&lay);
    bv.wall[2][0][0] = -wall;
    bv.wall[2][1][0] = wall;
    let mut previous = ns.vel.clone();
    for step in 0..2000 {
        ns.step(&bv, None, None).unwrap();
        let change = ns.vel.iter().flatten().zip(previous.iter().flatten()).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        previous.clone_from(&ns.vel);
        if change < 1e-12 * wall {
            println!("n = {n}, λ = {lambda}: steady after {step} steps");
            break;
        }
    }
    // ∂_z u and ∂_x w on the xz-edges (i h, (j+½) h, k h), interior edges only.
    let (u, w) = (&ns.vel[0], &ns.vel[2]);
    let gu = lay.component[0];
    let gw = lay.component[2];
    let (mut strain, mut rotation, mut count) = (0.0, 0.0, 0usize);
    for k in 1..n {
        for j in 0..n {
            for i in 0..n {
                let x = [i as f64 * h, (j as f64 + 0.5) * h, k as f64 * h];
                let r2: f64 = x.iter().map(|x| (x - centre).powi(2)).sum();
                if r2 > (0.6 * a).powi(2) {
                    continue;
                }
                let dzu = (u[gu.idx(i, j, k)] - u[gu.idx(i, j, k - 1)]) / h;
                // w on z-face k is stored at index k − 1; x-neighbour below wraps.
                let dxw = (w[gw.idx(i, j, k - 1)] - w[gw.idx((i + n - 1) % n, j, k - 1)]) / h;
                strain += 0.5 * (dzu + dxw);
                rotation += 0.5 * (dzu - dxw);
                count += 1;
            }
        }
    }
    let shear_rate = 2.0 * wall / side;
    (strain / count as f64 / (0.5 * shear_rate), rotation / count as f64 / (0.5 * shear_rate))
}

/// λ = 5 (the paper's contrast) and λ = 0.2: the interior strain rate against 5/(2λ + 3) of
/// the applied one, and the interior rotation against the applied vorticity (within 1 %).
/// - λ = 5, a = 4h in boxes of side L = 8a and 16a: the error falls with the box (the
///   images and walls: 1.0 % at L = 8a, 0.0 % at 16a, measured); asserted: below 0.5 % at
///   L = 16a and smaller than at 8a.
/// - λ = 0.2, L = 8a, a = 6h and 12h: the error falls with the resolution (measured −3.9 %
///   and −3.0 %); asserted: smaller at 12h than at 6h, and below 4.5 % at both (that bound
///   is a regression guard). The gap is the sharp interface's discretisation error plus the
///   box: at L = 8a it reads −3.9, −3.3, −3.0, −2.5, −2.3 % at a/h = 6, 10, 12, 16, 20,
///   about linear in h past a/h = 10 and extrapolating to ≈ −1.3 %, of which the box of 8
///   radii is ≈ −0.7 % (docs/notes/2026-12-23-two-level-viscosity.md, "Eshelby at λ = 0.2").
#[test]
fn a_viscous_sphere_in_the_shear_box_deforms_at_eshelbys_rate() {
    let (side, wall) = (16e-6, 1e-5);
    let theory = |lambda: f64| 5.0 / (2.0 * lambda + 3.0);
    let run = |n: usize, radii_in_cells: f64, lambda: f64| {
        let (strain, rotation) = inclusion(n, side, radii_in_cells * side / n as f64, lambda, wall);
        let error = strain / theory(lambda) - 1.0;
        println!(
            "λ = {lambda}, a = {radii_in_cells}h, L = {}a: E_in/E_∞ = {strain:.4} (theory {:.4}, {:+.2} %), ω_in/ω_∞ = {rotation:.4}",
            n as f64 / radii_in_cells,
            theory(lambda),
            100.0 * error
        );
        assert!((rotation - 1.0).abs() < 0.01, "λ = {lambda}, n = {n}: rotation {rotation}");
        error.abs()
    };
    let (small_box, large_box) = (run(32, 4.0, 5.0), run(64, 4.0, 5.0));
    assert!(large_box < 0.005 && large_box < small_box, "λ = 5: errors {small_box} (L = 8a), {large_box} (L = 16a)");
    let (coarse, fine) = (run(48, 6.0, 0.2), run(96, 12.0, 0.2));
    assert!(fine < coarse, "λ = 0.2, L = 8a: error {coarse} at a = 6h, {fine} at a = 12h; it should fall with h");
    assert!(coarse < 0.045 && fine < 0.045, "λ = 0.2: errors {coarse}, {fine} (regression guard)");
}
