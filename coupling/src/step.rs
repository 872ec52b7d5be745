//! The coupled IB step of the two sides. The cell side talks to the plasma through a
//! [`PlasmaLink`]: [`InProcess`] calls the fluid side directly, the participants' iceoryx2
//! link sends the markers to the `fluid-proc` process, which answers with [`serve`]. Both
//! run the same loop, [`run_cell_side`], and the same fluid step, [`FluidSide::step`], so a
//! run in one process and a run across two are the same code (and the same bits).
//!
//! Step k, t_k = k Δt:
//! 1. cell: F_k = membrane forces at X_k (N): the conservative terms, −K Vⁿ⁻¹ of the
//!    membrane viscosity and the DPD cytosol's reaction over the last step; send (X_k, F_k);
//! 2. fluid: spread F_k (action = reaction checked), update the viscosity contrast from
//!    X_k, advance the plasma to t_{k+1} with the boundary values of t_{k+1}, interpolate
//!    U_{k+1} at X_k; send U;
//! 3. cell: solve (I + A) V = U + A Vⁿ⁻¹ for the local implicit part A of the membrane
//!    viscosity and the cytosol's friction (semi-implicit), sub-step the cytosol, then
//!    X_{k+1} = X_k + Δt V with the cell solver's checks
//!    ([`CoupledMembrane::advance`]).
//!
//! With the BDF2 markers (`coupling.marker_scheme = "bdf2"`) X_k of steps 1–2 is the
//! extrapolation 2X_k − X_{k−1} ([`CoupledMembrane::exchange_positions_m`]) and step 3 moves
//! X_{k+1} = (4X_k − X_{k−1})/3 + (2Δt/3) V; with iterated exchanges steps 1–3 repeat
//! within a step ([`run_cell_side`]).

use std::time::{Duration, Instant};

use cell_proc::coupled::{CoupledMembrane, ViscousExchanges};
use cell_proc::solver::Instability as CellInstability;
use fluid_proc::indicator::ViscosityContrast;
use fluid_proc::mac::{BoundaryValues, MacVelocity};
use fluid_proc::markers::MarkerGrid;
use fluid_proc::ns::{ExplicitPart, Instability as FluidInstability, NavierStokes};

/// A failure of the link between the two sides (the transport's own error, boxed so that
/// this crate knows no transport).
pub type LinkError = Box<dyn std::error::Error + Send + Sync>;

/// What ended a coupled run early.
#[derive(Debug, thiserror::Error)]
pub enum CoupledError {
    /// The link failed (handshake, peer death, timeout, mismatch).
    #[error(transparent)]
    Link(LinkError),
    /// The membrane failed a check at step `step`.
    #[error("cell side, step {step}, t = {time_s:.6e} s: {source}{}", place_m.map_or(String::new(), |p| format!(", at ({:.3}, {:.3}, {:.3}) um", p[0] * 1e6, p[1] * 1e6, p[2] * 1e6)))]
    Cell {
        /// The coupled step.
        step: u64,
        /// The time the check was made, the end of the step (s).
        time_s: f64,
        /// Where: the first vertex the check names, at the last good state (m); `None` for
        /// a global check (volume, the viscous solve).
        place_m: Option<[f64; 3]>,
        /// The check.
        source: CellInstability,
    },
    /// The plasma failed a check at step `step`.
    #[error("fluid side, step {step}, t = {time_s:.6e} s: {source}")]
    Fluid {
        /// The coupled step.
        step: u64,
        /// The time the step was to reach (s).
        time_s: f64,
        /// The check (its detail says where).
        source: FluidInstability,
    },
    /// A marker came closer to a non-periodic end than the kernel support.
    #[error("fluid side, step {step}, t = {time_s:.6e} s: marker {marker} at {position:?} m is closer to a wall or the inflow than the kernel support")]
    MarkerNearBoundary {
        /// The coupled step.
        step: u64,
        /// The time at the step's start (s).
        time_s: f64,
        /// The marker.
        marker: usize,
        /// Its position (m).
        position: [f64; 3],
    },
    /// A participant could not set itself up or write its files, or the peer broke the
    /// exchange's order (an attempt out of turn, a step the plasma cannot make again). Not a
    /// [`CoupledError::Link`] failure: neither side writes a last good state, since after a
    /// broken order the two sides' states need not be of one step.
    #[error("{0}")]
    Setup(String),
}

