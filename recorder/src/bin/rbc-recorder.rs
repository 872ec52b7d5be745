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

/// The recorder's nice value.
const RECORDER_NICE: i32 = 10;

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
    // A lower CPU priority (nice 10): where the solvers fill the cores the recorder takes a
    // small share and, if that is too little, loses frames (counted) rather than slowing
    // them. Not the idle class nor nice 19: starved outright (in parallel tests, on a busy
    // machine) it missed the solvers' bounded wait for their last frames and lost whole
    // stream ends; and neither made the solvers measurably faster (docs/recording.md).
    // SAFETY: setpriority on this process only, with valid constants.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, RECORDER_NICE);
    }
    let _ = ctrlc::set_handler(|| recorder::record::STOP.store(true, std::sync::atomic::Ordering::SeqCst));
    let run_id = args.run_id.clone();
    scene::participant::run_participant("rbc-recorder", &args, |scene, _scene_path, out| {
        let id = run_id.as_deref().ok_or("the recorder needs --run-id (the run whose frames it records)")?;
        recorder::record::run_recorder(scene, out, id).map_err(|e| e.to_string())
    })
}
