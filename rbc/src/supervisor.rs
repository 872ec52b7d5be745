//! Starting the participants of a run, waiting for them and writing `summary.json`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use scene::checkpoint::{self, Continuation};
use scene::{Continued, RunSummary, Scene, Status};

use crate::continuation::Start;

use scene::Participant;

/// Finds a participant's binary: `RBC_<NAME>` (e.g. `RBC_CELL_PROC`) if set, else next to
/// the running `rbc` executable (cargo puts all workspace binaries in one directory).
pub fn binary_path(p: Participant) -> PathBuf {
    let var = format!("RBC_{}", p.binary().to_uppercase().replace('-', "_"));
    if let Ok(path) = std::env::var(var) {
        return path.into();
    }
    let exe = std::env::current_exe().unwrap_or_default();
    exe.with_file_name(p.binary())
}

/// Waits for every child; once one has failed (non-zero exit) while others still run,
/// those get [`GRACE`] to notice through the transport and stop on their own, then are
/// killed. Records each exit status.
fn watch(children: &mut [Child]) -> Watched {
    let mut failed_at: Option<Instant> = None;
    loop {
        if INTERRUPTED.load(Ordering::SeqCst) {
            kill_running(children);
            return Watched::Interrupted;
        }
        let mut running = 0;
        for (_, child, exit) in children.iter_mut() {
            if exit.is_none() {
                match child.try_wait() {
                    Ok(Some(status)) => {
                        *exit = Some(status);
                        if stopped_from_outside(status) {
                            // SIGTERM/SIGINT reach the whole process group (Ctrl-C,
                            // `scancel`), often before this process's own handler has
                            // run: the run was interrupted, it did not fail.
                            kill_running(children);
                            return Watched::Interrupted;
                        }
                        if !status.success() && failed_at.is_none() {
                            failed_at = Some(Instant::now());
                        }
                    }
                    Ok(None) => running += 1,
                    Err(_) => running += 1,
                }
            }
        }
        if running == 0 {
            return Watched::Ended;
        }
        if failed_at.is_some_and(|t| t.elapsed() > GRACE) {
            kill_running(children);
            return Watched::Killed;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// How the watch ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Watched {
    /// Every participant exited on its own.
    Ended,
    /// One failed and the others were killed after the grace period.
    Killed,
    /// SIGINT/SIGTERM: every participant was stopped.
    Interrupted,
}

/// Whether a participant ended on SIGINT or SIGTERM, which the supervisor never sends to a
/// solver (it kills with SIGKILL): someone stopped the run.
fn stopped_from_outside(status: std::process::ExitStatus) -> bool {
    use std::os::unix::process::ExitStatusExt;
    matches!(status.signal(), Some(libc::SIGINT) | Some(libc::SIGTERM))
}

fn kill_running(children: &mut [Child]) {
    for (_, child, exit) in children.iter_mut() {
        if exit.is_none() {
            let _ = child.kill();
            *exit = child.wait().ok();
        }
    }
}

/// Set by the SIGINT/SIGTERM handler of `rbc run`.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Installs the handler that makes [`run`] stop its participants and still write the
/// summary on SIGINT (Ctrl-C) or SIGTERM. Once per process (later calls are no-ops).
pub fn handle_interrupts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
    });
}

/// How long the recorder gets, after the solvers ended, to write what it has queued
/// before it is killed.
pub const RECORDER_GRACE: std::time::Duration = std::time::Duration::from_secs(60);

/// After the solvers ended, the recorder is asked to stop (SIGTERM: it drains its queue,
/// closes its files and reports) if it has not finished by itself within this time.
pub const RECORDER_STOP_AFTER: std::time::Duration = std::time::Duration::from_secs(5);

/// How long the other participants of a run get to stop after one failed.
pub const GRACE: std::time::Duration = std::time::Duration::from_secs(2);

/// The file holding the id of the run folder's latest attempt.
const RUN_ID_FILE: &str = ".rbc-run-id";

/// Removes what a previous attempt in `out` left in shared memory (a supervisor that was
/// killed could not: its participants died with it).
fn clean_up_after_previous_attempt(out: &Path) {
    let Ok(previous) = std::fs::read_to_string(out.join(RUN_ID_FILE)) else { return };
    if let Ok(names) = ipc::transport::RunNames::new(previous.trim(), Path::new(ipc::transport::DEFAULT_ROOT_BASE)) {
        names.remove_leftovers();
    }
}

/// A run identifier unique on this machine: time and process id.
pub fn new_run_id() -> String {
    let t = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    format!("{}-{}", t.as_millis(), std::process::id())
}

/// A participant process, its role and (once it ended) its exit status.
type Child = (Participant, std::process::Child, Option<std::process::ExitStatus>);

