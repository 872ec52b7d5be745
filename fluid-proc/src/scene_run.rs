//! Running a fluid-only scene (`[fluid]`, backend `periodic-channel`): the code shared by
//! the `fluid-proc` binary, `rbc check` and the tests.
//!
//! Outputs (in the run directory):
//! - `series.csv`, one row per time step (every step: the runs are short and the row is
//!   cheap), header [`SERIES_HEADER`]: time, imposed bulk velocity U(t), the flow rate
//!   measured on the field at x = 0, the pressure drop over L_x from the flow-rate forcing
//!   (Δp = ρ c L_x, [`StokesChannel::forcing`]) and the max |div u| after the step;
//! - `profile.csv` at the end of an `ok` run, header [`PROFILE_HEADER`]: u at the
//!   x-face i = n_x/2 on the cell-centred (y, z) points of the cross-section;
//! - instead, after a failed stability check, `last_good_profile.csv` (the profile of the
//!   last state that passed every check) and a series that stops at the last good step.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use scene::{FluidScheme, FluidSpec, InflowKind, InflowSpec, ParticipantReport, Scene, SceneError, Status};

use crate::mac::{StokesChannel, TimeScheme};
use crate::waveform::{SinusoidalKind, Waveform};
use crate::Grid;

/// Header of `series.csv`.
pub const SERIES_HEADER: &str = "t_s,inflow_velocity_m_s,flow_rate_m3_s,pressure_drop_pa,max_divergence";
/// Header of `profile.csv` / `last_good_profile.csv`.
pub const PROFILE_HEADER: &str = "y_m,z_m,u_m_s";

/// The `[fluid]` table of a scene, or an error naming the key.
pub fn fluid_spec<'a>(scene: &'a Scene, path: &Path) -> Result<&'a FluidSpec, SceneError> {
    scene.fluid.as_ref().ok_or_else(|| SceneError::Key {
        path: path.into(),
        key: "fluid".into(),
        message: "missing: fluid-proc needs a [fluid] table".into(),
    })
}

/// Builds the inflow waveform of `[fluid.inflow]` with the validating constructors of
/// [`Waveform`]; a table file is read relative to the scene file `scene_path`.
pub fn waveform_from_spec(inflow: &InflowSpec, scene_path: &Path) -> Result<Waveform, SceneError> {
    let key_err = |key: &str, message: String| SceneError::Key { path: scene_path.into(), key: format!("fluid.inflow.{key}"), message };
    let si = |q: Option<f64>| q.unwrap_or(f64::NAN);
    let built = match inflow.kind {
        InflowKind::Constant => Waveform::constant(
            si(inflow.velocity.map(|v| v.si())),
            si(inflow.relax_time.map(|v| v.si())),
            si(inflow.ramp_time.map(|v| v.si())),
        ),
        InflowKind::Stepwise => Waveform::stepwise(
            si(inflow.forward_velocity.map(|v| v.si())),
            si(inflow.period.map(|v| v.si())),
            si(inflow.ramp_time.map(|v| v.si())),
        ),
        InflowKind::Sinusoidal => {
            let kind = match inflow.waveform.as_deref() {
                Some("I1") => SinusoidalKind::I1,
                Some("I2") => SinusoidalKind::I2,
                Some("I3") => SinusoidalKind::I3,
                Some("I4") => SinusoidalKind::I4,
                other => {
                    return Err(key_err("waveform", format!("value {other:?} is not accepted: \"I1\", \"I2\", \"I3\" or \"I4\"")))
                }
            };
            Waveform::sinusoidal_with_period(kind, si(inflow.amplitude.map(|v| v.si())), si(inflow.period.map(|v| v.si())))
        }
        InflowKind::Table => {
            let file = inflow.file.as_deref().ok_or_else(|| key_err("file", "missing: kind = \"table\" needs file".into()))?;
            let full = scene_path.parent().unwrap_or(Path::new(".")).join(file);
            let text = std::fs::read_to_string(&full)
                .map_err(|e| key_err("file", format!("cannot read `{}`: {e}", full.display())))?;
            return Waveform::from_csv(&text).map_err(|e| key_err("file", format!("`{}`: {e}", full.display())));
        }
    };
    built.map_err(|e| SceneError::Key { path: scene_path.into(), key: "fluid.inflow".into(), message: e.to_string() })
}

