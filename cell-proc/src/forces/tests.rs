//! Physics-invariant tests shared by every conservative term: force = −∇E by central
//! differences on perturbed meshes, zero net force and zero net torque.

use super::*;
use crate::geometry::{area_and_volume, Vec3};
use crate::mesh::Mesh;
use rand::{Rng, SeedableRng};

/// An Evans–Fung cell in model-like units (D0 = 8), with every vertex jittered by
/// `jitter` × mean edge so no symmetry hides an error.
fn perturbed_cell(nv: usize, jitter: f64, seed: u64) -> Mesh {
    let mut mesh = Mesh::evans_fung(nv, 8.0).unwrap();
    let h = mesh.quality().edge_mean;
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    for p in &mut mesh.vertices {
        for c in 0..3 {
            p[c] += jitter * h * (rng.gen::<f64>() - 0.5);
        }
    }
    mesh
}

/// Every term of the membrane model with its rest state taken from `rest` and the
/// target area and volume off by a few per cent so the constraints are loaded.
fn all_terms(rest: &Mesh) -> Vec<Box<dyn ForceTerm>> {
    let (a0, v0) = area_and_volume(&rest.vertices, &rest.triangles);
    let kbt = 0.0945;
    let springs = rest
        .edges
        .iter()
        .map(|e| {
            let l0 = (rest.vertices[e[1]] - rest.vertices[e[0]]).norm();
            SpringParams::for_shear_modulus(l0 * 0.95, 1.0 / 2.2, 2.0, 130.0, kbt)
        })
        .collect();
    let local_a0 =
        rest.triangles.iter().map(|t| 1.03 * crate::geometry::triangle_area(&rest.vertices[t[0]], &rest.vertices[t[1]], &rest.vertices[t[2]])).collect();
    vec![
        Box::new(WlcPow { edges: rest.edges.clone(), springs, kbt, m: 2.0 }),
        Box::new(KantorBending::new(rest.dihedrals.clone(), 6.117, BendingEnergy::Cosine, &vec![0.12; rest.dihedrals.len()])),
        Box::new(KantorBending::new(rest.dihedrals.clone(), 6.117, BendingEnergy::Cosine, &vec![0.0; rest.dihedrals.len()])),
        Box::new(KantorBending::new(rest.dihedrals.clone(), 6.117, BendingEnergy::Harmonic, &vec![0.12; rest.dihedrals.len()])),
        Box::new(GlobalArea { triangles: rest.triangles.clone(), ka: 4900.0, a0: 0.97 * a0 }),
        Box::new(LocalArea { triangles: rest.triangles.clone(), kd: 100.0, a0: local_a0 }),
        Box::new(Volume { triangles: rest.triangles.clone(), kv: 5000.0, v0: 1.05 * v0 }),
    ]
}

/// Worst |F_analytic − F_fd| over all components, relative to the largest force component.
fn gradient_error(term: &dyn ForceTerm, x: &[Vec3], h: f64) -> (f64, f64) {
    let mut f = vec![Vec3::zeros(); x.len()];
    term.add_forces(x, &mut f);
    let fmax = f.iter().map(|v| v.amax()).fold(0.0, f64::max);
    let mut worst = 0.0f64;
    let mut xp = x.to_vec();
    for i in 0..x.len() {
        for c in 0..3 {
            let orig = xp[i][c];
            xp[i][c] = orig + h;
            let ep = term.energy(&xp);
            xp[i][c] = orig - h;
            let em = term.energy(&xp);
            xp[i][c] = orig;
            let fd = -(ep - em) / (2.0 * h);
            worst = worst.max((fd - f[i][c]).abs());
        }
    }
    (worst / fmax, fmax)
}

#[test]
fn every_term_is_minus_the_gradient_of_its_energy() {
    let rest = perturbed_cell(200, 0.15, 1);
    let moved = perturbed_cell(200, 0.3, 2); // same topology, different positions
    for term in all_terms(&rest) {
        let (err, fmax) = gradient_error(term.as_ref(), &moved.vertices, 1e-6);
        assert!(fmax > 1e-3, "{}: forces vanish ({fmax}); the test would be vacuous", term.name());
        assert!(err < 1e-6, "{}: relative gradient error {err:e}", term.name());
    }
}

