//! Lagrangian markers on a [`MacLayout`]: spreading marker forces into the body
//! acceleration of the Navier–Stokes step and interpolating the velocity at the markers
//! (NUMERICS §3), with the [`ib`](crate::ib) kernels, for every backend.
//!
//! Each velocity component is a [`FieldLayout`] with the ends of its axis kinds
//! (periodic → [`Boundary::Periodic`], walls → [`Boundary::Wall`], inflow/outflow →
//! [`Boundary::Bounded`]). The one mismatch with the solver's arrays is u on an
//! inflow/outflow axis: the IB layout holds the faces 0..n_x, the solver the unknown faces
//! 1..n_x (face 0 carries the inflow). Interpolation reads face 0 from the boundary values;
//! spreading drops the weight that falls on face 0 (a Dirichlet face takes no force), and
//! [`SpreadReport`] says how much force did not reach the unknowns (zero for markers
//! farther than the kernel support from every non-periodic end: action = reaction).

use rayon::prelude::*;

use std::sync::{Arc, Mutex};

use crate::ib::{Boundary, FieldLayout, Kernel, Staggering, Stencils};
use crate::mac::{AxisKind, BoundaryValues, MacLayout, MacVelocity};

/// Chunk length of the grid force's sum (fixed: the same bits on any machine).
const SUM_CHUNK: usize = 1 << 14;

/// The IB view of a MAC layout.
#[derive(Clone, Debug)]
pub struct MarkerGrid {
    layout: MacLayout,
    kernel: Kernel,
    fields: [FieldLayout; 3],
    last: LastStencils,
}

/// The kernels of the last positions a [`MarkerGrid`] transferred at, per component: a
/// coupled step spreads and interpolates at the same markers (and a further exchange of
/// an iterated step there again), so each set is computed once. Compared by value: other
/// positions compute their own.
#[derive(Debug, Default)]
struct LastStencils(Mutex<Option<Arc<StencilSet>>>);

/// The three components' kernels at `positions`.
#[derive(Debug)]
struct StencilSet {
    positions: Vec<[f64; 3]>,
    components: [Stencils; 3],
}

impl Clone for LastStencils {
    fn clone(&self) -> Self {
        LastStencils(Mutex::new(self.0.lock().map(|last| last.clone()).unwrap_or(None)))
    }
}

/// What a spread put on the grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpreadReport {
    /// Σ_k F_k over the markers (N).
    pub marker_force_n: [f64; 3],
    /// Σ over the solver's unknowns of ρ a dV (N): the force the fluid receives.
    pub grid_force_n: [f64; 3],
    /// |grid − marker| / Σ_k |F_k| (max over components; 0 when all forces are 0).
    pub relative_residual: f64,
}

impl MarkerGrid {
    /// The IB view of `layout` with `kernel`.
    pub fn new(layout: MacLayout, kernel: Kernel) -> Self {
        let boundary = layout.kinds.map(|k| match k {
            AxisKind::Periodic => Boundary::Periodic,
            AxisKind::Walls => Boundary::Wall,
            AxisKind::InflowOutflow => Boundary::Bounded,
        });
        let fields = [0, 1, 2].map(|c| FieldLayout::new(layout.cells, Staggering::face(c), boundary));
        MarkerGrid { layout, kernel, fields, last: LastStencils::default() }
    }

    /// The three components' kernels at `positions` (the last ones' when they are the same).
    fn stencils(&self, positions: &[[f64; 3]]) -> Arc<StencilSet> {
        // A poisoned lock only means a panic elsewhere mid-update: rebuild.
        let mut last = self.last.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        match last.as_ref() {
            Some(set) if set.positions.as_slice() == positions => set.clone(),
            _ => {
                let set = Arc::new(StencilSet {
                    positions: positions.to_vec(),
                    components: [0, 1, 2].map(|c| Stencils::new(self.kernel, &self.fields[c], positions)),
                });
                *last = Some(set.clone());
                set
            }
        }
    }

    /// The kernel.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The IB layouts of the three velocity components (u's with the inflow face, if any).
    pub fn field_layouts(&self) -> &[FieldLayout; 3] {
        &self.fields
    }

    /// True when u's IB array has one more face along x than the solver's (inflow face 0).
    fn has_inflow_face(&self) -> bool {
        self.layout.kinds[0] == AxisKind::InflowOutflow
    }

