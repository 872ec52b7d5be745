//! The frames on the wire: the [`FrameHeader`] every frame carries and, per [`FrameKind`],
//! the one type that lays the frame out (its scalars in the header, its payload of `f64`),
//! used by the producer to publish it and by the recorder to read it back.
//!
//! | kind | sources | header scalars | payload | type |
//! |---|---|---|---|---|
//! | [`FrameKind::CellState`] | cell, stretch | [`CellFrame`] (+ [`StretchFrame`] on the stretch stream) | [`CellPayload`] | [`CellState`] |
//! | [`FrameKind::FluidState`] | fluid | [`FluidFrame`] | [`FlowWindowPayload`] | [`FluidState`] |
//! | [`FrameKind::Topology`] | cell, stretch | [`TopologyFrame`] | triangle indices | [`Topology`] |
//! | [`FrameKind::Event`] | any | [`EventFrame`] (+ [`FrameHeader::text`]) | none | [`Event`] |
//!
//! State frames are the recording cadence; topology and event frames ("info" frames) are
//! numbered apart from them ([`FrameHeader::frame`]), so the cadence's counts do not
//! depend on how many of them a run has.
//!
//! A new recorded quantity extends one of these types: a field of the kind's scalars (the
//! header) or of its payload (with its place in `parts`/`decode` below, both in the type's
//! [`FrameLayout`] impl), and [`FRAMES_VERSION`] goes up.

use iceoryx2::prelude::*;
use scene::Status;

use crate::protocol::RunIdBytes;

/// Version of the frame layout; a change of [`FrameHeader`] or of any kind's layout bumps
/// it (it is part of the services' names, so mismatched processes never meet). Version 2:
/// frame kinds (topology and event frames beside the states).
pub const FRAMES_VERSION: u32 = 2;

/// Bytes of [`FrameHeader::text`] (UTF-8, zero padded; longer texts are cut at a
/// character boundary).
pub const TEXT_CAPACITY: usize = 256;

/// The conservative membrane terms whose energies a cell frame carries, in
/// [`CellFrame::energy_j`] order (the cell solver's term names).
pub const ENERGY_TERMS: [&str; 6] = ["wlc_pow", "kantor_bending", "global_area", "local_area", "volume", "bilayer_contact"];

/// Who publishes a stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameSource {
    /// The cell of a coupled or free-cell run.
    Cell,
    /// The plasma of a coupled run.
    Fluid,
    /// The cell of the stretching test (one frame per force level).
    Stretch,
}

impl FrameSource {
    /// Every source.
    pub const ALL: [FrameSource; 3] = [FrameSource::Cell, FrameSource::Fluid, FrameSource::Stretch];

    /// The name in service names and reports.
    pub fn name(self) -> &'static str {
        match self {
            FrameSource::Cell => "cell",
            FrameSource::Fluid => "fluid",
            FrameSource::Stretch => "stretch",
        }
    }

    /// The wire code (0 is never valid).
    pub fn code(self) -> u32 {
        match self {
            FrameSource::Cell => 1,
            FrameSource::Fluid => 2,
            FrameSource::Stretch => 3,
        }
    }

    /// The source of a wire code.
    pub fn from_code(code: u32) -> Option<FrameSource> {
        FrameSource::ALL.into_iter().find(|s| s.code() == code)
    }

    /// The sources a scene's run publishes: cell and fluid for a coupled scene, the
    /// stretch for a stretching scene, the cell for a free cell, none for fluid alone.
    pub fn of_scene(scene: &scene::Scene) -> Vec<FrameSource> {
        match (&scene.cell, &scene.fluid, &scene.stretch) {
            (Some(_), Some(_), _) => vec![FrameSource::Cell, FrameSource::Fluid],
            (Some(_), None, Some(_)) => vec![FrameSource::Stretch],
            (Some(_), None, None) => vec![FrameSource::Cell],
            (None, _, _) => vec![],
        }
    }
}

