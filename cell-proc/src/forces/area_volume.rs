//! Area and volume constraints (PHYSICS.md §2.3): global area k_a (A−A0)²/(2A0),
//! local area Σ k_d (A_k−A0k)²/(2A0k) (squared — the paper's unsquared form is an
//! erratum), and volume k_v (V−V0)²/(2V0).

use super::ForceTerm;
use crate::geometry::{triangle_area_vector, Vec3};

/// ∂A_k/∂x for the three vertices of triangle (x1, x2, x3):
/// ∂A_k/∂x1 = (n × x32)/(4 A_k) with n = x21 × x31 (cyclic in 1, 2, 3).
#[inline]
pub fn area_gradients(x1: &Vec3, x2: &Vec3, x3: &Vec3) -> [Vec3; 3] {
    let n = triangle_area_vector(x1, x2, x3);
    let inv_four_a = 1.0 / (2.0 * n.norm());
    [n.cross(&(x3 - x2)) * inv_four_a, n.cross(&(x1 - x3)) * inv_four_a, n.cross(&(x2 - x1)) * inv_four_a]
}

/// ∂V_k/∂x for the three vertices of triangle (x1, x2, x3), V_k = x1·(x2 × x3)/6.
#[inline]
pub fn volume_gradients(x1: &Vec3, x2: &Vec3, x3: &Vec3) -> [Vec3; 3] {
    [x2.cross(x3) / 6.0, x3.cross(x1) / 6.0, x1.cross(x2) / 6.0]
}

/// Adds −coef · ∂A_k/∂x to the three vertices of triangle t.
#[inline]
fn add_area_gradient(x: &[Vec3], t: &[usize; 3], coef: f64, f: &mut [Vec3]) {
    let g = area_gradients(&x[t[0]], &x[t[1]], &x[t[2]]);
    for (v, gv) in t.iter().zip(&g) {
        f[*v] -= coef * gv;
    }
}

/// Global area constraint.
#[derive(Clone, Debug)]
pub struct GlobalArea {
    /// Triangles (outward oriented).
    pub triangles: Vec<[usize; 3]>,
    /// Modulus k_a (model units of energy/area).
    pub ka: f64,
    /// Target total area A0.
    pub a0: f64,
}

impl ForceTerm for GlobalArea {
    fn name(&self) -> &'static str {
        "global_area"
    }
    fn add_forces(&self, x: &[Vec3], f: &mut [Vec3]) -> f64 {
        let area: f64 = self.triangles.iter().map(|t| 0.5 * triangle_area_vector(&x[t[0]], &x[t[1]], &x[t[2]]).norm()).sum();
        let coef = self.ka * (area - self.a0) / self.a0;
        for t in &self.triangles {
            add_area_gradient(x, t, coef, f);
        }
        0.5 * self.ka * (area - self.a0).powi(2) / self.a0
    }
}

/// Local (per-triangle) area constraint.
#[derive(Clone, Debug)]
pub struct LocalArea {
    /// Triangles (outward oriented).
    pub triangles: Vec<[usize; 3]>,
    /// Modulus k_d (model units of energy/area).
    pub kd: f64,
    /// Target area of each triangle (stress-free: its initial area).
    pub a0: Vec<f64>,
}

impl ForceTerm for LocalArea {
    fn name(&self) -> &'static str {
        "local_area"
    }
    fn add_forces(&self, x: &[Vec3], f: &mut [Vec3]) -> f64 {
        let mut energy = 0.0;
        for (t, &a0) in self.triangles.iter().zip(&self.a0) {
            let a = 0.5 * triangle_area_vector(&x[t[0]], &x[t[1]], &x[t[2]]).norm();
            energy += 0.5 * self.kd * (a - a0).powi(2) / a0;
            add_area_gradient(x, t, self.kd * (a - a0) / a0, f);
        }
        energy
    }
}

/// Enclosed-volume constraint.
#[derive(Clone, Debug)]
pub struct Volume {
    /// Triangles (outward oriented).
    pub triangles: Vec<[usize; 3]>,
    /// Modulus k_v (model units of energy/volume).
    pub kv: f64,
    /// Target volume V0.
    pub v0: f64,
}

impl ForceTerm for Volume {
    fn name(&self) -> &'static str {
        "volume"
    }
    fn add_forces(&self, x: &[Vec3], f: &mut [Vec3]) -> f64 {
        let volume: f64 = self.triangles.iter().map(|t| x[t[0]].dot(&x[t[1]].cross(&x[t[2]])) / 6.0).sum();
        let coef = -self.kv * (volume - self.v0) / self.v0;
        for t in &self.triangles {
            let g = volume_gradients(&x[t[0]], &x[t[1]], &x[t[2]]);
            for (v, gv) in t.iter().zip(&g) {
                f[*v] += coef * gv;
            }
        }
        0.5 * self.kv * (volume - self.v0).powi(2) / self.v0
    }
}
