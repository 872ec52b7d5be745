//! # scene — scene files, units and the run summary
//!
//! Shared by the `rbc` supervisor and every participant, so that all of them read a
//! scene the same way. Quantities are parsed to SI here ([`units`]); each solver converts
//! SI to its own model units once, in its constructor.

pub mod load;
pub mod participant;
pub mod spec;
pub mod summary;
pub mod units;
pub mod validate;

pub use load::{load_scene, parse_scene, SceneError};
pub use spec::*;
pub use summary::{write_json_atomic, ParticipantReport, RunSummary, Status};
