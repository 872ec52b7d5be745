//! Variable viscosity for the plasma solver: the stress form `−∇·[μ(∇u + ∇uᵀ)]` on the
//! MAC grid of the periodic channel, and a solver of `(αρ I + A) u = f` by conjugate
//! gradients preconditioned with the exact transform solver ([`HelmholtzSolver`]) at a
//! constant reference viscosity. This is the viscosity-contrast path of NUMERICS §3 (last
//! bullet): μ(x) = μ_o + (μ_i − μ_o) I(x) for an indicator I ∈ [0, 1], λ = μ_i/μ_o = 5.
//!
//! # Domain and unknowns
//! The operator ([`StressOperator`], [`ViscosityField::with_kinds`]) works on any layout of
//! periodic and walled axes (the periodic channel, the shear box, a periodic box), with the
//! stresses of [`crate::stress`]; the PCG solver and the figures below are for the periodic
//! channel: cells n = [n_x, n_y, n_z], spacing h, periodic in x, no-slip walls
//! at rest at y = 0, L_y and z = 0, L_z. Arrays are flat, x fastest ([`Grid::idx`]):
//! - u: n_x × n_y × n_z, at (i h_x, (j+½) h_y, (k+½) h_z); transform BCs
//!   (`Periodic`, `DirichletFace`, `DirichletFace`) (antisymmetric ghost at the walls);
//! - v: n_x × (n_y−1) × n_z, at ((i+½) h_x, (j+1) h_y, (k+½) h_z) (interior y-faces; v = 0
//!   on the wall faces); BCs (`Periodic`, `DirichletNode`, `DirichletFace`);
//! - w: n_x × n_y × (n_z−1), at z-face k+1; BCs (`Periodic`, `DirichletFace`, `DirichletNode`).
//!
//! [`ChannelComponents`] holds the three grids and ([`ChannelComponents::bc`]) their conditions. A
//! velocity is `[Vec<f64>; 3]` (the same shape as `mac::MacVelocity`).
//!
//! # Discretisation (standard staggered stress form)
//! Normal stresses at cell centres, shear stresses at cell edges:
//! - τ_xx = 2μ_c (u_{i+1} − u_i)/h_x, likewise τ_yy, τ_zz with the wall faces' v = 0, w = 0;
//! - τ_xy = μ_xy (∂_y u + ∂_x v) on xy-edges (i h_x, j h_y, (k+½) h_z), j = 0..n_y, and
//!   likewise τ_xz on xz-edges, τ_yz on yz-edges, walls included. On a wall edge the wall
//!   normal velocity is zero along the wall, so its tangential difference vanishes (∂_x v = 0
//!   on y = 0), and the wall-normal difference uses the no-slip ghost u_ghost = −u:
//!   ∂_y u = 2 u_0 / h_y. Corner edges (on a y-wall and a z-wall) carry no stress.
//! - Each velocity row is minus the divergence of its stresses over its own control volume:
//!   (A u)_x = −[δ_x τ_xx + δ_y τ_xy + δ_z τ_xz], and so on.
//!
//! **Edge viscosity.** μ on an edge is the mean of the 4 cell centres around it:
//! [`EdgeAverage::Arithmetic`] (the default) or [`EdgeAverage::Harmonic`]. Next to a wall
//! the cells beyond it are mirror images (even ghost, μ_ghost = μ of the cell inside), so a
//! wall edge takes the mean of its 2 fluid cells and a corner edge its one cell — the same
//! reflection the no-slip ghost makes for the velocity. Either mean stays within
//! [μ_min, μ_max] of the cells, which is what the definiteness and the preconditioner bound
//! below need. The mirror makes the wall-edge μ first-order accurate where ∂_n μ ≠ 0, an
//! O(h) flux error in the first cell layer only, which (as for the no-slip ghost itself)
//! still gives a second-order solution: measured with ∂_n μ ≠ 0 at the walls. Arithmetic is
//! the default because nothing measured separates the two: the same orders (1.83–1.96 vs
//! 1.86–1.94) and the same iteration counts (±1) on the λ = 5 sphere. (Harmonic is the exact
//! choice for shear across a layer parallel to the edge, arithmetic for shear along it; a
//! membrane has both.)
//!
//! **Symmetric form.** Each stress is a coefficient times a strain s_e = c_eᵀ u (a linear
//! combination of at most 4 unknowns) and each row takes back c_e τ_e, so
//! A = Σ_e μ_e c_e c_eᵀ (+ 2μ_c for the normal strains): symmetric with respect to the
//! **plain dot product** of the unknowns, with no weights. This holds because every unknown
//! of every component has the same control volume h_x h_y h_z on the uniform grid; the
//! half-size control volume of a wall edge appears as the factor 2 of its one-sided strain
//! (weight ½ × (2 u_0/h)² in the energy). A is positive semi-definite by construction and
//! positive definite because the wall terms remove the rigid motions (a uniform translation
//! along x has strain 2U/h on every wall edge); with αρ > 0 the sum is positive definite
//! regardless. Tested: ⟨Au, v⟩ = ⟨u, Av⟩ to ≤ 5e-16 relative (random fields, random μ with
//! a ratio up to 20), the dense matrix of a 3 × 3 × 3 box symmetric to 1e-17 and Cholesky
//! factorisable (positive definite at αρ = 0).
//!
//! **Constant μ.** A(u) = −μ (L_h u + G D u) for every u, where L_h is the 7-point vector
//! Laplacian of the transform solvers (the same ghosts) and G D the MAC grad-div (the
//! identity δ_y δ_x v = δ_x δ_y v holds discretely, walls included, since v = 0 on the
//! whole wall); tested to 3e-16. On a discretely divergence-free field A(u) = −μ L_h u
//! (tested to 4e-16). So for constant μ = μ_ref PCG stops after one iteration when
//! f = (αρ − μ L_h) u with D u = 0 (tested: 1 iteration, residual 6e-16); a general f also
//! excites the grad-div part, P⁻¹(αρ + A) has eigenvalues in [1, 2] (measured
//! [1.000, 1.998]) and takes 13 iterations to 1e-12.
//!
//! # Solver
//! [`VariableViscositySolver`] solves `(αρ I + A) u = f` for the three components together by
//! preconditioned conjugate gradients (the workspace's one CG, [`krylov`]); the preconditioner is, per component, the exact
//! transform solve of `(αρ I − μ_ref L_h) z = r`. The relative residual is the Euclidean
//! (plain dot product) norm ‖f − (αρ + A) u‖/‖f‖; the caller's u is the initial guess (warm
//! start from the previous step); failure to converge is an error
//! ([`ViscousError::NotConverged`]) naming the iterations and residual.
//!
//! **Reference viscosity and the bound on κ.** With no-slip walls
//! ∫ 2|ε(u)|² = ∫ |∇u|² + (∇·u)² and ∫ (∇·u)² ≤ ∫ |∇u|², so
//! μ_min ∫|∇u|² ≤ ∫ 2μ|ε(u)|² ≤ 2 μ_max ∫|∇u|²: the spectrum of the preconditioned Stokes
//! operator lies in [μ_min/μ_ref, 2 μ_max/μ_ref], κ ≤ 2 μ_max/μ_min = 2λ = 10 for λ = 5,
//! whatever μ_ref. With αρ > 0 each Rayleigh quotient is pulled toward 1, so the same bound
//! holds for any μ_ref ∈ [μ_min, 2 μ_max] (worse outside). The bound is sharp: on the λ = 5
//! sphere the Lanczos estimates ([`SolveStats::eigenvalue_estimate`]) are [0.88, 8.8] with
//! μ_ref = 1.36 mPa s, i.e. exactly [μ_min/μ_ref, 2μ_max/μ_ref], κ ≈ 9.9–10.0 (NUMERICS'
//! "κ ≲ 5" misses the factor 2 of the grad-div part). In this regime αρ ≪ μ/h² even at
//! Δt = 1e-5 s, so the choice of μ_ref hardly matters (a scalar factor of the preconditioner
//! drops out of CG): Min, Mean, √(min·max), Max and 2·Max all take 34–38 iterations. The
//! default [`ReferenceViscosity::Mean`] (volume mean of μ) is inside the safe range for any
//! field and weights the fluid where most of it is.
//!
//! **Optional scaling** ([`Scaling::Viscosity`]): z = S H⁻¹ S r with S = √(μ_ref/μ̄) at the
//! velocity points. It cuts the iterations by ~20 % (35 → 29 random f, 37 → 22 body force) for
//! a smooth indicator (tanh profile of width h), but raises them by ~50 % (34 → 52) for a
//! sharp 0/1 indicator, so it is off by default.
//!
//! # Measured (release, 2 shared cores; `tests/variable_viscosity.rs`)
//! λ = 5 sphere (radius L_z/4 = 2 µm, centred) in a 64 × 32 × 32 channel (h = 0.25 µm,
//! 16 × 8 × 8 µm), μ_o = 1.2 mPa s, μ_i = 6 mPa s, ρ = 1000 kg/m³, zero initial guess,
//! default options:
//! - tolerance 1e-10: 34–38 iterations for Δt = 1e-5 s and Δt = 1 s (nearly Stokes), a
//!   random or a uniform body-force right-hand side, a tanh (width h) or a sharp indicator;
//!   the test asserts ≤ 45;
//! - iterations against the tolerance (random f, either Δt): 14 (1e-4), 20–21 (1e-6),
//!   27–28 (1e-8), 34–35 (1e-10), 41–42 (1e-12) — 3.5 iterations per decade, the rate
//!   (√κ − 1)/(√κ + 1) ≈ 0.52 of κ = 10;
//! - time: 13.6–14.4 ms per iteration (stress operator 4.9 ms, preconditioner = 3 transform
//!   solves 7.0 ms, the rest vector updates and dot products), 0.46–0.52 s per solve to
//!   1e-10, set-up (planning, μ_ref) 2–4 ms.
//!
//! Manufactured solution (μ = μ_o(3 + 2 cos cos cos) ∈ [μ_o, 5μ_o] with ∂_n μ ≠ 0 on the
//! walls; u periodic in x, zero on every wall, not divergence-free; 24 × 12 × 10 µm box,
//! grids 24 × 12 × 10, 48 × 24 × 20, 96 × 48 × 40): max-norm relative errors 1.29e-2,
//! 3.43e-3, 9.62e-4 (Δt = 1e-5 s, arithmetic), observed orders 1.91, 1.83; Stokes 1.96, 1.84;
//! harmonic 1.90, 1.86 / 1.94, 1.86; a fourth grid 192 × 96 × 80 gives 2.55e-4, order 1.92
//! (Stokes, arithmetic). 36–39 iterations at tolerance 1e-11 on every grid: the count does
//! not grow with the resolution.

