//! # coupler — the coupling protocol and the `rbc` supervisor
//!
//! It holds the supervisor's side: which participants a scene needs
//! ([`participants`]), how to find and start them ([`supervisor`]) and how their
//! reports become `summary.json`; and the coupling channel between participants: the wire
//! types ([`protocol`]) and the iceoryx2 transport ([`transport`], the only module of the
//! workspace that links iceoryx2; see `docs/coupling.md`).

pub mod check;
pub mod probe;
pub mod protocol;
pub mod supervisor;
pub mod transport;
pub mod exchange;
pub mod coupled_run;
pub mod frames;
pub mod feed;

use scene::Scene;

/// A process that a scene needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Participant {
    /// The cell solver (`cell-proc`).
    Cell,
    /// The plasma solver (`fluid-proc`).
    Fluid,
    /// The recorder (`rbc-recorder`): only when the scene records (`[output] record` or
    /// `vtk`, or `rbc run --record/--vtk`).
    Recorder,
}

impl Participant {
    /// Binary and report name.
    pub fn name(self) -> &'static str {
        match self {
            Participant::Cell => "cell-proc",
            Participant::Fluid => "fluid-proc",
            Participant::Recorder => "rbc-recorder",
        }
    }
}

/// The participants a scene starts: exactly those it needs. A scene with a cell and no
/// fluid (the stretching test) starts `cell-proc` alone, a fluid-only scene `fluid-proc`
/// alone, a coupled scene both; the recorder joins only a scene that records.
pub fn participants(scene: &Scene) -> Vec<Participant> {
    let mut p = Vec::new();
    if scene.cell.is_some() {
        p.push(Participant::Cell);
    }
    if scene.fluid.is_some() {
        p.push(Participant::Fluid);
    }
    if scene.output.records() {
        p.push(Participant::Recorder);
    }
    p
}
