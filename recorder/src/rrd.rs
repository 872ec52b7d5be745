//! The rerun 0.36.3 recording (`.rrd`): what each frame becomes, under which entity path.
//!
//! Timelines: `step` (the solvers' step; for the stretching test the number of force
//! levels done) and `sim_time` (simulated seconds). Geometry is logged in micrometres
//! under `world_um/` (rerun's 3-D view works at the scale of its units; metres would put
//! the cell at 1e-5), scalars in SI with the unit in the entity name. Entity paths (the
//! entity table of docs/recording.md lists the same):
//!
//! | path | archetype | what |
//! |---|---|---|
//! | `world_um/cell/membrane` | `Mesh3D` | triangles once (static, from the cell stream's topology frame), then per frame the vertices and their colours ([`ColorField`]) |
//! | `world_um/cell/centroid_trail` | `LineStrips3D` | the centroid's path up to the frame |
//! | `world_um/cell/marked_vertices` | `Points3D` | the topology's two marked vertices (0 and Nv/2), the paper's tank-treading markers |
//! | `world_um/cell/cytosol` | `Points3D` | the DPD particles (scenes with a cytosol) |
//! | `world_um/flow/streamlines/xy_plane`, `…/xz_plane` | `LineStrips3D` | co-moving streamlines in the mid-planes z = z_c and y = y_c |
//! | `world_um/flow/streamlines/around_cell` | `LineStrips3D` | 3-D co-moving streamlines from a ring of seeds around the cell |
//! | `series/inflow_velocity_m_s`, `series/pressure_drop_pa`, `series/max_divergence_1_s`, `series/fluid_step_wall_s` | `Scalars` | fluid frames |
//! | `series/centroid_dx_m`, `…_dy_m`, `…_dz_m`, `series/area_rel_err`, `series/volume_rel_err`, `series/energy/<term>_j`, `series/cell_step_wall_s`, `series/exchange_wall_s` | `Scalars` | cell frames (Δ from the first frame) |
//! | `stretch/force_n`, `stretch/axial_diameter_m`, `stretch/transverse_diameter_m` | `Scalars` | stretching-test frames |
//! | `events` | `TextLog` | the producers' event frames (the fluid's inflow phase changes), stability warnings, lost or unreadable frames, the end status |

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use ipc::frames::{CellState, EventLevel, FluidState, Frame, FrameHeader, Topology, ENERGY_TERMS};
use scene::ColorField;

use streamlines::{trace, LatticeField, Tracing};

/// Entity paths (module docs).
pub mod paths {
    /// The membrane mesh.
    pub const MEMBRANE: &str = "world_um/cell/membrane";
    /// The centroid's trail.
    pub const CENTROID_TRAIL: &str = "world_um/cell/centroid_trail";
    /// The two marked vertices.
    pub const MARKED: &str = "world_um/cell/marked_vertices";
    /// The cytosol particles.
    pub const CYTOSOL: &str = "world_um/cell/cytosol";
    /// Streamlines in the plane z = z_c.
    pub const STREAMLINES_XY: &str = "world_um/flow/streamlines/xy_plane";
    /// Streamlines in the plane y = y_c.
    pub const STREAMLINES_XZ: &str = "world_um/flow/streamlines/xz_plane";
    /// 3-D streamlines around the cell.
    pub const STREAMLINES_3D: &str = "world_um/flow/streamlines/around_cell";
    /// Text events.
    pub const EVENTS: &str = "events";
}

/// Fixed colour range of the area strain: ±5 % maps to full blue/red.
pub const AREA_STRAIN_RANGE: f64 = 0.05;

/// Seeds per streamline family.
pub const SEEDS_PER_PLANE: usize = 12;
/// Seeds of the 3-D ring.
pub const SEEDS_AROUND: usize = 16;

/// Why the recording cannot be created or written. Each names the file.
#[derive(Debug, thiserror::Error)]
pub enum RrdError {
    /// The file cannot be created.
    #[error("cannot create the recording {}: {source}", path.display())]
    Create {
        /// The `.rrd`.
        path: PathBuf,
        /// rerun's error.
        source: rerun::RecordingStreamError,
    },
    /// rerun refused to log a frame's data.
    #[error("logging to {}: {source}", path.display())]
    Log {
        /// The `.rrd`.
        path: PathBuf,
        /// rerun's error.
        source: rerun::RecordingStreamError,
    },
    /// Writing the file failed (rerun's writer thread stops at the first failed write).
    #[error(
        "writing {}: {source} (the file stopped at {bytes} bytes: is the disk full?); it holds the frames up to the last good flush",
        path.display()
    )]
    Write {
        /// The `.rrd`.
        path: PathBuf,
        /// Its size when the write failed.
        bytes: u64,
        /// rerun's error.
        source: rerun::sink::SinkFlushError,
    },
}