use krylov::KrylovVector;
use rayon::prelude::*;

use crate::mac::{AxisKind, BoundaryValues, MacLayout, Padded};
use crate::stress::{edge_dims, flat, point, StressArrays, PAIRS};
use crate::transforms::{Bc, HelmholtzSolver};
use crate::{FluidError, Grid};

/// Errors of the variable-viscosity operator and solver.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ViscousError {
    /// The grid is unusable (from [`Grid::new`] or the transform solver).
    #[error(transparent)]
    Setup(#[from] FluidError),
    /// A viscosity value, indicator or array length is invalid.
    #[error("invalid viscosity: {0}")]
    InvalidViscosity(String),
    /// α, ρ or the solver options are invalid.
    #[error("invalid solver parameters: {0}")]
    InvalidParameters(String),
    /// PCG reached the iteration limit above the tolerance (u holds the last iterate).
    #[error(
        "variable-viscosity PCG did not converge: relative residual {relative_residual:.3e} \
         after {iterations} iterations (tolerance {tolerance:.1e})"
    )]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// ‖f − (αρ + A) u‖/‖f‖ of the last iterate.
        relative_residual: f64,
        /// The requested tolerance.
        tolerance: f64,
    },
    /// A non-finite right-hand side, or a non-positive curvature p·Ap (impossible for a
    /// valid operator in exact arithmetic; it means NaN/Inf entered).
    #[error("variable-viscosity PCG broke down at iteration {iteration}: {reason}")]
    Breakdown {
        /// Iteration at which it happened (0: before the first).
        iteration: usize,
        /// What was seen.
        reason: String,
    },
}

