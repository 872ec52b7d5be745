//! The peer's liveness: `Node::list` checks, the sleeping wait, and the errors that name
//! a peer that died, left or never came.

use std::time::Instant;

use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::prelude::*;

use super::naming::node_name;
use super::{Endpoint, PeerState, TransportError};
use crate::protocol::WireRole;

impl<S: iceoryx2::service::Service> Endpoint<S> {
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
    pub(super) fn check_peer(&mut self) -> Result<(), TransportError> {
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
    pub(super) fn idle(&mut self, deadline: Instant, step: u64) -> Result<bool, TransportError> {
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

    pub(super) fn never_joined(&self, start: Instant) -> TransportError {
        TransportError::PeerNeverJoined {
            run_id: self.names.run_id.clone(),
            role: self.role,
            peer_role: self.role.peer(),
            waited_s: start.elapsed().as_secs_f64(),
        }
    }

    pub(super) fn peer_left(&self) -> TransportError {
        TransportError::PeerLeft {
            run_id: self.names.run_id.clone(),
            role: self.role.peer(),
            pid: self.peer.map(|p| p.pid).unwrap_or(0),
            last_step: self.last_completed_step(),
        }
    }
}
