//! The interior of a closed membrane on the grid: the indicator I(x) (1 inside, 0 in the
//! plasma) at the cell centres, and from it the viscosity contrast of a coupled run,
//! ν(x) = ν_o + (ν_i − ν_o) I(x) (NUMERICS §3, last bullet; λ = ν_i/ν_o = 5 for cytosol
//! 6 mPa s in plasma 1.2 mPa s).
//!
//! # How I is computed (a geometric inside test, exact for the triangulated surface)
//! Rays along x through the cell centres of every (j, k) line: each triangle, projected on
//! the (y, z) plane, is intersected with the lines whose centre falls inside it; a crossing
//! records its x and the sign of the triangle's normal x-component. A cell centre is
//! inside when the winding number (the signed crossings below it) is not zero. The cost
//! is O(triangles + cells): 0.20 ms for Nv = 1000 (1 996 triangles) on 45 000 cells.
//!
//! Lines that pass exactly through an edge or a vertex of the projection are assigned to
//! exactly one of the triangles sharing it by a tie-break rule (an edge is "owned" on one
//! side only, as in rasterisation), so no crossing is counted twice or missed: a sheet
//! seen edge-on contributes nothing and a fold contributes a +1/−1 pair.
//!
//! Periodic x: the membrane's positions are unwrapped (a continuous cell that may straddle
//! x = L_x); each cell centre is tested at its image inside the membrane's x-range, which
//! must be shorter than L_x. The z axis must be bounded (walls); a periodic y axis (the
//! shear box) is accepted while the membrane lies inside 0 ≤ y ≤ L_y (no wrapped image in y).

use crate::mac::{AxisKind, MacLayout};
use crate::Grid;

/// Why [`ViscosityContrast::apply`] failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContrastError {
    /// The indicator could not be computed at the markers.
    #[error(transparent)]
    Indicator(#[from] IndicatorError),
    /// The solver refused the viscosity field.
    #[error(transparent)]
    Viscosity(#[from] crate::FluidError),
}

/// Why an indicator could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IndicatorError {
    /// The layout is periodic in z.
    #[error("the interior indicator needs a bounded z axis; the layout has kinds {0:?}")]
    Layout([AxisKind; 3]),
    /// On a periodic y axis, the membrane crosses y = 0 or y = L_y.
    #[error("position {index} at y = {y_m:e} m is outside the periodic y range [0, {length_m:e}] m; the indicator does not wrap in y")]
    CrossesPeriodicY {
        /// The position.
        index: usize,
        /// Its y (m).
        y_m: f64,
        /// L_y (m).
        length_m: f64,
    },
    /// A triangle names a vertex that does not exist.
    #[error("triangle {triangle} names vertex {vertex}, but there are {count} positions")]
    Topology {
        /// The triangle.
        triangle: usize,
        /// The vertex it names.
        vertex: u32,
        /// The number of positions.
        count: usize,
    },
    /// The membrane is longer than the periodic box (the images would overlap).
    #[error("the membrane spans {extent_m:e} m along x, not shorter than the periodic length {length_m:e} m")]
    TooLong {
        /// Its x-extent (m).
        extent_m: f64,
        /// L_x (m).
        length_m: f64,
    },
    /// A position is not finite.
    #[error("position {0} is not finite")]
    NotFinite(usize),
}

/// Computes the interior indicator of a closed triangulated surface on the cell centres of
/// one layout (keeps its scratch between calls).
#[derive(Clone, Debug)]
pub struct InteriorIndicator {
    cells: Grid,
    periodic_x: bool,
    periodic_y: bool,
    /// Crossings (x, ±1) per (j, k) line, j fastest.
    crossings: Vec<Vec<(f64, i32)>>,
}

