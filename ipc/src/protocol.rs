//! The coupling protocol's wire types, defined once for every participant.
//!
//! Every type here is `#[repr(C)]`, self-contained (no pointers, no `Drop`) and
//! [`ZeroCopySend`], so it lives directly in iceoryx2 shared memory. Each has a stable
//! `#[type_name]`: iceoryx2 matches services on the type *name*, size and alignment, and the
//! name must not depend on the Rust module path. All quantities are SI, with the unit in the
//! field name.
//!
//! Two messages exist (see `docs/coupling.md` for the sequences):
//!
//! * [`Hello`] — sent once by each side before the first step, as the user header of a
//!   `[u32]` sample whose payload is the membrane topology (triangle vertex indices, three
//!   per triangle; empty from the fluid side), then once more as an acknowledgement
//!   ([`HELLO_STAGE_ACK`]). Its layout and service names are **frozen
//!   across protocol versions** so that a version mismatch is always detected and reported
//!   instead of surfacing as an incompatible-type failure.
//! * [`StepHeader`] — the user header of every per-step `[f64]` sample. Payloads, sized at
//!   run time from the agreed marker count N:
//!   - cell → fluid: `6N` values, `positions_m` (3N, `x0 y0 z0 x1 …`) followed by `forces_n`
//!     (3N, same order) — one slice, one sample, one wake-up per step;
//!   - fluid → cell: `3N` values, `velocities_m_s` (`u0 v0 w0 u1 …`).
//!
//!   A step is one such pair, or several when the cell iterates its membrane viscosity
//!   through the plasma (`coupling.viscous_exchanges`): [`StepHeader::attempt`] counts the
//!   step's pairs from 0, and a further attempt makes the fluid take back its step and make
//!   it again with the new forces. The fluid answers with the attempt it was sent. After
//!   its last step such a cell sends one more sample, of step `steps` (one past the last),
//!   attempt 0 and zero forces: "the last step is accepted"; the fluid does not answer it.
//!
//! The data services' names carry [`PROTOCOL_VERSION`]; a change of [`StepHeader`] or of a
//! payload layout must bump it.

use iceoryx2::prelude::*;

/// Version of the coupling protocol (the per-step messages and their layout, and what the
/// handshake checks). Both sides must agree exactly; [`Hello::protocol_version`] carries
/// it. Version 2: both sides derive the coupling plan and the handshake verifies it (the
/// same Δt bit for bit, the same marker count and topology) instead of choosing the step.
/// Version 3: [`StepHeader::attempt`], several exchanges per step.
pub const PROTOCOL_VERSION: u32 = 3;

/// Bytes reserved for the run id in [`Hello`] and [`StepHeader`] (zero padded).
pub const RUN_ID_CAPACITY: usize = 64;

/// Longest run id accepted (characters `A–Z a–z 0–9 _ -`). Shorter than
/// [`RUN_ID_CAPACITY`] because the id also becomes part of shared-memory file names.
pub const RUN_ID_MAX_LEN: usize = 40;

/// Number of `f64` values per marker in the cell → fluid payload (position and force).
pub const CELL_VALUES_PER_MARKER: usize = 6;

/// Number of `f64` values per marker in the fluid → cell payload (velocity).
pub const FLUID_VALUES_PER_MARKER: usize = 3;

/// [`Hello::stage`] of the hello proper.
pub const HELLO_STAGE_HELLO: u32 = 0;

/// [`Hello::stage`] of the acknowledgement: "I hold your hello" (same fields as the hello,
/// empty topology). A side evaluates the handshake only after the peer's acknowledgement,
/// so both sides always see both hellos and reach the same verdict.
pub const HELLO_STAGE_ACK: u32 = 1;

pub use scene::Participant;