/// How the participants of one run are started: the same scene, overrides, run id and
/// output folder for each.
struct Launch<'a> {
    scene_path: &'a Path,
    overrides: &'a [String],
    out: &'a Path,
    run_id: &'a str,
    /// The scene records: the solvers publish frames (`--frames`).
    records: bool,
    /// The checkpoint folder the solvers continue from (`--resume-from`), if any.
    resume_from: Option<&'a Path>,
}

impl Launch<'_> {
    /// Starts participant `p` (its stale report removed first); the error says which binary
    /// could not start and why.
    fn start(&self, p: Participant) -> Result<std::process::Child, String> {
        let bin = binary_path(p);
        let _ = std::fs::remove_file(self.out.join(format!("{}.json", p.binary())));
        let mut cmd = Command::new(&bin);
        cmd.arg("--scene").arg(self.scene_path).arg("--out").arg(self.out).arg("--participant").arg("--run-id").arg(self.run_id);
        for o in self.overrides {
            cmd.arg("--set").arg(o);
        }
        if self.records && p != Participant::Recorder {
            cmd.arg("--frames");
        }
        if let (Some(dir), true) = (self.resume_from, p != Participant::Recorder) {
            cmd.arg("--resume-from").arg(dir);
        }
        cmd.spawn().map_err(|e| format!("{}: could not start {}: {e}", p.binary(), bin.display()))
    }
}

