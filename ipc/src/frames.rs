//! The recorder feed: frames that the solvers publish at the recording cadence and the
//! recorder participant (`rbc-recorder`) subscribes to, over iceoryx2, in the run's
//! iceoryx2 domain (the same per-run [`RunNames`] config as the coupling).
//!
//! One publish–subscribe service per source, `rbc/<run-id>/frames/<source>`, with
//! [`FrameHeader`] as user header and an `f64` payload whose layout the header's
//! [`FrameSource`] fixes (SI units throughout):
//!
//! * [`FrameSource::Cell`] (coupled and free-cell runs) and [`FrameSource::Stretch`]
//!   (one frame per force level of the stretching test): the membrane block — positions
//!   (`3 Nv`, `x0 y0 z0 x1 …`, m), local area strain (`Nv`, A/A0 − 1 of each vertex's
//!   ring), speed relative to the centroid's velocity (`Nv`, m/s) — then, for a cell
//!   with a DPD cytosol, the particles' positions (`3 Np`, m).
//! * [`FrameSource::Fluid`]: the velocity at the points of the flow window
//!   (`3 dims[0] dims[1] dims[2]`, `u v w` per point, x fastest, m/s), a lattice of cell
//!   centres around the cell ([`fluid_proc::window::FlowWindow`]).
//!
//! **The solvers never wait for the recorder.** The service keeps safe overflow on: when
//! the recorder falls behind, its oldest queued frame is overwritten; a frame that finds
//! no free sample or no subscriber is dropped. Each side counts what it lost — the
//! publisher its drops ([`FrameStats`]), the subscriber the gaps in [`FrameHeader::frame`]
//! — and both counts reach `summary.json`. The solvers wait for the recorder at two
//! moments only, both bounded and outside the steps: at start-up, until the recorder's
//! subscriber exists ([`RECORDER_JOIN_TIMEOUT`]; iceoryx2 drops samples sent before the
//! receiver connected), and after the last frame, until the recorder has taken it
//! ([`FINAL_DRAIN_TIMEOUT`]; iceoryx2 discards a departed publisher's queued samples).

use std::time::{Duration, Instant};

use iceoryx2::config::Config;
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe as pubsub_factory;

use crate::protocol::{encode_run_id, RunIdBytes};
use crate::transport::{shm, RunNames, DEFAULT_ROOT_BASE};

/// Version of the frame layout; a change of [`FrameHeader`] or a payload layout bumps it
/// (it is part of the services' names, so mismatched processes never meet).
pub const FRAMES_VERSION: u32 = 1;

/// Bytes of [`FrameHeader::text`] (UTF-8, zero padded; longer texts are cut at a
/// character boundary).
pub const TEXT_CAPACITY: usize = 256;

/// Frames the recorder's queue holds per source before the oldest is overwritten.
pub const FRAME_QUEUE: usize = 32;

/// How long a publisher waits at start-up for the recorder to subscribe.
/// The recorder subscribes before it does anything else (well under a second); a
/// recorder that failed to start costs each solver this wait once.
pub const RECORDER_JOIN_TIMEOUT: Duration = Duration::from_secs(10);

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

/// Scalars of a cell frame.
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

/// Scalars of a fluid frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct FluidFrame {
    /// Lattice points of the flow window per axis.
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

/// Scalars of a stretching-test frame (its cell scalars, Nv among them, are in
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

/// The user header of every frame.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("rbc.frames.FrameHeader.v1")]
pub struct FrameHeader {
    /// [`FRAMES_VERSION`].
    pub version: u32,
    /// [`FrameSource::code`].
    pub source: u32,
    /// The run ([`encode_run_id`]).
    pub run_id: RunIdBytes,
    /// Index of the frame in its stream, from 0 (set by [`FramePublisher::publish`]);
    /// a gap at the subscriber is a lost frame.
    pub frame: u64,
    /// Step of the solver (coupled step, cell step, or force level for the stretch).
    pub step: u64,
    /// Simulated time (s).
    pub time_s: f64,
    /// 1 on the last frame of the stream (the end of the run), else 0.
    pub last: u32,
    /// On the last frame: the run's exit code (0 ok, 1 failed, 3 unstable).
    pub status: u32,
    /// Cell scalars (the cell and the stretching test; zero for the fluid).
    pub cell: CellFrame,
    /// Fluid scalars (zero for other sources).
    pub fluid: FluidFrame,
    /// Stretch scalars (zero for other sources).
    pub stretch: StretchFrame,
    /// On the last frame, the run's end message (empty otherwise).
    pub text: [u8; TEXT_CAPACITY],
}

