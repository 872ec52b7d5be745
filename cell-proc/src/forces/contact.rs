//! Bilayer–cytoskeleton contact (the paper's F^E, read per PHYSICS.md §1.12): a short-range
//! repulsion between facing, non-adjacent membrane triangles. With d the distance between
//! the centroids of triangles a and b, E = ½ k_bs (d_a − d)² for d < d_a; the force on
//! each centroid is split equally over its triangle's three vertices, which makes it the
//! exact gradient of E. A pair is "facing" when the normals are opposed (n_a·n_b < 0) and
//! each centroid lies on the inner side of the other triangle. Candidate pairs come from a
//! Verlet list (skin d_a/2) so the neighbour search runs only when the membrane has moved.

use std::sync::Mutex;

use super::ForceTerm;
use crate::dpd::{CellList, Space};
use crate::geometry::{triangle_area_vector, Vec3};

/// Contact repulsion between facing membrane sheets.
#[derive(Debug)]
pub struct BilayerContact {
    /// Triangles (outward oriented).
    pub triangles: Vec<[usize; 3]>,
    /// Stiffness k_bs (model force per length).
    pub stiffness: f64,
    /// Activation distance d_a (model length).
    pub distance: f64,
    /// Verlet list of candidate pairs, rebuilt when a centroid has moved by half the skin.
    cache: Mutex<Option<PairCache>>,
}

/// Candidate pairs within d_a + skin of each other when the list was built.
#[derive(Debug)]
struct PairCache {
    centroids: Vec<Vec3>,
    pairs: Vec<(u32, u32)>,
}

impl Clone for BilayerContact {
    fn clone(&self) -> Self {
        BilayerContact::new(self.triangles.clone(), self.stiffness, self.distance)
    }
}

impl BilayerContact {
    /// Contact between the triangles of a mesh.
    pub fn new(triangles: Vec<[usize; 3]>, stiffness: f64, distance: f64) -> Self {
        BilayerContact { triangles, stiffness, distance, cache: Mutex::new(None) }
    }

    fn skin(&self) -> f64 {
        0.5 * self.distance
    }

    /// Non-adjacent triangle pairs (a < b) whose centroids are closer than d_a + skin.
    fn build_pairs(&self, cen: &[Vec3]) -> Vec<(u32, u32)> {
        let range = self.distance + self.skin();
        let (mut lo, mut hi) = (cen[0], cen[0]);
        for c in cen {
            lo = lo.inf(c);
            hi = hi.sup(c);
        }
        let cells = CellList::new(cen, &Space::new(lo, hi + Vec3::repeat(range), [false; 3]), range);
        let mut pairs = Vec::new();
        for (a, ca) in cen.iter().enumerate() {
            let ta = &self.triangles[a];
            cells.for_each_candidate(ca, |b| {
                // Mesh neighbours are held apart by the springs, not by contact.
                if b > a && (cen[b] - ca).norm_squared() < range * range && !ta.iter().any(|v| self.triangles[b].contains(v)) {
                    pairs.push((a as u32, b as u32));
                }
            });
        }
        pairs
    }

    /// Visits each pair (a < b) of non-adjacent, facing triangles closer than d_a.
    fn for_each_pair(&self, x: &[Vec3], mut visit: impl FnMut(usize, usize, &Vec3, f64)) {
        let da = self.distance;
        let cen: Vec<Vec3> = self.triangles.iter().map(|t| (x[t[0]] + x[t[1]] + x[t[2]]) / 3.0).collect();
        let mut guard = self.cache.lock().unwrap_or_else(|e| e.into_inner());
        let half_skin2 = (0.5 * self.skin()).powi(2);
        let stale = match guard.as_ref() {
            None => true,
            Some(c) => c.centroids.iter().zip(&cen).any(|(a, b)| (a - b).norm_squared() > half_skin2),
        };
        if stale {
            *guard = Some(PairCache { pairs: self.build_pairs(&cen), centroids: cen.clone() });
        }
        let Some(cache) = guard.as_ref() else { return };
        for &(a, b) in &cache.pairs {
            let (a, b) = (a as usize, b as usize);
            let d_ab = cen[b] - cen[a];
            let d = d_ab.norm();
            if d >= da || d == 0.0 {
                continue;
            }
            let (ta, tb) = (&self.triangles[a], &self.triangles[b]);
            let na = triangle_area_vector(&x[ta[0]], &x[ta[1]], &x[ta[2]]);
            let nb = triangle_area_vector(&x[tb[0]], &x[tb[1]], &x[tb[2]]);
            if na.dot(&nb) < 0.0 && d_ab.dot(&na) < 0.0 && d_ab.dot(&nb) > 0.0 {
                visit(a, b, &d_ab, d);
            }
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
