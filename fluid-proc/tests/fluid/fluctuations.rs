//! The plasma's thermal fluctuations (`fluid_proc::fluctuations`) against independent
//! references: the exact stationary variance of the backward-Euler scheme in a periodic
//! box, equipartition per divergence-free degree of freedom between walls (the discrete
//! projector computed densely), and a sphere's Brownian motion against its mobility and
//! Stokes–Einstein with Hasimoto's periodic correction.

use fluid_proc::fluctuations::ThermalFluctuations;
use fluid_proc::ib::Kernel;
use fluid_proc::mac::{AxisKind, BoundaryValues, MacLayout, MacVelocity};
use fluid_proc::markers::MarkerGrid;
use fluid_proc::ns::{NavierStokes, TimeScheme};
use fluid_proc::Grid;
use scene::units::BOLTZMANN;

const NU: f64 = 1.2e-6;
const RHO: f64 = 1000.0;
const TEMPERATURE: f64 = 300.0;

fn kt_per_dof(lay: &MacLayout) -> f64 {
    BOLTZMANN * TEMPERATURE / (RHO * lay.cells.h.iter().product::<f64>())
}

fn noisy_solver(lay: &MacLayout, dt: f64, seed: u64) -> NavierStokes {
    let mut ns = NavierStokes::new(lay.clone(), NU, dt, TimeScheme::BackwardEuler).unwrap();
    ns.set_thermal_fluctuations(Some(ThermalFluctuations::new(TEMPERATURE, RHO, seed).unwrap())).unwrap();
    ns
}

fn sum_sq(v: &MacVelocity) -> f64 {
    v.iter().flatten().map(|x| x * x).sum()
}

/// Discrete decay rate ν Σ_a (4/h²) sin²(π m_a/n_a) of the periodic wavevector m.
fn decay_rate(lay: &MacLayout, m: [usize; 3]) -> f64 {
    (0..3).map(|a| 4.0 / (lay.cells.h[a] * lay.cells.h[a]) * (std::f64::consts::PI * m[a] as f64 / lay.cells.n[a] as f64).sin().powi(2)).sum::<f64>() * NU
}

/// In a periodic box at rest, backward Euler with the random stress holds every
/// divergence-free Fourier mode (two per nonzero wavevector) at the exact stationary
/// variance k_BT/(ρΔV)/(1 + λ_k Δt/2) of the scheme: the mean of Σ|u|² over the run
/// against (k_BT/(ρΔV)) Σ_k 2/(1 + λ_k Δt/2), at λ_max Δt = 0.05 (equipartition within
/// 1 %) and at λ_max Δt = 10 (a third of it). Tolerance 1.5 % (the sampling error is
/// ≈ 0.3 %); momentum stays zero (the stress conserves it) to round-off.
#[test]
fn a_periodic_box_at_rest_holds_the_exact_stationary_variance_of_the_scheme() {
    let lay = MacLayout::new(Grid::new([8, 8, 8], [0.5e-6; 3]).unwrap(), [AxisKind::Periodic; 3]).unwrap();
    let lambda_max = decay_rate(&lay, [4, 4, 4]);
    let lambda_min = decay_rate(&lay, [1, 0, 0]);
    for (lmax_dt, seed) in [(0.05, 1u64), (10.0, 2)] {
        let dt = lmax_dt / lambda_max;
        let mut expected = 0.0;
        for i in 0..8 {
            for j in 0..8 {
                for k in 0..8 {
                    if (i, j, k) != (0, 0, 0) {
                        expected += 2.0 / (1.0 + 0.5 * decay_rate(&lay, [i, j, k]) * dt);
                    }
                }
            }
        }
        expected *= kt_per_dof(&lay);
        let mut ns = noisy_solver(&lay, dt, seed);
        let bv = BoundaryValues::at_rest(&lay);
        let warmup = (8.0 / (lambda_min * dt)).ceil() as usize;
        for _ in 0..warmup {
            ns.step(&bv, None, None).unwrap();
        }
        let samples = 4000;
        let mut mean = 0.0;
        let mut momentum = 0.0f64;
        for _ in 0..samples {
            ns.step(&bv, None, None).unwrap();
            mean += sum_sq(&ns.vel) / samples as f64;
            for c in 0..3 {
                momentum = momentum.max(ns.vel[c].iter().sum::<f64>().abs());
            }
        }
        let ratio = mean / expected;
        let scale = (expected / lay.cells.len() as f64).sqrt();
        println!(
            "λ_max Δt = {lmax_dt}: Σ|u|² / exact = {ratio:.4} (exact {:.4} of equipartition); |Σu| ≤ {:.1e} of u_rms",
            expected / (kt_per_dof(&lay) * 2.0 * 511.0),
            momentum / scale
        );
        assert!((ratio - 1.0).abs() < 0.015, "λ_max Δt = {lmax_dt}: Σ|u|² is {ratio} of the scheme's exact stationary value");
        assert!(momentum < 1e-9 * scale * lay.cells.len() as f64, "momentum {momentum:e}");
    }
}