impl Default for FrameHeader {
    fn default() -> Self {
        FrameHeader {
            version: FRAMES_VERSION,
            source: 0,
            run_id: [0; crate::protocol::RUN_ID_CAPACITY],
            frame: 0,
            step: 0,
            time_s: 0.0,
            last: 0,
            status: 0,
            cell: CellFrame::default(),
            fluid: FluidFrame::default(),
            stretch: StretchFrame::default(),
            text: [0; TEXT_CAPACITY],
        }
    }
}

impl FrameHeader {
    /// A header of `source` at `step`, `time_s`.
    pub fn new(source: FrameSource, step: u64, time_s: f64) -> Self {
        FrameHeader { source: source.code(), step, time_s, ..Default::default() }
    }

    /// The source, `None` for an invalid code.
    pub fn source(&self) -> Option<FrameSource> {
        FrameSource::from_code(self.source)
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

/// What a publisher did with its frames.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct FrameStats {
    /// Frames handed to the recorder's queue.
    pub published: u64,
    /// Frames dropped at the publisher: no free sample, or no recorder connected.
    pub dropped: u64,
    /// Milliseconds spent at start-up waiting for the recorder to subscribe.
    pub join_wait_ms: u64,
}

type FramePort = pubsub_factory::PortFactory<shm::Service, [f64], FrameHeader>;

fn service_name(names: &RunNames, source: FrameSource) -> String {
    names.service(&format!("frames/v{FRAMES_VERSION}/{}", source.name()))
}

/// Opens (or creates) the frame service of `source`; both sides use these settings.
fn open_service(node: &Node<shm::Service>, names: &RunNames, source: FrameSource) -> Result<FramePort, String> {
    let name = service_name(names, source);
    let sn = ServiceName::new(&name).map_err(|e| format!("service name `{name}`: {e:?}"))?;
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let r = node
            .service_builder(&sn)
            .publish_subscribe::<[f64]>()
            .user_header::<FrameHeader>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(FRAME_QUEUE)
            .subscriber_max_borrowed_samples(1)
            .history_size(0)
            .max_publishers(1)
            .max_subscribers(1)
            .max_nodes(2)
            .open_or_create();
        match r {
            Ok(s) => return Ok(s),
            // Both sides may race to create it: retry briefly.
            Err(_) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(2)),
            Err(e) => return Err(format!("cannot open the frame service `{name}`: {e:?}")),
        }
    }
}

fn frames_node(names: &RunNames, config: &Config, who: &str) -> Result<Node<shm::Service>, String> {
    crate::transport::init_logging();
    let name = NodeName::new(who).map_err(|e| format!("node name `{who}`: {e:?}"))?;
    NodeBuilder::new()
        .name(&name)
        .config(config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<shm::Service>()
        .map_err(|e| format!("run {}: cannot create the iceoryx2 node `{who}`: {e:?}", names.run_id))
}

/// The solver side of one frame stream.
pub struct FramePublisher {
    source: FrameSource,
    names: RunNames,
    config: Config,
    run_id: RunIdBytes,
    publisher: Option<Publisher<shm::Service, [f64], FrameHeader>>,
    service: Option<FramePort>,
    node: Option<Node<shm::Service>>,
    max_len: usize,
    next_frame: u64,
    /// What happened to the frames so far.
    pub stats: FrameStats,
}

impl FramePublisher {
    /// Opens the stream of `source` in run `run_id` for payloads of at most `max_len`
    /// values and waits up to `join_timeout` for the recorder's subscriber (a recorder
    /// that never comes costs that wait once; its frames are then counted as dropped).
    pub fn open(run_id: &str, source: FrameSource, max_len: usize, join_timeout: Duration) -> Result<FramePublisher, String> {
        let names = RunNames::new(run_id, std::path::Path::new(DEFAULT_ROOT_BASE)).map_err(|e| e.to_string())?;
        let config = names.config().map_err(|e| e.to_string())?;
        let node = frames_node(&names, &config, &format!("rbc-frames-{}", source.name()))?;
        let service = open_service(&node, &names, source)?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(max_len.max(1))
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| format!("run {run_id}: cannot create the {} frame publisher: {e:?}", source.name()))?;
        let start = Instant::now();
        while service.dynamic_config().number_of_subscribers() == 0 && start.elapsed() < join_timeout {
            std::thread::sleep(Duration::from_millis(2));
        }
        let _ = publisher.update_connections();
        let stats = FrameStats { join_wait_ms: start.elapsed().as_millis() as u64, ..Default::default() };
        Ok(FramePublisher {
            source,
            names,
            config,
            run_id: encode_run_id(run_id),
            publisher: Some(publisher),
            service: Some(service),
            node: Some(node),
            max_len,
            next_frame: 0,
            stats,
        })
    }

    /// Publishes one frame (its `frame`, `source`, `run_id` and `version` are set here).
    /// Never blocks and never fails the run: a frame that cannot be sent is counted in
    /// [`FrameStats::dropped`].
    ///
    /// # Panics
    /// If `payload` is longer than the `max_len` given to [`FramePublisher::open`] (a
    /// programming error: the payload sizes are fixed per run).
    pub fn publish(&mut self, mut header: FrameHeader, payload: &[f64]) {
        assert!(payload.len() <= self.max_len, "frame payload of {} values exceeds the stream's {}", payload.len(), self.max_len);
        header.version = FRAMES_VERSION;
        header.source = self.source.code();
        header.run_id = self.run_id;
        header.frame = self.next_frame;
        self.next_frame += 1;
        let Some(publisher) = &self.publisher else { return };
        let sent = publisher.loan_slice_uninit(payload.len()).ok().and_then(|mut sample| {
            *sample.user_header_mut() = header;
            sample.write_from_slice(payload).send().ok()
        });
        match sent {
            Some(n) if n >= 1 => self.stats.published += 1,
            _ => self.stats.dropped += 1,
        }
    }
}

