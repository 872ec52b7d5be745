//! Immersed-boundary kernels: spreading marker forces onto a staggered (MAC) grid field
//! and interpolating a grid field at marker positions (NUMERICS §3).
//!
//! # Discrete delta
//! `δ_h(x − X) = Π_a φ((x_a − X_a)/h_a) / h_a` with a 1-D kernel φ ([`Kernel::Peskin4`] or
//! [`Kernel::Roma3`]). Spreading adds `Σ_k F_k δ_h(x_node − X_k)` to every node, so
//! `Σ_nodes field · dV = Σ_k F_k` (dV = h_x h_y h_z) whenever no kernel weight is dropped;
//! interpolation returns `U(X_k) = Σ_nodes field · δ_h(x_node − X_k) · dV`. The two are
//! adjoint: `Σ_k F_k U(X_k) = Σ_nodes spread(F) · u · dV` for any `F`, `u` (also next to
//! bounded ends, where both drop the same weights).
//!
//! # Layout of a component field ([`FieldLayout`])
//! The box corner is the origin; cell `(i, j, k)` spans `[i h_x, (i+1) h_x] × …`. A
//! [`Staggering`] gives the node offset in cells per axis: 0 along its own axis and ½
//! along the others for a face component, ½ everywhere for cell centres. Node `i` along
//! axis `a` sits at `(i + offset_a) h_a`, except on a [`Boundary::Wall`] face axis
//! (below). The number of nodes along axis `a` ([`FieldLayout::dims`]) is
//! - `n_a` for cell centres (offset ½) on any axis, and for faces on a
//!   [`Boundary::Periodic`] axis (face `n_a` is face 0);
//! - `n_a + 1` for faces (offset 0) on a [`Boundary::Bounded`] axis: the faces
//!   `i = 0..=n_a`, **both boundary faces included** (x = 0 and x = L_x for u on an
//!   inflow/outflow axis);
//! - `n_a − 1` for faces on a [`Boundary::Wall`] axis: only the interior faces
//!   `1..=n_a − 1` are stored (array index `i` is the face at `(i + 1) h_a`); the wall
//!   faces carry given data (zero normal velocity) and are not in the array. This is the
//!   v/w layout of [`crate::mac`] (v: `n_x × (n_y − 1) × n_z` in the periodic channel).
//!
//! Arrays are flat with x fastest, like [`Grid::idx`], over these node counts. A solver
//! whose unknowns are yet another subset (e.g. u in x with the inflow face 0 given,
//! [`crate::Bc::DirichletNeumannNode`]) copies the slabs it owns.
//!
//! # Ends of the box
//! - **Periodic** axes wrap: the marker coordinate is reduced modulo the box length
//!   (markers may lie anywhere), and node indices are taken modulo the node count.
//! - **Bounded** and **Wall** axes: kernel weights at nodes not in the array are
//!   **dropped** — spreading adds nothing for them and interpolation reads nothing (no
//!   ghost reflection, no renormalisation). That is every node beyond the box, plus, on
//!   a Wall face axis, the two wall faces. The marker coordinate is used as given (not
//!   clamped). On a Bounded face axis the boundary faces are in the array and receive
//!   weight like any node.
//!
//!   Hence conservation of total force and exact reproduction of uniform/linear fields
//!   hold only when no weight is dropped. With half-width `s` = [`Kernel::support`]
//!   and a marker at distance `d` from an end along axis `a`, nothing is dropped iff
//!   - `d > (s − ½) h_a` on a cell-centre axis (Bounded or Wall),
//!   - `d > (s − 1) h_a` on a Bounded face axis,
//!   - `d ≥ s h_a` on a Wall face axis (nothing reaches the wall face).
//!
//!   The practical rule is therefore: keep markers at least `support` cells from walls;
//!   then every staggering conserves. [`FieldLayout::fully_supported`] checks the exact
//!   condition per marker, [`wall_clearance`] gives the distance in cells.
//!
//! Spreading is parallel over the field's z-planes, each plane taking the markers in index
//! order (bitwise deterministic, no write races: every node adds in the serial loop's
//! order); interpolation is parallel over markers with rayon (each output independent, so
//! also deterministic).

use rayon::prelude::*;

use crate::Grid;

