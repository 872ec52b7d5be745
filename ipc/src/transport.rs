//! The lockstep channel between the `cell` and `fluid` participants of one run, over
//! iceoryx2 shared memory.
//!
//! One [`Endpoint`] per participant. Life cycle:
//!
//! 1. [`Endpoint::open`] — builds a per-run iceoryx2 [`Config`] (root path
//!    `<root_base>/<run-id>/`, file prefix `rbc<hash of the run id>.`, so two runs never
//!    share a file or a shared-memory object), removes what an
//!    earlier crashed run with the same id left, creates this side's node (`rbc-cell` or
//!    `rbc-fluid`), opens the run's services (`rbc/<run-id>/...`) and creates every receiving
//!    port.
//! 2. [`Endpoint::handshake`] — creates the sending ports, sends this side's [`Hello`] as
//!    soon as the peer's hello subscriber exists, waits for the peer's, acknowledges it,
//!    waits for the peer's acknowledgement, then verifies that both sides derived the same
//!    coupling plan: protocol version, marker count, Δt bit for bit and the membrane
//!    topology (a mismatch names both values; both sides reach the same verdict because
//!    each holds both hellos). The handshake decides nothing. Every port of both sides exists, and is connected, once the handshake has
//!    completed, so no step sample can be lost (iceoryx2 drops samples sent before the
//!    receiver connected).
//! 3. Per step, lockstep: [`Endpoint::send`] / [`Endpoint::send_parts`] (header + payload +
//!    one event notification) and [`Endpoint::receive`] (check the subscriber, then sleep on
//!    the event listener; the header's step and time must be the expected ones).
//! 4. [`Endpoint::close`] (or drop) — removes this side's ports and node; the last side to
//!    leave removes the run's remaining shared-memory objects and its root directory.
//!
//! Waits never spin: they sleep in `Listener::timed_wait` for at most
//! [`Options::liveness_interval`] at a time. Each slice that passes without an event checks
//! the peer's node in `Node::list`: a dead node ([`TransportError::PeerDead`], its resources
//! are cleaned up on the spot) or a vanished one ([`TransportError::PeerLeft`]) ends the wait
//! within one interval; a live but silent peer ends it at the caller's deadline
//! ([`TransportError::Timeout`]).
//!
//! The endpoint is generic over the iceoryx2 service variant: [`shm::Service`] between
//! processes (the default), [`local::Service`] between threads of one process (the in-process
//! baseline of the benchmarks and tests; each thread opens its own endpoint).

use std::mem::MaybeUninit;
use std::path::{Path as StdPath, PathBuf};
use std::sync::Once;
use std::time::{Duration, Instant};

use iceoryx2::config::Config;
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::port_factory::{event as event_factory, publish_subscribe as pubsub_factory};

use crate::failure::{retry, Failure};
use crate::protocol::{
    decode_run_id, encode_run_id, Hello, Participant, RunIdBytes, StepHeader, WireRole, HELLO_STAGE_ACK, HELLO_STAGE_HELLO, PROTOCOL_VERSION, RUN_ID_MAX_LEN,
};

/// The iceoryx2 service variants: `shm` between processes (shared memory), `local` between
/// threads of one process.
pub use iceoryx2::service::{ipc as shm, local, Service};

/// Default base directory of the per-run iceoryx2 root paths.
pub const DEFAULT_ROOT_BASE: &str = "/tmp/iceoryx2/rbc";

/// Tuning of an [`Endpoint`]. The defaults suit a coupled run; tests shorten the timeouts.
#[derive(Debug, Clone)]
pub struct Options {
    /// How long [`Endpoint::handshake`] waits for the peer to join and say hello.
    pub connect_timeout: Duration,
    /// Longest sleep of a wait before the peer's liveness is checked again; bounds the time
    /// to notice a dead peer.
    pub liveness_interval: Duration,
    /// Sleep between two attempts while waiting for the peer's ports to appear (start-up
    /// only; the peer has no event to wake us before it exists).
    pub join_poll_interval: Duration,
    /// Directory under which each run gets its iceoryx2 root path `<root_base>/<run-id>/`.
    pub root_base: PathBuf,
    /// The protocol version this side announces. Only tests set anything but
    /// [`PROTOCOL_VERSION`] (to exercise the mismatch check).
    pub protocol_version: u32,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            connect_timeout: Duration::from_secs(30),
            liveness_interval: Duration::from_millis(100),
            join_poll_interval: Duration::from_millis(2),
            root_base: PathBuf::from(DEFAULT_ROOT_BASE),
            protocol_version: PROTOCOL_VERSION,
        }
    }
}

/// "step 41" or "no step" — how the errors name the last completed step.
fn fmt_last_step(s: &Option<u64>) -> String {
    match s {
        Some(k) => format!("last completed step {k}"),
        None => "no step completed".to_string(),
    }
}

