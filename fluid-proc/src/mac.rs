//! The staggered MAC discretisation of a box with a boundary kind per axis, shared by the
//! three fluid backends:
//!
//! | backend | x | y | z |
//! |---|---|---|---|
//! | `periodic-channel` | [`AxisKind::Periodic`] | [`AxisKind::Walls`] | [`AxisKind::Walls`] |
//! | `channel` | [`AxisKind::InflowOutflow`] | [`AxisKind::Walls`] | [`AxisKind::Walls`] |
//! | `shear` | [`AxisKind::Periodic`] | [`AxisKind::Periodic`] | [`AxisKind::Walls`] (moving in x) |
//!
//! Unknowns (cells n = [n_x, n_y, n_z], spacing h, flat arrays x fastest): component c of
//! the velocity sits on the c-faces and at cell centres along the other two axes; the
//! pressure at cell centres. Along its own axis a component stores
//! - `Periodic`: the n faces 0..n−1 (face n is face 0);
//! - `Walls`: the n−1 interior faces 1..n−1 (the wall faces carry the wall's normal
//!   velocity, zero);
//! - `InflowOutflow` (x only): the n faces 1..n (face 0 carries the inflow u = U(t) f(y,z);
//!   face n, the outflow, is unknown with the do-nothing condition ∂u/∂x = 0).
//!
//! Every stencil works on [`Padded`] copies: the interior plus one ghost layer per side,
//! addressed by *physical* index (face index along the component's axis, cell index
//! along the others), filled by the ghost rule of each (component, axis, side):
//!
//! | axis kind | normal component, low / high | tangential component, low / high | pressure |
//! |---|---|---|---|
//! | `Periodic` | wrap | wrap | wrap |
//! | `Walls` | wall face = 0 / 0 | 2 g − u₀ / 2 g − u_{n−1} (g: wall velocity) | mirror / mirror |
//! | `InflowOutflow` | face 0 = inflow / u_{n+1} = u_{n−1} | −u₀ / u_{n−1} | mirror / −p_{n−1} (p = 0 at the outflow face) |
//!
//! With homogeneous data these are exactly the [`Bc`] rules of the transform solver
//! ([`MacLayout::velocity_bc`], [`MacLayout::pressure_bc`]), so the 7-point stencil on a
//! padded field is the transform solver's operator, and D·G is its Poisson operator: the
//! projected velocity is divergence-free to round-off.

use std::sync::{Arc, OnceLock};

use rayon::prelude::*;

use crate::transforms::Bc;
use crate::{FluidError, Grid};

/// The boundary kind of one axis of the box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AxisKind {
    /// Periodic.
    Periodic,
    /// No-slip walls at both ends (tangential velocity: the wall's, [`BoundaryValues::wall`]).
    Walls,
    /// Velocity inflow at the low end, do-nothing outflow at the high end (x only).
    InflowOutflow,
}

/// Velocity components of a MAC field, `[u, v, w]` (m/s), each on its own grid
/// ([`MacLayout::component`]).
pub type MacVelocity = [Vec<f64>; 3];

/// Time-dependent boundary data (m/s).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BoundaryValues {
    /// Inflow u on the face x = 0 at the cell-centred (y, z) points, n_y × n_z (y fastest);
    /// empty unless axis 0 is [`AxisKind::InflowOutflow`].
    pub inflow: Vec<f64>,
    /// Velocity of the walls, `wall[axis][side]` (side 0 low, 1 high); only the tangential
    /// components of a [`AxisKind::Walls`] axis are used.
    pub wall: [[[f64; 3]; 2]; 3],
}

impl BoundaryValues {
    /// Walls at rest and no inflow.
    pub fn at_rest(layout: &MacLayout) -> Self {
        let inflow = if layout.kinds[0] == AxisKind::InflowOutflow { vec![0.0; layout.cells.n[1] * layout.cells.n[2]] } else { Vec::new() };
        BoundaryValues { inflow, wall: [[[0.0; 3]; 2]; 3] }
    }
}