/// A 1-D immersed-boundary kernel φ(r), r in grid cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// Peskin's 4-point kernel (support |r| < 2): partition of unity, even–odd condition
    /// (the even and the odd nodes each carry ½), zero first moment, Σφ² = 3/8.
    Peskin4,
    /// Roma, Peskin & Berger's 3-point kernel for staggered grids (support |r| < 3/2):
    /// partition of unity, zero first moment, Σφ² = 1/2.
    Roma3,
}

impl Kernel {
    /// Both kernels, for tests and tables.
    pub const ALL: [Kernel; 2] = [Kernel::Peskin4, Kernel::Roma3];

    /// The weight φ(r) for a distance `r` in cells (even in r, 0 outside the support).
    ///
    /// Peskin4: `(3 − 2|r| + √(1 + 4|r| − 4r²))/8` for |r| ≤ 1,
    /// `(5 − 2|r| − √(−7 + 12|r| − 4r²))/8` for 1 ≤ |r| ≤ 2.
    /// Roma3: `(1 + √(1 − 3r²))/3` for |r| ≤ ½,
    /// `(5 − 3|r| − √(1 − 3(1 − |r|)²))/6` for ½ ≤ |r| ≤ 3/2. A NaN gives NaN.
    #[inline]
    pub fn weight(self, r: f64) -> f64 {
        let a = r.abs();
        if a.is_nan() {
            return f64::NAN;
        }
        match self {
            Kernel::Peskin4 => {
                if a <= 1.0 {
                    (3.0 - 2.0 * a + (1.0 + 4.0 * a - 4.0 * a * a).sqrt()) * 0.125
                } else if a < 2.0 {
                    (5.0 - 2.0 * a - (-7.0 + 12.0 * a - 4.0 * a * a).sqrt()) * 0.125
                } else {
                    0.0
                }
            }
            Kernel::Roma3 => {
                if a <= 0.5 {
                    (1.0 + (1.0 - 3.0 * a * a).sqrt()) / 3.0
                } else if a < 1.5 {
                    let b = 1.0 - a;
                    (5.0 - 3.0 * a - (1.0 - 3.0 * b * b).sqrt()) / 6.0
                } else {
                    0.0
                }
            }
        }
    }

    /// Half-width of the support in cells: φ(r) = 0 for |r| ≥ support (2 for Peskin4,
    /// 1.5 for Roma3).
    pub fn support(self) -> f64 {
        match self {
            Kernel::Peskin4 => 2.0,
            Kernel::Roma3 => 1.5,
        }
    }

    /// Number of nodes per axis that can carry a nonzero weight (`2 × support`: 4 or 3).
    pub fn width(self) -> usize {
        match self {
            Kernel::Peskin4 => 4,
            Kernel::Roma3 => 3,
        }
    }
}

/// Where a component field's nodes sit in a cell (MAC staggering).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Staggering {
    /// x-faces (the u velocity / x force): offsets (0, ½, ½) cells.
    XFace,
    /// y-faces (v): offsets (½, 0, ½).
    YFace,
    /// z-faces (w): offsets (½, ½, 0).
    ZFace,
    /// Cell centres (pressure, indicator): offsets (½, ½, ½).
    Centre,
}

impl Staggering {
    /// All staggerings, for tests and tables.
    pub const ALL: [Staggering; 4] = [Staggering::XFace, Staggering::YFace, Staggering::ZFace, Staggering::Centre];

    /// The face staggering of velocity component `axis` (0 → u, 1 → v, 2 → w).
    ///
    /// # Panics
    /// If `axis > 2`.
    pub fn face(axis: usize) -> Self {
        match axis {
            0 => Staggering::XFace,
            1 => Staggering::YFace,
            2 => Staggering::ZFace,
            _ => panic!("axis {axis} out of range 0..3"),
        }
    }

    /// Node offset in cells per axis: node `i` along axis `a` is at `(i + offset[a]) h_a`.
    pub fn offset(self) -> [f64; 3] {
        match self {
            Staggering::XFace => [0.0, 0.5, 0.5],
            Staggering::YFace => [0.5, 0.0, 0.5],
            Staggering::ZFace => [0.5, 0.5, 0.0],
            Staggering::Centre => [0.5, 0.5, 0.5],
        }
    }
}

