//! Integration tests of the cell solver: the stretch against Mills et al., the free cell, stiff cases, the coupled membrane and its cytosol.
//!
//! One integration-test binary per crate (each link costs CI time on 2 cores); one module per
//! subject. Run one with `cargo test --release -p <crate> --test <binary> <module>::`.

mod common;
mod coupled;
mod coupled_cytosol;
mod free_cell;
mod stiff_cases;
mod stretch_mills;
