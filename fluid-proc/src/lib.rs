//! # fluid-proc — the plasma solver (library core)
//!
//! What exists:
//! - [`grid`]: the uniform box [`Grid`] (cell counts, spacing in metres) and flat-index
//!   helpers (x fastest).
//! - [`transforms`]: [`HelmholtzSolver`], the exact fast solver of `(α I − β L_h) φ = f`
//!   for the 7-point Laplacian with a boundary condition per axis ([`Bc`]: Dirichlet at
//!   nodes or faces, Neumann at faces, the mixed Dirichlet/Neumann pairs, periodic), by
//!   rustdct/rustfft real-to-real transforms per axis, parallel over lines with rayon and
//!   bitwise deterministic; [`apply_operator`] applies the same operator by its stencil.
//!   Verified: residual ≤ 1e-12 for every BC and mixed boxes, 1-D eigenvalues against
//!   the dense stencil matrix, duct flow against the series solution at second order
//!   (NUMERICS §4).
//!
//! What is next: the staggered MAC grid and its time step (implicit viscosity by BDF2 with
//! these Helmholtz solves, rotational pressure correction with the Poisson solve, explicit
//! advection); the inflow profile from the 2-D duct solve; the participant binary and its
//! coupling backend (through the coupler; this crate never links iceoryx2 or rerun); the
//! immersed-boundary kernels (Peskin 4-point, Roma 3-point) for spreading and
//! interpolation.

#![warn(missing_docs)]

pub mod error;
pub mod grid;
pub mod transforms;

pub use error::FluidError;
pub use grid::Grid;
pub use transforms::{apply_operator, Bc, HelmholtzSolver, LineScratch, Transform1d};
