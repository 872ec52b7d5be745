//! `cell-proc`: the cell participant. Runs a cell-only scene (the stretching test, a free
//! cell) by hand or under the `rbc` supervisor, or joins a coupled run (`[coupling]`
//! scenes, `--run-id` required) as the cell side over the iceoryx2 transport.
//!
//! Exit codes: 0 ok, 1 failed, 2 bad scene or arguments, 3 unstable.

use clap::Parser;
use scene::participant::ParticipantArgs;
use scene::Participant;

#[derive(Parser)]
#[command(name = "cell-proc", about = "Red-blood-cell DPD membrane and cytosol solver (one participant of an rbc run)")]
struct Cli {
    #[command(flatten)]
    args: ParticipantArgs,
}

fn main() {
    participants::participant_main(Participant::Cell, &Cli::parse().args, participants::cell::run_cell_participant, participants::run_cell_alone)
}
