//! Exact fast solvers of the discrete Helmholtz/Poisson problem on a box.
//!
//! [`HelmholtzSolver`] solves `(α I − β L_h) φ = f`, where `L_h` is the standard 7-point
//! Laplacian (one second difference per axis), with a boundary condition chosen per axis
//! from [`Bc`]. Every such operator is diagonalised exactly by a real-to-real transform
//! per axis (Schumann & Sweet 1988): forward transform along x, y, z, divide each mode by
//! `α + β (λ_x + λ_y + λ_z)`, inverse transform. The result is the discrete exact inverse
//! to round-off (≈ 1e-14 relative), not an iterative approximation.
//!
//! Per axis, with `N` unknowns and spacing `h`, eigenvalues `λ_k = (2 − 2cos θ_k)/h²`
//! (computed as `4 sin²(θ_k/2)/h²` to avoid cancellation for small θ):
//!
//! | [`Bc`] | unknowns | ghost rule | forward / inverse (rustdct) | θ_k, k = 0..N−1 | norm c |
//! |---|---|---|---|---|---|
//! | `DirichletNode` | interior nodes 1..N | u₀ = u_{N+1} = 0 | DST-I / DST-I | π(k+1)/(N+1) | (N+1)/2 |
//! | `DirichletFace` | cell centres | u₋₁ = −u₀, u_N = −u_{N−1} | DST-II / DST-III | π(k+1)/N | N/2 |
//! | `NeumannFace` | cell centres | u₋₁ = u₀, u_N = u_{N−1} | DCT-II / DCT-III | πk/N | N/2 |
//! | `DirichletNeumann` | cell centres | u₋₁ = −u₀, u_N = u_{N−1} | DST-IV / DST-IV | π(2k+1)/(2N) | N/2 |
//! | `NeumannDirichlet` | cell centres | u₋₁ = u₀, u_N = −u_{N−1} | DCT-IV / DCT-IV | π(2k+1)/(2N) | N/2 |
//! | `DirichletNeumannNode` | nodes 1..N (node N on the Neumann wall) | u₀ = 0, u_{N+1} = u_{N−1} | DST-III / DST-II | π(2k+1)/(2N) | N/2 |
//! | `Periodic` | N points on a ring | u₋₁ = u_{N−1}, u_N = u₀ | Hartley / Hartley (via complex FFT) | 2πk/N | N |
//!
//! rustdct's transforms are unnormalised: `inverse(forward(x)) = c x` with the norm `c` of
//! the table ([`Transform1d::norm`]); the solver folds `1/(c_x c_y c_z)` into the modal
//! division, so there is one scaling pass.
//!
//! Where the MAC unknowns fit (NUMERICS §2): u at x-faces uses `DirichletNeumannNode` in x
//! (inflow Dirichlet, outflow ∂u/∂x = 0 on the last face) and `DirichletFace` in y, z; v and
//! w use `DirichletNeumann` in x, `DirichletNode` across their own walls and `DirichletFace`
//! across the other; the pressure correction φ uses `NeumannDirichlet` in x (φ = 0 at the
//! outflow) and `NeumannFace` in y, z; a periodic channel uses `Periodic` in x.

use std::sync::Arc;

use rayon::prelude::*;
use rustdct::rustfft::num_complex::Complex;
use rustdct::rustfft::{Fft, FftPlanner};
use rustdct::{DctPlanner, Dst1, TransformType2And3, TransformType4};

use crate::{FluidError, Grid};

