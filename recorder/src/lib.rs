//! # recorder — the recorder participant and the readers of what it writes
//!
//! `rbc run SCENE --record FILE.rrd` (or `[output] record`) and `--vtk DIR` (or
//! `[output] vtk`) make the supervisor start `rbc-recorder` beside the solvers. It
//! subscribes to the run's frame streams (`ipc::frames`, iceoryx2) and writes what they
//! carry, read back as the typed frames of `ipc::frames` (states, the membrane's
//! topology, the producers' events); it depends on no solver crate. It writes:
//!
//! * a rerun 0.36.3 recording ([`rrd`]; the entity paths are listed there and in
//!   docs/recording.md), with co-moving streamlines computed here from the fluid's flow window
//!   (the `streamlines` crate);
//! * a ParaView export ([`vtk`]).
//!
//! This is the only crate of the workspace that links rerun: the solvers never do, and a
//! run that records nothing starts no recorder. [`read`] decodes a `.rrd` back (the tests
//! and `rbc-recorder --inspect`).

pub mod read;
pub mod record;
pub mod rrd;
pub mod vtk;

/// Tells a stream's last state that repeats the step of the state before it (the
/// stretching test ends on its last level's state; a run stopped by a check may end on a
/// state it already published): the sinks log only its end event. For state frames only.
#[derive(Debug, Default)]
pub(crate) struct RepeatedStep {
    last_step: std::collections::HashMap<u32, u64>,
}

impl RepeatedStep {
    pub(crate) fn is_repeat(&mut self, h: &ipc::frames::FrameHeader) -> bool {
        let previous = self.last_step.insert(h.source, h.step);
        h.last != 0 && previous == Some(h.step)
    }
}
