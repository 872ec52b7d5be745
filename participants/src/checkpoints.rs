//! A participant's checkpoints of a coupled run ([`scene::checkpoint`] has the layout, the
//! format and the rules; [`coupling::checkpoint`] the payloads): when they are due, writing
//! them with the header (code id, scene, step, Δt), pruning the older ones, opening one to
//! continue from with the compatibility checks, and what the report says of them.

use std::path::{Path, PathBuf};
use std::time::Instant;

use coupling::CouplingPlan;
use scene::checkpoint::{self, Continuation, Header, SceneFingerprint};
use scene::Scene;
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::ParticipantError;

/// A checkpoint that cannot be used, as the participant's error (exit 2).
pub(crate) fn checkpoint_error(dir: &Path, reason: impl std::fmt::Display) -> ParticipantError {
    ParticipantError::Checkpoint(format!("checkpoint {}: {reason}", dir.display()))
}

/// One side's checkpoints over a run.
pub(crate) struct Checkpoints {
    out: PathBuf,
    side: &'static str,
    cadence: Option<u64>,
    steps: u64,
    dt_s: f64,
    scene: SceneFingerprint,
    code_id: Option<String>,
    /// The last step written (the one kept when the next is written).
    last: Option<u64>,
    written: u64,
    last_bytes: u64,
    write_s: (f64, f64),
}

impl Checkpoints {
    /// The checkpoints of `side` for a run of `scene` by `plan` writing into `out`, at the
    /// scene's cadence ([`scene::OutputSpec::checkpoint_cadence`]).
    pub(crate) fn new(scene: &Scene, out: &Path, side: &'static str, plan: &CouplingPlan) -> Result<Self, ParticipantError> {
        Ok(Checkpoints {
            out: out.to_path_buf(),
            side,
            cadence: scene.output.checkpoint_cadence(plan.steps, plan.dt_s),
            steps: plan.steps,
            dt_s: plan.dt_s,
            scene: SceneFingerprint::of(scene),
            code_id: None,
            last: None,
            written: 0,
            last_bytes: 0,
            write_s: (0.0, 0.0),
        })
    }

    /// The running binary's code id (computed once: it reads the executable).
    fn code_id(&mut self) -> std::io::Result<String> {
        if self.code_id.is_none() {
            self.code_id = Some(checkpoint::current_code_id()?);
        }
        Ok(self.code_id.clone().unwrap_or_default())
    }

    /// Whether a checkpoint is due once `done` steps are done: every cadence steps and
    /// after the last (so a finished run can be branched from its end).
    pub(crate) fn due(&self, done: u64) -> bool {
        self.cadence.is_some_and(|c| done.is_multiple_of(c) || done == self.steps)
    }

    /// Writes this side's checkpoint after `step` steps and removes its files older than the
    /// previous one.
    pub(crate) fn write<T: Serialize>(&mut self, step: u64, payload: &T) -> std::io::Result<()> {
        let t0 = Instant::now();
        let header = Header {
            format: checkpoint::FORMAT_VERSION,
            side: self.side.to_string(),
            code_id: self.code_id()?,
            scene: self.scene.clone(),
            step,
            time_s: step as f64 * self.dt_s,
            dt_s: self.dt_s,
        };
        let path = checkpoint::side_file(&checkpoint::step_dir(&self.out, step), self.side);
        checkpoint::write(&path, &header, payload)?;
        if let Some(previous) = self.last {
            checkpoint::prune(&self.out, self.side, previous);
        }
        self.last = Some(step);
        self.written += 1;
        self.last_bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
        let s = t0.elapsed().as_secs_f64();
        self.write_s = (self.write_s.0 + s, self.write_s.1.max(s));
        Ok(())
    }

    /// Reads this side's file of the checkpoint folder `dir` and checks that this run may
    /// continue from it (the same code, Δt and scene, but for what a resume or a branch
    /// may change): the header and the payload.
    pub(crate) fn open<T: DeserializeOwned>(&mut self, dir: &Path) -> Result<(Header, T), ParticipantError> {
        let (header, payload): (Header, T) =
            checkpoint::read(&checkpoint::side_file(dir, self.side)).map_err(|e| ParticipantError::Checkpoint(e.to_string()))?;
        if header.side != self.side {
            return Err(checkpoint_error(dir, format!("its {}.ckpt was written by the {} side", self.side, header.side)));
        }
        if header.step >= self.steps {
            return Err(checkpoint_error(dir, format!("it is after step {}, and this run has {} steps: nothing is left to run", header.step, self.steps)));
        }
        let code = self.code_id().map_err(|e| checkpoint_error(dir, format!("cannot read this binary to compare code ids: {e}")))?;
        checkpoint::check_compatible(&header, &self.scene, &code, self.dt_s, Continuation::of(dir, &self.out)).map_err(|e| checkpoint_error(dir, e))?;
        Ok((header, payload))
    }

    /// What the report says: the cadence (steps), how many were written, the last step, its
    /// size, and the write times.
    pub(crate) fn report(&self) -> serde_json::Value {
        serde_json::json!({
            "every_steps": self.cadence,
            "written": self.written,
            "last_step": self.last,
            "last_bytes": self.last_bytes,
            "total_write_s": self.write_s.0,
            "max_write_s": self.write_s.1,
        })
    }
}