/// Everything that can go wrong in the transport. Each variant names the run and the side
/// (or peer) concerned and the values involved.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The run id cannot be used in service and file names.
    #[error("run id `{run_id}` is invalid: {reason}")]
    InvalidRunId {
        /// The offending run id.
        run_id: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An iceoryx2 operation failed.
    #[error("run `{run_id}` ({role} side): {what} failed: {detail}")]
    Ipc {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// The operation.
        what: String,
        /// The iceoryx2 error.
        detail: String,
    },
    /// The two sides speak different protocol versions.
    #[error("run `{run_id}`: protocol version mismatch: this {role} side speaks version {mine}, the {peer_role} side version {peer}")]
    ProtocolVersionMismatch {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// This side's version.
        mine: u32,
        /// The peer's role.
        peer_role: Participant,
        /// The peer's version.
        peer: u32,
    },
    /// The two sides expect different numbers of markers.
    #[error("run `{run_id}`: marker count mismatch: this {role} side has {mine} markers, the {peer_role} side {peer}")]
    MarkerCountMismatch {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// This side's marker count.
        mine: u64,
        /// The peer's role.
        peer_role: Participant,
        /// The peer's marker count.
        peer: u64,
    },
    /// The two sides derived different coupling plans: the same scene must give the same
    /// plan on both sides (the same code and scene file, the same `--set` overrides).
    #[error("run `{run_id}`: the two sides derived different coupling plans: {what} is {mine} on this {role} side and {peer} on the {peer_role} side")]
    PlanMismatch {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// Which part of the plan differs (`dt_s`, `topology`).
        what: &'static str,
        /// This side's value.
        mine: String,
        /// The peer's role.
        peer_role: Participant,
        /// The peer's value.
        peer: String,
    },
    /// A handshake value is unusable (topology, time step, role, run id).
    #[error("run `{run_id}` ({role} side): handshake: {detail}")]
    Handshake {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// What is wrong.
        detail: String,
    },
    /// The peer did not join (or did not say hello) in time.
    #[error("run `{run_id}`: the {peer_role} side did not join within {waited_s:.1} s (this {role} side waited for its hello)")]
    PeerNeverJoined {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// The missing peer.
        peer_role: Participant,
        /// How long this side waited, seconds.
        waited_s: f64,
    },
    /// A received sample carries another step than the one expected.
    #[error("run `{run_id}` ({role} side): step mismatch from the {peer_role} side: expected step {expected}, received step {received}")]
    StepMismatch {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// The sender.
        peer_role: Participant,
        /// The step this side expected.
        expected: u64,
        /// The step in the header.
        received: u64,
    },
    /// A received sample carries another simulation time than the one expected.
    #[error(
        "run `{run_id}` ({role} side): time mismatch from the {peer_role} side at step {step}: expected t = {expected_s:e} s, received t = {received_s:e} s"
    )]
    TimeMismatch {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// The sender.
        peer_role: Participant,
        /// The step.
        step: u64,
        /// The time this side expected, seconds.
        expected_s: f64,
        /// The time in the header, seconds.
        received_s: f64,
    },
    /// A received sample's header disagrees with the run (run id, version, marker count,
    /// payload length, sender).
    #[error("run `{run_id}` ({role} side): bad sample at step {step}: {detail}")]
    BadSample {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// The step expected.
        step: u64,
        /// What is wrong, with both values.
        detail: String,
    },
    /// The caller used the endpoint wrongly (payload length, step order, no handshake).
    #[error("run `{run_id}` ({role} side): {detail}")]
    Usage {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// What is wrong, with the values.
        detail: String,
    },
    /// The peer's process died (its iceoryx2 node is dead); its resources were cleaned up.
    #[error("run `{run_id}`: the {role} side (pid {pid}) died; {}", fmt_last_step(.last_step))]
    PeerDead {
        /// The run.
        run_id: String,
        /// The role of the dead peer.
        role: Participant,
        /// The dead peer's process id (0 if it never said hello).
        pid: u32,
        /// The last step this side completed (sent and received), `None` before the first.
        last_step: Option<u64>,
    },
    /// The peer's node disappeared (it closed its endpoint) while this side still expected data.
    #[error("run `{run_id}`: the {role} side (pid {pid}) left the run; {}", fmt_last_step(.last_step))]
    PeerLeft {
        /// The run.
        run_id: String,
        /// The role of the peer that left.
        role: Participant,
        /// Its process id.
        pid: u32,
        /// The last step this side completed, `None` before the first.
        last_step: Option<u64>,
    },
    /// The peer is alive but sent nothing before the deadline.
    #[error("run `{run_id}`: the {peer_role} side is alive but sent nothing for step {step} within {waited_s:.3} s; {}", fmt_last_step(.last_step))]
    Timeout {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// The silent peer.
        peer_role: Participant,
        /// The step waited for.
        step: u64,
        /// How long this side waited, seconds.
        waited_s: f64,
        /// The last step this side completed.
        last_step: Option<u64>,
    },
    /// A signal interrupted a wait.
    #[error("run `{run_id}` ({role} side): interrupted by a signal while waiting for step {step}")]
    Interrupted {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// The step waited for.
        step: u64,
    },
}

impl TransportError {
    /// True for the errors that mean the peer is gone (dead or left).
    pub fn is_peer_lost(&self) -> bool {
        matches!(self, TransportError::PeerDead { .. } | TransportError::PeerLeft { .. })
    }
}

/// What the handshake verified: both sides hold the same plan.
#[derive(Debug, Clone)]
pub struct Agreement {
    /// The coupled time step of both plans, seconds (equal bit for bit).
    pub dt_s: f64,
    /// Number of markers N exchanged per step.
    pub marker_count: u64,
    /// This side's hello as sent (identity fields filled in).
    pub mine: Hello,
    /// The peer's hello.
    pub peer: Hello,
    /// The membrane topology (triangle vertex indices, 3 per triangle) of both plans.
    pub topology: Vec<u32>,
}

/// Longest unix-socket path (`sun_path` holds 108 bytes with the terminating zero).
const MAX_SOCKET_PATH: usize = 107;

/// 64-bit FNV-1a: a hash that is the same in every build and on every machine.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Iceoryx names and paths of one run, derived from its id.
#[derive(Debug, Clone)]
pub struct RunNames {
    /// The run id.
    pub run_id: String,
    /// Prefix of every file iceoryx2 creates for the run (`rbc<12 hex digits>.`).
    pub prefix: String,
    /// iceoryx2 root path of the run (`<root_base>/<run-id>/`).
    pub root: PathBuf,
}

