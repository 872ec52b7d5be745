//! The coupled step's links over iceoryx2: the [`coupling::step`] channel traits
//! implemented on an [`ipc::transport::Endpoint`], and the handshake that verifies both
//! sides hold the same [`CouplingPlan`]. The payload layouts are those of
//! [`ipc::protocol`]: cell → fluid `positions_m` then `forces_n` (3N each), fluid → cell
//! `velocities_m_s` (3N).

use std::time::Duration;

use coupling::step::{CoupledError, MembraneLink, PlasmaLink};
use coupling::CouplingPlan;
use ipc::protocol::{Hello, Participant};
use ipc::transport::{Endpoint, Service, TransportError};

/// Deadline of one exchange: a step of the largest grids takes ≈ 0.2 s.
pub const STEP_TIMEOUT: Duration = Duration::from_secs(60);

/// A transport error as a coupled-run error.
pub fn link_error(e: TransportError) -> CoupledError {
    CoupledError::Link(Box::new(e))
}

/// One side of a coupled run over iceoryx2, after [`IpcLink::handshake`].
pub struct IpcLink<'a, S: Service> {
    /// The endpoint.
    pub endpoint: &'a mut Endpoint<S>,
    /// Deadline of one receive.
    pub timeout: Duration,
}

impl<'a, S: Service> IpcLink<'a, S> {
    /// Announces this side's `plan` (marker count, topology, Δt) and checks that the peer
    /// derived the same one; a mismatch is an error naming both values.
    pub fn handshake(endpoint: &'a mut Endpoint<S>, plan: &CouplingPlan, timeout: Duration) -> Result<Self, CoupledError> {
        Self::handshake_with(endpoint, &plan.triangles, plan.markers, plan.dt_s, timeout)
    }

    /// [`IpcLink::handshake`] for an interface of `markers` markers with `triangles` and
    /// the step `dt_s` (s) given directly (tests of the link on hand-built set-ups).
    pub fn handshake_with(endpoint: &'a mut Endpoint<S>, triangles: &[[u32; 3]], markers: usize, dt_s: f64, timeout: Duration) -> Result<Self, CoupledError> {
        let topology: Vec<u32> = triangles.iter().flatten().copied().collect();
        let hello = Hello::new(endpoint.role(), markers as u64, triangles.len() as u64, dt_s);
        endpoint.handshake(&hello, &topology).map_err(link_error)?;
        Ok(IpcLink { endpoint, timeout })
    }
}

fn copy_triples(src: &[f64], dst: &mut [[f64; 3]]) {
    for (d, s) in dst.iter_mut().zip(src.chunks_exact(3)) {
        *d = [s[0], s[1], s[2]];
    }
}

impl<S: Service> PlasmaLink for IpcLink<'_, S> {
    fn exchange(
        &mut self,
        step: u64,
        time_s: f64,
        attempt: u32,
        positions: &[[f64; 3]],
        forces: &[[f64; 3]],
        velocities: &mut [[f64; 3]],
    ) -> Result<(), CoupledError> {
        debug_assert_eq!(self.endpoint.role(), Participant::Cell);
        self.endpoint.send_parts_attempt(step, attempt, time_s, &[positions.as_flattened(), forces.as_flattened()]).map_err(link_error)?;
        let got = self.endpoint.receive(step, time_s, self.timeout).map_err(link_error)?;
        if got.header().attempt != attempt {
            return Err(CoupledError::Link(format!("step {step}: the plasma answered attempt {}, expected {attempt}", got.header().attempt).into()));
        }
        copy_triples(got.payload(), velocities);
        Ok(())
    }

    fn accept_last(&mut self, steps: u64, time_s: f64, positions: &[[f64; 3]]) -> Result<(), CoupledError> {
        let zeros = vec![0.0; 3 * positions.len()];
        self.endpoint.send_parts(steps, time_s, &[positions.as_flattened(), &zeros]).map_err(link_error)
    }
}

impl<S: Service> MembraneLink for IpcLink<'_, S> {
    fn receive(
        &mut self,
        step: u64,
        time_s: f64,
        retry: Option<(u64, f64)>,
        positions: &mut [[f64; 3]],
        forces: &mut [[f64; 3]],
    ) -> Result<(u64, u32), CoupledError> {
        debug_assert_eq!(self.endpoint.role(), Participant::Fluid);
        let expected: Vec<(u64, f64)> = std::iter::once((step, time_s)).chain(retry).collect();
        let got = self.endpoint.receive_one_of(&expected, self.timeout).map_err(link_error)?;
        let (x, f) = got.payload().split_at(3 * positions.len());
        copy_triples(x, positions);
        copy_triples(f, forces);
        Ok((got.header().step, got.header().attempt))
    }

    fn send(&mut self, step: u64, time_s: f64, attempt: u32, velocities: &[[f64; 3]]) -> Result<(), CoupledError> {
        self.endpoint.send_attempt(step, attempt, time_s, velocities.as_flattened()).map_err(link_error)
    }
}