#[test]
fn internal_forces_have_zero_net_force_and_torque() {
    let rest = perturbed_cell(300, 0.15, 3);
    let moved = perturbed_cell(300, 0.3, 4);
    for term in all_terms(&rest) {
        let mut f = vec![Vec3::zeros(); moved.vertices.len()];
        term.add_forces(&moved.vertices, &mut f);
        let scale: f64 = f.iter().map(|v| v.norm()).sum();
        let net: Vec3 = f.iter().sum();
        let torque: Vec3 = moved.vertices.iter().zip(&f).map(|(x, f)| x.cross(f)).sum();
        assert!(scale > 1e-3, "{}: no forces", term.name());
        assert!(net.norm() < 1e-10 * scale, "{}: net force {net:?}", term.name());
        assert!(torque.norm() < 1e-10 * scale * 8.0, "{}: net torque {torque:?}", term.name());
    }
}

#[test]
fn bilayer_contact_is_the_gradient_of_its_energy_and_pushes_sheets_apart() {
    // Squash a cell flat so the top and bottom sheets face each other within d_a.
    let mut mesh = Mesh::evans_fung(500, 8.0).unwrap();
    for p in &mut mesh.vertices {
        p.z *= 0.1;
    }
    let contact = BilayerContact::new(mesh.triangles.clone(), 50.0, 0.3);
    let pairs = contact.active_pairs(&mesh.vertices);
    assert!(pairs > 20, "only {pairs} facing pairs: the test would be vacuous");
    let mut f = vec![Vec3::zeros(); mesh.vertices.len()];
    contact.add_forces(&mesh.vertices, &mut f);
    // The force on upper-sheet vertices points up on average, lower sheet down.
    let (mut up, mut down) = (0.0, 0.0);
    for (p, f) in mesh.vertices.iter().zip(&f) {
        if p.z > 0.0 {
            up += f.z
        } else {
            down += f.z
        }
    }
    assert!(up > 0.0 && down < 0.0, "contact pulls sheets together: {up} {down}");
    let net: Vec3 = f.iter().sum();
    assert!(net.norm() < 1e-10 * (up - down));
    // Gradient check with a step small enough not to change the active set.
    let (err, _) = gradient_error(&contact, &mesh.vertices, 1e-7);
    assert!(err < 1e-5, "contact gradient error {err:e}");
}

#[test]
fn spring_is_force_free_at_rest_and_shear_modulus_coefficient_matches_reference() {
    let x0 = 1.0 / 2.2;
    assert!((wlc_pow::shear_modulus_coefficient(x0, 2.0) - 1.7081).abs() < 1e-4);
    assert!((wlc_pow::wlc_bracket(x0) - 1.04482).abs() < 1e-5);
    let s = SpringParams::for_shear_modulus(0.56, x0, 2.0, 130.0, 0.0945);
    let term = WlcPow { edges: vec![[0, 1]], springs: vec![s], kbt: 0.0945, m: 2.0 };
    let x = vec![Vec3::zeros(), Vec3::new(0.56, 0.0, 0.0)];
    let mut f = vec![Vec3::zeros(); 2];
    term.add_forces(&x, &mut f);
    assert!(f[0].norm() < 1e-12 * s.stiffness_at_rest(0.0945, 2.0));
    // Stretched: attractive; compressed: repulsive.
    let mut f = vec![Vec3::zeros(); 2];
    term.add_forces(&[Vec3::zeros(), Vec3::new(0.8, 0.0, 0.0)], &mut f);
    assert!(f[0].x > 0.0);
    let mut f = vec![Vec3::zeros(); 2];
    term.add_forces(&[Vec3::zeros(), Vec3::new(0.4, 0.0, 0.0)], &mut f);
    assert!(f[0].x < 0.0);
}