impl std::fmt::Display for FrameSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What a frame holds (module docs: the table of kinds).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameKind {
    /// The cell's state at a recorded step ([`CellState`]).
    CellState,
    /// The plasma's flow window at a recorded step ([`FluidState`]).
    FluidState,
    /// The membrane's triangles, once at the start of a cell stream ([`Topology`]).
    Topology,
    /// A text event at a step ([`Event`]), e.g. a change of the inflow's phase.
    Event,
}

impl FrameKind {
    /// Every kind.
    pub const ALL: [FrameKind; 4] = [FrameKind::CellState, FrameKind::FluidState, FrameKind::Topology, FrameKind::Event];

    /// The name in messages.
    pub fn name(self) -> &'static str {
        match self {
            FrameKind::CellState => "cell state",
            FrameKind::FluidState => "fluid state",
            FrameKind::Topology => "topology",
            FrameKind::Event => "event",
        }
    }

    /// The wire code (0 is never valid).
    pub fn code(self) -> u32 {
        match self {
            FrameKind::CellState => 1,
            FrameKind::FluidState => 2,
            FrameKind::Topology => 3,
            FrameKind::Event => 4,
        }
    }

    /// The kind of a wire code.
    pub fn from_code(code: u32) -> Option<FrameKind> {
        FrameKind::ALL.into_iter().find(|k| k.code() == code)
    }

    /// True for the states (the recording cadence, one of them the stream's last frame);
    /// false for the info frames (topology, events), which are numbered apart.
    pub fn is_state(self) -> bool {
        matches!(self, FrameKind::CellState | FrameKind::FluidState)
    }

    /// The streams a frame of this kind may be published on.
    pub fn sources(self) -> &'static [FrameSource] {
        match self {
            FrameKind::CellState | FrameKind::Topology => &[FrameSource::Cell, FrameSource::Stretch],
            FrameKind::FluidState => &[FrameSource::Fluid],
            FrameKind::Event => &FrameSource::ALL,
        }
    }
}

impl std::fmt::Display for FrameKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Scalars of a cell state frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct CellFrame {
    /// Membrane vertices Nv.
    pub vertices: u64,
    /// DPD cytosol particles Np (0 without a cytosol).
    pub particles: u64,
    /// Centroid of the vertices (m).
    pub centroid_m: [f64; 3],
    /// (A − A0)/A0.
    pub area_rel_err: f64,
    /// (V − V0)/V0.
    pub volume_rel_err: f64,
    /// Energy of each of [`ENERGY_TERMS`] at the last force evaluation (J).
    pub energy_j: [f64; 6],
    /// Mean wall time of a step since the previous frame (s).
    pub step_wall_s: f64,
    /// Mean wall time per step spent exchanging with the fluid (send + wait + receive)
    /// since the previous frame (s); 0 for a free cell.
    pub exchange_wall_s: f64,
}

/// Scalars of a fluid state frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct FluidFrame {
    /// Lattice points of the flow window per axis (all 0 for a frame without a field).
    pub dims: [u64; 3],
    /// Position of the window's first point (m).
    pub origin_m: [f64; 3],
    /// Lattice spacing per axis (m).
    pub spacing_m: [f64; 3],
    /// The driving velocity U(t) (m/s).
    pub inflow_velocity_m_s: f64,
    /// Mean velocity of the markers (the cell's velocity, m/s): the co-moving frame.
    pub cell_velocity_m_s: [f64; 3],
    /// Centroid of the markers (m).
    pub cell_centroid_m: [f64; 3],
    /// Pressure drop over the channel (Pa).
    pub pressure_drop_pa: f64,
    /// Largest |∇·u| of the last step (1/s).
    pub max_divergence_1_s: f64,
    /// Mean wall time of a step since the previous frame (s).
    pub step_wall_s: f64,
}

/// Scalars of a stretching-test state frame (its cell scalars, Nv among them, are in
/// [`FrameHeader::cell`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct StretchFrame {
    /// Index of the force level, from 0.
    pub level: u64,
    /// Force levels of the protocol.
    pub levels: u64,
    /// The stretching force (N).
    pub force_n: f64,
    /// Mean axial diameter D_A over the level's averaging window (m).
    pub axial_diameter_m: f64,
    /// Mean transverse diameter D_T (m).
    pub transverse_diameter_m: f64,
}

