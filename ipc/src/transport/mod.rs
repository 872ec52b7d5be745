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

mod error;
mod handshake;
mod liveness;
mod lockstep;
mod naming;
mod open;

use std::path::PathBuf;
use std::sync::Once;
use std::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::node::NodeState;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::port_factory::{event as event_factory, publish_subscribe as pubsub_factory};

pub use error::TransportError;
pub use handshake::Agreement;
pub use naming::{RunNames, DEFAULT_ROOT_BASE};

use crate::protocol::{Hello, Participant, RunIdBytes, StepHeader, PROTOCOL_VERSION};

/// The iceoryx2 service variants: `shm` between processes (shared memory), `local` between
/// threads of one process.
pub use iceoryx2::service::{ipc as shm, local, Service};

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

/// Sets iceoryx2's log level once per process: `IOX2_LOG_LEVEL` if set, `error` otherwise
/// (iceoryx2 logs expected conditions, such as a dead peer, as warnings).
pub(crate) fn init_logging() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| set_log_level_from_env_or(LogLevel::Error));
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
    /// The last (step, attempt) sent.
    last_sent: Option<(u64, u32)>,
    last_received: Option<u64>,
    stale_nodes_cleaned: u64,
    stale_ids: Vec<u128>,
}

impl<S: iceoryx2::service::Service> Endpoint<S> {
    fn ipc_err(&self, what: &str) -> impl Fn(&dyn std::fmt::Debug) -> TransportError + '_ {
        let what = what.to_string();
        move |e| TransportError::Ipc { run_id: self.names.run_id.clone(), role: self.role, what: what.clone(), detail: format!("{e:?}") }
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
            (Some((a, _)), Some(b)) => Some(a.min(b)),
            _ => None,
        }
    }

    fn ports(&self) -> &Ports<S> {
        self.ports.as_ref().expect("endpoint ports exist until close")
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
