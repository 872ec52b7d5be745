//! # fluid-proc — the plasma solver (library core)
//!
//! What exists:
//! - [`grid`]: the uniform box [`Grid`] (cell counts, spacing in metres) and flat-index
//!   helpers (x fastest).
//! - [`stress`]: normal and shear stresses on the MAC grid of periodic and walled
//!   layouts and their divergence into the velocity rows (shared by the stress form and
//!   the random stress).
//! - [`transforms`]: [`HelmholtzSolver`], the exact fast solver of `(α I − β L_h) φ = f`
//!   for the 7-point Laplacian with a boundary condition per axis ([`Bc`]: Dirichlet at
//!   nodes or faces, Neumann at faces, the mixed Dirichlet/Neumann pairs, periodic), by
//!   rustdct/rustfft real-to-real transforms per axis, parallel over lines with rayon and
//!   bitwise deterministic; [`apply_operator`] applies the same operator by its stencil.
//!   Verified: residual ≤ 1e-12 for every BC and mixed boxes, 1-D eigenvalues against
//!   the dense stencil matrix, duct flow against the series solution at second order
//!   (NUMERICS §4).
//! - [`fluctuations`]: the plasma's Landau–Lifshitz random stress on the MAC grid, in
//!   discrete fluctuation–dissipation balance with the step's viscous operator
//!   (fluctuating hydrodynamics for the fluctuating immersed-boundary method).
//! - [`ib`]: immersed-boundary kernels ([`ib::Kernel`]: Peskin 4-point, Roma 3-point),
//!   [`ib::spread`] / [`ib::interpolate`] on a MAC component field ([`ib::FieldLayout`]:
//!   staggering, periodic or bounded ends); force-conserving, linear-exact, adjoint.
//! - [`indicator`]: the interior of a closed membrane on the cell centres (a ray-cast
//!   inside test, exact for the triangulated surface) and the viscosity contrast
//!   ν(x) = ν_o + (ν_i − ν_o) I(x) it gives a coupled run.
//! - [`mac`]: the staggered MAC layout of a box with a boundary kind per axis
//!   ([`mac::AxisKind`]: periodic, no-slip walls with a wall velocity, velocity inflow and
//!   do-nothing outflow), ghost-padded fields ([`mac::Padded`]) whose ghost rules are the
//!   transform solver's, and the divergence, gradient and advection stencils.
//! - [`markers`]: the IB view of a MAC layout ([`markers::MarkerGrid`]): marker forces
//!   spread into the step's body acceleration (with the action–reaction residual) and the
//!   velocity interpolated at the markers, for every backend.
//! - [`ns`]: the incompressible Navier–Stokes step ([`ns::NavierStokes`]): BE/BDF2
//!   viscosity by exact transform solves, explicit advection, rotational incremental
//!   pressure correction, the flow-rate constraint of a periodic channel, and the
//!   finite-value, advective-limit and divergence checks that keep the last good state.
//! - [`variable_viscosity`]: the stress form −∇·[μ(∇u + ∇uᵀ)] for μ(x) (λ = 5) on the
//!   periodic-channel layout; the step applies it explicitly (a split against the
//!   transform solves, [`ns::NavierStokes::set_viscosity_field`]); the PCG preconditioned
//!   by [`HelmholtzSolver`] solves it exactly and is the tests' verification tool.
//! - [`waveform`]: the inflow bulk velocity U(t) ([`Waveform`]): `I0` constant after
//!   relaxation and linear ramp, `Is` stepwise (T_f = T/5, ψ_b = −ψ_f/4, linear ramps),
//!   `I1`–`I4` half-sine pulsatile (PHYSICS §1.10 correction), CSV tables; analytic
//!   displacement, peak shear rate U/L_z and Reynolds number.
//! - [`reference`](mod@reference): analytic solutions for verification (the rectangular-duct series).
//! - [`scene_run`]: a fluid-only scene (`[fluid]`: `channel`, `periodic-channel`, `shear`)
//!   run to its outputs (`series.csv`, `profile.csv`, `centreline.csv`, the state file);
//!   the `fluid-proc` process (crate `participants`) around it.
//!
//! Verification and measured figures: `docs/fluid.md`. This crate never links iceoryx2
//! or rerun; the `coupling` crate drives it for coupled scenes, the `fluid-proc` process
//! (crate `participants`) runs it.

#![warn(missing_docs)]

pub mod error;
pub mod fluctuations;
pub mod grid;
pub mod ib;
pub mod indicator;
pub mod mac;
pub mod markers;
pub mod ns;
pub mod reference;
pub mod scene_run;
pub mod stress;
pub mod transforms;
pub mod variable_viscosity;
pub mod waveform;
pub mod window;

pub use error::FluidError;
pub use grid::Grid;
pub use transforms::{apply_operator, Bc, HelmholtzSolver, LineScratch, Transform1d};
pub use waveform::{SinusoidalKind, Waveform, WaveformError};
