//! What each solver puts into its recording frames, and when (the frame kinds and their
//! layouts are in [`ipc::frames`]). Used only when `rbc run` starts a recorder
//! (participants get `--frames`); otherwise nothing here runs and the solvers publish
//! nothing.
//!
//! Cadence: a run of `steps` steps publishes the initial state (step 0), every step
//! `s < steps` that is a multiple of [`scene::OutputSpec::frame_every`], and a last state
//! (flagged [`ipc::frames::FrameHeader::last`]) at the end — the final state, or the last
//! good state of a run stopped by a check, with the end status and message. A complete run
//! therefore has `ceil(steps / every) + 1` state frames per stream. The stretching test
//! publishes one state per force level instead (its "step" is the level), then the last.
//!
//! Besides the states: the cell's stream starts with the membrane's [`Topology`] (the
//! triangles and the two marked vertices), and the fluid's stream carries an [`Event`] at
//! every step where the inflow waveform's phase changes (one phase evaluation per step).
//! Between frames the only other work is counting: a state's payload is assembled at its
//! step.

use std::time::{Duration, Instant};

use cell_proc::coupled::CoupledMembrane;
use cell_proc::geometry::{vertex_area_strain, Vec3};
use cell_proc::solver::CellSolver;
use cell_proc::stretch::StretchRow;
use fluid_proc::ns::NavierStokes;
use fluid_proc::waveform::Waveform;
use fluid_proc::window::FlowWindow;
use scene::{Scene, Status};

use coupling::step::MarkersSeen;
use ipc::frames::{
    CellFrame, CellPayload, CellState, End, Event, EventLevel, FluidState, FrameError, FramePublisher, FrameSource, FrameStats, Stamp, StretchFrame, Topology,
    ENERGY_TERMS, RECORDER_JOIN_TIMEOUT,
};

