//! The recorder feed: frames that the solvers publish at the recording cadence and the
//! recorder participant (`rbc-recorder`) subscribes to, over iceoryx2, in the run's
//! iceoryx2 domain (the same per-run [`RunNames`] config as the coupling).
//!
//! One publish–subscribe service per source ([`FrameSource`]),
//! `rbc/<run-id>/frames/v<FRAMES_VERSION>/<source>`, with [`FrameHeader`] as user header
//! and an `f64` payload (SI units throughout). What a frame holds is its
//! [`FrameKind`]; each kind has one layout type, defined in this module and used by both
//! sides: the producers (`participants::feed`) publish it with
//! [`FramePublisher::publish`], the recorder receives it read back as a [`Frame`]
//! ([`FrameSubscriber::drain`]). The kinds:
//!
//! * [`CellState`] on the cell stream (coupled and free-cell runs) and the stretch stream
//!   (one per force level of the stretching test): the cell's scalars ([`CellFrame`],
//!   and [`StretchFrame`] for the stretch) and the [`CellPayload`] — positions
//!   (`3 Nv`, m), local area strain (`Nv`), speed relative to the vertices' mean velocity
//!   (`Nv`, m/s), the DPD cytosol's positions (`3 Np`, m);
//! * [`FluidState`] on the fluid stream: the plasma's scalars ([`FluidFrame`]) and the
//!   velocity at the points of the flow window around the cell ([`FlowWindowPayload`]);
//! * [`Topology`], first on a cell or stretch stream: the membrane's triangles and the
//!   two marked vertices (what the recorder draws the mesh with);
//! * [`Event`] on any stream: a text at a step, e.g. the fluid's change of inflow phase
//!   (published at the step it happens, between the fluid's state frames).
//!
//! States are the cadence (the last one ends the stream, with the run's status); the
//! topology and the events are "info" frames, numbered apart ([`FrameHeader::frame`]).
//!
//! **The solvers never wait for the recorder.** The service keeps safe overflow on: when
//! the recorder falls behind, its oldest queued frame is overwritten; a frame that finds
//! no free sample or no subscriber is dropped. Each side counts what it lost — the
//! publisher its drops ([`FrameStats`]), the subscriber the gaps in [`FrameHeader::frame`]
//! ([`StreamStats`], [`ReceivedFrame::lost_before`]) — and both counts reach
//! `summary.json`. The solvers wait for the recorder at two moments only, both bounded
//! and outside the steps: at start-up, until the recorder's subscriber exists
//! ([`RECORDER_JOIN_TIMEOUT`]; iceoryx2 drops samples sent before the receiver
//! connected), and after the last frame, until the recorder has taken it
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
use crate::transport::{shm, RunNames, TransportError, DEFAULT_ROOT_BASE};

mod layout;

pub use layout::*;

/// Frames the recorder's queue holds per source before the oldest is overwritten.
pub const FRAME_QUEUE: usize = 32;

/// How long a publisher waits at start-up for the recorder to subscribe.
/// The recorder subscribes before it does anything else (well under a second); a
/// recorder that failed to start costs each solver this wait once.
pub const RECORDER_JOIN_TIMEOUT: Duration = Duration::from_secs(10);