/// Waits for the recorder once the solvers have ended: it finishes on its own once their
/// streams have ended; after [`RECORDER_STOP_AFTER`] it is asked to stop (a stream whose
/// solver never opened it would keep it waiting: it drains what is queued, closes its
/// files and reports); after [`RECORDER_GRACE`] it is killed.
fn wait_for_recorder(child: &mut std::process::Child) -> Option<std::process::ExitStatus> {
    let ended = Instant::now();
    let mut asked_to_stop = false;
    loop {
        match child.try_wait() {
            Ok(Some(status)) => return Some(status),
            _ if ended.elapsed() > RECORDER_GRACE => {
                let _ = child.kill();
                return child.wait().ok();
            }
            _ => {
                if !asked_to_stop && ended.elapsed() > RECORDER_STOP_AFTER {
                    asked_to_stop = true;
                    // SAFETY: kill(2) with the child's pid, which has not been reaped.
                    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
                }
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
        }
    }
}

/// Reads each participant's report into the summary: the most steps, the solvers'
/// status, each message and each result. A solver without a report fails the run; a
/// recorder without one makes the recording incomplete, not the results.
///
/// A numerical check that stopped one solver (`unstable`) is the cause of the run's end
/// even when the other solver then reports `failed` because its peer left: the run is
/// `unstable` (exit 3), and the side that failed its check is named first.
fn collect_reports(children: &[Child], out: &Path, summary: &mut RunSummary, messages: &mut Vec<String>) {
    let read = |p: Participant| -> Option<scene::ParticipantReport> {
        std::fs::read_to_string(out.join(format!("{}.json", p.binary()))).ok().and_then(|t| serde_json::from_str(&t).ok())
    };
    let mut reports: Vec<_> = children.iter().map(|(p, _, exit)| (*p, *exit, read(*p))).collect();
    // Stable: the unstable side first, the others in start order.
    reports.sort_by_key(|(_, _, r)| r.as_ref().map(|r| r.status) != Some(Status::Unstable));
    let mut reportless_solver = false;
    for (p, exit, report) in reports {
        let how = || exit.map_or("was stopped".to_string(), |e: std::process::ExitStatus| format!("exited with {e}"));
        match report {
            Some(r) => {
                summary.steps = summary.steps.max(r.steps);
                // A failed recording is reported in the message and under results; the
                // solvers' results are whole and keep their status.
                if r.status != Status::Ok && summary.status == Status::Ok && p != Participant::Recorder {
                    summary.status = r.status;
                }
                messages.push(format!("{}: {}", p.binary(), r.message));
                if let serde_json::Value::Object(map) = &mut summary.results {
                    map.insert(p.binary().to_string(), r.results);
                }
            }
            None if p == Participant::Recorder => {
                messages.push(format!("{} {} without a report: the recording is incomplete", p.binary(), how()));
            }
            None => {
                reportless_solver = true;
                messages.push(format!("{} {} without a report; results in {} are incomplete", p.binary(), how(), out.display()));
            }
        }
    }
    // A solver that ended without a report (killed, crashed) fails the run whatever the
    // other said.
    if reportless_solver {
        summary.status = Status::Failed;
    }
}

/// Runs the scene's participants to completion and writes `out/summary.json`, from the
/// start or continuing from `start` ([`crate::continuation`]). Every outcome — success,
/// instability, a participant that could not start or died — ends in a summary; the
/// returned summary is the one written.
pub fn run(scene: &Scene, scene_path: &Path, overrides: &[String], out: &Path, start_from: Option<&Start>) -> std::io::Result<RunSummary> {
    let start = Instant::now();
    let run_id = new_run_id();
    clean_up_after_previous_attempt(out);
    // Written first: a supervisor killed before it could clean up leaves the id behind.
    std::fs::write(out.join(RUN_ID_FILE), &run_id)?;
    let participants = Participant::of_scene(scene);
    let mut summary = RunSummary {
        status: Status::Ok,
        message: String::new(),
        wall_time_s: 0.0,
        steps: 0,
        processes: participants.iter().map(|p| p.binary().to_string()).collect(),
        scene: serde_json::to_value(scene).unwrap_or_default(),
        results: serde_json::Value::Object(Default::default()),
        continued: None,
    };
    if let Some(s) = start_from {
        if s.how == Continuation::Resume {
            checkpoint::record_resume(out, s.step)?;
        }
        summary.continued = Some(Continued {
            how: match s.how {
                Continuation::Resume => "resume",
                Continuation::Branch => "branch",
            }
            .into(),
            checkpoint: s.checkpoint.display().to_string(),
            from_step: s.step,
            resumed_from_steps: checkpoint::resumes(out),
        });
    }
    let mut messages = Vec::new();
    let records = participants.contains(&Participant::Recorder);
    let launch = Launch { scene_path, overrides, out, run_id: &run_id, records, resume_from: start_from.map(|s| s.checkpoint.as_path()) };
    // The recorder first, so its subscribers exist when the solvers open their streams.
    let mut recorder = None;
    if records {
        match launch.start(Participant::Recorder) {
            Ok(child) => recorder = Some(child),
            Err(e) => {
                messages.push(e);
                summary.status = Status::Failed;
            }
        }
    }
    // Every solver; a coupled scene's two run side by side and meet through the transport
    // under `run_id`.
    let solvers: Vec<Participant> = participants.iter().copied().filter(|p| *p != Participant::Recorder).collect();
    let mut children: Vec<Child> = Vec::new();
    if summary.status == Status::Ok {
        for p in &solvers {
            match launch.start(*p) {
                Ok(child) => children.push((*p, child, None)),
                Err(e) => {
                    messages.push(e);
                    summary.status = Status::Failed;
                }
            }
        }
    }
    if children.len() < solvers.len() {
        // A coupled run cannot go on without all its participants.
        for (_, child, _) in children.iter_mut() {
            let _ = child.kill();
        }
    }
    let watched = watch(&mut children);
    if let Some(mut child) = recorder {
        let exit = wait_for_recorder(&mut child);
        children.push((Participant::Recorder, child, exit));
    }
    if watched != Watched::Ended && (scene.coupling.is_some() || records) {
        // Killed participants cannot clean up: remove what the run left in shared memory.
        if let Ok(names) = ipc::transport::RunNames::new(&run_id, Path::new(ipc::transport::DEFAULT_ROOT_BASE)) {
            names.remove_leftovers();
        }
    }
    if watched == Watched::Interrupted {
        summary.status = Status::Failed;
        messages.push(format!(
            "interrupted (SIGINT/SIGTERM) after {:.1} s: the participants were stopped; the files written so far are kept in {}",
            start.elapsed().as_secs_f64(),
            out.display()
        ));
    }
    collect_reports(&children, out, &mut summary, &mut messages);
    if scene.coupling.is_some() {
        if let Err(e) = coupling::series::join_series(out) {
            messages.push(format!("series.csv not written: {e}"));
        }
        // The phase-resolved travel, from the series just written (also of a run that
        // stopped: up to its last good state).
        let dt_s = summary.results["cell-proc"]["dt_s"].as_f64().unwrap_or(0.0);
        match coupling::propulsion::of_run(scene, scene_path, out, dt_s) {
            _ if !out.join("cell_series.csv").exists() => {}
            Ok((p, _)) => {
                if let serde_json::Value::Object(map) = &mut summary.results {
                    map.insert("propulsion".into(), serde_json::to_value(p).unwrap_or_default());
                }
            }
            Err(e) => messages.push(format!("results.propulsion not measured: {e}")),
        }
        // The shape classes of every series row and their first appearances.
        let classified = crate::shapes::period_s(scene, scene_path).and_then(|period| coupling::shapes::of_run(scene, out, period, None));
        match classified.and_then(|(s, series)| coupling::shapes::write_shape_series(out, &series).map(|()| s)) {
            _ if !out.join("cell_series.csv").exists() => {}
            Ok(s) => {
                if let serde_json::Value::Object(map) = &mut summary.results {
                    map.insert("shapes".into(), serde_json::to_value(s).unwrap_or_default());
                }
            }
            Err(e) => messages.push(format!("results.shapes not classified: {e}")),
        }
    }
    summary.message = messages.join("; ");
    summary.wall_time_s = start.elapsed().as_secs_f64();
    summary.write(out)?;
    Ok(summary)
}
