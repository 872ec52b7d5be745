//! `fluid-proc`: the plasma participant. Runs a fluid-only scene (`[fluid]`, backend
//! `periodic-channel`, Stokes) by hand or under the `rbc` supervisor.
//!
//! Exit codes: 0 ok, 1 failed, 2 bad scene or arguments, 3 unstable.

use std::path::PathBuf;

use clap::Parser;
use scene::RunSummary;

#[derive(Parser)]
#[command(name = "fluid-proc", about = "Plasma solver: flow-rate-driven periodic channel (one participant of an rbc run)")]
struct Args {
    /// Scene file (TOML).
    #[arg(long)]
    scene: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Override a scene key: `--set fluid.cells=[8,24,20] --set 'fluid.duration=1 ms'`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Run as a participant of `rbc run`: write `fluid-proc.json` for the supervisor
    /// instead of `summary.json`.
    #[arg(long)]
    participant: bool,
    /// Run id given by the supervisor (used in the report).
    #[arg(long)]
    run_id: Option<String>,
}

fn main() {
    let args = Args::parse();
    let scene = match scene::load_scene(&args.scene, &args.overrides) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("fluid-proc: error: {e}");
            std::process::exit(2);
        }
    };
    if scene.cell.is_some() {
        eprintln!("fluid-proc: error: scene `{}`: has both [cell] and [fluid]: coupled runs arrive with the coupling issue", args.scene.display());
        std::process::exit(2);
    }
    if let Err(e) = fluid_proc::scene_run::preflight(&scene, &args.scene) {
        eprintln!("fluid-proc: error: {e}");
        std::process::exit(2);
    }
    if let Err(e) = std::fs::create_dir_all(&args.out) {
        eprintln!("fluid-proc: error: cannot create output directory {}: {e}", args.out.display());
        std::process::exit(1);
    }
    if let Some(id) = &args.run_id {
        eprintln!("fluid-proc: joining run {id}");
    }
    let report = match fluid_proc::scene_run::run_fluid_scene(&scene, &args.scene, &args.out) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("fluid-proc: error: {e}");
            std::process::exit(2);
        }
    };
    eprintln!("fluid-proc: {} after {} steps in {:.1} s: {}", report.status, report.steps, report.wall_time_s, report.message);
    let written = if args.participant {
        scene::write_json_atomic(&args.out.join("fluid-proc.json"), &report)
    } else {
        RunSummary {
            status: report.status,
            message: report.message.clone(),
            wall_time_s: report.wall_time_s,
            steps: report.steps,
            processes: vec!["fluid-proc".into()],
            scene: serde_json::to_value(&scene).unwrap_or_default(),
            results: serde_json::json!({ "fluid-proc": report.results }),
        }
        .write(&args.out)
    };
    if let Err(e) = written {
        eprintln!("fluid-proc: error: cannot write the report in {}: {e}", args.out.display());
        std::process::exit(1);
    }
    std::process::exit(report.status.exit_code());
}