/// Why a frame stream cannot be opened or read. Each names the run, the stream or the
/// iceoryx2 object concerned, and iceoryx2's error.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    /// The run id cannot name the run's files and services, or its iceoryx2
    /// configuration cannot be built.
    #[error("frame streams: {0}")]
    RunId(#[from] TransportError),
    /// A name iceoryx2 refuses (a node's or a service's).
    #[error("run {run_id}: the iceoryx2 name `{name}` is invalid: {detail}")]
    Name {
        /// The run.
        run_id: String,
        /// The name.
        name: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// The frames' iceoryx2 node cannot be created.
    #[error("run {run_id}: cannot create the iceoryx2 node `{node}`: {detail}")]
    Node {
        /// The run.
        run_id: String,
        /// The node's name.
        node: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A stream's service cannot be opened or created (within 5 s of retries).
    #[error("run {run_id}: cannot open the frame service `{service}`: {detail}")]
    Service {
        /// The run.
        run_id: String,
        /// The service's name.
        service: String,
        /// iceoryx2's error.
        detail: String,
    },
    /// A stream's publisher or subscriber cannot be created.
    #[error("run {run_id}: cannot create the {stream} frame {port}: {detail}")]
    Port {
        /// The run.
        run_id: String,
        /// The stream.
        stream: FrameSource,
        /// `publisher` or `subscriber`.
        port: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
    /// Receiving from a stream failed.
    #[error("run {run_id}: receiving {stream} frames: {detail}")]
    Receive {
        /// The run.
        run_id: String,
        /// The stream.
        stream: FrameSource,
        /// iceoryx2's error.
        detail: String,
    },
}

/// When a frame is: its step, its simulated time and, on a stream's last frame, how the
/// run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamp<'a> {
    /// The solver's step.
    pub step: u64,
    /// Simulated time (s).
    pub time_s: f64,
    /// `Some` on the stream's last frame (a state).
    pub end: Option<End<'a>>,
}

impl Stamp<'_> {
    /// A frame at `step`, `time_s` that is not the last.
    pub fn at(step: u64, time_s: f64) -> Stamp<'static> {
        Stamp { step, time_s, end: None }
    }
}

/// How a run ended, carried by its streams' last frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct End<'a> {
    /// The run's status.
    pub status: scene::Status,
    /// The run's end message.
    pub message: &'a str,
}

/// What a publisher did with its frames.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct FrameStats {
    /// State frames (the cadence) handed to the recorder's queue.
    pub published: u64,
    /// State frames dropped at the publisher: no free sample, or no recorder connected.
    pub dropped: u64,
    /// Info frames (topology, events) handed to the recorder's queue.
    pub info_published: u64,
    /// Info frames dropped at the publisher.
    pub info_dropped: u64,
    /// Milliseconds spent at start-up waiting for the recorder to subscribe.
    pub join_wait_ms: u64,
}

type FramePort = pubsub_factory::PortFactory<shm::Service, [f64], FrameHeader>;

fn service_name(names: &RunNames, source: FrameSource) -> String {
    names.service(&format!("frames/v{FRAMES_VERSION}/{}", source.name()))
}

/// The run's iceoryx2 names and configuration.
fn run_config(run_id: &str) -> Result<(RunNames, Config), FrameError> {
    let names = RunNames::new(run_id, std::path::Path::new(DEFAULT_ROOT_BASE))?;
    let config = names.config()?;
    Ok((names, config))
}

/// Opens (or creates) the frame service of `source`; both sides use these settings.
fn open_service(node: &Node<shm::Service>, names: &RunNames, source: FrameSource) -> Result<FramePort, FrameError> {
    let name = service_name(names, source);
    let run_id = || names.run_id.clone();
    let sn = ServiceName::new(&name).map_err(|e| FrameError::Name { run_id: run_id(), name: name.clone(), detail: format!("{e:?}") })?;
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
            Err(e) => return Err(FrameError::Service { run_id: run_id(), service: name, detail: format!("{e:?}") }),
        }
    }
}

fn frames_node(names: &RunNames, config: &Config, who: &str) -> Result<Node<shm::Service>, FrameError> {
    crate::transport::init_logging();
    let name = NodeName::new(who).map_err(|e| FrameError::Name { run_id: names.run_id.clone(), name: who.into(), detail: format!("{e:?}") })?;
    NodeBuilder::new().name(&name).config(config).signal_handling_mode(SignalHandlingMode::Disabled).create::<shm::Service>().map_err(|e| FrameError::Node {
        run_id: names.run_id.clone(),
        node: who.into(),
        detail: format!("{e:?}"),
    })
}

/// Index 0 for the states, 1 for the info frames: the two numberings of a stream.
fn sequence(kind: FrameKind) -> usize {
    usize::from(!kind.is_state())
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
    /// The next frame's index, per numbering ([`sequence`]).
    next_frame: [u64; 2],
    /// Parts of payloads that are not kept as `f64` ([`FrameLayout::encode`]).
    scratch: Vec<f64>,
    /// What happened to the frames so far.
    pub stats: FrameStats,
}

