//! The command line and the end-of-run contract shared by every participant binary
//! (`cell-proc`, `fluid-proc`): the same arguments, the same report files, the same exit
//! codes (0 ok, 1 failed, 2 bad scene or arguments, 3 unstable).

use std::path::{Path, PathBuf};

use crate::{ParticipantReport, RunSummary, Scene};

/// A process of a run: the one enum for the participants' roles, used by the supervisor
/// (which to start), the coupling transport (who sends what) and the reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Participant {
    /// The cell solver (`cell-proc`); in a coupled run the membrane side: sends marker
    /// positions and forces, receives velocities.
    Cell,
    /// The plasma solver (`fluid-proc`); in a coupled run the plasma side: receives
    /// positions and forces, answers velocities.
    Fluid,
    /// The recorder (`rbc-recorder`): only when the scene records (`[output] record` or
    /// `vtk`, or `rbc run --record/--vtk`); it subscribes to frames and takes no part in
    /// the lockstep.
    Recorder,
}

impl Participant {
    /// Lower-case role name used in messages, service and node names (`cell`, `fluid`,
    /// `recorder`).
    pub fn name(self) -> &'static str {
        match self {
            Participant::Cell => "cell",
            Participant::Fluid => "fluid",
            Participant::Recorder => "recorder",
        }
    }

    /// The process binary, also the name of its report (`<binary>.json`) and its key in
    /// `summary.json`.
    pub fn binary(self) -> &'static str {
        match self {
            Participant::Cell => "cell-proc",
            Participant::Fluid => "fluid-proc",
            Participant::Recorder => "rbc-recorder",
        }
    }

    /// The participants a scene starts: exactly those it needs. A scene with a cell and no
    /// fluid (the stretching test) starts `cell-proc` alone, a fluid-only scene `fluid-proc`
    /// alone, a coupled scene both; the recorder joins only a scene that records.
    pub fn of_scene(scene: &Scene) -> Vec<Participant> {
        let mut p = Vec::new();
        if scene.cell.is_some() {
            p.push(Participant::Cell);
        }
        if scene.fluid.is_some() {
            p.push(Participant::Fluid);
        }
        if scene.output.records() {
            p.push(Participant::Recorder);
        }
        p
    }
}

impl std::fmt::Display for Participant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A participant name that is none of `cell`, `fluid`, `recorder`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown participant `{0}`; expected `cell`, `fluid` or `recorder`")]
pub struct UnknownParticipant(pub String);

impl std::str::FromStr for Participant {
    type Err = UnknownParticipant;
    fn from_str(s: &str) -> Result<Participant, UnknownParticipant> {
        match s {
            "cell" => Ok(Participant::Cell),
            "fluid" => Ok(Participant::Fluid),
            "recorder" => Ok(Participant::Recorder),
            other => Err(UnknownParticipant(other.to_string())),
        }
    }
}

/// Arguments of a participant binary (flatten into the binary's own clap parser).
#[derive(Debug, Clone, clap::Args)]
pub struct ParticipantArgs {
    /// Scene file (TOML).
    #[arg(long)]
    pub scene: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Override a scene key (dotted path, value with its unit), repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Run as a participant of `rbc run`: write `<name>.json` for the supervisor instead
    /// of `summary.json`.
    #[arg(long)]
    pub participant: bool,
    /// Run id given by the supervisor.
    #[arg(long)]
    pub run_id: Option<String>,
    /// Publish recording frames for the run's recorder participant (set by `rbc run` when
    /// the scene records; needs `--run-id`). Without it the solver publishes nothing.
    #[arg(long)]
    pub frames: bool,
    /// Continue a coupled run from this checkpoint folder (`RUN/checkpoints/step-N`): a
    /// resume when RUN is `--out`, a branch into `--out` otherwise (set by `rbc run
    /// --resume` and `rbc run --from`).
    #[arg(long, value_name = "DIR")]
    pub resume_from: Option<PathBuf>,
}

/// Loads the scene, runs `run(scene, scene_path, out_dir)` and writes its report: as
/// `<name>.json` under the supervisor, as `summary.json` by hand. `run` returns `Err` for
/// a scene this participant cannot run (exit code 2; the error's `Display` is printed).
/// Never returns.
pub fn run_participant<E: std::fmt::Display>(name: &str, args: &ParticipantArgs, run: impl FnOnce(&Scene, &Path, &Path) -> Result<ParticipantReport, E>) -> ! {
    let scene = match crate::load_scene(&args.scene, &args.overrides) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{name}: error: {e}");
            std::process::exit(2);
        }
    };
    if let Err(e) = std::fs::create_dir_all(&args.out) {
        eprintln!("{name}: error: cannot create output directory {}: {e}", args.out.display());
        std::process::exit(1);
    }
    if let Some(id) = &args.run_id {
        eprintln!("{name}: joining run {id}");
    }
    let report = match run(&scene, &args.scene, &args.out) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{name}: error: {e}");
            std::process::exit(2);
        }
    };
    eprintln!("{name}: {} after {} steps in {:.1} s: {}", report.status, report.steps, report.wall_time_s, report.message);
    let written = if args.participant {
        crate::write_json_atomic(&args.out.join(format!("{name}.json")), &report)
    } else {
        // The same shape as the supervisor's summary: results keyed by participant.
        RunSummary {
            status: report.status,
            message: format!("{name}: {}", report.message),
            wall_time_s: report.wall_time_s,
            steps: report.steps,
            processes: vec![name.to_string()],
            scene: serde_json::to_value(&scene).unwrap_or_default(),
            results: serde_json::json!({ name: report.results }),
            continued: None,
        }
        .write(&args.out)
    };
    if let Err(e) = written {
        eprintln!("{name}: error: cannot write the report in {}: {e}", args.out.display());
        std::process::exit(1);
    }
    std::process::exit(report.status.exit_code());
}
