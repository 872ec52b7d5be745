//! The Navier–Stokes step on the three layouts: exact projection, time order on an exact
//! decaying mode, the flow-rate constraint, the fully developed channel (x-independent to
//! round-off, exact discrete pressure drop), flux conservation and development of a plug
//! inflow, the exact linear shear profile, the advection operator (second order, energy
//! conserving) and the stability checks.

use crate::common;

use common::Rng;
use fluid_proc::fluctuations::ThermalFluctuations;
use fluid_proc::mac::{AxisKind, BoundaryValues, MacLayout, MacVelocity};
use fluid_proc::ns::{developed_profile, NavierStokes, TimeScheme};
use fluid_proc::{Grid, Waveform};
use std::f64::consts::PI;

const NU: f64 = 1.2e-6;
const PERIODIC_CHANNEL: [AxisKind; 3] = [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls];
const CHANNEL: [AxisKind; 3] = [AxisKind::InflowOutflow, AxisKind::Walls, AxisKind::Walls];
const SHEAR: [AxisKind; 3] = [AxisKind::Periodic, AxisKind::Periodic, AxisKind::Walls];

fn solver(n: [usize; 3], ext: [f64; 3], kinds: [AxisKind; 3], dt: f64, scheme: TimeScheme) -> NavierStokes {
    let grid = Grid::new(n, [0, 1, 2].map(|a| ext[a] / n[a] as f64)).unwrap();
    NavierStokes::new(MacLayout::new(grid, kinds).unwrap(), NU, dt, scheme).unwrap()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
fn projection_is_exact_and_idempotent_on_every_layout() {
    for kinds in [PERIODIC_CHANNEL, CHANNEL, SHEAR] {
        let mut ns = solver([12, 10, 8], [6e-6, 4e-6, 3.6e-6], kinds, 1e-5, TimeScheme::Bdf2);
        let mut rng = Rng(7);
        let mut vel: MacVelocity = [0, 1, 2].map(|c| rng.vec(ns.layout.component[c].len()).iter().map(|x| 1e-3 * x).collect());
        let mut bv = BoundaryValues::at_rest(&ns.layout);
        bv.inflow.iter_mut().for_each(|u| *u = 1e-3 * rng.next_f64());
        let (before, after) = ns.project(&mut vel, &bv);
        println!("{kinds:?}: max |div| {before:.3e} -> {after:.3e} 1/s");
        assert!(before > 1e2, "the random field must start far from divergence-free");
        assert!(after < 1e-12 * before, "{kinds:?}: divergence after projection {after:e} vs {before:e}");
        let copy = vel.clone();
        ns.project(&mut vel, &bv);
        let change = (0..3).map(|c| max_abs(&vel[c].iter().zip(&copy[c]).map(|(a, b)| a - b).collect::<Vec<_>>())).fold(0.0, f64::max);
        assert!(change < 1e-15, "{kinds:?}: second projection moved the field by {change:e}");
    }
}

/// The duct mode u = sin(πy/L_y) sin(πz/L_z) (v = w = 0) is an exact Navier–Stokes
/// solution (u·∇u = 0) and, sampled at the u points, an exact eigenvector of the discrete
/// Laplacian: the error of a run is the time discretisation's alone.
fn decaying_mode_error(scheme: TimeScheme, steps: u64) -> f64 {
    let (ny, nz) = (12, 10);
    let (ly, lz) = (12e-6, 10e-6);
    let (hy, hz) = (ly / ny as f64, lz / nz as f64);
    let lambda = (2.0 - 2.0 * (PI / ny as f64).cos()) / (hy * hy) + (2.0 - 2.0 * (PI / nz as f64).cos()) / (hz * hz);
    let t_end = 2.0 / (NU * lambda);
    let dt = t_end / steps as f64;
    let mut ns = solver([4, ny, nz], [4e-6, ly, lz], PERIODIC_CHANNEL, dt, scheme);
    let g = ns.layout.component[0];
    let mode = |j: usize, k: usize| (PI * (j as f64 + 0.5) / ny as f64).sin() * (PI * (k as f64 + 0.5) / nz as f64).sin();
    for (m, u) in ns.vel[0].iter_mut().enumerate() {
        let [_, j, k] = g.ijk(m);
        *u = 1e-3 * mode(j, k);
    }
    let bv = BoundaryValues::at_rest(&ns.layout);
    for _ in 0..steps {
        ns.step(&bv, None, None).unwrap();
    }
    let exact = 1e-3 * (-NU * lambda * t_end).exp();
    let err = (0..g.len()).map(|m| {
        let [_, j, k] = g.ijk(m);
        (ns.vel[0][m] - exact * mode(j, k)).abs()
    });
    let err = err.fold(0.0, f64::max) / exact;
    assert!(ns.max_divergence() < 1e-9, "the mode must stay divergence-free");
    err
}

#[test]
fn decaying_duct_mode_is_first_order_in_time_for_backward_euler_and_second_for_bdf2() {
    for (scheme, expected, tol) in [(TimeScheme::BackwardEuler, 1.0, 0.1), (TimeScheme::Bdf2, 2.0, 0.15)] {
        let errs: Vec<f64> = [10, 20, 40, 80].iter().map(|&n| decaying_mode_error(scheme, n)).collect();
        let orders: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        println!("{scheme:?}: relative errors {errs:?}, observed orders {orders:?}");
        let last = *orders.last().unwrap();
        assert!((last - expected).abs() < tol, "{scheme:?}: observed order {last} (expected {expected})");
    }
}

#[test]
fn periodic_channel_follows_a_pulsatile_flow_rate_to_round_off_and_reaches_the_duct_profile() {
    let (ny, nz) = (48, 40);
    let (ly, lz) = (12e-6, 10e-6);
    let mut ns = solver([4, ny, nz], [4e-6, ly, lz], PERIODIC_CHANNEL, 1e-5, TimeScheme::Bdf2);
    let bv = BoundaryValues::at_rest(&ns.layout);
    // I1 pulses (period 2 ms) then a constant 1 mm/s: the flow rate is met at every step.
    let pulse = Waveform::sinusoidal_with_period(fluid_proc::SinusoidalKind::I1, 1e-3, 2e-3).unwrap();
    let mut worst = 0.0f64;
    for n in 1..=400 {
        let t = n as f64 * 1e-5;
        let u = if t < 2e-3 { pulse.velocity(t) } else { 1e-3 };
        let q = u * ly * lz;
        ns.step(&bv, Some(q), None).unwrap();
        worst = worst.max((ns.flow_rate_at(0) - q).abs() / (1e-3 * ly * lz));
    }
    println!("worst flow-rate error over the peak flow rate: {worst:.2e}");
    assert!(worst < 1e-12, "flow rate error {worst:e}");
    let ratio = max_abs(&ns.vel[0]) / 1e-3;
    println!("u_max/u_mean = {ratio:.6} on 48 x 40 (exact 2-D grid solve: 2.08353)");
    assert!((ratio - 2.08353).abs() < 2e-5, "u_max/u_mean = {ratio}");
    // Δp = ρ c L_x equals the 2-D solve's: G = μ U / mean(f̃) with −L f̃ = 1.
    let mean_f = mean_of_unit_duct_solve(&ns.layout.cells);
    let dp_exact = 1000.0 * NU * 1e-3 / mean_f * 4e-6;
    let dp = ns.pressure_drop(1000.0);
    println!("pressure drop {dp:.9e} Pa vs the 2-D solve's {dp_exact:.9e} Pa");
    assert!((dp / dp_exact - 1.0).abs() < 1e-9);
}

/// mean(f̃) of the 2-D duct solve −L_yz f̃ = 1 with no-slip walls on the grid's section.
fn mean_of_unit_duct_solve(cells: &Grid) -> f64 {
    let [_, ny, nz] = cells.n;
    let plane = Grid::new([1, ny, nz], cells.h).unwrap();
    let mut s =
        fluid_proc::HelmholtzSolver::new(plane, [fluid_proc::Bc::Periodic, fluid_proc::Bc::DirichletFace, fluid_proc::Bc::DirichletFace], 0.0, 1.0).unwrap();
    let mut f = vec![0.0; ny * nz];
    s.solve(&vec![1.0; ny * nz], &mut f);
    f.iter().sum::<f64>() / f.len() as f64
}

fn inflow(ns: &NavierStokes, profile: &[f64], u: f64) -> BoundaryValues {
    let mut bv = BoundaryValues::at_rest(&ns.layout);
    bv.inflow.iter_mut().zip(profile).for_each(|(b, f)| *b = u * f);
    bv
}

#[test]
fn channel_fed_with_the_developed_profile_is_x_independent_to_round_off() {
    let (lx, ly, lz) = (16e-6, 12e-6, 10e-6);
    let mut ns = solver([16, 24, 20], [lx, ly, lz], CHANNEL, 1e-5, TimeScheme::Bdf2);
    let profile = developed_profile(&ns.layout.cells).unwrap();
    let u_in = 1e-3;
    let bv = inflow(&ns, &profile, u_in);
    let q_in = u_in * ly * lz;
    for _ in 0..300 {
        ns.step(&bv, None, None).unwrap();
        let q_out = ns.flow_rate_at(16);
        assert!((q_out - ns.flow_rate_at(0)).abs() < 1e-12 * q_in, "outflow {q_out:e} vs inflow");
    }
    let g = ns.layout.component[0];
    let dev = (0..g.len()).map(|m| {
        let [_, j, k] = g.ijk(m);
        (ns.vel[0][m] - u_in * profile[j + 24 * k]).abs()
    });
    let dev = dev.fold(0.0, f64::max) / u_in;
    let cross = max_abs(&ns.vel[1]).max(max_abs(&ns.vel[2])) / u_in;
    println!("max |u − U f|/U = {dev:.2e}, max |v|,|w| / U = {cross:.2e}");
    assert!(dev < 1e-10 && cross < 1e-10, "not x-independent: {dev:e}, {cross:e}");
    let dp_exact = 1000.0 * NU * u_in / mean_of_unit_duct_solve(&ns.layout.cells) * lx;
    let dp = ns.pressure_drop(1000.0);
    println!("pressure drop {dp:.9e} Pa vs the 2-D solve's {dp_exact:.9e} Pa");
    assert!((dp / dp_exact - 1.0).abs() < 1e-8, "Δp = {dp} vs {dp_exact}");
}

#[test]
fn plug_inflow_conserves_flux_to_round_off_and_develops_into_the_duct_profile() {
    let (lx, ly, lz) = (40e-6, 12e-6, 10e-6);
    let (nx, ny, nz) = (80, 24, 20);
    let mut ns = solver([nx, ny, nz], [lx, ly, lz], CHANNEL, 1e-5, TimeScheme::Bdf2);
    let u_in = 1e-3;
    let bv = inflow(&ns, &vec![1.0; ny * nz], u_in);
    let q_in = u_in * ly * lz;
    let mut worst = 0.0f64;
    for _ in 0..200 {
        ns.step(&bv, None, None).unwrap();
        for face in [nx / 2, nx] {
            worst = worst.max((ns.flow_rate_at(face) - q_in).abs() / q_in);
        }
    }
    println!("worst |Q(x) − Q_in|/Q_in at mid-channel and outflow: {worst:.2e}");
    assert!(worst < 1e-12);
    // Far downstream the profile is the developed one (the entrance length is ≈ 7 µm).
    let profile = developed_profile(&ns.layout.cells).unwrap();
    let g = ns.layout.component[0];
    for (x_um, face) in [(5, 10), (10, 20), (20, 40), (40, 80)] {
        let i = face - 1;
        let dev = (0..ny * nz).map(|m| (ns.vel[0][g.idx(i, m % ny, m / ny)] - u_in * profile[m]).abs()).fold(0.0, f64::max) / u_in;
        println!("x = {x_um} um: max |u − U f|/U = {dev:.3e}");
        if x_um >= 20 {
            assert!(dev < 1e-3, "not developed at x = {x_um} um: {dev:e}");
        }
        if x_um == 5 {
            assert!(dev > 1e-2, "the plug must still be developing at 5 um: {dev:e}");
        }
    }
}

#[test]
fn shear_box_reaches_the_exact_linear_profile() {
    let (lx, ly, lz) = (4e-6, 4e-6, 8e-6);
    let rate = 1000.0;
    let mut ns = solver([8, 8, 16], [lx, ly, lz], SHEAR, 2e-5, TimeScheme::Bdf2);
    let mut bv = BoundaryValues::at_rest(&ns.layout);
    bv.wall[2][0][0] = -0.5 * rate * lz;
    bv.wall[2][1][0] = 0.5 * rate * lz;
    for _ in 0..400 {
        ns.step(&bv, None, None).unwrap();
    }
    let g = ns.layout.component[0];
    let err = (0..g.len()).map(|m| {
        let z = ns.position(0, m)[2];
        (ns.vel[0][m] - rate * (z - 0.5 * lz)).abs()
    });
    let err = err.fold(0.0, f64::max) / (0.5 * rate * lz);
    let cross = max_abs(&ns.vel[1]).max(max_abs(&ns.vel[2]));
    println!("shear: max |u − γ̇(z − H/2)| / (γ̇H/2) = {err:.2e}, max |v|,|w| = {cross:.2e} m/s");
    assert!(err < 1e-10 && cross < 1e-14, "linear profile error {err:e}, cross flow {cross:e}");
}

/// Σ_d ∂_d(u_c u_d) of the analytic field by central differences with a step far below h.
fn analytic_advection(field: &dyn Fn([f64; 3]) -> [f64; 3], x: [f64; 3], c: usize) -> f64 {
    let eps = 1e-4 * 1e-6;
    (0..3)
        .map(|d| {
            let mut xp = x;
            let mut xm = x;
            xp[d] += eps;
            xm[d] -= eps;
            let (fp, fm) = (field(xp), field(xm));
            (fp[c] * fp[d] - fm[c] * fm[d]) / (2.0 * eps)
        })
        .sum()
}

#[test]
fn advection_is_second_order_and_conserves_kinetic_energy() {
    let ext = [8e-6, 6e-6, 5e-6];
    let [lx, ly, lz] = ext;
    // Zero on the walls y = 0, L_y and z = 0, L_z (no-slip), periodic in x.
    let field = move |x: [f64; 3]| -> [f64; 3] {
        let wall = (PI * x[1] / ly).sin() * (PI * x[2] / lz).sin();
        let ax = 2.0 * PI * x[0] / lx;
        [1e-3 * wall * (1.0 + 0.5 * ax.cos()), 3e-4 * wall * ax.sin(), 2e-4 * wall * (ax + 0.3).cos()]
    };
    let mut errors = Vec::new();
    for n in [8usize, 16, 32] {
        let cells = [2 * n, 3 * n / 2, 5 * n / 4];
        let ns = solver(cells, ext, PERIODIC_CHANNEL, 1e-5, TimeScheme::Bdf2);
        let lay = &ns.layout;
        let vel: MacVelocity = [0, 1, 2].map(|c| (0..lay.component[c].len()).map(|m| field(ns.position(c, m))[c]).collect());
        let bv = BoundaryValues::at_rest(lay);
        let mut pads = [0, 1, 2].map(|c| lay.padded_component(c));
        for c in 0..3 {
            lay.pad(Some(c), &vel[c], &bv, &mut pads[c]);
        }
        let mut adv = lay.zero_velocity();
        lay.advection(&pads, &mut adv);
        let mut err = 0.0f64;
        let mut scale = 0.0f64;
        for c in 0..3 {
            for (m, a) in adv[c].iter().enumerate() {
                let exact = analytic_advection(&field, ns.position(c, m), c);
                err = err.max((a - exact).abs());
                scale = scale.max(exact.abs());
            }
        }
        errors.push(err / scale);
    }
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    println!("advection: relative max errors {errors:?}, observed orders {orders:?}");
    assert!(orders.iter().all(|&p| p > 1.8), "observed orders {orders:?}");

    // Energy: Σ u·N(u) dV = 0 for a discretely divergence-free field with no-penetration
    // walls (the divergence form on the MAC grid conserves kinetic energy).
    for kinds in [PERIODIC_CHANNEL, SHEAR, CHANNEL] {
        let mut ns = solver([12, 10, 8], ext, kinds, 1e-5, TimeScheme::Bdf2);
        let mut rng = Rng(3);
        let mut vel: MacVelocity = [0, 1, 2].map(|c| rng.vec(ns.layout.component[c].len()).iter().map(|x| 1e-3 * x).collect());
        let bv = BoundaryValues::at_rest(&ns.layout);
        ns.project(&mut vel, &bv);
        let lay = &ns.layout;
        let mut pads = [0, 1, 2].map(|c| lay.padded_component(c));
        for c in 0..3 {
            lay.pad(Some(c), &vel[c], &bv, &mut pads[c]);
        }
        let mut adv = lay.zero_velocity();
        lay.advection(&pads, &mut adv);
        let (mut dot, mut abs) = (0.0, 0.0);
        for c in 0..3 {
            for (u, a) in vel[c].iter().zip(&adv[c]) {
                dot += u * a;
                abs += (u * a).abs();
            }
        }
        println!("{kinds:?}: Σ u·N / Σ |u·N| = {:.2e}", dot / abs);
        if kinds != CHANNEL {
            // Closed or periodic boxes conserve exactly; the channel's outflow carries energy out.
            assert!((dot / abs).abs() < 1e-12, "{kinds:?}: advection changes the kinetic energy: {:e}", dot / abs);
        }
    }
}

#[test]
fn a_time_step_far_beyond_the_advective_limit_stops_with_the_cfl_check_and_keeps_the_state() {
    // 1 m/s mean flow (Re ≈ 8) in a 12 × 10 µm periodic channel at h = 0.5 µm: the
    // advective limit is ≈ 0.25 µs, the step 20 µs.
    let (ly, lz) = (12e-6, 10e-6);
    let mut ns = solver([8, 24, 20], [4e-6, ly, lz], PERIODIC_CHANNEL, 2e-5, TimeScheme::Bdf2);
    let bv = BoundaryValues::at_rest(&ns.layout);
    let before = ns.vel.clone();
    let e = ns.step(&bv, Some(1.0 * ly * lz), None).unwrap_err();
    println!("{e}");
    assert_eq!(e.check, "CFL");
    assert!(e.detail.contains("index") && e.detail.contains("reduce the time step"), "{e}");
    assert_eq!(ns.steps(), 0);
    assert_eq!(ns.vel, before, "the last good state must be kept");
    // The same flow at a step within the limit runs and meets the flow rate.
    let mut ns = solver([8, 24, 20], [4e-6, ly, lz], PERIODIC_CHANNEL, 5e-8, TimeScheme::Bdf2);
    for _ in 0..50 {
        let info = ns.step(&bv, Some(1.0 * ly * lz), None).unwrap();
        assert!(info.courant < 1.0);
    }
    assert!((ns.flow_rate_at(0) / (ly * lz) - 1.0).abs() < 1e-12);
}

#[test]
fn a_non_finite_force_stops_with_the_finite_values_check_and_keeps_the_state() {
    let mut ns = solver([8, 12, 10], [4e-6, 12e-6, 10e-6], CHANNEL, 1e-5, TimeScheme::Bdf2);
    let profile = vec![1.0; 120];
    let bv = inflow(&ns, &profile, 1e-3);
    ns.step(&bv, None, None).unwrap();
    let good = ns.vel.clone();
    let mut force = ns.layout.zero_velocity();
    force[1][17] = f64::NAN;
    let e = ns.step(&bv, None, Some(&force)).unwrap_err();
    println!("{e}");
    assert_eq!(e.check, "finite values");
    assert_eq!(ns.steps(), 1);
    assert_eq!(ns.vel, good);
}

/// Oscillating Couette flow: walls at z = 0, L_z moving at ∓(γ̇₀L_z/2) sin ωt. The periodic
/// state is u = Im[(γ̇₀L_z/2) sinh(κζ)/sinh(κL_z/2) e^{iωt}], ζ = z − L_z/2, κ = (1+i)√(ω/2ν);
/// the start-up transient decays with e-folding L_z²/(4π²ν) ≈ 2 µs.
fn oscillating_shear_error(nz: usize, dt: f64) -> f64 {
    use rustfft::num_complex::Complex64;
    let lz = 10e-6;
    let (rate, period) = (200.0, 1e-3);
    let omega = 2.0 * PI / period;
    let mut ns = solver([2, 2, nz], [1e-6, 1e-6, lz], SHEAR, dt, TimeScheme::Bdf2);
    let steps = (2.0 * period / dt).round() as u64;
    let wall = |t: f64| 0.5 * rate * lz * (omega * t).sin();
    let mut bv = BoundaryValues::at_rest(&ns.layout);
    for n in 1..=steps {
        let t = n as f64 * dt;
        bv.wall[2][0][0] = -wall(t);
        bv.wall[2][1][0] = wall(t);
        ns.step(&bv, None, None).unwrap();
    }
    let t = steps as f64 * dt;
    let kappa = Complex64::new(1.0, 1.0) * (omega / (2.0 * NU)).sqrt();
    let phase = Complex64::new(0.0, omega * t).exp();
    let exact = |z: f64| ((kappa * (z - 0.5 * lz)).sinh() / (kappa * 0.5 * lz).sinh() * phase * (0.5 * rate * lz)).im;
    let err = (0..ns.vel[0].len()).map(|m| (ns.vel[0][m] - exact(ns.position(0, m)[2])).abs()).fold(0.0, f64::max);
    err / (0.5 * rate * lz)
}

#[test]
fn oscillating_shear_matches_the_analytic_oscillating_couette_flow_at_second_order() {
    let errs: Vec<f64> = [(10, 20e-6), (20, 10e-6), (40, 5e-6)].iter().map(|&(nz, dt)| oscillating_shear_error(nz, dt)).collect();
    let orders: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    println!("oscillating shear (Womersley 0.72): errors over the wall speed {errs:?}, orders {orders:?}");
    assert!(errs[2] < 2e-3, "error {:e}", errs[2]);
    assert!(orders.iter().all(|&p| p > 1.8), "observed orders {orders:?}");
}

#[test]
fn viscosity_controlled_advection_beyond_courant_one_is_stable_and_the_check_is_needed_where_it_is_not() {
    let (ly, lz) = (12e-6, 10e-6);
    let bv_rest = |ns: &NavierStokes| BoundaryValues::at_rest(&ns.layout);
    let noise = |ns: &mut NavierStokes, amplitude: f64| {
        let mut rng = Rng(5);
        ns.vel[1].iter_mut().for_each(|v| *v = amplitude * rng.next_f64());
    };
    // Stokes regime: 4 mm/s mean, dt = 0.5 ms, Courant ≈ 8, cell Reynolds 3e-3: accepted,
    // the transverse noise decays and the flow is the duct flow.
    let mut ns = solver([16, 24, 20], [8e-6, ly, lz], PERIODIC_CHANNEL, 5e-4, TimeScheme::Bdf2);
    noise(&mut ns, 1e-6);
    let bv = bv_rest(&ns);
    let mut courant: f64 = 0.0;
    for _ in 0..200 {
        courant = courant.max(ns.step(&bv, Some(4e-3 * ly * lz), None).unwrap().courant);
    }
    let cross = max_abs(&ns.vel[1]).max(max_abs(&ns.vel[2]));
    println!("Stokes regime: Courant {courant:.2}, final max |v|,|w| = {cross:.2e} m/s");
    assert!(courant > 5.0 && cross < 1e-15, "Courant {courant}, transverse {cross:e}");
    // 1 m/s mean (Re ≈ 8), dt = 2.4 µs: |u|²Δt/ν = 8 and Courant 8. The check refuses the
    // first step; with the check off the same run blows up within 200 steps.
    for check in [true, false] {
        let mut ns = solver([16, 24, 20], [8e-6, ly, lz], PERIODIC_CHANNEL, 2.4e-6, TimeScheme::Bdf2);
        ns.check_advective_limit = check;
        noise(&mut ns, 1e-3);
        let bv = bv_rest(&ns);
        let failure = (1..=200).find_map(|n| ns.step(&bv, Some(1.0 * ly * lz), None).err().map(|e| (n, e)));
        let (n, e) = failure.expect("the run must fail");
        println!("check {check}: step {n}: {e}");
        if check {
            assert_eq!((n, e.check), (1, "CFL"));
        } else {
            assert_ne!(e.check, "CFL");
        }
    }
}

/// Variable viscosity in the step: a periodic channel whose upper half (z > L_z/2) is 5×
/// as viscous, driven at a flow rate, reaches the steady layered profile — the solution of
/// the stress-form problem A_ν u = G e_x (a direct PCG solve at α = 0) scaled to the same
/// flow rate — with the driving gradient G equal to the step's forcing c, and the flow
/// rate met at every step. Then a viscous sphere: still divergence-free, Q exact.
#[test]
fn periodic_channel_with_a_viscosity_field_reaches_the_layered_steady_profile() {
    use fluid_proc::variable_viscosity::{EdgeAverage, PcgOptions, VariableViscositySolver, ViscosityField};
    let (ly, lz) = (12e-6, 10e-6);
    let mut ns = solver([4, 24, 20], [4e-6, ly, lz], PERIODIC_CHANNEL, 1e-5, TimeScheme::Bdf2);
    let cells = ns.layout.cells;
    let nu: Vec<f64> = (0..cells.len()).map(|m| if cells.ijk(m)[2] >= 10 { 5.0 * NU } else { NU }).collect();
    ns.set_viscosity_field(&nu).unwrap();
    assert!(ns.has_viscosity_field());
    let bv = BoundaryValues::at_rest(&ns.layout);
    let q = 1e-3 * ly * lz;
    let mut corrections = Vec::new();
    for _ in 0..400 {
        let info = ns.step(&bv, Some(q), None).unwrap();
        corrections.push((info.forcing_change / ns.forcing()).abs());
        assert!((ns.flow_rate_at(0) - q).abs() < 1e-12 * q, "flow rate {:e} vs {q:e}", ns.flow_rate_at(0));
    }
    // The steady reference: A_ν g = e_x (ρ = 1, α = 0), scaled to the flow rate.
    let field = ViscosityField::new(cells, nu.clone(), EdgeAverage::Arithmetic).unwrap();
    let mut direct = VariableViscositySolver::new(field, 0.0, 1.0, PcgOptions { tolerance: 1e-13, max_iterations: 500, ..PcgOptions::default() }).unwrap();
    let f = [vec![1.0; ns.vel[0].len()], vec![0.0; ns.vel[1].len()], vec![0.0; ns.vel[2].len()]];
    let mut g = [vec![0.0; f[0].len()], vec![0.0; f[1].len()], vec![0.0; f[2].len()]];
    direct.solve(&f, &mut g).unwrap();
    let [nx, ny, nz] = cells.n;
    let q_unit: f64 = (0..ny * nz).map(|l| g[0][l * nx]).sum::<f64>() * cells.h[1] * cells.h[2];
    let scale = q / q_unit;
    let err = ns.vel[0].iter().zip(&g[0]).fold(0.0f64, |m, (u, g)| m.max((u - scale * g).abs())) / 1e-3;
    let transverse = max_abs(&ns.vel[1]).max(max_abs(&ns.vel[2])) / 1e-3;
    println!("layered channel: max |u − u_ref| / U = {err:.2e}, max |v|, |w| / U = {transverse:.2e}, forcing {:.9e} vs {scale:.9e} m/s², |δc/c| at step 10 {:.1e}, at the end {:.1e}", ns.forcing(), corrections[10], corrections[399]);
    assert!(err < 1e-8, "profile error {err:e}");
    assert!(transverse < 1e-10, "transverse velocity {transverse:e}");
    assert!((ns.forcing() / scale - 1.0).abs() < 1e-8, "forcing {} vs {scale}", ns.forcing());
    // The profile is asymmetric: the faster half is the less viscous one.
    let at = |k: usize| ns.vel[0][cells.idx(0, 12, k)];
    assert!(at(4) > 1.5 * at(15), "{} vs {}", at(4), at(15));

    // A viscous sphere in the same channel: Q exact, divergence-free, no growth.
    let c = [2e-6, 6e-6, 5e-6];
    let nu: Vec<f64> = (0..cells.len())
        .map(|m| {
            let [i, j, k] = cells.ijk(m);
            let x = [(i as f64 + 0.5) * cells.h[0] - c[0], (j as f64 + 0.5) * cells.h[1] - c[1], (k as f64 + 0.5) * cells.h[2] - c[2]];
            if x.iter().map(|v| v * v).sum::<f64>() < 3e-6f64.powi(2) {
                5.0 * NU
            } else {
                NU
            }
        })
        .collect();
    ns.set_viscosity_field(&nu).unwrap();
    for _ in 0..200 {
        let info = ns.step(&bv, Some(q), None).unwrap();
        assert!(info.max_divergence < 1e-9 * 1e-3 / cells.h[0], "div {:e}", info.max_divergence);
        assert!((ns.flow_rate_at(0) - q).abs() < 1e-12 * q);
    }
    // The steady state with the sphere is the fixed point of the split: A_ν u = rhs, so the
    // step's residual (α + A_ν) uⁿ⁺¹ − (α uⁿ + c e_x − ∇p) vanishes; check it against the
    // exact operator: ‖u change per step‖ → 0.
    let before = ns.vel.clone();
    ns.step(&bv, Some(q), None).unwrap();
    let change = ns.vel.iter().zip(&before).map(|(a, b)| a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))).fold(0.0, f64::max) / 1e-3;
    println!("viscous sphere: relative change over the last step {change:.2e}");
    assert!(change < 1e-9, "{change:e}");
    // Set with a larger viscosity than the splitting one: a clear error.
    let too_viscous = vec![6.0 * NU; cells.len()];
    assert!(ns.set_viscosity_field(&too_viscous).unwrap_err().to_string().contains("splitting viscosity"));
}

