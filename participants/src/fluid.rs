//! The fluid participant of a coupled run: derive the plan, verify it with the cell side,
//! serve the plasma's side of the coupled step, write `fluid_series.csv` and the report.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use coupling::series::{write_fluid_row, FluidRow, FLUID_SERIES_HEADER};
use coupling::step::{serve, CoupledError, FluidSide};
use coupling::{derive, CouplingPlan, FluidStats};
use ipc::protocol::Participant;
use ipc::transport::{shm, Endpoint, Options};
use scene::{ParticipantReport, Scene, Status};

use coupling::checkpoint::FluidCheckpoint;
use scene::checkpoint::{continue_series, Checkpoints, Continuation};

use crate::feed::{CoupledFluidFeed, EndedFeed, FeedError};
use crate::link::{IpcLink, STEP_TIMEOUT};
use crate::{frames_report, report, status_of, write_failure, ParticipantError};

/// The row of `fluid_series.csv` after `steps` steps.
fn row(plan: &CouplingPlan, fluid: &mut FluidSide, steps: u64, divergence: f64) -> FluidRow {
    let t = plan.time_s(steps);
    FluidRow {
        t_s: t,
        inflow_velocity_m_s: fluid.bulk_velocity(t),
        flow_rate_m3_s: fluid.ns.flow_rate_at(0),
        pressure_drop_pa: fluid.ns.pressure_drop(plan.plasma_density_kg_m3),
        max_divergence: divergence,
        force_residual: fluid.stats.max_force_residual,
    }
}

/// After a run that stopped (`e`), writes the plasma's last good state of the same step as
/// the cell's: when the peer left after the plasma had made a step the cell then refused
/// (the link failed), that step is undone first (and its series row dropped: `bytes` is
/// (the series' bytes, before the last step's row)); when the plasma's own check failed,
/// its state is the last good one already. Nothing for a set-up error or before a step.
/// `undone`: an iterated run's unreported step was taken back already (its series has no
/// row of it).
fn write_last_good(fluid: &mut FluidSide, checkpoints: &mut Checkpoints, e: &CoupledError, first: u64, bytes: (u64, u64), undone: bool) {
    if matches!(e, CoupledError::Setup(_)) {
        return;
    }
    let mut series_bytes = bytes.0;
    if !undone && matches!(e, CoupledError::Link(_)) && fluid.undo_last_step() {
        series_bytes = bytes.1;
    }
    let step = fluid.ns.steps();
    if step > first {
        if let Err(e) = checkpoints.write_last_good(step, &fluid.checkpoint(series_bytes)) {
            eprintln!("fluid-proc: cannot write the last good state: {e}");
        }
    }
}

/// This side's name in checkpoint folders.
const SIDE: &str = "fluid";

