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
//! | [`Bc`] | unknowns | ghost rule | forward / inverse | θ_k, k = 0..N−1 | norm c |
//! |---|---|---|---|---|---|
//! | `DirichletNode` | interior nodes 1..N | u₀ = u_{N+1} = 0 | DST-I / DST-I | π(k+1)/(N+1) | (N+1)/2 |
//! | `DirichletFace` | cell centres | u₋₁ = −u₀, u_N = −u_{N−1} | DST-II / DST-III | π(k+1)/N | N/2 |
//! | `NeumannFace` | cell centres | u₋₁ = u₀, u_N = u_{N−1} | DCT-II / DCT-III | πk/N | N/2 |
//! | `DirichletNeumann` | cell centres | u₋₁ = −u₀, u_N = u_{N−1} | DST-IV / DST-IV | π(2k+1)/(2N) | N/2 |
//! | `NeumannDirichlet` | cell centres | u₋₁ = u₀, u_N = −u_{N−1} | DCT-IV / DCT-IV | π(2k+1)/(2N) | N/2 |
//! | `DirichletNeumannNode` | nodes 1..N (node N on the Neumann wall) | u₀ = 0, u_{N+1} = u_{N−1} | DST-III / DST-II | π(2k+1)/(2N) | N/2 |
//! | `Periodic` | N points on a ring | u₋₁ = u_{N−1}, u_N = u₀ | Hartley / Hartley (via complex FFT) | 2πk/N | N |
//!
//! The transforms are unnormalised (rustdct's convention): `inverse(forward(x)) = c x`
//! with the norm `c` of the table ([`Transform1d::norm`]); the solver folds
//! `1/(c_x c_y c_z)` into the modal division, so there is one scaling pass.
//!
//! **Two paths per transform.** [`Transform1d::forward`]/[`Transform1d::inverse`] are the
//! single-line rustdct transforms (the reference). [`Transform1d::forward_pair`]/
//! [`Transform1d::inverse_pair`] compute the same transforms of two lines at once (same
//! scaling, same spectral order as [`Bc::eigenvalues`]; equal to the single-line ones to
//! ≤ 5e-15 relative, tests/transforms.rs) on rustfft complex FFTs whose every input entry
//! carries data. rustdct instead runs its type-2/3 transforms through a complex FFT of
//! real input (half of it zero), its even-length type-4 through a DCT-III plus a DST-III
//! of half length (each again half zero), and its DST-I through an FFT of the real odd
//! extension of length 2(N+1) (three quarters zero). The paired algorithms:
//!
//! | transform | paired algorithm (`a`, `b`: the two lines) | complex FFT points per line (rustdct's) |
//! |---|---|---|
//! | DCT-II, DST-II | Makhoul 1980: even samples in order, then odd samples reversed (negated for DST-II), as `z = v_a + i v_b`; `Z = FFT_N(z)`; separate `V_a[k] = (Z[k] + Z̄[N−k])/2`, `V_b[k] = (Z[k] − Z̄[N−k])/2i`; `X[k] = Re(e^{−iπk/2N} V[k])` (DST-II: X reversed); modes k and N−k from the same two loads | N/2 (N) |
//! | DCT-III, DST-III | the inverse: `z[k] = ((X_a[k] − X_b[N−k]) + i (X_a[N−k] + X_b[k])) e^{−iπk/2N}/2` is `a`'s Hermitian pre-twiddled input plus i times `b`'s, so `FFT_N(z) = y_a + i y_b` needs no separation; un-permute (DST-III: X read reversed, odd samples negated) | N/2 (N) |
//! | DCT-IV, DST-IV, N even | one N/2-point FFT per line of `(x[2j] + i x[N−1−2j]) e^{−iπ(4j+1)/4N}`, then `W[k] = e^{−iπk/N} Z[k]`, `X[2k] = Re W[k]`, `X[N−1−2k] = −Im W[k]`; DST-IV(x)_k = (−1)^k DCT-IV(reversed x)_k; no waste, so no pairing | N/2 (N) |
//! | DCT-IV, DST-IV, N odd | rustdct's single-line transform, twice | (N) |
//! | DST-I | FFTPACK's sint, M = N+1: `y_j = sin(πj/M)(x_j + x_{M−j}) + (x_j − x_{M−j})/2` (1-based x, x₀ = 0), both lines in one `FFT_M` and separated as for DCT-II; `S_{2k} = −Im Y_k`, `S_{2k+1} = S_{2k−1} + Re Y_k`, `S₁ = Re Y₀/2` (a running sum: error grows like √N ε; worst measured 4e-15 over N ≤ 450) | (N+1)/2 (2(N+1)) |
//! | Hartley | `Z = FFT_N(a + i b)`, separate as for DCT-II, `H = Re − Im` of each spectrum | N/2 (N) |
//!
//! The solver pairs lines (0, 1), (2, 3), … of every pass by their index; an odd last line
//! takes the single-line path. The result is therefore bitwise identical for any thread
//! count, though not bitwise equal to an all-single-line solve: a paired line's round-off
//! scales with the larger line of its pair (measured residuals 1.2–2.6× the single-line
//! path's: 3.1e-14 vs 1.8e-14 worst over the 114 cases of tests/transforms.rs, 1.3e-13 vs
//! 5.0e-14 for transform_bench's smooth pressure right-hand side).
//!
//! Speed (150×100×100, 2-core AMD EPYC, one session, medians of 7, range over repeats;
//! `--bench transform_bench` and `benches/peer/fftw_peer.sh`): pressure Poisson solve
//! 48.4–49.0 ms on 1 thread and 24.5–25.2 ms on 2, against FFTW 3.3.10's r2r
//! (FFTW_MEASURE) 55.9–56.6 / 29.2–30.1 ms, i.e. ≈ 0.86× / 0.84× FFTW's time (the
//! single-line rustdct path: 94 / 48 ms). The u-velocity Helmholtz solve takes the same.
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
    pub const ALL: [Bc; 7] =
        [Bc::DirichletNode, Bc::DirichletFace, Bc::NeumannFace, Bc::DirichletNeumann, Bc::NeumannDirichlet, Bc::DirichletNeumannNode, Bc::Periodic];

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
                    Bc::DirichletNeumann | Bc::NeumannDirichlet | Bc::DirichletNeumannNode => pi * (2.0 * kf + 1.0) / (2.0 * nf),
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