/// The state after `ns`'s steps, as bytes (bitwise comparisons).
fn state_bytes(ns: &NavierStokes) -> Vec<u8> {
    bincode::serialize(&ns.snapshot()).unwrap()
}

/// A step taken back with `undo_last_step` leaves the state of the step before, bit for
/// bit, and the step made again gives the same state as the first time — on the first
/// step (backward Euler, no history), under BDF2 with a flow-rate constraint, a body force
/// and a moving wall; a second undo, and an undo after a failed step, do nothing. A
/// snapshot restored into a new solver continues bit-identically.
#[test]
fn an_undone_step_restores_the_previous_state_bit_for_bit() {
    let (ly, lz) = (12e-6, 10e-6);
    let new = || solver([8, 12, 10], [8e-6, ly, lz], PERIODIC_CHANNEL, 1e-5, TimeScheme::Bdf2);
    let mut ns = new();
    let mut bv = BoundaryValues::at_rest(&ns.layout);
    bv.wall[1][1] = [2e-4, 0.0, 0.0];
    let mut rng = Rng(7);
    let force: MacVelocity = [0, 1, 2].map(|c| (0..ns.layout.component[c].len()).map(|_| 1e-2 * (rng.next_f64() - 0.5)).collect());
    let q = 1e-3 * ly * lz;
    let at_rest = state_bytes(&ns);
    assert!(!ns.undo_last_step(), "nothing to undo before a step");
    ns.step(&bv, Some(q), Some(&force)).unwrap();
    let after_one = state_bytes(&ns);
    assert!(ns.undo_last_step());
    assert_eq!(state_bytes(&ns), at_rest, "the first (backward-Euler) step undone");
    assert_eq!(ns.steps(), 0);
    ns.step(&bv, Some(q), Some(&force)).unwrap();
    assert_eq!(state_bytes(&ns), after_one, "the first step made again");
    for _ in 0..3 {
        ns.step(&bv, Some(q), Some(&force)).unwrap();
    }
    let before = state_bytes(&ns);
    ns.step(&bv, Some(1.3 * q), Some(&force)).unwrap();
    let after = state_bytes(&ns);
    assert!(ns.undo_last_step());
    assert_eq!(state_bytes(&ns), before, "a BDF2 step undone");
    assert!(!ns.undo_last_step(), "one step only");
    ns.step(&bv, Some(1.3 * q), Some(&force)).unwrap();
    assert_eq!(state_bytes(&ns), after, "the BDF2 step made again");
    // A snapshot restored into a new solver continues bit-identically.
    let mut other = new();
    other.restore(ns.snapshot()).unwrap();
    ns.step(&bv, Some(q), Some(&force)).unwrap();
    other.step(&bv, Some(q), Some(&force)).unwrap();
    assert_eq!(state_bytes(&ns), state_bytes(&other));
    // A failed step leaves nothing to undo (the state is the last good one already).
    let mut bad = force.clone();
    bad[0][3] = f64::NAN;
    let kept = state_bytes(&ns);
    assert!(ns.step(&bv, Some(q), Some(&bad)).is_err());
    assert!(!ns.undo_last_step());
    assert_eq!(state_bytes(&ns), kept);
}

