//! The per-step exchange: send a payload (header + values + one notification) and receive
//! the peer's, its header checked against the expected step, time and plan.

use std::mem::MaybeUninit;
use std::time::{Duration, Instant};

use iceoryx2::sample::Sample;

use super::{Endpoint, Incoming, TransportError};
use crate::protocol::{decode_run_id, StepHeader, WireRole};

impl<S: iceoryx2::service::Service> Endpoint<S> {
    fn usage(&self, detail: String) -> TransportError {
        TransportError::Usage { run_id: self.names.run_id.clone(), role: self.role, detail }
    }

    /// Sends this side's payload of `step` at simulation time `time_s` (seconds): `6N`
    /// values (positions then forces) from the cell, `3N` velocities from the fluid; then
    /// wakes the peer. Steps must follow each other (`step` = previous + 1).
    pub fn send(&mut self, step: u64, time_s: f64, payload: &[f64]) -> Result<(), TransportError> {
        self.send_parts(step, time_s, &[payload])
    }

    /// Like [`Endpoint::send`], as exchange `attempt` of the step ([`StepHeader::attempt`]):
    /// attempt 0 of the next step, or the next attempt of the step last sent.
    pub fn send_attempt(&mut self, step: u64, attempt: u32, time_s: f64, payload: &[f64]) -> Result<(), TransportError> {
        self.send_parts_attempt(step, attempt, time_s, &[payload])
    }

    /// Like [`Endpoint::send`], the payload given as consecutive parts (for instance
    /// `&[positions_m, forces_n]`), copied once, straight into shared memory.
    pub fn send_parts(&mut self, step: u64, time_s: f64, parts: &[&[f64]]) -> Result<(), TransportError> {
        self.send_parts_attempt(step, 0, time_s, parts)
    }

    /// Like [`Endpoint::send_parts`], as exchange `attempt` of the step
    /// ([`Endpoint::send_attempt`]).
    pub fn send_parts_attempt(&mut self, step: u64, attempt: u32, time_s: f64, parts: &[&[f64]]) -> Result<(), TransportError> {
        let len: usize = parts.iter().map(|p| p.len()).sum();
        self.send_impl(step, attempt, time_s, Some(len), |dst| {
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
        self.send_impl(step, 0, time_s, None, |dst| {
            for (i, d) in dst.iter_mut().enumerate() {
                d.write(value(i));
            }
        })
    }

    /// Loans a sample of this side's payload length, lets `fill` write every element, sends
    /// it and wakes the peer. `len` is the caller's payload length, checked if given.
    fn send_impl(
        &mut self,
        step: u64,
        attempt: u32,
        time_s: f64,
        len: Option<usize>,
        fill: impl FnOnce(&mut [MaybeUninit<f64>]),
    ) -> Result<(), TransportError> {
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
        let follows = match self.last_sent {
            None => attempt == 0,
            Some((last, _)) if attempt == 0 => step == last + 1,
            Some((last, last_attempt)) => step == last && attempt == last_attempt + 1,
        };
        if !follows {
            let last = self.last_sent.map_or("nothing".to_string(), |(s, a)| format!("step {s} attempt {a}"));
            return Err(self.usage(format!("step {step} attempt {attempt} sent after {last}; steps must follow each other, and a step's attempts too")));
        }
        let header = StepHeader {
            protocol_version: self.options.protocol_version,
            sender_role: self.role.code(),
            run_id: self.run_id_bytes,
            step,
            time_s,
            marker_count: n as u64,
            attempt,
            reserved: 0,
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
        self.last_sent = Some((step, attempt));
        Ok(())
    }

    /// Waits up to `timeout` for the peer's sample of `expected_step` and checks its header:
    /// the step and the time (`expected_time_s`, within 10⁻⁶ dt + 10⁻⁹ |t|) must match, and
    /// so must run id, protocol version, marker count and payload length; any mismatch is an
    /// error naming both values. A dead or departed peer ends the wait within one
    /// [`Options::liveness_interval`].
    pub fn receive(&mut self, expected_step: u64, expected_time_s: f64, timeout: Duration) -> Result<Incoming<S>, TransportError> {
        self.receive_one_of(&[(expected_step, expected_time_s)], timeout)
    }

    /// Like [`Endpoint::receive`], accepting a sample of any of the `expected` (step, time)
    /// pairs, the first of which a mismatch names: the fluid side of a run whose steps
    /// iterate waits for a further attempt of its step or the next step. The header says
    /// which came ([`Incoming::header`]).
    pub fn receive_one_of(&mut self, expected: &[(u64, f64)], timeout: Duration) -> Result<Incoming<S>, TransportError> {
        let Some(&(expected_step, _)) = expected.first() else {
            return Err(self.usage("receive with no expected step".into()));
        };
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
                let step = sample.user_header().step;
                let (step, time_s) = expected.iter().copied().find(|e| e.0 == step).unwrap_or(expected[0]);
                self.check_sample(&sample, step, time_s, n, dt)?;
                self.last_received = Some(step);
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
                    also: expected.get(1).map(|e| e.0),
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
}
