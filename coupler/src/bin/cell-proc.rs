//! `cell-proc`: the cell participant. Runs a cell-only scene (the stretching test, a free
//! cell) by hand or under the `rbc` supervisor, or joins a coupled run (`[coupling]`
//! scenes, `--run-id` required) as the cell side over the iceoryx2 transport.
//!
//! Exit codes: 0 ok, 1 failed, 2 bad scene or arguments, 3 unstable.

use clap::Parser;
use scene::participant::{run_participant, ParticipantArgs};

#[derive(Parser)]
#[command(name = "cell-proc", about = "Red-blood-cell DPD membrane and cytosol solver (one participant of an rbc run)")]
struct Cli {
    #[command(flatten)]
    args: ParticipantArgs,
}

fn main() {
    let cli = Cli::parse();
    let run_id = cli.args.run_id.clone();
    run_participant("cell-proc", &cli.args, |scene, scene_path, out| {
        if scene.coupling.is_some() {
            let id = run_id.as_deref().ok_or("a coupled scene needs --run-id (the same for both participants)")?;
            return coupler::coupled_run::run_cell_participant(scene, out, id).map_err(|e| format!("scene {}: {e}", scene_path.display()));
        }
        cell_proc::report::run_cell_scene(scene, out).map_err(|e| format!("scene {}: {e}", scene_path.display()))
    })
}
