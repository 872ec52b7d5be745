//! Running a fluid-only scene (`[fluid]`, backends `periodic-channel`, `channel`,
//! `shear`): the code shared by the `fluid-proc` binary, `rbc check` and the tests.
//!
//! Outputs (in the run directory):
//! - `series.csv`, one row every `fluid.series_every` steps (default 1) and after the last
//!   step, header [`SERIES_HEADER`]:
//!   time; the driving velocity (channels: the bulk inflow velocity U(t); shear: the upper
//!   wall's velocity γ̇ L_z/2); the flow rate through x = 0 and through x = L_x (periodic
//!   x: the same face); the pressure drop over L_x ([`NavierStokes::pressure_drop`]); the
//!   max |div u| after the step; the Courant number Σ max|u_c| Δt/h_c; the shear rate
//!   (channels: the paper's U/L_z; shear: γ̇(t));
//! - `profile.csv` ([`PROFILE_HEADER`]): u on the x-face i = n_x/2 at the cell-centred
//!   (y, z) points;
//! - `centreline.csv` (`channel` only, [`CENTRELINE_HEADER`]): u on every x-face at the
//!   cell-centred point nearest the channel axis (how a plug inflow develops);
//! - `final_state.bin`: the whole state (bincode [`FluidState`]).
//!
//! After a failed stability check the run stops `unstable`, the series ends at the last
//! good step, and the profile and state files are named `last_good_profile.csv`,
//! `last_good_centreline.csv` and `last_good_state.bin` (the last state that passed every
//! check).

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use scene::checkpoint::{continue_series, CheckpointError, Checkpoints, Continuation};
use scene::{FluidBackend, FluidScheme, FluidSpec, InflowKind, InflowProfile, InflowSpec, ParticipantReport, Scene, SceneError, ShearSpec, Status};
use serde::{Deserialize, Serialize};

use crate::mac::{AxisKind, BoundaryValues, MacLayout};
use crate::ns::{developed_profile, NavierStokes, TimeScheme};
use crate::waveform::{SinusoidalKind, Waveform};
use crate::Grid;

/// Header of `series.csv`.
pub const SERIES_HEADER: &str = "t_s,inflow_velocity_m_s,flow_rate_m3_s,outflow_rate_m3_s,pressure_drop_pa,max_divergence,courant,shear_rate_1_s";
/// Header of `profile.csv` / `last_good_profile.csv`.
pub const PROFILE_HEADER: &str = "y_m,z_m,u_m_s";
/// Header of `centreline.csv` / `last_good_centreline.csv`.
pub const CENTRELINE_HEADER: &str = "x_m,u_m_s";

/// The whole fluid state in SI, as written to `final_state.bin` / `last_good_state.bin`
/// (bincode 1, little-endian). Component arrays are x fastest on the grids of
/// [`MacLayout::component`] for the backend's axis kinds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FluidState {
    /// Backend name.
    pub backend: String,
    /// Time of the state (s).
    pub t_s: f64,
    /// Cells per axis.
    pub cells: [usize; 3],
    /// Spacing per axis (m).
    pub spacing_m: [f64; 3],
    /// x-velocity (m/s).
    pub u_m_s: Vec<f64>,
    /// y-velocity (m/s).
    pub v_m_s: Vec<f64>,
    /// z-velocity (m/s).
    pub w_m_s: Vec<f64>,
    /// Pressure at cell centres (Pa).
    pub pressure_pa: Vec<f64>,
}

/// The `[fluid]` table of a scene, or an error naming the key.
pub fn fluid_spec<'a>(scene: &'a Scene, path: &Path) -> Result<&'a FluidSpec, SceneError> {
    scene.fluid.as_ref().ok_or_else(|| SceneError::Key { path: path.into(), key: "fluid".into(), message: "missing: fluid-proc needs a [fluid] table".into() })
}