/// How an axis ends, as far as the kernels are concerned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Boundary {
    /// The axis is a ring of length `n h`: coordinates and node indices wrap.
    Periodic,
    /// The axis ends at 0 and `n h` (inflow, outflow, or walls whose boundary faces are
    /// stored): a face axis stores all `n + 1` faces, boundary faces included; kernel
    /// weights at nodes beyond the box are dropped (see the module docs).
    Bounded,
    /// The axis ends at walls at 0 and `n h` whose faces carry given data: a face axis
    /// stores only the `n − 1` interior faces (the [`crate::mac`] layout of v in y and
    /// w in z); weights on the wall faces and beyond are dropped. A cell-centre axis
    /// behaves as [`Boundary::Bounded`]. A Wall face axis with `n = 1` has no nodes.
    Wall,
}

/// The node layout of one component field: grid, staggering and the end type per axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldLayout {
    /// The cell grid (cell counts and spacing).
    pub grid: Grid,
    /// Where the nodes sit in a cell.
    pub stagger: Staggering,
    /// End type per axis.
    pub boundary: [Boundary; 3],
}

impl FieldLayout {
    /// The layout of a `stagger` field on `grid` with ends `boundary`.
    pub fn new(grid: Grid, stagger: Staggering, boundary: [Boundary; 3]) -> Self {
        Self { grid, stagger, boundary }
    }

    /// Node counts per axis: for a face axis (offset 0) `n_a + 1` if
    /// [`Boundary::Bounded`] (both boundary faces included), `n_a − 1` if
    /// [`Boundary::Wall`] (interior faces only), `n_a` if periodic; `n_a` for a
    /// cell-centre axis.
    pub fn dims(&self) -> [usize; 3] {
        let off = self.stagger.offset();
        let mut d = self.grid.n;
        for a in 0..3 {
            if off[a] == 0.0 {
                match self.boundary[a] {
                    Boundary::Periodic => {}
                    Boundary::Bounded => d[a] += 1,
                    Boundary::Wall => d[a] -= 1,
                }
            }
        }
        d
    }

    /// Position of array node 0 per axis, in cells: the staggering offset, plus 1 on a
    /// [`Boundary::Wall`] face axis (whose first stored face is face 1). Array node `i`
    /// along axis `a` sits at `(i + node_offset[a]) h_a`.
    pub fn node_offset(&self) -> [f64; 3] {
        let mut off = self.stagger.offset();
        for a in 0..3 {
            if off[a] == 0.0 && self.boundary[a] == Boundary::Wall {
                off[a] = 1.0;
            }
        }
        off
    }

    /// Total number of nodes (the required field length).
    pub fn len(&self) -> usize {
        let d = self.dims();
        d[0] * d[1] * d[2]
    }

    /// Always false: a layout over a valid grid has at least one node.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Flat index of node `(i, j, k)`, x fastest over [`FieldLayout::dims`].
    #[inline]
    pub fn idx(&self, i: usize, j: usize, k: usize) -> usize {
        let d = self.dims();
        debug_assert!(i < d[0] && j < d[1] && k < d[2]);
        i + d[0] * (j + d[1] * k)
    }

    /// Physical position of array node `(i, j, k)`: `((i + off_x) h_x, (j + off_y) h_y,
    /// (k + off_z) h_z)` with `off` = [`FieldLayout::node_offset`].
    pub fn node_position(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        let off = self.node_offset();
        let h = self.grid.h;
        [(i as f64 + off[0]) * h[0], (j as f64 + off[1]) * h[1], (k as f64 + off[2]) * h[2]]
    }

    /// Volume per node, `h_x h_y h_z` (the same for every node, boundary faces included).
    pub fn cell_volume(&self) -> f64 {
        self.grid.h[0] * self.grid.h[1] * self.grid.h[2]
    }

    /// True iff no nonzero kernel weight of a marker at `x` falls outside the array on
    /// any non-periodic axis, i.e. spreading it conserves its force exactly and
    /// interpolation at it reproduces linear fields. With `d` the distance to an end and
    /// `s` = [`Kernel::support`]: `d > (s − ½) h` on a cell-centre axis, `d > (s − 1) h`
    /// on a Bounded face axis, `d ≥ s h` on a Wall face axis, at both ends. Periodic
    /// axes always pass.
    pub fn fully_supported(&self, kernel: Kernel, x: [f64; 3]) -> bool {
        let off = self.node_offset();
        let dims = self.dims();
        let w = kernel.width() as i64;
        (0..3).all(|a| {
            if self.boundary[a] == Boundary::Periodic {
                return true;
            }
            let xi = x[a] / self.grid.h[a] - off[a];
            let (j0, ws) = axis_weights(kernel, xi);
            // Only nodes with a nonzero weight matter.
            (0..w).all(|m| {
                let j = j0 + m;
                ws[m as usize] == 0.0 || (j >= 0 && j < dims[a] as i64)
            })
        })
    }
}