/// Boundary condition (and with it the unknowns' placement) of one axis.
///
/// "Face" conditions hold half a cell outside the first/last cell-centred unknown;
/// "Node" conditions hold on a grid node that is (or neighbours) an unknown. The homogeneous
/// conditions here are what the solver inverts; inhomogeneous boundary values are moved to
/// the right-hand side by the caller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Bc {
    /// Unknowns at the N interior nodes; zero value at both end nodes (a distance h
    /// beyond the first and last unknown). DST-I.
    DirichletNode,
    /// Cell-centred unknowns; zero value at both faces (antisymmetric ghost). DST-II/III.
    DirichletFace,
    /// Cell-centred unknowns; zero normal gradient at both faces (symmetric ghost).
    /// DCT-II/III. The k = 0 mode (the constant) has eigenvalue 0.
    NeumannFace,
    /// Cell-centred unknowns; zero value at the low face, zero gradient at the high face.
    /// DST-IV.
    DirichletNeumann,
    /// Cell-centred unknowns; zero gradient at the low face, zero value at the high face.
    /// DCT-IV (the pressure correction in x: φ = 0 at the outflow).
    NeumannDirichlet,
    /// Unknowns at nodes 1..N; zero value at node 0, zero gradient at node N, the last
    /// unknown (mirror ghost u_{N+1} = u_{N−1}). DST-III forward, DST-II inverse (the
    /// u-velocity in x: inflow face Dirichlet, outflow face do-nothing).
    DirichletNeumannNode,
    /// N points on a ring. Discrete Hartley transform via a complex FFT; k = 0 has
    /// eigenvalue 0.
    Periodic,
}

impl Bc {
    /// All variants, for tests and tables.
    pub const ALL: [Bc; 7] = [
        Bc::DirichletNode,
        Bc::DirichletFace,
        Bc::NeumannFace,
        Bc::DirichletNeumann,
        Bc::NeumannDirichlet,
        Bc::DirichletNeumannNode,
        Bc::Periodic,
    ];

    /// The 1-D eigenvalues of `−d²/dx²_h` (so ≥ 0) with `n` unknowns and spacing `h`,
    /// indexed like the spectral output of [`Transform1d::forward`].
    pub fn eigenvalues(self, n: usize, h: f64) -> Vec<f64> {
        let nf = n as f64;
        let pi = std::f64::consts::PI;
        (0..n)
            .map(|k| {
                let kf = k as f64;
                let theta = match self {
                    Bc::DirichletNode => pi * (kf + 1.0) / (nf + 1.0),
                    Bc::DirichletFace => pi * (kf + 1.0) / nf,
                    Bc::NeumannFace => pi * kf / nf,
                    Bc::DirichletNeumann | Bc::NeumannDirichlet | Bc::DirichletNeumannNode => {
                        pi * (2.0 * kf + 1.0) / (2.0 * nf)
                    }
                    Bc::Periodic => 2.0 * pi * kf / nf,
                };
                // 2 − 2cos θ = 4 sin²(θ/2), exact zero at θ = 0 and no cancellation near it.
                let s = (0.5 * theta).sin();
                4.0 * s * s / (h * h)
            })
            .collect()
    }

    /// The two out-of-range neighbours of a line of `n` unknowns, as `(index, coefficient)`
    /// pairs: the ghost value below index 0 is `coef · u[index]`, likewise above `n − 1`.
    fn ghosts(self, n: usize) -> [(usize, f64); 2] {
        let last = n - 1;
        match self {
            Bc::DirichletNode => [(0, 0.0), (0, 0.0)],
            Bc::DirichletFace => [(0, -1.0), (last, -1.0)],
            Bc::NeumannFace => [(0, 1.0), (last, 1.0)],
            Bc::DirichletNeumann => [(0, -1.0), (last, 1.0)],
            Bc::NeumannDirichlet => [(0, 1.0), (last, -1.0)],
            // Mirror about the last node; with n = 1 the mirror image is the Dirichlet node.
            Bc::DirichletNeumannNode if n >= 2 => [(0, 0.0), (n - 2, 1.0)],
            Bc::DirichletNeumannNode => [(0, 0.0), (0, 0.0)],
            Bc::Periodic => [(last, 1.0), (0, 1.0)],
        }
    }

    /// True when the 1-D operator has a zero eigenvalue (the constant mode).
    pub fn has_null_mode(self) -> bool {
        matches!(self, Bc::NeumannFace | Bc::Periodic)
    }
}

/// The planned rustdct/rustfft transform behind one axis.
#[derive(Clone)]
enum Plan {
    Dst1(Arc<dyn Dst1<f64>>),
    Type23(Arc<dyn TransformType2And3<f64>>),
    Type4(Arc<dyn TransformType4<f64>>),
    Hartley(Arc<dyn Fft<f64>>),
}

