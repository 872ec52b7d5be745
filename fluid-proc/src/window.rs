//! A decimated window of the velocity field at cell centres, around a point: what the
//! recorder receives to draw co-moving streamlines and what the VTK export writes as
//! `.vti` image data. The window has a fixed lattice for the whole run (its origin moves
//! with the cell, in whole cells), so frames of one run all have the same size. Along a
//! periodic x the window follows the cell across the wraps: it straddles the box's seam and
//! its origin is in the cell's unwrapped frame (the membrane's coordinates), so co-moving
//! streamlines stay around a cell that has crossed x = L_x.

use crate::mac::{AxisKind, MacLayout};
use crate::ns::NavierStokes;

/// A box of cell centres: every `stride`-th cell from `first` along each axis, `dims`
/// points per axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FlowWindow {
    /// Cell index of the first lattice point per axis.
    pub first: [usize; 3],
    /// Lattice points per axis.
    pub dims: [usize; 3],
    /// Cells between two lattice points (the decimation), the same on every axis.
    pub stride: usize,
    /// Box lengths L_x between the unwrapped frame and the box along a periodic x: the
    /// first lattice point is cell `first[0]` of the box, at `first[0] + wraps n_x` cells
    /// in the unwrapped frame (0 for a window inside the box).
    pub wraps: i64,
}

impl FlowWindow {
    /// The lattice of a window on `layout` with spacing close to `spacing_m` (a whole
    /// number of cells of the finest axis, at least 1), `half_length_m` either side of the
    /// centre along x (clipped to the box), the whole cross-section in y and z. Its origin
    /// is placed by [`FlowWindow::centred_on`].
    pub fn sized(layout: &MacLayout, spacing_m: f64, half_length_m: f64) -> FlowWindow {
        let n = layout.cells.n;
        let hmin = layout.cells.h.iter().cloned().fold(f64::INFINITY, f64::min);
        let stride = ((spacing_m / hmin).round() as usize).max(1);
        let along = |a: usize, len_cells: usize| len_cells.min(n[a]).div_ceil(stride).max(1);
        let half_cells = (half_length_m / layout.cells.h[0]).ceil() as usize;
        let dims = [along(0, 2 * half_cells + 1), along(1, n[1]), along(2, n[2])];
        // Centre the lattice in the cross-section.
        let first = [0, 1, 2].map(|a| (n[a] - (dims[a] - 1) * stride - 1) / 2);
        FlowWindow { first, dims, stride, wraps: 0 }
    }

    /// The same lattice moved along x so that its middle point is the cell containing
    /// `x_m`: clipped so the window stays inside the box, or, along a periodic x, wrapped
    /// (`x_m` unwrapped, any value; the window may straddle the seam).
    pub fn centred_on(self, layout: &MacLayout, x_m: f64) -> FlowWindow {
        let n = layout.cells.n[0];
        let span = (self.dims[0] - 1) * self.stride;
        if layout.kinds[0] == AxisKind::Periodic {
            let first = (x_m / layout.cells.h[0]).floor() as i64 - (span / 2) as i64;
            let n = n as i64;
            return FlowWindow { first: [first.rem_euclid(n) as usize, self.first[1], self.first[2]], wraps: first.div_euclid(n), ..self };
        }
        let cell = ((x_m / layout.cells.h[0]).floor().max(0.0) as usize).min(n - 1);
        let first_x = cell.saturating_sub(span / 2).min(n - 1 - span);
        FlowWindow { first: [first_x, self.first[1], self.first[2]], wraps: 0, ..self }
    }

    /// Number of lattice points.
    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    /// True for a window without points (never built by [`FlowWindow::sized`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Position (m) of the first lattice point (a cell centre, box corner at the origin; in
    /// the unwrapped frame along a periodic x).
    pub fn origin_m(&self, layout: &MacLayout) -> [f64; 3] {
        let mut o = [0, 1, 2].map(|a| (self.first[a] as f64 + 0.5) * layout.cells.h[a]);
        o[0] += self.wraps as f64 * layout.cells.n[0] as f64 * layout.cells.h[0];
        o
    }

    /// Spacing (m) of the lattice per axis.
    pub fn spacing_m(&self, layout: &MacLayout) -> [f64; 3] {
        layout.cells.h.map(|h| h * self.stride as f64)
    }