/// A copy of one unknown with one ghost layer per side, addressed by physical index.
#[derive(Clone, Debug)]
pub struct Padded {
    /// Physical index of the first stored point per axis (−1 or 0).
    pub lo: [isize; 3],
    /// Stored points per axis (interior + 2).
    pub dims: [usize; 3],
    /// Values, x fastest.
    pub data: Vec<f64>,
    base: isize,
}

impl Padded {
    fn new(interior: [usize; 3], offset: [usize; 3]) -> Self {
        let (lo, dims, base) = Self::shape(interior, offset);
        Padded { lo, dims, data: vec![0.0; dims[0] * dims[1] * dims[2]], base }
    }

    /// (lo, dims, base) of the padded copy of `interior` points whose first has physical
    /// index `offset`.
    fn shape(interior: [usize; 3], offset: [usize; 3]) -> ([isize; 3], [usize; 3], isize) {
        let dims = interior.map(|n| n + 2);
        let lo = offset.map(|o| o as isize - 1);
        let base = -(lo[0] + dims[0] as isize * (lo[1] + dims[1] as isize * lo[2]));
        (lo, dims, base)
    }

    /// Flat index of physical point `p`.
    #[inline(always)]
    pub fn index(&self, p: [isize; 3]) -> usize {
        flat_index(self.base, self.dims, p)
    }

    /// Value at physical point `p`.
    #[inline(always)]
    pub fn at(&self, p: [isize; 3]) -> f64 {
        self.data[self.index(p)]
    }

    /// Stride of one step along axis `a` in `data`.
    #[inline(always)]
    pub fn stride(&self, a: usize) -> usize {
        match a {
            0 => 1,
            1 => self.dims[0],
            _ => self.dims[0] * self.dims[1],
        }
    }
}

#[inline(always)]
fn flat_index(base: isize, dims: [usize; 3], p: [isize; 3]) -> usize {
    (base + p[0] + dims[0] as isize * (p[1] + dims[1] as isize * p[2])) as usize
}

/// A ghost rule: ghost = the boundary value `data` + `coef` × the stored point at physical
/// index `from` along the padded axis.
#[derive(Clone, Copy, Debug)]
struct Ghost {
    from: isize,
    coef: f64,
    data: GhostData,
}

/// Where a ghost's boundary value comes from: the rules depend on the layout only, the
/// values on the step's [`BoundaryValues`].
#[derive(Clone, Copy, Debug)]
enum GhostData {
    /// None (zero).
    Zero,
    /// 2 g, g = `wall[axis][side][component]` (a tangential velocity's no-slip ghost).
    Wall { axis: usize, side: usize, component: usize },
    /// `inflow[index]` (zero when the values carry no inflow).
    Inflow(usize),
}

impl GhostData {
    #[inline(always)]
    fn value(self, bv: &BoundaryValues) -> f64 {
        match self {
            GhostData::Zero => 0.0,
            GhostData::Wall { axis, side, component } => 2.0 * bv.wall[axis][side][component],
            GhostData::Inflow(i) => bv.inflow.get(i).copied().unwrap_or(0.0),
        }
    }
}

/// One ghost of a padded copy: `data[dst] = coef × data[src] + value` (flat indices).
#[derive(Clone, Copy, Debug)]
struct GhostFill {
    dst: usize,
    src: usize,
    coef: f64,
    value: GhostData,
}

/// The ghosts of the padded copies of the pressure and the three velocity components, in
/// fill order, each built on its first [`MacLayout::pad`] and shared by the layout's
/// clones: a pad walks a list instead of asking for each ghost's rule, and a layout built
/// only for its shapes (as a viscosity field's, every step) builds none.
#[derive(Default)]
struct GhostPlans([OnceLock<Vec<GhostFill>>; 4]);

impl std::fmt::Debug for GhostPlans {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "GhostPlans({:?} ghosts)", self.0.each_ref().map(|p| p.get().map(Vec::len)))
    }
}

