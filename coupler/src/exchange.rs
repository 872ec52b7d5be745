//! The coupled IB step of the two participants, once over the transport (each side in its
//! own process or thread, [`run_cell_side`], [`run_fluid_side`]) and once by direct calls
//! ([`run_in_process`], the overhead baseline and the reference the transport runs are
//! compared with bit for bit). The physics is the same code on both paths:
//!
//! step k, t_k = k Δt:
//! 1. cell: F_k = membrane forces at X_k (N); send (X_k, F_k);
//! 2. fluid: spread F_k (action = reaction checked), advance the plasma to t_{k+1} with the
//!    boundary values of t_{k+1}, interpolate U_{k+1} at X_k; send U;
//! 3. cell: X_{k+1} = X_k + Δt U (massless membrane following the fluid), with the cell
//!    solver's checks.

use std::time::Duration;

use cell_proc::coupled::CoupledMembrane;
use cell_proc::solver::Instability as CellInstability;
use fluid_proc::mac::{BoundaryValues, MacVelocity};
use fluid_proc::indicator::ViscosityContrast;
use fluid_proc::markers::MarkerGrid;
use fluid_proc::ns::{Instability as FluidInstability, NavierStokes};

use crate::protocol::{Hello, Role};
use crate::transport::{Endpoint, TransportError};

/// What ended a coupled run early.
#[derive(Debug, thiserror::Error)]
pub enum CoupledError {
    /// The transport failed (handshake, peer death, timeout, mismatch).
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The membrane failed a check at step `step`.
    #[error("cell side, step {step}: {source}")]
    Cell {
        /// The coupled step.
        step: u64,
        /// The check.
        source: CellInstability,
    },
    /// The plasma failed a check at step `step`.
    #[error("fluid side, step {step}: {source}")]
    Fluid {
        /// The coupled step.
        step: u64,
        /// The check.
        source: FluidInstability,
    },
    /// The participant could not set itself up or write its files.
    #[error("{0}")]
    Setup(String),
    /// The fluid solver was built for another Δt than the one agreed in the handshake
    /// (NaN: no handshake yet).
    #[error("fluid side: the plasma solver is built for dt = {fluid_dt_s:e} s but the handshake agreed dt = {agreed_dt_s:e} s; build the solver after the handshake, for the agreed step")]
    StepMismatch {
        /// The fluid solver's Δt (s).
        fluid_dt_s: f64,
        /// The agreed Δt (s).
        agreed_dt_s: f64,
    },
    /// A marker came closer to a non-periodic end than the kernel support.
    #[error("fluid side, step {step}: marker {marker} at {position:?} m is closer to a wall or the inflow than the kernel support")]
    MarkerNearBoundary {
        /// The coupled step.
        step: u64,
        /// The marker.
        marker: usize,
        /// Its position (m).
        position: [f64; 3],
    },
}

/// The fluid side of a coupled run: the solver, the IB view and the drive.
pub struct FluidSide<'a> {
    /// The plasma solver (its `dt` is the coupled step).
    pub ns: &'a mut NavierStokes,
    /// The IB view of its layout.
    pub markers: &'a MarkerGrid,
    /// Plasma density (kg/m³): force density → acceleration.
    pub rho: f64,
    /// Boundary values and flow-rate constraint at a time.
    pub drive: &'a dyn Fn(f64) -> (BoundaryValues, Option<f64>),
    /// The viscosity contrast (interior indicator from the markers, every step), if the
    /// scene has one; `None`: λ = 1.
    pub contrast: Option<ViscosityContrast>,
}

/// The markers as the fluid side saw them in a step: the positions it received and the
/// velocities it answered (for the recorder feed's co-moving frame).
pub struct MarkersSeen<'a> {
    /// Positions received (m).
    pub positions_m: &'a [[f64; 3]],
    /// Velocities interpolated and sent back (m/s).
    pub velocities_m_s: &'a [[f64; 3]],
}