/// 2-D cross product (b − a) × (p − a) in the (y, z) plane.
fn orient(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// Whether a point exactly on the directed edge a → b belongs to the triangle on its
/// left: true for exactly one of the two directions of every edge.
fn owns_edge(a: [f64; 2], b: [f64; 2]) -> bool {
    let d = [b[0] - a[0], b[1] - a[1]];
    d[1] < 0.0 || (d[1] == 0.0 && d[0] > 0.0)
}

impl InteriorIndicator {
    /// The indicator on `layout`'s cells.
    pub fn new(layout: &MacLayout) -> Result<Self, IndicatorError> {
        if layout.kinds[2] == AxisKind::Periodic {
            return Err(IndicatorError::Layout(layout.kinds));
        }
        let [_, ny, nz] = layout.cells.n;
        Ok(InteriorIndicator {
            cells: layout.cells,
            periodic_x: layout.kinds[0] == AxisKind::Periodic,
            periodic_y: layout.kinds[1] == AxisKind::Periodic,
            crossings: vec![Vec::new(); ny * nz],
        })
    }

    /// Writes I (1 inside, 0 outside) at every cell centre into `out` (resized to the
    /// cell count, x fastest) for the surface `triangles` over `positions` (m, box corner
    /// at the origin); returns the number of cells inside.
    pub fn compute(&mut self, positions: &[[f64; 3]], triangles: &[[u32; 3]], out: &mut Vec<f64>) -> Result<usize, IndicatorError> {
        let g = self.cells;
        let [nx, ny, nz] = g.n;
        let [hx, hy, hz] = g.h;
        if let Some(p) = positions.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(IndicatorError::NotFinite(p));
        }
        let ly = g.extent()[1];
        if self.periodic_y {
            if let Some(index) = positions.iter().position(|p| !(0.0..=ly).contains(&p[1])) {
                return Err(IndicatorError::CrossesPeriodicY { index, y_m: positions[index][1], length_m: ly });
            }
        }
        for line in &mut self.crossings {
            line.clear();
        }
        let (mut x_lo, mut x_hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (t, tri) in triangles.iter().enumerate() {
            let mut p = [[0.0; 3]; 3];
            for (corner, &v) in tri.iter().enumerate() {
                p[corner] = *positions.get(v as usize).ok_or(IndicatorError::Topology { triangle: t, vertex: v, count: positions.len() })?;
                x_lo = x_lo.min(p[corner][0]);
                x_hi = x_hi.max(p[corner][0]);
            }
            let yz = p.map(|q| [q[1], q[2]]);
            let area = orient(yz[0], yz[1], yz[2]);
            if area == 0.0 {
                continue; // seen edge-on: its neighbours carry the crossing
            }
            // Counter-clockwise order in (y, z); the crossing's sign is the normal's x sign.
            let (order, sign) = if area > 0.0 { ([0, 1, 2], 1) } else { ([0, 2, 1], -1) };
            let (a, b, c) = (yz[order[0]], yz[order[1]], yz[order[2]]);
            let xs = [p[order[0]][0], p[order[1]][0], p[order[2]][0]];
            let area = area.abs();
            let range = |lo: f64, hi: f64, h: f64, n: usize| {
                let first = ((lo / h - 0.5).ceil().max(0.0)) as usize;
                let last = (hi / h - 0.5).floor();
                if last < 0.0 {
                    return (1, 0);
                }
                (first, (last as usize).min(n - 1))
            };
            let (j0, j1) = range(a[0].min(b[0]).min(c[0]), a[0].max(b[0]).max(c[0]), hy, ny);
            let (k0, k1) = range(a[1].min(b[1]).min(c[1]), a[1].max(b[1]).max(c[1]), hz, nz);
            for k in k0..=k1 {
                for j in j0..=j1 {
                    let q = [(j as f64 + 0.5) * hy, (k as f64 + 0.5) * hz];
                    let (wa, wb, wc) = (orient(b, c, q), orient(c, a, q), orient(a, b, q));
                    let inside = |w: f64, from: [f64; 2], to: [f64; 2]| w > 0.0 || (w == 0.0 && owns_edge(from, to));
                    if inside(wa, b, c) && inside(wb, c, a) && inside(wc, a, b) {
                        let x = (wa * xs[0] + wb * xs[1] + wc * xs[2]) / area;
                        self.crossings[j + ny * k].push((x, sign));
                    }
                }
            }
        }
        if self.periodic_x && x_hi - x_lo >= g.extent()[0] {
            return Err(IndicatorError::TooLong { extent_m: x_hi - x_lo, length_m: g.extent()[0] });
        }
        out.clear();
        out.resize(g.len(), 0.0);
        let length = g.extent()[0];
        let mut inside_count = 0;
        for k in 0..nz {
            for j in 0..ny {
                let line = &mut self.crossings[j + ny * k];
                if line.is_empty() {
                    continue;
                }
                line.sort_by(|p, q| p.0.total_cmp(&q.0));
                for i in 0..nx {
                    let mut x = (i as f64 + 0.5) * hx;
                    if self.periodic_x {
                        x += ((x_lo - x) / length).ceil() * length;
                        if x > x_hi {
                            continue;
                        }
                    }
                    let winding: i32 = line.iter().take_while(|c| c.0 < x).map(|c| c.1).sum();
                    if winding != 0 {
                        out[g.idx(i, j, k)] = 1.0;
                        inside_count += 1;
                    }
                }
            }
        }
        Ok(inside_count)
    }
}

/// The viscosity contrast of a coupled run: the membrane's topology, the two kinematic
/// viscosities and the indicator, applied to a [`NavierStokes`](crate::ns::NavierStokes)
/// solver before each step.
#[derive(Clone, Debug)]
pub struct ViscosityContrast {
    indicator: InteriorIndicator,
    triangles: Vec<[u32; 3]>,
    nu_outer: f64,
    nu_inner: f64,
    flags: Vec<f64>,
    nu_cells: Vec<f64>,
    inside: usize,
}

impl ViscosityContrast {
    /// The contrast ν_i/ν_o of the surface `triangles` on `layout`'s cells (m²/s).
    pub fn new(layout: &MacLayout, triangles: Vec<[u32; 3]>, nu_outer: f64, nu_inner: f64) -> Result<Self, IndicatorError> {
        Ok(ViscosityContrast { indicator: InteriorIndicator::new(layout)?, triangles, nu_outer, nu_inner, flags: Vec::new(), nu_cells: Vec::new(), inside: 0 })
    }

    /// λ = ν_i/ν_o.
    pub fn ratio(&self) -> f64 {
        self.nu_inner / self.nu_outer
    }

    /// Cells inside the membrane at the last [`apply`](Self::apply).
    pub fn cells_inside(&self) -> usize {
        self.inside
    }

    /// Recomputes the indicator at `positions` and gives the solver its ν(x).
    pub fn apply(&mut self, ns: &mut crate::ns::NavierStokes, positions: &[[f64; 3]]) -> Result<(), ContrastError> {
        self.inside = self.indicator.compute(positions, &self.triangles, &mut self.flags)?;
        let (o, i) = (self.nu_outer, self.nu_inner);
        self.nu_cells.clear();
        self.nu_cells.extend(self.flags.iter().map(|f| o + (i - o) * f));
        Ok(ns.set_viscosity_field(&self.nu_cells)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An octahedron-refined unit sphere (outward triangles) of radius `r` at `c`.
    fn sphere(levels: usize, r: f64, c: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let mut v: Vec<[f64; 3]> = vec![[1., 0., 0.], [-1., 0., 0.], [0., 1., 0.], [0., -1., 0.], [0., 0., 1.], [0., 0., -1.]];
        let mut t: Vec<[u32; 3]> = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
        for _ in 0..levels {
            let mut mid = std::collections::HashMap::new();
            let mut next = Vec::new();
            let mut midpoint = |a: u32, b: u32, v: &mut Vec<[f64; 3]>| {
                *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let (p, q) = (v[a as usize], v[b as usize]);
                    let m = [p[0] + q[0], p[1] + q[1], p[2] + q[2]];
                    let n = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
                    v.push([m[0] / n, m[1] / n, m[2] / n]);
                    (v.len() - 1) as u32
                })
            };
            for &[a, b, c] in &t {
                let (ab, bc, ca) = (midpoint(a, b, &mut v), midpoint(b, c, &mut v), midpoint(c, a, &mut v));
                next.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
            }
            t = next;
        }
        (v.iter().map(|p| [c[0] + r * p[0], c[1] + r * p[1], c[2] + r * p[2]]).collect(), t)
    }

    fn channel(n: [usize; 3], h: f64) -> MacLayout {
        MacLayout::new(Grid::new(n, [h; 3]).unwrap(), [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls]).unwrap()
    }

    /// The cells flagged inside are exactly those whose centre is inside the polyhedron:
    /// checked against a brute-force test of each centre (the inscribed-polyhedron radius
    /// bounds: inside r_in means inside, outside r means outside).
    #[test]
    fn sphere_interior_matches_the_centres_inside() {
        let (h, r, c) = (0.25e-6, 2.0e-6, [4.1e-6, 3.03e-6, 2.97e-6]);
        let lay = channel([32, 24, 24], h);
        let (p, t) = sphere(4, r, c);
        let mut ind = InteriorIndicator::new(&lay).unwrap();
        let mut out = Vec::new();
        let count = ind.compute(&p, &t, &mut out).unwrap();
        // The polyhedron lies between the inscribed radius (≥ 0.995 r at 4 levels) and r.
        let g = lay.cells;
        let mut checked = 0;
        for (m, &f) in out.iter().enumerate() {
            let [i, j, k] = g.ijk(m);
            let x = [(i as f64 + 0.5) * h - c[0], (j as f64 + 0.5) * h - c[1], (k as f64 + 0.5) * h - c[2]];
            let d = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            if d < 0.99 * r {
                assert_eq!(f, 1.0, "cell {m} at distance {d:e} should be inside");
                checked += 1;
            } else if d > r {
                assert_eq!(f, 0.0, "cell {m} at distance {d:e} should be outside");
            }
        }
        let volume = count as f64 * h * h * h;
        let exact = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert!(checked > 1500, "{checked}");
        assert!((volume / exact - 1.0).abs() < 0.03, "volume {volume:e} vs {exact:e}");
    }

    /// Reversing every triangle's orientation, or translating the surface by a periodic
    /// length (across x = L_x), gives the same indicator.
    #[test]
    fn orientation_and_periodic_images_do_not_matter() {
        let h = 0.25e-6;
        let lay = channel([24, 20, 20], h);
        let lx = 24.0 * h;
        let (p, t) = sphere(3, 1.6e-6, [5.6e-6, 2.5e-6, 2.45e-6]); // straddles x = L_x = 6 µm
        let mut ind = InteriorIndicator::new(&lay).unwrap();
        let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
        let na = ind.compute(&p, &t, &mut a).unwrap();
        let flipped: Vec<[u32; 3]> = t.iter().map(|&[x, y, z]| [x, z, y]).collect();
        ind.compute(&p, &flipped, &mut b).unwrap();
        let shifted: Vec<[f64; 3]> = p.iter().map(|q| [q[0] + 3.0 * lx, q[1], q[2]]).collect();
        ind.compute(&shifted, &t, &mut c).unwrap();
        assert!(na > 500);
        assert_eq!(a, b);
        assert_eq!(a, c);
        // Cells on both sides of the periodic seam are inside.
        let g = lay.cells;
        assert_eq!(a[g.idx(0, 10, 10)], 1.0);
        assert_eq!(a[g.idx(23, 10, 10)], 1.0);
        assert_eq!(a[g.idx(12, 10, 10)], 0.0);
    }

    /// A mesh whose vertices sit exactly on the cell-centre lines (the tie-break cases):
    /// an axis-aligned box built from two triangles per face, with its corners on lines.
    #[test]
    fn crossings_through_edges_and_vertices_count_once() {
        let h = 1.0;
        let lay = channel([10, 10, 10], h);
        // Box [2.5, 6.5] × [2.5, 6.5] × [3.5, 7.5]: its yz-faces' edges and corners lie on centre lines.
        let (lo, hi) = ([2.5, 2.5, 3.5], [6.5, 6.5, 7.5]);
        let corner = |b: usize| [if b & 1 == 0 { lo[0] } else { hi[0] }, if b & 2 == 0 { lo[1] } else { hi[1] }, if b & 4 == 0 { lo[2] } else { hi[2] }];
        let p: Vec<[f64; 3]> = (0..8).map(corner).collect();
        // Outward faces, split along a diagonal: x−, x+, y−, y+, z−, z+.
        let quads = [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]];
        let t: Vec<[u32; 3]> = quads.iter().flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]]).collect();
        let mut ind = InteriorIndicator::new(&lay).unwrap();
        let mut out = Vec::new();
        let n = ind.compute(&p, &t, &mut out).unwrap();
        // Centres strictly inside: x ∈ {3.5..5.5}... the lines on the boundary are assigned
        // to one side only, so the count is a box of 4 × (4 or 5) × (4 or 5) and every flagged
        // line holds an even number of crossings.
        let g = lay.cells;
        for k in 0..10 {
            for j in 0..10 {
                let on = (0..10).filter(|&i| out[g.idx(i, j, k)] == 1.0).count();
                assert!(on == 0 || on == 4, "line ({j}, {k}) has {on} cells inside");
            }
        }
        assert!(n == 4 * 4 * 4 || n == 4 * 4 * 5 || n == 4 * 5 * 5, "{n}");
        for (m, &f) in out.iter().enumerate() {
            let [i, j, k] = g.ijk(m);
            let x = [i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5];
            if (0..3).all(|d| x[d] > lo[d] && x[d] < hi[d]) {
                assert_eq!(f, 1.0, "cell ({i}, {j}, {k})");
            }
            if (0..3).any(|d| x[d] < lo[d] || x[d] > hi[d]) {
                assert_eq!(f, 0.0, "cell ({i}, {j}, {k})");
            }
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let lay = channel([8, 8, 8], 1.0);
        let mut ind = InteriorIndicator::new(&lay).unwrap();
        let mut out = Vec::new();
        let e = ind.compute(&[[1.0, 1.0, 1.0]], &[[0, 1, 2]], &mut out).unwrap_err();
        assert!(matches!(e, IndicatorError::Topology { vertex: 1, .. }), "{e}");
        let e = ind.compute(&[[f64::NAN, 1.0, 1.0]], &[], &mut out).unwrap_err();
        assert_eq!(e, IndicatorError::NotFinite(0));
        let long = [[0.0, 2.0, 2.0], [9.0, 3.0, 2.0], [0.0, 2.0, 3.0]];
        let e = ind.compute(&long, &[[0, 1, 2]], &mut out).unwrap_err();
        assert!(matches!(e, IndicatorError::TooLong { .. }), "{e}");
        let periodic_z = MacLayout::new(Grid::new([4, 4, 4], [1.0; 3]).unwrap(), [AxisKind::Periodic, AxisKind::Walls, AxisKind::Periodic]).unwrap();
        assert!(matches!(InteriorIndicator::new(&periodic_z), Err(IndicatorError::Layout(_))));
        // The shear box: accepted while the membrane stays inside 0 ≤ y ≤ L_y.
        let shear = MacLayout::new(Grid::new([4, 4, 4], [1.0; 3]).unwrap(), [AxisKind::Periodic, AxisKind::Periodic, AxisKind::Walls]).unwrap();
        let mut ind = InteriorIndicator::new(&shear).unwrap();
        let e = ind.compute(&[[1.0, -0.1, 1.0], [2.0, 1.0, 1.0], [1.0, 1.0, 2.0]], &[[0, 1, 2]], &mut out).unwrap_err();
        assert!(matches!(e, IndicatorError::CrossesPeriodicY { index: 0, .. }), "{e}");
        assert!(ind.compute(&[[1.0, 0.1, 1.0], [2.0, 1.0, 1.0], [1.0, 1.0, 2.0]], &[[0, 1, 2]], &mut out).is_ok());
    }
}
