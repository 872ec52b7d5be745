//! `rbc-recorder`: the recorder participant of an `rbc run` that records (`--record`,
//! `--vtk`, or `[output]` in the scene). Started by the supervisor with the solvers'
//! arguments; writes `rbc-recorder.json` for it. `rbc-recorder --inspect FILE.rrd` prints
//! what a recording holds (entities, rows, timeline ranges).
//!
//! Exit codes: 0 ok, 1 failed (a file could not be written, a stream ended early),
//! 2 bad scene or arguments.

use clap::Parser;
use scene::participant::ParticipantArgs;

#[derive(Parser)]
#[command(name = "rbc-recorder", about = "Writes a run's frames into a rerun .rrd and VTK files (one participant of an rbc run)")]
struct Cli {
    /// Print the contents of a recording and exit.
    #[arg(long, value_name = "FILE.rrd", conflicts_with_all = ["scene", "out"])]
    inspect: Option<std::path::PathBuf>,
    #[command(flatten)]
    args: Option<ParticipantArgs>,
}

fn main() {
    let cli = Cli::parse();
    if let Some(path) = cli.inspect {
        match recorder::read::Recording::open(&path) {
            Ok(r) => {
                print!("{}", r.describe());
                return;
            }
            Err(e) => {
                eprintln!("rbc-recorder: error: {e}");
                std::process::exit(2);
            }
        }
    }
    let Some(args) = cli.args else {
        eprintln!("rbc-recorder: error: give --scene and --out (as rbc run does), or --inspect FILE.rrd");
        std::process::exit(2);
    };
    // The idle scheduling class: the recorder runs only on CPU time the solvers leave, and a
    // solver waking from its lockstep wait preempts it at once (nice 19 alone still cost the
    // solvers wake-up latency: +5 % wall on the reduced croissant). If that time is too
    // little it loses frames (counted); the solvers never slow down. Falls back to nice 19.
    // SAFETY: sched_setscheduler/setpriority on this process only, with a zeroed param.
    unsafe {
        let param: libc::sched_param = std::mem::zeroed();
        if libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) != 0 {
            libc::setpriority(libc::PRIO_PROCESS, 0, 19);
        }
    }
    let _ = ctrlc::set_handler(|| recorder::record::STOP.store(true, std::sync::atomic::Ordering::SeqCst));
    let run_id = args.run_id.clone();
    scene::participant::run_participant("rbc-recorder", &args, |scene, scene_path, out| {
        let id = run_id.as_deref().ok_or("the recorder needs --run-id (the run whose frames it records)")?;
        recorder::record::run_recorder(scene, scene_path, out, id)
    })
}