impl CoupledError {
    /// A check of either side stopped the run (`unstable`); anything else is `failed`.
    pub fn is_instability(&self) -> bool {
        matches!(self, CoupledError::Cell { .. } | CoupledError::Fluid { .. } | CoupledError::MarkerNearBoundary { .. })
    }
}

/// What drives the plasma: its boundary values and flow-rate constraint at a time.
pub trait Drive {
    /// The boundary values and the flow-rate constraint (m³/s, if any) at `t` (s).
    fn at(&self, t: f64) -> (BoundaryValues, Option<f64>);
    /// The bulk velocity U(t) the drive imposes (m/s), for the series.
    fn bulk_velocity(&self, t: f64) -> f64;
}

/// A drive that does not change in time (tests, benchmarks).
#[derive(Clone, Debug)]
pub struct SteadyDrive {
    /// The boundary values.
    pub boundary: BoundaryValues,
    /// The flow-rate constraint (m³/s), if any.
    pub flow_rate: Option<f64>,
    /// The bulk velocity (m/s).
    pub bulk_velocity: f64,
}

impl Drive for SteadyDrive {
    fn at(&self, _t: f64) -> (BoundaryValues, Option<f64>) {
        (self.boundary.clone(), self.flow_rate)
    }
    fn bulk_velocity(&self, _t: f64) -> f64 {
        self.bulk_velocity
    }
}

/// The fluid side of a coupled run: the solver, its IB view, the drive, the contrast, and
/// what it measured.
pub struct FluidSide {
    /// The plasma solver (planned for the coupled step).
    pub ns: NavierStokes,
    /// The IB view of its layout.
    pub markers: MarkerGrid,
    /// Plasma density (kg/m³): force density → acceleration.
    pub rho: f64,
    drive: Box<dyn Drive>,
    /// The viscosity contrast (interior indicator from the markers, every step), if the
    /// scene has one; `None`: λ = 1.
    pub contrast: Option<ViscosityContrast>,
    accel: MacVelocity,
    /// What the steps measured so far.
    pub stats: FluidStats,
    /// The figures before the last step, while it can be undone ([`FluidSide::undo_last_step`]).
    stats_before_last: Option<FluidStats>,
    /// The next step's explicit part, computed ahead ([`FluidSide::prepare_next`]).
    ahead: Option<ExplicitPart>,
    /// The markers' positions (m) and forces (N) of the last step, for
    /// [`FluidSide::step_again`].
    last_positions: Vec<[f64; 3]>,
    last_forces: Vec<[f64; 3]>,
    corrections: u64,
    /// Whether [`FluidSide::step_again`] may correct the step (default) or makes it again.
    correct_steps: bool,
}

/// What the fluid side measured over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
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

impl FluidSide {
    /// The fluid side of `ns` (planned for the coupled step) with its IB view, plasma
    /// density (kg/m³), drive and optional viscosity contrast.
    pub fn new(ns: NavierStokes, markers: MarkerGrid, rho: f64, drive: Box<dyn Drive>, contrast: Option<ViscosityContrast>) -> Self {
        let accel = ns.layout.zero_velocity();
        FluidSide {
            ns,
            markers,
            rho,
            drive,
            contrast,
            accel,
            stats: FluidStats::default(),
            stats_before_last: None,
            ahead: None,
            last_positions: Vec::new(),
            last_forces: Vec::new(),
            corrections: 0,
            correct_steps: true,
        }
    }

    /// The bulk velocity U(t) of the drive (m/s).
    pub fn bulk_velocity(&self, t: f64) -> f64 {
        self.drive.bulk_velocity(t)
    }

    /// Computes the next step's explicit part (the advection and the history of the
    /// current state, [`ExplicitPart`]) now, while the cell side moves its markers: the
    /// next [`FluidSide::step`] takes it and is the same step, bit for bit. The state does
    /// not change; after a retake, an undo or a restore the step does not use it (the part
    /// names the state it is of, [`ExplicitPart`]) and computes its own.
    pub fn prepare_next(&mut self) {
        self.ahead = Some(self.ns.explicit_part());
    }

