//! The DPD cytosol inside the coupled membrane: the momentum it exchanges with the markers
//! balances exactly, it follows a translating and a rotating membrane within its
//! relaxation time, and the power a straining membrane spends on it gives back the
//! viscosity it was built for.

use crate::common;

use cell_proc::coupled::CoupledMembrane;
use cell_proc::geometry::Vec3;
use cell_proc::model::CellModel;

/// Viscous relaxation time of the test cytosol (s).
const T_NU: f64 = 2e-4;
/// Coupled step (s).
const DT: f64 = 5e-6;

/// The Nv = 500 cell with its 300-particle, 6 mPa s cytosol of relaxation time `t_nu_s`.
fn cell(t_nu_s: f64) -> CoupledMembrane {
    let mut s = common::scene("stretch/nv500.toml", &[]);
    s.stretch = None;
    let mut model = CellModel::from_scene(&s).unwrap();
    let cy = model.cytosol.take().unwrap();
    let m = cy.mass_for_relaxation_time(t_nu_s / model.units.time_s, model.membrane.v0);
    model.cytosol = Some(cy.with_particle_mass(m).unwrap());
    CoupledMembrane::new(model, [20e-6, 6e-6, 5e-6], 0.05).unwrap()
}

/// SI factors of the cell's model units: (momentum kg m/s, force N, velocity m/s).
fn si(c: &CoupledMembrane) -> (f64, f64, f64) {
    let u = c.solver().model.units;
    (u.mass_kg * u.length_m / u.time_s, u.force_n, u.length_m / u.time_s)
}

/// Moves the markers with `velocity(x_m)` (SI) for `steps` coupled steps; after each step
/// `each(cell, reaction_n)` sees the reaction the cytosol put on the markers (N).
fn drive(c: &mut CoupledMembrane, steps: usize, velocity: impl Fn(&[f64; 3]) -> [f64; 3], mut each: impl FnMut(&CoupledMembrane, &[Vec3])) {
    let (_, force, _) = si(c);
    for _ in 0..steps {
        let u: Vec<[f64; 3]> = c.positions_m().iter().map(&velocity).collect();
        c.advance(&u, DT).unwrap();
        let r: Vec<Vec3> = c.cytosol().unwrap().reaction().iter().map(|r| r * force).collect();
        each(c, &r);
    }
}

#[test]
fn the_coupled_mass_and_sub_steps_follow_the_relaxation_time() {
    let (a, b) = (cell(1e-4), cell(1e-3));
    let (ca, cb) = (a.cytosol().unwrap(), b.cytosol().unwrap());
    let units = a.solver().model.units;
    let v0 = a.solver().model.membrane.v0 * units.length_m.powi(3);
    let r = (3.0 * v0 / (4.0 * std::f64::consts::PI)).cbrt();
    let rho = ca.params.dpd.mass * units.mass_kg * ca.params.particles as f64 / v0;
    println!(
        "t_nu 0.1 ms: rho_eff {rho:.3e} kg/m^3, {} sub-steps per {DT:e} s; 1 ms: {}",
        ca.substeps_for(DT / units.time_s),
        cb.substeps_for(DT / units.time_s)
    );
    assert!((rho * r * r / 6e-3 / 1e-4 - 1.0).abs() < 1e-12, "t_nu = rho R^2/mu");
    // 10× the relaxation time is 10× the mass, and γ barely moves for the same viscosity
    // (dissipative regime: the kinetic part grows with the mass).
    assert!((cb.params.dpd.mass / ca.params.dpd.mass - 10.0).abs() < 1e-9, "mass ratio");
    let dg = cb.params.dpd.gamma / ca.params.dpd.gamma - 1.0;
    assert!(dg.abs() < 1e-3 && dg != 0.0, "gamma changed by {dg:e}");
    assert!(
        (cb.params.membrane_dpd.gamma / cb.params.dpd.gamma - ca.params.membrane_dpd.gamma / ca.params.dpd.gamma).abs() < 1e-12,
        "wall/bulk friction ratio kept"
    );
    let ratio = ca.substeps_for(DT / units.time_s) as f64 / cb.substeps_for(DT / units.time_s) as f64;
    assert!((ratio - 10.0).abs() < 1.0, "sub-steps scale as 1/t_nu: {ratio}");
}

#[test]
fn momentum_exchange_is_exact_and_the_cytosol_follows_a_translating_membrane() {
    let mut c = cell(T_NU);
    let (p_si, _, v_si) = si(&c);
    let u = [1e-3, 0.0, 0.0];
    let mut p_prev = c.cytosol().unwrap().momentum() * p_si;
    let mut worst = 0.0f64;
    let mut scale = 0.0f64;
    drive(
        &mut c,
        (6.0 * T_NU / DT) as usize,
        |_| u,
        |c, r| {
            let p = c.cytosol().unwrap().momentum() * p_si;
            let given = -r.iter().sum::<Vec3>() * DT;
            worst = worst.max((p - p_prev - given).norm());
            scale = scale.max(r.iter().map(|r| r.norm()).sum::<f64>() * DT);
            p_prev = p;
        },
    );
    let cy = c.cytosol().unwrap();
    let mean = cy.velocities().iter().sum::<Vec3>() / cy.velocities().len() as f64 * v_si;
    println!("momentum balance {:.2e} of the exchanged; mean velocity after 6 t_nu {:.4e} m/s; collisions {}", worst / scale, mean.x, cy.counters.collisions);
    assert!(worst < 1e-12 * scale, "momentum not exchanged exactly: {worst:e} against {scale:e}");
    assert!((mean.x / u[0] - 1.0).abs() < 0.05 && mean.yz().norm() < 0.05 * u[0], "cytosol velocity {mean:?}");
}

