//! The two vector representations of the workspace's CG solves, each with a fixed
//! summation order.

use crate::KrylovVector;
use nalgebra::Vector3;
use rayon::prelude::*;

/// Marker velocities: sums run sequentially in index order (a few thousand markers).
impl KrylovVector for Vec<Vector3<f64>> {
    fn dot(&self, other: &Self) -> f64 {
        self.iter().zip(other).map(|(a, b)| a.dot(b)).sum::<f64>()
    }

    fn axpy(&mut self, a: f64, x: &Self) {
        for (s, x) in self.iter_mut().zip(x) {
            *s += a * x;
        }
    }

    fn xpby(&mut self, x: &Self, b: f64) {
        for (s, x) in self.iter_mut().zip(x) {
            *s = x + b * *s;
        }
    }

    fn assign_difference(&mut self, a: &Self, b: &Self) {
        for ((s, a), b) in self.iter_mut().zip(a).zip(b) {
            *s = a - b;
        }
    }

    fn assign(&mut self, x: &Self) {
        self.copy_from_slice(x);
    }
}

/// Chunk length of the deterministic parallel reductions of `[Vec<f64>; 3]` (fixed, so
/// sums are bitwise identical for any thread count).
pub const REDUCE_CHUNK: usize = 4096;

/// The three velocity components of a MAC grid: element-wise updates in parallel; a dot
/// product sums each component in fixed chunks of [`REDUCE_CHUNK`] (in parallel), then
/// the chunks and the components sequentially.
impl KrylovVector for [Vec<f64>; 3] {
    fn dot(&self, other: &Self) -> f64 {
        let mut total = 0.0;
        for c in 0..3 {
            let parts: Vec<f64> = self[c]
                .par_chunks(REDUCE_CHUNK)
                .zip(other[c].par_chunks(REDUCE_CHUNK))
                .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
                .collect();
            total += parts.iter().sum::<f64>();
        }
        total
    }

    fn axpy(&mut self, a: f64, x: &Self) {
        for (s, x) in self.iter_mut().zip(x) {
            s.par_iter_mut().zip(x).for_each(|(s, x)| *s += a * x);
        }
    }

    fn xpby(&mut self, x: &Self, b: f64) {
        for (s, x) in self.iter_mut().zip(x) {
            s.par_iter_mut().zip(x).for_each(|(s, x)| *s = x + b * *s);
        }
    }

    fn assign_difference(&mut self, a: &Self, b: &Self) {
        for ((s, a), b) in self.iter_mut().zip(a).zip(b) {
            s.par_iter_mut().zip(a).zip(b).for_each(|((s, a), b)| *s = a - b);
        }
    }

    fn assign(&mut self, x: &Self) {
        for (s, x) in self.iter_mut().zip(x) {
            s.copy_from_slice(x);
        }
    }
}
