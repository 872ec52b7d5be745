//! Anderson acceleration of a fixed-point iteration x ← g(x) (type II, Walker & Ni 2011,
//! "Anderson acceleration for fixed-point iterations", SIAM J. Numer. Anal. 49).
//!
//! With the residuals f_j = g(x_j) − x_j and the differences ΔF_i = f_{i+1} − f_i,
//! ΔG_i = g(x_{i+1}) − g(x_i) of the last `depth` iterations, the next iterate is
//! x_{j+1} = g(x_j) − Σ γ_i ΔG_i with γ = argmin ‖f_j − Σ γ_i ΔF_i‖₂. For an affine g the
//! iterates are those of GMRES on (I − g′) x = g(0) (at full depth), so a slow mode of the
//! plain iteration (a contraction factor near 1) no longer sets the count. The least
//! squares is solved by its normal equations with a relative ridge of
//! [`RIDGE`] on their diagonal, so nearly dependent differences cannot blow γ up.

use crate::KrylovVector;

/// The relative ridge added to the normal equations' diagonal (their trace over the
/// depth): keeps γ bounded when two residual differences are nearly parallel.
pub const RIDGE: f64 = 1e-10;

/// The history of an Anderson-accelerated iteration of vectors `V`.
#[derive(Clone, Debug)]
pub struct Anderson<V> {
    depth: usize,
    /// The last (f_j, g(x_j)).
    last: Option<(V, V)>,
    /// ΔF_i and ΔG_i, oldest first, at most `depth`.
    differences: Vec<(V, V)>,
}

impl<V: KrylovVector + Clone> Anderson<V> {
    /// An empty history keeping the last `depth` differences (depth 0: the plain iteration).
    pub fn new(depth: usize) -> Self {
        Anderson { depth, last: None, differences: Vec::new() }
    }

    /// Forgets the history (a new fixed-point problem).
    pub fn reset(&mut self) {
        self.last = None;
        self.differences.clear();
    }

    /// The next iterate after x_j = `x` and its image g(x_j) = `gx`.
    pub fn next(&mut self, x: &V, gx: &V) -> V {
        let mut f = gx.clone();
        f.assign_difference(gx, x);
        if self.depth == 0 {
            return gx.clone();
        }
        if let Some((f_prev, g_prev)) = self.last.take() {
            let mut df = f.clone();
            df.assign_difference(&f, &f_prev);
            let mut dg = gx.clone();
            dg.assign_difference(gx, &g_prev);
            if self.differences.len() == self.depth {
                self.differences.remove(0);
            }
            self.differences.push((df, dg));
        }
        self.last = Some((f.clone(), gx.clone()));
        let m = self.differences.len();
        let mut out = gx.clone();
        if m == 0 {
            return out;
        }
        // Normal equations (ΔFᵀΔF + ridge) γ = ΔFᵀ f.
        let mut a = nalgebra::DMatrix::<f64>::zeros(m, m);
        let mut b = nalgebra::DVector::<f64>::zeros(m);
        for i in 0..m {
            b[i] = self.differences[i].0.dot(&f);
            for j in 0..=i {
                let v = self.differences[i].0.dot(&self.differences[j].0);
                a[(i, j)] = v;
                a[(j, i)] = v;
            }
        }
        let ridge = RIDGE * a.trace() / m as f64;
        for i in 0..m {
            a[(i, i)] += ridge;
        }
        let Some(gamma) = a.cholesky().map(|c| c.solve(&b)) else { return out };
        if gamma.iter().any(|g| !g.is_finite()) {
            return out;
        }
        for (i, (_, dg)) in self.differences.iter().enumerate() {
            out.axpy(-gamma[i], dg);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// g(x) = T x + c with T = diag(0.99, 0.5, −0.9) (one slow, one fast, one
    /// oscillating mode): the plain iteration needs ≈ 900 steps for 1e-4, Anderson of
    /// depth 3 is exact after the history spans the three modes.
    #[test]
    fn anderson_solves_an_affine_map_in_as_many_steps_as_it_has_modes() {
        let t = Vector3::new(0.99, 0.5, -0.9);
        let c = Vector3::new(1.0, 2.0, 3.0);
        let fixed = c.component_div(&(Vector3::repeat(1.0) - t));
        let g = |x: &Vec<Vector3<f64>>| vec![t.component_mul(&x[0]) + c];
        let mut anderson = Anderson::new(3);
        let mut x = vec![Vector3::zeros()];
        let mut plain = x.clone();
        for _ in 0..5 {
            let gx = g(&x);
            x = anderson.next(&x, &gx);
            plain = g(&plain);
        }
        assert!((x[0] - fixed).norm() < 1e-8 * fixed.norm(), "{:?} against {fixed:?}", x[0]);
        assert!((plain[0] - fixed).norm() > 0.5 * fixed.norm(), "the plain iteration is slow: {:?}", plain[0]);
    }

    /// Depth 0 is the plain iteration.
    #[test]
    fn depth_zero_is_the_plain_iteration() {
        let mut anderson = Anderson::new(0);
        let x = vec![Vector3::new(1.0, 2.0, 3.0)];
        let gx = vec![Vector3::new(0.5, 1.0, 1.5)];
        assert_eq!(anderson.next(&x, &gx), gx);
        assert_eq!(anderson.next(&gx, &x), x);
    }
}