#[test]
fn dihedral_angles_on_an_outward_sphere_share_the_sign_of_theta0() {
    let mesh = Mesh::sphere(500, 3.0).unwrap();
    let nv = mesh.vertices.len() as f64;
    let s3 = 3f64.sqrt();
    let theta0 = ((s3 * (nv - 2.0) - 5.0 * std::f64::consts::PI) / (s3 * (nv - 2.0) - 3.0 * std::f64::consts::PI)).acos();
    let x = &mesh.vertices;
    let angles: Vec<f64> = mesh.dihedrals.iter().map(|d| bending::dihedral_angle(&x[d[0]], &x[d[1]], &x[d[2]], &x[d[3]])).collect();
    assert!(angles.iter().all(|&a| a > 0.0), "a dihedral has the wrong sign");
    let mean = angles.iter().sum::<f64>() / angles.len() as f64;
    // θ0 is the ideal-sphere formula; on our near-uniform Nv = 500 sphere the mean
    // dihedral is 0.0996 rad against θ0 = 0.1214 (−18 %).
    assert!((mean - theta0).abs() < 0.25 * theta0, "mean {mean} vs θ0 {theta0}");
}

#[test]
fn membrane_viscosity_forces_are_equal_and_opposite_with_zero_net_force() {
    let mesh = perturbed_cell(200, 0.2, 5);
    let mut rng = rand::rngs::StdRng::seed_from_u64(9);
    let v: Vec<Vec3> = (0..mesh.vertices.len()).map(|_| Vec3::new(rng.gen::<f64>() - 0.5, rng.gen::<f64>() - 0.5, rng.gen::<f64>() - 0.5)).collect();
    let (gt, gc) = MembraneViscosity::gammas_for_viscosity(1.8);
    assert!((3f64.sqrt() * gt + 3f64.sqrt() * gc / 4.0 - 1.8).abs() < 1e-12);
    for e in &mesh.edges {
        let term = MembraneViscosity { edges: vec![*e], gamma_t: gt, gamma_c: gc, kbt: 0.09 };
        let mut f = vec![Vec3::zeros(); v.len()];
        term.add_forces(&mesh.vertices, &v, &mut f, 1, 7, 1e-3);
        assert!(f[e[0]].norm() > 0.0);
        assert_eq!(f[e[0]], -f[e[1]]);
    }
    let term = MembraneViscosity { edges: mesh.edges.clone(), gamma_t: gt, gamma_c: gc, kbt: 0.09 };
    let mut f = vec![Vec3::zeros(); v.len()];
    term.add_forces(&mesh.vertices, &v, &mut f, 1, 7, 1e-3);
    let scale: f64 = f.iter().map(|x| x.norm()).sum();
    let net: Vec3 = f.iter().sum();
    assert!(net.norm() < 1e-12 * scale);
    // Rigid translation is not damped: no dissipative force for uniform velocity.
    let uniform = vec![Vec3::new(1.0, 2.0, 3.0); v.len()];
    let silent = MembraneViscosity { kbt: 0.0, ..term };
    let mut f = vec![Vec3::zeros(); v.len()];
    silent.add_forces(&mesh.vertices, &uniform, &mut f, 1, 7, 1e-3);
    assert!(f.iter().all(|x| x.norm() < 1e-12));
}

/// The dissipative force at frozen positions (the implicit solves' product, directions
/// computed once) is `add_forces` with the noise off, bit for bit, and both are
/// F^D_ij = −γ^T v_ij − γ^C (v_ij·ê)ê written out here, on a jittered cell and random
/// velocities.
#[test]
fn the_frozen_dissipation_is_the_noise_free_viscous_force_bit_for_bit() {
    let mesh = perturbed_cell(500, 0.05, 3);
    let mut rng = rand::rngs::StdRng::seed_from_u64(9);
    let v: Vec<Vec3> = (0..mesh.vertices.len()).map(|_| Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))).collect();
    let (gamma_t, gamma_c) = MembraneViscosity::gammas_for_viscosity(1.8);
    let term = MembraneViscosity { edges: mesh.edges.clone(), gamma_t, gamma_c, kbt: 0.09 };
    let mut direct = vec![Vec3::zeros(); v.len()];
    term.add_forces(&mesh.vertices, &v, &mut direct, 1, 7, 0.0);
    let mut frozen = vec![Vec3::zeros(); v.len()];
    term.frozen_at(&mesh.vertices).add_forces(&v, &mut frozen);
    let mut written_out = vec![Vec3::zeros(); v.len()];
    for &[i, j] in &mesh.edges {
        let d = mesh.vertices[i] - mesh.vertices[j];
        let e = d / d.norm();
        let vij = v[i] - v[j];
        let fi = -gamma_t * vij - gamma_c * vij.dot(&e) * e;
        written_out[i] += fi;
        written_out[j] -= fi;
    }
    assert!(direct.iter().any(|f| f.norm() > 0.0));
    assert_eq!(direct, written_out);
    assert_eq!(frozen, direct);
}

