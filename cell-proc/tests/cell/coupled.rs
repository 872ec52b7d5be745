//! The coupled membrane (SI markers): forces are −∇E in SI, a rigid translation changes no
//! force, an overdamped relaxation with velocity ∝ force restores the rest shape with a
//! falling energy, a velocity that tears the membrane is refused with the state kept, and
//! the volume projection puts back onto V0 what a dilation adds.

use crate::common;

use cell_proc::coupled::CoupledMembrane;
use cell_proc::model::CellModel;

fn membrane() -> CoupledMembrane {
    let mut s = common::scene("stretch/nv500.toml", &["cell.cytosol.enabled=false"]);
    s.stretch = None;
    CoupledMembrane::new(CellModel::from_scene(&s).unwrap(), [20e-6, 6e-6, 5e-6], 0.05).unwrap()
}

/// The rest shape stretched by 4 % along x and squeezed across (volume-preserving).
fn stretched(m: &CoupledMembrane) -> Vec<[f64; 3]> {
    let c = m.summary().centroid_m;
    let s = 1.0 / 1.04f64.sqrt();
    m.positions_m().iter().map(|p| [c[0] + 1.04 * (p[0] - c[0]), c[1] + s * (p[1] - c[1]), c[2] + s * (p[2] - c[2])]).collect()
}

#[test]
fn forces_are_minus_the_energy_gradient_in_si() {
    let mut m = membrane();
    let x = stretched(&m);
    m.set_positions_m(&x);
    let (f, _) = m.forces_n();
    let f_max = f.iter().flat_map(|v| v.iter()).fold(0.0f64, |a, b| a.max(b.abs()));
    let eps = 1e-11; // m, about 1e-5 of an edge
    let mut worst = 0.0f64;
    for &(i, a) in &[(0usize, 0usize), (17, 1), (123, 2), (321, 0), (499, 1)] {
        let mut xp = x.clone();
        xp[i][a] += eps;
        m.set_positions_m(&xp);
        let ep = m.forces_n().1;
        xp[i][a] -= 2.0 * eps;
        m.set_positions_m(&xp);
        let em = m.forces_n().1;
        let fd = -(ep - em) / (2.0 * eps);
        worst = worst.max((fd - f[i][a]).abs() / f_max);
    }
    println!("max |F + dE/dx| / max|F| = {worst:.2e} (max |F| = {f_max:.3e} N)");
    assert!(f_max > 1e-13 && worst < 1e-5, "SI force vs energy gradient: {worst:e}");
}

#[test]
fn a_rigid_translation_moves_the_centroid_and_changes_no_force() {
    let mut m = membrane();
    let x = stretched(&m);
    m.set_positions_m(&x);
    let (f0, e0) = m.forces_n();
    let c0 = m.summary().centroid_m;
    let u = [1e-3, -2e-4, 5e-5];
    m.advance(&vec![u; m.marker_count()], 1e-4).unwrap();
    let (f1, e1) = m.forces_n();
    let c1 = m.summary().centroid_m;
    for a in 0..3 {
        assert!((c1[a] - c0[a] - u[a] * 1e-4).abs() < 1e-15, "centroid moved {:e} along {a}", c1[a] - c0[a]);
    }
    let scale = f0.iter().flat_map(|v| v.iter()).fold(0.0f64, |a, b| a.max(b.abs()));
    // The membrane viscosity sees zero relative velocity in a translation: only round-off.
    let diff = f0.iter().zip(&f1).flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs())).fold(0.0, f64::max);
    assert!(diff < 1e-9 * scale && ((e1 - e0) / e0).abs() < 1e-9, "translation changed forces by {diff:e} N");
}

