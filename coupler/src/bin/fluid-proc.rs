//! `fluid-proc`: the plasma participant. Runs a fluid-only scene (`[fluid]`, backends
//! `channel`, `periodic-channel`, `shear`) by hand or under the `rbc` supervisor, or joins
//! a coupled run (`[coupling]` scenes, `--run-id` required) as the fluid side over the
//! iceoryx2 transport.
//!
//! Exit codes: 0 ok, 1 failed, 2 bad scene or arguments, 3 unstable.

use clap::Parser;
use scene::participant::{run_participant, ParticipantArgs};

#[derive(Parser)]
#[command(name = "fluid-proc", about = "Plasma solver: incompressible Navier-Stokes in microchannels (one participant of an rbc run)")]
struct Cli {
    #[command(flatten)]
    args: ParticipantArgs,
}

fn main() {
    let cli = Cli::parse();
    let run_id = cli.args.run_id.clone();
    run_participant("fluid-proc", &cli.args, |scene, scene_path, out| {
        if scene.coupling.is_some() {
            let id = run_id.as_deref().ok_or("a coupled scene needs --run-id (the same for both participants)")?;
            return coupler::coupled_run::run_fluid_participant(scene, scene_path, out, id);
        }
        fluid_proc::scene_run::run_fluid_scene(scene, scene_path, out).map_err(|e| e.to_string())
    })
}
