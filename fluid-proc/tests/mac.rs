//! The MAC channel: projection to round-off, time order of the viscous step on an exact
//! decaying mode, and the flow-rate-driven channel reaching the duct profile.

use fluid_proc::mac::{ChannelGrids, Projection, StokesChannel, TimeScheme};
use fluid_proc::Grid;

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

#[test]
fn projection_makes_a_random_field_divergence_free_to_round_off() {
    let grids = ChannelGrids::new(Grid::new([12, 10, 8], [0.5e-6, 0.4e-6, 0.45e-6]).unwrap()).unwrap();
    let mut vel = grids.zero_velocity();
    let mut seed = 7;
    for x in vel.u.iter_mut().chain(vel.v.iter_mut()).chain(vel.w.iter_mut()) {
        *x = 1e-3 * lcg(&mut seed);
    }
    let mut p = Projection::new(grids.clone()).unwrap();
    let before = p.project(&mut vel);
    let after = p.max_divergence(&vel);
    println!("max |div| {before:.3e} -> {after:.3e} 1/s");
    assert!(before > 1e2, "the random field must start far from divergence-free");
    assert!(after < 1e-12 * before, "divergence after projection {after:e} vs {before:e}");
    // Projecting again changes nothing (a projection is idempotent).
    let copy = vel.clone();
    p.project(&mut vel);
    let change = vel.u.iter().zip(&copy.u).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(change < 1e-15, "second projection moved u by {change:e}");
}

/// The discrete duct mode u = sin(πy/L_y) sin(πz/L_z) sampled at the u points is an exact
/// eigenvector of the discrete Laplacian with eigenvalue λ_h, so the semi-discrete solution
/// is u₀ e^(−νλ_h t): the error of a run is purely the time discretisation's.
fn decaying_mode_error(scheme: TimeScheme, steps: u64) -> f64 {
    let (ny, nz) = (12, 10);
    let (ly, lz) = (12e-6, 10e-6);
    let (hy, hz) = (ly / ny as f64, lz / nz as f64);
    let nu = 1.2e-6;
    let lambda = (2.0 - 2.0 * (std::f64::consts::PI / ny as f64).cos()) / (hy * hy)
        + (2.0 - 2.0 * (std::f64::consts::PI / nz as f64).cos()) / (hz * hz);
    let t_end = 2.0 / (nu * lambda); // two e-folds
    let dt = t_end / steps as f64;
    let mut ch = StokesChannel::new(Grid::new([4, ny, nz], [1e-6, hy, hz]).unwrap(), nu, dt, scheme).unwrap();
    let g = ch.grids.u.clone();
    let mode = |j: usize, k: usize| {
        (std::f64::consts::PI * (j as f64 + 0.5) / ny as f64).sin() * (std::f64::consts::PI * (k as f64 + 0.5) / nz as f64).sin()
    };
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..4 {
                ch.vel.u[g.idx(i, j, k)] = 1e-3 * mode(j, k);
            }
        }
    }
    for _ in 0..steps {
        ch.step(None);
    }
    let exact = 1e-3 * (-nu * lambda * t_end).exp();
    let mut err = 0.0f64;
    for k in 0..nz {
        for j in 0..ny {
            err = err.max((ch.vel.u[g.idx(1, j, k)] - exact * mode(j, k)).abs());
        }
    }
    assert!(ch.max_divergence() < 1e-9, "the mode must stay divergence-free");
    err / exact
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
fn flow_rate_driven_channel_meets_the_flow_rate_and_reaches_the_duct_profile() {
    let (ny, nz) = (48, 40);
    let (ly, lz) = (12e-6, 10e-6);
    let nu = 1.2e-6;
    let u_mean = 1e-3;
    let q = u_mean * ly * lz;
    // Viscous time L²/ν ≈ 83 µs: 40 steps of 10 µs with BDF2 settle to the steady profile.
    let mut ch = StokesChannel::new(Grid::new([2, ny, nz], [1e-6, ly / ny as f64, lz / nz as f64]).unwrap(), nu, 1e-5, TimeScheme::Bdf2).unwrap();
    for _ in 0..60 {
        ch.step(Some(q));
        let qn = ch.grids.flow_rate(&ch.vel);
        assert!((qn / q - 1.0).abs() < 1e-12, "flow rate {qn:e} vs {q:e}");
    }
    let u_max = ch.vel.u.iter().cloned().fold(0.0, f64::max);
    let ratio = u_max / u_mean;
    println!("u_max/u_mean = {ratio:.5} on 48 x 40 (series value 2.0886; grid value 2.0835)");
    // The fully developed profile on this grid is that of the exact 2-D solve: 2.08353 (fluid-proc duct test).
    assert!((ratio - 2.08353).abs() < 2e-4, "u_max/u_mean = {ratio}");
    assert!(ch.max_divergence() < 1e-9);
}
