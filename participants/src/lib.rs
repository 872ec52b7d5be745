//! # participants — the process binaries `cell-proc` and `fluid-proc`
//!
//! Each binary runs a scene stand-alone (a cell-only scene: the stretching test or a free
//! cell; a fluid-only scene) or joins a coupled run as one side ([`cell`], [`fluid`]) over
//! the iceoryx2 link ([`link`]), publishing recording frames when the run records
//! ([`feed`]). The physics is in `cell-proc`, `fluid-proc` and `coupling`; the transport in
//! `ipc`; this crate only drives them and writes the files and the report.
//!
//! Exit codes (every participant): 0 ok, 1 failed, 2 bad scene or arguments, 3 unstable.

pub mod cell;
pub mod feed;
pub mod fluid;
pub mod link;
mod progress;

use std::path::{Path, PathBuf};
use std::time::Instant;

use coupling::step::CoupledError;
use scene::participant::ParticipantArgs;
use scene::{Participant, ParticipantReport, Scene, Status};

/// Why a participant cannot run its scene (exit code 2, or 1 for files it cannot write).
#[derive(Debug, thiserror::Error)]
pub enum ParticipantError {
    /// The coupled scene has no plan.
    #[error(transparent)]
    Plan(#[from] coupling::PlanError),
    /// The cell model or the cell-only run could not be set up.
    #[error(transparent)]
    Cell(#[from] cell_proc::model::ModelError),
    /// The scene is not one this participant runs.
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
    /// A checkpoint to continue from that cannot be used (unreadable, of another scene,
    /// code or step).
    #[error("{0}")]
    Checkpoint(String),
    /// An output file cannot be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

impl From<scene::checkpoint::CheckpointError> for ParticipantError {
    fn from(e: scene::checkpoint::CheckpointError) -> Self {
        ParticipantError::Checkpoint(e.to_string())
    }
}

/// A participant of `rbc run` is killed when its supervisor dies (`kill -9` of `rbc`, or a
/// batch system ending the job step at the supervisor): left running, an orphan would finish
/// a run nobody watches or would race a `--resume` of the same folder. The run is then
/// continued from its last checkpoint.
fn die_with_supervisor() {
    // SAFETY: prctl(2) with PR_SET_PDEATHSIG and a signal number; getppid(2) has no
    // preconditions.
    unsafe {
        let parent = libc::getppid();
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong);
        // The supervisor may have died before the call: then the parent is no longer it.
        if libc::getppid() != parent {
            std::process::exit(1);
        }
    }
}

/// The message of a file that could not be written.
pub(crate) fn write_failure(path: &Path, e: &std::io::Error) -> String {
    format!("cannot write {}: {e}", path.display())
}

/// A participant's report.
pub(crate) fn report(who: Participant, status: Status, message: String, steps: u64, start: Instant, results: serde_json::Value) -> ParticipantReport {
    ParticipantReport { participant: who.binary().into(), status, message, steps, wall_time_s: start.elapsed().as_secs_f64(), results }
}

/// A check is `unstable`, anything else (the link, set-up, files) `failed`.
pub(crate) fn status_of(e: &CoupledError) -> Status {
    if e.is_instability() {
        Status::Unstable
    } else {
        Status::Failed
    }
}

/// What a participant's report says of its recording frames: null when it published
/// none (no recorder in the run), else the publisher's counts or why the feed failed.
pub(crate) fn frames_report(asked: bool, stats: Option<ipc::frames::FrameStats>, error: Option<feed::FeedError>) -> serde_json::Value {
    match (asked, stats, error) {
        (false, _, _) => serde_json::Value::Null,
        (true, Some(s), _) => serde_json::to_value(s).unwrap_or_default(),
        (true, None, e) => serde_json::json!({ "error": e.map_or_else(|| "the run ended before its feed opened".into(), |e| e.to_string()) }),
    }
}

/// What a participant binary runs: a coupled side (`scene, scene_path, out, run_id,
/// frames, resume_from`) or a stand-alone scene (`scene, scene_path, out, frames_run`).
type Coupled = fn(&Scene, &Path, &Path, &str, bool, Option<&Path>) -> Result<ParticipantReport, ParticipantError>;
/// See [`Coupled`]; the last argument is `resume_from`.
type Alone = fn(&Scene, &Path, &Path, Option<&str>, Option<&Path>) -> Result<ParticipantReport, ParticipantError>;

/// The `main` of a participant binary: parses the shared arguments and runs the scene
/// coupled (`[coupling]`, `--run-id` required) or stand-alone. Never returns.
pub fn participant_main(who: Participant, args: &ParticipantArgs, coupled: Coupled, alone: Alone) -> ! {
    if args.participant {
        die_with_supervisor();
    }
    let run_id = args.run_id.clone();
    let frames = args.frames;
    let resume_from = args.resume_from.clone();
    scene::participant::run_participant(who.binary(), args, |scene, scene_path, out| {
        let named = |e: ParticipantError| format!("scene {}: {e}", scene_path.display());
        if scene.coupling.is_some() {
            let id = run_id.as_deref().ok_or("a coupled scene needs --run-id (the same for both participants)")?;
            return coupled(scene, scene_path, out, id, frames, resume_from.as_deref()).map_err(named);
        }
        if frames && run_id.is_none() {
            return Err("--frames needs --run-id (the recorder's run)".into());
        }
        alone(scene, scene_path, out, run_id.as_deref().filter(|_| frames), resume_from.as_deref()).map_err(named)
    })
}

/// A cell-only scene (free cell or stretching test), publishing recording frames into
/// run `frames_run` when given ([`feed::StandaloneCellFeed`]).
pub fn run_cell_alone(
    scene: &Scene,
    _scene_path: &Path,
    out: &Path,
    frames_run: Option<&str>,
    resume_from: Option<&Path>,
) -> Result<ParticipantReport, ParticipantError> {
    let Some(run_id) = frames_run else {
        return Ok(cell_proc::report::run_cell_scene_observed(scene, out, &mut cell_proc::report::NoObserver, resume_from)?);
    };
    let (mut feed, feed_error) = match feed::StandaloneCellFeed::open(run_id, scene) {
        Ok(f) => (Some(f), None),
        Err(e) => (None, Some(e)),
    };
    let mut report = match feed.as_mut() {
        Some(f) => cell_proc::report::run_cell_scene_observed(scene, out, f, resume_from),
        None => cell_proc::report::run_cell_scene_observed(scene, out, &mut cell_proc::report::NoObserver, resume_from),
    }?;
    if let serde_json::Value::Object(map) = &mut report.results {
        map.insert("frames".into(), frames_report(true, feed.as_ref().map(|f| f.stats()), feed_error));
    }
    Ok(report)
}

/// A fluid-only scene.
pub fn run_fluid_alone(
    scene: &Scene,
    scene_path: &Path,
    out: &Path,
    _frames_run: Option<&str>,
    resume_from: Option<&Path>,
) -> Result<ParticipantReport, ParticipantError> {
    Ok(fluid_proc::scene_run::run_fluid_scene(scene, scene_path, out, resume_from)?)
}
