//! The run summary contract: `DIR/summary.json` exists at the end of every run, written
//! atomically (temporary file + rename), so a reader never sees half a summary.

use std::path::Path;

use serde::{Deserialize, Serialize};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Completed; the results are whole.
    Ok,
    /// Stopped by a numerical check; results up to the last good state are kept.
    Unstable,
    /// Failed for another reason (bad input, a participant died, interrupted).
    Failed,
}

impl std::fmt::Display for Status {
    /// The word used in `summary.json`: `ok`, `unstable` or `failed`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Status::Ok => "ok",
            Status::Unstable => "unstable",
            Status::Failed => "failed",
        })
    }
}

impl Status {
    /// Process exit code for this status: 0 ok, 3 unstable, 1 failed (2 is bad input).
    pub fn exit_code(self) -> i32 {
        match self {
            Status::Ok => 0,
            Status::Unstable => 3,
            Status::Failed => 1,
        }
    }

    /// The status of an [`exit_code`](Self::exit_code) (any other code: failed).
    pub fn from_exit_code(code: i32) -> Status {
        match code {
            0 => Status::Ok,
            3 => Status::Unstable,
            _ => Status::Failed,
        }
    }
}

/// The content of `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunSummary {
    /// "ok", "unstable" or "failed".
    pub status: Status,
    /// One line saying what happened (the check that tripped, with step and where).
    pub message: String,
    /// Wall-clock time of the whole run.
    pub wall_time_s: f64,
    /// Time steps completed.
    pub steps: u64,
    /// Participants started (e.g. `["cell-proc"]`).
    pub processes: Vec<String>,
    /// The resolved scene (after overrides), quantities in SI.
    pub scene: serde_json::Value,
    /// Solver-specific results (measured errors, counts, output files).
    pub results: serde_json::Value,
    /// Present when the run continued from a checkpoint ([`Continued`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continued: Option<Continued>,
}

/// How a run continued from a checkpoint (`summary.json`'s `continued`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Continued {
    /// `resume` (the same run after an interruption) or `branch` (a new run from another
    /// run's checkpoint).
    pub how: String,
    /// The checkpoint folder it continued from.
    pub checkpoint: String,
    /// Steps completed at that checkpoint.
    pub from_step: u64,
    /// Every step this run folder was resumed from, in order (its length is how many times).
    pub resumed_from_steps: Vec<u64>,
}

impl RunSummary {
    /// Writes `dir/summary.json` atomically.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        write_json_atomic(&dir.join("summary.json"), self)
    }
}

/// Writes any serialisable value as pretty JSON via a temporary file and a rename.
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    let tmp = path.with_extension("json.tmp");
    let text = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    std::fs::write(&tmp, text + "\n")?;
    std::fs::rename(&tmp, path)
}

/// What a participant reports at the end of its run (`DIR/<participant>.json`); the
/// supervisor merges it into `summary.json`. One definition for every participant and the
/// supervisor.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ParticipantReport {
    /// Participant name.
    pub participant: String,
    /// How it ended.
    pub status: Status,
    /// What happened, naming the failed check with step and location.
    pub message: String,
    /// Steps completed.
    pub steps: u64,
    /// Wall time of the participant's own work.
    pub wall_time_s: f64,
    /// Participant-specific results.
    pub results: serde_json::Value,
}