#[test]
fn overdamped_relaxation_restores_the_rest_shape_with_a_falling_energy() {
    let mut m = membrane();
    let e_rest = m.forces_n().1; // stress-free springs still store WLC–POW energy at l0
    m.set_positions_m(&stretched(&m));
    let (f, e_start) = m.forces_n();
    let f_max = f.iter().flat_map(|v| v.iter()).fold(0.0f64, |a, b| a.max(b.abs()));
    // Local drag ζ: the first step moves no vertex more than 1 nm (0.2 % of an edge).
    let dt = 1e-5;
    let zeta = f_max * dt / 1e-9;
    let mut e_prev = e_start;
    for n in 0..3000 {
        let (f, e) = m.forces_n();
        assert!(e <= e_prev * (1.0 + 1e-9), "energy rose at step {n}: {e_prev:e} -> {e:e} J");
        e_prev = e;
        let v: Vec<[f64; 3]> = f.iter().map(|f| [f[0] / zeta, f[1] / zeta, f[2] / zeta]).collect();
        m.advance(&v, dt).unwrap();
    }
    let s = m.summary();
    let (excess_start, excess_end) = (e_start - e_rest, e_prev - e_rest);
    println!("elastic energy above rest {excess_start:.3e} J -> {excess_end:.3e} J; area error {:.2e}, volume error {:.2e}", s.area_rel_err, s.volume_rel_err);
    assert!(excess_end < 0.05 * excess_start, "the excess energy only fell to {:.3} of the start", excess_end / excess_start);
    assert!(s.area_rel_err.abs() < 1e-3 && s.volume_rel_err.abs() < 2e-3);
}

#[test]
fn a_velocity_that_tears_the_membrane_is_refused_and_the_state_kept() {
    let mut m = membrane();
    let before = m.positions_m();
    // Every other vertex thrown 5 µm along x in 1 µs: edges far beyond l_max.
    let v: Vec<[f64; 3]> = (0..m.marker_count()).map(|i| if i % 2 == 0 { [5.0, 0.0, 0.0] } else { [0.0; 3] }).collect();
    let e = m.advance(&v, 1e-6).unwrap_err();
    println!("{e}");
    assert_eq!(m.positions_m(), before);
    // The failure is placed at the first vertex it names, in the state kept.
    let named = match e {
        cell_proc::solver::Instability::EdgeAtMaxLength { i, .. } | cell_proc::solver::Instability::StepTooLarge { index: i, .. } => i,
        cell_proc::solver::Instability::InvertedTriangle { vertices, .. } => vertices[1],
        other => panic!("unexpected check {other}"),
    };
    assert_eq!(m.place_m(&e), Some(before[named]));
}

#[test]
fn the_stable_step_estimate_follows_numerics() {
    let m = membrane();
    let s = m.stable_step_s(1.2e-3, 1.0, 0.5);
    println!("{s:?}");
    // Nv = 500 on a 7.82 µm cell: Δs ≈ 0.56 µm; the area penalty binds (K ≫ G_s).
    assert!(s.mean_edge_m > 0.45e-6 && s.mean_edge_m < 0.65e-6, "Δs = {:e}", s.mean_edge_m);
    assert!(s.area_s < s.shear_s && s.step_s == 0.5 * s.area_s.min(s.bending_s));
    // The shear limit scales as 2μ(1+λ)Δs/(πG_s) with G_s = 6.3 µN/m (the scene's μ0).
    let shear = 2.0 * 1.2e-3 * 2.0 * s.mean_edge_m / (std::f64::consts::PI * 6.3e-6);
    assert!((s.shear_s / shear - 1.0).abs() < 1e-9);
}