impl FramePublisher {
    /// Waits, bounded by [`FINAL_DRAIN_TIMEOUT`], until the recorder has let go of its
    /// subscription (it does once it holds every stream's last frame) or is no longer
    /// alive. iceoryx2 discards the queued samples of a publisher that goes away, so a
    /// stream closed at once would lose the frames the recorder had not read yet.
    fn linger(&self) {
        let Some(service) = &self.service else { return };
        let deadline = Instant::now() + FINAL_DRAIN_TIMEOUT;
        let mut next_liveness = Instant::now();
        while service.dynamic_config().number_of_subscribers() > 0 && Instant::now() < deadline {
            if Instant::now() >= next_liveness {
                next_liveness = Instant::now() + Duration::from_millis(100);
                let mut recorder_alive = false;
                let _ = Node::<shm::Service>::list(&self.config, |state| {
                    if let NodeState::Alive(view) = &state {
                        if view.details().as_ref().is_some_and(|d| *d.name() == RECORDER_NODE) {
                            recorder_alive = true;
                        }
                    }
                    CallbackProgression::Continue
                });
                if !recorder_alive {
                    return;
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// Longest wait of a finished solver for the recorder to take its last frames.
pub const FINAL_DRAIN_TIMEOUT: Duration = Duration::from_secs(30);

/// The recorder's iceoryx2 node name.
const RECORDER_NODE: &str = "rbc-recorder";

impl Drop for FramePublisher {
    fn drop(&mut self) {
        self.linger();
        self.publisher = None;
        self.service = None;
        self.node = None;
        crate::transport::cleanup_run::<shm::Service>(&self.config, &self.names);
    }
}

/// One frame as the recorder receives it (the payload is copied out of shared memory).
#[derive(Debug, Clone)]
pub struct ReceivedFrame {
    /// The header.
    pub header: FrameHeader,
    /// The payload (layout by source, module docs).
    pub payload: Vec<f64>,
}

/// What the recorder knows of one stream.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct StreamStats {
    /// Frames received.
    pub received: u64,
    /// Frames missing between those received (overwritten in the queue, or dropped at
    /// the publisher), counted from the gaps in [`FrameHeader::frame`].
    pub lost: u64,
    /// True once the stream's last frame arrived.
    pub ended: bool,
}

struct Stream {
    source: FrameSource,
    subscriber: Subscriber<shm::Service, [f64], FrameHeader>,
    service: FramePort,
    stats: StreamStats,
    next_expected: u64,
    seen_publisher: bool,
}

/// The recorder side: one subscriber per expected source.
pub struct FrameSubscriber {
    names: RunNames,
    config: Config,
    streams: Vec<Stream>,
    node: Option<Node<shm::Service>>,
    opened: Instant,
    last_liveness: Instant,
}

/// How long the recorder waits for a publisher that never appears before it gives up on
/// the stream (a solver that failed before it opened its stream).
pub const PUBLISHER_JOIN_TIMEOUT: Duration = Duration::from_secs(120);

impl FrameSubscriber {
    /// Subscribes to the streams of `sources` in run `run_id`.
    pub fn open(run_id: &str, sources: &[FrameSource]) -> Result<FrameSubscriber, String> {
        let names = RunNames::new(run_id, std::path::Path::new(DEFAULT_ROOT_BASE)).map_err(|e| e.to_string())?;
        let config = names.config().map_err(|e| e.to_string())?;
        let node = frames_node(&names, &config, RECORDER_NODE)?;
        let mut streams = Vec::new();
        for &source in sources {
            let service = open_service(&node, &names, source)?;
            let subscriber = service
                .subscriber_builder()
                .buffer_size(FRAME_QUEUE)
                .create()
                .map_err(|e| format!("run {run_id}: cannot subscribe to the {} frames: {e:?}", source.name()))?;
            streams.push(Stream { source, subscriber, service, stats: StreamStats::default(), next_expected: 0, seen_publisher: false });
        }
        let now = Instant::now();
        Ok(FrameSubscriber { names, config, streams, node: Some(node), opened: now, last_liveness: now })
    }

    /// Takes every queued frame of every stream, oldest first per stream, and hands each
    /// to `on_frame`; returns how many there were. Counts the gaps as lost frames.
    pub fn drain(&mut self, mut on_frame: impl FnMut(ReceivedFrame)) -> Result<usize, String> {
        let mut n = 0;
        for s in &mut self.streams {
            loop {
                let sample = s.subscriber.receive().map_err(|e| format!("receiving {} frames: {e:?}", s.source.name()))?;
                let Some(sample) = sample else { break };
                let header = *sample.user_header();
                let payload = sample.payload().to_vec();
                drop(sample);
                s.seen_publisher = true;
                s.stats.lost += header.frame.saturating_sub(s.next_expected);
                s.next_expected = header.frame + 1;
                s.stats.received += 1;
                if header.last != 0 {
                    s.stats.ended = true;
                }
                n += 1;
                on_frame(ReceivedFrame { header, payload });
            }
        }
        Ok(n)
    }

    /// True when no more frames can come: every stream has ended, or its publisher has
    /// gone (exited, or died and was cleaned up here), or never came within
    /// [`PUBLISHER_JOIN_TIMEOUT`]. Checks the nodes' liveness at most every 100 ms.
    pub fn finished(&mut self) -> bool {
        let check = self.last_liveness.elapsed() > Duration::from_millis(100);
        if check {
            self.last_liveness = Instant::now();
            let _ = Node::<shm::Service>::list(&self.config, |state| {
                if let NodeState::Dead(view) = state {
                    let _ = view.try_remove_stale_resources();
                }
                CallbackProgression::Continue
            });
        }
        let opened = self.opened;
        self.streams.iter_mut().all(|s| {
            if s.stats.ended {
                return true;
            }
            let publishers = s.service.dynamic_config().number_of_publishers();
            if publishers > 0 {
                s.seen_publisher = true;
                return false;
            }
            // No publisher: gone (after one was seen) or never came.
            let has_data = s.subscriber.has_samples().unwrap_or(false);
            !has_data && (s.seen_publisher || opened.elapsed() > PUBLISHER_JOIN_TIMEOUT)
        })
    }

    /// Per-source counts, in the order of the sources given to [`FrameSubscriber::open`].
    pub fn stats(&self) -> Vec<(FrameSource, StreamStats)> {
        self.streams.iter().map(|s| (s.source, s.stats)).collect()
    }
}

impl Drop for FrameSubscriber {
    fn drop(&mut self) {
        self.streams.clear();
        self.node = None;
        crate::transport::cleanup_run::<shm::Service>(&self.config, &self.names);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_cut_at_a_character_boundary() {
        let mut h = FrameHeader::new(FrameSource::Fluid, 3, 1e-3);
        h.set_text("forward");
        assert_eq!(h.text(), "forward");
        let long = "é".repeat(200);
        h.set_text(&long);
        assert_eq!(h.text().len(), 256);
        assert!(h.text().chars().all(|c| c == 'é'));
        assert_eq!(h.source(), Some(FrameSource::Fluid));
    }

    #[test]
    fn sources_round_trip() {
        for s in FrameSource::ALL {
            assert_eq!(FrameSource::from_code(s.code()), Some(s));
        }
        assert_eq!(FrameSource::from_code(0), None);
    }
}