impl FramePublisher {
    /// Opens the stream of `source` in run `run_id` for payloads of at most `max_len`
    /// values and waits up to `join_timeout` for the recorder's subscriber (a recorder
    /// that never comes costs that wait once; its frames are then counted as dropped).
    pub fn open(run_id: &str, source: FrameSource, max_len: usize, join_timeout: Duration) -> Result<FramePublisher, FrameError> {
        let (names, config) = run_config(run_id)?;
        let node = frames_node(&names, &config, &format!("rbc-frames-{}", source.name()))?;
        let service = open_service(&node, &names, source)?;
        let publisher = service
            .publisher_builder()
            .initial_max_slice_len(max_len.max(1))
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| FrameError::Port { run_id: run_id.into(), stream: source, port: "publisher", detail: format!("{e:?}") })?;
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
            next_frame: [0; 2],
            scratch: Vec::new(),
            stats,
        })
    }

    /// Publishes `frame` at `at` (the header's `version`, `source`, `kind`, `run_id` and
    /// `frame` are set here, the kind's scalars and payload by its [`FrameLayout`]).
    /// Never blocks and never fails the run: a frame that cannot be sent is counted in
    /// [`FrameStats`] as dropped.
    ///
    /// # Panics
    /// On a programming error: a payload longer than the `max_len` given to
    /// [`FramePublisher::open`] (the payload sizes are fixed per run), a kind this stream
    /// does not carry ([`FrameKind::sources`]), or an end on a frame that is not a state.
    pub fn publish<L: FrameLayout>(&mut self, at: Stamp<'_>, frame: &L) {
        let kind = L::KIND;
        assert!(kind.sources().contains(&self.source), "a {kind} frame cannot go on the {} stream", self.source);
        assert!(at.end.is_none() || kind.is_state(), "only a state frame ends a stream (a {kind} frame was given an end)");
        let mut header = FrameHeader::new(self.source, kind, at.step, at.time_s);
        header.run_id = self.run_id;
        self.scratch.clear();
        let parts = frame.encode(&mut header, &mut self.scratch);
        if let Some(end) = at.end {
            header.last = 1;
            header.status = end.status.exit_code() as u32;
            header.set_text(end.message);
        }
        let len: usize = parts.iter().map(|p| p.len()).sum();
        assert!(len <= self.max_len, "{kind} frame payload of {len} values exceeds the {} stream's {}", self.source, self.max_len);
        let seq = sequence(kind);
        header.frame = self.next_frame[seq];
        self.next_frame[seq] += 1;
        let sent = self.publisher.as_ref().and_then(|publisher| {
            let mut sample = publisher.loan_slice_uninit(len).ok()?;
            *sample.user_header_mut() = header;
            let sample = match parts.as_slice() {
                [one] => sample.write_from_slice(one),
                _ => sample.write_from_fn(Parts::new(&parts).reader()),
            };
            sample.send().ok()
        });
        let (published, dropped) =
            if kind.is_state() { (&mut self.stats.published, &mut self.stats.dropped) } else { (&mut self.stats.info_published, &mut self.stats.info_dropped) };
        match sent {
            Some(n) if n >= 1 => *published += 1,
            _ => *dropped += 1,
        }
    }
}

/// A payload given as consecutive parts, read by index.
struct Parts<'a> {
    parts: &'a [&'a [f64]],
    /// The part the last index fell in, and the index of its first value.
    part: usize,
    start: usize,
}