/// What the fluid side measured over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FluidStats {
    /// Worst |Σ grid force − Σ marker force| / Σ|F| of the spreads.
    pub max_force_residual: f64,
    /// Steps completed.
    pub steps: u64,
    /// Max |div u| after the last step (1/s).
    pub last_divergence: f64,
    /// Largest max |div u| over the steps (1/s).
    pub max_divergence: f64,
    /// Largest |δc| of the flow-rate constraint (m/s²): the part of the driving
    /// acceleration that sees the plasma's response where the viscosity is the interior's
    /// ([`fluid_proc::ns`] module docs); compare with `max_forcing`.
    pub max_forcing_change: f64,
    /// Largest |c|, the driving acceleration of the flow-rate constraint (m/s²).
    pub max_forcing: f64,
}

impl FluidSide<'_> {
    /// One fluid step: spread, advance, interpolate (the velocities into `out`).
    fn step(&mut self, k: u64, positions: &[[f64; 3]], forces: &[[f64; 3]], accel: &mut MacVelocity, out: &mut [[f64; 3]], stats: &mut FluidStats) -> Result<(), CoupledError> {
        if let Some(marker) = self.markers.first_unsupported(positions) {
            return Err(CoupledError::MarkerNearBoundary { step: k, marker, position: positions[marker] });
        }
        let report = self.markers.spread_forces(positions, forces, self.rho, accel);
        stats.max_force_residual = stats.max_force_residual.max(report.relative_residual);
        let t_next = (k + 1) as f64 * self.ns.dt;
        let (bv, q) = (self.drive)(t_next);
        if let Some(contrast) = self.contrast.as_mut() {
            contrast
                .apply(self.ns, positions)
                .map_err(|detail| CoupledError::Fluid { step: k, source: FluidInstability { check: "interior indicator", detail } })?;
        }
        let info = self.ns.step(&bv, q, Some(accel)).map_err(|source| CoupledError::Fluid { step: k, source })?;
        stats.last_divergence = info.max_divergence;
        stats.max_divergence = stats.max_divergence.max(info.max_divergence);
        stats.max_forcing_change = stats.max_forcing_change.max(info.forcing_change.abs());
        stats.max_forcing = stats.max_forcing.max(self.ns.forcing().abs());
        self.markers.interpolate_velocity(&self.ns.vel, &bv, positions, out);
        stats.steps = k + 1;
        Ok(())
    }
}