/// Smallest distance, in cells of that axis, from `x` to a non-periodic end of the box
/// (`f64::INFINITY` if every axis is periodic; negative if `x` is outside). Markers with
/// `wall_clearance ≥ support` never put weight on or beyond an end, whatever the
/// staggering, so they are [`FieldLayout::fully_supported`] for every layout.
pub fn wall_clearance(grid: &Grid, boundary: [Boundary; 3], x: [f64; 3]) -> f64 {
    let ext = grid.extent();
    let mut d = f64::INFINITY;
    for a in 0..3 {
        if boundary[a] != Boundary::Periodic {
            d = d.min(x[a] / grid.h[a]).min((ext[a] - x[a]) / grid.h[a]);
        }
    }
    d
}

/// First node index and the `width` weights φ(ξ − j) for `j = j0, j0 + 1, …` at node
/// coordinate `ξ` (in cells, node j at ξ = j). Entries past the kernel width are 0.
#[inline]
fn axis_weights(kernel: Kernel, xi: f64) -> (i64, [f64; 4]) {
    let j0 = (xi - kernel.support()).floor() as i64 + 1;
    let mut w = [0.0; 4];
    for (m, wm) in w.iter_mut().enumerate().take(kernel.width()) {
        *wm = kernel.weight(xi - (j0 + m as i64) as f64);
    }
    (j0, w)
}

/// Node indices (or `usize::MAX` for dropped nodes) and weights along each axis for a
/// marker at `x`, and whether no nonzero weight was dropped
/// ([`FieldLayout::fully_supported`]).
#[inline]
fn stencil(kernel: Kernel, layout: &FieldLayout, dims: &[usize; 3], x: [f64; 3]) -> (Stencil, bool) {
    let off = layout.node_offset();
    let mut out = [([usize::MAX; 4], [0.0; 4]); 3];
    let mut supported = true;
    for a in 0..3 {
        let h = layout.grid.h[a];
        let xa = match layout.boundary[a] {
            Boundary::Periodic => x[a].rem_euclid(layout.grid.n[a] as f64 * h),
            Boundary::Bounded | Boundary::Wall => x[a],
        };
        let (j0, w) = axis_weights(kernel, xa / h - off[a]);
        let n = dims[a] as i64;
        for m in 0..kernel.width() {
            let j = j0 + m as i64;
            let idx = match layout.boundary[a] {
                Boundary::Periodic => Some(j.rem_euclid(n) as usize),
                Boundary::Bounded | Boundary::Wall => (j >= 0 && j < n).then_some(j as usize),
            };
            match idx {
                Some(i) => {
                    out[a].0[m] = i;
                    out[a].1[m] = w[m];
                }
                None => supported &= w[m] == 0.0,
            }
        }
    }
    (out, supported)
}

fn check_positions(positions: &[[f64; 3]]) {
    for (k, x) in positions.iter().enumerate() {
        assert!(x.iter().all(|c| c.is_finite()), "marker {k} has a non-finite position {x:?}");
    }
}

/// One marker's kernel support on a [`FieldLayout`]: per axis the node indices
/// (`usize::MAX` for dropped nodes and past the kernel width) and their weights.
type Stencil = [([usize; 4], [f64; 4]); 3];

/// The kernels of a set of markers on one [`FieldLayout`], computed once: what
/// [`spread`] and [`interpolate`] build for their call, kept for a caller that transfers
/// at the same positions more than once (the coupled step spreads its forces and
/// interpolates the new velocity at the same markers, and a further exchange of an
/// iterated step spreads and interpolates there again). Holds, per z-plane of the field,
/// the (marker, z-weight) pairs that reach it in marker order, so a plane's spread visits
/// only its own markers.
#[derive(Clone, Debug)]
pub struct Stencils {
    layout: FieldLayout,
    width: usize,
    per_marker: Vec<Stencil>,
    first_unsupported: Option<usize>,
    /// CSR over the z-planes: plane k's pairs are `plane_pairs[plane_start[k]..plane_start[k + 1]]`.
    plane_start: Vec<usize>,
    plane_pairs: Vec<(u32, u8)>,
}