/// The three velocity grids of the periodic channel: the [`MacLayout`] with kinds
/// [periodic, walls, walls], whose arrays and conditions this module shares.
#[derive(Clone, Debug)]
pub struct ChannelComponents {
    /// The cells (also u's grid).
    pub cells: Grid,
    /// Grids of u, v, w: n, n − e_y, n − e_z cells.
    pub grids: [Grid; 3],
    layout: MacLayout,
}

impl ChannelComponents {
    /// The grids for `cells`; needs n_y, n_z ≥ 2.
    pub fn new(cells: Grid) -> Result<Self, FluidError> {
        let layout = MacLayout::new(cells, [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls])?;
        Ok(Self { cells: layout.cells, grids: layout.component, layout })
    }

    /// Transform boundary conditions of component `c` (homogeneous no-slip walls,
    /// periodic x).
    pub fn bc(&self, c: usize) -> [Bc; 3] {
        self.layout.velocity_bc(c)
    }

    /// Lengths of the u, v, w arrays.
    pub fn lens(&self) -> [usize; 3] {
        self.grids.map(|g| g.len())
    }

    /// A zero velocity.
    pub fn zero_velocity(&self) -> [Vec<f64>; 3] {
        self.lens().map(|n| vec![0.0; n])
    }

    /// Physical position of unknown `(i, j, k)` of component `c` (box corner at 0).
    pub fn position(&self, c: usize, i: usize, j: usize, k: usize) -> [f64; 3] {
        self.layout.position(c, [i, j, k])
    }
}

/// How an edge viscosity is formed from its 4 surrounding cell centres.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum EdgeAverage {
    /// (μ₁ + μ₂ + μ₃ + μ₄)/4 (default).
    #[default]
    Arithmetic,
    /// 4/(1/μ₁ + 1/μ₂ + 1/μ₃ + 1/μ₄).
    Harmonic,
}

impl EdgeAverage {
    #[inline]
    fn mean4(self, a: f64, b: f64, c: f64, d: f64) -> f64 {
        match self {
            EdgeAverage::Arithmetic => 0.25 * (a + b + c + d),
            EdgeAverage::Harmonic => 4.0 / (1.0 / a + 1.0 / b + 1.0 / c + 1.0 / d),
        }
    }
}

/// A refill recomputes only the edges around the changed cells when at most 1/this of the
/// cells change ([`ViscosityField::refill`]).
pub const INCREMENTAL_SHARE: usize = 8;

/// The 4 cells an edge averages, as flat cell indices: along each of the pair's two axes
/// the two cells on either side of the edge's face (wrapped across a periodic axis, the
/// one inside twice at a wall: the mirror), along the third the edge's own cell.
struct EdgeStencil {
    /// Per axis and face q = 0 … n_a: the two side cells' offsets (flat-index strides).
    sides: [Vec<[usize; 2]>; 3],
    stride: [usize; 3],
}

impl EdgeStencil {
    fn new(cells: Grid, kinds: [AxisKind; 3]) -> Self {
        let n = cells.n;
        let stride = [1, n[0], n[0] * n[1]];
        let sides = [0, 1, 2].map(|a| {
            (0..=n[a])
                .map(|q| {
                    let s = if kinds[a] == AxisKind::Periodic { [(q + n[a] - 1) % n[a], q % n[a]] } else { [q.saturating_sub(1), q.min(n[a] - 1)] };
                    s.map(|v| v * stride[a])
                })
                .collect()
        });
        EdgeStencil { sides, stride }
    }

    /// Axis a's two offsets at position q of an edge of pair p: the two side cells along
    /// the pair's axes, the one cell (twice) along the third.
    #[inline(always)]
    fn offsets(&self, p: usize, a: usize, q: usize) -> [usize; 2] {
        if a == PAIRS[p].2 {
            [q * self.stride[a]; 2]
        } else {
            self.sides[a][q]
        }
    }

    /// Which of axis a's two offsets the edge's cell (α_c, α_d) takes.
    #[inline(always)]
    fn pick(p: usize, a: usize, ac: usize, ad: usize) -> usize {
        let (c, d, _) = PAIRS[p];
        if a == c {
            ac
        } else if a == d {
            ad
        } else {
            0
        }
    }

    /// The 4 cells of edge q of pair p, in the order of [`EdgeAverage::mean4`]'s arguments:
    /// (α_c, α_d) = (0, 0), (1, 0), (0, 1), (1, 1).
    fn cells(&self, p: usize, q: [usize; 3]) -> [usize; 4] {
        [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(ac, ad)| (0..3).map(|a| self.offsets(p, a, q[a])[Self::pick(p, a, ac, ad)]).sum())
    }
}

