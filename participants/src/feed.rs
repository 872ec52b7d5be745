//! What each solver puts into its recording frames, and when (the layouts are in
//! [`ipc::frames`]). Used only when `rbc run` starts a recorder (participants get
//! `--frames`); otherwise nothing here runs and the solvers publish nothing.
//!
//! Cadence: a run of `steps` steps publishes the initial state (step 0), every step
//! `s < steps` that is a multiple of [`scene::OutputSpec::frame_every`], and a last frame
//! (flagged [`FrameHeader::last`]) at the end — the final state, or the last good state
//! of a run stopped by a check, with the end status and message. A complete run therefore
//! has `ceil(steps / every) + 1` frames per stream. The stretching test publishes one
//! frame per force level instead (its "step" is the level), then the last.
//!
//! The only work between frames is counting: the payload is assembled at a frame step.

use std::time::{Duration, Instant};

use cell_proc::coupled::CoupledMembrane;
use cell_proc::geometry::Vec3;
use cell_proc::solver::CellSolver;
use cell_proc::stretch::StretchRow;
use fluid_proc::ns::NavierStokes;
use fluid_proc::window::FlowWindow;
use scene::{Scene, Status};

use coupling::step::MarkersSeen;
use ipc::frames::{CellFrame, FrameHeader, FramePublisher, FrameSource, FrameStats, ENERGY_TERMS, RECORDER_JOIN_TIMEOUT};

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

/// The exit code a last frame carries.
fn status_code(status: Status) -> u32 {
    status.exit_code() as u32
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
    buf: Vec<f64>,
}

impl CoupledCellFeed {
    /// Opens the cell stream of run `run_id` for `membrane`, a run of `steps` steps of
    /// `dt` s, and publishes the initial frame.
    pub fn open(run_id: &str, scene: &Scene, membrane: &CoupledMembrane, steps: u64, dt: f64) -> Result<Self, String> {
        let particles = membrane.cytosol().map_or(0, |c| c.positions().len());
        let len = cell_proc::frame::membrane_block_len(membrane.marker_count()) + 3 * particles;
        let publisher = FramePublisher::open(run_id, FrameSource::Cell, len, RECORDER_JOIN_TIMEOUT)?;
        let every = scene.output.frame_every(steps, dt);
        let mut feed = CoupledCellFeed { publisher, every, steps, dt, timing: Timing::new(), buf: Vec::with_capacity(len) };
        feed.publish(0, membrane, None);
        Ok(feed)
    }