/// A step that takes its explicit part computed ahead ([`NavierStokes::explicit_part`], what
/// the coupled fluid side computes while the cell moves) is the plain step, bit for bit: on
/// the first (backward-Euler) step and under BDF2, with a viscosity field, a flow-rate
/// constraint, a body force and a moving wall. Computing it leaves the state and the undo
/// alone, and a stale one (another step, an undo or a restore since) is not used.
#[test]
fn a_step_with_its_explicit_part_computed_ahead_is_the_same_step() {
    let (ly, lz) = (12e-6, 10e-6);
    let new = || {
        let mut ns = solver([8, 12, 10], [8e-6, ly, lz], PERIODIC_CHANNEL, 1e-5, TimeScheme::Bdf2);
        let nu: Vec<f64> = (0..ns.layout.cells.len()).map(|m| if m % 7 < 3 { 5.0 * NU } else { NU }).collect();
        ns.set_viscosity_field(&nu).unwrap();
        ns
    };
    let (mut plain, mut ahead) = (new(), new());
    let mut bv = BoundaryValues::at_rest(&plain.layout);
    bv.wall[1][1] = [2e-4, 0.0, 0.0];
    let mut rng = Rng(11);
    let force: MacVelocity = [0, 1, 2].map(|c| (0..plain.layout.component[c].len()).map(|_| 1e-2 * (rng.next_f64() - 0.5)).collect());
    let q = 1e-3 * ly * lz;
    let mut early = None;
    for n in 0..4 {
        plain.step(&bv, Some(q), Some(&force)).unwrap();
        let before = state_bytes(&ahead);
        let part = ahead.explicit_part();
        assert_eq!(state_bytes(&ahead), before, "computing the explicit part changes nothing");
        ahead.step_ahead(Some(part), &bv, Some(q), Some(&force)).unwrap();
        assert_eq!(state_bytes(&ahead), state_bytes(&plain), "step {n} with its explicit part ahead");
        if n == 1 {
            early = Some(plain.snapshot());
        }
    }
    // The undo of the last step still works after the next explicit part was computed.
    assert!(plain.undo_last_step());
    let _next = ahead.explicit_part();
    assert!(ahead.undo_last_step());
    assert_eq!(state_bytes(&ahead), state_bytes(&plain), "undone after an explicit part ahead");
    // Stale parts, each of another state than the step's: computed before another step,
    // before an undo, before a restore.
    let stale = ahead.explicit_part();
    plain.step(&bv, Some(q), Some(&force)).unwrap();
    ahead.step(&bv, Some(q), Some(&force)).unwrap();
    plain.step(&bv, Some(1.2 * q), Some(&force)).unwrap();
    ahead.step_ahead(Some(stale), &bv, Some(1.2 * q), Some(&force)).unwrap();
    assert_eq!(state_bytes(&ahead), state_bytes(&plain), "a part from a step before is not used");
    let stale = ahead.explicit_part();
    assert!(ahead.undo_last_step() && plain.undo_last_step());
    plain.step(&bv, Some(q), Some(&force)).unwrap();
    ahead.step_ahead(Some(stale), &bv, Some(q), Some(&force)).unwrap();
    assert_eq!(state_bytes(&ahead), state_bytes(&plain), "a part from before an undo is not used");
    let stale = ahead.explicit_part();
    let early = early.unwrap();
    plain.restore(early.clone()).unwrap();
    ahead.restore(early).unwrap();
    plain.step(&bv, Some(q), Some(&force)).unwrap();
    ahead.step_ahead(Some(stale), &bv, Some(q), Some(&force)).unwrap();
    assert_eq!(state_bytes(&ahead), state_bytes(&plain), "a part from before a restore is not used");
}