/// Scalars of a topology frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct TopologyFrame {
    /// Membrane vertices Nv.
    pub vertices: u64,
    /// Triangles (the payload holds three vertex indices per triangle).
    pub triangles: u64,
    /// The two marked vertices the recording draws (the tank-treading markers).
    pub marked_vertices: [u64; 2],
}

/// Scalars of an event frame (its text is [`FrameHeader::text`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct EventFrame {
    /// [`EventLevel::code`].
    pub level: u32,
}

/// The user header of every frame.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("rbc.frames.FrameHeader.v2")]
pub struct FrameHeader {
    /// [`FRAMES_VERSION`].
    pub version: u32,
    /// [`FrameSource::code`] of the stream.
    pub source: u32,
    /// [`FrameKind::code`].
    pub kind: u32,
    /// The run ([`crate::protocol::encode_run_id`]).
    pub run_id: RunIdBytes,
    /// Index of the frame in its stream, from 0, counted apart for the states and for the
    /// info frames ([`FrameKind::is_state`]); set by the publisher. A gap at the
    /// subscriber is a lost frame.
    pub frame: u64,
    /// Step of the solver (coupled step, cell step, or force level for the stretch).
    pub step: u64,
    /// Simulated time (s).
    pub time_s: f64,
    /// 1 on the last frame of the stream (a state: the end of the run), else 0.
    pub last: u32,
    /// On the last frame: the run's exit code (0 ok, 1 failed, 3 unstable).
    pub status: u32,
    /// Cell scalars (cell state frames; zero otherwise).
    pub cell: CellFrame,
    /// Fluid scalars (fluid state frames; zero otherwise).
    pub fluid: FluidFrame,
    /// Stretch scalars (cell state frames of the stretch stream; zero otherwise).
    pub stretch: StretchFrame,
    /// Topology scalars (topology frames; zero otherwise).
    pub topology: TopologyFrame,
    /// Event scalars (event frames; zero otherwise).
    pub event: EventFrame,
    /// An event's text, or on the last frame the run's end message (empty otherwise).
    pub text: [u8; TEXT_CAPACITY],
}

impl Default for FrameHeader {
    fn default() -> Self {
        FrameHeader {
            version: FRAMES_VERSION,
            source: 0,
            kind: 0,
            run_id: [0; crate::protocol::RUN_ID_CAPACITY],
            frame: 0,
            step: 0,
            time_s: 0.0,
            last: 0,
            status: 0,
            cell: CellFrame::default(),
            fluid: FluidFrame::default(),
            stretch: StretchFrame::default(),
            topology: TopologyFrame::default(),
            event: EventFrame::default(),
            text: [0; TEXT_CAPACITY],
        }
    }
}

impl FrameHeader {
    /// A header of `source` and `kind` at `step`, `time_s`.
    pub fn new(source: FrameSource, kind: FrameKind, step: u64, time_s: f64) -> Self {
        FrameHeader { source: source.code(), kind: kind.code(), step, time_s, ..Default::default() }
    }

    /// The source, `None` for an invalid code.
    pub fn source(&self) -> Option<FrameSource> {
        FrameSource::from_code(self.source)
    }

    /// The kind, `None` for an invalid code.
    pub fn kind(&self) -> Option<FrameKind> {
        FrameKind::from_code(self.kind)
    }

    /// The source's name, `unknown` for an invalid code (for messages).
    pub fn source_name(&self) -> &'static str {
        self.source().map_or("unknown", FrameSource::name)
    }

    /// True for the last frame of a stream.
    pub fn is_last(&self) -> bool {
        self.last != 0
    }

    /// The end status a last frame carries.
    pub fn end_status(&self) -> Status {
        Status::from_exit_code(self.status as i32)
    }

    /// Sets [`FrameHeader::text`], cut to [`TEXT_CAPACITY`] bytes at a character boundary.
    pub fn set_text(&mut self, text: &str) {
        let mut end = text.len().min(TEXT_CAPACITY);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        self.text = [0; TEXT_CAPACITY];
        self.text[..end].copy_from_slice(&text.as_bytes()[..end]);
    }

    /// [`FrameHeader::text`] as a string (up to the first zero byte).
    pub fn text(&self) -> String {
        let end = self.text.iter().position(|&b| b == 0).unwrap_or(TEXT_CAPACITY);
        String::from_utf8_lossy(&self.text[..end]).into_owned()
    }
}