    fn publish(&mut self, step: u64, m: &CoupledMembrane, end: Option<(Status, &str)>) {
        let s = m.summary();
        let particles = m.cytosol().map_or(0, |c| c.positions().len());
        let mut h = FrameHeader::new(FrameSource::Cell, step, step as f64 * self.dt);
        h.cell = cell_scalars(m.solver(), s.centroid_m, s.area_rel_err, s.volume_rel_err, particles);
        (h.cell.step_wall_s, h.cell.exchange_wall_s) = self.timing.take();
        if let Some((status, message)) = end {
            h.last = 1;
            h.status = status_code(status);
            h.set_text(message);
        }
        self.buf.clear();
        m.append_frame(&mut self.buf);
        self.publisher.publish(h, &self.buf);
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

/// The fluid's feed in a coupled run: the flow window around the cell.
pub struct CoupledFluidFeed {
    publisher: FramePublisher,
    window: FlowWindow,
    every: u64,
    steps: u64,
    dt: f64,
    timing: Timing,
    buf: Vec<f64>,
    rho: f64,
    centroid_m: [f64; 3],
    cell_velocity_m_s: [f64; 3],
}

/// Default spacing of the flow window's lattice (m).
pub const DEFAULT_FLOW_SPACING_M: f64 = 0.5e-6;

impl CoupledFluidFeed {
    /// Opens the fluid stream of run `run_id` for the solver `ns`, a run of `steps` steps
    /// of `dt`, and publishes the initial frame (plasma at rest, the cell's centroid at
    /// `centroid_m`).
    pub fn open(run_id: &str, scene: &Scene, ns: &NavierStokes, steps: u64, dt: f64, centroid_m: [f64; 3], inflow_m_s: f64) -> Result<Self, String> {
        let o = &scene.output;
        let diameter = scene.cell.as_ref().map_or(8e-6, |c| c.diameter.si());
        let spacing = o.flow_spacing.map_or(DEFAULT_FLOW_SPACING_M, |h| h.si());
        let half = o.flow_half_length.map_or(diameter, |l| l.si());
        let window = FlowWindow::sized(&ns.layout, spacing, half);
        let len = 3 * window.len();
        let publisher = FramePublisher::open(run_id, FrameSource::Fluid, len, RECORDER_JOIN_TIMEOUT)?;
        let every = o.frame_every(steps, dt);
        let rho = scene.fluid.as_ref().map_or(1.0, |f| f.density.si());
        let mut feed = CoupledFluidFeed {
            publisher,
            window,
            every,
            steps,
            dt,
            timing: Timing::new(),
            buf: Vec::with_capacity(len),
            rho,
            centroid_m,
            cell_velocity_m_s: [0.0; 3],
        };
        feed.publish(0, ns, inflow_m_s, 0.0, None);
        Ok(feed)
    }

    fn publish(&mut self, step: u64, ns: &NavierStokes, inflow_m_s: f64, max_div: f64, end: Option<(Status, &str)>) {
        let window = self.window.centred_on(&ns.layout, self.centroid_m[0]);
        let mut h = FrameHeader::new(FrameSource::Fluid, step, step as f64 * self.dt);
        h.fluid.origin_m = window.origin_m(&ns.layout);
        h.fluid.spacing_m = window.spacing_m(&ns.layout);
        h.fluid.inflow_velocity_m_s = inflow_m_s;
        h.fluid.cell_velocity_m_s = self.cell_velocity_m_s;
        h.fluid.cell_centroid_m = self.centroid_m;
        h.fluid.max_divergence_1_s = max_div;
        h.fluid.pressure_drop_pa = ns.pressure_drop(self.rho);
        (h.fluid.step_wall_s, _) = self.timing.take();
        let mut field = true;
        if let Some((status, message)) = end {
            h.last = 1;
            h.status = status_code(status);
            h.set_text(message);
            // The field of a failed step may not be finite: the last frame of a run that
            // did not complete carries no field (dims 0).
            field = status == Status::Ok;
        }
        self.buf.clear();
        if field {
            window.sample(ns, &mut self.buf);
            h.fluid.dims = window.dims.map(|d| d as u64);
        }
        self.publisher.publish(h, &self.buf);
    }

    /// After coupled step `k`: at a frame step (and at the run's last, for the last
    /// frame) notes the markers' centroid and mean velocity, and publishes when due. A run
    /// stopped by a check ends on the centroid of its last frame.
    pub fn after_step(&mut self, k: u64, ns: &NavierStokes, markers: &MarkersSeen, inflow_m_s: f64, max_div: f64) {
        self.timing.count(Duration::ZERO);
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
    buf: Vec<f64>,
    levels_seen: u64,
    last_level: ipc::frames::StretchFrame,
}

impl StandaloneCellFeed {
    /// Opens the stream of a cell-only scene in run `run_id` (source
    /// [`FrameSource::Stretch`] with a `[stretch]`, else [`FrameSource::Cell`]).
    pub fn open(run_id: &str, scene: &Scene) -> Result<Self, String> {
        let model = cell_proc::model::CellModel::from_scene(scene).map_err(|e| e.to_string())?;
        let nv = model.mesh.vertices.len();
        let particles = model.cytosol.as_ref().map_or(0, |c| c.particles);
        let source = if scene.stretch.is_some() { FrameSource::Stretch } else { FrameSource::Cell };
        let len = cell_proc::frame::membrane_block_len(nv) + 3 * particles;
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
            buf: Vec::with_capacity(len),
            levels_seen: 0,
            last_level: Default::default(),
        })
    }

    fn header(&mut self, solver: &CellSolver, step: u64) -> FrameHeader {
        let u = solver.model.units;
        let x = solver.state.membrane();
        let (a, v) = cell_proc::geometry::area_and_volume(x, &solver.model.mesh.triangles);
        let mb = &solver.model.membrane;
        let c: Vec3 = cell_proc::geometry::centroid(x) * u.length_m;
        let particles = solver.state.x.len() - solver.state.n_membrane;
        let mut h = FrameHeader::new(self.source, step, solver.state.time * u.time_s);
        h.cell = cell_scalars(solver, c.into(), (a - mb.a0) / mb.a0, (v - mb.v0) / mb.v0, particles);
        (h.cell.step_wall_s, _) = self.timing.take();
        h
    }

    fn payload(&mut self, solver: &CellSolver) {
        self.buf.clear();
        cell_proc::frame::append_membrane_block(solver, Vec3::zeros(), &mut self.buf);
        let u = solver.model.units.length_m;
        for p in solver.state.cytosol() {
            self.buf.extend_from_slice(&[p.x * u, p.y * u, p.z * u]);
        }
    }

    fn publish(&mut self, h: FrameHeader, solver: &CellSolver) {
        self.payload(solver);
        self.publisher.publish(h, &self.buf);
    }

    /// What the publisher did.
    pub fn stats(&self) -> FrameStats {
        self.publisher.stats
    }
}

impl cell_proc::report::CellObserver for StandaloneCellFeed {
    fn start(&mut self, solver: &CellSolver) {
        let h = self.header(solver, 0);
        self.publish(h, solver);
    }

    fn level(&mut self, index: usize, levels: usize, row: &StretchRow, solver: &CellSolver) {
        let mut h = self.header(solver, index as u64 + 1);
        h.stretch.level = index as u64;
        h.stretch.levels = levels as u64;
        h.stretch.force_n = row.force_pn * 1e-12;
        h.stretch.axial_diameter_m = row.axial_um * 1e-6;
        h.stretch.transverse_diameter_m = row.transverse_um * 1e-6;
        self.levels_seen = index as u64 + 1;
        self.last_level = h.stretch;
        self.publish(h, solver);
    }

    fn step(&mut self, solver: &CellSolver) {
        self.timing.count(Duration::ZERO);
        if self.source == FrameSource::Cell && due(solver.state.step, self.steps, self.every) {
            let h = self.header(solver, solver.state.step);
            self.publish(h, solver);
        }
    }

    fn end(&mut self, solver: &CellSolver, status: Status, message: &str) {
        let step = if self.source == FrameSource::Stretch { self.levels_seen } else { solver.state.step };
        let mut h = self.header(solver, step);
        // The stretch's last frame repeats its last level (the same state).
        h.stretch = self.last_level;
        h.last = 1;
        h.status = status_code(status);
        h.set_text(message);
        self.publish(h, solver);
    }
}