/// A step corrected for a change of its force ([`NavierStokes::correct_last_step`], what the
/// coupled fluid side does for each further exchange of an iterated step) is the step made
/// again with the new force (undone, then stepped), to rounding: on the first
/// (backward-Euler) step and under BDF2; with a viscosity field and a flow-rate
/// constraint, uniform under a constraint, the channel with its inflow, the shear box with
/// a moving wall; with the plasma's random stress. Two corrections in a row (f1 → f2 → f3)
/// against the step made again with f3. The force's change moves the state by far more
/// than the tolerance. After the corrections the undo still gives the state before the
/// step, bit for bit; a correction
/// that fails a check leaves that state too; with no step to correct it does nothing.
#[test]
fn a_step_corrected_for_a_change_of_its_force_is_the_step_made_again() {
    let (ly, lz) = (12e-6, 10e-6);
    let q = 1e-3 * ly * lz;
    for (name, kinds, field, flow_rate, noise) in [
        ("viscosity field, flow rate", PERIODIC_CHANNEL, true, Some(q), false),
        ("uniform, flow rate", PERIODIC_CHANNEL, false, Some(q), false),
        ("random stress, viscosity field, flow rate", PERIODIC_CHANNEL, true, Some(q), true),
        ("channel, inflow", CHANNEL, false, None, false),
        ("shear box", SHEAR, false, None, false),
    ] {
        let new = || {
            let mut ns = solver([8, 12, 10], [8e-6, ly, lz], kinds, 1e-5, TimeScheme::Bdf2);
            if field {
                let nu: Vec<f64> = (0..ns.layout.cells.len()).map(|m| if m % 7 < 3 { 5.0 * NU } else { NU }).collect();
                ns.set_viscosity_field(&nu).unwrap();
            }
            if noise {
                ns.set_thermal_fluctuations(Some(ThermalFluctuations::new(310.0, 1000.0, 3).unwrap())).unwrap();
            }
            ns
        };
        let (mut corrected, mut again) = (new(), new());
        let mut bv = BoundaryValues::at_rest(&corrected.layout);
        bv.inflow.iter_mut().enumerate().for_each(|(m, u)| *u = 1e-3 * (1.0 + 0.1 * (m % 3) as f64));
        if kinds[1] == AxisKind::Walls {
            bv.wall[1][1] = [2e-4, 0.0, 0.0];
        } else {
            bv.wall[2][1] = [3e-4, 0.0, 0.0];
        }
        let mut rng = Rng(13);
        let mut random_force =
            || -> MacVelocity { [0, 1, 2].map(|c| (0..corrected.layout.component[c].len()).map(|_| 3e2 * (rng.next_f64() - 0.5)).collect()) };
        // Two corrections in a row, f1 → f2 → f3 (an iterated step makes several), against
        // the step made again with f3.
        let (f1, f2, f3) = (random_force(), random_force(), random_force());
        let minus = |b: &MacVelocity, a: &MacVelocity| -> MacVelocity { [0, 1, 2].map(|c| b[c].iter().zip(&a[c]).map(|(b, a)| b - a).collect()) };
        let (change, change_again) = (minus(&f2, &f1), minus(&f3, &f2));
        assert!(corrected.correct_last_step(&change).is_none(), "{name}: no step to correct yet");
        for n in 0..3 {
            let before = state_bytes(&corrected);
            corrected.step(&bv, flow_rate, Some(&f1)).unwrap();
            let first: MacVelocity = corrected.vel.clone();
            corrected.correct_last_step(&change).expect("a step to correct").unwrap();
            let info = corrected.correct_last_step(&change_again).expect("a step to correct again").unwrap();
            again.step(&bv, flow_rate, Some(&f1)).unwrap();
            assert!(again.undo_last_step());
            let info_again = again.step(&bv, flow_rate, Some(&f3)).unwrap();
            let u_max = again.vel.iter().map(|c| max_abs(c)).fold(0.0, f64::max);
            let (mut moved, mut off) = (0.0f64, 0.0f64);
            for c in 0..3 {
                for ((a, b), f) in corrected.vel[c].iter().zip(&again.vel[c]).zip(&first[c]) {
                    off = off.max((a - b).abs());
                    moved = moved.max((b - f).abs());
                }
            }
            let p_max = max_abs(&again.pressure);
            let p_off = corrected.pressure.iter().zip(&again.pressure).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            println!("{name}, step {n}: |u| {u_max:.3e}, the change moved it {moved:.3e}, corrected against made again {off:.3e}; pressure {p_off:.3e} of {p_max:.3e}");
            assert!(moved > 1e-3 * u_max, "{name}, step {n}: the force's change must move the state ({moved:e} of {u_max:e})");
            assert!(off <= 1e-12 * u_max, "{name}, step {n}: velocity {off:e} off (|u| {u_max:e})");
            assert!(p_off <= 1e-11 * p_max, "{name}, step {n}: pressure {p_off:e} off (|p| {p_max:e})");
            let forcing_off = (corrected.forcing() - again.forcing()).abs();
            assert!(forcing_off <= 1e-12 * again.forcing().abs().max(1e-30), "{name}, step {n}: forcing {} against {}", corrected.forcing(), again.forcing());
            assert!((info.forcing_change - info_again.forcing_change).abs() <= 1e-12 * info_again.forcing_change.abs().max(1e-30), "{name}: δc");
            assert!(info.max_divergence <= 1e-9 * u_max / 1e-6, "{name}: the corrected state is divergence-free ({:e})", info.max_divergence);
            // Its undo is the step's: the state before it, bit for bit.
            let after = state_bytes(&corrected);
            assert!(corrected.undo_last_step());
            assert_eq!(state_bytes(&corrected), before, "{name}, step {n}: undone after a correction");
            assert!(corrected.correct_last_step(&change).is_none(), "{name}: nothing to correct after an undo");
            corrected.step(&bv, flow_rate, Some(&f1)).unwrap();
            corrected.correct_last_step(&change).unwrap().unwrap();
            corrected.correct_last_step(&change_again).unwrap().unwrap();
            assert_eq!(state_bytes(&corrected), after, "{name}, step {n}: the same corrections again");
        }
        // A correction that fails a check takes the step back.
        let before = state_bytes(&corrected);
        corrected.step(&bv, flow_rate, Some(&f1)).unwrap();
        let huge: MacVelocity = [0, 1, 2].map(|c| change[c].iter().map(|f| 1e12 * f).collect());
        let failed = corrected.correct_last_step(&huge).expect("a step to correct");
        assert!(failed.is_err(), "{name}: a correction far above the stability limit fails its checks");
        assert_eq!(state_bytes(&corrected), before, "{name}: a failed correction leaves the state before the step");
        assert!(!corrected.undo_last_step(), "{name}: and nothing to undo");
        // A viscosity field set after the step: the step is no longer the one to correct.
        corrected.step(&bv, flow_rate, Some(&f1)).unwrap();
        if field {
            let nu = vec![NU; corrected.layout.cells.len()];
            corrected.set_viscosity_field(&nu).unwrap();
            assert!(corrected.correct_last_step(&change).is_none(), "{name}: a new field makes the step uncorrectable");
        }
    }
}