/// A viscosity field: μ at cell centres (Pa s) and the edge values the stress form needs,
/// for a layout whose axes are periodic or walled.
///
/// Edge arrays ([`crate::stress`]'s layout, x fastest): `xy` on (i h_x, j h_y, (k+½) h_z),
/// `xz` on (i h_x, (j+½) h_y, k h_z), `yz` on ((i+½) h_x, j h_y, k h_z), with n faces along a
/// periodic axis and n + 1 along a walled one; the periodic channel's `xy` is
/// n_x × (n_y+1) × n_z. An edge averages its 4 cells: across a periodic axis the wrapped
/// neighbour, beyond a wall the mirror cell (the one inside), so wall and corner edges
/// average the available cells.
#[derive(Clone, Debug)]
pub struct ViscosityField {
    cells: Grid,
    kinds: [AxisKind; 3],
    average: EdgeAverage,
    cell: Vec<f64>,
    xy: Vec<f64>,
    xz: Vec<f64>,
    yz: Vec<f64>,
    min: f64,
    max: f64,
    mean: f64,
}

impl ViscosityField {
    /// μ given at the cell centres of the periodic channel (periodic x, walls in y and z;
    /// `mu.len() == cells.len()`, every value finite and > 0).
    pub fn new(cells: Grid, mu: Vec<f64>, average: EdgeAverage) -> Result<Self, ViscousError> {
        Self::with_kinds(cells, [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls], mu, average)
    }

    /// μ given at the cell centres of a box with axis `kinds` (periodic or walls).
    pub fn with_kinds(cells: Grid, kinds: [AxisKind; 3], mu: Vec<f64>, average: EdgeAverage) -> Result<Self, ViscousError> {
        let cells = Grid::new(cells.n, cells.h)?;
        if kinds.contains(&AxisKind::InflowOutflow) {
            return Err(ViscousError::InvalidViscosity(format!("a viscosity field needs periodic or walled axes, not {kinds:?}")));
        }
        let layout = MacLayout::new(cells, kinds)?;
        let [xy, xz, yz] = [0, 1, 2].map(|p| vec![0.0; edge_dims(&layout, p).iter().product()]);
        Self::check(cells, &mu)?;
        let mut field = Self { cells, kinds, average, cell: mu, xy, xz, yz, min: 0.0, max: 0.0, mean: 0.0 };
        field.fill()?;
        Ok(field)
    }

    /// Replaces μ at the cell centres (`mu.len()` the grid's cells, every value finite and
    /// positive) and recomputes the edges in place: what a moving cell's field needs every
    /// step, without reallocating its arrays (the same values as a field built afresh, bit
    /// for bit). A moving membrane changes a thin shell of cells per step: when at most
    /// 1/[`INCREMENTAL_SHARE`] of the cells change, only the edges around them are
    /// recomputed (each edge is a function of its 4 cells alone).
    pub fn refill(&mut self, mu: &[f64]) -> Result<(), ViscousError> {
        // Checked before anything changes: a refused field leaves this one whole.
        Self::check(self.cells, mu)?;
        let mut changed = Vec::new();
        for (m, (old, new)) in self.cell.iter_mut().zip(mu).enumerate() {
            if old.to_bits() != new.to_bits() {
                changed.push(m);
                *old = *new;
            }
        }
        if changed.len() * INCREMENTAL_SHARE > self.cell.len() {
            return self.fill();
        }
        let stencil = EdgeStencil::new(self.cells, self.kinds);
        let layout = MacLayout::new(self.cells, self.kinds)?;
        let (n, average) = (self.cells.n, self.average);
        for (p, out) in [&mut self.xy, &mut self.xz, &mut self.yz].into_iter().enumerate() {
            let (c, d, e) = PAIRS[p];
            let dims = edge_dims(&layout, p);
            // The faces on either side of cell i along a (wrapped on a periodic axis).
            let faces = |a: usize, i: usize| if self.kinds[a] == AxisKind::Periodic { [i, (i + 1) % n[a]] } else { [i, i + 1] };
            for &m in &changed {
                let ijk = self.cells.ijk(m);
                for qc in faces(c, ijk[c]) {
                    for qd in faces(d, ijk[d]) {
                        let mut q = [0; 3];
                        (q[c], q[d], q[e]) = (qc, qd, ijk[e]);
                        let [a0, a1, a2, a3] = stencil.cells(p, q);
                        out[flat(dims, q)] = average.mean4(self.cell[a0], self.cell[a1], self.cell[a2], self.cell[a3]);
                    }
                }
            }
        }
        self.stats();
        Ok(())
    }

    /// μ at the cell centres of `cells`: one value a cell, each finite and > 0.
    fn check(cells: Grid, mu: &[f64]) -> Result<(), ViscousError> {
        if mu.len() != cells.len() {
            return Err(ViscousError::InvalidViscosity(format!("{} cell values for a grid of {} cells", mu.len(), cells.len())));
        }
        if let Some(p) = mu.iter().position(|m| !(m.is_finite() && *m > 0.0)) {
            return Err(ViscousError::InvalidViscosity(format!("μ = {} at cell {:?}: must be finite and > 0", mu[p], cells.ijk(p))));
        }
        Ok(())
    }