#[test]
fn the_cytosol_spins_up_with_a_rotating_membrane() {
    let mut c = cell(T_NU);
    let (p_si, _, _) = si(&c);
    let l = c.solver().model.units.length_m;
    let o = c.summary().centroid_m;
    let omega = 200.0; // rad/s about z
    let rotation = move |x: &[f64; 3]| [-omega * (x[1] - o[1]), omega * (x[0] - o[0]), 0.0];
    // L_z/(I ω) averaged over t_ν = 3..6 (an instant carries ≈ 4 % of thermal noise).
    let (warm, window) = ((3.0 * T_NU / DT) as usize, (3.0 * T_NU / DT) as usize);
    let (mut k, mut sum) = (0, 0.0);
    drive(&mut c, warm + window, rotation, |c, _| {
        k += 1;
        if k > warm {
            let cy = c.cytosol().unwrap();
            // The rotation axis through the centroid, in the model frame (a rigid rotation keeps it).
            let om = cell_proc::geometry::centroid(c.solver().state.membrane());
            let lz = cy.angular_momentum(&om).z * p_si * l;
            let inertia: f64 =
                cy.positions().iter().map(|x| (x - om).xy().norm_squared()).sum::<f64>() * cy.params.dpd.mass * c.solver().model.units.mass_kg * l * l;
            sum += lz / (inertia * omega);
        }
    });
    let ratio = sum / window as f64;
    println!("L_z / (I omega) over 3-6 t_nu = {ratio:.4}");
    assert!((ratio - 1.0).abs() < 0.05, "cytosol not in rigid rotation: {ratio}");
}

#[test]
fn a_straining_membrane_spends_the_power_of_the_target_viscosity() {
    // Boundary velocity E·x is matched inside any shape by the linear Stokes flow u = E·x,
    // whose dissipation is 2 μ E:E V: the power the markers spend on the cytosol measures
    // the viscosity it shows the membrane.
    let mut c = cell(T_NU);
    let rate = 100.0; // 1/s, planar strain E = rate diag(1, −1, 0): E:E = 2 rate²
    let o = c.summary().centroid_m;
    let strain = move |x: &[f64; 3]| [rate * (x[0] - o[0]), -rate * (x[1] - o[1]), 0.0];
    let (warm, window) = ((3.0 * T_NU / DT) as usize, (6.0 * T_NU / DT) as usize);
    let mut k = 0;
    let (mut work, mut volume) = (0.0, 0.0);
    drive(&mut c, warm + window, strain, |c, r| {
        k += 1;
        if k > warm {
            let x = c.positions_m();
            work += -r.iter().zip(&x).map(|(r, x)| r.dot(&Vec3::from(strain(x)))).sum::<f64>() * DT;
            let units = c.solver().model.units;
            volume += (1.0 + c.summary().volume_rel_err) * c.solver().model.membrane.v0 * units.length_m.powi(3) * DT;
        }
    });
    let t = window as f64 * DT;
    let mu = work / t / (2.0 * 2.0 * rate * rate * volume / t);
    println!("interior viscosity from the strain power: {mu:.4e} Pa s (target 6e-3)");
    assert!((mu / 6e-3 - 1.0).abs() < 0.15, "measured {mu:e} Pa s");
}

#[test]
fn the_friction_blocks_equal_a_scan_of_every_particle_bit_for_bit() {
    // Γ_j searched through the particles' cell list must be the scan over all particles in
    // index order it replaced, for the markers at rest, driven, and moved partly outside
    // the particles' box (the cell list's edge cells).
    let mut c = cell(T_NU);
    drive(&mut c, 5, |x| [2e-3 + 300.0 * (x[2] - 5e-6), 0.0, 0.0], |_, _| {});
    let cy = c.cytosol().unwrap();
    let p = &cy.params.membrane_dpd;
    let nv = c.solver().model.mesh.vertices.len();
    let scan = |xm: &[Vec3]| -> Vec<nalgebra::Matrix3<f64>> {
        xm.iter()
            .map(|xj| {
                let mut g = nalgebra::Matrix3::zeros();
                for xp in cy.positions() {
                    let d = xj - xp;
                    let r2 = d.norm_squared();
                    if r2 < p.rc * p.rc && r2 > 0.0 {
                        let r = r2.sqrt();
                        let e = d / r;
                        g += e * e.transpose() * (p.gamma * (1.0 - r / p.rc).powf(2.0 * p.k));
                    }
                }
                g
            })
            .collect()
    };
    let xm = c.solver().state.x[..nv].to_vec();
    let shifted: Vec<Vec3> = xm.iter().enumerate().map(|(j, x)| if j % 3 == 0 { x * 1.6 } else { *x }).collect();
    for markers in [&xm, &shifted] {
        let blocks = cy.friction_blocks(markers);
        assert!(blocks.iter().filter(|g| g.norm() > 0.0).count() > nv / 4, "too few markers near particles");
        assert_eq!(blocks, scan(markers));
    }
}