/// Velocity divergence of the unit vector at unknown `m` of component `c`, as a dense
/// column (cells).
fn divergence_column(lay: &MacLayout, c: usize, m: usize) -> Vec<f64> {
    let bv = BoundaryValues::at_rest(lay);
    let mut vel = lay.zero_velocity();
    vel[c][m] = 1.0;
    let mut pads = [0, 1, 2].map(|a| lay.padded_component(a));
    for a in 0..3 {
        lay.pad(Some(a), &vel[a], &bv, &mut pads[a]);
    }
    let mut div = vec![0.0; lay.cells.len()];
    lay.divergence(&pads, &mut div);
    div
}

/// Between walls (a periodic channel of 12 × 4 × 4 cells) at λ_max Δt = 0.02, every velocity
/// unknown i holds ⟨u_i²⟩ = k_BT/(ρΔV) P_ii, P = I − Dᵀ(DDᵀ)⁺D the discrete orthogonal
/// projector onto divergence-free fields (computed densely here): equipartition among the
/// divergence-free degrees of freedom, the stationary state of any fluctuation–dissipation
/// consistent scheme as Δt → 0 (backward Euler's bias is ≤ 1 % here). Checked per group of
/// unknowns (tangential next to one wall, in a corner, interior; the normal ones likewise),
/// each group's ratio within 4 standard errors of its 16 block means, and the standard
/// errors small enough (≤ 2.5 %) to see a wrong wall link: with amplitude 1 instead of √2
/// on the wall edges the tangential layer next to one wall sits 16 % low (measured: 0.836 ± 0.007).
#[test]
fn between_walls_every_unknown_holds_equipartition_in_the_divergence_free_space() {
    let lay = MacLayout::new(Grid::new([12, 4, 4], [0.5e-6; 3]).unwrap(), [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls]).unwrap();
    // Dense D (cells × unknowns) and the projector's diagonal.
    let unknowns: Vec<(usize, usize)> = (0..3).flat_map(|c| (0..lay.component[c].len()).map(move |m| (c, m))).collect();
    let nc = lay.cells.len();
    let mut d = nalgebra::DMatrix::from_element(nc, unknowns.len(), 0.0);
    for (col, &(c, m)) in unknowns.iter().enumerate() {
        for (row, v) in divergence_column(&lay, c, m).into_iter().enumerate() {
            d[(row, col)] = v;
        }
    }
    // DDᵀ is singular only along the constants, which D's range is orthogonal to.
    let ddt = &d * d.transpose() + nalgebra::DMatrix::from_element(nc, nc, 1.0 / nc as f64);
    let inv = ddt.try_inverse().expect("DDᵀ + J invertible");
    let p_diag: Vec<f64> = (0..unknowns.len()).map(|i| 1.0 - (d.column(i).transpose() * &inv * d.column(i))[(0, 0)]).collect();
    let trace: f64 = p_diag.iter().sum();
    assert!((trace - (unknowns.len() - (nc - 1)) as f64).abs() < 1e-3, "tr P = {trace}");

    let lambda_max = NU * 4.0 * 3.0 / (0.5e-6f64 * 0.5e-6);
    let dt = 0.02 / lambda_max;
    let mut ns = noisy_solver(&lay, dt, 7);
    let bv = BoundaryValues::at_rest(&lay);
    for _ in 0..2000 {
        ns.step(&bv, None, None).unwrap();
    }
    // Groups: (component, walls the unknown is next to as a tangential one).
    let group = |c: usize, m: usize| -> usize {
        let ijk = lay.component[c].ijk(m);
        let near = |a: usize| a != c && lay.kinds[a] == AxisKind::Walls && (ijk[a] == 0 || ijk[a] == lay.component[c].n[a] - 1);
        3 * usize::from(c > 0) + (0..3).filter(|&a| near(a)).count().min(2)
    };
    const NAMES: [&str; 6] = ["u interior", "u next to one wall", "u in a corner", "v, w interior", "v, w next to a wall", "v, w in a corner"];
    let expected: Vec<f64> = (0..6).map(|g| unknowns.iter().zip(&p_diag).filter(|(&(c, m), _)| group(c, m) == g).map(|(_, p)| p).sum()).collect();
    let kt = kt_per_dof(&lay);
    let (blocks, per_block) = (16, 1500);
    let mut ratios = vec![Vec::new(); 6];
    for _ in 0..blocks {
        let mut sums = [0.0; 6];
        for _ in 0..per_block {
            ns.step(&bv, None, None).unwrap();
            for &(c, m) in &unknowns {
                sums[group(c, m)] += ns.vel[c][m] * ns.vel[c][m];
            }
        }
        for g in 0..6 {
            ratios[g].push(sums[g] / per_block as f64 / kt / expected[g]);
        }
    }
    for g in 0..6 {
        if expected[g] == 0.0 {
            continue;
        }
        let r = &ratios[g];
        let mean = r.iter().sum::<f64>() / r.len() as f64;
        let se = (r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (r.len() * (r.len() - 1)) as f64).sqrt();
        println!("{}: ⟨u²⟩ / (k_BT/ρΔV · P_ii) = {mean:.4} ± {se:.4}", NAMES[g]);
        assert!(se < 0.025, "{}: standard error {se} too large to test anything", NAMES[g]);
        assert!((mean - 1.0).abs() < 4.0 * se.max(0.0025), "{}: ratio {mean} ± {se}", NAMES[g]);
    }
}

