//! The one conjugate-gradient (CG) solver of the workspace, and the Anderson acceleration
//! of a fixed-point iteration over the same vectors ([`anderson`]: the coupled step's
//! implicit membrane viscosity through the plasma, `cell_proc::coupled`).
//!
//! Both solvers that need CG use this one: the cell's semi-implicit membrane-viscosity
//! velocity solve `(I + A) V = U + A Vⁿ⁻¹` (`cell_proc::coupled`, unpreconditioned, vectors
//! `Vec<Vector3<f64>>`) and the fluid's variable-viscosity momentum solve
//! `(αρ I + A) u = f` (`fluid_proc::variable_viscosity`, preconditioned by the exact
//! constant-viscosity transform solve, vectors `[Vec<f64>; 3]`).
//!
//! The pieces:
//! - [`KrylovVector`]: the vector operations CG needs. Each representation fixes its own
//!   summation order, so a solve is bitwise reproducible (whatever the thread count).
//! - [`LinearOperator`] (`out = A x`, A symmetric positive definite) and [`Preconditioner`]
//!   (`z = M⁻¹ r`, M symmetric positive definite; [`Identity`] for plain CG).
//! - [`ConjugateGradient`]: the workspace (r, z, p, q and the CG coefficients) and the
//!   iteration. The caller writes the initial residual `r = b − A x` into
//!   [`ConjugateGradient::residual_mut`] (or lets [`ConjugateGradient::set_residual`] compute
//!   it), because a caller may know a cheaper exact form of it (the cell's
//!   `r = U − Vⁿ⁻¹`), then calls [`ConjugateGradient::solve`].
//!
//! Stopping: ‖r‖₂ ≤ tolerance · `reference_norm` (the caller's ‖b‖ for a relative
//! residual), checked on the recursively updated residual before every iteration.
//! Failures are named: [`CgError::NotConverged`] (iteration limit) and
//! [`CgError::Breakdown`] (non-finite residual, or curvature p·Ap ≤ 0, which a symmetric
//! positive definite operator cannot give in exact arithmetic: NaN/Inf entered or the
//! operator is not SPD). On either, `x` holds the last iterate.
//!
//! ```
//! use krylov::{CgOptions, ConjugateGradient, Identity, LinearOperator};
//! use nalgebra::Vector3;
//!
//! /// A = diag(1, 2, 3) on one 3-vector.
//! struct Diagonal;
//! impl LinearOperator<Vec<Vector3<f64>>> for Diagonal {
//!     fn apply(&mut self, x: &Vec<Vector3<f64>>, out: &mut Vec<Vector3<f64>>) {
//!         for (o, x) in out.iter_mut().zip(x) {
//!             *o = x.component_mul(&Vector3::new(1.0, 2.0, 3.0));
//!         }
//!     }
//! }
//! let b = vec![Vector3::new(1.0, 1.0, 1.0)];
//! let mut x = vec![Vector3::zeros()];
//! let mut cg = ConjugateGradient::new(vec![Vector3::zeros()]);
//! cg.set_residual(&mut Diagonal, &b, &x);
//! let options = CgOptions { tolerance: 1e-14, max_iterations: 10 };
//! let stats = cg.solve(&mut Diagonal, &mut Identity, &mut x, 3f64.sqrt(), &options).unwrap();
//! assert!(stats.iterations <= 3); // CG is exact in n = 3 steps
//! assert!((x[0] - Vector3::new(1.0, 0.5, 1.0 / 3.0)).norm() < 1e-14);
//! let [lo, hi] = cg.eigenvalue_estimate();
//! assert!((lo - 1.0).abs() < 1e-10 && (hi - 3.0).abs() < 1e-10);
//! ```

pub mod anderson;
mod vectors;

pub use vectors::REDUCE_CHUNK;

/// The vector operations of CG. Implementations fix the summation order of [`dot`](Self::dot)
/// so that a solve is bitwise reproducible.
pub trait KrylovVector {
    /// Σ selfᵢ otherᵢ.
    fn dot(&self, other: &Self) -> f64;
    /// self += a x.
    fn axpy(&mut self, a: f64, x: &Self);
    /// self = x + b self (the search-direction update p = z + β p).
    fn xpby(&mut self, x: &Self, b: f64);
    /// self = a − b.
    fn assign_difference(&mut self, a: &Self, b: &Self);
    /// self = x.
    fn assign(&mut self, x: &Self);
}