    /// One fluid step k: spread the marker forces, advance, interpolate the velocities at
    /// the markers' positions into `velocities`.
    pub fn step(&mut self, k: u64, positions: &[[f64; 3]], forces: &[[f64; 3]], velocities: &mut [[f64; 3]]) -> Result<(), CoupledError> {
        let before = self.stats;
        self.stats_before_last = None;
        if let Some(marker) = self.markers.first_unsupported(positions) {
            return Err(CoupledError::MarkerNearBoundary { step: k, time_s: k as f64 * self.ns.dt(), marker, position: positions[marker] });
        }
        let report = self.markers.spread_forces(positions, forces, self.rho, &mut self.accel);
        let stats = &mut self.stats;
        stats.max_force_residual = stats.max_force_residual.max(report.relative_residual);
        let t_next = (k + 1) as f64 * self.ns.dt();
        let (bv, q) = self.drive.at(t_next);
        if let Some(contrast) = self.contrast.as_mut() {
            contrast.apply(&mut self.ns, positions).map_err(|e| CoupledError::Fluid {
                step: k,
                time_s: t_next,
                source: FluidInstability { check: "interior indicator", detail: e.to_string() },
            })?;
        }
        let info =
            self.ns.step_ahead(self.ahead.take(), &bv, q, Some(&self.accel)).map_err(|source| CoupledError::Fluid { step: k, time_s: t_next, source })?;
        self.last_positions.clear();
        self.last_positions.extend_from_slice(positions);
        self.last_forces.clear();
        self.last_forces.extend_from_slice(forces);
        self.finish_step(k, before, info, positions, velocities);
        Ok(())
    }

    /// Attempt `attempt` of step k: the step ([`FluidSide::step`]) for attempt 0, the step
    /// made again with these forces ([`FluidSide::step_again`]) for any further one. What
    /// both the in-process link and the fluid participant answer an exchange with.
    pub fn exchange(&mut self, k: u64, attempt: u32, positions: &[[f64; 3]], forces: &[[f64; 3]], velocities: &mut [[f64; 3]]) -> Result<(), CoupledError> {
        if attempt > 0 {
            self.step_again(k, positions, forces, velocities)
        } else {
            self.step(k, positions, forces, velocities)
        }
    }

    /// Step k made again with other forces at the same positions: the next exchange of a
    /// step that iterates the membrane viscosity through the plasma. The plasma corrects
    /// its step for the change of the spread force ([`NavierStokes::correct_last_step`]:
    /// the same step as [`FluidSide::retake`] and [`FluidSide::step`], up to rounding, at
    /// about half the cost); where it cannot (the last step was not k, or the positions
    /// differ, which moves the kernels and the viscosity field), it takes the step back and
    /// makes it again.
    pub fn step_again(&mut self, k: u64, positions: &[[f64; 3]], forces: &[[f64; 3]], velocities: &mut [[f64; 3]]) -> Result<(), CoupledError> {
        let before = match self.stats_before_last {
            Some(before)
                if self.correct_steps && self.stats.steps == k + 1 && positions == self.last_positions.as_slice() && forces.len() == self.last_forces.len() =>
            {
                before
            }
            _ => return self.make_again(k, positions, forces, velocities),
        };
        let change: Vec<[f64; 3]> = forces.iter().zip(&self.last_forces).map(|(f, o)| [0, 1, 2].map(|c| f[c] - o[c])).collect();
        let report = self.markers.spread_forces(positions, &change, self.rho, &mut self.accel);
        let t_next = (k + 1) as f64 * self.ns.dt();
        let info = match self.ns.correct_last_step(&self.accel) {
            Some(Ok(info)) => info,
            Some(Err(source)) => {
                // The plasma took its step back: so do the figures.
                (self.stats, self.stats_before_last) = (before, None);
                return Err(CoupledError::Fluid { step: k, time_s: t_next, source });
            }
            // The solver's step was taken back behind this side's back (`ns` is public):
            // the plasma is at step k again, so make it.
            None if self.ns.steps() == k => {
                (self.stats, self.stats_before_last) = (before, None);
                return self.step(k, positions, forces, velocities);
            }
            None => return Err(CoupledError::Setup(format!("the plasma cannot make step {k} again: it is at step {}", self.ns.steps()))),
        };
        self.last_forces.copy_from_slice(forces);
        self.corrections += 1;
        // The step's figures again, with both spreads' residuals (the step's force, its change).
        let residual = self.stats.max_force_residual.max(report.relative_residual);
        self.stats = before;
        self.stats.max_force_residual = residual;
        self.finish_step(k, before, info, positions, velocities);
        Ok(())
    }