impl Stencils {
    /// The kernels of the markers at `positions` (m) on `layout`.
    ///
    /// # Panics
    /// If a position is not finite, or there are more than `u32::MAX` markers.
    pub fn new(kernel: Kernel, layout: &FieldLayout, positions: &[[f64; 3]]) -> Self {
        check_positions(positions);
        assert!(positions.len() <= u32::MAX as usize, "too many markers");
        let dims = layout.dims();
        let width = kernel.width();
        let (per_marker, supported): (Vec<Stencil>, Vec<bool>) = positions.par_iter().with_min_len(64).map(|x| stencil(kernel, layout, &dims, *x)).unzip();
        let first_unsupported = supported.iter().position(|s| !s);
        // Counting sort by plane: each plane's pairs in marker order, then weight order
        // (the order of the plane loop this replaces, so every node adds as before).
        let mut plane_start = vec![0usize; dims[2] + 1];
        for [_, _, (iz, _)] in &per_marker {
            for &k in iz[..width].iter().filter(|&&k| k != usize::MAX) {
                plane_start[k + 1] += 1;
            }
        }
        for k in 0..dims[2] {
            plane_start[k + 1] += plane_start[k];
        }
        let mut fill = plane_start.clone();
        let mut plane_pairs = vec![(0u32, 0u8); plane_start[dims[2]]];
        for (m, [_, _, (iz, _)]) in per_marker.iter().enumerate() {
            for (c, &k) in iz[..width].iter().enumerate() {
                if k != usize::MAX {
                    plane_pairs[fill[k]] = (m as u32, c as u8);
                    fill[k] += 1;
                }
            }
        }
        Stencils { layout: *layout, width, per_marker, first_unsupported, plane_start, plane_pairs }
    }

    /// The first marker that is not [`FieldLayout::fully_supported`] (a nonzero weight
    /// dropped at a non-periodic end), if any.
    pub fn first_unsupported(&self) -> Option<usize> {
        self.first_unsupported
    }

    /// The number of markers.
    pub fn len(&self) -> usize {
        self.per_marker.len()
    }

    /// True when there are no markers.
    pub fn is_empty(&self) -> bool {
        self.per_marker.is_empty()
    }

    /// The layout the kernels are on.
    pub fn layout(&self) -> &FieldLayout {
        &self.layout
    }

    /// [`spread`] of `values` (one per marker) into `field` with these kernels.
    ///
    /// # Panics
    /// If `values.len() != self.len()` or `field.len() != self.layout().len()`.
    pub fn spread(&self, values: &[f64], field: &mut [f64]) {
        assert_eq!(self.per_marker.len(), values.len(), "one value per marker");
        assert_eq!(field.len(), self.layout.len(), "field length must match the layout");
        let dims = self.layout.dims();
        let inv_dv = 1.0 / self.layout.cell_volume();
        let w = self.width;
        field.par_chunks_mut(dims[0] * dims[1]).enumerate().for_each(|(k, plane)| {
            for &(m, c) in &self.plane_pairs[self.plane_start[k]..self.plane_start[k + 1]] {
                let [(ix, wx), (iy, wy), (_, wz)] = &self.per_marker[m as usize];
                let fz = values[m as usize] * inv_dv * wz[c as usize];
                for b in 0..w {
                    if iy[b] == usize::MAX {
                        continue;
                    }
                    let fyz = fz * wy[b];
                    let row = dims[0] * iy[b];
                    for a in 0..w {
                        if ix[a] != usize::MAX {
                            plane[row + ix[a]] += fyz * wx[a];
                        }
                    }
                }
            }
        });
    }

    /// [`interpolate`] of `field` at the markers into `out` with these kernels.
    ///
    /// # Panics
    /// If `out.len() != self.len()` or `field.len() != self.layout().len()`.
    pub fn interpolate(&self, field: &[f64], out: &mut [f64]) {
        assert_eq!(self.per_marker.len(), out.len(), "one output per marker");
        assert_eq!(field.len(), self.layout.len(), "field length must match the layout");
        let dims = self.layout.dims();
        let w = self.width;
        out.par_iter_mut().with_min_len(64).zip(self.per_marker.par_iter()).for_each(|(o, [(ix, wx), (iy, wy), (iz, wz)])| {
            let mut sum = 0.0;
            for c in 0..w {
                if iz[c] == usize::MAX {
                    continue;
                }
                let mut sz = 0.0;
                for b in 0..w {
                    if iy[b] == usize::MAX {
                        continue;
                    }
                    let row = dims[0] * (iy[b] + dims[1] * iz[c]);
                    let mut sy = 0.0;
                    for a in 0..w {
                        if ix[a] != usize::MAX {
                            sy += field[row + ix[a]] * wx[a];
                        }
                    }
                    sz += sy * wy[b];
                }
                sum += sz * wz[c];
            }
            *o = sum;
        });
    }
}