/// Reusable scratch for [`Transform1d`] (one per thread; never shared).
pub struct LineScratch {
    real: Vec<f64>,
    cplx: Vec<Complex<f64>>,
    fft: Vec<Complex<f64>>,
}

/// The 1-D transform pair that diagonalises the second difference for one [`Bc`].
///
/// `forward` maps values to modal coefficients indexed like [`Bc::eigenvalues`];
/// `inverse(forward(x)) = norm() · x` (both are unnormalised, as rustdct's are).
#[derive(Clone)]
pub struct Transform1d {
    bc: Bc,
    n: usize,
    plan: Plan,
}

impl Transform1d {
    /// Plans the transform for `n ≥ 1` unknowns.
    pub fn new(bc: Bc, n: usize) -> Result<Self, FluidError> {
        let mut dct = DctPlanner::new();
        Self::with_planners(bc, n, &mut dct, &mut FftPlanner::new())
    }

    fn with_planners(
        bc: Bc,
        n: usize,
        dct: &mut DctPlanner<f64>,
        fft: &mut FftPlanner<f64>,
    ) -> Result<Self, FluidError> {
        if n == 0 {
            return Err(FluidError::InvalidGrid("a transform needs n ≥ 1".into()));
        }
        let plan = match bc {
            Bc::DirichletNode => Plan::Dst1(dct.plan_dst1(n)),
            Bc::DirichletFace | Bc::NeumannFace | Bc::DirichletNeumannNode => {
                Plan::Type23(dct.plan_dct2(n))
            }
            Bc::DirichletNeumann | Bc::NeumannDirichlet => Plan::Type4(dct.plan_dct4(n)),
            Bc::Periodic => Plan::Hartley(fft.plan_fft_forward(n)),
        };
        Ok(Self { bc, n, plan })
    }

    /// Number of unknowns along the line.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false (n ≥ 1).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The boundary condition this transform diagonalises.
    pub fn bc(&self) -> Bc {
        self.bc
    }

    /// The factor `c` with `inverse(forward(x)) = c x`.
    pub fn norm(&self) -> f64 {
        let n = self.n as f64;
        match self.bc {
            Bc::DirichletNode => 0.5 * (n + 1.0),
            Bc::Periodic => n,
            _ => 0.5 * n,
        }
    }

    /// Scratch sized for this transform.
    pub fn scratch(&self) -> LineScratch {
        let (real, cplx, fft) = match &self.plan {
            Plan::Dst1(p) => (p.get_scratch_len(), 0, 0),
            Plan::Type23(p) => (p.get_scratch_len(), 0, 0),
            Plan::Type4(p) => (p.get_scratch_len(), 0, 0),
            Plan::Hartley(p) => (0, self.n, p.get_inplace_scratch_len()),
        };
        LineScratch {
            real: vec![0.0; real],
            cplx: vec![Complex::new(0.0, 0.0); cplx],
            fft: vec![Complex::new(0.0, 0.0); fft],
        }
    }

    /// Values → modal coefficients, in place (`line.len()` must be `len()`).
    pub fn forward(&self, line: &mut [f64], s: &mut LineScratch) {
        debug_assert_eq!(line.len(), self.n);
        match (&self.plan, self.bc) {
            (Plan::Dst1(p), _) => dst1(p.as_ref(), line, s),
            (Plan::Type23(p), Bc::DirichletFace) => p.process_dst2_with_scratch(line, &mut s.real),
            (Plan::Type23(p), Bc::NeumannFace) => p.process_dct2_with_scratch(line, &mut s.real),
            (Plan::Type23(p), _) => p.process_dst3_with_scratch(line, &mut s.real),
            (Plan::Type4(p), Bc::DirichletNeumann) => {
                p.process_dst4_with_scratch(line, &mut s.real)
            }
            (Plan::Type4(p), _) => p.process_dct4_with_scratch(line, &mut s.real),
            (Plan::Hartley(p), _) => hartley(p.as_ref(), line, s),
        }
    }

