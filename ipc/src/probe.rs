//! A participant-like exchange used by the transport's tests, benchmark and the
//! `rbc-transport-probe` binary: no physics, deterministic values that each side verifies.
//!
//! The cell side sends, for step k and marker i, component c:
//! `position_m = 1e-6 (i + 0.1 c) + 1e-9 k`, `force_n = 1e-12 (3i + c) + 1e-13 k`; the fluid
//! side answers `velocity_m_s = 2 position_m + force_n` (the same arithmetic on both sides,
//! so the checks are exact). Simulation time is `t_k = k dt` with the agreed `dt`.

use std::time::{Duration, Instant};

use crate::protocol::{Hello, Participant};
use crate::transport::{Agreement, Endpoint, TransportError};

/// How the probe's own exchange failed, or the transport error that ended it.
#[derive(Debug, thiserror::Error)]
pub enum ProbeError {
    /// The transport failed (handshake, peer death, timeout, mismatch, ...).
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// A received value differs from the one expected.
    #[error("{role} side: wrong value at step {step}, index {index}: expected {expected:e}, received {received:e}")]
    WrongValue {
        /// The side that noticed.
        role: Participant,
        /// The step.
        step: u64,
        /// Index in the payload.
        index: usize,
        /// The expected value.
        expected: f64,
        /// The received value.
        received: f64,
    },
}

/// What one side of the probe is to do.
#[derive(Debug, Clone)]
pub struct ProbePlan {
    /// Number of markers N.
    pub markers: u64,
    /// Number of lockstep steps.
    pub steps: u64,
    /// This side's largest stable step, seconds.
    pub dt_s: f64,
    /// Deadline of each receive.
    pub step_timeout: Duration,
    /// Kill this process with SIGKILL at the start of this step (crash tests).
    pub die_at: Option<u64>,
    /// Check every received value (the fluid side skips it in benchmarks, where it would
    /// be timed; the cell side checks outside its timing window either way).
    pub verify: bool,
}

/// The cell → fluid payload of step `k`: `positions_m` then `forces_n` (6N values).
pub fn cell_payload(k: u64, n: usize, out: &mut Vec<f64>) {
    out.clear();
    out.resize(6 * n, 0.0);
    let (pos, force) = out.split_at_mut(3 * n);
    for i in 0..n {
        for c in 0..3 {
            pos[3 * i + c] = 1e-6 * (i as f64 + 0.1 * c as f64) + 1e-9 * k as f64;
            force[3 * i + c] = 1e-12 * (3 * i + c) as f64 + 1e-13 * k as f64;
        }
    }
}

/// The fluid's answer to positions and forces: `v = 2x + f` per component.
pub fn fluid_answer(positions_m: &[f64], forces_n: &[f64], out: &mut Vec<f64>) {
    out.clear();
    out.extend(positions_m.iter().zip(forces_n).map(|(x, f)| 2.0 * x + f));
}

/// A deterministic closed-fan topology over N markers (triangles `0, i, i+1`), N−2
/// triangles for N ≥ 3, none otherwise.
pub fn fan_topology(n: u64) -> Vec<u32> {
    let mut t = Vec::new();
    for i in 1..n.saturating_sub(1) {
        t.extend([0, i as u32, i as u32 + 1]);
    }
    t
}

fn compare(role: Participant, step: u64, expected: &[f64], received: &[f64]) -> Result<(), ProbeError> {
    for (index, (e, r)) in expected.iter().zip(received).enumerate() {
        if e.to_bits() != r.to_bits() {
            return Err(ProbeError::WrongValue { role, step, index, expected: *e, received: *r });
        }
    }
    Ok(())
}

fn die_now() -> ! {
    let pid = std::process::id().to_string();
    let _ = std::process::Command::new("kill").args(["-KILL", &pid]).status();
    std::thread::sleep(Duration::from_secs(5));
    std::process::abort()
}

/// The hello a probe side announces: both sides the same fan topology and `plan.dt_s`.
pub fn probe_hello(role: Participant, plan: &ProbePlan) -> (Hello, Vec<u32>) {
    let topo = fan_topology(plan.markers);
    (Hello::new(role, plan.markers, (topo.len() / 3) as u64, plan.dt_s), topo)
}

/// Runs one side of the probe on an open endpoint: handshake, then `plan.steps` lockstep
/// exchanges with every received value checked. `on_trip` is called on the cell side after
/// each completed round trip with its duration (send → answer received).
pub fn run<S: iceoryx2::service::Service>(ep: &mut Endpoint<S>, plan: &ProbePlan, mut on_trip: impl FnMut(u64, Duration)) -> Result<Agreement, ProbeError> {
    let role = ep.role();
    let (hello, topo) = probe_hello(role, plan);
    let agreement = ep.handshake(&hello, &topo)?;
    let n = plan.markers as usize;
    let dt = agreement.dt_s;
    let mut sent = Vec::with_capacity(6 * n);
    let mut answer = Vec::with_capacity(3 * n);
    for k in 0..plan.steps {
        if plan.die_at == Some(k) {
            die_now();
        }
        let t = k as f64 * dt;
        match role {
            Participant::Cell => {
                cell_payload(k, n, &mut sent);
                let t0 = Instant::now();
                ep.send_parts(k, t, &[&sent[..3 * n], &sent[3 * n..]])?;
                let got = ep.receive(k, t, plan.step_timeout)?;
                let trip = t0.elapsed();
                if plan.verify {
                    fluid_answer(&sent[..3 * n], &sent[3 * n..], &mut answer);
                    compare(role, k, &answer, got.payload())?;
                }
                drop(got);
                on_trip(k, trip);
            }
            Participant::Fluid | Participant::Recorder => {
                let got = ep.receive(k, t, plan.step_timeout)?;
                if plan.verify {
                    cell_payload(k, n, &mut sent);
                    compare(role, k, &sent, got.payload())?;
                }
                // answer straight from the received sample into the outgoing one (zero copy)
                let (x, f) = got.payload().split_at(3 * plan.markers as usize);
                ep.send_from_fn(k, t, |i| 2.0 * x[i] + f[i])?;
                drop(got);
            }
        }
    }
    Ok(agreement)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn payload_and_answer() {
        let mut p = Vec::new();
        cell_payload(3, 2, &mut p);
        assert_eq!(p.len(), 12);
        let mut v = Vec::new();
        fluid_answer(&p[..6], &p[6..], &mut v);
        assert_eq!(v.len(), 6);
        assert_eq!(v[0], 2.0 * p[0] + p[6]);
        assert_eq!(fan_topology(4), vec![0, 1, 2, 0, 2, 3]);
        assert!(fan_topology(1).is_empty());
    }
}
