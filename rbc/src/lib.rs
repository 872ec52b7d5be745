//! # rbc — the supervisor and the command line
//!
//! `rbc check` validates a scene and prints what it derives ([`check`]); `rbc run` starts
//! exactly the participants the scene needs (`scene::Participant::of_scene`), watches
//! them and writes `summary.json` ([`supervisor`]); `rbc plot` draws a finished run's
//! figures (the `plot` crate); `rbc report` sets a study of the paper's oscillatory cases
//! beside the paper's numbers ([`report`]).

pub mod check;
pub mod continuation;
pub mod converge;
pub mod report;
pub mod shapes;
pub mod study;
pub mod supervisor;
