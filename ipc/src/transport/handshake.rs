//! The handshake: both sides exchange hellos and verify that they derived the same
//! coupling plan (protocol version, roles, run, marker count, Δt bit for bit, topology).

use std::time::Instant;

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use super::error::taken_hint;
use super::{Endpoint, PeerId, TransportError};
use crate::protocol::{decode_run_id, Hello, WireRole, HELLO_STAGE_ACK, HELLO_STAGE_HELLO};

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

impl<S: iceoryx2::service::Service> Endpoint<S> {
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
        let hello = self.own_hello(mine, topology)?;
        self.create_sending_ports(&hello, topology)?;
        let (peer, peer_topology) = self.exchange_hellos(&hello, topology)?;
        self.verify_plans(&hello, topology, &peer, &peer_topology)?;
        let agreement = Agreement { dt_s: hello.dt_s, marker_count: hello.marker_count, mine: hello, peer, topology: peer_topology };
        self.agreement = Some(agreement.clone());
        Ok(agreement)
    }

    fn handshake_error(&self, detail: String) -> TransportError {
        TransportError::Handshake { run_id: self.names.run_id.clone(), role: self.role, detail }
    }

    /// Checks this side's plan and fills in the hello's identity fields (protocol version,
    /// stage, run, pid, node id).
    fn own_hello(&self, mine: &Hello, topology: &[u32]) -> Result<Hello, TransportError> {
        let hs = |detail: String| self.handshake_error(detail);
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
        Ok(hello)
    }

    /// The sending ports: all of this side's ports exist before its hello leaves.
    fn create_sending_ports(&mut self, hello: &Hello, topology: &[u32]) -> Result<(), TransportError> {
        let role = self.role;
        let n_out = hello.marker_count as usize * role.values_per_marker();
        let data_pub = self
            .ports()
            ._data_out
            .publisher_builder()
            .initial_max_slice_len(n_out)
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| self.handshake_error(format!("cannot create the step publisher ({e:?}){}", taken_hint(&e, role))))?;
        let hello_pub = self
            .ports()
            .hello_out
            .publisher_builder()
            .initial_max_slice_len(topology.len().max(1))
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| self.handshake_error(format!("cannot create the hello publisher ({e:?}){}", taken_hint(&e, role))))?;
        let ports = self.ports.as_mut().expect("ports");
        ports.data_pub = Some(data_pub);
        ports.hello_pub = Some(hello_pub);
        Ok(())
    }

    /// Hello, the peer's hello, acknowledgement, the peer's acknowledgement; returns the
    /// peer's hello and topology. After it both sides hold both hellos, so they judge the
    /// same pair.
    fn exchange_hellos(&mut self, hello: &Hello, topology: &[u32]) -> Result<(Hello, Vec<u32>), TransportError> {
        let start = Instant::now();
        let deadline = start + self.options.connect_timeout;
        // 1. The hello, as soon as the peer's hello subscriber exists.
        self.send_hello(hello, topology, deadline, start)?;
        self.peer_seen = true;
        // 2. The peer's hello.
        let (peer, peer_topology) = self.wait_hello(HELLO_STAGE_HELLO, deadline, start)?;
        self.peer = Some(PeerId { node_id: peer.node_id(), pid: peer.pid });
        // 3. Acknowledge it. Every port of both sides exists now: connect ours (a sample the
        //    peer sends right before leaving stays readable on a connection we have opened).
        let mut ack = *hello;
        ack.stage = HELLO_STAGE_ACK;
        self.send_hello(&ack, &[], deadline, start)?;
        self.ports().data_sub.update_connections().map_err(|e| self.ipc_err("connecting the step subscriber")(&e))?;
        // 4. The peer's acknowledgement: it holds our hello.
        self.wait_hello(HELLO_STAGE_ACK, deadline, start)?;
        Ok((peer, peer_topology))
    }

    /// The checks, version first (a different version may mean a different layout of the
    /// rest): roles, run, marker count, Δt bit for bit, topology.
    fn verify_plans(&self, hello: &Hello, topology: &[u32], peer: &Hello, peer_topology: &[u32]) -> Result<(), TransportError> {
        let run_id = self.names.run_id.clone();
        let role = self.role;
        let peer_role = role.peer();
        if peer.protocol_version != hello.protocol_version {
            return Err(TransportError::ProtocolVersionMismatch { run_id, role, mine: hello.protocol_version, peer_role, peer: peer.protocol_version });
        }
        if peer.role() != Some(peer_role) {
            return Err(self.handshake_error(format!("the peer announced role code {}, expected {} ({})", peer.role, peer_role.code(), peer_role)));
        }
        if peer.run_id != self.run_id_bytes {
            return Err(self.handshake_error(format!("the peer's hello is for run `{}`", decode_run_id(&peer.run_id))));
        }
        if peer.marker_count != hello.marker_count {
            return Err(TransportError::MarkerCountMismatch { run_id, role, mine: hello.marker_count, peer_role, peer: peer.marker_count });
        }
        let plan_mismatch =
            |what: &'static str, mine: String, peer: String| TransportError::PlanMismatch { run_id: run_id.clone(), role, what, mine, peer_role, peer };
        if peer.dt_s.to_bits() != hello.dt_s.to_bits() {
            return Err(plan_mismatch("dt_s", format!("{:e} s", hello.dt_s), format!("{:e} s", peer.dt_s)));
        }
        check_topology(peer_topology, peer.triangle_count, peer.marker_count).map_err(|d| self.handshake_error(format!("the {peer_role} side's {d}")))?;
        if peer_topology != topology {
            let first = topology.iter().zip(peer_topology).position(|(a, b)| a != b).unwrap_or(topology.len().min(peer_topology.len()));
            return Err(plan_mismatch(
                "topology",
                format!("{} triangles (first difference at index {first})", hello.triangle_count),
                format!("{} triangles", peer.triangle_count),
            ));
        }
        Ok(())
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
    fn topology_check() {
        assert!(check_topology(&[0, 1, 2], 1, 3).is_ok());
        assert!(check_topology(&[0, 1, 2], 1, 2).unwrap_err().contains("vertex 2"));
        assert!(check_topology(&[0, 1], 1, 3).unwrap_err().contains("expected 3 x 1"));
    }
}
