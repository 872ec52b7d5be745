//! The recorder participant's loop: subscribe to the scene's frame streams, hand every
//! frame to the sinks (`.rrd`, VTK), add the events (waveform phases, stability warnings,
//! lost frames, the end status), and report what was received, lost and written.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ipc::frames::{FrameHeader, FrameSource, FrameSubscriber, ReceivedFrame};
use scene::{ParticipantReport, Scene, Status};

use crate::rrd::{RrdSetup, RrdSink};
use crate::vtk::VtkSink;

/// Set on SIGINT/SIGTERM: the recorder drains what is queued, closes its files and exits.
pub static STOP: AtomicBool = AtomicBool::new(false);

/// Sleep between two polls of an idle subscriber.
const IDLE_POLL: Duration = Duration::from_millis(20);

/// |V − V0|/V0 above this fraction of `run.max_volume_drift` logs a warning (once).
pub const VOLUME_WARNING_FRACTION: f64 = 0.5;
/// |A − A0|/A0 above this logs a warning (once).
pub const AREA_WARNING: f64 = 0.05;

/// The inflow waveform's phases, scanned step by step between fluid frames so each change
/// is logged at the step it happens.
struct Phases {
    waveform: fluid_proc::Waveform,
    last: Option<(u64, String)>,
    scanned_to: Option<u64>,
}

impl Phases {
    fn of(scene: &Scene, scene_path: &Path) -> Option<Phases> {
        let inflow = scene.fluid.as_ref()?.inflow.as_ref()?;
        let waveform = fluid_proc::scene_run::waveform_from_spec(inflow, scene_path).ok()?;
        Some(Phases { waveform, last: None, scanned_to: None })
    }

    /// Phase changes up to the frame's step: (step, time, text).
    fn changes(&mut self, h: &FrameHeader) -> Vec<(u64, f64, String)> {
        let dt = if h.step > 0 { h.time_s / h.step as f64 } else { 0.0 };
        let from = self.scanned_to.map_or(0, |s| s + 1);
        let mut out = Vec::new();
        for s in from..=h.step {
            let t = s as f64 * dt;
            let p = self.waveform.phase(t);
            if self.last.as_ref() != Some(&p) {
                out.push((s, t, format!("inflow phase: {} (period {}) from t = {:.4} ms", p.1, p.0, t * 1e3)));
                self.last = Some(p);
            }
        }
        self.scanned_to = Some(h.step);
        out
    }
}