/// Why a received frame cannot be read as its kind. Each names the stream, the frame's
/// index and what does not fit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayoutError {
    /// The header's source code is none of [`FrameSource`].
    #[error("frame {frame}: unknown source code {code}")]
    UnknownSource {
        /// The frame's index.
        frame: u64,
        /// The code found.
        code: u32,
    },
    /// The header's kind code is none of [`FrameKind`].
    #[error("{stream} frame {frame}: unknown frame kind code {code}")]
    UnknownKind {
        /// The stream's name.
        stream: &'static str,
        /// The frame's index.
        frame: u64,
        /// The code found.
        code: u32,
    },
    /// A kind that this stream does not carry.
    #[error("{stream} frame {frame}: a {kind} frame does not belong on the {stream} stream")]
    WrongStream {
        /// The stream's name.
        stream: &'static str,
        /// The frame's index.
        frame: u64,
        /// The frame's kind.
        kind: FrameKind,
    },
    /// The payload's length does not match what the scalars announce.
    #[error("{stream} frame {frame} ({kind}): the payload has {found} values, its layout {expected} ({layout})")]
    PayloadLength {
        /// The stream's name.
        stream: &'static str,
        /// The frame's index.
        frame: u64,
        /// The frame's kind.
        kind: FrameKind,
        /// Values expected.
        expected: usize,
        /// Values found.
        found: usize,
        /// How the expected length follows from the scalars.
        layout: String,
    },
    /// A topology's triangle index that is not a vertex.
    #[error("{stream} frame {frame} (topology): triangle index {value} at position {position} is not one of the {vertices} vertices")]
    BadIndex {
        /// The stream's name.
        stream: &'static str,
        /// The frame's index.
        frame: u64,
        /// Position in the payload.
        position: usize,
        /// The value found.
        value: f64,
        /// Vertices of the topology.
        vertices: u64,
    },
    /// An event's level code is none of [`EventLevel`].
    #[error("{stream} frame {frame} (event): unknown level code {code}")]
    UnknownLevel {
        /// The stream's name.
        stream: &'static str,
        /// The frame's index.
        frame: u64,
        /// The code found.
        code: u32,
    },
}

/// One frame kind's layout: what it writes into the header and the payload, and how it is
/// read back. Each kind has one type implementing it (module docs); the producers publish
/// it with [`super::FramePublisher::publish`], the recorder receives it as a [`Frame`].
pub trait FrameLayout: Sized {
    /// The kind written into [`FrameHeader::kind`].
    const KIND: FrameKind;

    /// Writes the kind's scalars into `header` and returns the payload's parts in wire
    /// order; `scratch` (cleared by the caller) holds parts not kept as `f64` values.
    fn encode<'a>(&'a self, header: &mut FrameHeader, scratch: &'a mut Vec<f64>) -> Vec<&'a [f64]>;

    /// Reads a frame of this kind from its header and payload.
    fn decode(header: &FrameHeader, payload: &[f64]) -> Result<Self, LayoutError>;
}

/// Splits `payload` into parts of `lens` values, or says what the layout expected.
fn split<'a, const N: usize>(
    header: &FrameHeader,
    kind: FrameKind,
    payload: &'a [f64],
    lens: [usize; N],
    layout: impl FnOnce() -> String,
) -> Result<[&'a [f64]; N], LayoutError> {
    let expected: usize = lens.iter().sum();
    if payload.len() != expected {
        return Err(LayoutError::PayloadLength { stream: header.source_name(), frame: header.frame, kind, expected, found: payload.len(), layout: layout() });
    }
    let mut rest = payload;
    Ok(lens.map(|n| {
        let (part, tail) = rest.split_at(n);
        rest = tail;
        part
    }))
}