/// What the coupling protocol knows of a [`Participant`]: its wire code, its peer and its
/// payload width. Only [`Participant::Cell`] and [`Participant::Fluid`] take part in the
/// lockstep; the transport refuses [`Participant::Recorder`] when an endpoint opens.
pub trait WireRole: Sized {
    /// The other side of the pair (the recorder has none and is its own).
    fn peer(self) -> Participant;
    /// The code on the wire (`1` cell, `2` fluid; `0` is never valid, the recorder has none).
    fn code(self) -> u32;
    /// The participant of a wire code, `None` for an unknown code.
    fn from_code(code: u32) -> Option<Participant>;
    /// `f64` values per marker in the payload this side *sends* (0: the recorder).
    fn values_per_marker(self) -> usize;
}

impl WireRole for Participant {
    fn peer(self) -> Participant {
        match self {
            Participant::Cell => Participant::Fluid,
            Participant::Fluid => Participant::Cell,
            Participant::Recorder => Participant::Recorder,
        }
    }

    fn code(self) -> u32 {
        match self {
            Participant::Cell => 1,
            Participant::Fluid => 2,
            Participant::Recorder => 0,
        }
    }

    fn from_code(code: u32) -> Option<Participant> {
        match code {
            1 => Some(Participant::Cell),
            2 => Some(Participant::Fluid),
            _ => None,
        }
    }

    fn values_per_marker(self) -> usize {
        match self {
            Participant::Cell => CELL_VALUES_PER_MARKER,
            Participant::Fluid => FLUID_VALUES_PER_MARKER,
            Participant::Recorder => 0,
        }
    }
}

/// A run id as carried on the wire: UTF-8 bytes, zero padded to [`RUN_ID_CAPACITY`].
pub type RunIdBytes = [u8; RUN_ID_CAPACITY];

/// Encodes a run id (truncated to [`RUN_ID_CAPACITY`] bytes; ids are validated to be
/// shorter by the transport).
pub fn encode_run_id(run_id: &str) -> RunIdBytes {
    let mut out = [0u8; RUN_ID_CAPACITY];
    let b = run_id.as_bytes();
    let n = b.len().min(RUN_ID_CAPACITY);
    out[..n].copy_from_slice(&b[..n]);
    out
}

/// Decodes a wire run id (up to the first zero byte; invalid UTF-8 is replaced).
pub fn decode_run_id(bytes: &RunIdBytes) -> String {
    let n = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    String::from_utf8_lossy(&bytes[..n]).into_owned()
}

/// The handshake message, one from each side before the first step.
///
/// Sent as the user header of a `[u32]` sample carrying the membrane topology
/// (`3 × triangle_count` vertex indices of the sender's plan; both sides send it).
/// The layout is frozen across protocol versions (see the module docs). The identity
/// fields (`protocol_version`, `run_id`, `pid`, `node_id_*`) are filled in by the transport.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("rbc.coupling.Hello")]
pub struct Hello {
    /// The sender's [`PROTOCOL_VERSION`].
    pub protocol_version: u32,
    /// The sender's [`WireRole::code`].
    pub role: u32,
    /// The run this hello belongs to ([`encode_run_id`]).
    pub run_id: RunIdBytes,
    /// Process id of the sender (for messages).
    pub pid: u32,
    /// [`HELLO_STAGE_HELLO`] for the hello itself, [`HELLO_STAGE_ACK`] for the
    /// acknowledgement each side sends once it holds the peer's hello.
    pub stage: u32,
    /// Low 64 bits of the sender's iceoryx2 node id (liveness checks look it up).
    pub node_id_lo: u64,
    /// High 64 bits of the sender's iceoryx2 node id.
    pub node_id_hi: u64,
    /// Number of Lagrangian markers (membrane vertices) the sender expects to exchange.
    pub marker_count: u64,
    /// Number of membrane triangles in the topology payload.
    pub triangle_count: u64,
    /// The coupled time step of the sender's plan, seconds; both sides must hold the same
    /// value bit for bit.
    pub dt_s: f64,
}