/// A diverging blue–white–red colour for `v` in [−1, 1].
fn diverging(v: f64) -> rerun::Color {
    let v = v.clamp(-1.0, 1.0);
    let (r, g, b) = if v < 0.0 {
        let a = -v;
        (1.0 - a, 1.0 - a, 1.0)
    } else {
        (1.0, 1.0 - v, 1.0 - v)
    };
    rerun::Color::from_rgb((255.0 * r) as u8, (255.0 * g) as u8, (255.0 * b) as u8)
}

/// A sequential white–red colour for `v` in [0, 1].
fn sequential(v: f64) -> rerun::Color {
    diverging(v.clamp(0.0, 1.0))
}

fn um(p: &[f64]) -> [f32; 3] {
    [(p[0] * 1e6) as f32, (p[1] * 1e6) as f32, (p[2] * 1e6) as f32]
}

/// What the sink needs to know of the run beforehand (the membrane's triangles come in
/// the cell stream's topology frame).
pub struct RrdSetup {
    /// Run id (the recording id).
    pub run_id: String,
    /// The colouring field.
    pub color_by: ColorField,
    /// Cell diameter (m), for the 3-D seed ring.
    pub diameter_m: f64,
}

/// What a finished `.rrd` holds.
#[derive(Debug)]
pub struct RrdSummary {
    /// The file's size in bytes.
    pub bytes: u64,
    /// The first error, if any: the file then holds the frames up to the last good flush.
    pub error: Option<RrdError>,
    /// State frames logged and flushed to the file without error.
    pub frames_written: u64,
    /// State frames that could not be written (after a write error).
    pub frames_lost: u64,
}

/// Writes frames into one `.rrd`.
pub struct RrdSink {
    rec: Option<rerun::RecordingStream>,
    path: PathBuf,
    setup: RrdSetup,
    /// The marked vertices of the topology frame (none before it).
    marked_vertices: Option<[usize; 2]>,
    first_centroid: Option<[f64; 3]>,
    trail: Vec<[f32; 3]>,
    last_flush: Instant,
    /// The first write error; frames after it are counted as lost.
    error: Option<RrdError>,
    /// State frames logged and flushed to the file without error.
    frames_written: u64,
    /// State frames logged since the last flush (written or lost at the next one).
    frames_pending: u64,
    /// State frames that could not be written (after a write error).
    frames_lost: u64,
    repeated: crate::RepeatedStep,
}

/// Time between two checked flushes: a failed write shows at the next one.
const FLUSH_EVERY: Duration = Duration::from_secs(1);

impl RrdSink {
    /// Creates the recording at `path` (overwriting).
    pub fn create(path: &Path, setup: RrdSetup) -> Result<RrdSink, RrdError> {
        let rec = rerun::RecordingStreamBuilder::new("rbc")
            .recording_id(setup.run_id.clone())
            .save(path)
            .map_err(|source| RrdError::Create { path: path.to_path_buf(), source })?;
        rec.set_log_time_enabled(false);
        let mut sink = RrdSink {
            rec: Some(rec),
            path: path.to_path_buf(),
            setup,
            marked_vertices: None,
            first_centroid: None,
            trail: Vec::new(),
            last_flush: Instant::now(),
            error: None,
            frames_written: 0,
            frames_pending: 0,
            frames_lost: 0,
            repeated: Default::default(),
        };
        sink.checked_flush();
        match sink.error.take() {
            Some(e) => Err(e),
            None => Ok(sink),
        }
    }

    fn checked_flush(&mut self) {
        if self.error.is_some() {
            return;
        }
        if let Some(rec) = &self.rec {
            match rec.flush_blocking() {
                Ok(()) => self.frames_written += std::mem::take(&mut self.frames_pending),
                Err(source) => {
                    // rerun's writer thread stops at the first failed write; say what is on disk.
                    let bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
                    self.error = Some(RrdError::Write { path: self.path.clone(), bytes, source });
                    self.frames_lost += std::mem::take(&mut self.frames_pending);
                }
            }
        }
        self.last_flush = Instant::now();
    }

    /// Logs a text event at the header's step and time.
    pub fn event(&mut self, header: &FrameHeader, level: EventLevel, text: &str) {
        if let Some(rec) = &self.rec {
            set_time(rec, header);
            let _ = rec.log(paths::EVENTS, &rerun::TextLog::new(text).with_level(level.as_str()));
        }
    }