    /// Step k taken back and made again with these positions and forces
    /// ([`FluidSide::retake`], then [`FluidSide::step`]): what [`FluidSide::step_again`] does
    /// where it cannot correct the step.
    pub fn make_again(&mut self, k: u64, positions: &[[f64; 3]], forces: &[[f64; 3]], velocities: &mut [[f64; 3]]) -> Result<(), CoupledError> {
        self.retake(k)?;
        self.step(k, positions, forces, velocities)
    }

    /// Whether [`FluidSide::step_again`] corrects the step (`true`, the default) or always
    /// takes it back and makes it again (the reference the correction is tested against).
    pub fn set_step_corrections(&mut self, on: bool) {
        self.correct_steps = on;
    }

    /// How many exchanges [`FluidSide::step_again`] answered by correcting the step (the
    /// others by making it again).
    pub fn corrections(&self) -> u64 {
        self.corrections
    }

    /// The figures of step k after the plasma made it (`before`: those before it), and the
    /// velocities at the markers.
    fn finish_step(&mut self, k: u64, before: FluidStats, info: fluid_proc::ns::StepInfo, positions: &[[f64; 3]], velocities: &mut [[f64; 3]]) {
        let stats = &mut self.stats;
        stats.last_divergence = info.max_divergence;
        stats.max_divergence = stats.max_divergence.max(info.max_divergence);
        stats.max_forcing_change = stats.max_forcing_change.max(info.forcing_change.abs());
        stats.max_forcing = stats.max_forcing.max(self.ns.forcing().abs());
        self.markers.interpolate_velocity(&self.ns.vel, &self.ns.boundary, positions, velocities);
        stats.steps = k + 1;
        self.stats_before_last = Some(before);
    }

    /// Takes back step `step` to make it again (the next exchange of a step that iterates);
    /// an error when the last step was not `step` or cannot be taken back.
    pub fn retake(&mut self, step: u64) -> Result<(), CoupledError> {
        if self.stats.steps == step + 1 && self.undo_last_step() {
            Ok(())
        } else {
            Err(CoupledError::Setup(format!("the plasma cannot make step {step} again: its last step is {}", self.stats.steps as i64 - 1)))
        }
    }

    /// Takes back the last step, state and figures, bit for bit
    /// ([`NavierStokes::undo_last_step`]): when the cell refused the step the plasma had
    /// already made, so that both sides' last good states are of the same step. False
    /// (nothing changed) when there is no step to take back.
    pub fn undo_last_step(&mut self) -> bool {
        match self.stats_before_last.take() {
            Some(before) if self.ns.undo_last_step() => {
                self.stats = before;
                true
            }
            _ => false,
        }
    }
}

/// The cell side's view of the plasma: one exchange per step, or several when the step
/// iterates the membrane viscosity through the plasma.
pub trait PlasmaLink {
    /// Sends the markers' positions (m) and forces (N) of step `step` at `time_s` and
    /// writes the plasma's velocities at those positions (m/s) into `velocities`.
    /// `attempt` counts the step's exchanges from 0: an attempt above 0 makes the plasma
    /// take back its step of the previous attempt and make it again with these forces.
    fn exchange(
        &mut self,
        step: u64,
        time_s: f64,
        attempt: u32,
        positions: &[[f64; 3]],
        forces: &[[f64; 3]],
        velocities: &mut [[f64; 3]],
    ) -> Result<(), CoupledError>;

    /// Tells the plasma that the last step, before `steps` at `time_s`, is accepted (steps
    /// that iterate only: the plasma reports a step once it knows no further attempt of it
    /// comes). Nothing in process.
    fn accept_last(&mut self, steps: u64, time_s: f64, positions: &[[f64; 3]]) -> Result<(), CoupledError> {
        let _ = (steps, time_s, positions);
        Ok(())
    }
}

