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
//! - [`ib`]: immersed-boundary kernels ([`ib::Kernel`]: Peskin 4-point, Roma 3-point),
//!   [`ib::spread`] / [`ib::interpolate`] on a MAC component field ([`ib::FieldLayout`]:
//!   staggering, periodic or bounded ends); force-conserving, linear-exact, adjoint.
//! - [`mac`]: the staggered MAC channel periodic in x with no-slip walls in y and z, its
//!   divergence/gradient, the exact projection and the Stokes step (backward Euler or BDF2
//!   viscosity, flow rate imposed to round-off). Verified: divergence after projection,
//!   time order on the decaying duct mode, the fully developed profile.
//! - [`waveform`]: the inflow bulk velocity U(t) ([`Waveform`]): `I0` constant after
//!   relaxation and linear ramp, `Is` stepwise (T_f = T/5, ψ_b = −ψ_f/4, linear ramps),
//!   `I1`–`I4` half-sine pulsatile (PHYSICS §1.10 correction), CSV tables; analytic
//!   displacement, peak shear rate U/L_z and Reynolds number.
//!
//! - [`variable_viscosity`]: stress form −∇·[μ(∇u + ∇uᵀ)] for μ(x) (λ = 5), PCG preconditioned by [`HelmholtzSolver`].
//! - [`scene_run`]: a fluid-only scene (`[fluid]`, backend `periodic-channel`) run by the
//!   Stokes step with Q(t) = U(t) L_y L_z; `series.csv` and `profile.csv`; the
//!   `fluid-proc` participant binary (`src/bin/fluid-proc.rs`) around it.
//!
//! What is next (the rest of the fluid issue): the full Navier–Stokes step (explicit
//! advection, rotational pressure correction) for the `channel` (inflow/outflow) and
//! `shear` backends as well; the inflow profile from the 2-D duct solve; variable
//! viscosity; coupling through the coupler (this crate never links iceoryx2 or rerun).

#![warn(missing_docs)]

pub mod error;
pub mod grid;
pub mod ib;
pub mod mac;
pub mod ns;
pub mod reference;
pub mod scene_run;
pub mod transforms;
pub mod variable_viscosity;
pub mod waveform;

pub use error::FluidError;
pub use grid::Grid;
pub use transforms::{apply_operator, Bc, HelmholtzSolver, LineScratch, Transform1d};
pub use waveform::{SinusoidalKind, Waveform, WaveformError};
