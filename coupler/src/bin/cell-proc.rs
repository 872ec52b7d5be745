//! `cell-proc`: the cell participant. Runs a cell-only scene (the stretching test, a free
//! cell) by hand or under the `rbc` supervisor, or joins a coupled run (`[coupling]`
//! scenes, `--run-id` required) as the cell side over the iceoryx2 transport.
//!
//! Exit codes: 0 ok, 1 failed, 2 bad scene or arguments, 3 unstable.

use clap::Parser;
use coupler::coupled_run::{participant_main, run_cell_alone, run_cell_participant};
use scene::participant::ParticipantArgs;

#[derive(Parser)]
#[command(name = "cell-proc", about = "Red-blood-cell DPD membrane and cytosol solver (one participant of an rbc run)")]
struct Cli {
    #[command(flatten)]
    args: ParticipantArgs,
}

fn main() {
    let named = |path: &std::path::Path, e: String| format!("scene {}: {e}", path.display());
    participant_main(
        "cell-proc",
        &Cli::parse().args,
        |scene, path, out, id, frames| run_cell_participant(scene, out, id, frames).map_err(|e| named(path, e)),
        |scene, path, out, frames_run| run_cell_alone(scene, out, frames_run).map_err(|e| named(path, e)),
    )
}