/// Builds the inflow waveform of `[fluid.inflow]` with the validating constructors of
/// [`Waveform`]; a table file is read relative to the scene file `scene_path`. Errors name
/// the key that carries the bad value.
pub fn waveform_from_spec(inflow: &InflowSpec, scene_path: &Path) -> Result<Waveform, SceneError> {
    let key_err = |key: &str, message: String| SceneError::Key { path: scene_path.into(), key: format!("fluid.inflow.{key}"), message };
    let si = |q: Option<f64>| q.unwrap_or(f64::NAN);
    let (built, key) = match inflow.kind {
        InflowKind::Constant => (
            Waveform::constant(si(inflow.velocity.map(|v| v.si())), si(inflow.relax_time.map(|v| v.si())), si(inflow.ramp_time.map(|v| v.si()))),
            "velocity, relax_time, ramp_time",
        ),
        InflowKind::Stepwise => (
            Waveform::stepwise(si(inflow.forward_velocity.map(|v| v.si())), si(inflow.period.map(|v| v.si())), si(inflow.ramp_time.map(|v| v.si()))),
            "forward_velocity, period, ramp_time",
        ),
        InflowKind::Sinusoidal => {
            let kind = match inflow.waveform.as_deref() {
                Some("I1") => SinusoidalKind::I1,
                Some("I2") => SinusoidalKind::I2,
                Some("I3") => SinusoidalKind::I3,
                Some("I4") => SinusoidalKind::I4,
                other => return Err(key_err("waveform", format!("value {other:?} is not accepted: \"I1\", \"I2\", \"I3\" or \"I4\""))),
            };
            (Waveform::sinusoidal_with_period(kind, si(inflow.amplitude.map(|v| v.si())), si(inflow.period.map(|v| v.si()))), "amplitude, period")
        }
        InflowKind::Table => {
            let file = inflow.file.as_deref().ok_or_else(|| key_err("file", "missing: kind = \"table\" needs file".into()))?;
            let full = scene_path.parent().unwrap_or(Path::new(".")).join(file);
            let text = std::fs::read_to_string(&full).map_err(|e| key_err("file", format!("cannot read `{}`: {e}", full.display())))?;
            return Waveform::from_csv(&text).map_err(|e| key_err("file", format!("`{}`: {e}", full.display())));
        }
    };
    built.map_err(|e| SceneError::Key { path: scene_path.into(), key: "fluid.inflow".into(), message: format!("{e} (keys {key})") })
}

/// The cell grid of a `[fluid]` table (spacing L/n per axis).
pub fn grid_of(f: &FluidSpec) -> Grid {
    let [nx, ny, nz] = f.cells;
    let ext = [f.length.si(), f.width.si(), f.height.si()];
    Grid { n: f.cells, h: [ext[0] / nx as f64, ext[1] / ny as f64, ext[2] / nz as f64] }
}

/// Number of time steps of a `[fluid]` table ([`scene::steps_for`] of its duration and step).
pub fn steps_of(f: &FluidSpec) -> u64 {
    scene::steps_for(f.duration.si(), f.time_step.si())
}

/// The axis kinds of a backend.
pub fn axis_kinds(backend: FluidBackend) -> [AxisKind; 3] {
    match backend {
        FluidBackend::PeriodicChannel => [AxisKind::Periodic, AxisKind::Walls, AxisKind::Walls],
        FluidBackend::Channel => [AxisKind::InflowOutflow, AxisKind::Walls, AxisKind::Walls],
        FluidBackend::Shear => [AxisKind::Periodic, AxisKind::Periodic, AxisKind::Walls],
    }
}

/// What drives the flow of a scene, evaluated at any time.
pub enum Drive {
    /// periodic-channel: flow rate U(t) L_y L_z.
    FlowRate(Waveform),
    /// channel: inflow U(t) f(y, z) (f has mean 1).
    Inflow(Waveform, Vec<f64>),
    /// shear: γ̇(t) = rate or rate · sin(2πt/period).
    Shear {
        /// Shear rate (amplitude) (1/s).
        rate: f64,
        /// Oscillation period (s).
        period: Option<f64>,
    },
}

impl Drive {
    /// The bulk-velocity waveform U(t) of the channels; `None` for the shear box (whose
    /// plasma has no mean displacement).
    pub fn waveform(&self) -> Option<&Waveform> {
        match self {
            Drive::FlowRate(w) | Drive::Inflow(w, _) => Some(w),
            Drive::Shear { .. } => None,
        }
    }