    /// Modal coefficients → values, in place; `inverse(forward(x)) = norm() · x`.
    pub fn inverse(&self, line: &mut [f64], s: &mut LineScratch) {
        debug_assert_eq!(line.len(), self.n);
        match (&self.plan, self.bc) {
            (Plan::Dst1(p), _) => dst1(p.as_ref(), line, s),
            (Plan::Type23(p), Bc::DirichletFace) => p.process_dst3_with_scratch(line, &mut s.real),
            (Plan::Type23(p), Bc::NeumannFace) => p.process_dct3_with_scratch(line, &mut s.real),
            (Plan::Type23(p), _) => p.process_dst2_with_scratch(line, &mut s.real),
            (Plan::Type4(p), Bc::DirichletNeumann) => {
                p.process_dst4_with_scratch(line, &mut s.real)
            }
            (Plan::Type4(p), _) => p.process_dct4_with_scratch(line, &mut s.real),
            (Plan::Hartley(p), _) => hartley(p.as_ref(), line, s),
        }
    }
}

/// DST-I with a zeroed scratch. rustdct 0.7.1's `Dst1ConvertToFft` (used for n ≥ 25)
/// never writes the two zero entries (0 and n+1) of its odd extension in the scratch, so a
/// reused scratch leaks the previous call's FFT output into the result (measured: errors
/// 1e-12 at n = 30, 1e-6 at n = 64). Zeroing costs O(n), small next to the transform.
fn dst1(p: &dyn Dst1<f64>, line: &mut [f64], s: &mut LineScratch) {
    s.real.iter_mut().for_each(|v| *v = 0.0);
    p.process_dst1_with_scratch(line, &mut s.real);
}

/// Discrete Hartley transform `H_k = Σ x_j cas(2πjk/N)` = Re X_k − Im X_k of the forward
/// FFT. Real in, real out, self-inverse up to N, and each cas mode is an eigenvector of
/// the periodic second difference, so the solver pipeline stays real on every axis.
fn hartley(fft: &dyn Fft<f64>, line: &mut [f64], s: &mut LineScratch) {
    for (c, &x) in s.cplx.iter_mut().zip(line.iter()) {
        *c = Complex::new(x, 0.0);
    }
    fft.process_with_scratch(&mut s.cplx, &mut s.fft);
    for (x, c) in line.iter_mut().zip(s.cplx.iter()) {
        *x = c.re - c.im;
    }
}

/// Copies the `rows × cols` row-major block `src` into `dst` as `cols × rows`.
fn transpose(src: &[f64], dst: &mut [f64], rows: usize, cols: usize) {
    for r in 0..rows {
        let row = &src[r * cols..(r + 1) * cols];
        for (c, &v) in row.iter().enumerate() {
            dst[c * rows + r] = v;
        }
    }
}

/// Per-task scratch of the x–y slab passes.
struct SlabScratch {
    x: LineScratch,
    y: LineScratch,
    t: Vec<f64>,
}

fn check_coefficients(alpha: f64, beta: f64) -> Result<(), FluidError> {
    if !(alpha.is_finite() && beta.is_finite() && alpha >= 0.0 && beta >= 0.0) {
        return Err(FluidError::InvalidCoefficients(format!(
            "α = {alpha}, β = {beta}: both must be finite and ≥ 0"
        )));
    }
    if alpha == 0.0 && beta == 0.0 {
        return Err(FluidError::InvalidCoefficients(
            "α = β = 0: the operator is zero".into(),
        ));
    }
    Ok(())
}

/// Exact fast solver of `(α I − β L_h) φ = f` on a [`Grid`] with one [`Bc`] per axis.
///
/// Plans and the work buffer are built once in [`HelmholtzSolver::new`]; each
/// [`solve`](HelmholtzSolver::solve) is three parallel passes (rayon, over independent
/// x–y slabs or x–z planes), so the result is bitwise identical for any thread count.
///
/// **Singular case.** With `α = 0` and every axis `NeumannFace` or `Periodic`, the
/// operator annihilates constants. The solver then sets the constant mode to zero: the
/// returned φ has zero (arithmetic cell) mean and solves the problem for `f − mean(f)`,
/// which is `f` itself when `f` is compatible (mean zero), as a projection's divergence is.
pub struct HelmholtzSolver {
    grid: Grid,
    bc: [Bc; 3],
    alpha: f64,
    beta: f64,
    tr: [Transform1d; 3],
    lambda: [Vec<f64>; 3],
    inv_norm: f64,
    singular: bool,
    work: Vec<f64>,
}