/// Why a recording feed cannot open (the run goes on without it; its report says why).
#[derive(Debug, thiserror::Error)]
pub enum FeedError {
    /// The cell model of a cell-only scene (its mesh sizes the stream).
    #[error("the cell feed cannot build the cell model: {0}")]
    Model(#[from] cell_proc::model::ModelError),
    /// The inflow waveform whose phases the fluid feed reports.
    #[error("the fluid feed cannot build the inflow waveform: {0}")]
    Waveform(#[from] scene::SceneError),
    /// The frame stream.
    #[error(transparent)]
    Stream(#[from] FrameError),
}

/// Whether step `s` (of `steps`) is a regular frame at cadence `every`.
fn due(s: u64, steps: u64, every: u64) -> bool {
    s < steps && s.is_multiple_of(every.max(1))
}

/// Wall-time bookkeeping between two frames: mean step and exchange time.
struct Timing {
    since: Instant,
    steps: u64,
    exchange: Duration,
}

impl Timing {
    fn new() -> Self {
        Timing { since: Instant::now(), steps: 0, exchange: Duration::ZERO }
    }

    fn count(&mut self, exchange: Duration) {
        self.steps += 1;
        self.exchange += exchange;
    }

    /// (mean step wall time, mean exchange time) since the last call, then resets.
    fn take(&mut self) -> (f64, f64) {
        let n = self.steps.max(1) as f64;
        let out = (self.since.elapsed().as_secs_f64() / n, self.exchange.as_secs_f64() / n);
        *self = Timing::new();
        out
    }
}

/// The cell scalars of a frame: centroid, area and volume errors, energies (J).
fn cell_scalars(solver: &CellSolver, centroid_m: [f64; 3], area_rel_err: f64, volume_rel_err: f64, particles: usize) -> CellFrame {
    let mut energy_j = [0.0; 6];
    for (name, e) in &solver.energies.membrane {
        if let Some(i) = ENERGY_TERMS.iter().position(|t| t == name) {
            energy_j[i] = e * solver.model.units.energy_j;
        }
    }
    CellFrame {
        vertices: solver.state.n_membrane as u64,
        particles: particles as u64,
        centroid_m,
        area_rel_err,
        volume_rel_err,
        energy_j,
        step_wall_s: 0.0,
        exchange_wall_s: 0.0,
    }
}

/// Fills `payload` with the state of `solver`'s membrane, its vertices at `positions_m`
/// (m: the coupled membrane's place in the channel, or the cell alone's model frame), and
/// the cytosol particles at `cytosol_m` (m).
fn fill_cell_payload(
    payload: &mut CellPayload,
    solver: &CellSolver,
    positions_m: impl IntoIterator<Item = [f64; 3]>,
    cytosol_m: impl IntoIterator<Item = [f64; 3]>,
) {
    let u = solver.model.units;
    let x = solver.state.membrane();
    let v = &solver.state.v[..x.len()];
    payload.positions_m.clear();
    payload.positions_m.extend(positions_m.into_iter().flatten());
    payload.area_strain = vertex_area_strain(x, &solver.model.mesh.triangles, &solver.model.triangle_areas);
    let mean: Vec3 = v.iter().sum::<Vec3>() / x.len().max(1) as f64;
    let speed_unit = u.length_m / u.time_s;
    payload.relative_speed_m_s.clear();
    payload.relative_speed_m_s.extend(v.iter().map(|vi| (vi - mean).norm() * speed_unit));
    payload.cytosol_m.clear();
    payload.cytosol_m.extend(cytosol_m.into_iter().flatten());
}

/// The topology frame of `solver`'s membrane: its triangles and the tank-treading
/// markers the recording draws.
fn topology(solver: &CellSolver) -> Topology {
    let nv = solver.state.n_membrane;
    Topology::new(nv, cell_proc::shape::marked_vertices(nv), &solver.model.mesh.triangles)
}

/// The largest payload of a cell stream: its states' or its topology's.
fn cell_stream_len(topology: &Topology, nv: usize, particles: usize) -> usize {
    CellPayload::len(nv, particles).max(topology.payload_len())
}

/// The stamp of a frame at `step`, `time_s`, the stream's last if `end` is given.
fn stamp(step: u64, time_s: f64, end: Option<(Status, &str)>) -> Stamp<'_> {
    Stamp { step, time_s, end: end.map(|(status, message)| End { status, message }) }
}

/// A stream whose last frame is out. Keep it until the participant's files are written:
/// dropping it waits (bounded) for the recorder to take the last frames
/// ([`FramePublisher`]'s drop), which must not delay the results.
pub struct EndedFeed {
    /// What the publisher did.
    pub stats: FrameStats,
    _publisher: FramePublisher,
}

/// The cell's feed in a coupled run.
pub struct CoupledCellFeed {
    publisher: FramePublisher,
    every: u64,
    steps: u64,
    dt: f64,
    timing: Timing,
    state: CellState,
}

impl CoupledCellFeed {
    /// Opens the cell stream of run `run_id` for `membrane`, a run of `steps` steps of
    /// `dt` s starting after step `first` (0, or the checkpoint a run continues from), and
    /// publishes the topology and the state at `first`.
    pub fn open(run_id: &str, scene: &Scene, membrane: &CoupledMembrane, first: u64, steps: u64, dt: f64) -> Result<Self, FeedError> {
        let particles = membrane.cytosol().map_or(0, |c| c.positions().len());
        let topology = topology(membrane.solver());
        let len = cell_stream_len(&topology, membrane.marker_count(), particles);
        let mut publisher = FramePublisher::open(run_id, FrameSource::Cell, len, RECORDER_JOIN_TIMEOUT)?;
        publisher.publish(Stamp::at(first, first as f64 * dt), &topology);
        let every = scene.output.frame_every(steps, dt);
        let mut feed = CoupledCellFeed { publisher, every, steps, dt, timing: Timing::new(), state: CellState::default() };
        feed.publish(first, membrane, None);
        Ok(feed)
    }

    fn publish(&mut self, step: u64, m: &CoupledMembrane, end: Option<(Status, &str)>) {
        let s = m.summary();
        let particles = m.cytosol().map_or(0, |c| c.positions().len());
        let state = &mut self.state;
        state.scalars = cell_scalars(m.solver(), s.centroid_m, s.area_rel_err, s.volume_rel_err, particles);
        (state.scalars.step_wall_s, state.scalars.exchange_wall_s) = self.timing.take();
        fill_cell_payload(&mut state.payload, m.solver(), m.positions_m(), m.cytosol_positions_m());
        self.publisher.publish(stamp(step, step as f64 * self.dt, end), &self.state);
    }

    /// After coupled step `k` (so `k + 1` steps are done), which spent `exchange` waiting.
    pub fn after_step(&mut self, k: u64, m: &CoupledMembrane, exchange: Duration) {
        self.timing.count(exchange);
        if due(k + 1, self.steps, self.every) {
            self.publish(k + 1, m, None);
        }
    }

    /// The last frame: the membrane as it is now (final or last good), with the end.
    pub fn end(mut self, m: &CoupledMembrane, status: Status, message: &str) -> EndedFeed {
        let step = m.solver().state.step;
        self.publish(step, m, Some((status, message)));
        EndedFeed { stats: self.publisher.stats, _publisher: self.publisher }
    }
}

/// The inflow waveform's phase, followed step by step so that each change becomes an
/// event at the step it happens.
struct InflowPhases {
    waveform: Waveform,
    /// The phase at the last step looked at (period index, name).
    current: Option<(u64, String)>,
}

impl InflowPhases {
    /// The phases of `scene`'s inflow, if it has one.
    fn of(scene: &Scene, scene_path: &std::path::Path) -> Result<Option<InflowPhases>, FeedError> {
        let Some(inflow) = scene.fluid.as_ref().and_then(|f| f.inflow.as_ref()) else { return Ok(None) };
        let waveform = fluid_proc::scene_run::waveform_from_spec(inflow, scene_path)?;
        Ok(Some(InflowPhases { waveform, current: None }))
    }

    /// The event of a phase change at `t_s`, if the phase there differs from the last.
    fn change_at(&mut self, t_s: f64) -> Option<Event> {
        let phase = self.waveform.phase(t_s);
        if self.current.as_ref() == Some(&phase) {
            return None;
        }
        let text = format!("inflow phase: {} (period {}) from t = {:.4} ms", phase.1, phase.0, t_s * 1e3);
        self.current = Some(phase);
        Some(Event { level: EventLevel::Info, text })
    }
}

/// The fluid's feed in a coupled run: the flow window around the cell, and the inflow's
/// phase changes.
pub struct CoupledFluidFeed {
    publisher: FramePublisher,
    window: FlowWindow,
    every: u64,
    steps: u64,
    dt: f64,
    timing: Timing,
    state: FluidState,
    rho: f64,
    centroid_m: [f64; 3],
    cell_velocity_m_s: [f64; 3],
    phases: Option<InflowPhases>,
}

/// Default spacing of the flow window's lattice (m).
pub const DEFAULT_FLOW_SPACING_M: f64 = 0.5e-6;

impl CoupledFluidFeed {
    /// Opens the fluid stream of run `run_id` for the solver `ns`, a run of `steps` steps
    /// of `dt`, and publishes the inflow's initial phase and the initial state (plasma at
    /// rest, the cell's centroid at `centroid_m`). `scene_path` locates a tabulated
    /// inflow's file.
    pub fn open(
        run_id: &str,
        scene: &Scene,
        scene_path: &std::path::Path,
        ns: &NavierStokes,
        first: u64,
        steps: u64,
        dt: f64,
        centroid_m: [f64; 3],
        inflow_m_s: f64,
    ) -> Result<Self, FeedError> {
        let o = &scene.output;
        let diameter = scene.cell.as_ref().map_or(8e-6, |c| c.diameter.si());
        let spacing = o.flow_spacing.map_or(DEFAULT_FLOW_SPACING_M, |h| h.si());
        let half = o.flow_half_length.map_or(diameter, |l| l.si());
        let window = FlowWindow::sized(&ns.layout, spacing, half);
        let phases = InflowPhases::of(scene, scene_path)?;
        let len = 3 * window.len();
        let publisher = FramePublisher::open(run_id, FrameSource::Fluid, len, RECORDER_JOIN_TIMEOUT)?;
        let every = o.frame_every(steps, dt);
        let rho = scene.fluid.as_ref().map_or(1.0, |f| f.density.si());
        let mut state = FluidState::default();
        state.payload.velocity_m_s.reserve(len);
        let mut feed =
            CoupledFluidFeed { publisher, window, every, steps, dt, timing: Timing::new(), state, rho, centroid_m, cell_velocity_m_s: [0.0; 3], phases };
        feed.phase_event(first);
        if first == 0 {
            // A continued run's first flow frame is its next regular one: the window needs
            // the cell's centroid, which arrives with the first step.
            feed.publish(0, ns, inflow_m_s, 0.0, None);
        }
        Ok(feed)
    }

    /// Publishes an event if the inflow's phase at `step` is not the last one's.
    fn phase_event(&mut self, step: u64) {
        let t = step as f64 * self.dt;
        if let Some(event) = self.phases.as_mut().and_then(|p| p.change_at(t)) {
            self.publisher.publish(Stamp::at(step, t), &event);
        }
    }

    fn publish(&mut self, step: u64, ns: &NavierStokes, inflow_m_s: f64, max_div: f64, end: Option<(Status, &str)>) {
        let window = self.window.centred_on(&ns.layout, self.centroid_m[0]);
        let f = &mut self.state.scalars;
        f.origin_m = window.origin_m(&ns.layout);
        f.spacing_m = window.spacing_m(&ns.layout);
        f.inflow_velocity_m_s = inflow_m_s;
        f.cell_velocity_m_s = self.cell_velocity_m_s;
        f.cell_centroid_m = self.centroid_m;
        f.max_divergence_1_s = max_div;
        f.pressure_drop_pa = ns.pressure_drop(self.rho);
        (f.step_wall_s, _) = self.timing.take();
        // The field of a failed step may not be finite: the last frame of a run that did
        // not complete carries no field (dims 0).
        let field = end.is_none_or(|(status, _)| status == Status::Ok);
        f.dims = if field { window.dims.map(|d| d as u64) } else { [0; 3] };
        let velocity = &mut self.state.payload.velocity_m_s;
        velocity.clear();
        if field {
            window.sample(ns, velocity);
        }
        self.publisher.publish(stamp(step, step as f64 * self.dt, end), &self.state);
    }

    /// After coupled step `k`: notes a change of the inflow's phase; at a frame step (and
    /// at the run's last, for the last frame) notes the markers' centroid and mean
    /// velocity, and publishes when due. A run stopped by a check ends on the centroid of
    /// its last frame.
    pub fn after_step(&mut self, k: u64, ns: &NavierStokes, markers: &MarkersSeen, inflow_m_s: f64, max_div: f64) {
        self.timing.count(Duration::ZERO);
        self.phase_event(k + 1);
        let frame = due(k + 1, self.steps, self.every);
        if frame || k + 1 == self.steps {
            self.centroid_m = mean(markers.positions_m);
            self.cell_velocity_m_s = mean(markers.velocities_m_s);
        }
        if frame {
            self.publish(k + 1, ns, inflow_m_s, max_div, None);
        }
    }

    /// The last frame, at `step`, with the end status.
    pub fn end(mut self, step: u64, ns: &NavierStokes, inflow_m_s: f64, max_div: f64, status: Status, message: &str) -> EndedFeed {
        self.publish(step, ns, inflow_m_s, max_div, Some((status, message)));
        EndedFeed { stats: self.publisher.stats, _publisher: self.publisher }
    }
}

/// The mean of a set of 3-vectors (zero for none).
fn mean(v: &[[f64; 3]]) -> [f64; 3] {
    let n = v.len().max(1) as f64;
    [0, 1, 2].map(|c| v.iter().map(|p| p[c]).sum::<f64>() / n)
}

/// The feed of a cell-only run (free cell or stretching test), as a
/// [`cell_proc::report::CellObserver`]. The free cell publishes at the cadence, the
/// stretching test once per force level.
pub struct StandaloneCellFeed {
    publisher: FramePublisher,
    source: FrameSource,
    every: u64,
    steps: u64,
    timing: Timing,
    state: CellState,
    levels_seen: u64,
    last_level: StretchFrame,
}

impl StandaloneCellFeed {
    /// Opens the stream of a cell-only scene in run `run_id` (source
    /// [`FrameSource::Stretch`] with a `[stretch]`, else [`FrameSource::Cell`]); the
    /// topology is published when the run starts ([`cell_proc::report::CellObserver::start`]).
    pub fn open(run_id: &str, scene: &Scene) -> Result<Self, FeedError> {
        let model = cell_proc::model::CellModel::from_scene(scene)?;
        let nv = model.mesh.vertices.len();
        let particles = model.cytosol.as_ref().map_or(0, |c| c.particles);
        let source = if scene.stretch.is_some() { FrameSource::Stretch } else { FrameSource::Cell };
        let topology = Topology::new(nv, cell_proc::shape::marked_vertices(nv), &model.mesh.triangles);
        let len = cell_stream_len(&topology, nv, particles);
        let dt_s = model.dt * model.units.time_s;
        let steps = model.steps_for(scene.run_spec().duration.map_or(0.0, |d| d.si()));
        let every = scene.output.frame_every(steps, dt_s);
        let publisher = FramePublisher::open(run_id, source, len, RECORDER_JOIN_TIMEOUT)?;
        Ok(StandaloneCellFeed {
            publisher,
            source,
            every,
            steps,
            timing: Timing::new(),
            state: CellState::default(),
            levels_seen: 0,
            last_level: Default::default(),
        })
    }

    /// Publishes the state of `solver` at `step` (with `stretch`'s scalars on the
    /// stretch stream), the stream's last if `end` is given.
    fn publish(&mut self, solver: &CellSolver, step: u64, stretch: StretchFrame, end: Option<(Status, &str)>) {
        let u = solver.model.units;
        let x = solver.state.membrane();
        let (a, v) = cell_proc::geometry::area_and_volume(x, &solver.model.mesh.triangles);
        let mb = &solver.model.membrane;
        let c: Vec3 = cell_proc::geometry::centroid(x) * u.length_m;
        let particles = solver.state.x.len() - solver.state.n_membrane;
        let state = &mut self.state;
        state.scalars = cell_scalars(solver, c.into(), (a - mb.a0) / mb.a0, (v - mb.v0) / mb.v0, particles);
        (state.scalars.step_wall_s, _) = self.timing.take();
        state.stretch = (self.source == FrameSource::Stretch).then_some(stretch);
        let l = u.length_m;
        fill_cell_payload(&mut state.payload, solver, x.iter().map(|p| (p * l).into()), solver.state.cytosol().iter().map(|p| (p * l).into()));
        self.publisher.publish(stamp(step, solver.state.time * u.time_s, end), &self.state);
    }

    /// What the publisher did.
    pub fn stats(&self) -> FrameStats {
        self.publisher.stats
    }
}

impl cell_proc::report::CellObserver for StandaloneCellFeed {
    fn start(&mut self, solver: &CellSolver) {
        self.publisher.publish(Stamp::at(0, solver.state.time * solver.model.units.time_s), &topology(solver));
        self.publish(solver, 0, StretchFrame::default(), None);
    }

    fn level(&mut self, index: usize, levels: usize, row: &StretchRow, solver: &CellSolver) {
        let stretch = StretchFrame {
            level: index as u64,
            levels: levels as u64,
            force_n: row.force_pn * 1e-12,
            axial_diameter_m: row.axial_um * 1e-6,
            transverse_diameter_m: row.transverse_um * 1e-6,
        };
        self.levels_seen = index as u64 + 1;
        self.last_level = stretch;
        self.publish(solver, index as u64 + 1, stretch, None);
    }

    fn step(&mut self, solver: &CellSolver) {
        self.timing.count(Duration::ZERO);
        if self.source == FrameSource::Cell && due(solver.state.step, self.steps, self.every) {
            self.publish(solver, solver.state.step, StretchFrame::default(), None);
        }
    }

    fn end(&mut self, solver: &CellSolver, status: Status, message: &str) {
        let step = if self.source == FrameSource::Stretch { self.levels_seen } else { solver.state.step };
        // The stretch's last frame repeats its last level (the same state).
        self.publish(solver, step, self.last_level, Some((status, message)));
    }
}
