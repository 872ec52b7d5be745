//! Dihedral bending, E = Σ e(θ − θ0) over the hinges, with forces −e'(θ−θ0) ∂θ/∂x from the
//! non-singular hinge gradients. The profile e is the scene's `cell.bending_energy`:
//! - `cosine`, Kantor–Nelson e(δ) = k_b [1 − cos δ] (the paper's and Fedosov 2010's), whose
//!   torque k_b sin δ peaks at δ = 90° and vanishes as a hinge folds flat;
//! - `harmonic`, e(δ) = k_b δ²/2, equal to the cosine to O(δ⁴) (the same bending rigidity
//!   k_c = √3/2 k_b in the small-deformation limit), whose torque k_b δ keeps growing.
//!
//! δ is the wrapped angle atan2(sin δ, cos δ) ∈ (−π, π]; the harmonic energy has its cusp at
//! δ = ±π, a hinge folded completely back, which the fold check (150°) stops before.
//! The cos θ chain-rule form of PHYSICS.md §2.2 divides by sin θ; the gradient test showed
//! it off by up to 77 % of the largest force on nearly flat hinges when θ0 ≠ 0, so it is
//! not used.

use super::ForceTerm;
use crate::geometry::Vec3;
pub use scene::BendingEnergy;

/// Dihedral bending on every interior edge of the mesh.
#[derive(Clone, Debug)]
pub struct KantorBending {
    /// Dihedrals (v1, v2, v3, v4): shared edge v2–v3, triangles (v1,v2,v3) and (v4,v3,v2).
    pub dihedrals: Vec<[usize; 4]>,
    /// Bending coefficient k_b (model energy units). k_c = (√3/2) k_b.
    pub kb: f64,
    /// The profile e(δ) of each hinge's energy.
    pub energy: BendingEnergy,
    /// (sin θ0, cos θ0) of each dihedral, θ0 in radians (> 0 bends outward, like a sphere):
    /// one value for all (the Fedosov model) or each dihedral's initial angle (stress-free).
    rest: Vec<(f64, f64)>,
}

impl KantorBending {
    /// Bending on `dihedrals` with coefficient `kb`, profile `energy` and one spontaneous
    /// angle per dihedral.
    pub fn new(dihedrals: Vec<[usize; 4]>, kb: f64, energy: BendingEnergy, theta0: &[f64]) -> Self {
        assert_eq!(dihedrals.len(), theta0.len(), "one θ0 per dihedral");
        KantorBending { dihedrals, kb, energy, rest: theta0.iter().map(|t| t.sin_cos()).collect() }
    }
}

/// Signed dihedral angle θ of (v1, v2, v3, v4): 0 when flat, positive on a convex
/// outward-oriented surface.
pub fn dihedral_angle(x1: &Vec3, x2: &Vec3, x3: &Vec3, x4: &Vec3) -> f64 {
    let xi = (x2 - x1).cross(&(x3 - x1));
    let zeta = (x3 - x4).cross(&(x2 - x4));
    angle_from_normals(x1, x4, &xi, &zeta)
}

/// θ from the two area normals ξ (triangle 1,2,3) and ζ (triangle 4,3,2).
#[inline]
fn angle_from_normals(x1: &Vec3, x4: &Vec3, xi: &Vec3, zeta: &Vec3) -> f64 {
    let (c, s) = cos_sin_from_normals(x1, x4, xi, zeta);
    s.atan2(c)
}

/// (cos θ, sin θ) without trigonometric calls; |sin θ| = |ξ × ζ|/(|ξ||ζ|) keeps full
/// accuracy near θ = 0, the sign is + when (ξ − ζ)·(x1 − x4) ≥ 0 (convex).
#[inline]
fn cos_sin_from_normals(x1: &Vec3, x4: &Vec3, xi: &Vec3, zeta: &Vec3) -> (f64, f64) {
    let inv = 1.0 / (xi.norm_squared() * zeta.norm_squared()).sqrt();
    let c = xi.dot(zeta) * inv;
    let s = xi.cross(zeta).norm() * inv;
    (c, if (xi - zeta).dot(&(x1 - x4)) < 0.0 { -s } else { s })
}

impl ForceTerm for KantorBending {
    fn name(&self) -> &'static str {
        "kantor_bending"
    }

    fn add_forces(&self, x: &[Vec3], f: &mut [Vec3]) -> f64 {
        let mut energy = 0.0;
        for (d, &(s0, c0)) in self.dihedrals.iter().zip(&self.rest) {
            let (x1, x2, x3, x4) = (&x[d[0]], &x[d[1]], &x[d[2]], &x[d[3]]);
            let xi = (x2 - x1).cross(&(x3 - x1));
            let zeta = (x3 - x4).cross(&(x2 - x4));
            let (ct, st) = cos_sin_from_normals(x1, x4, &xi, &zeta);
            // sin(θ−θ0) and cos(θ−θ0) by the addition formulas.
            let s = st * c0 - ct * s0;
            let c = ct * c0 + st * s0;
            // e(δ) and e'(δ); F_k = −e'(δ) ∂θ/∂x_k, with ∂θ/∂x_k = −g_k (hinge gradients below).
            let (e, de) = match self.energy {
                BendingEnergy::Cosine => (1.0 - c, s),
                BendingEnergy::Harmonic => {
                    let delta = s.atan2(c);
                    (0.5 * delta * delta, delta)
                }
            };
            energy += self.kb * e;
            let c = self.kb * de;
            let g = hinge_gradients(x1, x2, x3, x4, &xi, &zeta);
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
/// `xi` = (x2 − x1) × (x3 − x1) and `zeta` = (x3 − x4) × (x2 − x4) are passed in because
/// the caller already has them.
pub fn hinge_gradients(x1: &Vec3, x2: &Vec3, x3: &Vec3, x4: &Vec3, xi: &Vec3, zeta: &Vec3) -> [Vec3; 4] {
    let e = x3 - x2;
    let le = e.norm();
    let a = xi / xi.norm_squared();
    let b = zeta / zeta.norm_squared();
    [le * a, (x1 - x3).dot(&e) / le * a + (x4 - x3).dot(&e) / le * b, -(x1 - x2).dot(&e) / le * a - (x4 - x2).dot(&e) / le * b, le * b]
}