impl<'a> Parts<'a> {
    fn new(parts: &'a [&'a [f64]]) -> Self {
        Parts { parts, part: 0, start: 0 }
    }

    /// The value at index `i` (constant time for increasing indices, iceoryx2's order).
    fn reader(mut self) -> impl FnMut(usize) -> f64 + 'a {
        move |i| {
            if i < self.start {
                (self.part, self.start) = (0, 0);
            }
            while i - self.start >= self.parts[self.part].len() {
                self.start += self.parts[self.part].len();
                self.part += 1;
            }
            self.parts[self.part][i - self.start]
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

/// One frame as the recorder receives it (copied out of shared memory and read as its
/// kind).
#[derive(Debug, Clone)]
pub struct ReceivedFrame {
    /// The header.
    pub header: FrameHeader,
    /// The frame read as its kind, or why it cannot be.
    pub frame: Result<Frame, LayoutError>,
    /// The indices of this frame's numbering (states or info frames) that went missing
    /// right before it (empty when none did).
    pub lost_before: std::ops::Range<u64>,
}

/// What the recorder knows of one stream.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct StreamStats {
    /// State frames received.
    pub received: u64,
    /// State frames missing between those received (overwritten in the queue, or dropped
    /// at the publisher), counted from the gaps in [`FrameHeader::frame`].
    pub lost: u64,
    /// Info frames (topology, events) received.
    pub info_received: u64,
    /// Info frames missing between those received.
    pub info_lost: u64,
    /// True once the stream's last frame arrived.
    pub ended: bool,
}

struct Stream {
    source: FrameSource,
    subscriber: Subscriber<shm::Service, [f64], FrameHeader>,
    service: FramePort,
    stats: StreamStats,
    /// The next expected index, per numbering ([`sequence`]).
    next_expected: [u64; 2],
    seen_publisher: bool,
}

impl Stream {
    /// Counts a received header: the gap before it (returned) and what it ends.
    fn count(&mut self, header: &FrameHeader) -> std::ops::Range<u64> {
        let state = header.kind().is_none_or(FrameKind::is_state);
        let seq = usize::from(!state);
        let lost_before = self.next_expected[seq]..header.frame.max(self.next_expected[seq]);
        self.next_expected[seq] = header.frame + 1;
        let gap = lost_before.end - lost_before.start;
        if state {
            self.stats.received += 1;
            self.stats.lost += gap;
            if header.is_last() {
                self.stats.ended = true;
            }
        } else {
            self.stats.info_received += 1;
            self.stats.info_lost += gap;
        }
        lost_before
    }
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
    pub fn open(run_id: &str, sources: &[FrameSource]) -> Result<FrameSubscriber, FrameError> {
        let (names, config) = run_config(run_id)?;
        let node = frames_node(&names, &config, RECORDER_NODE)?;
        let mut streams = Vec::new();
        for &source in sources {
            let service = open_service(&node, &names, source)?;
            let subscriber = service.subscriber_builder().buffer_size(FRAME_QUEUE).create().map_err(|e| FrameError::Port {
                run_id: run_id.into(),
                stream: source,
                port: "subscriber",
                detail: format!("{e:?}"),
            })?;
            streams.push(Stream { source, subscriber, service, stats: StreamStats::default(), next_expected: [0; 2], seen_publisher: false });
        }
        let now = Instant::now();
        Ok(FrameSubscriber { names, config, streams, node: Some(node), opened: now, last_liveness: now })
    }

    /// Takes every queued frame of every stream, oldest first per stream, reads each as
    /// its kind and hands it to `on_frame`; returns how many there were. Counts the gaps
    /// as lost frames.
    pub fn drain(&mut self, mut on_frame: impl FnMut(ReceivedFrame)) -> Result<usize, FrameError> {
        let mut n = 0;
        for s in &mut self.streams {
            loop {
                let sample = s.subscriber.receive().map_err(|e| FrameError::Receive {
                    run_id: self.names.run_id.clone(),
                    stream: s.source,
                    detail: format!("{e:?}"),
                })?;
                let Some(sample) = sample else { break };
                let header = *sample.user_header();
                let frame = Frame::decode(&header, sample.payload());
                drop(sample);
                s.seen_publisher = true;
                let lost_before = s.count(&header);
                n += 1;
                on_frame(ReceivedFrame { header, frame, lost_before });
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
    fn parts_are_read_in_order_and_out_of_order() {
        let (a, b, c) = ([1.0, 2.0], [], [3.0, 4.0, 5.0]);
        let parts: [&[f64]; 3] = [&a, &b, &c];
        let mut read = Parts::new(&parts).reader();
        assert_eq!((0..5).map(&mut read).collect::<Vec<_>>(), vec![1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!([read(1), read(4), read(0)], [2.0, 5.0, 1.0]);
    }
}