#[test]
fn stress_free_bending_has_no_force_at_the_rest_shape() {
    let mesh = Mesh::evans_fung(500, 8.0).unwrap();
    let x = &mesh.vertices;
    let theta0: Vec<f64> = mesh.dihedrals.iter().map(|d| bending::dihedral_angle(&x[d[0]], &x[d[1]], &x[d[2]], &x[d[3]])).collect();
    let term = KantorBending::new(mesh.dihedrals.clone(), 6.117, BendingEnergy::Cosine, &theta0);
    let mut f = vec![Vec3::zeros(); x.len()];
    let e = term.add_forces(x, &mut f);
    assert!(e.abs() < 1e-12 && f.iter().all(|v| v.norm() < 1e-10), "energy {e}");
    // …and the uniform-θ0 model does load the rest shape.
    let uniform = KantorBending::new(mesh.dihedrals.clone(), 6.117, BendingEnergy::Cosine, &vec![0.12; mesh.dihedrals.len()]);
    let mut f = vec![Vec3::zeros(); x.len()];
    uniform.add_forces(x, &mut f);
    assert!(f.iter().map(|v| v.norm()).fold(0.0, f64::max) > 0.1);
}

/// One hinge (edge along x through the origin) opened by rotating its fourth vertex about
/// the edge: the energy and the torque on that vertex follow each profile's closed form,
/// k_b(1 − cos δ) with torque k_b sin δ, and k_b δ²/2 with torque k_b δ, up to a fold of
/// 170°. At 150° the harmonic hinge pushes back 2.6/0.5 = 5.2× harder than the cosine one.
#[test]
fn a_single_hinge_has_each_profiles_energy_and_torque_up_to_a_fold() {
    let kb = 2.0;
    let hinge = [[0usize, 1, 2, 3]];
    let (x1, x2, x3) = (Vec3::new(0.3, 1.0, 0.0), Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0));
    for deg in [10.0f64, 60.0, 90.0, 150.0, 170.0] {
        let phi = deg.to_radians();
        let x4 = Vec3::new(0.6, -phi.cos(), phi.sin());
        let x = [x1, x2, x3, x4];
        let theta = bending::dihedral_angle(&x1, &x2, &x3, &x4);
        assert!((theta.abs() - phi).abs() < 1e-12, "the rotation opens the hinge by φ: θ = {theta}");
        for (profile, energy, torque) in
            [(BendingEnergy::Cosine, kb * (1.0 - phi.cos()), kb * phi.sin()), (BendingEnergy::Harmonic, 0.5 * kb * phi * phi, kb * phi)]
        {
            let term = KantorBending::new(hinge.to_vec(), kb, profile, &[0.0]);
            let mut f = vec![Vec3::zeros(); 4];
            let e = term.add_forces(&x, &mut f);
            assert!((e - energy).abs() < 1e-12 * energy, "{profile:?} at {deg}°: E = {e}, closed form {energy}");
            // Torque about the edge (the x axis) on vertex 4, which restores the hinge.
            let tau = x4.cross(&f[3]).x;
            assert!((tau.abs() - torque).abs() < 1e-9 * torque, "{profile:?} at {deg}°: torque {tau}, closed form {torque}");
        }
    }
}
