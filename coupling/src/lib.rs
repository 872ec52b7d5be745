//! # coupling — the coupled physics, without IPC
//!
//! A coupled scene (`[cell]` + `[fluid]` + `[coupling]`) becomes a run in three steps, each
//! with one home here:
//! - [`plan`]: the [`plan::CouplingPlan`] the scene derives once — interface mesh, Δt and
//!   why, steps, kernel, mobilities, contrast — and each side's set-up; both participants
//!   and the in-process run call the same [`plan::derive`];
//! - [`step`]: the coupled IB step of both sides; the cell side talks to the plasma through
//!   a [`step::PlasmaLink`] (in process: [`step::InProcess`]; across processes: the
//!   participants' iceoryx2 link), so both kinds of run are one loop;
//! - [`observe`] and [`series`]: what a run measures of its membrane and the formats of
//!   the files it writes; [`groups`]: the paper's dimensionless groups of the scene;
//!   [`propulsion`]: the centroid's travel against the drive's periods; [`shapes`]: the
//!   paper's shape classes of every series row and their first appearances.
//!
//! This crate links no iceoryx2: the transport lives in `ipc`, the processes in
//! `participants`.

pub mod checkpoint;
pub mod groups;
pub mod observe;
pub mod plan;
pub mod propulsion;
pub mod series;
pub mod shapes;
pub mod step;

use std::path::Path;

use cell_proc::coupled::CoupledMembrane;

pub use plan::{derive, CouplingPlan, Derived, PlanError};
pub use step::{CoupledError, FluidSide, FluidStats};

/// What [`run_in_process`] returns.
pub struct InProcessRun {
    /// The plan the run followed.
    pub plan: CouplingPlan,
    /// The membrane at the end (or at the last good step).
    pub membrane: CoupledMembrane,
    /// The fluid side's figures.
    pub stats: FluidStats,
    /// How it ended: `Ok`, or the check that stopped it.
    pub outcome: Result<(), CoupledError>,
}

/// A coupled scene by direct calls in one process, with no transport and no files: the
/// same plan, the same loop and the same bits as `rbc run` across two processes; the
/// overhead baseline of the transport and the runner of benchmarks.
pub fn run_in_process(scene: &scene::Scene, scene_path: &Path) -> Result<InProcessRun, PlanError> {
    let Derived { plan, mut membrane } = derive(scene, scene_path)?;
    let mut fluid = plan.plasma(scene, scene_path)?;
    let outcome = step::run_cell_side(&mut step::InProcess { fluid: &mut fluid }, &mut membrane, plan.dt_s, 0..plan.steps, |_, _, _| {});
    Ok(InProcessRun { stats: fluid.stats, plan, membrane, outcome })
}
