//! Integration tests of the plasma solver: transforms, the duct, Navier–Stokes, IB spreading/interpolation, markers, the variable-viscosity operator, waveforms, scene runs.
//!
//! One integration-test binary per crate (each link costs CI time on 2 cores); one module per
//! subject. Run one with `cargo test --release -p <crate> --test <binary> <module>::`.

mod common;
mod duct;
mod fluctuations;
mod ib;
mod inclusion;
mod markers;
mod navier_stokes;
mod scene_run;
mod transforms;
mod variable_viscosity;
mod waveform;
