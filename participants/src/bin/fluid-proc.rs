//! `fluid-proc`: the plasma participant. Runs a fluid-only scene (`[fluid]`, backends
//! `channel`, `periodic-channel`, `shear`) by hand or under the `rbc` supervisor, or joins
//! a coupled run (`[coupling]` scenes, `--run-id` required) as the fluid side over the
//! iceoryx2 transport.
//!
//! Exit codes: 0 ok, 1 failed, 2 bad scene or arguments, 3 unstable.

use clap::Parser;
use scene::participant::ParticipantArgs;
use scene::Participant;

#[derive(Parser)]
#[command(name = "fluid-proc", about = "Plasma solver: incompressible Navier-Stokes in microchannels (one participant of an rbc run)")]
struct Cli {
    #[command(flatten)]
    args: ParticipantArgs,
}

fn main() {
    participants::participant_main(Participant::Fluid, &Cli::parse().args, participants::fluid::run_fluid_participant, participants::run_fluid_alone)
}