    /// The driving velocity at `t`: U(t) for the channels, the upper wall's γ̇ L_z/2 for
    /// shear (m/s).
    pub fn velocity(&self, t: f64, lz: f64) -> f64 {
        match self {
            Drive::FlowRate(w) | Drive::Inflow(w, _) => w.velocity(t),
            Drive::Shear { .. } => 0.5 * self.shear_rate(t, lz) * lz,
        }
    }

    /// The shear rate at `t`: U(t)/L_z for the channels (the paper's), γ̇(t) for shear (1/s).
    pub fn shear_rate(&self, t: f64, lz: f64) -> f64 {
        match self {
            Drive::FlowRate(w) | Drive::Inflow(w, _) => w.velocity(t) / lz,
            Drive::Shear { rate, period: None } => *rate,
            Drive::Shear { rate, period: Some(p) } => rate * (2.0 * std::f64::consts::PI * t / p).sin(),
        }
    }

    /// The paper's peak mean shear rate γ̄ (1/s): max|U|/L_z for the channels
    /// ([`Waveform::peak_shear_rate`]), |γ̇| for the shear box.
    pub fn peak_shear_rate(&self, lz: f64) -> f64 {
        match self {
            Drive::FlowRate(w) | Drive::Inflow(w, _) => w.peak_shear_rate(lz),
            Drive::Shear { rate, .. } => rate.abs(),
        }
    }

    /// The largest |driving velocity| over the run (m/s): the bulk velocity's peak for the
    /// channels, the wall speed γ̇ L_z/2 for the shear box; a scale for error measures.
    pub fn peak_velocity(&self, lz: f64) -> f64 {
        match self {
            Drive::FlowRate(w) | Drive::Inflow(w, _) => w.peak_velocity(),
            Drive::Shear { rate, .. } => 0.5 * rate.abs() * lz,
        }
    }

    /// The boundary values and flow-rate constraint of time `t` on `layout`.
    pub fn boundary(&self, t: f64, layout: &MacLayout) -> (BoundaryValues, Option<f64>) {
        let mut bv = BoundaryValues::at_rest(layout);
        let [_, ly, lz] = layout.cells.extent();
        match self {
            Drive::FlowRate(w) => (bv, Some(w.velocity(t) * ly * lz)),
            Drive::Inflow(w, profile) => {
                let u = w.velocity(t);
                bv.inflow.iter_mut().zip(profile).for_each(|(b, f)| *b = u * f);
                (bv, None)
            }
            Drive::Shear { .. } => {
                let wall = 0.5 * self.shear_rate(t, lz) * lz;
                bv.wall[2][0][0] = -wall;
                bv.wall[2][1][0] = wall;
                (bv, None)
            }
        }
    }
}

/// The drive of the scene's `[fluid]` (waveform or shear), without building a solver.
pub fn drive(scene: &Scene, scene_path: &Path) -> Result<Drive, SceneError> {
    let f = fluid_spec(scene, scene_path)?;
    drive_of(f, &grid_of(f), scene_path)
}

fn drive_of(f: &FluidSpec, grid: &Grid, scene_path: &Path) -> Result<Drive, SceneError> {
    let key = |k: &str, message: String| SceneError::Key { path: scene_path.into(), key: k.into(), message };
    match f.backend {
        FluidBackend::Shear => {
            let ShearSpec { rate, period } = f.shear.as_ref().ok_or_else(|| key("fluid.shear", "missing: backend = \"shear\" needs [fluid.shear]".into()))?;
            Ok(Drive::Shear { rate: rate.si(), period: period.map(|p| p.si()) })
        }
        backend => {
            let inflow = f.inflow.as_ref().ok_or_else(|| key("fluid.inflow", "missing: the channels need [fluid.inflow]".into()))?;
            let w = waveform_from_spec(inflow, scene_path)?;
            if backend == FluidBackend::PeriodicChannel {
                return Ok(Drive::FlowRate(w));
            }
            let [_, ny, nz] = grid.n;
            let profile = match f.inflow_profile.unwrap_or(InflowProfile::Plug) {
                InflowProfile::Plug => vec![1.0; ny * nz],
                InflowProfile::Developed => developed_profile(grid).map_err(|e| key("fluid.cells", e.to_string()))?,
            };
            Ok(Drive::Inflow(w, profile))
        }
    }
}