    /// Spreads the marker forces `forces` (N) at `positions` (m) into the body acceleration
    /// `accel` (m/s², force density / `rho`) of the step, overwriting it.
    ///
    /// # Panics
    /// If the lengths differ, `accel` does not have the layout's sizes, or a position is
    /// not finite.
    pub fn spread_forces(&self, positions: &[[f64; 3]], forces: &[[f64; 3]], rho: f64, accel: &mut MacVelocity) -> SpreadReport {
        assert_eq!(positions.len(), forces.len(), "one force per marker");
        let dv = self.layout.cells.h.iter().product::<f64>();
        for (c, out) in accel.iter().enumerate() {
            assert_eq!(out.len(), self.layout.component[c].len(), "accel component {c} has the wrong length");
        }
        let stencils = self.stencils(positions);
        // The three components are independent: one task each (each spread adds in marker
        // order and each sum runs serially: the bits do not depend on the thread count).
        let per_component: Vec<(f64, f64, f64)> = accel
            .par_iter_mut()
            .enumerate()
            .map(|(c, out)| {
                let values: Vec<f64> = forces.iter().map(|f| f[c]).collect();
                let marker = values.iter().sum::<f64>();
                let scale = values.iter().map(|v| v.abs()).sum::<f64>();
                if c == 0 && self.has_inflow_face() {
                    let mut field = vec![0.0; self.fields[c].len()];
                    stencils.components[c].spread(&values, &mut field);
                    copy_without_first_face(&self.fields[0], &field, out);
                } else {
                    // The IB field is the component's own grid: spread in place.
                    out.fill(0.0);
                    stencils.components[c].spread(&values, out);
                }
                // Fixed chunks summed in order, the same bits as before the division.
                let grid = out.chunks(SUM_CHUNK).map(|chunk| chunk.iter().sum::<f64>()).sum::<f64>() * dv;
                out.iter_mut().for_each(|a| *a /= rho);
                (marker, scale, grid)
            })
            .collect();
        let marker = [0, 1, 2].map(|c| per_component[c].0);
        let grid = [0, 1, 2].map(|c| per_component[c].2);
        let scale = per_component.iter().fold(0.0, |s, p| s + p.1);
        let residual = (0..3).map(|c| (grid[c] - marker[c]).abs()).fold(0.0, f64::max);
        SpreadReport { marker_force_n: marker, grid_force_n: grid, relative_residual: if scale > 0.0 { residual / scale } else { 0.0 } }
    }

    /// Interpolates the velocity `vel` (with the boundary values `boundary`, which give u
    /// on the inflow face) at `positions` (m), into `out` (m/s).
    ///
    /// # Panics
    /// If the lengths differ or a position is not finite.
    pub fn interpolate_velocity(&self, vel: &MacVelocity, boundary: &BoundaryValues, positions: &[[f64; 3]], out: &mut [[f64; 3]]) {
        assert_eq!(positions.len(), out.len(), "one output per marker");
        let stencils = self.stencils(positions);
        let mut comp = vec![0.0; positions.len()];
        for c in 0..3 {
            if c == 0 && self.has_inflow_face() {
                let field = with_inflow_face(&self.fields[0], &vel[0], &boundary.inflow);
                stencils.components[0].interpolate(&field, &mut comp);
            } else {
                stencils.components[c].interpolate(&vel[c], &mut comp);
            }
            for (o, v) in out.iter_mut().zip(&comp) {
                o[c] = *v;
            }
        }
    }

    /// True when every marker is farther than the kernel support from every non-periodic
    /// end for every component (spreading then conserves force exactly and interpolation
    /// is exact for linear fields). Returns the index of the first marker that is not.
    ///
    /// # Panics
    /// If a position is not finite.
    pub fn first_unsupported(&self, positions: &[[f64; 3]]) -> Option<usize> {
        self.stencils(positions).components.iter().filter_map(Stencils::first_unsupported).min()
    }
}

/// The IB u array (faces 0..n_x) → the solver's (faces 1..n_x).
fn copy_without_first_face(ib: &FieldLayout, field: &[f64], out: &mut [f64]) {
    let [n, _, _] = ib.dims();
    for (dst, src) in out.chunks_exact_mut(n - 1).zip(field.chunks_exact(n)) {
        dst.copy_from_slice(&src[1..]);
    }
}

/// The solver's u (faces 1..n_x) with face 0 from the inflow values (n_y × n_z).
fn with_inflow_face(ib: &FieldLayout, u: &[f64], inflow: &[f64]) -> Vec<f64> {
    let [n, _, _] = ib.dims();
    let mut field = vec![0.0; ib.len()];
    for (r, (dst, src)) in field.chunks_exact_mut(n).zip(u.chunks_exact(n - 1)).enumerate() {
        dst[0] = inflow.get(r).copied().unwrap_or(0.0);
        dst[1..].copy_from_slice(src);
    }
    field
}
