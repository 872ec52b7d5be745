//! `rbc`: validate a scene (`rbc check`) or run it (`rbc run`), starting exactly the
//! participants it needs and writing `DIR/summary.json`; draw a finished run's figures
//! (`rbc plot DIR`).
//!
//! Exit codes: 0 ok, 1 failed, 2 bad scene or arguments, 3 unstable.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "rbc", about = "Red blood cell in microchannels: scene checker and run supervisor")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Validate a scene and print what it derives (model parameters, mesh, stable step, processes).
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Override a scene key (dotted path, value with unit), repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
    },
    /// Run a scene; results and summary.json go to DIR.
    Run {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output directory (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// Override a scene key (dotted path, value with unit), repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Record the run into a rerun 0.36.3 file (starts the recorder; overrides
        /// `[output] record`; relative to the working directory).
        #[arg(long, value_name = "FILE.rrd")]
        record: Option<PathBuf>,
        /// Write ParaView files (.vtp membrane, .vti flow, .pvd collections) into DIR
        /// (starts the recorder; overrides `[output] vtk`).
        #[arg(long, value_name = "DIR")]
        vtk: Option<PathBuf>,
    },
    /// Draw the figures of a finished run as PNG and SVG into RUN_DIR/plots.
    Plot {
        /// A run's output directory (series.csv, stretch.csv or work_precision.csv).
        run_dir: PathBuf,
    },
}

fn main() {
    let mut cli = Cli::parse();
    if let Cmd::Run { overrides, record, vtk, .. } = &mut cli.command {
        // The flags become scene overrides with absolute paths, so every participant (and
        // summary.json's scene) sees the same [output].
        let absolute = |p: &PathBuf| std::env::current_dir().map(|d| d.join(p)).unwrap_or_else(|_| p.clone());
        if let Some(r) = record {
            overrides.push(format!("output.record={}", absolute(r).display()));
        }
        if let Some(v) = vtk {
            overrides.push(format!("output.vtk={}", absolute(v).display()));
        }
    }
    let (scene_path, overrides) = match &cli.command {
        Cmd::Check { scene, overrides } | Cmd::Run { scene, overrides, .. } => (scene, overrides),
        Cmd::Plot { run_dir } => match plot::plot_run(run_dir) {
            Ok(files) => {
                for f in files {
                    println!("{}", f.display());
                }
                return;
            }
            Err(e) => {
                eprintln!("rbc: error: {e}");
                std::process::exit(2);
            }
        },
    };
    let scene = match scene::load_scene(scene_path, overrides) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("rbc: error: {e}");
            std::process::exit(2);
        }
    };
    match &cli.command {
        Cmd::Check { .. } => match rbc::check::describe(&scene, scene_path) {
            Ok(text) => print!("{text}"),
            Err(e) => {
                eprintln!("rbc: error: {e}");
                std::process::exit(2);
            }
        },
        Cmd::Run { out, .. } => {
            if let Err(e) = rbc::check::preflight(&scene, scene_path) {
                eprintln!("rbc: error: {e}");
                std::process::exit(2);
            }
            if let Err(e) = std::fs::create_dir_all(out) {
                eprintln!("rbc: error: cannot create output directory {}: {e}", out.display());
                std::process::exit(1);
            }
            if let Err(e) = rbc::check::recording_preflight(&scene, out) {
                eprintln!("rbc: error: {e}");
                std::process::exit(2);
            }
            rbc::supervisor::handle_interrupts();
            match rbc::supervisor::run(&scene, scene_path, overrides, out) {
                Ok(summary) => {
                    println!("rbc: {} in {:.1} s, {} steps: {}", summary.status, summary.wall_time_s, summary.steps, summary.message);
                    println!("rbc: results in {} (summary.json)", out.display());
                    std::process::exit(summary.status.exit_code());
                }
                Err(e) => {
                    eprintln!("rbc: error: cannot write {}/summary.json: {e}", out.display());
                    std::process::exit(1);
                }
            }
        }
        Cmd::Plot { .. } => unreachable!("handled before the scene is loaded"),
    }
}