/// Builds everything a run needs (drive, solver) so that a scene that cannot run is
/// refused (exit 2) before anything is written.
pub fn preflight(scene: &Scene, scene_path: &Path) -> Result<(Drive, NavierStokes), SceneError> {
    let dt = fluid_spec(scene, scene_path)?.time_step.si();
    solver_for(scene, scene_path, dt)
}

/// The drive and the solver of the scene's `[fluid]` table planned for the step `dt_s`
/// (s): [`preflight`] with `fluid.time_step`, a coupled run with its plan's step.
pub fn solver_for(scene: &Scene, scene_path: &Path, dt_s: f64) -> Result<(Drive, NavierStokes), SceneError> {
    let f = fluid_spec(scene, scene_path)?;
    let grid = grid_of(f);
    let drive = drive_of(f, &grid, scene_path)?;
    let scheme = match f.scheme {
        FluidScheme::Bdf2 => TimeScheme::Bdf2,
        FluidScheme::BackwardEuler => TimeScheme::BackwardEuler,
    };
    let nu = f.viscosity.si() / f.density.si();
    let err = |e: crate::FluidError| SceneError::Key { path: scene_path.into(), key: "fluid".into(), message: e.to_string() };
    let layout = MacLayout::new(grid, axis_kinds(f.backend)).map_err(err)?;
    let solver = NavierStokes::new(layout, nu, dt_s, scheme).map_err(err)?;
    Ok((drive, solver))
}

/// Array index along x of the u unknowns on the physical x-face `face`.
fn u_column(solver: &NavierStokes, face: usize) -> usize {
    face - solver.layout.offset(0, 0)
}

/// u on the x-face n_x/2 at the (y, z) cell centres, y fastest.
fn mid_section(solver: &NavierStokes) -> Vec<f64> {
    let g = &solver.layout.component[0];
    let [_, ny, nz] = g.n;
    let i = u_column(solver, solver.layout.cells.n[0] / 2);
    (0..nz).flat_map(|k| (0..ny).map(move |j| (j, k))).map(|(j, k)| solver.vel[0][g.idx(i, j, k)]).collect()
}

fn write_profile(solver: &NavierStokes, path: &Path) -> std::io::Result<()> {
    let [_, ny, _] = solver.layout.cells.n;
    let [_, hy, hz] = solver.layout.cells.h;
    let mut text = String::from(PROFILE_HEADER);
    text.push('\n');
    for (m, u) in mid_section(solver).iter().enumerate() {
        let (j, k) = (m % ny, m / ny);
        text.push_str(&format!("{:.9e},{:.9e},{:.12e}\n", (j as f64 + 0.5) * hy, (k as f64 + 0.5) * hz, u));
    }
    std::fs::write(path, text)
}

fn write_centreline(solver: &NavierStokes, path: &Path) -> std::io::Result<()> {
    let g = &solver.layout.component[0];
    let [nx, ny, nz] = g.n;
    let (j, k) = (ny / 2, nz / 2);
    let mut text = String::from(CENTRELINE_HEADER);
    text.push('\n');
    for i in 0..nx {
        let x = solver.position(0, g.idx(i, j, k))[0];
        text.push_str(&format!("{x:.9e},{:.12e}\n", solver.vel[0][g.idx(i, j, k)]));
    }
    std::fs::write(path, text)
}

fn state_of(solver: &NavierStokes, backend: FluidBackend, t: f64, rho: f64) -> FluidState {
    FluidState {
        backend: backend.name().into(),
        t_s: t,
        cells: solver.layout.cells.n,
        spacing_m: solver.layout.cells.h,
        u_m_s: solver.vel[0].clone(),
        v_m_s: solver.vel[1].clone(),
        w_m_s: solver.vel[2].clone(),
        pressure_pa: solver.pressure_pa(rho),
    }
}

/// The developed duct flow's pressure drop over L_x at the bulk velocity `u` (Pa), from the
/// duct series ([`crate::reference::Duct`]): the reference of a periodic channel driven at a
/// constant velocity once it is developed (`None` for the other backends and inflows; with
/// inflow and outflow the entrance adds to it).
fn duct_series_pressure_drop(f: &FluidSpec, u: f64) -> Option<f64> {
    let constant = f.inflow.as_ref().is_some_and(|i| i.kind == InflowKind::Constant);
    (f.backend == FluidBackend::PeriodicChannel && constant && u != 0.0).then(|| {
        let duct = crate::reference::Duct { a: 0.5 * f.width.si(), b: 0.5 * f.height.si(), gradient: 1.0, mu: f.viscosity.si() }.with_mean_velocity(u);
        duct.gradient * f.length.si()
    })
}