    /// Logs one frame: a state at its time (a last state that repeats its stream's
    /// previous step adds only the end event, which [`RrdSink::event`] logs), the
    /// topology's triangles as static data, an event in `events`.
    pub fn frame(&mut self, header: &FrameHeader, frame: &Frame) {
        match frame {
            Frame::Event(e) => self.event(header, e.level, &e.text),
            Frame::Topology(t) => self.topology(t),
            Frame::Cell(_) | Frame::Fluid(_) => self.state(header, frame),
        }
    }

    /// Logs a state frame, or counts it as lost after a write error.
    fn state(&mut self, header: &FrameHeader, frame: &Frame) {
        if self.error.is_some() {
            self.frames_lost += 1;
            return;
        }
        if self.repeated.is_repeat(header) {
            self.frames_pending += 1;
            return;
        }
        let Some(rec) = self.rec.as_ref() else { return };
        set_time(rec, header);
        let result = match frame {
            Frame::Cell(c) => self.cell_frame(header, c),
            Frame::Fluid(f) => self.fluid_frame(header, f),
            Frame::Topology(_) | Frame::Event(_) => Ok(()),
        };
        match result {
            Ok(()) => self.frames_pending += 1,
            Err(source) => {
                self.error.get_or_insert(RrdError::Log { path: self.path.clone(), source });
                self.frames_lost += 1;
            }
        }
        if self.last_flush.elapsed() > FLUSH_EVERY {
            self.checked_flush();
        }
    }

    /// Logs the membrane's triangles once (static) and keeps the marked vertices.
    fn topology(&mut self, t: &Topology) {
        self.marked_vertices = Some(t.marked_vertices.map(|v| v as usize));
        let Some(rec) = &self.rec else { return };
        let triangles = rerun::Mesh3D::update_fields().with_triangle_indices(t.triangles.iter().map(|t| (t[0], t[1], t[2])));
        if let Err(source) = rec.log_static(paths::MEMBRANE, &triangles) {
            self.error.get_or_insert(RrdError::Log { path: self.path.clone(), source });
        }
    }

    fn cell_frame(&mut self, h: &FrameHeader, c: &CellState) -> Result<(), rerun::RecordingStreamError> {
        let rec = self.rec.as_ref().expect("open");
        let p = &c.payload;
        let vertices: Vec<[f32; 3]> = p.positions_m.chunks_exact(3).map(um).collect();
        let colors: Vec<rerun::Color> = match self.setup.color_by {
            ColorField::AreaStrain => p.area_strain.iter().map(|s| diverging(s / AREA_STRAIN_RANGE)).collect(),
            ColorField::RelativeSpeed => {
                let top = p.relative_speed_m_s.iter().cloned().fold(0.0, f64::max).max(f64::MIN_POSITIVE);
                p.relative_speed_m_s.iter().map(|s| sequential(s / top)).collect()
            }
            ColorField::Uniform => vec![rerun::Color::from_rgb(200, 60, 60); vertices.len()],
        };
        rec.log(paths::MEMBRANE, &rerun::Mesh3D::update_fields().with_vertex_positions(vertices.clone()).with_vertex_colors(colors))?;
        if let Some(marked) = self.marked_vertices.filter(|m| m.iter().all(|&v| v < vertices.len())) {
            rec.log(
                paths::MARKED,
                &rerun::Points3D::new(marked.iter().map(|&v| vertices[v]))
                    .with_radii([0.15f32])
                    .with_labels([format!("A (vertex {})", marked[0]), format!("B (vertex {})", marked[1])])
                    .with_colors([rerun::Color::from_rgb(20, 160, 20), rerun::Color::from_rgb(230, 160, 0)]),
            )?;
        }
        if !p.cytosol_m.is_empty() {
            rec.log(paths::CYTOSOL, &rerun::Points3D::new(p.cytosol_m.chunks_exact(3).map(um)).with_radii([0.08f32]))?;
        }
        let s = &c.scalars;
        let centroid = s.centroid_m;
        let c0 = *self.first_centroid.get_or_insert(centroid);
        self.trail.push(um(&centroid));
        rec.log(paths::CENTROID_TRAIL, &rerun::LineStrips3D::new([self.trail.clone()]))?;
        let scalar = |path: &str, v: f64| rec.log(path, &rerun::Scalars::new([v]));
        match &c.stretch {
            Some(stretch) => {
                if h.step > 0 {
                    scalar("stretch/force_n", stretch.force_n)?;
                    scalar("stretch/axial_diameter_m", stretch.axial_diameter_m)?;
                    scalar("stretch/transverse_diameter_m", stretch.transverse_diameter_m)?;
                }
            }
            None => {
                scalar("series/centroid_dx_m", centroid[0] - c0[0])?;
                scalar("series/centroid_dy_m", centroid[1] - c0[1])?;
                scalar("series/centroid_dz_m", centroid[2] - c0[2])?;
            }
        }
        scalar("series/area_rel_err", s.area_rel_err)?;
        scalar("series/volume_rel_err", s.volume_rel_err)?;
        for (name, e) in ENERGY_TERMS.iter().zip(s.energy_j) {
            scalar(&format!("series/energy/{name}_j"), e)?;
        }
        if h.frame > 0 {
            scalar("series/cell_step_wall_s", s.step_wall_s)?;
            if c.stretch.is_none() {
                scalar("series/exchange_wall_s", s.exchange_wall_s)?;
            }
        }
        Ok(())
    }