/// The cell grid of a `[fluid]` table (spacing L/n per axis).
pub fn grid_of(f: &FluidSpec) -> Grid {
    let [nx, ny, nz] = f.cells;
    let ext = [f.length.si(), f.width.si(), f.height.si()];
    Grid { n: f.cells, h: [ext[0] / nx as f64, ext[1] / ny as f64, ext[2] / nz as f64] }
}

/// Number of time steps of a `[fluid]` table: duration / time_step rounded to nearest.
pub fn steps_of(f: &FluidSpec) -> u64 {
    (f.duration.si() / f.time_step.si()).round().max(1.0) as u64
}

/// Builds everything a run needs (waveform, solver) so that a scene that cannot run is
/// refused (exit 2) before anything is written.
pub fn preflight(scene: &Scene, scene_path: &Path) -> Result<(Waveform, StokesChannel), SceneError> {
    let f = fluid_spec(scene, scene_path)?;
    let waveform = waveform_from_spec(&f.inflow, scene_path)?;
    let scheme = match f.scheme {
        FluidScheme::Bdf2 => TimeScheme::Bdf2,
        FluidScheme::BackwardEuler => TimeScheme::BackwardEuler,
    };
    let nu = f.viscosity.si() / f.density.si();
    let solver = StokesChannel::new(grid_of(f), nu, f.time_step.si(), scheme)
        .map_err(|e| SceneError::Key { path: scene_path.into(), key: "fluid".into(), message: e.to_string() })?;
    Ok((waveform, solver))
}

/// Writes the cross-section profile at x index n_x/2 of `solver`'s current field.
fn write_profile(solver: &StokesChannel, path: &Path) -> std::io::Result<()> {
    let g = &solver.grids.u;
    let [nx, ny, nz] = g.n;
    let [_, hy, hz] = g.h;
    let mut text = String::with_capacity(ny * nz * 40);
    text.push_str(PROFILE_HEADER);
    text.push('\n');
    let i = nx / 2;
    for k in 0..nz {
        for j in 0..ny {
            text.push_str(&format!("{:.9e},{:.9e},{:.12e}\n", (j as f64 + 0.5) * hy, (k as f64 + 0.5) * hz, solver.vel.u[g.idx(i, j, k)]));
        }
    }
    std::fs::write(path, text)
}

/// u_max / u_mean on the cross-section at x index n_x/2 (u_mean = Q / (L_y L_z)); `None`
/// when the mean is below 1e-9 of `u_peak` (the flow is at rest or reversing).
fn profile_ratio(solver: &StokesChannel, u_peak: f64) -> Option<f64> {
    let g = &solver.grids.u;
    let [nx, ny, nz] = g.n;
    let i = nx / 2;
    let vals: Vec<f64> = (0..nz).flat_map(|k| (0..ny).map(move |j| (j, k))).map(|(j, k)| solver.vel.u[g.idx(i, j, k)]).collect();
    let mean = vals.iter().sum::<f64>() / vals.len() as f64;
    // Forward flow only: at rest or reversing, u_max/u_mean says nothing about the profile.
    (mean > 1e-9 * u_peak).then(|| vals.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v)) / mean)
}

