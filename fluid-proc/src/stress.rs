//! Stresses on the MAC grid of any layout with periodic and walled axes, where the stress
//! form −∇·[μ(∇u + ∇uᵀ)] keeps them: the normal stresses τ_cc at the cell centres and the
//! shear stresses τ_cd = τ_dc (c < d) on the cell edges, and the divergence that turns
//! them into the velocity rows (each row the difference of its stresses over its own
//! control volume). One home for the two users: the variable-viscosity operator
//! ([`crate::variable_viscosity::StressOperator`], stresses from strains) and the plasma's
//! random stress ([`crate::fluctuations`], stresses drawn at random).
//!
//! # Edge arrays
//! The edge of pair (c, d) sits on a c-face and a d-face, at a cell centre along the third
//! axis e. Along c and d an array holds n faces on a periodic axis (face n is face 0) and
//! n + 1 on a walled one (both walls); along e, n cells. Flat index x fastest. The pairs in
//! order are xy, xz, yz ([`PAIRS`]), the order of [`crate::variable_viscosity::ViscosityField`]'s
//! edge arrays.

use rayon::prelude::*;

use crate::mac::{AxisKind, MacLayout, MacVelocity};

/// The pairs (c, d), c < d, of the shear stresses, with the third axis e.
pub const PAIRS: [(usize, usize, usize); 3] = [(0, 1, 2), (0, 2, 1), (1, 2, 0)];

/// Index into [`PAIRS`] of the pair of axes `a` ≠ `b` (either order).
pub fn pair_of(a: usize, b: usize) -> usize {
    PAIRS.iter().position(|&(c, d, _)| (c, d) == (a.min(b), a.max(b))).expect("two different axes")
}

/// Faces per axis of a stress array: n along a periodic axis, n + 1 along a walled one.
pub fn faces(layout: &MacLayout, a: usize) -> usize {
    let n = layout.cells.n[a];
    if layout.kinds[a] == AxisKind::Periodic {
        n
    } else {
        n + 1
    }
}

/// Dimensions of the shear-stress array of pair `p`: faces along c and d, cells along e.
pub fn edge_dims(layout: &MacLayout, p: usize) -> [usize; 3] {
    let (c, d, e) = PAIRS[p];
    let mut dims = [0; 3];
    dims[c] = faces(layout, c);
    dims[d] = faces(layout, d);
    dims[e] = layout.cells.n[e];
    dims
}

/// Flat index (x fastest) of point `p` of an array of `dims`.
#[inline(always)]
pub fn flat(dims: [usize; 3], p: [usize; 3]) -> usize {
    p[0] + dims[0] * (p[1] + dims[1] * p[2])
}

/// Point of flat index `m` of an array of `dims`.
#[inline(always)]
pub fn point(dims: [usize; 3], m: usize) -> [usize; 3] {
    [m % dims[0], (m / dims[0]) % dims[1], m / (dims[0] * dims[1])]
}

/// How many walls the edge at `q` of pair `p` lies on (0, 1, or 2 for a corner).
#[inline(always)]
pub fn walls_at(layout: &MacLayout, p: usize, q: [usize; 3]) -> usize {
    let (c, d, _) = PAIRS[p];
    let on = |a: usize| layout.kinds[a] == AxisKind::Walls && (q[a] == 0 || q[a] == layout.cells.n[a]);
    usize::from(on(c)) + usize::from(on(d))
}

/// The six stress arrays of a layout.
#[derive(Clone, Debug, Default)]
pub struct StressArrays {
    /// τ_xx, τ_yy, τ_zz at the cell centres.
    pub normal: [Vec<f64>; 3],
    /// τ_xy, τ_xz, τ_yz on the edges ([`edge_dims`]).
    pub shear: [Vec<f64>; 3],
}

impl StressArrays {
    /// Zero stresses sized for `layout`.
    pub fn zeros(layout: &MacLayout) -> Self {
        let n = layout.cells.len();
        StressArrays { normal: [0, 1, 2].map(|_| vec![0.0; n]), shear: [0, 1, 2].map(|p| vec![0.0; edge_dims(layout, p).iter().product()]) }
    }

