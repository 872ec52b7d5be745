//! Bilayer–cytoskeleton contact (the paper's F^E, read per PHYSICS.md §1.12): a short-range
//! repulsion between facing, non-adjacent membrane triangles. With d the distance between
//! the centroids of triangles a and b, E = ½ k_bs (d_a − d)² for d < d_a; the force on
//! each centroid is split equally over its triangle's three vertices, which makes it the
//! exact gradient of E. A pair is "facing" when the normals are opposed (n_a·n_b < 0) and
//! each centroid lies on the inner side of the other triangle.

use super::ForceTerm;
use crate::dpd::{CellList, Space};
use crate::geometry::{triangle_area_vector, Vec3};

/// Contact repulsion between facing membrane sheets.
#[derive(Clone, Debug)]
pub struct BilayerContact {
    /// Triangles (outward oriented).
    pub triangles: Vec<[usize; 3]>,
    /// Stiffness k_bs (model force per length).
    pub stiffness: f64,
    /// Activation distance d_a (model length).
    pub distance: f64,
}

impl BilayerContact {
    /// Visits each pair (a < b) of non-adjacent, facing triangles closer than d_a, found
    /// through the DPD cell list over the triangle centroids.
    fn for_each_pair(&self, x: &[Vec3], mut visit: impl FnMut(usize, usize, &Vec3, f64)) {
        let da = self.distance;
        let cen: Vec<Vec3> = self
            .triangles
            .iter()
            .map(|t| (x[t[0]] + x[t[1]] + x[t[2]]) / 3.0)
            .collect();
        let normals: Vec<Vec3> =
            self.triangles.iter().map(|t| triangle_area_vector(&x[t[0]], &x[t[1]], &x[t[2]])).collect();
        let (mut lo, mut hi) = (cen[0], cen[0]);
        for c in &cen {
            lo = lo.inf(c);
            hi = hi.sup(c);
        }
        let space = Space::new(lo, hi + Vec3::repeat(da), [false; 3]);
        let cells = CellList::new(&cen, &space, da);
        for (a, ca) in cen.iter().enumerate() {
            let ta = &self.triangles[a];
            let na = &normals[a];
            cells.for_each_candidate(ca, |b| {
                if b <= a {
                    return;
                }
                let tb = &self.triangles[b];
                if ta.iter().any(|v| tb.contains(v)) {
                    return; // neighbours in the mesh are held apart by the springs
                }
                let d_ab = cen[b] - ca;
                let d = d_ab.norm();
                if d >= da || d == 0.0 {
                    return;
                }
                let nb = &normals[b];
                if na.dot(nb) < 0.0 && d_ab.dot(na) < 0.0 && d_ab.dot(nb) > 0.0 {
                    visit(a, b, &d_ab, d);
                }
            });
        }
    }

    /// Number of triangle pairs currently in contact.
    pub fn active_pairs(&self, x: &[Vec3]) -> usize {
        let mut n = 0;
        self.for_each_pair(x, |_, _, _, _| n += 1);
        n
    }
}

impl ForceTerm for BilayerContact {
    fn name(&self) -> &'static str {
        "bilayer_contact"
    }

    fn add_forces(&self, x: &[Vec3], f: &mut [Vec3]) -> f64 {
        let mut energy = 0.0;
        let (k, da) = (self.stiffness, self.distance);
        let tris = &self.triangles;
        self.for_each_pair(x, |a, b, d_ab, d| {
            energy += 0.5 * k * (da - d).powi(2);
            // Force on b's centroid along +d_ab (pushed away from a), a gets the opposite.
            let fb = d_ab * (k * (da - d) / d / 3.0);
            for &v in &tris[a] {
                f[v] -= fb;
            }
            for &v in &tris[b] {
                f[v] += fb;
            }
        });
        energy
    }
}