/// Points on a sphere (the mesh generator's golden-angle spiral), centred at `c` (m).
fn sphere(c: [f64; 3], r: f64, n: usize) -> Vec<[f64; 3]> {
    cell_proc::mesh::fibonacci_sphere(n).into_iter().map(|p| [c[0] + r * p.x, c[1] + r * p.y, c[2] + r * p.z]).collect()
}

/// Hasimoto's (1959) mobility factor of a sphere of radius R in a periodic cubic box of
/// side L (simple cubic array), to (R/L)⁶.
fn hasimoto(r_over_l: f64) -> f64 {
    1.0 - 2.837_297 * r_over_l + 4.0 * std::f64::consts::PI / 3.0 * r_over_l.powi(3) - 27.4 * r_over_l.powi(6)
}

/// The mobility of a spherical shell of markers (a uniform force shared by the markers,
/// the mean of their interpolated velocities), in a periodic box with the net force
/// balanced by a uniform body force (Hasimoto's problem), by one backward-Euler step of a
/// very long Δt (the steady Stokes solution to 1e-5).
fn shell_mobility(lay: &MacLayout, markers: &[[f64; 3]]) -> f64 {
    let grid = MarkerGrid::new(lay.clone(), Kernel::Peskin4);
    let force = 1e-13;
    let forces = vec![[force / markers.len() as f64, 0.0, 0.0]; markers.len()];
    let mut accel = lay.zero_velocity();
    grid.spread_forces(markers, &forces, RHO, &mut accel);
    let volume: f64 = lay.cells.extent().iter().product();
    accel[0].iter_mut().for_each(|a| *a -= force / (RHO * volume));
    let mut ns = NavierStokes::new(lay.clone(), NU, 1.0, TimeScheme::BackwardEuler).unwrap();
    let bv = BoundaryValues::at_rest(lay);
    ns.step(&bv, None, Some(&accel)).unwrap();
    let mut v = vec![[0.0; 3]; markers.len()];
    grid.interpolate_velocity(&ns.vel, &bv, markers, &mut v);
    v.iter().map(|v| v[0]).sum::<f64>() / markers.len() as f64 / force
}

