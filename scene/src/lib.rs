//! # scene — scene files, units and the run summary
//!
//! Shared by the `rbc` supervisor and every participant, so that all of them read a
//! scene the same way. Quantities are parsed to SI here ([`units`]); each solver converts
//! SI to its own model units once, in its constructor.

pub mod checkpoint;
pub mod load;
pub mod participant;
pub mod spec;
pub mod summary;
pub mod units;
pub mod validate;

pub use load::{load_scene, parse_scene, SceneError};
pub use participant::Participant;
pub use spec::*;
pub use summary::{write_json_atomic, Continued, ParticipantReport, RunSummary, Status};

/// The number of steps of `dt_s` that a run of `duration_s` takes: the quotient rounded
/// to the nearest whole number, at least 1. The one rule for every run (fluid, coupled,
/// cell); the run then lasts `steps × dt_s`, within half a step of `duration_s`.
pub fn steps_for(duration_s: f64, dt_s: f64) -> u64 {
    (duration_s / dt_s).round().max(1.0) as u64
}
