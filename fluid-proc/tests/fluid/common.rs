//! Shared helpers of the fluid-proc integration tests.
#![allow(dead_code)]

use fluid_proc::{apply_operator, Bc, Grid, HelmholtzSolver};

/// Deterministic uniform numbers in [−1, 1) (SplitMix64), so the tests need no RNG crate.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    pub fn vec(&mut self, n: usize) -> Vec<f64> {
        (0..n).map(|_| self.next_f64()).collect()
    }
}

pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Solves with random (or given) f and returns the solution and
/// max|A φ − f| / max|f| with A applied by the stencil.
pub fn solve_residual(grid: Grid, bc: [Bc; 3], alpha: f64, beta: f64, f: &[f64]) -> (Vec<f64>, f64) {
    let mut solver = HelmholtzSolver::new(grid, bc, alpha, beta).expect("solver");
    let mut phi = vec![0.0; grid.len()];
    solver.solve(f, &mut phi);
    let mut r = vec![0.0; grid.len()];
    apply_operator(&grid, bc, alpha, beta, &phi, &mut r);
    let res = r.iter().zip(f).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())) / max_abs(f);
    (phi, res)
}