/// The semi-implicit membrane viscosity (central form): a uniform velocity passes unchanged
/// (no relative motion), and so does a rigid rotation; a random velocity field U is smoothed (V ≠ U, the relative motion damped) but,
/// held fixed at fixed positions (Δt = 0), the lagged iteration converges to V = U — the
/// split is consistent, the fluid's velocity is recovered at a steady state — while the
/// force the fluid sees, F(V) − F(0), is the dissipative −K V of the cell solver: it does no
/// work against V (−Vᵀ K V ≤ 0) and sums to zero (internal pair forces).
#[test]
fn membrane_viscosity_smooths_relative_motion_and_is_consistent_at_a_fixed_point() {
    let mut m = membrane();
    let h = 0.4e-6;
    let mobility = 1.0 / (6.0 * std::f64::consts::PI * 1.2e-3 * h);
    m.enable_membrane_viscosity(mobility);
    assert!(m.has_membrane_viscosity());
    let stiffness = m.viscous_stiffness();
    println!("m K_max = {stiffness:.2}");
    assert!(stiffness > 1.0 && stiffness < 100.0, "{stiffness}");
    let n = m.marker_count();
    // A uniform velocity: unchanged, and no viscous force.
    let (f0, _) = m.forces_n();
    let x0 = m.positions_m();
    let u = [1e-3, -2e-4, 5e-5];
    m.advance(&vec![u; n], 1e-6).unwrap();
    let moved = m.positions_m();
    let worst = moved.iter().zip(&x0).map(|(a, b)| (0..3).map(|k| (a[k] - b[k] - u[k] * 1e-6).abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
    assert!(worst < 1e-18, "a uniform velocity was altered: {worst:e} m");
    // A rigid rotation about the centroid: unchanged too (the central form's invariance).
    let c = m.summary().centroid_m;
    let w = [300.0, -150.0, 80.0]; // rad/s
    let rotation: Vec<[f64; 3]> = m
        .positions_m()
        .iter()
        .map(|p| {
            let r = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
            [w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0]]
        })
        .collect();
    m.advance(&rotation, 0.0).unwrap();
    let to_si = m.solver().model.units.length_m / m.solver().model.units.time_s;
    let off = m.solver().state.v[..n].iter().zip(&rotation).map(|(v, u)| (0..3).map(|k| (v[k] * to_si - u[k]).abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
    let scale = rotation.iter().flat_map(|u| u.iter()).fold(0.0f64, |a, b| a.max(b.abs()));
    assert!(off < 1e-10 * scale, "a rigid rotation was damped: {off:e} of {scale:e} m/s");
    // A random field at fixed positions (Δt = 0): V relaxes to U.
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-3
    };
    let field: Vec<[f64; 3]> = (0..n).map(|_| [rnd(), rnd(), rnd()]).collect();
    let mut differences = Vec::new();
    for _ in 0..800 {
        m.advance(&field, 0.0).unwrap();
        let v = &m.solver().state.v;
        let to_si = m.solver().model.units.length_m / m.solver().model.units.time_s;
        let d = v[..n].iter().zip(&field).map(|(v, u)| (0..3).map(|k| (v[k] * to_si - u[k]).powi(2)).sum::<f64>()).sum::<f64>().sqrt();
        differences.push(d);
    }
    let norm_u = field.iter().map(|u| u.iter().map(|x| x * x).sum::<f64>()).sum::<f64>().sqrt();
    println!(
        "|V − U|/|U| after 1, 10, 100, 800 lagged steps: {:.2e} {:.2e} {:.2e} {:.2e}",
        differences[0] / norm_u,
        differences[9] / norm_u,
        differences[99] / norm_u,
        differences[799] / norm_u
    );
    assert!(differences[0] > 0.1 * norm_u, "the first step should damp the relative motion");
    assert!(differences[799] < 1e-9 * norm_u, "the split does not converge to U: {:e}", differences[799] / norm_u);
    // Monotone up to the viscous solve's tolerance: each lagged step is V − U ← P A (V − U)
    // with A = (I + mK)⁻¹mK a contraction and P the orthogonal removal of the volume flux.
    let worst = differences.windows(2).map(|w| w[1] / w[0] - 1.0).fold(f64::NEG_INFINITY, f64::max);
    assert!(worst < 1e-6, "monotone convergence: a step grew |V − U| by {worst:e}");
    // The viscous force of V: internal (sums to zero) and dissipative.
    let (f1, _) = m.forces_n();
    let fv: Vec<[f64; 3]> = f1.iter().zip(&f0).map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]]).collect();
    let net: [f64; 3] = [0, 1, 2].map(|k| fv.iter().map(|f| f[k]).sum::<f64>());
    let scale = fv.iter().map(|f| f.iter().map(|x| x.abs()).sum::<f64>()).sum::<f64>();
    assert!(scale > 0.0 && net.iter().all(|x| x.abs() < 1e-12 * scale), "net viscous force {net:?}");
    let power: f64 = fv.iter().zip(&field).map(|(f, u)| f[0] * u[0] + f[1] * u[1] + f[2] * u[2]).sum();
    assert!(power < 0.0, "the viscous force must dissipate: power {power:e} W");
    assert!(m.max_viscous_iterations() > 0 && m.max_viscous_iterations() < 100, "{}", m.max_viscous_iterations());
}