/// The payload of a cell state frame (SI), for `Nv` = [`CellFrame::vertices`] vertices
/// and `Np` = [`CellFrame::particles`] cytosol particles, in this order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CellPayload {
    /// Vertex positions (`3 Nv`, `x0 y0 z0 x1 …`, m).
    pub positions_m: Vec<f64>,
    /// Local area strain of each vertex's ring, A/A0 − 1 (`Nv`).
    pub area_strain: Vec<f64>,
    /// Each vertex's speed relative to the vertices' mean velocity (`Nv`, m/s).
    pub relative_speed_m_s: Vec<f64>,
    /// The DPD cytosol particles' positions (`3 Np`, m; empty without a cytosol).
    pub cytosol_m: Vec<f64>,
}

impl CellPayload {
    /// The parts' lengths for `nv` vertices and `np` particles, in wire order.
    fn lens(nv: usize, np: usize) -> [usize; 4] {
        [3 * nv, nv, nv, 3 * np]
    }

    /// Values of the payload of `nv` vertices and `np` particles.
    pub fn len(nv: usize, np: usize) -> usize {
        CellPayload::lens(nv, np).iter().sum()
    }
}

/// A cell state frame ([`FrameKind::CellState`]): the cell (coupled or free) at a recorded
/// step, or the stretching test's cell at a force level.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CellState {
    /// The scalars ([`FrameHeader::cell`]); `vertices` and `particles` size the payload.
    pub scalars: CellFrame,
    /// The stretching test's scalars: `Some` exactly on the stretch stream.
    pub stretch: Option<StretchFrame>,
    /// The per-vertex and per-particle values.
    pub payload: CellPayload,
}

impl FrameLayout for CellState {
    const KIND: FrameKind = FrameKind::CellState;

    fn encode<'a>(&'a self, header: &mut FrameHeader, _scratch: &'a mut Vec<f64>) -> Vec<&'a [f64]> {
        let p = &self.payload;
        debug_assert_eq!(
            [p.positions_m.len(), p.area_strain.len(), p.relative_speed_m_s.len(), p.cytosol_m.len()],
            CellPayload::lens(self.scalars.vertices as usize, self.scalars.particles as usize),
            "the cell payload does not match its scalars"
        );
        header.cell = self.scalars;
        header.stretch = self.stretch.unwrap_or_default();
        vec![&p.positions_m, &p.area_strain, &p.relative_speed_m_s, &p.cytosol_m]
    }

    fn decode(header: &FrameHeader, payload: &[f64]) -> Result<Self, LayoutError> {
        let (nv, np) = (header.cell.vertices as usize, header.cell.particles as usize);
        let [positions_m, area_strain, relative_speed_m_s, cytosol_m] =
            split(header, Self::KIND, payload, CellPayload::lens(nv, np), || format!("5 x {nv} vertices + 3 x {np} particles"))?;
        Ok(CellState {
            scalars: header.cell,
            stretch: (header.source() == Some(FrameSource::Stretch)).then_some(header.stretch),
            payload: CellPayload {
                positions_m: positions_m.to_vec(),
                area_strain: area_strain.to_vec(),
                relative_speed_m_s: relative_speed_m_s.to_vec(),
                cytosol_m: cytosol_m.to_vec(),
            },
        })
    }
}

/// The payload of a fluid state frame: the flow window, a lattice of `dims` points from
/// [`FluidFrame::origin_m`] at [`FluidFrame::spacing_m`] (cell centres around the cell).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FlowWindowPayload {
    /// The velocity at the window's points (`3 dims[0] dims[1] dims[2]`, `u v w` per
    /// point, x fastest, m/s); empty when the dims are 0 (the last frame of a run that
    /// did not complete: its field may not be finite).
    pub velocity_m_s: Vec<f64>,
}

/// A fluid state frame ([`FrameKind::FluidState`]): the plasma at a recorded step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FluidState {
    /// The scalars ([`FrameHeader::fluid`]); `dims` sizes the payload.
    pub scalars: FluidFrame,
    /// The flow window.
    pub payload: FlowWindowPayload,
}