/// The MAC layout of a box: its cells, the kind of each axis and the grid of each unknown.
/// Build it with [`MacLayout::new`] and do not change its fields afterwards: its ghost plan
/// (built on the first pad, shared by clones) belongs to them.
#[derive(Clone, Debug)]
pub struct MacLayout {
    /// The cells.
    pub cells: Grid,
    /// Boundary kind per axis.
    pub kinds: [AxisKind; 3],
    /// Grid of each velocity component (interior unknowns).
    pub component: [Grid; 3],
    /// The ghost fills of [`MacLayout::pad`] (pressure, u, v, w).
    ghosts: Arc<GhostPlans>,
}

impl MacLayout {
    /// The layout of `cells` with `kinds`; `InflowOutflow` only along x, at least 2 cells
    /// across a `Walls` axis.
    pub fn new(cells: Grid, kinds: [AxisKind; 3]) -> Result<Self, FluidError> {
        let cells = Grid::new(cells.n, cells.h)?;
        for a in 0..3 {
            if kinds[a] == AxisKind::InflowOutflow && a != 0 {
                return Err(FluidError::InvalidGrid(format!("inflow/outflow is supported along x only, not axis {a}")));
            }
            if kinds[a] == AxisKind::Walls && cells.n[a] < 2 {
                return Err(FluidError::InvalidGrid(format!("a walled axis needs at least 2 cells, axis {a} has {}", cells.n[a])));
            }
        }
        let component = [0, 1, 2].map(|c| {
            let mut n = cells.n;
            if kinds[c] == AxisKind::Walls {
                n[c] -= 1;
            }
            Grid { n, h: cells.h }
        });
        Ok(MacLayout { cells, kinds, component, ghosts: Arc::default() })
    }

    /// Offset o of component `c` along axis `a`: array index m holds physical index m + o
    /// (1 when the component's own axis stores faces from 1, else 0).
    pub fn offset(&self, c: usize, a: usize) -> usize {
        usize::from(a == c && self.kinds[a] != AxisKind::Periodic)
    }

    fn offsets(&self, c: usize) -> [usize; 3] {
        [0, 1, 2].map(|a| self.offset(c, a))
    }

    /// The transform solver's boundary conditions of component `c` (homogeneous data).
    pub fn velocity_bc(&self, c: usize) -> [Bc; 3] {
        [0, 1, 2].map(|a| match (self.kinds[a], a == c) {
            (AxisKind::Periodic, _) => Bc::Periodic,
            (AxisKind::Walls, true) => Bc::DirichletNode,
            (AxisKind::Walls, false) => Bc::DirichletFace,
            (AxisKind::InflowOutflow, true) => Bc::DirichletNeumannNode,
            (AxisKind::InflowOutflow, false) => Bc::DirichletNeumann,
        })
    }

    /// The transform solver's boundary conditions of the pressure (correction).
    pub fn pressure_bc(&self) -> [Bc; 3] {
        self.kinds.map(|k| match k {
            AxisKind::Periodic => Bc::Periodic,
            AxisKind::Walls => Bc::NeumannFace,
            AxisKind::InflowOutflow => Bc::NeumannDirichlet,
        })
    }

    /// Physical position (m, box corner at the origin) of the unknown `ijk` (array
    /// indices) of component `c`: its own axis on faces, the others at cell centres.
    pub fn position(&self, c: usize, ijk: [usize; 3]) -> [f64; 3] {
        let h = self.cells.h;
        [0, 1, 2].map(|a| {
            let idx = (ijk[a] + self.offset(c, a)) as f64;
            if a == c {
                idx * h[a]
            } else {
                (idx + 0.5) * h[a]
            }
        })
    }

    /// A zero velocity field.
    pub fn zero_velocity(&self) -> MacVelocity {
        [0, 1, 2].map(|c| vec![0.0; self.component[c].len()])
    }

    /// An empty padded copy of component `c`.
    pub fn padded_component(&self, c: usize) -> Padded {
        Padded::new(self.component[c].n, self.offsets(c))
    }

    /// An empty padded copy of the pressure.
    pub fn padded_pressure(&self) -> Padded {
        Padded::new(self.cells.n, [0; 3])
    }

