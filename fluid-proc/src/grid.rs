//! The uniform box grid and index helpers for cell-centred arrays.

use crate::FluidError;

/// A uniform box of `n[0] × n[1] × n[2]` cells with spacing `h` (SI metres).
///
/// Arrays over the grid are flat, x fastest: the value of cell `(i, j, k)` is at
/// `i + n[0] * (j + n[1] * k)`. Which physical points the unknowns sit at (cell centres,
/// faces, nodes) is fixed by the boundary condition of each axis, not by the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Number of unknowns along x, y, z.
    pub n: [usize; 3],
    /// Spacing along x, y, z in metres.
    pub h: [f64; 3],
}

impl Grid {
    /// A grid with `n` cells per axis and spacing `h`; every count must be ≥ 1 and every
    /// spacing finite and > 0.
    pub fn new(n: [usize; 3], h: [f64; 3]) -> Result<Self, FluidError> {
        for a in 0..3 {
            if n[a] == 0 {
                return Err(FluidError::InvalidGrid(format!("axis {a} has zero cells")));
            }
            if !(h[a].is_finite() && h[a] > 0.0) {
                return Err(FluidError::InvalidGrid(format!("axis {a} has spacing {} (must be finite and > 0)", h[a])));
            }
        }
        Ok(Self { n, h })
    }

    /// Total number of unknowns `n[0] n[1] n[2]`.
    pub fn len(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// Always false: a valid grid has at least one cell (provided for clippy's sake).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Flat index of `(i, j, k)`, x fastest.
    #[inline]
    pub fn idx(&self, i: usize, j: usize, k: usize) -> usize {
        debug_assert!(i < self.n[0] && j < self.n[1] && k < self.n[2]);
        i + self.n[0] * (j + self.n[1] * k)
    }

    /// Inverse of [`Grid::idx`]: the `(i, j, k)` of a flat index.
    #[inline]
    pub fn ijk(&self, index: usize) -> [usize; 3] {
        let i = index % self.n[0];
        let jk = index / self.n[0];
        [i, jk % self.n[1], jk / self.n[1]]
    }

    /// Centre of cell `(i, j, k)`, `((i + ½) h_x, (j + ½) h_y, (k + ½) h_z)`, with the box
    /// corner at the origin.
    pub fn cell_centre(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        [(i as f64 + 0.5) * self.h[0], (j as f64 + 0.5) * self.h[1], (k as f64 + 0.5) * self.h[2]]
    }

    /// Box side lengths `n h` per axis.
    pub fn extent(&self) -> [f64; 3] {
        [self.n[0] as f64 * self.h[0], self.n[1] as f64 * self.h[1], self.n[2] as f64 * self.h[2]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_round_trip_and_validation() {
        let g = Grid::new([7, 6, 5], [1e-7, 2e-7, 3e-7]).unwrap();
        assert_eq!(g.len(), 210);
        assert_eq!(g.idx(1, 2, 3), 1 + 7 * (2 + 6 * 3));
        for p in 0..g.len() {
            let [i, j, k] = g.ijk(p);
            assert_eq!(g.idx(i, j, k), p);
        }
        assert!((g.extent()[2] - 1.5e-6).abs() < 1e-20);
        assert!(Grid::new([0, 1, 1], [1.0; 3]).is_err());
        assert!(Grid::new([1, 1, 1], [1.0, -1.0, 1.0]).is_err());
        assert!(Grid::new([1, 1, 1], [1.0, f64::NAN, 1.0]).is_err());
    }
}
