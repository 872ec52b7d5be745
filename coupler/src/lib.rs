//! # coupler — the coupling protocol and the `rbc` supervisor
//!
//! For now it holds the supervisor's side: which participants a scene needs
//! ([`participants`]), how to find and start them ([`supervisor`]) and how their
//! reports become `summary.json`. The iceoryx2 transport arrives with the coupling issue
//! and will be the only module of the workspace that links iceoryx2.

pub mod check;
pub mod supervisor;

use scene::Scene;

/// A process that a scene needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Participant {
    /// The cell solver (`cell-proc`).
    Cell,
    /// The plasma solver (`fluid-proc`).
    Fluid,
}

impl Participant {
    /// Binary and report name.
    pub fn name(self) -> &'static str {
        match self {
            Participant::Cell => "cell-proc",
            Participant::Fluid => "fluid-proc",
        }
    }
}

/// The participants a scene starts: exactly those it needs. A scene with a cell and no
/// fluid (the stretching test) starts `cell-proc` alone, a fluid-only scene `fluid-proc`
/// alone. (A scene with both is refused by [`check::preflight`] until the coupling issue.)
pub fn participants(scene: &Scene) -> Vec<Participant> {
    let mut p = Vec::new();
    if scene.cell.is_some() {
        p.push(Participant::Cell);
    }
    if scene.fluid.is_some() {
        p.push(Participant::Fluid);
    }
    p
}
