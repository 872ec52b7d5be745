//! The cell participant of a coupled run: derive the plan, verify it with the fluid side,
//! run the membrane's side of the coupled step, write `cell_series.csv`, the final (or last
//! good) membrane and the report.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use coupling::observe::Observer;
use coupling::series::{cell_series_header, membrane_csv, membrane_file, triangles_csv, write_cell_row, TRIANGLES_FILE};
use coupling::step::{run_cell_side, CoupledError};
use coupling::{derive, Derived};
use ipc::protocol::Participant;
use ipc::transport::{shm, Endpoint, Options};
use scene::{ParticipantReport, Scene, Status};

use coupling::checkpoint::CellCheckpoint;
use scene::checkpoint::{continue_series, Checkpoints, Continuation};

use crate::feed::{CoupledCellFeed, FeedError};
use crate::link::{IpcLink, STEP_TIMEOUT};
use crate::progress::Progress;
use crate::{frames_report, report, status_of, write_failure, ParticipantError};

/// This side's name in checkpoint folders.
const SIDE: &str = "cell";

/// Runs the cell side of coupled run `run_id`, publishing recording frames when `frames`,
/// from the start or continuing from the checkpoint folder `resume_from`. `Err` only for a
/// scene (or a checkpoint) it cannot run.
pub fn run_cell_participant(
    scene: &Scene,
    scene_path: &Path,
    out: &Path,
    run_id: &str,
    frames: bool,
    resume_from: Option<&Path>,
) -> Result<ParticipantReport, ParticipantError> {
    let start = Instant::now();
    let Derived { plan, mut membrane } = derive(scene, scene_path)?;
    let groups = coupling::groups::of_scene(scene, &plan, &membrane)?;
    eprintln!("cell-proc: {}", groups.line());
    let series = out.join("cell_series.csv");
    let mut observer = Observer::new(scene, &membrane);
    let mut checkpoints = Checkpoints::new(scene, out, SIDE, plan.steps, plan.dt_s);
    let (first, file) = match resume_from {
        None => {
            let file = std::fs::File::create(&series).map_err(|e| ParticipantError::Write { path: series.clone(), source: e })?;
            (0, file)
        }
        Some(dir) => {
            let (header, ck): (_, CellCheckpoint) = checkpoints.open(dir)?;
            membrane.restore(ck.membrane).map_err(|e| ParticipantError::Checkpoint(format!("checkpoint {}: {e}", dir.display())))?;
            observer.restore(ck.observer);
            (header.step, continue_series(&series, dir, Continuation::of(dir, out), ck.series_bytes)?)
        }
    };
    let mut csv = std::io::BufWriter::new(file);
    if first == 0 {
        let shape = observer.sample(0.0, &membrane);
        writeln!(csv, "{}", cell_series_header())
            .and_then(|_| write_cell_row(&mut csv, 0.0, &membrane, &shape))
            .map_err(|e| ParticipantError::Write { path: series.clone(), source: e })?;
    }
    let mut endpoint = Endpoint::<shm::Service>::open(run_id, Participant::Cell, Options::default());
    let mut feed: Option<CoupledCellFeed> = None;
    let mut feed_error: Option<FeedError> = None;
    let outcome: Result<(), CoupledError> = (|| {
        let ep = endpoint.as_mut().map_err(|e| CoupledError::Setup(e.to_string()))?;
        let mut link = IpcLink::handshake(ep, &plan, STEP_TIMEOUT)?;
        if frames {
            // Recording is optional: a feed that cannot open is reported, the run goes on.
            match CoupledCellFeed::open(run_id, scene, &membrane, first, plan.steps, plan.dt_s) {
                Ok(f) => feed = Some(f),
                Err(e) => feed_error = Some(e),
            }
        }
        let mut io_error = None;
        let mut progress = Progress::new(plan.steps, plan.dt_s);
        run_cell_side(&mut link, &mut membrane, plan.dt_s, first..plan.steps, |k, m, exchange| {
            progress.tick(k + 1);
            if let Some(f) = feed.as_mut() {
                f.after_step(k, m, exchange);
            }
            if plan.series_row_after(k) {
                let t = plan.time_s(k + 1);
                let shape = observer.sample(t, m);
                if let Err(e) = write_cell_row(&mut csv, t, m, &shape) {
                    io_error.get_or_insert(e);
                }
            }
            if checkpoints.due(k + 1) && io_error.is_none() {
                let written = csv.flush().and_then(|_| csv.get_ref().metadata()).map(|md| md.len()).and_then(|series_bytes| {
                    checkpoints.write(k + 1, &CellCheckpoint { membrane: m.snapshot(), observer: observer.state().clone(), series_bytes })
                });
                if let Err(e) = written {
                    io_error.get_or_insert(e);
                }
            }
        })?;
        match io_error.map_or_else(|| csv.flush(), Err) {
            Ok(()) => Ok(()),
            Err(e) => Err(CoupledError::Setup(write_failure(&series, &e))),
        }
    })();
    let _ = csv.flush();
    let (mut status, mut message) = match &outcome {
        Ok(()) => (Status::Ok, "completed".to_string()),
        Err(e) => (status_of(e), e.to_string()),
    };
    // The last good state (a failed check leaves the membrane as it was; a failed link
    // stops it before its move), of the step the fluid side's is of (docs/checkpoints.md).
    let step = membrane.solver().state.step;
    if matches!(&outcome, Err(e) if !matches!(e, CoupledError::Setup(_))) && step > first {
        let written = csv.get_ref().metadata().and_then(|md| {
            checkpoints.write_last_good(step, &CellCheckpoint { membrane: membrane.snapshot(), observer: observer.state().clone(), series_bytes: md.len() })
        });
        if let Err(e) = written {
            eprintln!("cell-proc: cannot write the last good state: {e}");
        }
    }
    // Dropped last (after the files and the report): it waits for the recorder.
    let ended_feed = feed.map(|f| f.end(&membrane, status, &message));
    let name = membrane_file(status == Status::Ok);
    for (file, text) in [(name, membrane_csv(&membrane)), (TRIANGLES_FILE, triangles_csv(membrane.triangles()))] {
        if let Err(e) = std::fs::write(out.join(file), text) {
            (status, message) = (Status::Failed, write_failure(&out.join(file), &e));
        }
    }
    let s = membrane.summary();
    let est = plan.cell_estimate;
    let results = serde_json::json!({
        "run_id": run_id,
        "dimensionless_groups": groups,
        "dt_s": plan.dt_s,
        "dt_limited_by": plan.dt_limit.name(),
        "cell_max_stable_dt_s": plan.cell_max_dt_s,
        "flow_max_dt_s": plan.flow_max_dt_s.is_finite().then_some(plan.flow_max_dt_s),
        "peak_shear_rate_1_s": plan.peak_shear_rate_1_s,
        "stable_step_estimate_s": { "shear": est.shear_s, "area": est.area_s, "bending": est.bending_s, "mean_edge_m": est.mean_edge_m },
        "markers": membrane.marker_count(),
        "membrane_viscosity": membrane.has_membrane_viscosity(),
        "thermal_noise": membrane.has_thermal_noise(),
        "marker_scheme": membrane.marker_scheme(),
        "network_moduli": membrane.solver().model.network_moduli_si(),
        "volume_corrected": { "total_rel": membrane.volume_corrected().0, "max_per_step_rel": membrane.volume_corrected().1 },
        "membrane_viscosity_stiffness": membrane.viscous_stiffness(),
        "max_viscous_iterations": membrane.max_viscous_iterations(),
        "viscous_exchanges": {
            "max_per_step": membrane.viscous_exchanges().max,
            "tolerance": membrane.viscous_exchanges().tolerance,
            "taken": membrane.exchange_stats(),
        },
        "cytosol": cytosol_report(&membrane, plan.dt_s),
        "final_centroid_m": s.centroid_m,
        "final_area_rel_err": s.area_rel_err,
        "final_volume_rel_err": s.volume_rel_err,
        "shape": observer.shape(&membrane),
        "initial_shape": observer.initial_shape,
        "terminal_window_start_s": observer.from_s,
        "tank_treading_hz": observer.frequencies(),
        "tank_treading_turned_rad": observer.turned(),
        "circulation": observer.circulation(),
        "element_strain": observer.element_strain(),
        "frames": frames_report(frames, ended_feed.as_ref().map(|e| e.stats), feed_error),
        "checkpoints": checkpoints.report(),
        "files": ["cell_series.csv", name],
    });
    if let Ok(ep) = endpoint {
        ep.close();
    }
    Ok(report(Participant::Cell, status, message, membrane.solver().state.step, start, results))
}

/// What the cell's summary says about its DPD cytosol (null without one): particles, the
/// coupled particle mass, the sub-steps per coupled step, bounce-backs, inside tests and the
/// kinetic temperature against the scene's.
fn cytosol_report(m: &cell_proc::coupled::CoupledMembrane, dt_s: f64) -> serde_json::Value {
    let Some(cy) = m.cytosol() else { return serde_json::Value::Null };
    let u = m.solver().model.units;
    serde_json::json!({
        "particles": cy.positions().len(),
        "particle_mass_kg": cy.params.dpd.mass * u.mass_kg,
        "viscosity_pa_s": u.viscosity_si(cy.params.target_viscosity),
        "substep_s": dt_s / cy.substeps_for(dt_s / u.time_s) as f64,
        "substeps_per_step": cy.counters.substeps_per_step,
        "substeps": cy.counters.substeps,
        "collisions": cy.counters.collisions,
        "inside_tests": cy.counters.inside_tests,
        "temperature_ratio": cy.temperature() / cy.params.dpd.kbt,
    })
}