/// The planned rustdct/rustfft transform behind one axis: the single-line path
/// ([`Transform1d::forward`], [`Transform1d::inverse`]).
#[derive(Clone)]
enum Plan {
    Dst1(Arc<dyn Dst1<f64>>),
    Type23(Arc<dyn TransformType2And3<f64>>),
    Type4(Arc<dyn TransformType4<f64>>),
    Hartley(Arc<dyn Fft<f64>>),
}

/// The paired fast path ([`Transform1d::forward_pair`], [`Transform1d::inverse_pair`]):
/// rustfft complex FFTs with every input entry carrying data (module docs, second table).
#[derive(Clone)]
enum PairPlan {
    /// DCT-II/III and DST-II/III (Makhoul): one N-point FFT per two lines;
    /// `tw[k] = ½ (cos, sin)(πk/2N)`.
    Type23 { fft: Arc<dyn Fft<f64>>, tw: Arc<[Complex<f64>]> },
    /// DCT-IV/DST-IV of even N: one N/2-point FFT per line (already waste-free);
    /// `pre[j] = e^{−iπ(4j+1)/4N}`, `post[k] = e^{−iπk/N}`.
    Type4 { fft: Arc<dyn Fft<f64>>, pre: Arc<[Complex<f64>]>, post: Arc<[Complex<f64>]> },
    /// DST-I (FFTPACK's sint): one (N+1)-point FFT per two lines; `sin[j] = sin(πj/(N+1))`.
    Dst1 { fft: Arc<dyn Fft<f64>>, sin: Arc<[f64]> },
    /// Hartley: one N-point FFT per two lines.
    Hartley(Arc<dyn Fft<f64>>),
    /// No paired algorithm (DCT-IV/DST-IV of odd N): two single-line rustdct calls.
    Single,
}

/// Reusable scratch for [`Transform1d`] (one per thread; never shared).
pub struct LineScratch {
    real: Vec<f64>,
    cplx: Vec<Complex<f64>>,
    fft: Vec<Complex<f64>>,
    /// Paired path: FFT input, FFT output, FFT scratch.
    zi: Vec<Complex<f64>>,
    zo: Vec<Complex<f64>>,
    zs: Vec<Complex<f64>>,
}

/// The 1-D transform pair that diagonalises the second difference for one [`Bc`].
///
/// `forward` maps values to modal coefficients indexed like [`Bc::eigenvalues`];
/// `inverse(forward(x)) = norm() · x` (both are unnormalised, as rustdct's are).
/// `forward_pair`/`inverse_pair` compute the same transforms of two lines at once
/// (equal to the single-line ones to round-off, ≈ 1e-15 relative).
#[derive(Clone)]
pub struct Transform1d {
    bc: Bc,
    n: usize,
    plan: Plan,
    pair: PairPlan,
}