/// A symmetric positive definite linear operator.
pub trait LinearOperator<V> {
    /// out = A x.
    fn apply(&mut self, x: &V, out: &mut V);
}

/// A symmetric positive definite preconditioner M: `z = M⁻¹ r`.
pub trait Preconditioner<V> {
    /// z = M⁻¹ r.
    fn precondition(&mut self, r: &V, z: &mut V);
}

/// M = I: plain CG.
#[derive(Clone, Copy, Debug, Default)]
pub struct Identity;

impl<V: KrylovVector> Preconditioner<V> for Identity {
    fn precondition(&mut self, r: &V, z: &mut V) {
        z.assign(r);
    }
}

/// Stopping rule of [`ConjugateGradient::solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CgOptions {
    /// Stop when ‖r‖₂ ≤ tolerance · reference norm (finite, > 0).
    pub tolerance: f64,
    /// Iteration limit (≥ 1).
    pub max_iterations: usize,
}

/// What a converged solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CgStats {
    /// Iterations (0 when the initial guess already met the tolerance).
    pub iterations: usize,
    /// Final ‖r‖/reference (recursively updated residual).
    pub relative_residual: f64,
    /// ‖r₀‖/reference of the initial guess.
    pub initial_relative_residual: f64,
}

/// Why a solve stopped without converging; `x` holds the last iterate.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CgError {
    /// The iteration limit was reached above the tolerance.
    #[error("CG did not converge: relative residual {relative_residual:.3e} after {iterations} iterations (tolerance {tolerance:.1e})")]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// ‖r‖/reference of the last iterate.
        relative_residual: f64,
        /// The requested tolerance.
        tolerance: f64,
    },
    /// A non-finite residual or a non-positive curvature p·Ap.
    #[error("CG broke down at iteration {iteration}: relative residual {relative_residual:e}, p·Ap = {curvature:e}")]
    Breakdown {
        /// Iteration at which it happened (0: before the first).
        iteration: usize,
        /// ‖r‖/reference when it happened.
        relative_residual: f64,
        /// p·Ap of that iteration (NaN when the residual was already non-finite).
        curvature: f64,
    },
}

impl CgError {
    /// Iterations done when the solve stopped.
    pub fn iterations(&self) -> usize {
        match *self {
            CgError::NotConverged { iterations, .. } => iterations,
            CgError::Breakdown { iteration, .. } => iteration,
        }
    }

    /// ‖r‖/reference when the solve stopped.
    pub fn relative_residual(&self) -> f64 {
        match *self {
            CgError::NotConverged { relative_residual, .. } | CgError::Breakdown { relative_residual, .. } => relative_residual,
        }
    }
}

/// The CG workspace: residual r, preconditioned residual z, direction p, q = A p, and the
/// coefficients of the last solve (for [`eigenvalue_estimate`](Self::eigenvalue_estimate)).
#[derive(Clone, Debug)]
pub struct ConjugateGradient<V> {
    r: V,
    z: V,
    p: V,
    q: V,
    alphas: Vec<f64>,
    betas: Vec<f64>,
}

impl<V: KrylovVector + Clone> ConjugateGradient<V> {
    /// A workspace for vectors shaped like `zero`.
    pub fn new(zero: V) -> Self {
        Self { r: zero.clone(), z: zero.clone(), p: zero.clone(), q: zero, alphas: Vec::new(), betas: Vec::new() }
    }
}

impl<V: KrylovVector> ConjugateGradient<V> {
    /// The residual vector, to write `r = b − A x` into before [`solve`](Self::solve).
    pub fn residual_mut(&mut self) -> &mut V {
        &mut self.r
    }

    /// Sets `r = b − A x` (one operator application).
    pub fn set_residual(&mut self, op: &mut impl LinearOperator<V>, b: &V, x: &V) {
        op.apply(x, &mut self.q);
        self.r.assign_difference(b, &self.q);
    }