impl RunNames {
    /// Validates the run id (1 to [`RUN_ID_MAX_LEN`] characters of `A–Z a–z 0–9 _ -`) and
    /// derives the names: root path `<root_base>/<run-id>/` and prefix `rbc<h>.`, where `<h>`
    /// is 12 hex digits of the run id's FNV-1a hash. The prefix is short and of fixed length
    /// because iceoryx2 puts it, after the root path, into unix-socket paths (at most 107
    /// bytes); it is what tells the run's `/dev/shm` objects apart from other runs'.
    pub fn new(run_id: &str, root_base: &StdPath) -> Result<RunNames, TransportError> {
        let bad = |reason: String| TransportError::InvalidRunId { run_id: run_id.to_string(), reason };
        if run_id.is_empty() {
            return Err(bad("it is empty".into()));
        }
        if run_id.len() > RUN_ID_MAX_LEN {
            return Err(bad(format!("it has {} characters, at most {RUN_ID_MAX_LEN} are accepted", run_id.len())));
        }
        if let Some(c) = run_id.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-')) {
            return Err(bad(format!("character `{c}` is not accepted (only A-Z a-z 0-9 _ -)")));
        }
        let prefix = format!("rbc{:012x}.", fnv1a(run_id.as_bytes()) >> 16);
        let root = root_base.join(run_id);
        // Longest socket path iceoryx2 builds: <root>/<prefix><u128 in decimal>.event
        let longest = root.as_os_str().len() + 1 + prefix.len() + 39 + ".event".len();
        if longest > MAX_SOCKET_PATH {
            let room = MAX_SOCKET_PATH - (longest - run_id.len());
            return Err(bad(format!(
                "it is too long for the unix-socket paths under `{}` ({longest} > {MAX_SOCKET_PATH} bytes); at most {room} characters fit",
                root_base.display()
            )));
        }
        Ok(RunNames { run_id: run_id.to_string(), prefix, root })
    }

    /// The service name `rbc/<run-id>/<what>`.
    pub fn service(&self, what: &str) -> String {
        format!("rbc/{}/{}", self.run_id, what)
    }

    /// The per-run iceoryx2 configuration, built in code (no config file is read, so
    /// iceoryx2's "No config file was loaded" warning never appears).
    pub fn config(&self) -> Result<Config, String> {
        let mut config = Config::default();
        config.global.prefix = FileName::new(self.prefix.as_bytes()).map_err(|e| format!("prefix `{}`: {e:?}", self.prefix))?;
        let mut root = self.root.to_string_lossy().into_owned();
        if !root.ends_with('/') {
            root.push('/');
        }
        let root = Path::new(root.as_bytes()).map_err(|e| format!("root path `{root}`: {e:?}"))?;
        config.global.set_root_path(&root);
        // Never fall back to blocking retries inside iceoryx2; lockstep never fills a buffer.
        config.defaults.publish_subscribe.enable_safe_overflow = false;
        config.defaults.publish_subscribe.backpressure_strategy = BackpressureStrategy::DiscardData;
        Ok(config)
    }

    /// Files under `/dev/shm` that belong to this run (by prefix).
    pub fn shm_entries(&self) -> Vec<PathBuf> {
        let mut out = Vec::new();
        if let Ok(rd) = std::fs::read_dir("/dev/shm") {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(&self.prefix) {
                    out.push(e.path());
                }
            }
        }
        out.sort();
        out
    }

    /// Everything of the run that exists on disk: its `/dev/shm` entries and, if present,
    /// its root directory. Empty after a clean end of the run.
    pub fn leftovers(&self) -> Vec<PathBuf> {
        let mut out = self.shm_entries();
        if self.root.exists() {
            out.push(self.root.clone());
        }
        out
    }

    /// Removes every [`leftovers`](Self::leftovers) entry: only for a run none of whose
    /// processes is alive (the supervisor, after it had to kill its participants).
    /// Returns how many entries were removed.
    pub fn remove_leftovers(&self) -> usize {
        self.leftovers().into_iter().filter(|p| if p.is_dir() { std::fs::remove_dir_all(p).is_ok() } else { std::fs::remove_file(p).is_ok() }).count()
    }
}

/// Sets iceoryx2's log level once per process: `IOX2_LOG_LEVEL` if set, `error` otherwise
/// (iceoryx2 logs expected conditions, such as a dead peer, as warnings).
pub(crate) fn init_logging() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| set_log_level_from_env_or(LogLevel::Error));
}

fn node_name(role: Participant) -> String {
    format!("rbc-{}", role.name())
}

/// Service names of the run (see `docs/coupling.md`).
struct ServiceNames {
    hello_out: String,
    hello_in: String,
    data_out: String,
    data_in: String,
    event_out: String,
    event_in: String,
}

impl ServiceNames {
    fn new(names: &RunNames, role: Participant) -> ServiceNames {
        let dir = |from: Participant| format!("{}-to-{}", from.name(), from.peer().name());
        let (out, inn) = (dir(role), dir(role.peer()));
        ServiceNames {
            // frozen across protocol versions: a version mismatch must reach the hello check
            hello_out: names.service(&format!("hello/{out}")),
            hello_in: names.service(&format!("hello/{inn}")),
            data_out: names.service(&format!("v{PROTOCOL_VERSION}/{out}")),
            data_in: names.service(&format!("v{PROTOCOL_VERSION}/{inn}")),
            event_out: names.service(&format!("event/{out}")),
            event_in: names.service(&format!("event/{inn}")),
        }
    }
}

/// The iceoryx2 objects of an endpoint, dropped ports first, then services.
struct Ports<S: iceoryx2::service::Service> {
    data_pub: Option<Publisher<S, [f64], StepHeader>>,
    hello_pub: Option<Publisher<S, [u32], Hello>>,
    data_sub: Subscriber<S, [f64], StepHeader>,
    hello_sub: Subscriber<S, [u32], Hello>,
    notifier: Notifier<S>,
    listener: Listener<S>,
    _data_out: pubsub_factory::PortFactory<S, [f64], StepHeader>,
    _data_in: pubsub_factory::PortFactory<S, [f64], StepHeader>,
    hello_out: pubsub_factory::PortFactory<S, [u32], Hello>,
    _hello_in: pubsub_factory::PortFactory<S, [u32], Hello>,
    _event_out: event_factory::PortFactory<S>,
    _event_in: event_factory::PortFactory<S>,
}

/// What this side knows about its peer after the hello.
#[derive(Debug, Clone, Copy)]
struct PeerId {
    node_id: u128,
    pid: u32,
}

/// Liveness of the peer as seen in `Node::list`.
enum PeerState {
    Alive,
    Dead,
    Absent,
}

/// A received step sample, borrowed from shared memory (zero copy) until dropped. Drop it
/// before receiving the step after next (two samples may be held at a time).
pub struct Incoming<S: iceoryx2::service::Service = shm::Service> {
    sample: Sample<S, [f64], StepHeader>,
}

impl<S: iceoryx2::service::Service> Incoming<S> {
    /// The sample's header.
    pub fn header(&self) -> &StepHeader {
        self.sample.user_header()
    }

    /// The whole payload: `6N` values from the cell side, `3N` from the fluid side (the
    /// layouts are in [`crate::protocol`]; the caller that knows the sender reads them).
    pub fn payload(&self) -> &[f64] {
        self.sample.payload()
    }
}