    /// Computes the edge arrays, the extremes and the mean from `self.cell` (checked by the
    /// caller, [`Self::check`]).
    fn fill(&mut self) -> Result<(), ViscousError> {
        let (cells, kinds, average) = (self.cells, self.kinds, self.average);
        let mu = &self.cell;
        let layout = MacLayout::new(cells, kinds)?;
        let stencil = EdgeStencil::new(cells, kinds);
        for (p, out) in [&mut self.xy, &mut self.xz, &mut self.yz].into_iter().enumerate() {
            let dims = edge_dims(&layout, p);
            let (offsets, pick) = (|a: usize, q: usize| stencil.offsets(p, a, q), |a: usize, ac: usize, ad: usize| EdgeStencil::pick(p, a, ac, ad));
            // One z-plane of edges per task, a row of x within it at a time: the y and z
            // offsets of the row's edges once ([`EdgeStencil::cells`], by rows).
            out.par_chunks_mut(dims[0] * dims[1]).enumerate().for_each(|(k, plane)| {
                let oz = offsets(2, k);
                for (j, row) in plane.chunks_mut(dims[0]).enumerate() {
                    let oy = offsets(1, j);
                    let yz = |ac: usize, ad: usize| oy[pick(1, ac, ad)] + oz[pick(2, ac, ad)];
                    let [s00, s10, s01, s11] = [yz(0, 0), yz(1, 0), yz(0, 1), yz(1, 1)];
                    let [x00, x10, x01, x11] = [pick(0, 0, 0), pick(0, 1, 0), pick(0, 0, 1), pick(0, 1, 1)];
                    for (i, v) in row.iter_mut().enumerate() {
                        let ox = offsets(0, i);
                        *v = average.mean4(mu[ox[x00] + s00], mu[ox[x10] + s10], mu[ox[x01] + s01], mu[ox[x11] + s11]);
                    }
                }
            });
        }
        self.stats();
        Ok(())
    }

    /// The extremes and the mean of `self.cell`, in one pass (the sum in index order).
    fn stats(&mut self) {
        let mu = &self.cell;
        let (min, max, sum) = mu.iter().fold((f64::INFINITY, 0.0f64, 0.0), |(lo, hi, s), &m| (lo.min(m), hi.max(m), s + m));
        (self.min, self.max) = (min, max);
        // Clamped into [min, max] (a uniform field's mean is then exactly its value).
        self.mean = (sum / mu.len() as f64).clamp(min, max);
    }

    /// A uniform viscosity μ.
    pub fn uniform(cells: Grid, mu: f64) -> Result<Self, ViscousError> {
        Self::new(cells, vec![mu; cells.len()], EdgeAverage::Arithmetic)
    }

    /// μ = μ_o + (μ_i − μ_o) I from a cell-centred indicator I (1 inside the cell, 0 in the
    /// plasma). Values are clamped to [0, 1] (a spread or smoothed indicator over- and
    /// undershoots slightly); NaN is an error.
    pub fn from_indicator(cells: Grid, indicator: &[f64], mu_outer: f64, mu_inner: f64, average: EdgeAverage) -> Result<Self, ViscousError> {
        for (name, m) in [("μ_o", mu_outer), ("μ_i", mu_inner)] {
            if !(m.is_finite() && m > 0.0) {
                return Err(ViscousError::InvalidViscosity(format!("{name} = {m}: must be finite and > 0")));
            }
        }
        if let Some(p) = indicator.iter().position(|x| x.is_nan()) {
            return Err(ViscousError::InvalidViscosity(format!("indicator is NaN at flat index {p}")));
        }
        let mu = indicator.iter().map(|&x| mu_outer + (mu_inner - mu_outer) * x.clamp(0.0, 1.0)).collect();
        Self::new(cells, mu, average)
    }

    /// The cell grid.
    pub fn grid(&self) -> &Grid {
        &self.cells
    }

    /// The edge average in use.
    pub fn average(&self) -> EdgeAverage {
        self.average
    }

    /// μ at the cell centres.
    pub fn cell(&self) -> &[f64] {
        &self.cell
    }

    /// μ on the xy-edges (n_x × (n_y+1) × n_z on the periodic channel).
    pub fn edge_xy(&self) -> &[f64] {
        &self.xy
    }

    /// μ on the xz-edges (n_x × n_y × (n_z+1) on the periodic channel).
    pub fn edge_xz(&self) -> &[f64] {
        &self.xz
    }

    /// μ on the yz-edges (n_x × (n_y+1) × (n_z+1) on the periodic channel).
    pub fn edge_yz(&self) -> &[f64] {
        &self.yz
    }

    /// The edge arrays in [`PAIRS`] order: xy, xz, yz.
    pub fn edges(&self) -> [&[f64]; 3] {
        [&self.xy, &self.xz, &self.yz]
    }

    /// The axis kinds the field was built for.
    pub fn kinds(&self) -> [AxisKind; 3] {
        self.kinds
    }

    /// Smallest cell value.
    pub fn min(&self) -> f64 {
        self.min
    }

    /// Largest cell value.
    pub fn max(&self) -> f64 {
        self.max
    }

    /// Mean over the cells (= volume mean on the uniform grid).
    pub fn mean(&self) -> f64 {
        self.mean
    }
}

/// The discrete stress-form operator `out = αρ u + A(u)`, `A(u) = −∇·[μ(∇u + ∇uᵀ)]`, on the
/// MAC layout of its viscosity field's kinds (periodic or walled axes), with its scratch
/// (allocated once). The strains come from ghost-padded velocities with the homogeneous
/// no-slip ghosts of [`MacLayout::pad`] (walls at rest: the operator is linear; a moving
/// wall's data enters the step's right-hand side), which gives exactly the wall rules of
/// the module docs: ∂_n u_t = 2u₀/h on a wall edge (ghost −u₀), ∂_t u_n = 0 there (the wall
/// face carries u_n = 0), no stress on a corner edge.
#[derive(Clone, Debug)]
pub struct StressOperator {
    layout: MacLayout,
    mu: ViscosityField,
    stress: StressArrays,
    pads: [Padded; 3],
    at_rest: BoundaryValues,
}

impl StressOperator {
    /// The operator for a viscosity field (its grid and kinds give the layout).
    pub fn new(mu: ViscosityField) -> Result<Self, ViscousError> {
        let layout = MacLayout::new(mu.cells, mu.kinds)?;
        let stress = StressArrays::zeros(&layout);
        let pads = [0, 1, 2].map(|c| layout.padded_component(c));
        let at_rest = BoundaryValues::at_rest(&layout);
        Ok(Self { layout, mu, stress, pads, at_rest })
    }

    /// The layout.
    pub fn layout(&self) -> &MacLayout {
        &self.layout
    }