    /// Ghost rule of component `c` (`None`: pressure) along axis `a`, side `hi`, next to
    /// physical index `p` along the other axes: which stored point it copies and the
    /// boundary value it adds.
    fn ghost(&self, c: Option<usize>, a: usize, hi: bool, n_int: usize, other: [isize; 3]) -> Ghost {
        let o = c.map_or(0, |c| self.offset(c, a)) as isize;
        let first = o;
        let last = o + n_int as isize - 1;
        let copy = |from: isize, coef: f64| Ghost { from, coef, data: GhostData::Zero };
        match (self.kinds[a], c) {
            (AxisKind::Periodic, _) => copy(if hi { first } else { last }, 1.0),
            (AxisKind::Walls, None) => copy(if hi { last } else { first }, 1.0),
            (AxisKind::Walls, Some(c)) if c == a => Ghost { from: first, coef: 0.0, data: GhostData::Zero },
            (AxisKind::Walls, Some(c)) => {
                Ghost { from: if hi { last } else { first }, coef: -1.0, data: GhostData::Wall { axis: a, side: usize::from(hi), component: c } }
            }
            (AxisKind::InflowOutflow, None) => {
                if hi {
                    copy(last, -1.0)
                } else {
                    copy(first, 1.0)
                }
            }
            (AxisKind::InflowOutflow, Some(0)) => {
                if hi {
                    // Mirror about the outflow face n: u_{n+1} = u_{n−1} (one cell: the inflow face).
                    if n_int >= 2 {
                        copy(last - 1, 1.0)
                    } else {
                        Ghost { from: first, coef: 0.0, data: self.inflow_at(other) }
                    }
                } else {
                    Ghost { from: first, coef: 0.0, data: self.inflow_at(other) }
                }
            }
            (AxisKind::InflowOutflow, Some(_)) => {
                if hi {
                    copy(last, 1.0)
                } else {
                    copy(first, -1.0)
                }
            }
        }
    }

    /// The inflow value of the face-0 point next to physical index `p` (none outside the
    /// inflow face's n_y × n_z points).
    fn inflow_at(&self, p: [isize; 3]) -> GhostData {
        let ny = self.cells.n[1] as isize;
        if p[1] < 0 || p[2] < 0 || p[1] >= ny || p[2] >= self.cells.n[2] as isize {
            return GhostData::Zero;
        }
        GhostData::Inflow((p[1] + ny * p[2]) as usize)
    }

    /// The ghost fills of the padded copy of component `c` (`None`: the pressure), axis by
    /// axis over the already padded extent, so that edge and corner ghosts are defined too.
    fn ghost_plan(&self, c: Option<usize>) -> Vec<GhostFill> {
        let n = c.map_or(self.cells.n, |c| self.component[c].n);
        let offsets = c.map_or([0; 3], |c| self.offsets(c));
        let o = offsets.map(|o| o as isize);
        let (lo, dims, base) = Padded::shape(n, offsets);
        let mut plan = Vec::new();
        for a in 0..3 {
            let (b, d) = ((a + 1) % 3, (a + 2) % 3);
            let range = |ax: usize| -> std::ops::Range<isize> {
                // Axes already padded (< a) span their ghosts; later ones only the interior.
                if ax < a {
                    lo[ax]..lo[ax] + dims[ax] as isize
                } else {
                    o[ax]..o[ax] + n[ax] as isize
                }
            };
            for q in range(d) {
                for r in range(b) {
                    for hi in [false, true] {
                        let mut p = [0isize; 3];
                        p[b] = r;
                        p[d] = q;
                        let Ghost { from, coef, data } = self.ghost(c, a, hi, n[a], p);
                        let mut src = p;
                        src[a] = from;
                        let mut dst = p;
                        dst[a] = if hi { o[a] + n[a] as isize } else { o[a] - 1 };
                        plan.push(GhostFill { dst: flat_index(base, dims, dst), src: flat_index(base, dims, src), coef, value: data });
                    }
                }
            }
        }
        plan
    }

