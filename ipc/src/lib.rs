//! # ipc — everything that crosses a process boundary, over iceoryx2
//!
//! The only crate of the workspace that links iceoryx2. It moves bytes and checks that
//! both sides of a run agree; it knows no physics.
//!
//! - [`protocol`]: the coupling's wire types ([`protocol::Hello`], [`protocol::StepHeader`])
//!   and [`protocol::PROTOCOL_VERSION`];
//! - [`transport`]: the lockstep [`transport::Endpoint`] of one side of a coupled run —
//!   per-run naming and cleanup, the handshake that *verifies* that both sides derived the
//!   same coupling plan (protocol version, marker count, topology, Δt bit for bit), the
//!   per-step send and receive with deadlines and peer-death detection, typed errors;
//! - [`frames`]: the recording frame streams (one never-waiting publisher per solver, the
//!   recorder's subscriber) and their typed layouts;
//! - [`probe`]: a synthetic participant pair that exercises the transport in tests and
//!   benchmarks (`rbc-transport-probe`).

mod failure;
pub mod frames;
pub mod probe;
pub mod protocol;
pub mod transport;