    /// The viscosity field.
    pub fn viscosity(&self) -> &ViscosityField {
        &self.mu
    }

    /// Replaces μ at the cell centres of the operator's field in place
    /// ([`ViscosityField::refill`]); returns its largest value.
    pub fn refill_viscosity(&mut self, mu_cells: &[f64]) -> Result<f64, ViscousError> {
        self.mu.refill(mu_cells)?;
        Ok(self.mu.max())
    }

    /// Replaces the viscosity (same cell grid and kinds).
    pub fn set_viscosity(&mut self, mu: ViscosityField) -> Result<(), ViscousError> {
        if mu.cells != self.layout.cells || mu.kinds != self.layout.kinds {
            return Err(ViscousError::InvalidViscosity(format!(
                "viscosity grid {:?} ({:?}) differs from the operator's {:?} ({:?})",
                mu.cells, mu.kinds, self.layout.cells, self.layout.kinds
            )));
        }
        self.mu = mu;
        Ok(())
    }

    /// `out = αρ u + A(u)` with `alpha_rho` = αρ (0 for A alone).
    ///
    /// # Panics
    /// If a component of `u` or `out` has the wrong length.
    pub fn apply(&mut self, alpha_rho: f64, u: &[Vec<f64>; 3], out: &mut [Vec<f64>; 3]) {
        for c in 0..3 {
            let n = self.layout.component[c].len();
            assert_eq!(u[c].len(), n, "StressOperator::apply: component {c} of u has the wrong length");
            assert_eq!(out[c].len(), n, "StressOperator::apply: component {c} of out has the wrong length");
        }
        self.stresses(u);
        for c in 0..3 {
            out[c].par_iter_mut().zip(&u[c]).for_each(|(o, u)| *o = alpha_rho * u);
        }
        self.stress.add_divergence(&self.layout, -1.0, out);
    }

    /// Fills the stress arrays from the velocity: τ_cc = 2μ_c ∂_c u_c at the cell centres,
    /// τ_cd = μ_e (∂_d u_c + ∂_c u_d) on the edges.
    fn stresses(&mut self, vel: &[Vec<f64>; 3]) {
        let lay = &self.layout;
        for c in 0..3 {
            lay.pad(Some(c), &vel[c], &self.at_rest, &mut self.pads[c]);
        }
        let pads = &self.pads;
        let cells = lay.cells;
        let h = cells.h;
        let mu = &self.mu;
        for (c, tau) in self.stress.normal.iter_mut().enumerate() {
            let pc = &pads[c];
            let step = pc.stride(c);
            let nx = cells.n[0];
            tau.par_chunks_mut(nx).enumerate().for_each(|(row, out)| {
                let (j, k) = (row % cells.n[1], row / cells.n[1]);
                // Cell (i, j, k): its low face has the cell's index along c; x is contiguous.
                let base = pc.index([0, j as isize, k as isize]);
                let (lo, hi) = (&pc.data[base..base + nx], &pc.data[base + step..base + step + nx]);
                let mu_row = &mu.cell[row * nx..(row + 1) * nx];
                for (((t, lo), hi), mu) in out.iter_mut().zip(lo).zip(hi).zip(mu_row) {
                    *t = 2.0 * mu * (hi - lo) / h[c];
                }
            });
        }
        for (p, tau) in self.stress.shear.iter_mut().enumerate() {
            let (c, d, _) = PAIRS[p];
            let dims = edge_dims(lay, p);
            let edges = mu.edges()[p];
            let (pc, pd) = (&pads[c], &pads[d]);
            let (sc_d, sd_c) = (pc.stride(d), pd.stride(c));
            tau.par_chunks_mut(dims[0]).enumerate().for_each(|(row, out)| {
                // The row's first edge; along x the padded arrays are contiguous.
                let q = point(dims, dims[0] * row).map(|x| x as isize);
                let (a0, b0) = (pc.index(q), pd.index(q));
                for (i, t) in out.iter_mut().enumerate() {
                    let m = i + dims[0] * row;
                    // u_c at (face q_c, cell q_d) minus the cell below along d; u_d at
                    // (face q_d, cell q_c) minus the cell below along c.
                    let (a, b) = (a0 + i, b0 + i);
                    let dcu = (pc.data[a] - pc.data[a - sc_d]) / h[d];
                    let ddu = (pd.data[b] - pd.data[b - sd_c]) / h[c];
                    *t = edges[m] * (dcu + ddu);
                }
            });
        }
    }
}

/// The constant viscosity of the preconditioner.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum ReferenceViscosity {
    /// Smallest cell μ.
    Min,
    /// Largest cell μ.
    Max,
    /// Volume mean of μ (default).
    #[default]
    Mean,
    /// √(μ_min μ_max).
    GeometricMinMax,
    /// A given value (Pa s, > 0).
    Value(f64),
}

impl ReferenceViscosity {
    /// The value for a field.
    pub fn value(self, mu: &ViscosityField) -> f64 {
        match self {
            ReferenceViscosity::Min => mu.min,
            ReferenceViscosity::Max => mu.max,
            ReferenceViscosity::Mean => mu.mean,
            ReferenceViscosity::GeometricMinMax => (mu.min * mu.max).sqrt(),
            ReferenceViscosity::Value(v) => v,
        }
    }
}

/// Options of [`VariableViscositySolver`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PcgOptions {
    /// Stop when ‖f − (αρ + A) u‖₂ ≤ tolerance · ‖f‖₂ (default 1e-10).
    pub tolerance: f64,
    /// Iteration limit (default 200).
    pub max_iterations: usize,
    /// μ_ref of the preconditioner (default [`ReferenceViscosity::Mean`]).
    pub reference: ReferenceViscosity,
    /// Diagonal scaling around the constant-μ solve (default [`Scaling::None`]).
    pub scaling: Scaling,
}