impl Default for Hello {
    fn default() -> Self {
        Hello {
            protocol_version: 0,
            role: 0,
            run_id: [0; RUN_ID_CAPACITY],
            pid: 0,
            stage: HELLO_STAGE_HELLO,
            node_id_lo: 0,
            node_id_hi: 0,
            marker_count: 0,
            triangle_count: 0,
            dt_s: 0.0,
        }
    }
}

impl Hello {
    /// A hello for `role` at the current [`PROTOCOL_VERSION`]; the transport fills in the
    /// identity fields.
    pub fn new(role: Participant, marker_count: u64, triangle_count: u64, dt_s: f64) -> Hello {
        Hello { protocol_version: PROTOCOL_VERSION, role: role.code(), marker_count, triangle_count, dt_s, ..Hello::default() }
    }

    /// The sender's iceoryx2 node id.
    pub fn node_id(&self) -> u128 {
        (self.node_id_hi as u128) << 64 | self.node_id_lo as u128
    }

    /// The sender's role, `None` for an invalid code.
    pub fn role(&self) -> Option<Participant> {
        Participant::from_code(self.role)
    }
}

/// The header of every per-step sample, in both directions.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("rbc.coupling.StepHeader.v1")]
pub struct StepHeader {
    /// The sender's [`PROTOCOL_VERSION`].
    pub protocol_version: u32,
    /// The sender's [`WireRole::code`].
    pub sender_role: u32,
    /// The run ([`encode_run_id`]).
    pub run_id: RunIdBytes,
    /// Step index, counted from 0; the receiver checks it against the step it expects.
    pub step: u64,
    /// Simulation time of the step, seconds; the receiver checks it too.
    pub time_s: f64,
    /// Number of markers N; the payload holds `6N` (cell → fluid) or `3N` (fluid → cell) values.
    pub marker_count: u64,
    /// The step's exchange, from 0 (module docs): above 0, the fluid makes the step again.
    pub attempt: u32,
    /// Zero (keeps the header a multiple of 8 bytes).
    pub reserved: u32,
}

impl Default for StepHeader {
    fn default() -> Self {
        StepHeader { protocol_version: 0, sender_role: 0, run_id: [0; RUN_ID_CAPACITY], step: 0, time_s: 0.0, marker_count: 0, attempt: 0, reserved: 0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_are_fixed() {
        // Changing these sizes changes the wire format: bump PROTOCOL_VERSION (StepHeader)
        // or never (Hello: frozen).
        assert_eq!(std::mem::size_of::<Hello>(), 4 + 4 + 64 + 4 + 4 + 8 * 5);
        assert_eq!(std::mem::align_of::<Hello>(), 8);
        assert_eq!(std::mem::size_of::<StepHeader>(), 4 + 4 + 64 + 8 * 3 + 4 + 4);
        assert_eq!(std::mem::align_of::<StepHeader>(), 8);
    }

    #[test]
    fn run_id_round_trip() {
        let b = encode_run_id("run-42_a");
        assert_eq!(decode_run_id(&b), "run-42_a");
        assert_eq!(decode_run_id(&[0; RUN_ID_CAPACITY]), "");
    }

    #[test]
    fn roles() {
        for r in [Participant::Cell, Participant::Fluid] {
            assert_eq!(Participant::from_code(r.code()), Some(r));
            assert_eq!(r.name().parse::<Participant>().unwrap(), r);
            assert_eq!(r.peer().peer(), r);
        }
        assert_eq!(Participant::from_code(0), None);
        assert!("air".parse::<Participant>().is_err());
    }

    #[test]
    fn node_id_split() {
        let mut h = Hello::new(Participant::Cell, 3, 1, 1e-6);
        let id: u128 = 0x0123_4567_89ab_cdef_fedc_ba98_7654_3210;
        h.node_id_lo = id as u64;
        h.node_id_hi = (id >> 64) as u64;
        assert_eq!(h.node_id(), id);
    }
}