/// `MacLayout::pad` follows the ghost table of the `mac` module docs on every face of every
/// unknown, with the boundary values of each call (the ghost rules are built once per
/// layout, the values are read every pad): the channel's inflow face and mirrored outflow,
/// moving walls' 2g − u, the walls' zero normal velocity, the pressure's mirrors and its
/// p = 0 outflow, the periodic wrap; and the edges and corners the axis-by-axis fill
/// defines from earlier ghosts. Two pads with different values in a row.
#[test]
fn pad_fills_every_ghost_by_its_rule_with_the_values_of_the_call() {
    for kinds in [CHANNEL, PERIODIC_CHANNEL] {
        let ns = solver([6, 5, 4], [6e-6, 5e-6, 4e-6], kinds, 1e-5, TimeScheme::Bdf2);
        let lay = &ns.layout;
        let [nx, ny, nz] = lay.cells.n.map(|n| n as isize);
        let mut rng = Rng(5);
        let vel: MacVelocity = [0, 1, 2].map(|c| rng.vec(lay.component[c].len()));
        let p = rng.vec(lay.cells.len());
        for round in 0..2 {
            let mut bv = BoundaryValues::at_rest(lay);
            for (m, v) in bv.inflow.iter_mut().enumerate() {
                *v = 1.0 + m as f64 + round as f64;
            }
            bv.wall[1][0][0] = 0.3 + round as f64;
            bv.wall[2][1][1] = -0.7 * (1 + round) as f64;
            let mut pads = [0, 1, 2].map(|c| lay.padded_component(c));
            for c in 0..3 {
                lay.pad(Some(c), &vel[c], &bv, &mut pads[c]);
            }
            let mut pp = lay.padded_pressure();
            lay.pad(None, &p, &bv, &mut pp);
            let [u, v, w] = &pads;
            for k in 0..nz {
                for j in 0..ny {
                    match kinds[0] {
                        AxisKind::InflowOutflow => {
                            assert_eq!(u.at([0, j, k]), bv.inflow[(j + ny * k) as usize], "inflow face");
                            assert_eq!(u.at([nx + 1, j, k]), u.at([nx - 1, j, k]), "outflow mirror");
                            assert_eq!(pp.at([-1, j, k]), pp.at([0, j, k]), "pressure mirror at the inflow");
                            assert_eq!(pp.at([nx, j, k]), -pp.at([nx - 1, j, k]), "p = 0 at the outflow face");
                        }
                        _ => {
                            assert_eq!(u.at([-1, j, k]), u.at([nx - 1, j, k]), "periodic wrap");
                            assert_eq!(pp.at([nx, j, k]), pp.at([0, j, k]), "periodic pressure");
                        }
                    }
                }
            }
            for k in 0..nz {
                for i in 0..nx {
                    let i_u = if kinds[0] == AxisKind::InflowOutflow { i + 1 } else { i };
                    assert_eq!(u.at([i_u, -1, k]), 2.0 * bv.wall[1][0][0] - u.at([i_u, 0, k]), "moving wall y = 0");
                    assert_eq!(u.at([i_u, ny, k]), -u.at([i_u, ny - 1, k]), "wall at rest y = L_y");
                    assert_eq!(v.at([i, 0, k]), 0.0, "no penetration");
                    assert_eq!(v.at([i, ny, k]), 0.0, "no penetration");
                    assert_eq!(pp.at([i, -1, k]), pp.at([i, 0, k]), "pressure mirror at a wall");
                }
            }
            for j in 0..ny {
                for i in 0..nx {
                    assert_eq!(v.at([i, j.max(1), nz]), 2.0 * bv.wall[2][1][1] - v.at([i, j.max(1), nz - 1]), "moving wall z = L_z");
                    assert_eq!(w.at([i, j, 0]), 0.0, "no penetration");
                }
            }
            // The other faces: u at the z walls, w at the y walls, the pressure at every
            // wall, v and w at the x ends.
            let x_lo = if kinds[0] == AxisKind::InflowOutflow { 0 } else { -1 };
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..nx {
                        let i_u = if kinds[0] == AxisKind::InflowOutflow { i + 1 } else { i };
                        assert_eq!(u.at([i_u, j, -1]), 2.0 * bv.wall[2][0][0] - u.at([i_u, j, 0]), "u at z = 0");
                        assert_eq!(u.at([i_u, j, nz]), 2.0 * bv.wall[2][1][0] - u.at([i_u, j, nz - 1]), "u at z = L_z");
                        if k >= 1 {
                            assert_eq!(w.at([i, -1, k]), 2.0 * bv.wall[1][0][2] - w.at([i, 0, k]), "w at y = 0");
                        }
                        assert_eq!(pp.at([i, ny, k]), pp.at([i, ny - 1, k]), "pressure mirror at y = L_y");
                        assert_eq!(pp.at([i, j, -1]), pp.at([i, j, 0]), "pressure mirror at z = 0");
                        assert_eq!(pp.at([i, j, nz]), pp.at([i, j, nz - 1]), "pressure mirror at z = L_z");
                    }
                    let (lo, hi) = match kinds[0] {
                        AxisKind::InflowOutflow => ((-1.0, 0), (1.0, nx - 1)),
                        _ => ((1.0, nx - 1), (1.0, 0)),
                    };
                    for (name, comp) in [("v", v), ("w", w)] {
                        let (jj, kk) = if name == "v" { (j.max(1), k) } else { (j, k.max(1)) };
                        assert_eq!(comp.at([-1, jj, kk]), lo.0 * comp.at([lo.1, jj, kk]), "{name} at the low x end");
                        assert_eq!(comp.at([nx, jj, kk]), hi.0 * comp.at([hi.1, jj, kk]), "{name} at the high x end");
                    }
                }
            }
            // Edges and corners, filled axis by axis over the padded extent: the y ghosts
            // beyond the x ends and the z ghosts of the y ghosts.
            for k in 0..nz {
                assert_eq!(u.at([x_lo, -1, k]), 2.0 * bv.wall[1][0][0] - u.at([x_lo, 0, k]), "edge (x end, y = 0)");
            }
            for i in 0..nx {
                let i_u = if kinds[0] == AxisKind::InflowOutflow { i + 1 } else { i };
                assert_eq!(u.at([i_u, -1, -1]), 2.0 * bv.wall[2][0][0] - u.at([i_u, -1, 0]), "edge (y = 0, z = 0)");
                assert_eq!(pp.at([i, -1, -1]), pp.at([i, -1, 0]), "pressure edge (y = 0, z = 0)");
            }
            assert_eq!(u.at([x_lo, -1, -1]), 2.0 * bv.wall[2][0][0] - u.at([x_lo, -1, 0]), "corner");
        }
    }
}