/// The coupled membrane's thermal noise (`coupling.thermal_noise = "membrane"`): the force
/// with noise minus the one without is the random pair force F^R_ij = √(2k_BT γ^C/Δt) ξ_ij ê_ij
/// of the central membrane viscosity. It sums to zero with no torque (internal, central).
/// Its mean square per vertex is the fluctuation–dissipation value Σ_edges 2k_BT γ^C/Δt,
/// within 3 % over 20 steps × 2 994 edges (sampling error ≈ 0.5 %). It is the same for the
/// same seed and step, and differs for another seed.
#[test]
fn the_membrane_random_force_has_the_fluctuation_dissipation_variance_and_is_reproducible() {
    let build = |seed: &str| {
        let mut s = common::scene("stretch/nv500.toml", &["cell.cytosol.enabled=false", seed]);
        s.stretch = None;
        let mut m = CoupledMembrane::new(CellModel::from_scene(&s).unwrap(), [20e-6, 6e-6, 5e-6], 0.05).unwrap();
        m.enable_membrane_viscosity(1.0 / (6.0 * std::f64::consts::PI * 1.2e-3 * 0.4e-6));
        m.set_step_s(2e-6);
        m
    };
    let (mut quiet, mut noisy, mut other) = (build("run.seed=1"), build("run.seed=1"), build("run.seed=2"));
    assert!(!quiet.has_thermal_noise());
    assert!(noisy.enable_thermal_noise() && other.enable_thermal_noise() && noisy.has_thermal_noise());
    let model = &noisy.solver().model;
    let (kbt, dt, force_n) = (model.membrane.kbt, model.dt, model.units.force_n);
    let gamma_c = 4.0 * model.membrane.eta_m / 3f64.sqrt();
    let edges = model.mesh.edges.len();
    let expected = 2.0 * edges as f64 * 2.0 * kbt * gamma_c / dt * force_n * force_n;
    let still = vec![[0.0; 3]; noisy.marker_count()];
    let (mut sum_sq, steps) = (0.0, 20);
    for _ in 0..steps {
        let random: Vec<[f64; 3]> = noisy.forces_n().0.iter().zip(quiet.forces_n().0).map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]]).collect();
        let again = noisy.forces_n().0;
        assert_eq!(again, noisy.forces_n().0, "the same step draws the same noise");
        assert_ne!(again, other.forces_n().0, "another seed draws other noise");
        let x = noisy.positions_m();
        let (mut total, mut torque) = ([0.0f64; 3], [0.0f64; 3]);
        for (f, p) in random.iter().zip(&x) {
            for k in 0..3 {
                total[k] += f[k];
            }
            let t = [p[1] * f[2] - p[2] * f[1], p[2] * f[0] - p[0] * f[2], p[0] * f[1] - p[1] * f[0]];
            for k in 0..3 {
                torque[k] += t[k];
            }
        }
        let scale = (expected / noisy.marker_count() as f64).sqrt();
        assert!(total.iter().all(|t| t.abs() < 1e-9 * scale), "net random force {total:?}");
        assert!(torque.iter().all(|t| t.abs() < 1e-9 * scale * 1e-5), "net random torque {torque:?}");
        sum_sq += random.iter().map(|f| f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sum::<f64>();
        for m in [&mut noisy, &mut quiet, &mut other] {
            m.advance(&still, 2e-6).unwrap();
        }
    }
    let ratio = sum_sq / steps as f64 / expected;
    println!("mean square random force / fluctuation-dissipation value = {ratio:.4}");
    assert!((ratio - 1.0).abs() < 0.03, "ratio {ratio}");
}