    /// Copies `data` (component `c`, or the pressure when `c` is `None`) into `out` and
    /// fills its ghosts from the boundary values `bv`. Ghosts are filled axis by axis over
    /// the already padded extent, so edge and corner ghosts are defined too.
    pub fn pad(&self, c: Option<usize>, data: &[f64], bv: &BoundaryValues, out: &mut Padded) {
        let n = c.map_or(self.cells.n, |c| self.component[c].n);
        assert_eq!(data.len(), n[0] * n[1] * n[2], "pad: data has the wrong length");
        assert_eq!(out.dims, n.map(|n| n + 2), "pad: the padded copy has the wrong shape");
        assert!(bv.inflow.is_empty() || bv.inflow.len() == self.cells.n[1] * self.cells.n[2], "pad: the inflow values have the wrong length");
        let [nx, ny, _] = n;
        let dims = out.dims;
        // Interior rows (x fastest): one memcpy per (j, k) row.
        out.data.par_chunks_mut(dims[0] * dims[1]).enumerate().filter(|(kp, _)| *kp >= 1 && *kp <= n[2]).for_each(|(kp, slab)| {
            let k = kp - 1;
            for j in 0..ny {
                let src = &data[(j + ny * k) * nx..(j + ny * k + 1) * nx];
                let row = (j + 1) * dims[0] + 1;
                slab[row..row + nx].copy_from_slice(src);
            }
        });
        let plan = self.ghosts.0[c.map_or(0, |c| c + 1)].get_or_init(|| self.ghost_plan(c));
        for g in plan {
            let v = if g.coef == 0.0 { 0.0 } else { g.coef * out.data[g.src] };
            out.data[g.dst] = v + g.value.value(bv);
        }
    }

    /// Cell-centred divergence of the padded velocity (1/s), into `div` (cells).
    pub fn divergence(&self, vel: &[Padded; 3], div: &mut [f64]) {
        let [nx, ny, _] = self.cells.n;
        let ih = self.cells.h.map(|h| 1.0 / h);
        div.par_chunks_mut(nx * ny).enumerate().for_each(|(k, slab)| {
            for (j, row) in slab.chunks_exact_mut(nx).enumerate() {
                // Low face of cell (0, j, k) along each axis, and the step to the high face.
                let base = [0, 1, 2].map(|a| vel[a].index([0, j as isize, k as isize]));
                let step = [0, 1, 2].map(|a| vel[a].stride(a));
                let (u, v, w) = (&vel[0].data, &vel[1].data, &vel[2].data);
                for (i, d) in row.iter_mut().enumerate() {
                    let (a, b, c) = (base[0] + i, base[1] + i, base[2] + i);
                    *d = (u[a + step[0]] - u[a]) * ih[0] + (v[b + step[1]] - v[b]) * ih[1] + (w[c + step[2]] - w[c]) * ih[2];
                }
            }
        });
    }

    /// Subtracts `scale` × ∇φ (φ padded, cell-centred) from the interior unknowns of `vel`.
    pub fn subtract_gradient(&self, phi: &Padded, scale: f64, vel: &mut MacVelocity) {
        for (c, comp) in vel.iter_mut().enumerate() {
            let g = self.component[c];
            let o = self.offsets(c).map(|o| o as isize);
            let f = scale / self.cells.h[c];
            let stride = phi.stride(c);
            comp.par_chunks_mut(g.n[0] * g.n[1]).enumerate().for_each(|(k, slab)| {
                for (j, row) in slab.chunks_exact_mut(g.n[0]).enumerate() {
                    // The cell above the first face of the row, and the one below.
                    let hi = phi.index([o[0], j as isize + o[1], k as isize + o[2]]);
                    let (above, below) = (&phi.data[hi..hi + row.len()], &phi.data[hi - stride..hi - stride + row.len()]);
                    for ((x, a), b) in row.iter_mut().zip(above).zip(below) {
                        *x -= f * (a - b);
                    }
                }
            });
        }
    }