/// How a temporal-order ladder drives the periodic channel besides its body force.
#[derive(Clone, Copy, Debug)]
enum OrderDrive {
    /// The body force alone.
    Force,
    /// And the flow rate q0 sin²(πt/T).
    SmoothFlowRate,
    /// And the flow rate q0 min(2t/T, 1): kinks at t = 0 and T/2, on a step of every ladder.
    RampedFlowRate,
}

/// Differences between successive halvings of Δt at t = T = 20 µs (about the box's viscous
/// time) of the periodic channel (16 × 12 × 10 cells, walls in y and z) from rest, BDF2,
/// driven by the body force sin²(πt/T) f(x) (f with a divergence-free and a gradient
/// part, so the pressure works at the walls) and `drive`; `field`: a sphere of 5ν at the
/// centre (the split of `set_viscosity_field`). Each entry: (max |Δu|, ‖Δu‖₂, max |Δp|)
/// between `steps[i]` and `steps[i + 1]` steps.
fn order_ladder(field: bool, drive: OrderDrive, steps: &[usize]) -> Vec<[f64; 3]> {
    let (lx, ly, lz) = (8e-6, 6e-6, 5e-6);
    let t_end = 20e-6;
    let run = |n_steps: usize| {
        let dt = t_end / n_steps as f64;
        let mut ns = solver([16, 12, 10], [lx, ly, lz], PERIODIC_CHANNEL, dt, TimeScheme::Bdf2);
        if field {
            let nu: Vec<f64> = (0..ns.layout.cells.len())
                .map(|m| {
                    let [i, j, k] = ns.layout.cells.ijk(m);
                    let x = ns.layout.cells.cell_centre(i, j, k);
                    let r2 = (x[0] - 0.5 * lx).powi(2) + (x[1] - 0.5 * ly).powi(2) + (x[2] - 0.5 * lz).powi(2);
                    if r2 < 1.5e-6f64.powi(2) {
                        5.0 * NU
                    } else {
                        NU
                    }
                })
                .collect();
            ns.set_viscosity_field(&nu).unwrap();
        }
        let bv = BoundaryValues::at_rest(&ns.layout);
        let shape: MacVelocity = [0, 1, 2].map(|c| {
            (0..ns.layout.component[c].len())
                .map(|m| {
                    let x = ns.position(c, m);
                    let (sx, sy, sz) = (2.0 * PI * x[0] / lx, 2.0 * PI * x[1] / ly, PI * x[2] / lz);
                    match c {
                        0 => sx.cos() * sy.sin() + sz.sin(),
                        1 => sx.sin() * (0.5 * sz).cos(),
                        _ => sx.sin() * sy.cos() * sz.sin(),
                    }
                })
                .collect()
        });
        let q0 = 1e-3 * ly * lz;
        for n in 1..=n_steps {
            let t = n as f64 * dt;
            let s = (PI * t / t_end).sin().powi(2);
            let force: MacVelocity = [0, 1, 2].map(|c| shape[c].iter().map(|v| 10.0 * s * v).collect());
            let q = match drive {
                OrderDrive::Force => None,
                OrderDrive::SmoothFlowRate => Some(q0 * s),
                OrderDrive::RampedFlowRate => Some(q0 * (2.0 * t / t_end).min(1.0)),
            };
            ns.step(&bv, q, Some(&force)).unwrap();
        }
        (ns.vel.clone(), ns.pressure.clone())
    };
    let runs: Vec<_> = steps.iter().map(|&n| run(n)).collect();
    runs.windows(2)
        .map(|w| {
            let (a, b) = (&w[0], &w[1]);
            let pairs = || (0..3).flat_map(|c| a.0[c].iter().zip(&b.0[c]));
            let u_max = pairs().fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            let u_l2 = pairs().map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
            let p_max = a.1.iter().zip(&b.1).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            [u_max, u_l2, p_max]
        })
        .collect()
}