/// The iterated exchanges of the implicit membrane viscosity (`coupling.viscous_exchanges`)
/// against a point "plasma" U = μ F of a known mobility μ: the Anderson-accelerated
/// iteration of [`CoupledMembrane::viscous_trial`] reaches the implicit step's fixed point
/// V = μ (F_el − K V) to 1e-6, checked by the force of the accepted V itself, for μ below
/// the local mobility m, above it, and 20 m (where the plain iteration's error factor per
/// mode of K, −(μ − m)k/(1 + mk), exceeds 1 in size for m k > 1/18: it would diverge).
#[test]
fn iterated_exchanges_reach_the_implicit_fixed_point_of_a_known_mobility() {
    for factor in [0.5, 3.0, 20.0] {
        let mut m = membrane();
        let x = stretched(&m);
        m.set_positions_m(&x);
        let local = 1.0 / (6.0 * std::f64::consts::PI * 1.2e-3 * 0.4e-6);
        m.enable_membrane_viscosity(local);
        let tolerance = 1e-9;
        m.set_viscous_exchanges(cell_proc::coupled::ViscousExchanges { max: 200, tolerance });
        let mu = factor * local;
        let plasma = |f: &[[f64; 3]]| f.iter().map(|f| f.map(|c| mu * c)).collect::<Vec<[f64; 3]>>();
        let mut changes = Vec::new();
        let u = loop {
            let (f, _) = m.forces_n();
            let u = plasma(&f);
            let change = m.viscous_trial(&u).unwrap();
            changes.push(change);
            if change <= tolerance || changes.len() == 200 {
                break u;
            }
            assert!(m.retry_viscous_trial());
        };
        println!("mu = {factor} m: {} exchanges, last change {:.1e}", changes.len(), changes.last().unwrap());
        assert!(*changes.last().unwrap() <= tolerance, "mu = {factor} m: not converged in 200 exchanges: {changes:?}");
        // Accept it without moving (Δt = 0): the accepted V is the lag of the next force.
        m.advance(&u, 0.0).unwrap();
        let to_si = m.solver().model.units.length_m / m.solver().model.units.time_s;
        let v: Vec<[f64; 3]> = m.solver().state.v[..m.marker_count()].iter().map(|v| [v[0] * to_si, v[1] * to_si, v[2] * to_si]).collect();
        let (f, _) = m.forces_n();
        let again = plasma(&f);
        let norm = |a: &[[f64; 3]]| a.iter().flat_map(|v| v.iter()).map(|c| c * c).sum::<f64>().sqrt();
        let diff: Vec<[f64; 3]> = again.iter().zip(&v).map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]]).collect();
        let off = norm(&diff) / norm(&v);
        assert!(off < 1e-6, "mu = {factor} m: V differs from mu F(V) by {off:e}");
    }
}

/// With the BDF2 markers the next step's force and kernels sit at 2Xⁿ⁺¹ − Xⁿ, so a step is
/// refused when that extrapolation fails the checks, although Xⁿ⁺¹ itself passes them.
#[test]
fn the_bdf2_markers_refuse_a_step_whose_extrapolation_fails_the_checks() {
    let dt = 1e-6;
    let pattern: Vec<[f64; 3]> = (0..membrane().marker_count()).map(|i| if i % 2 == 0 { [1.0, 0.0, 0.0] } else { [0.0; 3] }).collect();
    let velocity = |displacement: f64, over: f64| -> Vec<[f64; 3]> { pattern.iter().map(|p| [p[0] * displacement / over, 0.0, 0.0]).collect() };
    // The largest displacement an Euler step accepts, by bisection.
    let (mut ok, mut bad) = (0.0, 5e-6);
    for _ in 0..40 {
        let mid = 0.5 * (ok + bad);
        if membrane().advance(&velocity(mid, dt), dt).is_ok() {
            ok = mid;
        } else {
            bad = mid;
        }
    }
    let displacement = 0.75 * ok;
    let mut m = membrane();
    m.set_step_s(dt);
    m.set_marker_scheme(cell_proc::coupled::MarkerScheme::Bdf2).unwrap();
    m.advance(&velocity(0.0, dt), dt).unwrap(); // step 0: Euler, at rest
    let kept = m.positions_m();
    // Step 1: Xⁿ⁺¹ = Xⁿ + (2Δt/3) V moves by 0.75 of the limit; its extrapolation by 1.5.
    let e = m.advance(&velocity(displacement, 2.0 * dt / 3.0), dt).unwrap_err();
    println!("{e} (limit {ok:e} m)");
    assert_eq!(m.positions_m(), kept, "the state before the step is kept");
    let mut euler = membrane();
    euler.advance(&velocity(0.0, dt), dt).unwrap();
    assert!(euler.advance(&velocity(displacement, dt), dt).is_ok(), "the same X_{{n+1}} passes without the extrapolation");
}

