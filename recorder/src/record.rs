//! The recorder participant's loop: subscribe to the scene's frame streams, hand every
//! frame to the sinks (`.rrd`, VTK), add the recorder's own events (stability warnings,
//! lost or unreadable frames, the end status) to the producers' (the inflow's phases),
//! and report what was received, lost and written.
//!
//! [`run_recorder`] does it in four steps, one function each: open the sinks
//! (`Sinks::create`), drain the streams into a `Recorder` until they end
//! (`drain_until_finished`), close the sinks (`Sinks::finish`), and build the report
//! (`report`).

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ipc::frames::{CellFrame, EventLevel, Frame, FrameError, FrameHeader, FrameKind, FrameSource, FrameSubscriber, ReceivedFrame, StreamStats};
use scene::{ParticipantReport, Scene, Status};

use crate::rrd::{RrdError, RrdSetup, RrdSink};
use crate::vtk::{VtkError, VtkSink};

/// Set on SIGINT/SIGTERM: the recorder drains what is queued, closes its files and exits.
pub static STOP: AtomicBool = AtomicBool::new(false);

/// Sleep between two polls of an idle subscriber.
const IDLE_POLL: Duration = Duration::from_millis(20);

/// |V − V0|/V0 above this fraction of `run.max_volume_drift` logs a warning (once).
pub const VOLUME_WARNING_FRACTION: f64 = 0.5;
/// |A − A0|/A0 above this logs a warning (once).
pub const AREA_WARNING: f64 = 0.05;

/// The participant's name in reports.
const PARTICIPANT: &str = "rbc-recorder";

/// Why the recorder cannot run (exit code 2). A sink that cannot be written is not one:
/// it ends the recording with a failed report instead ([`SinkError`]).
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// The scene's run publishes no frames.
    #[error("the scene has no cell: nothing to record")]
    NothingToRecord,
    /// The frame streams cannot be opened or read.
    #[error(transparent)]
    Frames(#[from] FrameError),
}