    /// Adds `scale` × (∇·τ) to every velocity row of `out`: for the unknown of component c
    /// at physical face q_c, (τ_cc(cell q_c) − τ_cc(cell q_c − 1))/h_c plus, per d ≠ c,
    /// (τ_cd(d-face q_d + 1) − τ_cd(d-face q_d))/h_d.
    ///
    /// # Panics
    /// If an array does not have the layout's size, or the layout has an inflow/outflow axis.
    pub fn add_divergence(&self, layout: &MacLayout, scale: f64, out: &mut MacVelocity) {
        assert!(!layout.kinds.contains(&AxisKind::InflowOutflow), "stresses are laid out for periodic and walled axes only");
        let cells = layout.cells;
        let n = cells.n;
        let ih = cells.h.map(|h| scale / h);
        for (c, res) in out.iter_mut().enumerate() {
            let g = layout.component[c];
            assert_eq!(res.len(), g.len(), "stress divergence: component {c} has the wrong length");
            let oc = layout.offset(c, c);
            let normal = &self.normal[c];
            assert_eq!(normal.len(), cells.len(), "stress divergence: τ_cc has the wrong length");
            let cross: Vec<(usize, &Vec<f64>, [usize; 3])> = (0..3)
                .filter(|&d| d != c)
                .map(|d| {
                    let p = pair_of(c, d);
                    let dims = edge_dims(layout, p);
                    assert_eq!(self.shear[p].len(), dims.iter().product::<usize>(), "stress divergence: τ of pair {p} has the wrong length");
                    (d, &self.shear[p], dims)
                })
                .collect();
            // Row by row along x: along y and z the neighbours are other rows (contiguous
            // slices); only the x direction of a periodic box wraps, at the row's end.
            res.par_chunks_mut(g.n[0] * g.n[1]).enumerate().for_each(|(k, slab)| {
                for (j, row) in slab.chunks_exact_mut(g.n[0]).enumerate() {
                    let mut q = [0, j, k];
                    q[c] += oc; // physical face index along c (x: the row's first)
                    if c == 0 {
                        let base = cells.idx(0, j, k);
                        let cells_row = &normal[base..base + n[0]];
                        for (i, r) in row.iter_mut().enumerate() {
                            // The cells above and below face p, wrapped (p ≤ n_x): no
                            // integer division per unknown.
                            let p = i + oc;
                            let above = if p == n[0] { 0 } else { p };
                            let below = if p == 0 { n[0] - 1 } else { p - 1 };
                            *r += (cells_row[above] - cells_row[below]) * ih[0];
                        }
                    } else {
                        let (mut above, mut below) = (q, q);
                        above[c] = q[c] % n[c];
                        below[c] = (q[c] + n[c] - 1) % n[c];
                        let (a, b) = (cells.idx(0, above[1], above[2]), cells.idx(0, below[1], below[2]));
                        for (i, r) in row.iter_mut().enumerate() {
                            *r += (normal[a + i] - normal[b + i]) * ih[c];
                        }
                    }
                    for &(d, sigma, dims) in &cross {
                        let mut lo = q;
                        lo[c] %= dims[c];
                        if d == 0 {
                            // Edges at x-faces i and i + 1 of the same row.
                            let base = flat(dims, [0, lo[1], lo[2]]);
                            for (i, r) in row.iter_mut().enumerate() {
                                let next = if i + 1 == dims[0] { 0 } else { i + 1 };
                                *r += (sigma[base + next] - sigma[base + i]) * ih[0];
                            }
                        } else {
                            let mut hi = lo;
                            hi[d] = (q[d] + 1) % dims[d];
                            let (l, h) = (flat(dims, lo), flat(dims, hi));
                            for (i, r) in row.iter_mut().enumerate() {
                                *r += (sigma[h + i] - sigma[l + i]) * ih[d];
                            }
                        }
                    }
                }
            });
        }
    }
}