/// u_max / u_mean on the mid cross-section (u_mean: the section's mean); `None` when the
/// mean is below 1e-9 of `u_peak` (the flow is at rest or reversing) or for shear.
fn profile_ratio(solver: &NavierStokes, backend: FluidBackend, u_peak: f64) -> Option<f64> {
    if backend == FluidBackend::Shear {
        return None;
    }
    let vals = mid_section(solver);
    let mean = vals.iter().sum::<f64>() / vals.len() as f64;
    // Forward flow only: at rest or reversing, u_max/u_mean says nothing about the profile.
    (mean > 1e-9 * u_peak).then(|| vals.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v)) / mean)
}

/// What a fluid-only run accumulates besides the solver's state (a checkpoint keeps it).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
struct RunFigures {
    max_div: f64,
    max_courant: f64,
    /// |Q − U L_y L_z| (periodic) or |Q_out − Q_in| (channel), over the peak flow rate.
    max_q_err: f64,
    /// (t, drive velocity, Δp) of the last good step.
    last: (f64, f64, f64),
}

/// The checkpoint payload of a fluid-only run ([`scene::checkpoint`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct FluidRunCheckpoint {
    ns: crate::ns::NsSnapshot,
    figures: RunFigures,
    /// Bytes of `series.csv` at the checkpoint.
    series_bytes: u64,
}

/// This side's name in checkpoint folders.
const SIDE: &str = "fluid";