/// The fluid side's view of the membrane: receive the markers, answer the velocities.
pub trait MembraneLink {
    /// Receives the marker positions (m) and forces (N) of step `step` at `time_s` into the
    /// two buffers, or, when `retry` is the (step, time) of the step last made, of a further
    /// attempt of that step; returns the (step, attempt) that came.
    fn receive(
        &mut self,
        step: u64,
        time_s: f64,
        retry: Option<(u64, f64)>,
        positions: &mut [[f64; 3]],
        forces: &mut [[f64; 3]],
    ) -> Result<(u64, u32), CoupledError>;
    /// Sends the velocities at the markers (m/s) of attempt `attempt` of step `step`.
    fn send(&mut self, step: u64, time_s: f64, attempt: u32, velocities: &[[f64; 3]]) -> Result<(), CoupledError>;
}

/// The plasma in this process: the exchange is a direct call of [`FluidSide::exchange`].
pub struct InProcess<'a> {
    /// The fluid side.
    pub fluid: &'a mut FluidSide,
}

impl PlasmaLink for InProcess<'_> {
    fn exchange(
        &mut self,
        step: u64,
        _time_s: f64,
        attempt: u32,
        positions: &[[f64; 3]],
        forces: &[[f64; 3]],
        velocities: &mut [[f64; 3]],
    ) -> Result<(), CoupledError> {
        self.fluid.exchange(step, attempt, positions, forces, velocities)
    }
}

/// Runs the cell side for the steps `steps` (their indices: `0..n` from the start, `k..n`
/// continuing from a checkpoint after step k) of `dt` (s) through `link`;
/// `on_step(k, membrane, exchange)` after each completed step, with the wall time the step
/// spent in the exchanges (send, the plasma's step, receive). With iterated exchanges
/// ([`CoupledMembrane::viscous_exchanges`] above 1) each step exchanges until the markers'
/// velocity has converged, and the run ends with [`PlasmaLink::accept_last`].
pub fn run_cell_side(
    link: &mut impl PlasmaLink,
    membrane: &mut CoupledMembrane,
    dt: f64,
    steps: std::ops::Range<u64>,
    mut on_step: impl FnMut(u64, &CoupledMembrane, Duration),
) -> Result<(), CoupledError> {
    let mut velocities = vec![[0.0; 3]; membrane.marker_count()];
    let iteration = membrane.viscous_exchanges();
    for k in steps.clone() {
        let t = k as f64 * dt;
        let positions = membrane.exchange_positions_m();
        let mut exchange = Duration::ZERO;
        let exchanged = exchange_step(link, membrane, (k, t, dt), iteration, &positions, &mut velocities, &mut exchange);
        if exchanged.is_err() {
            membrane.abandon_iteration();
        }
        let counted = exchanged?;
        membrane.advance(&velocities, dt).map_err(|source| CoupledError::Cell { step: k, time_s: t + dt, place_m: membrane.place_m(&source), source })?;
        if let Some((exchanges, change)) = counted {
            membrane.count_exchanges(exchanges, change);
        }
        on_step(k, membrane, exchange);
    }
    if iteration.max > 1 && !steps.is_empty() {
        link.accept_last(steps.end, steps.end as f64 * dt, &membrane.positions_m())?;
    }
    Ok(())
}

/// The exchanges of step `(k, t, dt)` up to the velocities the markers will move with
/// (written into `velocities`; the wall time of the exchanges added to `exchange`): one for
/// the split, else until the implicit membrane viscosity's iteration ends. Returns the
/// iteration's (exchanges, last change) to count once the step is accepted.
fn exchange_step(
    link: &mut impl PlasmaLink,
    membrane: &mut CoupledMembrane,
    (k, t, dt): (u64, f64, f64),
    iteration: ViscousExchanges,
    positions: &[[f64; 3]],
    velocities: &mut [[f64; 3]],
    exchange: &mut Duration,
) -> Result<Option<(u32, f64)>, CoupledError> {
    let mut attempt = 0;
    loop {
        let (forces, _) = membrane.forces_n();
        let start = Instant::now();
        link.exchange(k, t, attempt, positions, &forces, velocities)?;
        *exchange += start.elapsed();
        attempt += 1;
        if iteration.max <= 1 {
            return Ok(None);
        }
        // The implicit membrane viscosity: V^{j+1} = the local solve of U(F − K V^j).
        let change =
            membrane.viscous_trial(velocities).map_err(|source| CoupledError::Cell { step: k, time_s: t + dt, place_m: membrane.place_m(&source), source })?;
        if change <= iteration.tolerance || attempt >= iteration.max {
            return Ok(Some((attempt, change)));
        }
        membrane.retry_viscous_trial();
    }
}