/// One side of the lockstep channel of a run. See the [module docs](self).
pub struct Endpoint<S: iceoryx2::service::Service = shm::Service> {
    names: RunNames,
    role: Participant,
    options: Options,
    run_id_bytes: RunIdBytes,
    config: Config,
    ports: Option<Ports<S>>,
    node: Option<Node<S>>,
    peer: Option<PeerId>,
    peer_seen: bool,
    agreement: Option<Agreement>,
    last_sent: Option<u64>,
    last_received: Option<u64>,
    stale_nodes_cleaned: u64,
    stale_ids: Vec<u128>,
}

impl<S: iceoryx2::service::Service> Endpoint<S> {
    fn ipc_err(&self, what: &str) -> impl Fn(&dyn std::fmt::Debug) -> TransportError + '_ {
        let what = what.to_string();
        move |e| TransportError::Ipc { run_id: self.names.run_id.clone(), role: self.role, what: what.clone(), detail: format!("{e:?}") }
    }

    /// Joins run `run_id` as `role`: per-run config, cleanup of an earlier crashed run's
    /// resources, this side's node, the run's services and every receiving port. Fails if
    /// the run id is invalid or another participant already holds this role in the run.
    pub fn open(run_id: &str, role: Participant, options: Options) -> Result<Endpoint<S>, TransportError> {
        if role == Participant::Recorder {
            return Err(TransportError::Usage {
                run_id: run_id.to_string(),
                role,
                detail: "the recorder takes no part in the coupling lockstep (it reads frames: ipc::frames)".into(),
            });
        }
        init_logging();
        let names = RunNames::new(run_id, &options.root_base)?;
        let config =
            names.config().map_err(|e| TransportError::Ipc { run_id: run_id.to_string(), role, what: "building the run's config".into(), detail: e })?;
        let result = Self::open_with(names.clone(), config.clone(), role, options);
        if result.is_err() {
            // Whatever this attempt created is dropped by now; leave nothing behind.
            cleanup_run::<S>(&config, &names);
        }
        result
    }

    fn open_with(names: RunNames, config: Config, role: Participant, options: Options) -> Result<Endpoint<S>, TransportError> {
        let run_id = names.run_id.as_str();
        let ipc =
            |what: &str, e: &dyn std::fmt::Debug| TransportError::Ipc { run_id: run_id.to_string(), role, what: what.to_string(), detail: format!("{e:?}") };

        // Resources of dead nodes of this run (an earlier crash with the same run id).
        // Their ids are remembered: until the peer's hello names its node, a dead node with
        // the peer's name is this run's peer only if it was not there already.
        let mut stale_nodes_cleaned = 0u64;
        let mut stale_ids = Vec::new();
        let _ = Node::<S>::list(&config, |state| {
            if let NodeState::Dead(view) = state {
                stale_ids.push(view.id().value());
                if view.try_remove_stale_resources().is_ok() {
                    stale_nodes_cleaned += 1;
                }
            }
            CallbackProgression::Continue
        });

        let node_name = NodeName::new(&node_name(role)).map_err(|e| ipc("node name", &e))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .map_err(|e| ipc("creating the node", &e))?;

        let open_err = |name: &str, e: &dyn Failure| {
            if e.is_full() {
                TransportError::Handshake {
                    run_id: run_id.to_string(),
                    role,
                    detail: format!("cannot open service `{name}`: the run already has its two participants"),
                }
            } else {
                ipc(&format!("opening service `{name}`"), e)
            }
        };
        let sn = ServiceNames::new(&names, role);
        let deadline = Instant::now() + options.connect_timeout.min(Duration::from_secs(5));
        let poll = options.join_poll_interval;
        let svc_name = |s: &str| ServiceName::new(s).map_err(|e| ipc(&format!("service name `{s}`"), &e));

        let data_service = |name: &str| {
            let n = svc_name(name)?;
            retry(deadline, poll, || {
                node.service_builder(&n)
                    .publish_subscribe::<[f64]>()
                    .user_header::<StepHeader>()
                    .enable_safe_overflow(false)
                    .subscriber_max_buffer_size(2)
                    .subscriber_max_borrowed_samples(2)
                    .history_size(0)
                    .max_publishers(1)
                    .max_subscribers(1)
                    .max_nodes(2)
                    .open_or_create()
            })
            .map_err(|e| open_err(name, &e))
        };
        let hello_service = |name: &str| {
            let n = svc_name(name)?;
            retry(deadline, poll, || {
                node.service_builder(&n)
                    .publish_subscribe::<[u32]>()
                    .user_header::<Hello>()
                    .enable_safe_overflow(false)
                    .subscriber_max_buffer_size(2)
                    .subscriber_max_borrowed_samples(1)
                    .history_size(0)
                    .max_publishers(1)
                    .max_subscribers(1)
                    .max_nodes(2)
                    .open_or_create()
            })
            .map_err(|e| open_err(name, &e))
        };
        let event_service = |name: &str| {
            let n = svc_name(name)?;
            retry(deadline, poll, || node.service_builder(&n).event().max_notifiers(1).max_listeners(1).max_nodes(2).open_or_create())
                .map_err(|e| open_err(name, &e))
        };

        let data_out = data_service(&sn.data_out)?;
        let data_in = data_service(&sn.data_in)?;
        let hello_out = hello_service(&sn.hello_out)?;
        let hello_in = hello_service(&sn.hello_in)?;
        let event_out = event_service(&sn.event_out)?;
        let event_in = event_service(&sn.event_in)?;

        let taken = |what: &str, e: &dyn Failure| TransportError::Handshake {
            run_id: run_id.to_string(),
            role,
            detail: format!("cannot create the {what} ({e:?}){}", taken_hint(e, role)),
        };
        // Receiving side first: listener, then subscribers (see the handshake's ordering argument).
        let listener = event_in.listener_builder().create().map_err(|e| taken("event listener", &e))?;
        let data_sub = data_in.subscriber_builder().buffer_size(2).create().map_err(|e| taken("step subscriber", &e))?;
        let hello_sub = hello_in.subscriber_builder().buffer_size(2).create().map_err(|e| taken("hello subscriber", &e))?;
        let notifier = event_out.notifier_builder().create().map_err(|e| taken("event notifier", &e))?;

        Ok(Endpoint {
            run_id_bytes: encode_run_id(run_id),
            names,
            role,
            options,
            config,
            ports: Some(Ports {
                data_pub: None,
                hello_pub: None,
                data_sub,
                hello_sub,
                notifier,
                listener,
                _data_out: data_out,
                _data_in: data_in,
                hello_out,
                _hello_in: hello_in,
                _event_out: event_out,
                _event_in: event_in,
            }),
            node: Some(node),
            peer: None,
            peer_seen: false,
            agreement: None,
            last_sent: None,
            last_received: None,
            stale_nodes_cleaned,
            stale_ids,
        })
    }

    /// This side's role.
    pub fn role(&self) -> Participant {
        self.role
    }

    /// The run's derived names (prefix, root path).
    pub fn names(&self) -> &RunNames {
        &self.names
    }

    /// Number of dead nodes of an earlier run with the same id whose resources
    /// [`Endpoint::open`] removed.
    pub fn stale_nodes_cleaned(&self) -> u64 {
        self.stale_nodes_cleaned
    }

    /// The handshake's result, once it has completed.
    pub fn agreement(&self) -> Option<&Agreement> {
        self.agreement.as_ref()
    }

    /// The last step this side completed (both sent and received), `None` before the first.
    pub fn last_completed_step(&self) -> Option<u64> {
        match (self.last_sent, self.last_received) {
            (Some(a), Some(b)) => Some(a.min(b)),
            _ => None,
        }
    }

    fn ports(&self) -> &Ports<S> {
        self.ports.as_ref().expect("endpoint ports exist until close")
    }

    /// The peer's node as `Node::list` shows it. A node in a state iceoryx2 cannot judge
    /// (being created or removed, inaccessible) and a failed listing count as alive: the next
    /// check decides.
    fn peer_state(&self) -> PeerState {
        let peer_name = node_name(self.role.peer());
        let known = self.peer.map(|p| p.node_id);
        let mut state = PeerState::Absent;
        let listed = Node::<S>::list(&self.config, |s| {
            let id = s.node_id().value();
            let (name, alive) = match &s {
                NodeState::Alive(v) => (v.details().as_ref().map(|d| d.name().to_string()), Some(true)),
                NodeState::Dead(v) => (v.details().as_ref().map(|d| d.name().to_string()), Some(false)),
                NodeState::Inaccessible(_) | NodeState::Undefined(_) => (None, None),
            };
            let is_peer = match known {
                Some(k) => id == k,
                None => name.as_deref() == Some(peer_name.as_str()) && !self.stale_ids.contains(&id),
            };
            match (is_peer, alive) {
                (true, Some(false)) => state = PeerState::Dead,
                (true, _) => {
                    state = PeerState::Alive;
                    return CallbackProgression::Stop;
                }
                _ => {}
            }
            CallbackProgression::Continue
        });
        if listed.is_err() {
            return PeerState::Alive;
        }
        state
    }

    /// Checks the peer's node; an error if it is dead (its resources are cleaned up) or,
    /// once it has said hello, gone.
    fn check_peer(&mut self) -> Result<(), TransportError> {
        let pid = self.peer.map(|p| p.pid).unwrap_or(0);
        match self.peer_state() {
            PeerState::Alive => Ok(()),
            PeerState::Dead => {
                if let Some(node) = &self.node {
                    node.try_cleanup_dead_nodes();
                }
                Err(TransportError::PeerDead { run_id: self.names.run_id.clone(), role: self.role.peer(), pid, last_step: self.last_completed_step() })
            }
            PeerState::Absent if self.peer.is_some() || self.peer_seen => Err(self.peer_left()),
            PeerState::Absent => Ok(()),
        }
    }

    /// Sleeps on the event listener for at most one liveness interval (never past
    /// `deadline`); checks the peer if the slice passed without an event. `Ok(false)` once
    /// the deadline has passed.
    fn idle(&mut self, deadline: Instant, step: u64) -> Result<bool, TransportError> {
        let now = Instant::now();
        if now >= deadline {
            self.check_peer()?;
            return Ok(false);
        }
        let slice = (deadline - now).min(self.options.liveness_interval);
        let n = match self.ports().listener.timed_wait(|_| {}, slice) {
            Ok(n) => n,
            Err(iceoryx2::port::listener::ListenerWaitError::InterruptSignal) => {
                return Err(TransportError::Interrupted { run_id: self.names.run_id.clone(), role: self.role, step })
            }
            Err(e) => return Err(self.ipc_err("waiting on the event listener")(&e)),
        };
        if n == 0 {
            self.check_peer()?;
        }
        Ok(true)
    }

    /// Exchanges hellos with the peer and verifies that both sides derived the same
    /// coupling plan; decides nothing.
    ///
    /// `mine` describes this side's plan ([`Hello::new`]; its role must be this endpoint's,
    /// the identity fields are filled in here). `topology` is the plan's membrane triangle
    /// vertex indices (3 per triangle, each below the marker count); both sides send it.
    /// Checked, in this order, each mismatch an error naming both values: the protocol
    /// version, the roles and run, the marker count, Δt (bit for bit), the topology. Waits
    /// at most [`Options::connect_timeout`] for the peer.
    pub fn handshake(&mut self, mine: &Hello, topology: &[u32]) -> Result<Agreement, TransportError> {
        let run_id = self.names.run_id.clone();
        let role = self.role;
        let hs = |detail: String| TransportError::Handshake { run_id: run_id.clone(), role, detail };
        if self.agreement.is_some() {
            return Err(hs("the handshake has already been done".into()));
        }
        if mine.role() != Some(self.role) {
            return Err(hs(format!("the hello's role code {} is not this endpoint's role ({})", mine.role, self.role)));
        }
        if !(mine.dt_s.is_finite() && mine.dt_s > 0.0) {
            return Err(hs(format!("this side's dt_s = {} s is not a positive number", mine.dt_s)));
        }
        if mine.marker_count == 0 {
            return Err(hs("this side's marker count is 0".into()));
        }
        check_topology(topology, mine.triangle_count, mine.marker_count).map_err(|d| hs(format!("this side's {d}")))?;
        let mut hello = *mine;
        hello.protocol_version = self.options.protocol_version;
        hello.stage = HELLO_STAGE_HELLO;
        hello.run_id = self.run_id_bytes;
        hello.pid = std::process::id();
        let node_id = self.node.as_ref().expect("node exists until close").id().value();
        hello.node_id_lo = node_id as u64;
        hello.node_id_hi = (node_id >> 64) as u64;

        // Sending ports (all of this side's ports exist before its hello leaves).
        let n_out = hello.marker_count as usize * self.role.values_per_marker();
        let data_pub = self
            .ports()
            ._data_out
            .publisher_builder()
            .initial_max_slice_len(n_out)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| hs(format!("cannot create the step publisher ({e:?}){}", taken_hint(&e, role))))?;
        let hello_pub = self
            .ports()
            .hello_out
            .publisher_builder()
            .initial_max_slice_len(topology.len().max(1))
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| hs(format!("cannot create the hello publisher ({e:?}){}", taken_hint(&e, role))))?;
        {
            let ports = self.ports.as_mut().expect("ports");
            ports.data_pub = Some(data_pub);
            ports.hello_pub = Some(hello_pub);
        }

        let start = Instant::now();
        let deadline = start + self.options.connect_timeout;

        // 1. The hello, as soon as the peer's hello subscriber exists.
        self.send_hello(&hello, topology, deadline, start)?;
        self.peer_seen = true;
        // 2. The peer's hello.
        let (peer, peer_topology) = self.wait_hello(HELLO_STAGE_HELLO, deadline, start)?;
        self.peer = Some(PeerId { node_id: peer.node_id(), pid: peer.pid });
        // 3. Acknowledge it. Every port of both sides exists now: connect ours (a sample the
        //    peer sends right before leaving stays readable on a connection we have opened).
        let mut ack = hello;
        ack.stage = HELLO_STAGE_ACK;
        self.send_hello(&ack, &[], deadline, start)?;
        self.ports().data_sub.update_connections().map_err(|e| self.ipc_err("connecting the step subscriber")(&e))?;
        // 4. The peer's acknowledgement: it holds our hello, so both sides judge the same pair.
        self.wait_hello(HELLO_STAGE_ACK, deadline, start)?;

        // 3. Checks, version first (a different version may mean a different layout of the rest).
        let peer_role = self.role.peer();
        if peer.protocol_version != hello.protocol_version {
            return Err(TransportError::ProtocolVersionMismatch {
                run_id: run_id.clone(),
                role: self.role,
                mine: hello.protocol_version,
                peer_role,
                peer: peer.protocol_version,
            });
        }
        if peer.role() != Some(peer_role) {
            return Err(hs(format!("the peer announced role code {}, expected {} ({})", peer.role, peer_role.code(), peer_role)));
        }
        if peer.run_id != self.run_id_bytes {
            return Err(hs(format!("the peer's hello is for run `{}`", decode_run_id(&peer.run_id))));
        }
        if peer.marker_count != hello.marker_count {
            return Err(TransportError::MarkerCountMismatch {
                run_id: run_id.clone(),
                role: self.role,
                mine: hello.marker_count,
                peer_role,
                peer: peer.marker_count,
            });
        }
        let plan_mismatch =
            |what: &'static str, mine: String, peer: String| TransportError::PlanMismatch { run_id: run_id.clone(), role, what, mine, peer_role, peer };
        if peer.dt_s.to_bits() != hello.dt_s.to_bits() {
            return Err(plan_mismatch("dt_s", format!("{:e} s", hello.dt_s), format!("{:e} s", peer.dt_s)));
        }
        check_topology(&peer_topology, peer.triangle_count, peer.marker_count).map_err(|d| hs(format!("the {peer_role} side's {d}")))?;
        if peer_topology != topology {
            let first = topology.iter().zip(&peer_topology).position(|(a, b)| a != b).unwrap_or(topology.len().min(peer_topology.len()));
            return Err(plan_mismatch(
                "topology",
                format!("{} triangles (first difference at index {first})", hello.triangle_count),
                format!("{} triangles", peer.triangle_count),
            ));
        }
        let agreement = Agreement { dt_s: hello.dt_s, marker_count: hello.marker_count, mine: hello, peer, topology: peer_topology };
        self.agreement = Some(agreement.clone());
        Ok(agreement)
    }

    fn never_joined(&self, start: Instant) -> TransportError {
        TransportError::PeerNeverJoined {
            run_id: self.names.run_id.clone(),
            role: self.role,
            peer_role: self.role.peer(),
            waited_s: start.elapsed().as_secs_f64(),
        }
    }

    /// Sends a hello-service message once the peer's subscriber exists (delivered to one
    /// receiver), then wakes the peer.
    fn send_hello(&mut self, hello: &Hello, topology: &[u32], deadline: Instant, start: Instant) -> Result<(), TransportError> {
        loop {
            let p = self.ports();
            let publisher = p.hello_pub.as_ref().expect("hello publisher");
            let mut sample = publisher.loan_slice_uninit(topology.len()).map_err(|e| self.ipc_err("loaning the hello")(&e))?;
            *sample.user_header_mut() = *hello;
            let sample = sample.write_from_slice(topology);
            let delivered = sample.send().map_err(|e| self.ipc_err("sending the hello")(&e))?;
            if delivered >= 1 {
                p.notifier.notify().map_err(|e| self.ipc_err("notifying the hello")(&e))?;
                return Ok(());
            }
            self.check_peer()?;
            if self.peer_seen {
                // the peer's subscriber existed and is gone
                return Err(self.peer_left());
            }
            if Instant::now() >= deadline {
                return Err(self.never_joined(start));
            }
            std::thread::sleep(self.options.join_poll_interval);
        }
    }

    /// Waits for the peer's hello-service message of `stage`.
    fn wait_hello(&mut self, stage: u32, deadline: Instant, start: Instant) -> Result<(Hello, Vec<u32>), TransportError> {
        loop {
            let got = self.ports().hello_sub.receive().map_err(|e| self.ipc_err("receiving the hello")(&e))?;
            if let Some(sample) = got {
                let h = *sample.user_header();
                if h.stage != stage {
                    return Err(TransportError::Handshake {
                        run_id: self.names.run_id.clone(),
                        role: self.role,
                        detail: format!("expected hello stage {stage} from the {} side, received stage {}", self.role.peer(), h.stage),
                    });
                }
                return Ok((h, sample.payload().to_vec()));
            }
            match self.idle(deadline, 0) {
                Ok(true) => {}
                Ok(false) => return Err(self.never_joined(start)),
                Err(e) if e.is_peer_lost() && self.ports().hello_sub.has_samples().unwrap_or(false) => {}
                Err(e) => return Err(e),
            }
        }
    }

    fn peer_left(&self) -> TransportError {
        TransportError::PeerLeft {
            run_id: self.names.run_id.clone(),
            role: self.role.peer(),
            pid: self.peer.map(|p| p.pid).unwrap_or(0),
            last_step: self.last_completed_step(),
        }
    }

    fn usage(&self, detail: String) -> TransportError {
        TransportError::Usage { run_id: self.names.run_id.clone(), role: self.role, detail }
    }

    /// Sends this side's payload of `step` at simulation time `time_s` (seconds): `6N`
    /// values (positions then forces) from the cell, `3N` velocities from the fluid; then
    /// wakes the peer. Steps must follow each other (`step` = previous + 1).
    pub fn send(&mut self, step: u64, time_s: f64, payload: &[f64]) -> Result<(), TransportError> {
        self.send_parts(step, time_s, &[payload])
    }

    /// Like [`Endpoint::send`], the payload given as consecutive parts (for instance
    /// `&[positions_m, forces_n]`), copied once, straight into shared memory.
    pub fn send_parts(&mut self, step: u64, time_s: f64, parts: &[&[f64]]) -> Result<(), TransportError> {
        let len: usize = parts.iter().map(|p| p.len()).sum();
        self.send_impl(step, time_s, Some(len), |dst| {
            let mut off = 0;
            for part in parts {
                // SAFETY: MaybeUninit<f64> has the layout of f64; the ranges are in bounds
                // (the total length was checked) and do not overlap the source.
                unsafe {
                    std::ptr::copy_nonoverlapping(part.as_ptr(), dst[off..off + part.len()].as_mut_ptr() as *mut f64, part.len());
                }
                off += part.len();
            }
        })
    }

    /// Like [`Endpoint::send`], each payload value `i` computed by `value(i)` and written
    /// straight into shared memory (no intermediate buffer; for instance the fluid side's
    /// interpolated velocities, or an answer computed from a received [`Incoming`]).
    pub fn send_from_fn(&mut self, step: u64, time_s: f64, mut value: impl FnMut(usize) -> f64) -> Result<(), TransportError> {
        self.send_impl(step, time_s, None, |dst| {
            for (i, d) in dst.iter_mut().enumerate() {
                d.write(value(i));
            }
        })
    }

    /// Loans a sample of this side's payload length, lets `fill` write every element, sends
    /// it and wakes the peer. `len` is the caller's payload length, checked if given.
    fn send_impl(&mut self, step: u64, time_s: f64, len: Option<usize>, fill: impl FnOnce(&mut [MaybeUninit<f64>])) -> Result<(), TransportError> {
        let Some(agreement) = &self.agreement else {
            return Err(self.usage("send before the handshake".into()));
        };
        let n = agreement.marker_count as usize;
        let expected = n * self.role.values_per_marker();
        if let Some(len) = len {
            if len != expected {
                return Err(self.usage(format!(
                    "payload of step {step} has {len} values, expected {expected} ({} per marker x {n} markers)",
                    self.role.values_per_marker()
                )));
            }
        }
        if let Some(last) = self.last_sent {
            if step != last + 1 {
                return Err(self.usage(format!("step {step} sent after step {last}; steps must follow each other")));
            }
        }
        let header = StepHeader {
            protocol_version: self.options.protocol_version,
            sender_role: self.role.code(),
            run_id: self.run_id_bytes,
            step,
            time_s,
            marker_count: n as u64,
        };
        let delivered = {
            let p = self.ports();
            let publisher = p.data_pub.as_ref().expect("publisher exists after the handshake");
            let mut sample = publisher.loan_slice_uninit(expected).map_err(|e| self.ipc_err("loaning a step sample")(&e))?;
            *sample.user_header_mut() = header;
            fill(sample.payload_mut());
            // SAFETY: `fill` wrote every element (send_parts: the lengths add up to
            // `expected`; send_from_fn: every index).
            let sample = unsafe { sample.assume_init() };
            let delivered = sample.send().map_err(|e| self.ipc_err("sending a step sample")(&e))?;
            if delivered >= 1 {
                p.notifier.notify().map_err(|e| self.ipc_err("notifying a step sample")(&e))?;
            }
            delivered
        };
        if delivered == 0 {
            // The peer's subscriber is gone: say why.
            self.check_peer()?;
            return Err(self.peer_left());
        }
        self.last_sent = Some(step);
        Ok(())
    }

    /// Waits up to `timeout` for the peer's sample of `expected_step` and checks its header:
    /// the step and the time (`expected_time_s`, within 10⁻⁶ dt + 10⁻⁹ |t|) must match, and
    /// so must run id, protocol version, marker count and payload length; any mismatch is an
    /// error naming both values. A dead or departed peer ends the wait within one
    /// [`Options::liveness_interval`].
    pub fn receive(&mut self, expected_step: u64, expected_time_s: f64, timeout: Duration) -> Result<Incoming<S>, TransportError> {
        let Some(agreement) = &self.agreement else {
            return Err(self.usage("receive before the handshake".into()));
        };
        let n = agreement.marker_count as usize;
        let dt = agreement.dt_s;
        let start = Instant::now();
        let deadline = start + timeout;
        loop {
            let got = self.ports().data_sub.receive().map_err(|e| self.ipc_err("receiving a step sample")(&e))?;
            if let Some(sample) = got {
                self.check_sample(&sample, expected_step, expected_time_s, n, dt)?;
                self.last_received = Some(expected_step);
                return Ok(Incoming { sample });
            }
            let waited = match self.idle(deadline, expected_step) {
                Ok(w) => w,
                // the peer may have sent its last sample and left: read it first
                Err(e) if e.is_peer_lost() && self.ports().data_sub.has_samples().unwrap_or(false) => true,
                Err(e) => return Err(e),
            };
            if !waited {
                return Err(TransportError::Timeout {
                    run_id: self.names.run_id.clone(),
                    role: self.role,
                    peer_role: self.role.peer(),
                    step: expected_step,
                    waited_s: start.elapsed().as_secs_f64(),
                    last_step: self.last_completed_step(),
                });
            }
        }
    }

    fn check_sample(&self, sample: &Sample<S, [f64], StepHeader>, step: u64, time_s: f64, n: usize, dt: f64) -> Result<(), TransportError> {
        let h = sample.user_header();
        let peer_role = self.role.peer();
        let bad = |detail: String| TransportError::BadSample { run_id: self.names.run_id.clone(), role: self.role, step, detail };
        if h.protocol_version != self.options.protocol_version {
            return Err(bad(format!("protocol version {} in the header, this side speaks {}", h.protocol_version, self.options.protocol_version)));
        }
        if h.run_id != self.run_id_bytes {
            return Err(bad(format!("header of run `{}`", decode_run_id(&h.run_id))));
        }
        if h.sender_role != peer_role.code() {
            return Err(bad(format!("sender role code {} in the header, expected {} ({peer_role})", h.sender_role, peer_role.code())));
        }
        if h.step != step {
            return Err(TransportError::StepMismatch { run_id: self.names.run_id.clone(), role: self.role, peer_role, expected: step, received: h.step });
        }
        let tol = 1e-6 * dt + 1e-9 * time_s.abs();
        let within = (h.time_s - time_s).abs() <= tol; // false for NaN too
        if !within {
            return Err(TransportError::TimeMismatch {
                run_id: self.names.run_id.clone(),
                role: self.role,
                peer_role,
                step,
                expected_s: time_s,
                received_s: h.time_s,
            });
        }
        if h.marker_count != n as u64 {
            return Err(bad(format!("marker count {} in the header, agreed {n}", h.marker_count)));
        }
        let expected_len = n * peer_role.values_per_marker();
        if sample.payload().len() != expected_len {
            return Err(bad(format!("payload of {} values, expected {expected_len}", sample.payload().len())));
        }
        Ok(())
    }

    /// Leaves the run: removes this side's ports and node; if no other participant of the
    /// run is alive, also the run's remaining shared memory and its root directory. Returns
    /// what of the run is still on disk (empty after the last side has closed). Dropping the
    /// endpoint does the same.
    pub fn close(mut self) -> Vec<PathBuf> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> Vec<PathBuf> {
        if self.node.is_none() {
            return self.names.leftovers();
        }
        if let Some(node) = &self.node {
            node.try_cleanup_dead_nodes();
        }
        self.ports = None;
        self.node = None;
        cleanup_run::<S>(&self.config, &self.names)
    }
}