fn triples(flat: &[f64]) -> Vec<[f64; 3]> {
    flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

fn flatten(v: &[[f64; 3]]) -> Vec<f64> {
    v.iter().flatten().copied().collect()
}

/// The cell's hello: marker count, topology, and its largest stable step.
pub fn cell_hello(membrane: &CoupledMembrane, max_stable_dt_s: f64) -> (Hello, Vec<u32>) {
    let topology: Vec<u32> = membrane.triangles().iter().flatten().map(|&i| i as u32).collect();
    (Hello::new(Role::Cell, membrane.marker_count() as u64, membrane.triangles().len() as u64, max_stable_dt_s), topology)
}

/// The cell side's handshake: announces the markers, the topology and `max_stable_dt_s`;
/// returns the agreed step.
pub fn cell_handshake<S: iceoryx2::service::Service>(ep: &mut Endpoint<S>, membrane: &CoupledMembrane, max_stable_dt_s: f64) -> Result<f64, CoupledError> {
    let (hello, topology) = cell_hello(membrane, max_stable_dt_s);
    Ok(ep.handshake(&hello, &topology)?.dt_s)
}

/// The fluid side's handshake: announces `marker_count` (what the scene's cell has) and
/// `max_stable_dt_s`; returns the agreed step, for which the caller then builds its solver.
pub fn fluid_handshake<S: iceoryx2::service::Service>(ep: &mut Endpoint<S>, marker_count: usize, max_stable_dt_s: f64) -> Result<f64, CoupledError> {
    let hello = Hello::new(Role::Fluid, marker_count as u64, 0, max_stable_dt_s);
    Ok(ep.handshake(&hello, &[])?.dt_s)
}

/// Runs the cell side for `steps` steps of `dt` over `ep` (after [`cell_handshake`]);
/// `on_step(k, membrane, exchange)` after each completed step, with the wall time the step
/// spent exchanging (send, wait for the fluid, receive).
pub fn run_cell_side<S: iceoryx2::service::Service>(
    ep: &mut Endpoint<S>,
    membrane: &mut CoupledMembrane,
    dt: f64,
    steps: u64,
    timeout: Duration,
    mut on_step: impl FnMut(u64, &CoupledMembrane, Duration),
) -> Result<(), CoupledError> {
    for k in 0..steps {
        let t = k as f64 * dt;
        let (forces, _) = membrane.forces_n();
        let positions = membrane.positions_m();
        let exchange = std::time::Instant::now();
        ep.send_parts(k, t, &[&flatten(&positions), &flatten(&forces)])?;
        let velocities = triples(ep.receive(k, t, timeout)?.velocities_m_s());
        let exchange = exchange.elapsed();
        membrane.advance(&velocities, dt).map_err(|source| CoupledError::Cell { step: k, source })?;
        on_step(k, membrane, exchange);
    }
    Ok(())
}

/// Runs the fluid side for `steps` steps over `ep` (after [`fluid_handshake`], with a
/// solver built for the agreed step); `on_step(k, solver, stats, markers)` after each step.
pub fn run_fluid_side<S: iceoryx2::service::Service>(
    ep: &mut Endpoint<S>,
    fluid: &mut FluidSide<'_>,
    marker_count: usize,
    steps: u64,
    timeout: Duration,
    mut on_step: impl FnMut(u64, &mut NavierStokes, &FluidStats, &MarkersSeen),
) -> Result<FluidStats, CoupledError> {
    let agreed = ep.agreement().map(|a| a.dt_s).unwrap_or(f64::NAN);
    if agreed != fluid.ns.dt {
        // The viscous solvers are planned for one Δt: build them after the handshake.
        return Err(CoupledError::StepMismatch { fluid_dt_s: fluid.ns.dt, agreed_dt_s: agreed });
    }
    let mut stats = FluidStats::default();
    let mut accel = fluid.ns.layout.zero_velocity();
    let mut out = vec![[0.0; 3]; marker_count];
    for k in 0..steps {
        let t = k as f64 * agreed;
        let (positions, forces) = {
            let got = ep.receive(k, t, timeout)?;
            (triples(got.positions_m()), triples(got.forces_n()))
        };
        fluid.step(k, &positions, &forces, &mut accel, &mut out, &mut stats)?;
        ep.send(k, t, &flatten(&out))?;
        on_step(k, fluid.ns, &stats, &MarkersSeen { positions_m: &positions, velocities_m_s: &out });
    }
    Ok(stats)
}

/// The same coupled run by direct calls in one process (no transport): the reference
/// and the overhead baseline. `dt` must be the fluid solver's step.
pub fn run_in_process(membrane: &mut CoupledMembrane, fluid: &mut FluidSide<'_>, steps: u64) -> Result<FluidStats, CoupledError> {
    let n = membrane.marker_count();
    let dt = fluid.ns.dt;
    let mut stats = FluidStats::default();
    let mut accel = fluid.ns.layout.zero_velocity();
    let mut out = vec![[0.0; 3]; n];
    for k in 0..steps {
        let (forces, _) = membrane.forces_n();
        let positions = membrane.positions_m();
        fluid.step(k, &positions, &forces, &mut accel, &mut out, &mut stats)?;
        membrane.advance(&out, dt).map_err(|source| CoupledError::Cell { step: k, source })?;
    }
    Ok(stats)
}