    /// Adds ν × the inhomogeneous boundary data of component `c` to `rhs` (its interior
    /// array): the part of the 7-point Laplacian that the ghost values carry beyond what
    /// the transform solver's homogeneous rule accounts for (the inflow face value U f for
    /// u next to x = 0, twice the wall velocity for a tangential component next to a wall).
    pub fn add_boundary_data(&self, c: usize, bv: &BoundaryValues, nu: f64, rhs: &mut [f64]) {
        let g = self.component[c];
        let [_, ny, nz] = g.n;
        let h = self.cells.h;
        if c == 0 && self.kinds[0] == AxisKind::InflowOutflow && !bv.inflow.is_empty() {
            // u on face 0 is the ghost of the first unknown (face 1).
            let f = nu / (h[0] * h[0]);
            for k in 0..nz {
                for j in 0..ny {
                    rhs[g.idx(0, j, k)] += f * bv.inflow[j + ny * k];
                }
            }
        }
        for a in (0..3).filter(|&a| a != c && self.kinds[a] == AxisKind::Walls) {
            let f = 2.0 * nu / (h[a] * h[a]);
            for (side, layer) in [(0usize, 0usize), (1, g.n[a] - 1)] {
                let value = f * bv.wall[a][side][c];
                if value == 0.0 {
                    continue;
                }
                for (m, r) in rhs.iter_mut().enumerate() {
                    if g.ijk(m)[a] == layer {
                        *r += value;
                    }
                }
            }
        }
    }

    /// The advection term N_c = Σ_d ∂_d(u_c u_d) in divergence form (m/s²) at the interior
    /// unknowns of every component, into `out`: products of two-point averages on the
    /// staggered grid (Harlow & Welch), second order, conservative. For d ≠ c the flux
    /// through the d-faces of the control volume around a c-face is the u_c average across
    /// the d-face times the u_d average along c (the two u_d on either side of the c-face).
    pub fn advection(&self, vel: &[Padded; 3], out: &mut MacVelocity) {
        let ih = self.cells.h.map(|h| 1.0 / h);
        for (c, res) in out.iter_mut().enumerate() {
            let g = self.component[c];
            let o = self.offsets(c).map(|o| o as isize);
            let uc = &vel[c];
            let [d1, d2] = [(c + 1) % 3, (c + 2) % 3];
            res.par_chunks_mut(g.n[0] * g.n[1]).enumerate().for_each(|(k, slab)| {
                for (j, row) in slab.chunks_exact_mut(g.n[0]).enumerate() {
                    let p0 = [o[0], j as isize + o[1], k as isize + o[2]];
                    let q0 = uc.index(p0);
                    // Per cross direction d: u_d's array, its index at p0 (the low d-face,
                    // c-cell above the c-face), its strides along d and c, u_c's stride along d.
                    let cross = [d1, d2].map(|d| (&vel[d].data, vel[d].index(p0), vel[d].stride(d), vel[d].stride(c), uc.stride(d), ih[d]));
                    let sc = uc.stride(c);
                    let u = &uc.data;
                    for (i, n) in row.iter_mut().enumerate() {
                        let q = q0 + i;
                        let centre = u[q];
                        let hi = 0.5 * (centre + u[q + sc]);
                        let lo = 0.5 * (u[q - sc] + centre);
                        let mut n_c = (hi * hi - lo * lo) * ih[c];
                        for &(ud, r0, sdd, scd, sdu, ihd) in &cross {
                            let r = r0 + i;
                            let f_hi = 0.5 * (centre + u[q + sdu]) * 0.5 * (ud[r + sdd] + ud[r + sdd - scd]);
                            let f_lo = 0.5 * (u[q - sdu] + centre) * 0.5 * (ud[r] + ud[r - scd]);
                            n_c += (f_hi - f_lo) * ihd;
                        }
                        *n = n_c;
                    }
                }
            });
        }
    }

    /// Volume flow rate through the face x = i (m³/s), i = 0..n_x, from the padded u.
    pub fn flow_rate_at(&self, u: &Padded, i: usize) -> f64 {
        let [_, ny, nz] = self.cells.n;
        let da = self.cells.h[1] * self.cells.h[2];
        let mut q = 0.0;
        for k in 0..nz as isize {
            for j in 0..ny as isize {
                q += u.at([i as isize, j, k]);
            }
        }
        q * da
    }
}