impl FrameLayout for FluidState {
    const KIND: FrameKind = FrameKind::FluidState;

    fn encode<'a>(&'a self, header: &mut FrameHeader, _scratch: &'a mut Vec<f64>) -> Vec<&'a [f64]> {
        debug_assert_eq!(self.payload.velocity_m_s.len(), 3 * self.scalars.dims.iter().product::<u64>() as usize, "the flow window does not match its dims");
        header.fluid = self.scalars;
        vec![&self.payload.velocity_m_s]
    }

    fn decode(header: &FrameHeader, payload: &[f64]) -> Result<Self, LayoutError> {
        let dims = header.fluid.dims;
        let points = dims.iter().product::<u64>() as usize;
        let [velocity] = split(header, Self::KIND, payload, [3 * points], || format!("3 x {} x {} x {} points", dims[0], dims[1], dims[2]))?;
        Ok(FluidState { scalars: header.fluid, payload: FlowWindowPayload { velocity_m_s: velocity.to_vec() } })
    }
}

/// A topology frame ([`FrameKind::Topology`]): the membrane's triangles and its marked
/// vertices, published once, before the first state, by the cell participant. The
/// payload is the triangles' vertex indices as `f64` (exact), three per triangle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Topology {
    /// Membrane vertices Nv.
    pub vertices: u64,
    /// The two vertices the recording marks (the tank-treading markers).
    pub marked_vertices: [u64; 2],
    /// The triangles (vertex indices below `vertices`).
    pub triangles: Vec<[u32; 3]>,
}

impl Topology {
    /// The topology of a mesh of `vertices` vertices and `triangles`, marking `marked`.
    pub fn new(vertices: usize, marked: [usize; 2], triangles: &[[usize; 3]]) -> Topology {
        Topology { vertices: vertices as u64, marked_vertices: marked.map(|v| v as u64), triangles: triangles.iter().map(|t| t.map(|i| i as u32)).collect() }
    }

    /// Values of its payload.
    pub fn payload_len(&self) -> usize {
        3 * self.triangles.len()
    }
}

impl FrameLayout for Topology {
    const KIND: FrameKind = FrameKind::Topology;

    fn encode<'a>(&'a self, header: &mut FrameHeader, scratch: &'a mut Vec<f64>) -> Vec<&'a [f64]> {
        header.topology = TopologyFrame { vertices: self.vertices, triangles: self.triangles.len() as u64, marked_vertices: self.marked_vertices };
        scratch.extend(self.triangles.iter().flatten().map(|&i| f64::from(i)));
        vec![scratch]
    }

    fn decode(header: &FrameHeader, payload: &[f64]) -> Result<Self, LayoutError> {
        let t = header.topology;
        let [indices] = split(header, Self::KIND, payload, [3 * t.triangles as usize], || format!("3 x {} triangles", t.triangles))?;
        let stream = header.source_name();
        let index = |position: usize, value: f64| {
            if value >= 0.0 && value < t.vertices as f64 && value.fract() == 0.0 {
                Ok(value as u32)
            } else {
                Err(LayoutError::BadIndex { stream, frame: header.frame, position, value, vertices: t.vertices })
            }
        };
        let mut triangles = Vec::with_capacity(indices.len() / 3);
        for (i, tri) in indices.chunks_exact(3).enumerate() {
            triangles.push([index(3 * i, tri[0])?, index(3 * i + 1, tri[1])?, index(3 * i + 2, tri[2])?]);
        }
        Ok(Topology { vertices: t.vertices, marked_vertices: t.marked_vertices, triangles })
    }
}

/// How much an [`Event`] matters (rerun's text-log levels).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum EventLevel {
    /// Information: a phase change, a stream's normal end.
    #[default]
    Info,
    /// A warning: a drift past its warning level, lost frames.
    Warn,
    /// An error: a run stopped by a check or a failure.
    Error,
}

impl EventLevel {
    /// Every level.
    pub const ALL: [EventLevel; 3] = [EventLevel::Info, EventLevel::Warn, EventLevel::Error];

