//! Kantor–Nelson dihedral bending, E = Σ k_b [1 − cos(θ − θ0)] (the Fedosov 2010 energy),
//! with forces −k_b sin(θ−θ0) ∂θ/∂x from the non-singular hinge gradients. The cos θ
//! chain-rule form of PHYSICS.md §2.2 divides by sin θ; the gradient test showed it off
//! by up to 77 % of the largest force on nearly flat hinges when θ0 ≠ 0, so it is not used.

use super::ForceTerm;
use crate::geometry::Vec3;

/// Dihedral bending on every interior edge of the mesh.
#[derive(Clone, Debug)]
pub struct KantorBending {
    /// Dihedrals (v1, v2, v3, v4): shared edge v2–v3, triangles (v1,v2,v3) and (v4,v3,v2).
    pub dihedrals: Vec<[usize; 4]>,
    /// Bending coefficient k_b (model energy units). k_c = (√3/2) k_b.
    pub kb: f64,
    /// Spontaneous angle θ0 in radians (> 0 bends outward, like a sphere).
    pub theta0: f64,
}

/// Signed dihedral angle θ of (v1, v2, v3, v4): 0 when flat, positive on a convex
/// outward-oriented surface.
pub fn dihedral_angle(x1: &Vec3, x2: &Vec3, x3: &Vec3, x4: &Vec3) -> f64 {
    let xi = (x2 - x1).cross(&(x3 - x1));
    let zeta = (x3 - x4).cross(&(x2 - x4));
    let c = (xi.dot(&zeta) / (xi.norm() * zeta.norm())).clamp(-1.0, 1.0);
    let s = (1.0 - c * c).sqrt();
    let sign = if (xi - zeta).dot(&(x1 - x4)) < 0.0 { -1.0 } else { 1.0 };
    (sign * s).atan2(c)
}

impl ForceTerm for KantorBending {
    fn name(&self) -> &'static str {
        "kantor_bending"
    }

    fn add_forces(&self, x: &[Vec3], f: &mut [Vec3]) -> f64 {
        let mut energy = 0.0;
        for d in &self.dihedrals {
            let (x1, x2, x3, x4) = (&x[d[0]], &x[d[1]], &x[d[2]], &x[d[3]]);
            let theta = dihedral_angle(x1, x2, x3, x4);
            energy += self.kb * (1.0 - (theta - self.theta0).cos());
            // F_k = −k_b sin(θ−θ0) ∂θ/∂x_k, with ∂θ/∂x_k = −g_k (hinge gradients below).
            let c = self.kb * (theta - self.theta0).sin();
            let g = hinge_gradients(x1, x2, x3, x4);
            for (k, gk) in g.iter().enumerate() {
                f[d[k]] += c * gk;
            }
        }
        energy
    }
}

/// Minus the gradient of the dihedral angle, −∂θ/∂x_k, for k = 1..4 (Bridson et al. 2003):
/// g1 = |e| ξ/|ξ|², g4 = |e| ζ/|ζ|² and the edge vertices from translation and rotation
/// invariance. Unlike the cos θ chain rule it has no 1/sin θ, so it stays exact for
/// nearly flat hinges with θ0 ≠ 0 (where the form of PHYSICS.md §2.2 loses accuracy).
#[inline]
pub fn hinge_gradients(x1: &Vec3, x2: &Vec3, x3: &Vec3, x4: &Vec3) -> [Vec3; 4] {
    let e = x3 - x2;
    let le = e.norm();
    let xi = (x2 - x1).cross(&(x3 - x1));
    let zeta = (x3 - x4).cross(&(x2 - x4));
    let a = xi / xi.norm_squared();
    let b = zeta / zeta.norm_squared();
    [
        le * a,
        (x1 - x3).dot(&e) / le * a + (x4 - x3).dot(&e) / le * b,
        -(x1 - x2).dot(&e) / le * a - (x4 - x2).dot(&e) / le * b,
        le * b,
    ]
}