/// Adds `Σ_k values[k] δ_h(x_node − positions[k])` to `field` (a [`FieldLayout`] array),
/// so that `Σ field · dV` grows by `Σ_k values[k]` when every marker is
/// [`FieldLayout::fully_supported`]; on bounded axes weights beyond the array are
/// dropped, on periodic axes they wrap (module docs). `values[k]` is the marker's total
/// force component (force density × its area weight), in N for a force field in N/m³.
///
/// Parallel over the field's z-planes, each taking its markers in index order: every node
/// adds its markers' contributions in the same order whatever the thread count, so the
/// result is bitwise reproducible (and the serial loop's). [`Stencils::spread`] does the
/// same with kernels computed once.
///
/// # Panics
/// If `positions.len() != values.len()`, `field.len() != layout.len()`, or a position
/// is not finite.
pub fn spread(kernel: Kernel, layout: &FieldLayout, positions: &[[f64; 3]], values: &[f64], field: &mut [f64]) {
    assert_eq!(positions.len(), values.len(), "one value per marker");
    assert_eq!(field.len(), layout.len(), "field length must match the layout");
    Stencils::new(kernel, layout, positions).spread(values, field);
}

/// Writes `out[k] = Σ_nodes field · δ_h(x_node − positions[k]) · dV` (= Σ field Π φ),
/// the adjoint of [`spread`]: the same weights, the same dropping/wrapping. Exact for
/// uniform and linear fields at fully supported markers (partition of unity and zero
/// first moment), up to round-off. [`Stencils::interpolate`] does the same with kernels
/// computed once.
///
/// Parallel over markers (rayon); deterministic.
///
/// # Panics
/// If `positions.len() != out.len()`, `field.len() != layout.len()`, or a position is
/// not finite.
pub fn interpolate(kernel: Kernel, layout: &FieldLayout, field: &[f64], positions: &[[f64; 3]], out: &mut [f64]) {
    assert_eq!(positions.len(), out.len(), "one output per marker");
    assert_eq!(field.len(), layout.len(), "field length must match the layout");
    Stencils::new(kernel, layout, positions).interpolate(field, out);
}

/// Spreads vector forces onto the three MAC face fields `[u, v, w]` (x-, y-, z-faces),
/// component `a` of `forces[k]` onto `fields[a]` with [`Staggering::face`]`(a)`; see
/// [`spread`].
///
/// # Panics
/// As [`spread`], per component.
pub fn spread_vector(kernel: Kernel, grid: &Grid, boundary: [Boundary; 3], positions: &[[f64; 3]], forces: &[[f64; 3]], fields: [&mut [f64]; 3]) {
    assert_eq!(positions.len(), forces.len(), "one force per marker");
    let mut comp = vec![0.0; forces.len()];
    for (a, field) in fields.into_iter().enumerate() {
        for (c, f) in comp.iter_mut().zip(forces) {
            *c = f[a];
        }
        let layout = FieldLayout::new(*grid, Staggering::face(a), boundary);
        spread(kernel, &layout, positions, &comp, field);
    }
}

/// Interpolates the three MAC face fields `[u, v, w]` at the markers: `out[k][a]` from
/// `fields[a]` with [`Staggering::face`]`(a)`; see [`interpolate`].
///
/// # Panics
/// As [`interpolate`], per component.
pub fn interpolate_vector(kernel: Kernel, grid: &Grid, boundary: [Boundary; 3], fields: [&[f64]; 3], positions: &[[f64; 3]], out: &mut [[f64; 3]]) {
    assert_eq!(positions.len(), out.len(), "one output per marker");
    let mut comp = vec![0.0; positions.len()];
    for (a, field) in fields.into_iter().enumerate() {
        let layout = FieldLayout::new(*grid, Staggering::face(a), boundary);
        interpolate(kernel, &layout, field, positions, &mut comp);
        for (o, c) in out.iter_mut().zip(&comp) {
            o[a] = *c;
        }
    }
}