/// Runs a fluid-only scene and writes its outputs into `out`. Scene problems are
/// `Err` (exit 2); I/O failures become a `failed` report and a non-finite velocity an
/// `unstable` one, never a panic.
pub fn run_fluid_scene(scene: &Scene, scene_path: &Path, out: &Path) -> Result<ParticipantReport, SceneError> {
    let start = Instant::now();
    let (waveform, mut solver) = preflight(scene, scene_path)?;
    let f = fluid_spec(scene, scene_path)?;
    let steps = steps_of(f);
    let dt = f.time_step.si();
    let (lx, ly, lz) = (f.length.si(), f.width.si(), f.height.si());
    let rho = f.density.si();
    let mut status = Status::Ok;
    let mut message = String::from("completed");
    let mut files = Vec::new();
    let mut max_div = 0.0f64;
    let mut max_q_err = 0.0f64;
    let mut last = (0.0, 0.0, 0.0); // (t, U, Δp) of the last good step
    let mut last_good = solver.vel.clone();
    let q_peak = (waveform.peak_velocity() * ly * lz).max(f64::MIN_POSITIVE);
    let fail = |e: std::io::Error, what: &str| format!("cannot write {what} in {}: {e}", out.display());
    let io: Result<(), String> = (|| {
        let mut csv = std::io::BufWriter::new(std::fs::File::create(out.join("series.csv")).map_err(|e| fail(e, "series.csv"))?);
        writeln!(csv, "{SERIES_HEADER}").map_err(|e| fail(e, "series.csv"))?;
        files.push("series.csv".to_string());
        for n in 1..=steps {
            let t = n as f64 * dt;
            let u_in = waveform.velocity(t);
            let q = u_in * ly * lz;
            solver.step(Some(q));
            let finite = solver.vel.u.iter().chain(&solver.vel.v).chain(&solver.vel.w).all(|x| x.is_finite());
            if !finite || !solver.forcing().is_finite() {
                solver.vel = last_good.clone();
                status = Status::Unstable;
                message = format!(
                    "unstable: check `finite velocity` failed at step {n} (t = {t:.6e} s); series.csv holds the {} good steps, the last good state's profile is in last_good_profile.csv",
                    n - 1
                );
                break;
            }
            let q_meas = solver.grids.flow_rate(&solver.vel);
            let div = solver.max_divergence();
            max_div = max_div.max(div);
            // Relative to the waveform's peak flow rate (a zero crossing would divide by ~0).
            max_q_err = max_q_err.max((q_meas - q).abs() / q_peak);
            let dp = rho * solver.forcing() * lx;
            writeln!(csv, "{t:.9e},{u_in:.12e},{q_meas:.15e},{dp:.12e},{div:.6e}").map_err(|e| fail(e, "series.csv"))?;
            last = (t, u_in, dp);
            last_good.clone_from(&solver.vel);
        }
        csv.flush().map_err(|e| fail(e, "series.csv"))?;
        let name = if status == Status::Ok { "profile.csv" } else { "last_good_profile.csv" };
        write_profile(&solver, &out.join(name)).map_err(|e| fail(e, name))?;
        files.push(name.to_string());
        Ok(())
    })();
    if let Err(e) = io {
        status = Status::Failed;
        message = e;
    }
    let grid = grid_of(f);
    let steps_done = if status == Status::Unstable { solver.steps() - 1 } else { solver.steps() };
    let results = serde_json::json!({
        "backend": f.backend.name(),
        "cells": grid.n,
        "spacing_m": grid.h,
        "kinematic_viscosity_m2_s": solver.nu,
        "time_step_s": dt,
        "steps": steps_done,
        "final_time_s": last.0,
        "final_inflow_velocity_m_s": last.1,
        "final_pressure_drop_pa": last.2,
        "max_divergence_1_s": max_div,
        "max_flow_rate_error_over_peak": max_q_err,
        "profile_u_max_over_u_mean": profile_ratio(&solver, waveform.peak_velocity()),
        "files": files,
    });
    Ok(ParticipantReport {
        participant: "fluid-proc".into(),
        status,
        message,
        steps: steps_done,
        wall_time_s: start.elapsed().as_secs_f64(),
        results,
    })
}