/// A sink that cannot be created.
#[derive(Debug, thiserror::Error)]
pub enum SinkError {
    /// The `.rrd`.
    #[error(transparent)]
    Rrd(#[from] RrdError),
    /// The VTK export.
    #[error(transparent)]
    Vtk(#[from] VtkError),
}

/// Runs the recorder for `scene` in run `run_id` until every stream has ended (or its
/// publisher is gone), writing the `.rrd` and VTK files that `[output]` names (relative
/// to `out`).
pub fn run_recorder(scene: &Scene, out: &Path, run_id: &str) -> Result<ParticipantReport, RecorderError> {
    let start = Instant::now();
    let sources = FrameSource::of_scene(scene);
    if sources.is_empty() {
        return Err(RecorderError::NothingToRecord);
    }
    // Subscribe first: the solvers wait (bounded) for these subscribers at start-up.
    let mut subscriber = FrameSubscriber::open(run_id, &sources)?;
    // A file that cannot be created ends the recording (the solvers go on; their frames
    // then count as dropped).
    let sinks = match Sinks::create(scene, out, run_id) {
        Ok(s) => s,
        Err(e) => return Ok(failed_report(&e, start)),
    };
    let mut recorder = Recorder::new(scene, sinks);
    drain_until_finished(&mut subscriber, |f| recorder.handle(f))?;
    let streams = subscriber.stats();
    drop(subscriber);
    let Recorder { sinks, ends, sim_time_s, .. } = recorder;
    Ok(report(sinks.finish(sim_time_s), &streams, &ends, sim_time_s, start))
}

/// The report of a recording that could not start writing.
fn failed_report(e: &SinkError, start: Instant) -> ParticipantReport {
    ParticipantReport {
        participant: PARTICIPANT.into(),
        status: Status::Failed,
        message: format!("recording not written: {e}"),
        steps: 0,
        wall_time_s: start.elapsed().as_secs_f64(),
        results: serde_json::json!({ "error": e.to_string() }),
    }
}

/// Drains `subscriber` into `handle` until no more frames can come (or [`STOP`]), then
/// once more for the frames that arrived with the end. `RBC_RECORDER_FRAME_DELAY_MS`
/// simulates a slow disk (the tests use it to show frames are dropped, not waited for).
fn drain_until_finished(subscriber: &mut FrameSubscriber, mut handle: impl FnMut(ReceivedFrame)) -> Result<(), FrameError> {
    let delay = std::env::var("RBC_RECORDER_FRAME_DELAY_MS").ok().and_then(|v| v.parse::<u64>().ok()).map(Duration::from_millis);
    loop {
        let n = subscriber.drain(|f| {
            if let Some(d) = delay {
                std::thread::sleep(d);
            }
            handle(f)
        })?;
        if n == 0 {
            if subscriber.finished() || STOP.load(Ordering::SeqCst) {
                subscriber.drain(&mut handle)?;
                return Ok(());
            }
            std::thread::sleep(IDLE_POLL);
        }
    }
}

/// The files the scene's `[output]` asks for.
struct Sinks {
    rrd: Option<(PathBuf, RrdSink)>,
    vtk: Option<(PathBuf, VtkSink)>,
}

/// What the sinks wrote: their parts of the report and the problems (an error ends a
/// sink's file early).
struct Written {
    rrd: Option<serde_json::Value>,
    vtk: Option<serde_json::Value>,
    problems: Vec<String>,
}

impl Sinks {
    /// Creates the `.rrd` and the VTK directory that `scene` names (relative to `out`).
    fn create(scene: &Scene, out: &Path, run_id: &str) -> Result<Sinks, SinkError> {
        let rrd = match scene.output.record_path(out) {
            Some(path) => {
                let setup = RrdSetup {
                    run_id: run_id.to_string(),
                    color_by: scene.output.color_by.unwrap_or_default(),
                    diameter_m: scene.cell.as_ref().map_or(8e-6, |c| c.diameter.si()),
                };
                let sink = RrdSink::create(&path, setup)?;
                Some((path, sink))
            }
            None => None,
        };
        let vtk = match scene.output.vtk_dir(out) {
            Some(dir) => {
                let sink = VtkSink::create(&dir)?;
                Some((dir, sink))
            }
            None => None,
        };
        Ok(Sinks { rrd, vtk })
    }

    /// Logs an event (only the `.rrd` has events).
    fn event(&mut self, header: &FrameHeader, level: EventLevel, text: &str) {
        if let Some((_, rrd)) = &mut self.rrd {
            rrd.event(header, level, text);
        }
    }

    /// Hands a frame to every sink.
    fn frame(&mut self, header: &FrameHeader, frame: &Frame) {
        if let Some((_, rrd)) = &mut self.rrd {
            rrd.frame(header, frame);
        }
        if let Some((_, vtk)) = &mut self.vtk {
            vtk.frame(header, frame);
        }
    }

    /// Closes the files; `sim_time_s` is the simulated time recorded.
    fn finish(self, sim_time_s: f64) -> Written {
        let mut problems = Vec::new();
        let rrd = self.rrd.map(|(path, sink)| {
            let s = sink.finish();
            let error = s.error.map(|e| e.to_string());
            problems.extend(error.clone());
            let per_ms = if sim_time_s > 0.0 { s.bytes as f64 / (sim_time_s * 1e3) } else { f64::NAN };
            serde_json::json!({
                "path": path, "bytes": s.bytes, "frames_written": s.frames_written, "frames_lost": s.frames_lost, "error": error,
                "bytes_per_simulated_ms": per_ms,
                "rerun_version": "0.36.3",
            })
        });
        let vtk = self.vtk.map(|(dir, sink)| {
            let s = sink.finish();
            let error = s.error.map(|e| e.to_string());
            problems.extend(error.clone());
            serde_json::json!({ "dir": dir, "files": s.files, "frames_lost": s.frames_lost, "error": error })
        });
        Written { rrd, vtk, problems }
    }
}

/// The stability warnings the recorder adds, each once per run.
struct DriftWarnings {
    /// `run.max_volume_drift`.
    volume_limit: f64,
    volume_warned: bool,
    area_warned: bool,
}

impl DriftWarnings {
    fn of(scene: &Scene) -> Self {
        DriftWarnings { volume_limit: scene.run.as_ref().map_or(f64::INFINITY, |r| r.max_volume_drift), volume_warned: false, area_warned: false }
    }

    /// The warnings a cell state at `time_s` raises for the first time.
    fn check(&mut self, time_s: f64, cell: &CellFrame) -> Vec<String> {
        let mut out = Vec::new();
        if !self.volume_warned && cell.volume_rel_err.abs() > VOLUME_WARNING_FRACTION * self.volume_limit {
            self.volume_warned = true;
            out.push(format!(
                "volume error {:.3} % passed {:.0} % of run.max_volume_drift = {} at t = {:.4} ms",
                100.0 * cell.volume_rel_err,
                100.0 * VOLUME_WARNING_FRACTION,
                self.volume_limit,
                time_s * 1e3
            ));
        }
        if !self.area_warned && cell.area_rel_err.abs() > AREA_WARNING {
            self.area_warned = true;
            out.push(format!("area error {:.3} % passed {:.0} % at t = {:.4} ms", 100.0 * cell.area_rel_err, 100.0 * AREA_WARNING, time_s * 1e3));
        }
        out
    }
}

/// How a stream ended: its source, the run's status and message.
struct StreamEnd {
    source: &'static str,
    status: Status,
    message: String,
}

/// What the recorder does with each frame: the sinks, the recorder's own events and
/// what the report needs.
struct Recorder {
    sinks: Sinks,
    warnings: DriftWarnings,
    /// The sources whose topology has arrived, and those warned of a state before it.
    topology_seen: Vec<u32>,
    topology_missing_warned: Vec<u32>,
    ends: Vec<StreamEnd>,
    sim_time_s: f64,
}

impl Recorder {
    /// A recorder of `scene`'s streams into `sinks`.
    fn new(scene: &Scene, sinks: Sinks) -> Self {
        Recorder {
            sinks,
            warnings: DriftWarnings::of(scene),
            topology_seen: Vec::new(),
            topology_missing_warned: Vec::new(),
            ends: Vec::new(),
            sim_time_s: 0.0,
        }
    }

    /// Takes one received frame.
    fn handle(&mut self, f: ReceivedFrame) {
        let h = f.header;
        self.sim_time_s = self.sim_time_s.max(h.time_s);
        if !f.lost_before.is_empty() {
            self.sinks.event(&h, EventLevel::Warn, &lost_text(&h, &f.lost_before));
        }
        match &f.frame {
            Ok(frame) => {
                self.before(&h, frame);
                self.sinks.frame(&h, frame);
                if let Frame::Cell(c) = frame {
                    for text in self.warnings.check(h.time_s, &c.scalars) {
                        self.sinks.event(&h, EventLevel::Warn, &text);
                    }
                }
            }
            Err(e) => self.sinks.event(&h, EventLevel::Error, &format!("unreadable frame: {e}")),
        }
        if h.is_last() {
            self.end(&h);
        }
    }

    /// Notes a topology, and warns (once per stream) of a cell state that came before
    /// its stream's topology: that membrane has no triangles.
    fn before(&mut self, h: &FrameHeader, frame: &Frame) {
        match frame {
            Frame::Topology(_) => self.topology_seen.push(h.source),
            Frame::Cell(_) if !self.topology_seen.contains(&h.source) && !self.topology_missing_warned.contains(&h.source) => {
                self.topology_missing_warned.push(h.source);
                let text = format!("the {} stream's state came before its topology frame (lost?): the membrane has no triangles", h.source_name());
                self.sinks.event(h, EventLevel::Warn, &text);
            }
            _ => {}
        }
    }

    /// A stream's last frame: the end event and the end for the report.
    fn end(&mut self, h: &FrameHeader) {
        let (status, message) = (h.end_status(), h.text());
        let level = if status == Status::Ok { EventLevel::Info } else { EventLevel::Error };
        self.sinks.event(h, level, &format!("{} ended ({status}): {message}", h.source_name()));
        self.ends.push(StreamEnd { source: h.source_name(), status, message });
    }
}

/// The text of the frames lost right before `h`.
fn lost_text(h: &FrameHeader, lost: &Range<u64>) -> String {
    let what = if h.kind().is_none_or(FrameKind::is_state) { "frames" } else { "info frames" };
    format!("{} {what} {}..{} lost (the recorder fell behind)", h.source_name(), lost.start, lost.end - 1)
}

/// The recorder's report: the streams' counts and ends, what each file holds, and the
/// status (failed if a file stopped early or a stream ended without its last frame).
fn report(written: Written, streams: &[(FrameSource, StreamStats)], ends: &[StreamEnd], sim_time_s: f64, start: Instant) -> ParticipantReport {
    let lost: u64 = streams.iter().map(|(_, s)| s.lost + s.info_lost).sum();
    let ended = streams.iter().all(|(_, s)| s.ended);
    let status = if written.problems.is_empty() && ended { Status::Ok } else { Status::Failed };
    let mut message = if ended {
        format!("recorded {} frames", streams.iter().map(|(_, s)| s.received).sum::<u64>())
    } else {
        let missing: Vec<&str> = streams.iter().filter(|(_, s)| !s.ended).map(|(src, _)| src.name()).collect();
        format!("incomplete: the {} stream(s) ended without their last frame", missing.join(", "))
    };
    if lost > 0 {
        message.push_str(&format!("; {lost} frames lost"));
    }
    if !written.problems.is_empty() {
        message = format!("recording incomplete: {}", written.problems.join("; "));
    }
    let results = serde_json::json!({
        "streams": streams.iter().map(|(src, s)| (src.name().to_string(), serde_json::to_value(s).unwrap_or_default())).collect::<serde_json::Map<_, _>>(),
        "frames_lost": lost,
        "end": ends.iter().map(|e| serde_json::json!({ "source": e.source, "status": e.status.to_string(), "message": e.message })).collect::<Vec<_>>(),
        "rrd": written.rrd,
        "vtk": written.vtk,
        "simulated_s": sim_time_s,
    });
    ParticipantReport { participant: PARTICIPANT.into(), status, message, steps: 0, wall_time_s: start.elapsed().as_secs_f64(), results }
}
