//! `cell-proc`: the cell participant. Runs a cell-only scene (the stretching test, a free
//! cell) by hand or under the `rbc` supervisor.
//!
//! Exit codes: 0 ok, 1 failed, 2 bad scene or arguments, 3 unstable.

use std::path::PathBuf;

use clap::Parser;
use scene::RunSummary;

#[derive(Parser)]
#[command(name = "cell-proc", about = "Red-blood-cell DPD membrane and cytosol solver (one participant of an rbc run)")]
struct Args {
    /// Scene file (TOML).
    #[arg(long)]
    scene: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Override a scene key: `--set cell.vertices=1000 --set stretch.max_force="400 pN"`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Run as a participant of `rbc run`: write `cell-proc.json` for the supervisor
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
            eprintln!("cell-proc: error: {e}");
            std::process::exit(2);
        }
    };
    if let Err(e) = std::fs::create_dir_all(&args.out) {
        eprintln!("cell-proc: error: cannot create output directory {}: {e}", args.out.display());
        std::process::exit(1);
    }
    if let Some(id) = &args.run_id {
        eprintln!("cell-proc: joining run {id}");
    }
    let report = match cell_proc::report::run_cell_scene(&scene, &args.out) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("cell-proc: error: scene {}: {e}", args.scene.display());
            std::process::exit(2);
        }
    };
    eprintln!("cell-proc: {} after {} steps in {:.1} s: {}", report.status, report.steps, report.wall_time_s, report.message);
    let written = if args.participant {
        scene::write_json_atomic(&args.out.join("cell-proc.json"), &report)
    } else {
        RunSummary {
            status: report.status,
            message: report.message.clone(),
            wall_time_s: report.wall_time_s,
            steps: report.steps,
            processes: vec!["cell-proc".into()],
            scene: serde_json::to_value(&scene).unwrap_or_default(),
            results: report.results.clone(),
        }
        .write(&args.out)
    };
    if let Err(e) = written {
        eprintln!("cell-proc: error: cannot write the report in {}: {e}", args.out.display());
        std::process::exit(1);
    }
    std::process::exit(report.status.exit_code());
}