fn unit(angle: f64) -> Complex<f64> {
    Complex::new(angle.cos(), angle.sin())
}

impl Transform1d {
    /// Plans the transform for `n ≥ 1` unknowns.
    pub fn new(bc: Bc, n: usize) -> Result<Self, FluidError> {
        let mut dct = DctPlanner::new();
        Self::with_planners(bc, n, &mut dct, &mut FftPlanner::new())
    }

    fn with_planners(bc: Bc, n: usize, dct: &mut DctPlanner<f64>, fft: &mut FftPlanner<f64>) -> Result<Self, FluidError> {
        if n == 0 {
            return Err(FluidError::InvalidGrid("a transform needs n ≥ 1".into()));
        }
        let pi = std::f64::consts::PI;
        let nf = n as f64;
        let (plan, pair) = match bc {
            Bc::DirichletNode => {
                let m = n + 1;
                let sin = (0..m).map(|j| (pi * j as f64 / m as f64).sin()).collect();
                (Plan::Dst1(dct.plan_dst1(n)), PairPlan::Dst1 { fft: fft.plan_fft_forward(m), sin })
            }
            Bc::DirichletFace | Bc::NeumannFace | Bc::DirichletNeumannNode => {
                let tw = (0..n).map(|k| 0.5 * unit(pi * k as f64 / (2.0 * nf))).collect();
                (Plan::Type23(dct.plan_dct2(n)), PairPlan::Type23 { fft: fft.plan_fft_forward(n), tw })
            }
            Bc::DirichletNeumann | Bc::NeumannDirichlet => {
                let pair = if n % 2 == 0 {
                    let m = n / 2;
                    PairPlan::Type4 {
                        fft: fft.plan_fft_forward(m),
                        pre: (0..m).map(|j| unit(-pi * (4 * j + 1) as f64 / (4.0 * nf))).collect(),
                        post: (0..m).map(|k| unit(-pi * k as f64 / nf)).collect(),
                    }
                } else {
                    PairPlan::Single
                };
                (Plan::Type4(dct.plan_dct4(n)), pair)
            }
            Bc::Periodic => {
                let p = fft.plan_fft_forward(n);
                (Plan::Hartley(Arc::clone(&p)), PairPlan::Hartley(p))
            }
        };
        Ok(Self { bc, n, plan, pair })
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

    /// Scratch sized for this transform (both paths).
    pub fn scratch(&self) -> LineScratch {
        let (real, cplx, fft) = match &self.plan {
            Plan::Dst1(p) => (p.get_scratch_len(), 0, 0),
            Plan::Type23(p) => (p.get_scratch_len(), 0, 0),
            Plan::Type4(p) => (p.get_scratch_len(), 0, 0),
            Plan::Hartley(p) => (0, self.n, p.get_inplace_scratch_len()),
        };
        let (z, zs) = match &self.pair {
            PairPlan::Type23 { fft, .. } | PairPlan::Type4 { fft, .. } | PairPlan::Dst1 { fft, .. } | PairPlan::Hartley(fft) => {
                (fft.len(), fft.get_outofplace_scratch_len())
            }
            PairPlan::Single => (0, 0),
        };
        let zero = Complex::new(0.0, 0.0);
        LineScratch { real: vec![0.0; real], cplx: vec![zero; cplx], fft: vec![zero; fft], zi: vec![zero; z], zo: vec![zero; z], zs: vec![zero; zs] }
    }

    /// Values → modal coefficients, in place (`line.len()` must be `len()`); rustdct.
    pub fn forward(&self, line: &mut [f64], s: &mut LineScratch) {
        debug_assert_eq!(line.len(), self.n);
        match (&self.plan, self.bc) {
            (Plan::Dst1(p), _) => dst1(p.as_ref(), line, s),
            (Plan::Type23(p), Bc::DirichletFace) => p.process_dst2_with_scratch(line, &mut s.real),
            (Plan::Type23(p), Bc::NeumannFace) => p.process_dct2_with_scratch(line, &mut s.real),
            (Plan::Type23(p), _) => p.process_dst3_with_scratch(line, &mut s.real),
            (Plan::Type4(p), Bc::DirichletNeumann) => p.process_dst4_with_scratch(line, &mut s.real),
            (Plan::Type4(p), _) => p.process_dct4_with_scratch(line, &mut s.real),
            (Plan::Hartley(p), _) => hartley(p.as_ref(), line, s),
        }
    }

    /// Modal coefficients → values, in place; `inverse(forward(x)) = norm() · x`; rustdct.
    pub fn inverse(&self, line: &mut [f64], s: &mut LineScratch) {
        debug_assert_eq!(line.len(), self.n);
        match (&self.plan, self.bc) {
            (Plan::Dst1(p), _) => dst1(p.as_ref(), line, s),
            (Plan::Type23(p), Bc::DirichletFace) => p.process_dst3_with_scratch(line, &mut s.real),
            (Plan::Type23(p), Bc::NeumannFace) => p.process_dct3_with_scratch(line, &mut s.real),
            (Plan::Type23(p), _) => p.process_dst2_with_scratch(line, &mut s.real),
            (Plan::Type4(p), Bc::DirichletNeumann) => p.process_dst4_with_scratch(line, &mut s.real),
            (Plan::Type4(p), _) => p.process_dct4_with_scratch(line, &mut s.real),
            (Plan::Hartley(p), _) => hartley(p.as_ref(), line, s),
        }
    }

    /// [`forward`](Self::forward) of two lines at once (each `len()` long), through one
    /// complex FFT where the algorithm allows (module docs).
    pub fn forward_pair(&self, a: &mut [f64], b: &mut [f64], s: &mut LineScratch) {
        self.pair(a, b, s, true);
    }

    /// [`inverse`](Self::inverse) of two lines at once (each `len()` long).
    pub fn inverse_pair(&self, a: &mut [f64], b: &mut [f64], s: &mut LineScratch) {
        self.pair(a, b, s, false);
    }

    fn pair(&self, a: &mut [f64], b: &mut [f64], s: &mut LineScratch, forward: bool) {
        assert!(a.len() == self.n && b.len() == self.n, "Transform1d: a line has the wrong length");
        match &self.pair {
            PairPlan::Type23 { fft, tw } => {
                let f = fft.as_ref();
                match (self.bc, forward) {
                    (Bc::NeumannFace, true) => type2_pair::<false>(f, tw, a, b, s),
                    (Bc::NeumannFace, false) => type3_pair::<false>(f, tw, a, b, s),
                    (Bc::DirichletFace, true) => type2_pair::<true>(f, tw, a, b, s),
                    (Bc::DirichletFace, false) => type3_pair::<true>(f, tw, a, b, s),
                    // DirichletNeumannNode: DST-III forward, DST-II inverse.
                    (_, true) => type3_pair::<true>(f, tw, a, b, s),
                    (_, false) => type2_pair::<true>(f, tw, a, b, s),
                }
            }
            PairPlan::Type4 { fft, pre, post } => {
                let f = fft.as_ref();
                if self.bc == Bc::DirichletNeumann {
                    type4_line::<true>(f, pre, post, a, s);
                    type4_line::<true>(f, pre, post, b, s);
                } else {
                    type4_line::<false>(f, pre, post, a, s);
                    type4_line::<false>(f, pre, post, b, s);
                }
            }
            PairPlan::Dst1 { fft, sin } => dst1_pair(fft.as_ref(), sin, a, b, s),
            PairPlan::Hartley(fft) => hartley_pair(fft.as_ref(), a, b, s),
            PairPlan::Single if forward => {
                self.forward(a, s);
                self.forward(b, s);
            }
            PairPlan::Single => {
                self.inverse(a, s);
                self.inverse(b, s);
            }
        }
    }

    /// Forward (`forward = true`) or inverse transform of every line of `buf` (consecutive
    /// rows of `len()`): lines (0, 1), (2, 3), … in pairs, an odd last line alone. The
    /// pairing depends on the line index only, never on the thread.
    fn lines(&self, buf: &mut [f64], s: &mut LineScratch, forward: bool) {
        let mut pairs = buf.chunks_exact_mut(2 * self.n);
        for p in &mut pairs {
            let (a, b) = p.split_at_mut(self.n);
            self.pair(a, b, s, forward);
        }
        let rest = pairs.into_remainder();
        if !rest.is_empty() {
            if forward {
                self.forward(rest, s);
            } else {
                self.inverse(rest, s);
            }
        }
    }
}

/// DST-I with a zeroed scratch. rustdct 0.7.1's `Dst1ConvertToFft` (used for n ≥ 25)
/// never writes the two zero entries (0 and n+1) of its odd extension in the scratch, so a
/// reused scratch leaks the previous call's FFT output into the result (measured: errors
/// 1e-12 at n = 30, 1e-6 at n = 64). Zeroing costs O(n), small next to the transform.
/// (Single-line path only; the paired path has its own DST-I.)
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

/// Runs the paired path's FFT `s.zi → s.zo` (the input is clobbered).
fn run_fft(fft: &dyn Fft<f64>, s: &mut LineScratch) {
    fft.process_outofplace_with_scratch(&mut s.zi, &mut s.zo, &mut s.zs);
}

/// DCT-II (`DST = false`) or DST-II (`DST = true`) of lines `a` and `b` (Makhoul 1980):
/// even samples in order then odd samples reversed (negated for DST-II) form
/// `z = v_a + i v_b`; `Z = FFT_N(z)`; the spectra separate as `V_a[k] = (Z[k] + Z̄[N−k])/2`,
/// `V_b[k] = (Z[k] − Z̄[N−k])/2i`, and `X[k] = Re(e^{−iπk/2N} V[k])` (DST-II: `X` reversed).
/// Modes k and N−k are computed together from `Z[k]`, `Z[N−k]` (twiddle of N−k: the
/// swapped twiddle of k).
fn type2_pair<const DST: bool>(fft: &dyn Fft<f64>, tw: &[Complex<f64>], a: &mut [f64], b: &mut [f64], s: &mut LineScratch) {
    let n = a.len();
    let h = n.div_ceil(2);
    let sg = if DST { -1.0 } else { 1.0 };
    let (even, odd) = s.zi[..n].split_at_mut(h);
    for (((e, o), pa), pb) in even.iter_mut().zip(odd.iter_mut().rev()).zip(a.chunks_exact(2)).zip(b.chunks_exact(2)) {
        *e = Complex::new(pa[0], pb[0]);
        *o = Complex::new(sg * pa[1], sg * pb[1]);
    }
    if n % 2 == 1 {
        even[h - 1] = Complex::new(a[n - 1], b[n - 1]);
    }
    run_fft(fft, s);
    let z = &s.zo[..n];
    // Output position of mode k.
    let o = |k: usize| if DST { n - 1 - k } else { k };
    // k = 0 (twiddle ½): X = Re/Im Z[0].
    a[o(0)] = z[0].re;
    b[o(0)] = z[0].im;
    for k in 1..h {
        let (zk, zm, t) = (z[k], z[n - k], tw[k]);
        let (rp, rm) = (zk.re + zm.re, zk.re - zm.re);
        let (ip, im) = (zk.im + zm.im, zk.im - zm.im);
        a[o(k)] = t.re * rp + t.im * im;
        b[o(k)] = t.re * ip - t.im * rm;
        a[o(n - k)] = t.im * rp - t.re * im;
        b[o(n - k)] = t.im * ip + t.re * rm;
    }
    if n % 2 == 0 && n > 0 {
        // k = N/2 pairs with itself.
        let (zk, c) = (z[n / 2], tw[n / 2].re);
        a[o(n / 2)] = 2.0 * c * zk.re;
        b[o(n / 2)] = 2.0 * c * zk.im;
    }
}

/// DCT-III (`DST = false`) or DST-III (`DST = true`) of lines `a` and `b`, the inverse
/// of [`type2_pair`] up to N/2: `z[k] = ((X_a[k] − X_b[N−k]) + i (X_a[N−k] + X_b[k]))
/// e^{−iπk/2N}/2` (with `X[N] = 0`; DST-III reads `X` reversed) is Hermitian-symmetric per
/// line, so `FFT_N(z)` carries line a in its real and line b in its imaginary part; the
/// even/odd permutation (odd samples negated for DST-III) puts the samples in place.
fn type3_pair<const DST: bool>(fft: &dyn Fft<f64>, tw: &[Complex<f64>], a: &mut [f64], b: &mut [f64], s: &mut LineScratch) {
    let n = a.len();
    let h = n.div_ceil(2);
    // Position of spectral entry k.
    let at = |k: usize| if DST { n - 1 - k } else { k };
    let zi = &mut s.zi[..n];
    zi[0] = Complex::new(0.5 * a[at(0)], 0.5 * b[at(0)]);
    for k in 1..h {
        let (ak, am, bk, bm, t) = (a[at(k)], a[at(n - k)], b[at(k)], b[at(n - k)], tw[k]);
        // u_k = (ak − bm) + i (am + bk) times conj(t); u_{N−k} = (am − bk) + i (ak + bm)
        // times conj(twiddle N−k) = (t.im, −t.re).
        let (ur, ui) = (ak - bm, am + bk);
        zi[k] = Complex::new(ur * t.re + ui * t.im, ui * t.re - ur * t.im);
        let (vr, vi) = (am - bk, ak + bm);
        zi[n - k] = Complex::new(vr * t.im + vi * t.re, vi * t.im - vr * t.re);
    }
    if n % 2 == 0 && n > 0 {
        let k = n / 2;
        let (ak, bk, t) = (a[at(k)], b[at(k)], tw[k]);
        let (ur, ui) = (ak - bk, ak + bk);
        zi[k] = Complex::new(ur * t.re + ui * t.im, ui * t.re - ur * t.im);
    }
    run_fft(fft, s);
    let sg = if DST { -1.0 } else { 1.0 };
    let (even, odd) = s.zo[..n].split_at(h);
    for (((pa, pb), e), o) in a.chunks_exact_mut(2).zip(b.chunks_exact_mut(2)).zip(even.iter()).zip(odd.iter().rev()) {
        pa[0] = e.re;
        pb[0] = e.im;
        pa[1] = sg * o.re;
        pb[1] = sg * o.im;
    }
    if n % 2 == 1 {
        a[n - 1] = even[h - 1].re;
        b[n - 1] = even[h - 1].im;
    }
}

/// DCT-IV (`DST = false`) or DST-IV (`DST = true`) of one line of even length N through
/// one N/2-point FFT: `z[j] = (x[2j] + i x[N−1−2j]) e^{−iπ(4j+1)/4N}`,
/// `W[k] = e^{−iπk/N} FFT(z)[k]`, `X[2k] = Re W[k]`, `X[N−1−2k] = −Im W[k]`.
/// DST-IV(x)[k] = (−1)^k DCT-IV(reversed x)[k].
fn type4_line<const DST: bool>(fft: &dyn Fft<f64>, pre: &[Complex<f64>], post: &[Complex<f64>], x: &mut [f64], s: &mut LineScratch) {
    let m = x.len() / 2;
    for (((z, p), lo), hi) in s.zi[..m].iter_mut().zip(pre.iter()).zip(x.chunks_exact(2)).zip(x.chunks_exact(2).rev()) {
        // lo = (x[2j], x[2j+1]), hi = (x[N−2−2j], x[N−1−2j]).
        let c = if DST { Complex::new(hi[1], lo[0]) } else { Complex::new(lo[0], hi[1]) };
        *z = c * p;
    }
    run_fft(fft, s);
    let w = &mut s.zo[..m];
    for (v, p) in w.iter_mut().zip(post.iter()) {
        *v *= p;
    }
    let sg = if DST { 1.0 } else { -1.0 };
    // Chunk k = (x[2k], x[2k+1]); x[2k+1] = x[N−1−2k'] with k' = N/2 − 1 − k.
    for ((pair, e), o) in x.chunks_exact_mut(2).zip(w.iter()).zip(w.iter().rev()) {
        pair[0] = e.re;
        pair[1] = sg * o.im;
    }
}

/// DST-I `S[k] = Σ_j x[j] sin(π(j+1)(k+1)/M)`, M = N+1, of lines `a` and `b` through one
/// M-point FFT (FFTPACK's sint): with `x_j` = line[j−1] (x_0 = 0),
/// `y_j = sin(πj/M)(x_j + x_{M−j}) + (x_j − x_{M−j})/2` and `Y = FFT_M(y)` (both lines in
/// one FFT, separated as in [`type2_pair`]), `S_{2k} = −Im Y_k` and
/// `S_{2k+1} = S_{2k−1} + Re Y_k`, `S_1 = Re Y_0 / 2` (1-based S as in x).
fn dst1_pair(fft: &dyn Fft<f64>, sin: &[f64], a: &mut [f64], b: &mut [f64], s: &mut LineScratch) {
    let n = a.len();
    let m = n + 1;
    let zi = &mut s.zi[..m];
    zi[0] = Complex::new(0.0, 0.0);
    // y_j and y_{M−j} share their terms (sin(π(M−j)/M) = sin(πj/M)); j = M/2 (M even)
    // pairs with itself and gives sin·2x + 0.
    for j in 1..=m / 2 {
        // x_j = line[j − 1], x_{M−j} = line[M − j − 1] = line[n − j].
        let (aj, am, bj, bm) = (a[j - 1], a[n - j], b[j - 1], b[n - j]);
        let (sa, da) = (sin[j] * (aj + am), 0.5 * (aj - am));
        let (sb, db) = (sin[j] * (bj + bm), 0.5 * (bj - bm));
        zi[j] = Complex::new(sa + da, sb + db);
        zi[m - j] = Complex::new(sa - da, sb - db);
    }
    run_fft(fft, s);
    let z = &s.zo[..m];
    let (mut sa, mut sb) = (0.5 * z[0].re, 0.5 * z[0].im);
    a[0] = sa;
    b[0] = sb;
    for k in 1..=n / 2 {
        let (zk, zm) = (z[k], z[m - k]);
        // S_{2k} (line index 2k − 1); 2k ≤ n always here.
        a[2 * k - 1] = 0.5 * (zm.im - zk.im);
        b[2 * k - 1] = 0.5 * (zk.re - zm.re);
        if 2 * k < n {
            sa += 0.5 * (zk.re + zm.re);
            sb += 0.5 * (zk.im + zm.im);
            a[2 * k] = sa;
            b[2 * k] = sb;
        }
    }
}

/// Hartley transforms of lines `a` and `b` through one N-point FFT of `a + i b`:
/// `H_a[k] = (Re Z_k − Im Z_k + Re Z_{N−k} + Im Z_{N−k})/2`,
/// `H_b[k] = (Re Z_k + Im Z_k − Re Z_{N−k} + Im Z_{N−k})/2`.
fn hartley_pair(fft: &dyn Fft<f64>, a: &mut [f64], b: &mut [f64], s: &mut LineScratch) {
    let n = a.len();
    for ((z, &x), &y) in s.zi.iter_mut().zip(a.iter()).zip(b.iter()) {
        *z = Complex::new(x, y);
    }
    run_fft(fft, s);
    let z = &s.zo[..n];
    a[0] = z[0].re;
    b[0] = z[0].im;
    for k in 1..n.div_ceil(2) {
        let (zk, zm) = (z[k], z[n - k]);
        a[k] = 0.5 * ((zk.re - zk.im) + (zm.re + zm.im));
        b[k] = 0.5 * ((zk.re + zk.im) - (zm.re - zm.im));
        a[n - k] = 0.5 * ((zm.re - zm.im) + (zk.re + zk.im));
        b[n - k] = 0.5 * ((zm.re + zm.im) - (zk.re - zk.im));
    }
    if n % 2 == 0 && n > 0 {
        // k = N/2 pairs with itself.
        a[n / 2] = z[n / 2].re;
        b[n / 2] = z[n / 2].im;
    }
}

/// Copies the `rows × cols` row-major block `src` into `dst` as `cols × rows`, in 8 × 8
/// tiles (each tile's 8 destination rows stay in L1).
fn transpose(src: &[f64], dst: &mut [f64], rows: usize, cols: usize) {
    const B: usize = 8;
    for r0 in (0..rows).step_by(B) {
        let r1 = (r0 + B).min(rows);
        for c0 in (0..cols).step_by(B) {
            let c1 = (c0 + B).min(cols);
            for r in r0..r1 {
                let row = &src[r * cols + c0..r * cols + c1];
                for (c, &v) in (c0..c1).zip(row) {
                    dst[c * rows + r] = v;
                }
            }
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
        return Err(FluidError::InvalidCoefficients(format!("α = {alpha}, β = {beta}: both must be finite and ≥ 0")));
    }
    if alpha == 0.0 && beta == 0.0 {
        return Err(FluidError::InvalidCoefficients("α = β = 0: the operator is zero".into()));
    }
    Ok(())
}

/// Exact fast solver of `(α I − β L_h) φ = f` on a [`Grid`] with one [`Bc`] per axis.
///
/// Plans are built once in [`HelmholtzSolver::new`]; each
/// [`solve`](HelmholtzSolver::solve) is three parallel passes (rayon, over independent
/// x–y slabs or x–z planes), in place in the output, with lines transformed in pairs fixed
/// by their index (module docs), so the result is bitwise identical for any thread count.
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
        Ok(Self { grid, bc, alpha, beta, tr, lambda, inv_norm, singular })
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
        assert_eq!(out.len(), n, "HelmholtzSolver::solve: out has the wrong length");
        let [nx, ny, nz] = self.grid.n;
        let [tx, ty, tz] = &self.tr;
        let [lx, ly, lz] = &self.lambda;
        let (alpha, beta, inv_norm) = (self.alpha, self.beta, self.inv_norm);
        let slab_scratch = || SlabScratch { x: tx.scratch(), y: ty.scratch(), t: vec![0.0; nx * ny] };

        // Pass 1: forward x and y within each z-slab (y-lines made contiguous by a local
        // transpose of the slab, which stays in cache).
        out.par_chunks_mut(nx * ny).zip(f.par_chunks(nx * ny)).for_each_init(slab_scratch, |s, (slab, src)| {
            slab.copy_from_slice(src);
            tx.lines(slab, &mut s.x, true);
            transpose(slab, &mut s.t, ny, nx);
            ty.lines(&mut s.t, &mut s.y, true);
            transpose(&s.t, slab, nx, ny);
        });

        // Pass 2: per y-plane j, gather its z-lines (the rows (k, j) of every slab k, which
        // no other plane touches) into a plane buffer (layout [i][k], z fastest), forward
        // z, divide by the eigenvalue sum, inverse z, scatter back to the same rows: z is
        // last in and first out, so the modal division needs no extra pass. z-lines
        // (i, i+1) go in pairs.
        let singular = self.singular;
        let divide = |line: &mut [f64], i: usize, j: usize| {
            let base = alpha + beta * (lx[i] + ly[j]);
            for (v, &l) in line.iter_mut().zip(lz.iter()) {
                *v *= inv_norm / (base + beta * l);
            }
            // The divisor is 0 only for the constant mode (0, 0, 0) of the singular case
            // (every other eigenvalue sum is > 0): drop that mode (mean projection).
            if singular && i == 0 && j == 0 {
                line[0] = 0.0;
            }
        };
        let mut planes: Vec<Vec<&mut [f64]>> = (0..ny).map(|_| Vec::with_capacity(nz)).collect();
        for (r, row) in out.chunks_exact_mut(nx).enumerate() {
            planes[r % ny].push(row);
        }
        planes.into_par_iter().enumerate().for_each_init(
            || (tz.scratch(), vec![0.0; nx * nz]),
            |(s, plane), (j, mut rows)| {
                for (k, row) in rows.iter().enumerate() {
                    for (i, &v) in row.iter().enumerate() {
                        plane[i * nz + k] = v;
                    }
                }
                let mut pairs = plane.chunks_exact_mut(2 * nz);
                for (p, two) in (&mut pairs).enumerate() {
                    let (a, b) = two.split_at_mut(nz);
                    tz.forward_pair(a, b, s);
                    divide(a, 2 * p, j);
                    divide(b, 2 * p + 1, j);
                    tz.inverse_pair(a, b, s);
                }
                let last = pairs.into_remainder();
                if !last.is_empty() {
                    tz.forward(last, s);
                    divide(last, nx - 1, j);
                    tz.inverse(last, s);
                }
                for (k, row) in rows.iter_mut().enumerate() {
                    for (i, v) in row.iter_mut().enumerate() {
                        *v = plane[i * nz + k];
                    }
                }
            },
        );

        // Pass 3: inverse y and x per z-slab.
        out.par_chunks_mut(nx * ny).for_each_init(slab_scratch, |s, slab| {
            transpose(slab, &mut s.t, ny, nx);
            ty.lines(&mut s.t, &mut s.y, false);
            transpose(&s.t, slab, nx, ny);
            tx.lines(slab, &mut s.x, false);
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
    out.par_chunks_mut(nx * ny).enumerate().for_each(|(k, slab)| {
        let [zl, zh] = tz[k];
        // Row by row (x fastest): the row itself and its four neighbour rows as slices.
        let row = |j: usize, k: usize| &u[grid.idx(0, j, k)..grid.idx(0, j, k) + nx];
        for (j, out_row) in slab.chunks_exact_mut(nx).enumerate() {
            let [yl, yh] = ty[j];
            let (here, y_lo, y_hi, z_lo, z_hi) = (row(j, k), row(yl.0, k), row(yh.0, k), row(j, zl.0), row(j, zh.0));
            for (i, o) in out_row.iter_mut().enumerate() {
                let [xl, xh] = tx[i];
                let c = here[i];
                let d2x = xl.1 * here[xl.0] + xh.1 * here[xh.0] - 2.0 * c;
                let d2y = yl.1 * y_lo[i] + yh.1 * y_hi[i] - 2.0 * c;
                let d2z = zl.1 * z_lo[i] + zh.1 * z_hi[i] - 2.0 * c;
                let lap = d2x * ih2[0] + d2y * ih2[1] + d2z * ih2[2];
                *o = alpha * c - beta * lap;
            }
        }
    });
}