impl<S: iceoryx2::service::Service> Drop for Endpoint<S> {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// "; is another cell participant already in this run?" when a port limit was hit.
fn taken_hint(e: &dyn Failure, role: Participant) -> String {
    if e.is_full() {
        format!("; is another {role} participant already in this run?")
    } else {
        String::new()
    }
}

/// Removes the run's remaining resources if no participant of the run is alive: stale
/// resources of dead nodes, the global management segment, the root directory and any
/// `/dev/shm` object with the run's prefix. Returns what of the run is still on disk.
pub(crate) fn cleanup_run<S: iceoryx2::service::Service>(config: &Config, names: &RunNames) -> Vec<PathBuf> {
    let mut any_alive = false;
    let _ = Node::<S>::list(config, |state| {
        match state {
            NodeState::Alive(_) => any_alive = true,
            NodeState::Dead(view) => {
                let _ = view.try_remove_stale_resources();
            }
            _ => {}
        }
        CallbackProgression::Continue
    });
    if !any_alive {
        // SAFETY: no live node uses the run's iceoryx2 domain (checked just above); the
        // domain is private to the run (prefix and root path derived from its id).
        let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<S>(config) };
        let _ = std::fs::remove_dir_all(&names.root);
        for p in names.shm_entries() {
            let _ = std::fs::remove_file(p);
        }
    }
    names.leftovers()
}

