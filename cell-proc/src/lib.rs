//! # cell-proc — the red-blood-cell solver
//!
//! A coarse-grained DPD membrane (Fedosov–Caswell–Karniadakis 2010 with the
//! Pivkin–Karniadakis 2008 coarse-graining) and a Groot–Warren DPD cytosol inside it.
//! The library knows nothing about inter-process communication: the `cell-proc` process
//! (crate `participants`) runs its stand-alone scenes, and the `coupling` crate drives its
//! coupled membrane ([`coupled`]) in a coupled run.
//!
//! Layout (the Mirheo split): [`mesh`] builds and describes the triangulated membrane,
//! [`model`] turns physical parameters into model units, [`forces`] holds one type per
//! interaction (each adds into a force buffer and reports its energy), [`dpd`] the cytosol
//! pair forces and their cell list, [`containment`] keeps cytosol inside the membrane,
//! [`solver`] holds the state, integrates it and detects numerical trouble, [`stretch`]
//! drives the Mills et al. (2004) optical-tweezers protocol, [`report`] runs a
//! cell-only scene and writes its outputs, and [`coupled`] is the membrane as the cell
//! side of an immersed-boundary coupling (SI markers, forces in, velocities out).

pub mod containment;
pub mod coupled;
pub mod dpd;
pub mod forces;
pub mod geometry;
pub mod mesh;
pub mod model;
pub mod moduli;
/// The counter-based random streams of the thermal noise (the `streams` crate, shared with the plasma).
pub use streams as noise;
pub mod report;
pub mod shape;
pub mod solver;
pub mod stretch;