/// Symmetric diagonal scaling of the preconditioner: `z = S H⁻¹ S r` with H the
/// constant-μ_ref transform solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Scaling {
    /// S = I: the plain constant-μ_ref solve (default: robust for sharp and smooth μ).
    #[default]
    None,
    /// S = diag(√(μ_ref/μ̄)) with μ̄ the mean of the 2 cells beside each velocity point,
    /// so that the preconditioner acts as (−∇·μ∇)⁻¹ locally. Fewer iterations for a smooth
    /// indicator (transition over a few cells), more for a sharp 0/1 one (module docs).
    Viscosity,
}

impl Default for PcgOptions {
    fn default() -> Self {
        Self { tolerance: 1e-10, max_iterations: 200, reference: ReferenceViscosity::Mean, scaling: Scaling::None }
    }
}

/// What a converged solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveStats {
    /// PCG iterations (0 when the initial guess already met the tolerance).
    pub iterations: usize,
    /// Final ‖r‖/‖f‖ (recursively updated residual).
    pub relative_residual: f64,
    /// ‖r₀‖/‖f‖ of the initial guess.
    pub initial_relative_residual: f64,
    /// Extreme eigenvalues [λ_min, λ_max] of the preconditioned operator P⁻¹(αρ + A)
    /// estimated from the CG coefficients (Lanczos); their ratio estimates κ. Inner bounds
    /// of the true extremes, tight after enough iterations; [1, 1] when no iteration ran.
    pub eigenvalue_estimate: [f64; 2],
}

/// Solver of `(αρ I + A) u = f` for the three components coupled, by PCG with the
/// per-component exact transform solve at μ_ref as preconditioner (see the module docs).
pub struct VariableViscositySolver {
    comps: ChannelComponents,
    op: StressOperator,
    alpha: f64,
    rho: f64,
    options: PcgOptions,
    mu_ref: f64,
    pre: [HelmholtzSolver; 3],
    /// The diagonal of S per component (empty for [`Scaling::None`]).
    scale: [Vec<f64>; 3],
    /// Scratch of the scaled preconditioner.
    scaled: [Vec<f64>; 3],
    cg: krylov::ConjugateGradient<[Vec<f64>; 3]>,
}

/// `out = (αρ I + A) u`, the operator the PCG solves with.
struct ShiftedStress<'a> {
    op: &'a mut StressOperator,
    alpha_rho: f64,
}

impl krylov::LinearOperator<[Vec<f64>; 3]> for ShiftedStress<'_> {
    fn apply(&mut self, u: &[Vec<f64>; 3], out: &mut [Vec<f64>; 3]) {
        self.op.apply(self.alpha_rho, u, out);
    }
}

/// z = S H⁻¹ S r: the exact constant-μ_ref transform solve per component, between the
/// diagonal scalings S (none for [`Scaling::None`]).
struct TransformPreconditioner<'a> {
    pre: &'a mut [HelmholtzSolver; 3],
    scale: &'a [Vec<f64>; 3],
    scaled: &'a mut [Vec<f64>; 3],
}

impl krylov::Preconditioner<[Vec<f64>; 3]> for TransformPreconditioner<'_> {
    fn precondition(&mut self, r: &[Vec<f64>; 3], z: &mut [Vec<f64>; 3]) {
        for c in 0..3 {
            if self.scale[c].is_empty() {
                self.pre[c].solve(&r[c], &mut z[c]);
            } else {
                let s = &self.scale[c];
                self.scaled[c].par_iter_mut().zip(&r[c]).zip(s).for_each(|((q, r), s)| *q = r * s);
                self.pre[c].solve(&self.scaled[c], &mut z[c]);
                z[c].par_iter_mut().zip(s).for_each(|(z, s)| *z *= s);
            }
        }
    }
}

fn check_parameters(alpha: f64, rho: f64, options: &PcgOptions) -> Result<(), ViscousError> {
    if !(alpha.is_finite() && alpha >= 0.0 && rho.is_finite() && rho >= 0.0) {
        return Err(ViscousError::InvalidParameters(format!("α = {alpha}, ρ = {rho}: both must be finite and ≥ 0")));
    }
    if !(options.tolerance.is_finite() && options.tolerance > 0.0) || options.max_iterations == 0 {
        return Err(ViscousError::InvalidParameters(format!(
            "tolerance {} must be finite and > 0, max_iterations {} ≥ 1",
            options.tolerance, options.max_iterations
        )));
    }
    Ok(())
}

fn preconditioners(comps: &ChannelComponents, alpha_rho: f64, mu_ref: f64) -> Result<[HelmholtzSolver; 3], ViscousError> {
    if !(mu_ref.is_finite() && mu_ref > 0.0) {
        return Err(ViscousError::InvalidParameters(format!("reference viscosity {mu_ref}: must be finite and > 0")));
    }
    let make = |c: usize| HelmholtzSolver::new(comps.grids[c], comps.bc(c), alpha_rho, mu_ref);
    Ok([make(0)?, make(1)?, make(2)?])
}

/// √(μ_ref/μ̄) at every velocity point, μ̄ the mean of the two cells beside it.
fn scaling(comps: &ChannelComponents, mu: &ViscosityField, mu_ref: f64, kind: Scaling) -> [Vec<f64>; 3] {
    if kind == Scaling::None {
        return [Vec::new(), Vec::new(), Vec::new()];
    }
    let g = comps.cells;
    let [nx, _, _] = g.n;
    let m = |i: usize, j: usize, k: usize| mu.cell[g.idx(i, j, k)];
    let f = |a: f64, b: f64| (2.0 * mu_ref / (a + b)).sqrt();
    [0, 1, 2].map(|c| {
        let gc = comps.grids[c];
        (0..gc.len())
            .map(|p| {
                let [i, j, k] = gc.ijk(p);
                match c {
                    0 => f(m((i + nx - 1) % nx, j, k), m(i, j, k)),
                    1 => f(m(i, j, k), m(i, j + 1, k)),
                    _ => f(m(i, j, k), m(i, j, k + 1)),
                }
            })
            .collect()
    })
}

