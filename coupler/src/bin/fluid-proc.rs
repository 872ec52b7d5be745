//! `fluid-proc`: the plasma participant. Runs a fluid-only scene (`[fluid]`, backends
//! `channel`, `periodic-channel`, `shear`) by hand or under the `rbc` supervisor, or joins
//! a coupled run (`[coupling]` scenes, `--run-id` required) as the fluid side over the
//! iceoryx2 transport.
//!
//! Exit codes: 0 ok, 1 failed, 2 bad scene or arguments, 3 unstable.

use clap::Parser;
use coupler::coupled_run::{participant_main, run_fluid_participant};
use scene::participant::ParticipantArgs;

#[derive(Parser)]
#[command(name = "fluid-proc", about = "Plasma solver: incompressible Navier-Stokes in microchannels (one participant of an rbc run)")]
struct Cli {
    #[command(flatten)]
    args: ParticipantArgs,
}

fn main() {
    participant_main(
        "fluid-proc",
        &Cli::parse().args,
        run_fluid_participant,
        |scene, path, out, _| fluid_proc::scene_run::run_fluid_scene(scene, path, out).map_err(|e| e.to_string()),
    )
}