/// Runs the recorder for `scene` in run `run_id` until every stream has ended (or its
/// publisher is gone), writing the `.rrd` and VTK files that `[output]` names.
pub fn run_recorder(scene: &Scene, scene_path: &Path, out: &Path, run_id: &str) -> Result<ParticipantReport, String> {
    let start = Instant::now();
    let sources = FrameSource::of_scene(scene);
    if sources.is_empty() {
        return Err("the scene has no cell: nothing to record".into());
    }
    // Subscribe first: the solvers wait (bounded) for these subscribers at start-up.
    let mut subscriber = FrameSubscriber::open(run_id, &sources)?;
    let model = cell_proc::model::CellModel::from_scene(scene).map_err(|e| e.to_string())?;
    let triangles: Vec<[u32; 3]> = model.mesh.triangles.iter().map(|t| t.map(|i| i as u32)).collect();
    let diameter_m = scene.cell.as_ref().map_or(8e-6, |c| c.diameter.si());
    let failed = |message: String| ParticipantReport {
        participant: "rbc-recorder".into(),
        status: Status::Failed,
        message: format!("recording not written: {message}"),
        steps: 0,
        wall_time_s: start.elapsed().as_secs_f64(),
        results: serde_json::json!({ "error": message }),
    };
    // A file that cannot be created ends the recording (the solvers go on; their frames
    // then count as dropped).
    let mut rrd = match scene.output.record_path(out) {
        Some(p) => match RrdSink::create(
            &p,
            RrdSetup { run_id: run_id.to_string(), triangles: triangles.clone(), color_by: scene.output.color_by.unwrap_or_default(), diameter_m },
        ) {
            Ok(s) => Some(s),
            Err(e) => return Ok(failed(e)),
        },
        None => None,
    };
    let mut vtk = match scene.output.vtk_dir(out) {
        Some(d) => match VtkSink::create(&d, triangles) {
            Ok(s) => Some(s),
            Err(e) => return Ok(failed(e)),
        },
        None => None,
    };
    let mut phases = Phases::of(scene, scene_path);
    let volume_limit = scene.run.as_ref().map_or(f64::INFINITY, |r| r.max_volume_drift);
    let (mut volume_warned, mut area_warned) = (false, false);
    let mut end_status: Vec<(FrameSource, u32, String)> = Vec::new();
    let mut last_frame: std::collections::HashMap<u32, u64> = Default::default();
    let mut sim_time_s = 0.0f64;
    let mut handle = |f: ReceivedFrame, rrd: &mut Option<RrdSink>, vtk: &mut Option<VtkSink>| {
        let h = f.header;
        sim_time_s = sim_time_s.max(h.time_s);
        let mut events: Vec<(&str, String)> = Vec::new();
        if let Some(prev) = last_frame.insert(h.source, h.frame) {
            if h.frame > prev + 1 {
                events.push(("WARN", format!("{} frames {}..{} lost (the recorder fell behind)", source_name(&h), prev + 1, h.frame - 1)));
            }
        }
        if h.source() == Some(FrameSource::Cell) || h.source() == Some(FrameSource::Stretch) {
            if !volume_warned && h.cell.volume_rel_err.abs() > VOLUME_WARNING_FRACTION * volume_limit {
                volume_warned = true;
                events.push((
                    "WARN",
                    format!(
                        "volume error {:.3} % passed {:.0} % of run.max_volume_drift = {} at t = {:.4} ms",
                        100.0 * h.cell.volume_rel_err,
                        100.0 * VOLUME_WARNING_FRACTION,
                        volume_limit,
                        h.time_s * 1e3
                    ),
                ));
            }
            if !area_warned && h.cell.area_rel_err.abs() > AREA_WARNING {
                area_warned = true;
                events.push((
                    "WARN",
                    format!("area error {:.3} % passed {:.0} % at t = {:.4} ms", 100.0 * h.cell.area_rel_err, 100.0 * AREA_WARNING, h.time_s * 1e3),
                ));
            }
        }
        if let Some(rrd) = rrd.as_mut() {
            if h.source() == Some(FrameSource::Fluid) {
                if let Some(ph) = phases.as_mut() {
                    for (step, t, text) in ph.changes(&h) {
                        let at = FrameHeader { step, time_s: t, ..h };
                        rrd.event(&at, "INFO", &text);
                    }
                }
            }
            rrd.frame(&f);
            for (level, text) in &events {
                rrd.event(&h, level, text);
            }
        }
        if let Some(vtk) = vtk.as_mut() {
            vtk.frame(&f);
        }
        if h.last != 0 {
            let text = h.text();
            if let (Some(rrd), Some(src)) = (rrd.as_mut(), h.source()) {
                let level = if h.status == 0 { "INFO" } else { "ERROR" };
                rrd.event(&h, level, &format!("{} ended ({}): {text}", src.name(), status_name(h.status)));
            }
            if let Some(src) = h.source() {
                end_status.push((src, h.status, text));
            }
        }
    };
    // A slow disk, simulated (the tests use it to show frames are dropped, not waited for).
    let delay = std::env::var("RBC_RECORDER_FRAME_DELAY_MS").ok().and_then(|v| v.parse::<u64>().ok()).map(Duration::from_millis);
    loop {
        let n = subscriber.drain(|f| {
            if let Some(d) = delay {
                std::thread::sleep(d);
            }
            handle(f, &mut rrd, &mut vtk)
        })?;
        if n == 0 {
            if subscriber.finished() || STOP.load(Ordering::SeqCst) {
                // One last drain: frames that arrived with the end.
                subscriber.drain(|f| handle(f, &mut rrd, &mut vtk))?;
                break;
            }
            std::thread::sleep(IDLE_POLL);
        }
    }
    let streams = subscriber.stats();
    drop(subscriber);
    let (mut rrd_report, mut vtk_report) = (None, None);
    let mut problems = Vec::new();
    let sim_ms = (sim_time_s * 1e3).max(f64::MIN_POSITIVE);
    if let Some(rrd) = rrd {
        let path = scene.output.record_path(out).unwrap_or_default();
        let (bytes, error, frames, lost) = rrd.finish();
        if let Some(e) = &error {
            problems.push(e.clone());
        }
        rrd_report = Some(serde_json::json!({
            "path": path, "bytes": bytes, "frames_written": frames, "frames_lost": lost, "error": error,
            "bytes_per_simulated_ms": if sim_time_s > 0.0 { bytes as f64 / sim_ms } else { f64::NAN },
            "rerun_version": "0.36.3",
        }));
    }
    if let Some(vtk) = vtk {
        let dir = scene.output.vtk_dir(out).unwrap_or_default();
        let (files, error, lost) = vtk.finish();
        if let Some(e) = &error {
            problems.push(e.clone());
        }
        vtk_report = Some(serde_json::json!({ "dir": dir, "files": files, "frames_lost": lost, "error": error }));
    }
    let lost: u64 = streams.iter().map(|(_, s)| s.lost).sum();
    let ended = streams.iter().all(|(_, s)| s.ended);
    let status = if problems.is_empty() && ended { Status::Ok } else { Status::Failed };
    let mut message = if ended {
        format!("recorded {} frames", streams.iter().map(|(_, s)| s.received).sum::<u64>())
    } else {
        let missing: Vec<&str> = streams.iter().filter(|(_, s)| !s.ended).map(|(src, _)| src.name()).collect();
        format!("incomplete: the {} stream(s) ended without their last frame", missing.join(", "))
    };
    if lost > 0 {
        message.push_str(&format!("; {lost} frames lost"));
    }
    if !problems.is_empty() {
        message = format!("recording incomplete: {}", problems.join("; "));
    }
    let results = serde_json::json!({
        "streams": streams.iter().map(|(src, s)| (src.name().to_string(), serde_json::to_value(s).unwrap_or_default())).collect::<serde_json::Map<_, _>>(),
        "frames_lost": lost,
        "end": end_status.iter().map(|(src, code, text)| serde_json::json!({ "source": src.name(), "status": status_name(*code), "message": text })).collect::<Vec<_>>(),
        "rrd": rrd_report,
        "vtk": vtk_report,
        "simulated_s": sim_time_s,
    });
    Ok(ParticipantReport { participant: "rbc-recorder".into(), status, message, steps: 0, wall_time_s: start.elapsed().as_secs_f64(), results })
}

fn source_name(h: &FrameHeader) -> &'static str {
    h.source().map_or("unknown", |s| s.name())
}

/// The word of a last frame's status code (`ok`, `unstable`, `failed`).
fn status_name(code: u32) -> String {
    Status::from_exit_code(code as i32).to_string()
}