    /// The level's word (`INFO`, `WARN`, `ERROR`: rerun's).
    pub fn as_str(self) -> &'static str {
        match self {
            EventLevel::Info => "INFO",
            EventLevel::Warn => "WARN",
            EventLevel::Error => "ERROR",
        }
    }

    /// The wire code (0 is never valid).
    pub fn code(self) -> u32 {
        match self {
            EventLevel::Info => 1,
            EventLevel::Warn => 2,
            EventLevel::Error => 3,
        }
    }

    /// The level of a wire code.
    pub fn from_code(code: u32) -> Option<EventLevel> {
        EventLevel::ALL.into_iter().find(|l| l.code() == code)
    }
}

/// An event frame ([`FrameKind::Event`]): a text at the frame's step and time, e.g. the
/// fluid's change of inflow phase. No payload.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Event {
    /// How much it matters.
    pub level: EventLevel,
    /// The text (cut to [`TEXT_CAPACITY`] bytes on the wire).
    pub text: String,
}

impl FrameLayout for Event {
    const KIND: FrameKind = FrameKind::Event;

    fn encode<'a>(&'a self, header: &mut FrameHeader, _scratch: &'a mut Vec<f64>) -> Vec<&'a [f64]> {
        header.event = EventFrame { level: self.level.code() };
        header.set_text(&self.text);
        Vec::new()
    }

    fn decode(header: &FrameHeader, payload: &[f64]) -> Result<Self, LayoutError> {
        let stream = header.source_name();
        split(header, Self::KIND, payload, [], || "no payload".into())?;
        let level = EventLevel::from_code(header.event.level).ok_or(LayoutError::UnknownLevel { stream, frame: header.frame, code: header.event.level })?;
        Ok(Event { level, text: header.text() })
    }
}

/// A received frame read as its kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Frame {
    /// [`FrameKind::CellState`].
    Cell(CellState),
    /// [`FrameKind::FluidState`].
    Fluid(FluidState),
    /// [`FrameKind::Topology`].
    Topology(Topology),
    /// [`FrameKind::Event`].
    Event(Event),
}