impl VariableViscositySolver {
    /// The solver for `(αρ I + A) u = f`: `alpha` = 1/Δt (backward Euler) or 3/(2Δt)
    /// (BDF2), 0 for steady Stokes; `rho` the density (kg/m³).
    pub fn new(mu: ViscosityField, alpha: f64, rho: f64, options: PcgOptions) -> Result<Self, ViscousError> {
        check_parameters(alpha, rho, &options)?;
        if mu.kinds != [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls] {
            return Err(ViscousError::InvalidViscosity(format!("the PCG solver is for the periodic channel, not axis kinds {:?}", mu.kinds)));
        }
        let comps = ChannelComponents::new(mu.cells)?;
        let op = StressOperator::new(mu)?;
        let mu_ref = options.reference.value(&op.mu);
        let pre = preconditioners(&comps, alpha * rho, mu_ref)?;
        let scale = scaling(&comps, &op.mu, mu_ref, options.scaling);
        let zero = comps.zero_velocity();
        Ok(Self { comps, op, alpha, rho, options, mu_ref, pre, scale, scaled: zero.clone(), cg: krylov::ConjugateGradient::new(zero) })
    }

    /// The channel grids.
    pub fn components(&self) -> &ChannelComponents {
        &self.comps
    }

    /// The viscosity field.
    pub fn viscosity(&self) -> &ViscosityField {
        &self.op.mu
    }

    /// μ_ref of the preconditioner (Pa s).
    pub fn reference_viscosity(&self) -> f64 {
        self.mu_ref
    }

    /// αρ.
    pub fn alpha_rho(&self) -> f64 {
        self.alpha * self.rho
    }

    /// The options.
    pub fn options(&self) -> &PcgOptions {
        &self.options
    }

    /// Changes α (e.g. from backward Euler's 1/Δt to BDF2's 3/(2Δt)); re-plans the
    /// preconditioner.
    pub fn set_alpha(&mut self, alpha: f64) -> Result<(), ViscousError> {
        check_parameters(alpha, self.rho, &self.options)?;
        self.pre = preconditioners(&self.comps, alpha * self.rho, self.mu_ref)?;
        self.alpha = alpha;
        Ok(())
    }

    /// Replaces the viscosity (a moved indicator; same grid). The preconditioner is
    /// re-planned only when μ_ref changes.
    pub fn set_viscosity(&mut self, mu: ViscosityField) -> Result<(), ViscousError> {
        let mu_ref = self.options.reference.value(&mu);
        if mu_ref != self.mu_ref {
            self.pre = preconditioners(&self.comps, self.alpha * self.rho, mu_ref)?;
            self.mu_ref = mu_ref;
        }
        self.scale = scaling(&self.comps, &mu, mu_ref, self.options.scaling);
        self.op.set_viscosity(mu)
    }

    /// `out = (αρ I + A) u`.
    pub fn apply(&mut self, u: &[Vec<f64>; 3], out: &mut [Vec<f64>; 3]) {
        let ar = self.alpha * self.rho;
        self.op.apply(ar, u, out);
    }

    /// Solves `(αρ I + A) u = f` by PCG from the initial guess in `u`. On
    /// [`ViscousError::NotConverged`] `u` holds the last iterate.
    ///
    /// # Panics
    /// If a component of `f` or `u` has the wrong length.
    pub fn solve(&mut self, f: &[Vec<f64>; 3], u: &mut [Vec<f64>; 3]) -> Result<SolveStats, ViscousError> {
        let lens = self.comps.lens();
        for c in 0..3 {
            assert_eq!(f[c].len(), lens[c], "VariableViscositySolver::solve: component {c} of f has the wrong length");
            assert_eq!(u[c].len(), lens[c], "VariableViscositySolver::solve: component {c} of u has the wrong length");
        }
        let fnorm = f.dot(f).sqrt();
        if !fnorm.is_finite() {
            return Err(ViscousError::Breakdown { iteration: 0, reason: format!("‖f‖ = {fnorm}") });
        }
        if fnorm == 0.0 {
            u.iter_mut().for_each(|c| c.iter_mut().for_each(|x| *x = 0.0));
            return Ok(SolveStats { iterations: 0, relative_residual: 0.0, initial_relative_residual: 0.0, eigenvalue_estimate: [1.0, 1.0] });
        }
        let mut op = ShiftedStress { op: &mut self.op, alpha_rho: self.alpha * self.rho };
        let mut pre = TransformPreconditioner { pre: &mut self.pre, scale: &self.scale, scaled: &mut self.scaled };
        let options = krylov::CgOptions { tolerance: self.options.tolerance, max_iterations: self.options.max_iterations };
        self.cg.set_residual(&mut op, f, u);
        match self.cg.solve(&mut op, &mut pre, u, fnorm, &options) {
            Ok(stats) => Ok(SolveStats {
                iterations: stats.iterations,
                relative_residual: stats.relative_residual,
                initial_relative_residual: stats.initial_relative_residual,
                eigenvalue_estimate: self.cg.eigenvalue_estimate(),
            }),
            Err(krylov::CgError::NotConverged { iterations, relative_residual, tolerance }) => {
                Err(ViscousError::NotConverged { iterations, relative_residual, tolerance })
            }
            Err(krylov::CgError::Breakdown { iteration, relative_residual, curvature }) => {
                Err(ViscousError::Breakdown { iteration, reason: format!("relative residual {relative_residual:e}, p·Ap = {curvature:e}") })
            }
        }
    }
}