/// A sphere's Brownian motion. A spherical shell of markers (R = 2 µm) in a periodic box
/// (L = 16 µm) moves rigidly with the mean of the interpolated fluctuating velocity.
/// - Its mobility M (deterministic Stokes solve) against Stokes with Hasimoto's periodic
///   correction, 1/(6πηR) (1 − 2.837 R/L + …), on two grids (R = 4h and 8h): the error
///   falls at first order (the shell's effective radius is R + O(h)), and the Richardson
///   extrapolation of the two meets Stokes–Hasimoto within 1 %.
/// - Its diffusion coefficient from the mean square displacement over 4 000 steps of
///   Δt = 500/λ_min (increments uncorrelated to 0.4 %) against k_BT M (the discrete
///   fluctuation–dissipation theorem; tolerance 6 %, 4.5 standard errors of the estimate).
///   Its ratio to Stokes–Einstein with the periodic correction is printed, not asserted: it
///   is the mobility's ratio again (the discretisation error checked above).
#[test]
fn a_sphere_diffuses_at_kt_times_its_mobility_and_its_mobility_approaches_stokes_with_the_periodic_correction() {
    let (radius, side) = (2e-6, 16e-6);
    let eta = RHO * NU;
    let stokes = hasimoto(radius / side) / (6.0 * std::f64::consts::PI * eta * radius);
    let mut errors = Vec::new();
    for n in [32usize, 64] {
        let h = side / n as f64;
        let lay = MacLayout::new(Grid::new([n; 3], [h; 3]).unwrap(), [AxisKind::Periodic; 3]).unwrap();
        let count = (4.0 * std::f64::consts::PI * (radius / h).powi(2)).round() as usize;
        let m = shell_mobility(&lay, &sphere([0.5 * side + 0.3 * h, 0.5 * side + 0.1 * h, 0.5 * side], radius, count));
        println!("R = {:.0} h ({count} markers): M / Stokes–Hasimoto = {:.4}", radius / h, m / stokes);
        errors.push((m / stokes - 1.0).abs());
    }
    // First order in h (the shell's effective radius is R + O(h)); the Richardson
    // extrapolation is the independent check against Stokes–Hasimoto.
    let order = (errors[0] / errors[1]).log2();
    let extrapolated = 2.0 * (1.0 - errors[1]) - (1.0 - errors[0]);
    println!("observed order {order:.2}; Richardson-extrapolated M / Stokes–Hasimoto = {extrapolated:.4}");
    assert!(order > 0.8, "the mobility error must fall at first order or better: {errors:?}");
    assert!((extrapolated - 1.0).abs() < 0.01, "extrapolated mobility {extrapolated} of Stokes–Hasimoto");

    // Brownian motion on the coarse grid.
    let n = 32;
    let h = side / n as f64;
    let lay = MacLayout::new(Grid::new([n; 3], [h; 3]).unwrap(), [AxisKind::Periodic; 3]).unwrap();
    let count = (4.0 * std::f64::consts::PI * (radius / h).powi(2)).round() as usize;
    let mut markers = sphere([0.5 * side; 3], radius, count);
    let mobility = shell_mobility(&lay, &markers);
    let lambda_min = decay_rate(&lay, [1, 0, 0]);
    let dt = 500.0 / lambda_min;
    let mut ns = noisy_solver(&lay, dt, 11);
    let grid = MarkerGrid::new(lay.clone(), Kernel::Peskin4);
    let bv = BoundaryValues::at_rest(&lay);
    let mut v = vec![[0.0; 3]; markers.len()];
    let steps = 4000;
    let mut msd = 0.0;
    for _ in 0..steps {
        ns.step(&bv, None, None).unwrap();
        grid.interpolate_velocity(&ns.vel, &bv, &markers, &mut v);
        let mean = [0, 1, 2].map(|c| v.iter().map(|v| v[c]).sum::<f64>() / markers.len() as f64);
        for x in markers.iter_mut() {
            for c in 0..3 {
                x[c] += mean[c] * dt;
            }
        }
        msd += mean.iter().map(|u| (u * dt) * (u * dt)).sum::<f64>();
    }
    let diffusion = msd / (6.0 * dt * steps as f64);
    let kt = BOLTZMANN * TEMPERATURE;
    let fdt = diffusion / (kt * mobility);
    let se = diffusion / (kt * stokes);
    println!("D / (k_BT M) = {fdt:.4}; D / Stokes–Einstein–Hasimoto = {se:.4} (standard error of D ≈ {:.1} %)", 100.0 * (2.0 / (3.0 * steps as f64)).sqrt());
    assert!((fdt - 1.0).abs() < 0.06, "D / (k_BT M) = {fdt}");
}
