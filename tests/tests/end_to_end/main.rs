//! Workspace end-to-end tests: the real binaries on the shipped scenes (stretch, fluid, coupled runs, in process and over iceoryx2).
//!
//! One integration-test binary per crate (each link costs CI time on 2 cores); one module per
//! subject. Run one with `cargo test --release -p <crate> --test <binary> <module>::`.

mod checkpoint_runs;
mod coupled;
mod coupled_runs;
mod fluid_runs;
mod oscillatory_runs;
mod report_runs;
mod slurm_runs;
mod stretch_runs;
mod study_runs;
