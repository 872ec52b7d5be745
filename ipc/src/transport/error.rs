//! Everything that can go wrong in the transport, each variant naming the run, the side
//! and the values involved.

use crate::failure::Failure;
use crate::protocol::Participant;

/// "step 41" or "no step" — how the errors name the last completed step.
pub(super) fn fmt_last_step(s: &Option<u64>) -> String {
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
    /// The run's iceoryx2 configuration cannot be built from its names.
    #[error("run `{run_id}`: cannot build its iceoryx2 configuration: {detail}")]
    RunConfig {
        /// The run.
        run_id: String,
        /// Which name iceoryx2 refused, and why.
        detail: String,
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
    #[error("run `{run_id}`: the {peer_role} side is alive but sent nothing for step {step}{} within {waited_s:.3} s; {}", .also.map_or(String::new(), |k| format!(" (nor again for step {k})")), fmt_last_step(.last_step))]
    Timeout {
        /// The run.
        run_id: String,
        /// This side.
        role: Participant,
        /// The silent peer.
        peer_role: Participant,
        /// The step waited for.
        step: u64,
        /// Another step the wait also accepted: a further attempt of the step before, when
        /// the cell iterates its exchanges (`receive_one_of`).
        also: Option<u64>,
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

/// "; is another cell participant already in this run?" when a port limit was hit.
pub(super) fn taken_hint(e: &dyn Failure, role: Participant) -> String {
    if e.is_full() {
        format!("; is another {role} participant already in this run?")
    } else {
        String::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