impl HelmholtzSolver {
    /// Plans the solver. `α, β ≥ 0` (finite, not both zero); `α > 0` makes every case
    /// non-singular, `α = 0` is the Poisson problem.
    pub fn new(grid: Grid, bc: [Bc; 3], alpha: f64, beta: f64) -> Result<Self, FluidError> {
        let grid = Grid::new(grid.n, grid.h)?;
        check_coefficients(alpha, beta)?;
        let mut dct = DctPlanner::new();
        let mut fft = FftPlanner::new();
        let mut plan = |a: usize| Transform1d::with_planners(bc[a], grid.n[a], &mut dct, &mut fft);
        let tr = [plan(0)?, plan(1)?, plan(2)?];
        let lambda = [0, 1, 2].map(|a| bc[a].eigenvalues(grid.n[a], grid.h[a]));
        let inv_norm = 1.0 / (tr[0].norm() * tr[1].norm() * tr[2].norm());
        let singular = alpha == 0.0 && bc.iter().all(|b| b.has_null_mode());
        Ok(Self {
            grid,
            bc,
            alpha,
            beta,
            tr,
            lambda,
            inv_norm,
            singular,
            work: vec![0.0; grid.len()],
        })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The boundary conditions per axis.
    pub fn bc(&self) -> [Bc; 3] {
        self.bc
    }

    /// `(α, β)`.
    pub fn coefficients(&self) -> (f64, f64) {
        (self.alpha, self.beta)
    }

    /// True when the operator is singular (α = 0, constant null mode on every axis) and
    /// [`solve`](Self::solve) projects out the mean.
    pub fn is_singular(&self) -> bool {
        self.singular
    }

    /// Solves `(α I − β L_h) out = f`. See the type's docs for the singular case.
    ///
    /// # Panics
    /// If `f` or `out` is not `grid().len()` long.
    pub fn solve(&mut self, f: &[f64], out: &mut [f64]) {
        let n = self.grid.len();
        assert_eq!(f.len(), n, "HelmholtzSolver::solve: f has the wrong length");
        assert_eq!(
            out.len(),
            n,
            "HelmholtzSolver::solve: out has the wrong length"
        );
        let [nx, ny, nz] = self.grid.n;
        let [tx, ty, tz] = &self.tr;
        let [lx, ly, lz] = &self.lambda;
        let (alpha, beta, inv_norm) = (self.alpha, self.beta, self.inv_norm);
        let slab_scratch = || SlabScratch {
            x: tx.scratch(),
            y: ty.scratch(),
            t: vec![0.0; nx * ny],
        };

        // Pass 1: forward x and y within each z-slab (y-lines made contiguous by a local
        // transpose of the slab, which stays in cache).
        out.copy_from_slice(f);
        out.par_chunks_mut(nx * ny)
            .for_each_init(slab_scratch, |s, slab| {
                for line in slab.chunks_exact_mut(nx) {
                    tx.forward(line, &mut s.x);
                }
                transpose(slab, &mut s.t, ny, nx);
                for line in s.t.chunks_exact_mut(ny) {
                    ty.forward(line, &mut s.y);
                }
                transpose(&s.t, slab, nx, ny);
            });

        // Pass 2: per y-plane, gather z-lines into `work` (layout [j][i][k], z fastest),
        // forward z, divide by the eigenvalue sum, inverse z: z is last in and first out,
        // so the modal division needs no extra pass.
        let src: &[f64] = out;
        self.work.par_chunks_mut(nx * nz).enumerate().for_each_init(
            || tz.scratch(),
            |s, (j, plane)| {
                for k in 0..nz {
                    let row = &src[(k * ny + j) * nx..(k * ny + j + 1) * nx];
                    for (i, &v) in row.iter().enumerate() {
                        plane[i * nz + k] = v;
                    }
                }
                for (i, line) in plane.chunks_exact_mut(nz).enumerate() {
                    tz.forward(line, s);
                    let base = alpha + beta * (lx[i] + ly[j]);
                    for (v, &l) in line.iter_mut().zip(lz.iter()) {
                        let d = base + beta * l;
                        // d = 0 only for the constant mode of the singular case: drop it
                        // (mean projection); every other d is > 0.
                        *v = if d == 0.0 { 0.0 } else { *v * inv_norm / d };
                    }
                    tz.inverse(line, s);
                }
            },
        );

        // Pass 3: scatter back per z-slab, inverse y and x.
        let work: &[f64] = &self.work;
        out.par_chunks_mut(nx * ny)
            .enumerate()
            .for_each_init(slab_scratch, |s, (k, slab)| {
                for (p, v) in slab.iter_mut().enumerate() {
                    *v = work[p * nz + k];
                }
                transpose(slab, &mut s.t, ny, nx);
                for line in s.t.chunks_exact_mut(ny) {
                    ty.inverse(line, &mut s.y);
                }
                transpose(&s.t, slab, nx, ny);
                for line in slab.chunks_exact_mut(nx) {
                    tx.inverse(line, &mut s.x);
                }
            });
    }

    /// Applies this solver's operator: `out = (α I − β L_h) u` (see [`apply_operator`]).
    pub fn apply(&self, u: &[f64], out: &mut [f64]) {
        apply_operator(&self.grid, self.bc, self.alpha, self.beta, u, out);
    }
}

/// `out = (α I − β L_h) u` by the 7-point stencil with the ghost rules of each axis's
/// [`Bc`] (the table in the module docs). Parallel over z-slabs.
///
/// # Panics
/// If `u` or `out` is not `grid.len()` long.
pub fn apply_operator(grid: &Grid, bc: [Bc; 3], alpha: f64, beta: f64, u: &[f64], out: &mut [f64]) {
    let n = grid.len();
    assert_eq!(u.len(), n, "apply_operator: u has the wrong length");
    assert_eq!(out.len(), n, "apply_operator: out has the wrong length");
    let [nx, ny, _] = grid.n;
    // Neighbour tables per axis: (index along the axis, coefficient) below and above.
    let table = |a: usize| -> Vec<[(usize, f64); 2]> {
        let m = grid.n[a];
        let [glo, ghi] = bc[a].ghosts(m);
        (0..m)
            .map(|i| {
                let lo = if i > 0 { (i - 1, 1.0) } else { glo };
                let hi = if i + 1 < m { (i + 1, 1.0) } else { ghi };
                [lo, hi]
            })
            .collect()
    };
    let (tx, ty, tz) = (table(0), table(1), table(2));
    let ih2 = grid.h.map(|h| 1.0 / (h * h));
    out.par_chunks_mut(nx * ny)
        .enumerate()
        .for_each(|(k, slab)| {
            let [zl, zh] = tz[k];
            for j in 0..ny {
                let [yl, yh] = ty[j];
                for i in 0..nx {
                    let [xl, xh] = tx[i];
                    let c = u[grid.idx(i, j, k)];
                    let d2x =
                        xl.1 * u[grid.idx(xl.0, j, k)] + xh.1 * u[grid.idx(xh.0, j, k)] - 2.0 * c;
                    let d2y =
                        yl.1 * u[grid.idx(i, yl.0, k)] + yh.1 * u[grid.idx(i, yh.0, k)] - 2.0 * c;
                    let d2z =
                        zl.1 * u[grid.idx(i, j, zl.0)] + zh.1 * u[grid.idx(i, j, zh.0)] - 2.0 * c;
                    let lap = d2x * ih2[0] + d2y * ih2[1] + d2z * ih2[2];
                    slab[j * nx + i] = alpha * c - beta * lap;
                }
            }
        });
}