impl Frame {
    /// Reads a frame by its header's kind, checking that its stream carries that kind and
    /// that the payload fits the kind's layout.
    pub fn decode(header: &FrameHeader, payload: &[f64]) -> Result<Frame, LayoutError> {
        let source = header.source().ok_or(LayoutError::UnknownSource { frame: header.frame, code: header.source })?;
        let stream = source.name();
        let kind = header.kind().ok_or(LayoutError::UnknownKind { stream, frame: header.frame, code: header.kind })?;
        if !kind.sources().contains(&source) {
            return Err(LayoutError::WrongStream { stream, frame: header.frame, kind });
        }
        Ok(match kind {
            FrameKind::CellState => Frame::Cell(CellState::decode(header, payload)?),
            FrameKind::FluidState => Frame::Fluid(FluidState::decode(header, payload)?),
            FrameKind::Topology => Frame::Topology(Topology::decode(header, payload)?),
            FrameKind::Event => Frame::Event(Event::decode(header, payload)?),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What a publisher puts on the wire for `frame` on `source`: its header and payload.
    fn wire<L: FrameLayout>(source: FrameSource, frame: &L) -> (FrameHeader, Vec<f64>) {
        let mut h = FrameHeader::new(source, L::KIND, 7, 1e-3);
        let mut scratch = Vec::new();
        let payload = frame.encode(&mut h, &mut scratch).concat();
        (h, payload)
    }

    #[test]
    fn text_is_cut_at_a_character_boundary() {
        let mut h = FrameHeader::new(FrameSource::Fluid, FrameKind::FluidState, 3, 1e-3);
        h.set_text("forward");
        assert_eq!(h.text(), "forward");
        let long = "é".repeat(200);
        h.set_text(&long);
        assert_eq!(h.text().len(), 256);
        assert!(h.text().chars().all(|c| c == 'é'));
        assert_eq!(h.source(), Some(FrameSource::Fluid));
    }

    #[test]
    fn codes_round_trip() {
        for s in FrameSource::ALL {
            assert_eq!(FrameSource::from_code(s.code()), Some(s));
        }
        for k in FrameKind::ALL {
            assert_eq!(FrameKind::from_code(k.code()), Some(k));
        }
        for l in EventLevel::ALL {
            assert_eq!(EventLevel::from_code(l.code()), Some(l));
        }
        assert_eq!((FrameSource::from_code(0), FrameKind::from_code(0), EventLevel::from_code(0)), (None, None, None));
    }

    #[test]
    fn every_kind_reads_back_what_was_written() {
        let cell = CellState {
            scalars: CellFrame { vertices: 2, particles: 1, centroid_m: [1.0, 2.0, 3.0], ..Default::default() },
            stretch: Some(StretchFrame { level: 1, levels: 3, force_n: 1e-12, ..Default::default() }),
            payload: CellPayload {
                positions_m: (0..6).map(f64::from).collect(),
                area_strain: vec![0.1, -0.1],
                relative_speed_m_s: vec![1.0, 2.0],
                cytosol_m: vec![7.0, 8.0, 9.0],
            },
        };
        let (h, p) = wire(FrameSource::Stretch, &cell);
        assert_eq!(p.len(), CellPayload::len(2, 1));
        assert_eq!(Frame::decode(&h, &p), Ok(Frame::Cell(cell.clone())));
        // On the cell stream the same frame has no stretch scalars.
        let (h, p) = wire(FrameSource::Cell, &CellState { stretch: None, ..cell });
        assert!(matches!(Frame::decode(&h, &p), Ok(Frame::Cell(CellState { stretch: None, .. }))));

        let fluid = FluidState { scalars: FluidFrame { dims: [2, 1, 1], ..Default::default() }, payload: FlowWindowPayload { velocity_m_s: vec![1.0; 6] } };
        let (h, p) = wire(FrameSource::Fluid, &fluid);
        assert_eq!(Frame::decode(&h, &p), Ok(Frame::Fluid(fluid)));

        let topology = Topology::new(4, [0, 2], &[[0, 1, 2], [0, 2, 3]]);
        let (h, p) = wire(FrameSource::Cell, &topology);
        assert_eq!(p, vec![0.0, 1.0, 2.0, 0.0, 2.0, 3.0]);
        assert_eq!(Frame::decode(&h, &p), Ok(Frame::Topology(topology)));

        let event = Event { level: EventLevel::Warn, text: "inflow phase: ramp".into() };
        let (h, p) = wire(FrameSource::Fluid, &event);
        assert_eq!(Frame::decode(&h, &p), Ok(Frame::Event(event)));
    }

    #[test]
    fn a_frame_that_does_not_fit_its_layout_is_named() {
        let cell = CellState { scalars: CellFrame { vertices: 2, ..Default::default() }, stretch: None, payload: CellPayload::default() };
        let mut h = FrameHeader::new(FrameSource::Cell, FrameKind::CellState, 0, 0.0);
        h.cell = cell.scalars;
        h.frame = 4;
        let e = Frame::decode(&h, &[0.0; 9]).unwrap_err();
        assert_eq!(e.to_string(), "cell frame 4 (cell state): the payload has 9 values, its layout 10 (5 x 2 vertices + 3 x 0 particles)");
        // A fluid state on the cell stream.
        h.kind = FrameKind::FluidState.code();
        assert!(matches!(Frame::decode(&h, &[]), Err(LayoutError::WrongStream { kind: FrameKind::FluidState, .. })));
        h.kind = 99;
        assert!(matches!(Frame::decode(&h, &[]), Err(LayoutError::UnknownKind { code: 99, .. })));
        // A triangle index past the vertices.
        let (mut h, mut p) = wire(FrameSource::Cell, &Topology::new(3, [0, 1], &[[0, 1, 2]]));
        p[2] = 3.0;
        h.frame = 0;
        let e = Frame::decode(&h, &p).unwrap_err();
        assert!(e.to_string().contains("triangle index 3 at position 2 is not one of the 3 vertices"), "{e}");
    }
}