/// Runs the fluid side of coupled run `run_id`, publishing recording frames when `frames`,
/// from the start or continuing from the checkpoint folder `resume_from`. `Err` only for a
/// scene (or a checkpoint) it cannot run.
pub fn run_fluid_participant(
    scene: &Scene,
    scene_path: &Path,
    out: &Path,
    run_id: &str,
    frames: bool,
    resume_from: Option<&Path>,
) -> Result<ParticipantReport, ParticipantError> {
    let start = Instant::now();
    let plan = derive(scene, scene_path)?.plan;
    let mut fluid = plan.plasma(scene, scene_path)?;
    let series = out.join("fluid_series.csv");
    let mut checkpoints = Checkpoints::new(scene, out, SIDE, plan.steps, plan.dt_s);
    let (first, file, mut written) = match resume_from {
        None => {
            let file = std::fs::File::create(&series).map_err(|e| ParticipantError::Write { path: series.clone(), source: e })?;
            (0, file, 0)
        }
        Some(dir) => {
            let (header, ck): (_, FluidCheckpoint) = checkpoints.open(dir)?;
            let bytes = ck.series_bytes;
            fluid.restore(ck).map_err(|e| ParticipantError::Checkpoint(format!("checkpoint {}: {e}", dir.display())))?;
            (header.step, continue_series(&series, dir, Continuation::of(dir, out), bytes)?, bytes)
        }
    };
    // `written`: the series' bytes so far (`before_last`: before the last step's row), so a
    // checkpoint knows its length without a flush, and the last good state after an undone
    // step knows where its series ends.
    let mut before_last = written;
    let mut csv = std::io::BufWriter::new(file);
    if first == 0 {
        let initial = FluidRow {
            t_s: 0.0,
            inflow_velocity_m_s: fluid.bulk_velocity(0.0),
            flow_rate_m3_s: 0.0,
            pressure_drop_pa: 0.0,
            max_divergence: 0.0,
            force_residual: 0.0,
        };
        let mut lines = format!("{FLUID_SERIES_HEADER}\n").into_bytes();
        write_fluid_row(&mut lines, &initial).and_then(|_| csv.write_all(&lines)).map_err(|e| ParticipantError::Write { path: series.clone(), source: e })?;
        written = lines.len() as u64;
        before_last = written;
    }
    let mut endpoint = Endpoint::<shm::Service>::open(run_id, Participant::Fluid, Options::default());
    // Dropped last (after the files and the report): it waits for the recorder.
    let mut ended_feed: Option<EndedFeed> = None;
    let iterate = plan.viscous_exchanges > 1;
    let mut undone = false;
    let mut feed_error: Option<FeedError> = None;
    let outcome: Result<FluidStats, CoupledError> = (|| {
        let ep = endpoint.as_mut().map_err(|e| CoupledError::Setup(e.to_string()))?;
        let mut link = IpcLink::handshake(ep, &plan, STEP_TIMEOUT)?;
        let mut feed = None;
        if frames {
            let u = fluid.bulk_velocity(plan.time_s(first));
            match CoupledFluidFeed::open(run_id, scene, scene_path, &fluid.ns, first, plan.steps, plan.dt_s, plan.initial_centroid_m, u) {
                Ok(f) => feed = Some(f),
                Err(e) => feed_error = Some(e),
            }
        }
        let mut io_error = None;
        let result = serve(&mut link, &mut fluid, plan.markers, first..plan.steps, iterate, |k, fluid, markers| {
            let div = fluid.stats.last_divergence;
            if let Some(f) = feed.as_mut() {
                f.after_step(k, &fluid.ns, markers, fluid.bulk_velocity(plan.time_s(k + 1)), div);
            }
            before_last = written;
            if plan.series_row_after(k) {
                let mut line = Vec::new();
                match write_fluid_row(&mut line, &row(&plan, fluid, k + 1, div)).and_then(|_| csv.write_all(&line)) {
                    Ok(()) => written += line.len() as u64,
                    Err(e) => {
                        io_error.get_or_insert(e);
                    }
                }
            }
            if checkpoints.due(k + 1) && io_error.is_none() {
                if let Err(e) = csv.flush().and_then(|_| checkpoints.write(k + 1, &fluid.checkpoint(written))) {
                    io_error.get_or_insert(e);
                }
            }
        });
        // An iterated run's plasma is a step ahead of the cell when the link fails: that
        // step was never reported, so the recording ends at the accepted one.
        if iterate && matches!(result, Err(CoupledError::Link(_))) {
            undone = fluid.undo_last_step();
        }
        if let Some(f) = feed {
            let (status, message) = match &result {
                Ok(_) => (Status::Ok, "completed".to_string()),
                Err(e) => (status_of(e), e.to_string()),
            };
            let u = fluid.bulk_velocity(plan.time_s(fluid.stats.steps));
            ended_feed = Some(f.end(fluid.stats.steps, &fluid.ns, u, fluid.stats.max_divergence, status, &message));
        }
        let stats = result?;
        match io_error.map_or_else(|| csv.flush(), Err) {
            Ok(()) => Ok(stats),
            Err(e) => Err(CoupledError::Setup(write_failure(&series, &e))),
        }
    })();
    let _ = csv.flush();
    let (status, message) = match &outcome {
        Ok(_) => (Status::Ok, "completed".to_string()),
        Err(e) => (status_of(e), e.to_string()),
    };
    if let Err(e) = &outcome {
        write_last_good(&mut fluid, &mut checkpoints, e, first, (written, before_last), undone);
    }
    let stats = fluid.stats;
    let results = serde_json::json!({
        "run_id": run_id,
        "dt_s": plan.dt_s,
        "fluid_max_stable_dt_s": plan.fluid_max_dt_s,
        "max_force_residual": stats.max_force_residual,
        "max_divergence_1_s": stats.max_divergence,
        "viscosity_ratio": plan.viscosity_ratio,
        "thermal_fluctuations": fluid.ns.thermal_fluctuations().is_some(),
        "max_forcing_m_s2": stats.max_forcing,
        "max_forcing_change_m_s2": stats.max_forcing_change,
        "frames": frames_report(frames, ended_feed.as_ref().map(|e| e.stats), feed_error),
        "checkpoints": checkpoints.report(),
        "files": ["fluid_series.csv"],
    });
    if let Ok(ep) = endpoint {
        ep.close();
    }
    Ok(report(Participant::Fluid, status, message, stats.steps, start, results))
}