    /// Preconditioned CG from `x`, with the initial residual already in
    /// [`residual_mut`](Self::residual_mut); stops when ‖r‖ ≤ tolerance · `reference_norm`.
    pub fn solve(
        &mut self,
        op: &mut impl LinearOperator<V>,
        pre: &mut impl Preconditioner<V>,
        x: &mut V,
        reference_norm: f64,
        options: &CgOptions,
    ) -> Result<CgStats, CgError> {
        self.alphas.clear();
        self.betas.clear();
        let scale = reference_norm.max(f64::MIN_POSITIVE);
        let tolerance = options.tolerance;
        let mut rel = self.r.dot(&self.r).sqrt() / scale;
        let initial = rel;
        if !rel.is_finite() {
            return Err(CgError::Breakdown { iteration: 0, relative_residual: rel, curvature: f64::NAN });
        }
        if rel <= tolerance {
            return Ok(CgStats { iterations: 0, relative_residual: rel, initial_relative_residual: initial });
        }
        pre.precondition(&self.r, &mut self.z);
        self.p.assign(&self.z);
        let mut rz = self.r.dot(&self.z);
        for iteration in 1..=options.max_iterations {
            op.apply(&self.p, &mut self.q);
            let curvature = self.p.dot(&self.q);
            if !(curvature.is_finite() && curvature > 0.0 && rz.is_finite()) {
                return Err(CgError::Breakdown { iteration, relative_residual: rel, curvature });
            }
            let a = rz / curvature;
            self.alphas.push(a);
            x.axpy(a, &self.p);
            self.r.axpy(-a, &self.q);
            rel = self.r.dot(&self.r).sqrt() / scale;
            if rel <= tolerance {
                return Ok(CgStats { iterations: iteration, relative_residual: rel, initial_relative_residual: initial });
            }
            if !rel.is_finite() {
                return Err(CgError::Breakdown { iteration, relative_residual: rel, curvature });
            }
            pre.precondition(&self.r, &mut self.z);
            let rz_new = self.r.dot(&self.z);
            let beta = rz_new / rz;
            self.betas.push(beta);
            rz = rz_new;
            self.p.xpby(&self.z, beta);
        }
        Err(CgError::NotConverged { iterations: options.max_iterations, relative_residual: rel, tolerance })
    }

    /// Extreme eigenvalues [λ_min, λ_max] of the preconditioned operator M⁻¹A estimated
    /// from the last solve's CG coefficients (the Lanczos tridiagonal); their ratio
    /// estimates the condition number. Inner bounds of the true extremes, tight after
    /// enough iterations; [1, 1] when no iteration ran.
    pub fn eigenvalue_estimate(&self) -> [f64; 2] {
        lanczos_extremes(&self.alphas, &self.betas)
    }
}

/// Extreme eigenvalues of the Lanczos tridiagonal of CG (coefficients α_j, β_j):
/// T_jj = 1/α_j + β_{j−1}/α_{j−1}, T_{j,j+1} = √β_j/α_j. Sturm-sequence bisection.
fn lanczos_extremes(alphas: &[f64], betas: &[f64]) -> [f64; 2] {
    let m = alphas.len().min(betas.len() + 1);
    if m == 0 {
        return [1.0, 1.0];
    }
    let diag: Vec<f64> = (0..m).map(|j| 1.0 / alphas[j] + if j > 0 { betas[j - 1] / alphas[j - 1] } else { 0.0 }).collect();
    let off2: Vec<f64> = (0..m.saturating_sub(1)).map(|j| betas[j] / (alphas[j] * alphas[j])).collect();
    // Number of eigenvalues below x.
    let below = |x: f64| {
        let mut count = 0;
        let mut d = 1.0;
        for j in 0..m {
            d = diag[j] - x - if j > 0 { off2[j - 1] / d } else { 0.0 };
            if d == 0.0 {
                d = f64::MIN_POSITIVE;
            }
            if d < 0.0 {
                count += 1;
            }
        }
        count
    };
    let radius = |j: usize| (if j > 0 { off2[j - 1].sqrt() } else { 0.0 }) + if j + 1 < m { off2[j].sqrt() } else { 0.0 };
    let lo0 = (0..m).map(|j| diag[j] - radius(j)).fold(f64::INFINITY, f64::min);
    let hi0 = (0..m).map(|j| diag[j] + radius(j)).fold(f64::NEG_INFINITY, f64::max);
    let kth = |k: usize| {
        let (mut lo, mut hi) = (lo0, hi0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if below(mid) > k {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        0.5 * (lo + hi)
    };
    [kth(0), kth(m - 1)]
}

#[cfg(test)]
mod tests;