/// Checks a topology: `3 × triangles` indices, each below `markers`.
fn check_topology(topology: &[u32], triangles: u64, markers: u64) -> Result<(), String> {
    if topology.len() as u64 != 3 * triangles {
        return Err(format!("topology has {} indices, expected 3 x {triangles} triangles = {}", topology.len(), 3 * triangles));
    }
    if let Some((i, &v)) = topology.iter().enumerate().find(|(_, &v)| v as u64 >= markers) {
        return Err(format!("topology index {i} is vertex {v}, beyond the {markers} markers"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_names() {
        let n = RunNames::new("abc-1_2", StdPath::new("/tmp/x")).unwrap();
        assert_eq!(n.prefix.len(), 16);
        assert!(n.prefix.starts_with("rbc") && n.prefix.ends_with('.'));
        assert_ne!(n.prefix, RunNames::new("abc-1_3", StdPath::new("/tmp/x")).unwrap().prefix);
        // a supervisor run id (millis-pid) fits under the default base
        assert!(RunNames::new("1765632000000-4194304", StdPath::new(DEFAULT_ROOT_BASE)).is_ok());
        let e = RunNames::new("x", StdPath::new(&"/d".repeat(40))).unwrap_err();
        assert!(e.to_string().contains("too long for the unix-socket paths"), "{e}");
        assert_eq!(n.root, PathBuf::from("/tmp/x/abc-1_2"));
        assert_eq!(n.service("v1/cell-to-fluid"), "rbc/abc-1_2/v1/cell-to-fluid");
        assert!(n.config().is_ok());
        for bad in ["", "a/b", "a.b", "a b", &"x".repeat(RUN_ID_MAX_LEN + 1)] {
            let e = RunNames::new(bad, StdPath::new("/tmp/x")).unwrap_err();
            assert!(e.to_string().contains("is invalid"), "{e}");
        }
    }

    #[test]
    fn topology_check() {
        assert!(check_topology(&[0, 1, 2], 1, 3).is_ok());
        assert!(check_topology(&[0, 1, 2], 1, 2).unwrap_err().contains("vertex 2"));
        assert!(check_topology(&[0, 1], 1, 3).unwrap_err().contains("expected 3 x 1"));
    }

    #[test]
    fn error_messages_name_both_values() {
        let e = TransportError::ProtocolVersionMismatch { run_id: "r".into(), role: Participant::Cell, mine: 1, peer_role: Participant::Fluid, peer: 7 };
        let s = e.to_string();
        assert!(s.contains("version 1") && s.contains("version 7"), "{s}");
        let e = TransportError::PeerDead { run_id: "r".into(), role: Participant::Fluid, pid: 9, last_step: Some(41) };
        assert!(e.to_string().contains("fluid side (pid 9) died; last completed step 41"), "{e}");
        let e = TransportError::PeerDead { run_id: "r".into(), role: Participant::Fluid, pid: 9, last_step: None };
        assert!(e.to_string().contains("no step completed"), "{e}");
    }
}
