//! `fluid-proc`: the plasma participant. Runs a fluid-only scene (`[fluid]`, backend
//! `periodic-channel`, Stokes) by hand or under the `rbc` supervisor.
//!
//! Exit codes: 0 ok, 1 failed, 2 bad scene or arguments, 3 unstable.

use clap::Parser;
use scene::participant::{run_participant, ParticipantArgs};

#[derive(Parser)]
#[command(name = "fluid-proc", about = "Plasma solver: flow-rate-driven periodic channel (one participant of an rbc run)")]
struct Cli {
    #[command(flatten)]
    args: ParticipantArgs,
}

fn main() {
    let cli = Cli::parse();
    // Scenes with both [cell] and [fluid] are refused by the scene validation (exit 2).
    run_participant("fluid-proc", &cli.args, |scene, scene_path, out| {
        fluid_proc::scene_run::run_fluid_scene(scene, scene_path, out).map_err(|e| e.to_string())
    })
}