    fn fluid_frame(&mut self, h: &FrameHeader, f: &FluidState) -> Result<(), rerun::RecordingStreamError> {
        let rec = self.rec.as_ref().expect("open");
        let s = &f.scalars;
        let scalar = |path: &str, v: f64| rec.log(path, &rerun::Scalars::new([v]));
        scalar("series/inflow_velocity_m_s", s.inflow_velocity_m_s)?;
        scalar("series/pressure_drop_pa", s.pressure_drop_pa)?;
        scalar("series/max_divergence_1_s", s.max_divergence_1_s)?;
        if h.frame > 0 {
            scalar("series/fluid_step_wall_s", s.step_wall_s)?;
        }
        let velocity = &f.payload.velocity_m_s;
        if velocity.is_empty() {
            return Ok(());
        }
        let field = LatticeField { origin_m: s.origin_m, spacing_m: s.spacing_m, dims: s.dims.map(|d| d as usize), data: velocity };
        for (path, strips) in comoving_streamlines(&field, s.cell_centroid_m, s.cell_velocity_m_s, self.setup.diameter_m) {
            let strips: Vec<Vec<[f32; 3]>> = strips.iter().filter(|s| s.len() > 1).map(|s| s.iter().map(|p| um(p)).collect()).collect();
            rec.log(path, &rerun::LineStrips3D::new(strips).with_radii([0.03f32]))?;
        }
        Ok(())
    }

    /// Flushes and closes the file (its footer is written when the stream is dropped).
    pub fn finish(mut self) -> RrdSummary {
        self.checked_flush();
        self.rec = None;
        let bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
        RrdSummary { bytes, error: self.error.take(), frames_written: self.frames_written, frames_lost: self.frames_lost }
    }
}

fn set_time(rec: &rerun::RecordingStream, h: &FrameHeader) {
    rec.set_time_sequence("step", h.step as i64);
    rec.set_duration_secs("sim_time", h.time_s);
}

/// The three families of co-moving streamlines of a flow window: in the plane z = z_c,
/// in the plane y = y_c (seeds on a line across the channel through the centroid), and
/// in 3-D from a ring of seeds of radius 0.3 D around the centroid in the plane x = x_c.
pub fn comoving_streamlines(
    field: &LatticeField,
    centroid_m: [f64; 3],
    cell_velocity_m_s: [f64; 3],
    diameter_m: f64,
) -> Vec<(&'static str, Vec<Vec<[f64; 3]>>)> {
    let lo = field.origin_m;
    let hi = [0, 1, 2].map(|a| lo[a] + (field.dims[a] as f64 - 1.0) * field.spacing_m[a]);
    let across = |axis: usize| -> Vec<[f64; 3]> {
        (0..SEEDS_PER_PLANE)
            .map(|i| {
                let mut p = centroid_m;
                p[axis] = lo[axis] + (hi[axis] - lo[axis]) * (i as f64 + 0.5) / SEEDS_PER_PLANE as f64;
                p
            })
            .collect()
    };
    let scale = field.max_speed(cell_velocity_m_s);
    let plane = |normal: [f64; 3]| Tracing { frame_velocity_m_s: cell_velocity_m_s, plane_normal: Some(normal) };
    let xy: Vec<_> = across(1).into_iter().map(|s| trace(field, s, plane([0.0, 0.0, 1.0]), scale)).collect();
    let xz: Vec<_> = across(2).into_iter().map(|s| trace(field, s, plane([0.0, 1.0, 0.0]), scale)).collect();
    let r = 0.3 * diameter_m;
    let around: Vec<_> = (0..SEEDS_AROUND)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / SEEDS_AROUND as f64;
            let seed = [centroid_m[0], centroid_m[1] + r * a.cos(), centroid_m[2] + r * a.sin()];
            trace(field, seed, Tracing { frame_velocity_m_s: cell_velocity_m_s, plane_normal: None }, scale)
        })
        .collect();
    vec![(paths::STREAMLINES_XY, xy), (paths::STREAMLINES_XZ, xz), (paths::STREAMLINES_3D, around)]
}