/// The markers as the fluid side saw them in a step: the positions it received and the
/// velocities it answered (for the recorder feed's co-moving frame).
pub struct MarkersSeen<'a> {
    /// Positions received (m).
    pub positions_m: &'a [[f64; 3]],
    /// Velocities interpolated and sent back (m/s).
    pub velocities_m_s: &'a [[f64; 3]],
}

/// Serves the cell side of another process for the steps `steps` (indices, as in
/// [`run_cell_side`]) of `markers` markers through `link`; `on_step(k, fluid, markers)`
/// after each step. When the steps `iterate` (the plan's `viscous_exchanges` above 1), a
/// step is made again for every further attempt the cell sends, and reported once the
/// next step's first attempt (or, after the last, the cell's acceptance) has come.
pub fn serve(
    link: &mut impl MembraneLink,
    fluid: &mut FluidSide,
    markers: usize,
    steps: std::ops::Range<u64>,
    iterate: bool,
    mut on_step: impl FnMut(u64, &mut FluidSide, &MarkersSeen),
) -> Result<FluidStats, CoupledError> {
    let dt = fluid.ns.dt();
    let time = |k: u64| k as f64 * dt;
    let mut positions = vec![[0.0; 3]; markers];
    let mut forces = vec![[0.0; 3]; markers];
    let mut velocities = vec![[0.0; 3]; markers];
    if !iterate {
        let last = steps.end;
        for k in steps {
            link.receive(k, time(k), None, &mut positions, &mut forces)?;
            fluid.step(k, &positions, &forces, &mut velocities)?;
            link.send(k, time(k), 0, &velocities)?;
            // The cell now moves its markers and evaluates their forces; the plasma's next
            // advection and history need neither.
            if k + 1 < last {
                fluid.prepare_next();
            }
            on_step(k, fluid, &MarkersSeen { positions_m: &positions, velocities_m_s: &velocities });
        }
        return Ok(fluid.stats);
    }
    if steps.is_empty() {
        return Ok(fluid.stats);
    }
    let (mut next_positions, mut next_forces) = (positions.clone(), forces.clone());
    let mut k = steps.start;
    let (_, first_attempt) = link.receive(k, time(k), None, &mut positions, &mut forces)?;
    if first_attempt != 0 {
        return Err(CoupledError::Setup(format!("step {k}: attempt {first_attempt} came first, expected attempt 0")));
    }
    let mut attempt = 0;
    loop {
        fluid.exchange(k, attempt, &positions, &forces, &mut velocities)?;
        link.send(k, time(k), attempt, &velocities)?;
        let (step, next_attempt) = link.receive(k + 1, time(k + 1), Some((k, time(k))), &mut next_positions, &mut next_forces)?;
        let expected = if step == k { attempt + 1 } else { 0 };
        if next_attempt != expected {
            return Err(CoupledError::Setup(format!("step {step}: attempt {next_attempt} came, expected attempt {expected}")));
        }
        if step == k {
            attempt = next_attempt;
            std::mem::swap(&mut positions, &mut next_positions);
            std::mem::swap(&mut forces, &mut next_forces);
            continue;
        }
        on_step(k, fluid, &MarkersSeen { positions_m: &positions, velocities_m_s: &velocities });
        if step == steps.end {
            return Ok(fluid.stats);
        }
        std::mem::swap(&mut positions, &mut next_positions);
        std::mem::swap(&mut forces, &mut next_forces);
        (k, attempt) = (step, 0);
    }
}