/// The observed orders log2(d_i / d_{i+1}) of each column of a ladder's differences.
fn ladder_orders(d: &[[f64; 3]]) -> Vec<[f64; 3]> {
    d.windows(2).map(|w| [0, 1, 2].map(|m| (w[0][m] / w[1][m]).log2())).collect()
}

/// The plasma's BDF2 step (rotational pressure correction) is second order in time with a
/// pressure that works at the walls, alone and under a flow-rate constraint, smooth or
/// ramped (kinks on step boundaries): the duct mode and the oscillating Couette flow above
/// have no pressure. Observed orders of max |Δu|, ‖Δu‖₂ and max |Δp| over 160 → 640 steps
/// of T = 20 µs (Δt = 125 → 16 ns): the velocity's within [1.8, 2.3] (theory: 2, with the
/// tolerance of a ladder), the pressure's at least 1.7 (a guard: measured 1.84–3.10, it
/// converges from above). The same with the split of a viscosity field (a sphere of 5ν),
/// force only and ramped flow rate.
#[test]
fn the_step_is_second_order_in_time_with_a_pressure_at_the_walls() {
    for (field, drive) in [
        (false, OrderDrive::Force),
        (false, OrderDrive::SmoothFlowRate),
        (false, OrderDrive::RampedFlowRate),
        (true, OrderDrive::Force),
        (true, OrderDrive::RampedFlowRate),
    ] {
        let d = ladder_orders(&order_ladder(field, drive, &[160, 320, 640, 1280]));
        println!("field {field}, {drive:?}: orders (max |u|, |u|_2, max |p|) {d:.2?}");
        for p in &d {
            assert!((1.8..2.3).contains(&p[0]) && (1.8..2.3).contains(&p[1]), "field {field}, {drive:?}: the velocity's observed order is not 2 ({d:.2?})");
            assert!(p[2] >= 1.7, "field {field}, {drive:?}: the pressure's observed order fell ({d:.2?})");
        }
    }
}

/// The lab: the ladders from 1 µs to 4 ns, printed, including the split under the smooth flow
/// rate, whose orders dip to 0.9–1.5 around Δt ≈ 60–125 ns (ν_ref Δt/h² ≈ 1.5–3) and come
/// back to 1.8–1.9 below 10 ns: the split's pre-asymptotic range
/// (`docs/notes/2026-12-24-step-order.md`).
#[test]
#[ignore = "a lab tool (≈ 10 s)"]
fn the_steps_temporal_order_over_a_long_ladder() {
    let steps = [20, 40, 80, 160, 320, 640, 1280, 2560, 5120];
    for field in [false, true] {
        for drive in [OrderDrive::Force, OrderDrive::SmoothFlowRate, OrderDrive::RampedFlowRate] {
            let d = order_ladder(field, drive, &steps);
            println!("field {field}, {drive:?}");
            for (n, (d, p)) in steps.iter().zip(d.iter().zip(std::iter::once([f64::NAN; 3]).chain(ladder_orders(&d)))) {
                println!("  {n} steps: differences {:.3e} {:.3e} {:.3e}, orders {:.2?}", d[0], d[1], d[2], p);
            }
        }
    }
}