    /// The velocity (m/s) at every lattice point, x fastest, `[u, v, w]` per point: the mean
    /// of each component's two faces of the cell, walls and inflow from the solver's
    /// current boundary values.
    pub fn sample(&self, ns: &NavierStokes, out: &mut Vec<f64>) {
        let layout = &ns.layout;
        let padded: Vec<_> = (0..3)
            .map(|c| {
                let mut p = layout.padded_component(c);
                layout.pad(Some(c), &ns.vel[c], &ns.boundary, &mut p);
                p
            })
            .collect();
        out.clear();
        out.reserve(3 * self.len());
        // Along a periodic x the lattice wraps into the box (a cell's upper face, index n_x,
        // is the padded copy's ghost).
        let nx = layout.cells.n[0];
        let x_index = |i: usize| if layout.kinds[0] == AxisKind::Periodic { (self.first[0] + i * self.stride) % nx } else { self.first[0] + i * self.stride };
        for k in 0..self.dims[2] {
            for j in 0..self.dims[1] {
                for i in 0..self.dims[0] {
                    let p = [x_index(i) as isize, (self.first[1] + j * self.stride) as isize, (self.first[2] + k * self.stride) as isize];
                    for (c, pc) in padded.iter().enumerate() {
                        let mut next = p;
                        next[c] += 1;
                        out.push(0.5 * (pc.at(p) + pc.at(next)));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use crate::mac::AxisKind;

    fn layout() -> MacLayout {
        MacLayout::new(Grid::new([40, 10, 8], [0.5e-6; 3]).unwrap(), [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls]).unwrap()
    }

    #[test]
    fn the_window_is_decimated_clipped_and_follows_the_centre() {
        let l = layout();
        let w = FlowWindow::sized(&l, 1.0e-6, 4.0e-6);
        assert_eq!(w.stride, 2);
        assert_eq!(w.dims, [9, 5, 4]);
        let c = w.centred_on(&l, 10.1e-6);
        // The middle point is cell 20 (x = 10.25 µm).
        assert_eq!(c.first[0] + (c.dims[0] - 1) / 2 * c.stride, 20);
        // Near the ends of an inflow/outflow channel it is clipped inside the box.
        let ch = MacLayout::new(Grid::new([40, 10, 8], [0.5e-6; 3]).unwrap(), [AxisKind::InflowOutflow, AxisKind::Walls, AxisKind::Walls]).unwrap();
        let wc = FlowWindow::sized(&ch, 1.0e-6, 4.0e-6);
        assert_eq!(wc.centred_on(&ch, 0.0).first[0], 0);
        let end = wc.centred_on(&ch, 19.9e-6);
        assert_eq!(end.first[0] + (end.dims[0] - 1) * end.stride, 39);
        // A window longer than the box is the whole box.
        assert_eq!(FlowWindow::sized(&l, 0.5e-6, 1.0).dims[0], 40);
    }

    /// A cell that has crossed the periodic box's end (unwrapped x = 1.3 L_x) and one at the
    /// seam (x = 0.2 µm): the window's middle point is the cell's (unwrapped) position, and
    /// every lattice point samples the periodic field u = sin(2πx/L_x) at its unwrapped x.
    #[test]
    fn along_a_periodic_axis_the_window_follows_the_cell_across_the_wrap() {
        let l = layout();
        let lx = 40.0 * 0.5e-6;
        let mut ns = NavierStokes::new(l.clone(), 1e-6, 1e-6, crate::ns::TimeScheme::Bdf2).unwrap();
        let g = l.component[0];
        for (idx, val) in ns.vel[0].iter_mut().enumerate() {
            *val = (2.0 * std::f64::consts::PI * l.position(0, g.ijk(idx))[0] / lx).sin();
        }
        let w = FlowWindow::sized(&l, 1.0e-6, 4.0e-6);
        for x in [1.3 * lx, 0.2e-6, -0.7 * lx] {
            let c = w.centred_on(&l, x);
            let o = c.origin_m(&l);
            let h = c.spacing_m(&l);
            let middle = o[0] + ((c.dims[0] - 1) / 2) as f64 * h[0];
            assert!((middle - x).abs() <= 0.5e-6 + 1e-12, "x = {x}: the middle point is at {middle}");
            let mut out = Vec::new();
            c.sample(&ns, &mut out);
            for i in 0..c.dims[0] {
                // u at a cell centre: the mean of its two faces, x_c ± h/2.
                let xc = o[0] + i as f64 * h[0];
                let want = 0.5 * ((2.0 * std::f64::consts::PI * (xc - 0.25e-6) / lx).sin() + (2.0 * std::f64::consts::PI * (xc + 0.25e-6) / lx).sin());
                assert!((out[3 * i] - want).abs() < 1e-12, "x = {x}, point {i}: {} against {want}", out[3 * i]);
            }
        }
    }

    /// A linear field on the faces (u = a y, v = b y, w = c x) is exact at the cell centres,
    /// walls included (v = 0 on the wall faces is the boundary value, and b y vanishes there
    /// only at y = 0: the top wall's ghost carries the wall value 0, so the last row of
    /// cells averages b y_face with 0 and the test avoids it).
    #[test]
    fn sampling_averages_the_two_faces_of_each_cell() {
        let l = layout();
        let mut ns = NavierStokes::new(l.clone(), 1e-6, 1e-6, crate::ns::TimeScheme::Bdf2).unwrap();
        let (a, b, c) = (3.0, -2.0, 0.5);
        for comp in 0..3 {
            let g = l.component[comp];
            for (idx, val) in ns.vel[comp].iter_mut().enumerate() {
                let x = l.position(comp, g.ijk(idx));
                *val = match comp {
                    0 => a * x[1],
                    1 => b * x[1],
                    _ => c * x[0],
                };
            }
        }
        let w = FlowWindow { first: [3, 1, 1], dims: [4, 3, 2], stride: 2, wraps: 0 };
        let mut out = Vec::new();
        w.sample(&ns, &mut out);
        assert_eq!(out.len(), 3 * w.len());
        let o = w.origin_m(&l);
        let h = w.spacing_m(&l);
        for k in 0..2 {
            for j in 0..3 {
                for i in 0..4 {
                    let p = [o[0] + i as f64 * h[0], o[1] + j as f64 * h[1], o[2] + k as f64 * h[2]];
                    let n = i + 4 * (j + 3 * k);
                    let want = [a * p[1], b * p[1], c * p[0]];
                    for d in 0..3 {
                        assert!((out[3 * n + d] - want[d]).abs() < 1e-12, "point {n} comp {d}: {} vs {}", out[3 * n + d], want[d]);
                    }
                }
            }
        }
    }
}