/// Runs a fluid-only scene and writes its outputs into `out`, from the start or continuing
/// from the checkpoint folder `resume_from` (bit-identical to the run not interrupted).
/// Scene problems and unusable checkpoints are `Err` (exit 2); I/O failures become a
/// `failed` report and a failed stability check an `unstable` one (state kept at the last
/// good step), never a panic.
pub fn run_fluid_scene(scene: &Scene, scene_path: &Path, out: &Path, resume_from: Option<&Path>) -> Result<ParticipantReport, SceneError> {
    let start = Instant::now();
    let (drive, mut solver) = preflight(scene, scene_path)?;
    let f = fluid_spec(scene, scene_path)?;
    let steps = steps_of(f);
    let every = f.series_every.unwrap_or(1).max(1);
    let dt = f.time_step.si();
    let [lx, _, lz] = solver.layout.cells.extent();
    let nx = solver.layout.cells.n[0];
    let rho = f.density.si();
    let periodic = solver.layout.kinds[0] == AxisKind::Periodic;
    let mut status = Status::Ok;
    let mut message = String::from("completed");
    let mut files = Vec::new();
    let mut checkpoints = Checkpoints::new(scene, out, SIDE, steps, dt);
    let series = out.join("series.csv");
    let (first, mut figures, file) = match resume_from {
        None => (0, RunFigures::default(), None),
        Some(dir) => {
            let (header, ck): (_, FluidRunCheckpoint) = checkpoints.open(dir)?;
            solver.restore(ck.ns).map_err(|e| SceneError::Checkpoint(CheckpointError { path: dir.to_path_buf(), reason: e.to_string() }))?;
            (header.step, ck.figures, Some(continue_series(&series, dir, Continuation::of(dir, out), ck.series_bytes)?))
        }
    };
    let [_, ly, _] = solver.layout.cells.extent();
    let q_peak = (drive.peak_velocity(lz) * ly * lz).max(f64::MIN_POSITIVE);
    let fail = |e: std::io::Error, what: &str| format!("cannot write {what} in {}: {e}", out.display());
    let io: Result<(), String> = (|| {
        let RunFigures { max_div, max_courant, max_q_err, last } = &mut figures;
        let file = match file {
            Some(f) => f,
            None => std::fs::File::create(&series).map_err(|e| fail(e, "series.csv"))?,
        };
        let mut csv = std::io::BufWriter::new(file);
        if first == 0 {
            writeln!(csv, "{SERIES_HEADER}").map_err(|e| fail(e, "series.csv"))?;
        }
        files.push("series.csv".to_string());
        for n in first + 1..=steps {
            let t = n as f64 * dt;
            let (bv, q) = drive.boundary(t, &solver.layout);
            let info = match solver.step(&bv, q, None) {
                Ok(info) => info,
                Err(e) => {
                    status = Status::Unstable;
                    message = format!(
                        "unstable: {e}, at step {n} (t = {t:.6e} s); series.csv ends at the last good step {}, whose state is in last_good_state.bin",
                        n - 1
                    );
                    break;
                }
            };
            // Periodic x: face n_x is face 0.
            let [q_in, q_out] = solver.flow_rates_at([0, if periodic { 0 } else { nx }]);
            *max_div = max_div.max(info.max_divergence);
            *max_courant = max_courant.max(info.courant);
            let q_err = match q {
                Some(q) => (q_in - q).abs(),
                None => (q_out - q_in).abs(),
            };
            *max_q_err = max_q_err.max(q_err / q_peak);
            let dp = solver.pressure_drop(rho);
            let u_drive = drive.velocity(t, lz);
            *last = (t, u_drive, dp);
            if n % every == 0 || n == steps {
                writeln!(
                    csv,
                    "{t:.9e},{u_drive:.12e},{q_in:.15e},{q_out:.15e},{dp:.12e},{:.6e},{:.6e},{:.9e}",
                    info.max_divergence,
                    info.courant,
                    drive.shear_rate(t, lz)
                )
                .map_err(|e| fail(e, "series.csv"))?;
            }
            if checkpoints.due(n) {
                csv.flush().map_err(|e| fail(e, "series.csv"))?;
                let series_bytes = csv.get_ref().metadata().map_err(|e| fail(e, "series.csv"))?.len();
                let figures = RunFigures { max_div: *max_div, max_courant: *max_courant, max_q_err: *max_q_err, last: *last };
                checkpoints.write(n, &FluidRunCheckpoint { ns: solver.snapshot(), figures, series_bytes }).map_err(|e| fail(e, "a checkpoint"))?;
            }
        }
        csv.flush().map_err(|e| fail(e, "series.csv"))?;
        let prefix = if status == Status::Ok { "" } else { "last_good_" };
        let name = format!("{prefix}profile.csv");
        write_profile(&solver, &out.join(&name)).map_err(|e| fail(e, &name))?;
        files.push(name);
        if f.backend == FluidBackend::Channel {
            let name = format!("{prefix}centreline.csv");
            write_centreline(&solver, &out.join(&name)).map_err(|e| fail(e, &name))?;
            files.push(name);
        }
        let name = if status == Status::Ok { "final_state.bin".to_string() } else { "last_good_state.bin".to_string() };
        let bytes = bincode::serialize(&state_of(&solver, f.backend, last.0, rho)).map_err(|e| format!("cannot encode the state: {e}"))?;
        std::fs::write(out.join(&name), bytes).map_err(|e| fail(e, &name))?;
        files.push(name);
        Ok(())
    })();
    if let Err(e) = io {
        status = Status::Failed;
        message = e;
    }
    let grid = solver.layout.cells;
    let steps_done = solver.steps();
    let RunFigures { max_div, max_courant, max_q_err, last } = figures;
    let results = serde_json::json!({
        "backend": f.backend.name(),
        "cells": grid.n,
        "spacing_m": grid.h,
        "kinematic_viscosity_m2_s": solver.nu(),
        "time_step_s": dt,
        "steps": steps_done,
        "final_time_s": last.0,
        "final_inflow_velocity_m_s": last.1,
        "final_pressure_drop_pa": last.2,
        "max_divergence_1_s": max_div,
        "max_courant": max_courant,
        "max_flow_rate_error_over_peak": max_q_err,
        "profile_u_max_over_u_mean": profile_ratio(&solver, f.backend, drive.peak_velocity(lz)),
        "duct_series_pressure_drop_pa": duct_series_pressure_drop(f, last.1),
        "length_m": lx,
        "checkpoints": checkpoints.report(),
        "files": files,
    });
    Ok(ParticipantReport { participant: "fluid-proc".into(), status, message, steps: steps_done, wall_time_s: start.elapsed().as_secs_f64(), results })
}
