//! Starting the participants of a run, waiting for them and writing `summary.json`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use scene::{RunSummary, Scene, Status};

use crate::Participant;

/// Finds a participant's binary: `RBC_<NAME>` (e.g. `RBC_CELL_PROC`) if set, else next to
/// the running `rbc` executable (cargo puts all workspace binaries in one directory).
pub fn binary_path(p: Participant) -> PathBuf {
    let var = format!("RBC_{}", p.name().to_uppercase().replace('-', "_"));
    if let Ok(path) = std::env::var(var) {
        return path.into();
    }
    let exe = std::env::current_exe().unwrap_or_default();
    exe.with_file_name(p.name())
}

/// A run identifier unique on this machine: time and process id.
pub fn new_run_id() -> String {
    let t = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    format!("{}-{}", t.as_millis(), std::process::id())
}

/// Runs the scene's participants to completion and writes `out/summary.json`.
/// Every outcome — success, instability, a participant that could not start or died —
/// ends in a summary; the returned summary is the one written.
pub fn run(scene: &Scene, scene_path: &Path, overrides: &[String], out: &Path) -> std::io::Result<RunSummary> {
    let start = Instant::now();
    let run_id = new_run_id();
    let participants = crate::participants(scene);
    let mut summary = RunSummary {
        status: Status::Ok,
        message: String::new(),
        wall_time_s: 0.0,
        steps: 0,
        processes: participants.iter().map(|p| p.name().to_string()).collect(),
        scene: serde_json::to_value(scene).unwrap_or_default(),
        results: serde_json::Value::Object(Default::default()),
    };
    let mut messages = Vec::new();
    // One participant per scene so far (cell-only scenes); the coupled loop arrives with
    // the coupling issue and will start several and watch them together.
    for p in &participants {
        let bin = binary_path(*p);
        let report_path = out.join(format!("{}.json", p.name()));
        let _ = std::fs::remove_file(&report_path);
        let mut cmd = Command::new(&bin);
        cmd.arg("--scene").arg(scene_path).arg("--out").arg(out).arg("--participant").arg("--run-id").arg(&run_id);
        for o in overrides {
            cmd.arg("--set").arg(o);
        }
        let exit = match cmd.status() {
            Ok(s) => s,
            Err(e) => {
                summary.status = Status::Failed;
                messages.push(format!("{}: could not start {}: {e}", p.name(), bin.display()));
                continue;
            }
        };
        let report: Option<scene::ParticipantReport> =
            std::fs::read_to_string(&report_path).ok().and_then(|t| serde_json::from_str(&t).ok());
        match report {
            Some(r) => {
                summary.steps = summary.steps.max(r.steps);
                if r.status != Status::Ok && summary.status == Status::Ok {
                    summary.status = r.status;
                }
                messages.push(format!("{}: {}", p.name(), r.message));
                if let serde_json::Value::Object(map) = &mut summary.results {
                    map.insert(p.name().to_string(), r.results);
                }
            }
            None => {
                summary.status = Status::Failed;
                messages.push(format!("{} exited with {exit} without a report; results in {} are incomplete", p.name(), out.display()));
            }
        }
    }
    summary.message = messages.join("; ");
    summary.wall_time_s = start.elapsed().as_secs_f64();
    summary.write(out)?;
    Ok(summary)
}