/// The volume projection (`coupling.volume_correction = "projection"`). Under a uniform
/// dilation u = a (x − c) an Euler marker step scales the membrane about its centroid by
/// s = 1 + a Δt, so without the projection V/V0 = s^(3n) after n steps, exactly. With it,
/// each step ends on V0 (to the projection's second-order rest, ~(3aΔt)²), the tally
/// reports the s³ − 1 it removed per step (relative to V0), and every vertex has moved from
/// the scaled position along the volume gradient there, the smallest move that restores V.
#[test]
fn the_volume_projection_puts_back_what_a_dilation_adds() {
    use cell_proc::forces::area_volume::volume_gradients;
    use nalgebra::Vector3;

    let (a, dt, n) = (0.01, 1e-4, 50); // a Δt = 1e-6: 3e-6 of V0 a step
    let mut free = membrane();
    let mut projected = membrane();
    projected.enable_volume_projection();
    let c = free.summary().centroid_m;
    let dilation = |m: &CoupledMembrane| m.positions_m().iter().map(|p| [a * (p[0] - c[0]), a * (p[1] - c[1]), a * (p[2] - c[2])]).collect::<Vec<_>>();

    // One step from the same state: the projected positions lie on the scaled ones plus λ ∂V/∂x.
    let u = dilation(&free);
    free.advance(&u, dt).unwrap();
    projected.advance(&u, dt).unwrap();
    let scaled: Vec<Vector3<f64>> = free.positions_m().iter().map(|p| Vector3::from(*p)).collect();
    let mut grad = vec![Vector3::zeros(); scaled.len()];
    for t in free.triangles() {
        for (k, g) in t.iter().zip(volume_gradients(&scaled[t[0]], &scaled[t[1]], &scaled[t[2]])) {
            grad[*k] += g;
        }
    }
    let moves: Vec<Vector3<f64>> = projected.positions_m().iter().zip(&scaled).map(|(p, s)| Vector3::from(*p) - s).collect();
    let lambda = moves.iter().zip(&grad).map(|(d, g)| d.dot(g)).sum::<f64>() / grad.iter().map(|g| g.norm_squared()).sum::<f64>();
    let off_gradient = moves.iter().zip(&grad).map(|(d, g)| (d - lambda * g).norm()).fold(0.0f64, f64::max);
    let largest_move = moves.iter().map(|d| d.norm()).fold(0.0f64, f64::max);
    println!("one step: largest move {largest_move:.3e} m, off the volume gradient {off_gradient:.3e} m");
    assert!(lambda < 0.0 && largest_move > 1e-13, "the projection shrinks a dilated membrane: λ = {lambda:e}, move {largest_move:e} m");
    assert!(off_gradient < 1e-6 * largest_move, "moved off the volume gradient by {off_gradient:e} m of {largest_move:e} m");

    for _ in 1..n {
        let u = dilation(&free);
        free.advance(&u, dt).unwrap();
        let u = dilation(&projected);
        projected.advance(&u, dt).unwrap();
    }
    let s3 = (1.0 + a * dt).powi(3);
    let expected_growth = s3.powi(n) - 1.0;
    let free_err = free.summary().volume_rel_err;
    let kept = projected.summary().volume_rel_err;
    let (total, largest) = projected.volume_corrected();
    println!("after {n} steps: free (V-V0)/V0 = {free_err:.6e} (analytic {expected_growth:.6e}); projected {kept:.2e}; removed {total:.6e} in all, {largest:.6e} at most (analytic {:.6e} a step)", s3 - 1.0);
    assert!((free_err - expected_growth).abs() < 1e-9 * expected_growth, "unprojected growth {free_err:e} against s^3n - 1 = {expected_growth:e}");
    assert!(kept.abs() < 1e-9, "projected volume error {kept:e} (the free one {free_err:e})");
    assert!((total - n as f64 * (s3 - 1.0)).abs() < 1e-6 * total, "removed {total:e} against {n} x (s^3 - 1) = {:e}", n as f64 * (s3 - 1.0));
    assert!((largest - (s3 - 1.0)).abs() < 1e-6 * (s3 - 1.0), "largest per step {largest:e} against s^3 - 1 = {:e}", s3 - 1.0);
}
