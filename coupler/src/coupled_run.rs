//! The two participants of a coupled scene (`[cell]` + `[fluid]` + `[coupling]`), each
//! in its own process (`cell-proc` / `fluid-proc` with `--run-id`), over the transport:
//! what each side builds from the scene, the handshake, the loop of
//! [`exchange`](crate::exchange), the files each writes and its report.
//!
//! Files (in the run directory): `cell_series.csv` ([`CELL_SERIES_HEADER`]) and
//! `membrane_final.csv` (or `membrane_last_good.csv`: `x_m,y_m,z_m` per marker) from the
//! cell; `fluid_series.csv` ([`FLUID_SERIES_HEADER`]) from the fluid; the supervisor joins
//! the two series into `series.csv` ([`SERIES_HEADER`]).

use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};

use cell_proc::coupled::CoupledMembrane;
use cell_proc::model::CellModel;
use cell_proc::shape::{extents, mirror_asymmetry, section_deformation, TankTreading};
use fluid_proc::ib::Kernel;
use fluid_proc::indicator::ViscosityContrast;
use fluid_proc::markers::MarkerGrid;
use fluid_proc::scene_run::preflight;
use scene::{IbKernel, ParticipantReport, Scene, Status};

use crate::exchange::{cell_handshake, fluid_handshake, run_cell_side, run_fluid_side, CoupledError, FluidSide};
use crate::feed::{CoupledCellFeed, CoupledFluidFeed};
use crate::protocol::Role;
use crate::transport::{Endpoint, Options};

/// Header of the cell's `cell_series.csv`.
pub const CELL_SERIES_HEADER: &str = "t_s,centroid_x_m,centroid_y_m,centroid_z_m,area_rel_err,volume_rel_err";
/// Header of the fluid's `fluid_series.csv`.
pub const FLUID_SERIES_HEADER: &str = "t_s,inflow_velocity_m_s,flow_rate_m3_s,pressure_drop_pa,max_divergence,force_residual";
/// Header of the joined `series.csv`.
pub const SERIES_HEADER: &str =
    "t_s,inflow_velocity_m_s,centroid_x_m,centroid_y_m,centroid_z_m,area_rel_err,volume_rel_err,pressure_drop_pa,force_residual";

/// Deadline of one exchange: a step of the largest grids takes ≈ 0.2 s.
const STEP_TIMEOUT: Duration = Duration::from_secs(60);

fn parts(scene: &Scene) -> Result<(&scene::CellSpec, &scene::FluidSpec, &scene::CouplingSpec), String> {
    match (&scene.cell, &scene.fluid, &scene.coupling) {
        (Some(c), Some(f), Some(cp)) => Ok((c, f, cp)),
        _ => Err("not a coupled scene: [cell], [fluid] and [coupling] are all needed".into()),
    }
}

/// Where a coupled scene places the cell's centroid: (x0, L_y/2 + r/√2, L_z/2 + r/√2) (m).
pub fn initial_centroid_m(scene: &Scene) -> Result<[f64; 3], String> {
    let (_, f, cp) = parts(scene)?;
    let r = cp.radial_shift.map_or(0.0, |r| r.si()) / std::f64::consts::SQRT_2;
    Ok([cp.initial_x.si(), 0.5 * f.width.si() + r, 0.5 * f.height.si() + r])
}

/// The membrane of a coupled scene, its centroid at [`initial_centroid_m`].
pub fn membrane_of(scene: &Scene) -> Result<CoupledMembrane, String> {
    let (_, _, cp) = parts(scene)?;
    let centre = initial_centroid_m(scene)?;
    let mut model = CellModel::from_scene(scene).map_err(|e| e.to_string())?;
    if let Some(cy) = model.cytosol.take() {
        // The coupled particle mass from the relaxation time (cell_proc::coupled::cytosol docs).
        let t = cytosol_relaxation_time_s(cp);
        let mass = cy.mass_for_relaxation_time(t / model.units.time_s, model.membrane.v0);
        model.cytosol = Some(cy.with_particle_mass(mass).ok_or_else(|| {
            format!("cell.cytosol.viscosity: no DPD friction reaches {} Pa s with the particle mass of coupling.cytosol_relaxation_time = {t:e} s; lengthen it", model.units.viscosity_si(cy.target_viscosity))
        })?);
    }
    let mut membrane = CoupledMembrane::new(model, centre, scene.run_spec().max_volume_drift).map_err(|e| e.to_string())?;
    // The membrane viscosity and the cytosol's friction, semi-implicit (either may be absent).
    let m = local_mobility(scene, &membrane)? * cp.viscous_mobility_factor.unwrap_or(1.0);
    let m_friction = CYTOSOL_FRICTION_MOBILITY * grid_sphere_mobility(scene)?;
    membrane.enable_local_implicit(m, m_friction, cp.membrane_viscosity.unwrap_or(true));
    Ok(membrane)
}

/// The local mobility m (m/(N s)) of the semi-implicit membrane viscosity
/// (cell_proc::coupled module docs): the larger of a grid sphere's Stokes mobility
/// 1/(6πμh) and half the split's stability estimate. With M the IB mobility, the lagged
/// part (M − m)K is stable for the modes where (M_k − 2m) K_k < 1; on a membrane between
/// fluids μ and λμ a mode of wavenumber k has M_k ≈ 1/((1 + λ)μ k Δs²) per marker and
/// K_k ≈ η_m k² Δs², so the worst mode asks for m ≥ η_m / (8 (1 + λ)² μ² Δs²). Too large
/// an m lags the markers behind the fluid and fails too, so the window was measured
/// (docs/coupling.md): at Nv = 500, h = 0.5 µm, λ = 1 the grid sphere's mobility blows up
/// within 14 steps while 8.7× (half the estimate, the default), 17× and 35× it run; at
/// Nv = 1000, h = 0.4 µm, λ = 5 (estimate 3×) 1× and 1.5× (the default) run, 3× blows up
/// (volume) after 30 ms and 6× after 8 ms. `coupling.viscous_mobility_factor` scales the
/// result.
fn local_mobility(scene: &Scene, membrane: &CoupledMembrane) -> Result<f64, String> {
    let (cell, f, _) = parts(scene)?;
    let mu = f.viscosity.si();
    let ds = membrane.stable_step_s(mu, 1.0, 1.0).mean_edge_m;
    let lambda = grid_viscosity_ratio(scene)?;
    let grid_sphere = grid_sphere_mobility(scene)?;
    let bound = 0.5 * cell.membrane_viscosity.si() / (8.0 * (1.0 + lambda).powi(2) * mu * mu * ds * ds);
    Ok(grid_sphere.max(bound))
}

/// The local mobility of the DPD cytosol's friction on the markers, in grid-sphere
/// mobilities 1/(6πμh). Measured window (Nv 500, h 0.5 µm, 3 ms with a 2.5 ms ramp to
/// 2 mm/s; docs/coupling.md): 0.5, 1 and 2 blow up within 8 steps; 3, 4.35, 6 and 8.7 run,
/// with a volume error of +0.55 %, −0.06 %, −0.46 % and −1.08 % (the markers lag the plasma
/// by an amount that changes sign across the window).
pub const CYTOSOL_FRICTION_MOBILITY: f64 = 4.0;

/// The Stokes mobility 1/(6πμh) of a sphere of the grid spacing h in the plasma (m/(N s)).
fn grid_sphere_mobility(scene: &Scene) -> Result<f64, String> {
    let (_, f, _) = parts(scene)?;
    let h = fluid_proc::scene_run::grid_of(f).h.iter().cloned().fold(f64::INFINITY, f64::min);
    Ok(1.0 / (6.0 * std::f64::consts::PI * f.viscosity.si() * h))
}

/// The cell's largest stable coupled step: `coupling.safety` (0.5) × the NUMERICS §3
/// estimate at the plasma viscosity (λ = 1: no viscosity contrast yet).
pub fn cell_stable_step(scene: &Scene, membrane: &CoupledMembrane) -> Result<f64, String> {
    let (_, f, cp) = parts(scene)?;
    Ok(membrane.stable_step_s(f.viscosity.si(), grid_viscosity_ratio(scene)?, cp.safety.unwrap_or(0.5)).step_s)
}

/// λ = μ_i/μ_o of a coupled scene, as the membrane sees it: what the grid carries inside
/// the membrane (`coupling.interior_viscosity`, else the plasma's) plus the DPD cytosol's
/// (`cell.cytosol.viscosity` when enabled). Both fluids fill the interior and follow the
/// same membrane; in Stokes flow two fluids driven by the same boundary velocity have the
/// same field, so their stresses add (docs/coupling.md).
pub fn viscosity_ratio(scene: &Scene) -> Result<f64, String> {
    let (c, f, _) = parts(scene)?;
    let dpd = c.cytosol.as_ref().filter(|cy| cy.enabled).map_or(0.0, |cy| cy.viscosity.si());
    Ok(grid_viscosity_ratio(scene)? + dpd / f.viscosity.si())
}

/// λ of the grid alone (`coupling.interior_viscosity` over the plasma's, 1 without): the
/// one the step estimate and the local mobility use. The DPD cytosol's share does not damp
/// the membrane's modes within a step (its reaction is ≈ 1e-12 N against the grid's), so
/// it is not credited: with it the Nv = 500 scene's step tripled and blew up in 5 steps.
pub fn grid_viscosity_ratio(scene: &Scene) -> Result<f64, String> {
    let (_, f, cp) = parts(scene)?;
    Ok(cp.interior_viscosity.map_or(1.0, |mu| mu.si() / f.viscosity.si()))
}

/// Default `coupling.cytosol_relaxation_time` (s): the DPD cytosol follows its membrane
/// within 0.2 ms, its interior Reynolds number ρ_eff U R/μ_c ≲ 0.05 at 1 mm/s.
pub const DEFAULT_CYTOSOL_RELAXATION_S: f64 = 2e-4;

/// `coupling.cytosol_relaxation_time` (s), or its default.
pub fn cytosol_relaxation_time_s(cp: &scene::CouplingSpec) -> f64 {
    cp.cytosol_relaxation_time.map_or(DEFAULT_CYTOSOL_RELAXATION_S, |t| t.si())
}

/// Two marked membrane vertices (0 and Nv/2) followed about the centroid in the plane of
/// the flow direction x and the radial direction (the radial shift's, or z on the axis):
/// their tank-treading frequencies, fitted over the terminal window (from the end of a
/// constant inflow's relaxation and ramp, if the run lasts beyond it; else the whole run).
struct Marked {
    vertices: [usize; 2],
    plane: [cell_proc::geometry::Vec3; 2],
    tracks: [TankTreading; 2],
    from_s: f64,
    initial_shape: serde_json::Value,
}

/// The two vertices followed for tank-treading (and drawn by the recording): 0 and Nv/2.
pub fn marked_vertices(nv: usize) -> [usize; 2] {
    [0, nv / 2]
}

/// Start of the window in which a run's terminal behaviour is measured (s): the end of a
/// constant inflow's relaxation and ramp when the run lasts beyond it, else 0.
pub fn terminal_window_start_s(scene: &Scene) -> f64 {
    let Some(f) = &scene.fluid else { return 0.0 };
    let Some(inflow) = f.inflow.as_ref().filter(|i| i.kind == scene::InflowKind::Constant) else { return 0.0 };
    let start = inflow.relax_time.map_or(0.0, |t| t.si()) + inflow.ramp_time.map_or(0.0, |t| t.si());
    if start < f.duration.si() {
        start
    } else {
        0.0
    }
}

impl Marked {
    fn new(scene: &Scene, m: &CoupledMembrane) -> Result<Self, String> {
        let (_, _, cp) = parts(scene)?;
        let r = cp.radial_shift.map_or(0.0, |r| r.si());
        let radial = if r > 0.0 { cell_proc::geometry::Vec3::new(0.0, 1.0, 1.0).normalize() } else { cell_proc::geometry::Vec3::z() };
        let mut marked = Marked {
            vertices: marked_vertices(m.marker_count()),
            plane: [cell_proc::geometry::Vec3::x(), radial],
            tracks: Default::default(),
            from_s: terminal_window_start_s(scene),
            initial_shape: serde_json::Value::Null,
        };
        marked.initial_shape = marked.shape(scene, m);
        Ok(marked)
    }

    fn sample(&mut self, t: f64, m: &CoupledMembrane) {
        if t < self.from_s {
            return;
        }
        let x = m.positions_m();
        let c = cell_proc::geometry::Vec3::from(m.summary().centroid_m);
        for (track, &v) in self.tracks.iter_mut().zip(&self.vertices) {
            track.add(t, cell_proc::geometry::Vec3::from(x[v]), c, self.plane[0], self.plane[1]);
        }
    }

    fn frequencies(&self) -> serde_json::Value {
        serde_json::json!(self.tracks.iter().map(|t| t.frequency_hz()).collect::<Vec<_>>())
    }

    fn turned(&self) -> serde_json::Value {
        serde_json::json!(self.tracks.iter().map(|t| t.turned_rad()).collect::<Vec<_>>())
    }

    /// Principal lengths and deformation index (gyration tensor), the deformation of the
    /// section in the plane of x and the radial direction (R0 + R2 cos 2θ fit), and the
    /// mirror asymmetry about the channel's mid-planes y = L_y/2 and z = L_z/2 (0 for a
    /// shape symmetric about the axis).
    fn shape(&self, scene: &Scene, m: &CoupledMembrane) -> serde_json::Value {
        let x: Vec<cell_proc::geometry::Vec3> = m.positions_m().into_iter().map(cell_proc::geometry::Vec3::from).collect();
        let e = extents(&x);
        let (ly, lz) = scene.fluid.as_ref().map_or((0.0, 0.0), |f| (f.width.si(), f.height.si()));
        let mid = cell_proc::geometry::Vec3::new(0.0, 0.5 * ly, 0.5 * lz);
        serde_json::json!({
            "lengths_m": e.lengths,
            "deformation_index": e.deformation_index(),
            "section_deformation": section_deformation(&x, self.plane[0], self.plane[1], 0.15 * e.lengths[2]),
            "mirror_asymmetry_y": mirror_asymmetry(&x, mid, cell_proc::geometry::Vec3::y()),
            "mirror_asymmetry_z": mirror_asymmetry(&x, mid, cell_proc::geometry::Vec3::z()),
        })
    }
}

/// Progress of the cell side: on a terminal, a bar (simulated time, steps/s, ETA) redrawn
/// in place; otherwise (a log, CI) a plain line on stderr every [`PROGRESS_EVERY`] of wall
/// time with the same figures.
struct Progress {
    steps: u64,
    dt: f64,
    start: Instant,
    last: Instant,
    bar: Option<indicatif::ProgressBar>,
}

/// Wall time between two plain progress lines.
const PROGRESS_EVERY: Duration = Duration::from_secs(5);

impl Progress {
    fn new(steps: u64, dt: f64) -> Self {
        let now = Instant::now();
        let bar = std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
            let bar = indicatif::ProgressBar::new(steps);
            let style = indicatif::ProgressStyle::with_template("cell-proc [{bar:30}] {percent:>3}% {msg}, ETA {eta}")
                .expect("a valid template")
                .progress_chars("=> ");
            bar.set_style(style);
            bar
        });
        Progress { steps, dt, start: now, last: now, bar }
    }

    fn sim_time(&self, done: u64) -> String {
        format!("t = {:.3} of {:.3} ms", done as f64 * self.dt * 1e3, self.steps as f64 * self.dt * 1e3)
    }

    fn tick(&mut self, done: u64) {
        if let Some(bar) = &self.bar {
            if done % 16 == 0 || done == self.steps {
                bar.set_position(done);
                let rate = done as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
                bar.set_message(format!("{}, {rate:.0} steps/s", self.sim_time(done)));
            }
            return;
        }
        if self.last.elapsed() < PROGRESS_EVERY || done == 0 {
            return;
        }
        self.last = Instant::now();
        let rate = done as f64 / self.start.elapsed().as_secs_f64();
        eprintln!(
            "cell-proc: {} ({:.0} %), {:.0} steps/s, about {:.0} s left",
            self.sim_time(done),
            100.0 * done as f64 / self.steps.max(1) as f64,
            rate,
            (self.steps - done) as f64 / rate
        );
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(bar) = &self.bar {
            bar.abandon();
        }
    }
}

/// The fluid solver's kernel for the scene's choice.
pub(crate) fn kernel(k: IbKernel) -> Kernel {
    match k {
        IbKernel::Peskin4 => Kernel::Peskin4,
        IbKernel::Roma3 => Kernel::Roma3,
    }
}

fn steps_for(scene: &Scene, dt: f64) -> u64 {
    scene.fluid.as_ref().map_or(0, |f| (f.duration.si() / dt).round().max(1.0) as u64)
}

fn report(role: &str, status: Status, message: String, steps: u64, start: Instant, results: serde_json::Value) -> ParticipantReport {
    ParticipantReport { participant: role.into(), status, message, steps, wall_time_s: start.elapsed().as_secs_f64(), results }
}

/// A transport failure is `failed` (the run could not go on), a check `unstable`.
fn status_of(e: &CoupledError) -> Status {
    match e {
        CoupledError::Cell { .. } | CoupledError::Fluid { .. } | CoupledError::MarkerNearBoundary { .. } => Status::Unstable,
        _ => Status::Failed,
    }
}

/// The cell participant of a coupled run `run_id`, publishing recording frames when
/// `frames` ([`crate::feed`]). `Err` only for a scene it cannot run.
pub fn run_cell_participant(scene: &Scene, out: &Path, run_id: &str, frames: bool) -> Result<ParticipantReport, String> {
    let start = Instant::now();
    let mut membrane = membrane_of(scene)?;
    let max_dt = cell_stable_step(scene, &membrane)?;
    let every = scene.fluid.as_ref().and_then(|f| f.series_every).unwrap_or(1).max(1);
    let fail = |e: std::io::Error, what: &str| format!("cannot write {what} in {}: {e}", out.display());
    let mut csv = std::io::BufWriter::new(std::fs::File::create(out.join("cell_series.csv")).map_err(|e| fail(e, "cell_series.csv"))?);
    writeln!(csv, "{CELL_SERIES_HEADER}").map_err(|e| fail(e, "cell_series.csv"))?;
    let write_row = |csv: &mut dyn Write, t: f64, m: &CoupledMembrane| {
        let s = m.summary();
        writeln!(csv, "{t:.9e},{:.9e},{:.9e},{:.9e},{:.6e},{:.6e}", s.centroid_m[0], s.centroid_m[1], s.centroid_m[2], s.area_rel_err, s.volume_rel_err)
    };
    write_row(&mut csv, 0.0, &membrane).map_err(|e| fail(e, "cell_series.csv"))?;
    let mut marked = Marked::new(scene, &membrane)?;
    marked.sample(0.0, &membrane);
    let mut ep = Endpoint::<crate::transport::ipc::Service>::open(run_id, Role::Cell, Options::default()).map_err(|e| e.to_string());
    let mut feed: Option<CoupledCellFeed> = None;
    let mut feed_error: Option<String> = None;
    let outcome: Result<(f64, u64), CoupledError> = (|| {
        let ep = ep.as_mut().map_err(|e| CoupledError::Setup(e.clone()))?;
        let dt = cell_handshake(ep, &membrane, max_dt)?;
        let steps = steps_for(scene, dt);
        if frames {
            // Recording is optional: a feed that cannot open is reported, the run goes on.
            match CoupledCellFeed::open(run_id, scene, &membrane, steps, dt) {
                Ok(f) => feed = Some(f),
                Err(e) => feed_error = Some(e),
            }
        }
        let mut io_error = None;
        let mut progress = Progress::new(steps, dt);
        run_cell_side(ep, &mut membrane, dt, steps, STEP_TIMEOUT, |k, m, exchange| {
            progress.tick(k + 1);
            if let Some(f) = feed.as_mut() {
                f.after_step(k, m, exchange);
            }
            if (k + 1) % every == 0 || k + 1 == steps {
                marked.sample((k + 1) as f64 * dt, m);
                if let Err(e) = write_row(&mut csv, (k + 1) as f64 * dt, m) {
                    io_error.get_or_insert(e);
                }
            }
        })?;
        if let Some(e) = io_error {
            return Err(CoupledError::Setup(fail(e, "cell_series.csv")));
        }
        Ok((dt, steps))
    })();
    let _ = csv.flush();
    let agreed_dt = ep.as_ref().ok().and_then(|ep| ep.agreement()).map_or(f64::NAN, |a| a.dt_s);
    let (status, message, dt) = match &outcome {
        Ok((dt, _)) => (Status::Ok, "completed".to_string(), *dt),
        Err(e) => (status_of(e), e.to_string(), agreed_dt),
    };
    // Dropped last (after the files and the report): it waits for the recorder.
    let ended_feed = feed.map(|f| f.end(&membrane, status, &message));
    let frame_stats = ended_feed.as_ref().map(|e| e.stats);
    let name = if status == Status::Ok { "membrane_final.csv" } else { "membrane_last_good.csv" };
    let mut text = String::from("x_m,y_m,z_m\n");
    for p in membrane.positions_m() {
        text.push_str(&format!("{:.12e},{:.12e},{:.12e}\n", p[0], p[1], p[2]));
    }
    let (status, message) = match std::fs::write(out.join(name), text) {
        Ok(()) => (status, message),
        Err(e) => (Status::Failed, fail(e, name)),
    };
    let s = membrane.summary();
    let steps = membrane.solver().state.step;
    let stable = membrane.stable_step_s(parts(scene)?.1.viscosity.si(), grid_viscosity_ratio(scene)?, 1.0);
    let results = serde_json::json!({
        "run_id": run_id,
        "dt_s": dt,
        "cell_max_stable_dt_s": max_dt,
        "stable_step_estimate_s": { "shear": stable.shear_s, "area": stable.area_s, "bending": stable.bending_s, "mean_edge_m": stable.mean_edge_m },
        "markers": membrane.marker_count(),
        "membrane_viscosity": membrane.has_membrane_viscosity(),
        "membrane_viscosity_stiffness": membrane.viscous_stiffness(),
        "max_viscous_iterations": membrane.max_viscous_iterations(),
        "cytosol": cytosol_report(&membrane, dt),
        "final_centroid_m": s.centroid_m,
        "final_area_rel_err": s.area_rel_err,
        "final_volume_rel_err": s.volume_rel_err,
        "shape": marked.shape(scene, &membrane),
        "initial_shape": marked.initial_shape,
        "terminal_window_start_s": marked.from_s,
        "tank_treading_hz": marked.frequencies(),
        "tank_treading_turned_rad": marked.turned(),
        "frames": frames_report(frames, frame_stats, feed_error),
        "files": ["cell_series.csv", name],
    });
    if let Ok(ep) = ep {
        ep.close();
    }
    Ok(report("cell-proc", status, message, steps, start, results))
}

/// What the cell's summary says about its DPD cytosol (null without one): particles, the
/// coupled particle mass, the sub-steps per coupled step, bounce-backs, inside tests and the
/// kinetic temperature against the scene's.
fn cytosol_report(m: &CoupledMembrane, dt_s: f64) -> serde_json::Value {
    let Some(cy) = m.cytosol() else { return serde_json::Value::Null };
    let u = m.solver().model.units;
    serde_json::json!({
        "particles": cy.positions().len(),
        "particle_mass_kg": cy.params.dpd.mass * u.mass_kg,
        "viscosity_pa_s": u.viscosity_si(cy.params.target_viscosity),
        "substep_s": if dt_s.is_finite() { dt_s / cy.substeps_for(dt_s / u.time_s) as f64 } else { f64::NAN },
        "substeps_per_step": cy.counters.substeps_per_step,
        "substeps": cy.counters.substeps,
        "collisions": cy.counters.collisions,
        "inside_tests": cy.counters.inside_tests,
        "temperature_ratio": cy.temperature() / cy.params.dpd.kbt,
    })
}

/// The viscosity contrast of a coupled scene on the solver's layout for the membrane
/// `triangles` (`None` without `coupling.interior_viscosity`).
fn contrast_of(scene: &Scene, ns: &fluid_proc::ns::NavierStokes, triangles: Vec<[u32; 3]>) -> Result<Option<ViscosityContrast>, String> {
    let (_, f, cp) = parts(scene)?;
    let Some(mu_i) = cp.interior_viscosity else { return Ok(None) };
    let rho = f.density.si();
    ViscosityContrast::new(&ns.layout, triangles, f.viscosity.si() / rho, mu_i.si() / rho)
        .map(Some)
        .map_err(|e| format!("coupling.interior_viscosity: {e}"))
}

/// The fluid side of a coupled scene for the coupled step `dt` (s): the drive, the
/// solver planned for `dt`, its IB view and the viscosity contrast of the membrane
/// `triangles`.
fn plasma_of(scene: &Scene, scene_path: &Path, dt: f64, triangles: Vec<[u32; 3]>) -> Result<(fluid_proc::scene_run::Drive, fluid_proc::ns::NavierStokes, MarkerGrid, Option<ViscosityContrast>), String> {
    let (_, _, cp) = parts(scene)?;
    let mut planned = scene.clone();
    if let Some(fl) = planned.fluid.as_mut() {
        fl.time_step = scene::units::Time::from_si(dt);
    }
    let (drive, ns) = preflight(&planned, scene_path).map_err(|e| e.to_string())?;
    let grid = MarkerGrid::new(ns.layout.clone(), kernel(cp.kernel));
    let contrast = contrast_of(scene, &ns, triangles)?;
    Ok((drive, ns, grid, contrast))
}

/// What [`run_scene_in_process`] returns.
pub struct InProcessRun {
    /// The membrane at the end (or at the last good step).
    pub membrane: CoupledMembrane,
    /// The fluid side's figures.
    pub stats: crate::exchange::FluidStats,
    /// The coupled step (s): the smaller of the cell's estimate and `fluid.time_step`.
    pub dt_s: f64,
    /// Steps asked for.
    pub steps: u64,
    /// How it ended: `Ok`, or the check that stopped it.
    pub outcome: Result<(), String>,
}

/// A coupled scene by direct calls in one process, with no transport and no files: the
/// same physics as `rbc run` (the same step on both sides, the same Δt the handshake would
/// agree), as the overhead baseline of the transport and the runner of benchmarks.
pub fn run_scene_in_process(scene: &Scene, scene_path: &Path) -> Result<InProcessRun, String> {
    let (_, f, _) = parts(scene)?;
    let mut membrane = membrane_of(scene)?;
    let dt = cell_stable_step(scene, &membrane)?.min(f.time_step.si());
    let triangles: Vec<[u32; 3]> = membrane.triangles().iter().map(|t| t.map(|i| i as u32)).collect();
    let (drive, mut ns, grid, contrast) = plasma_of(scene, scene_path, dt, triangles)?;
    let layout = ns.layout.clone();
    let boundary = |t: f64| drive.boundary(t, &layout);
    let steps = steps_for(scene, dt);
    let fluid = &mut FluidSide { ns: &mut ns, markers: &grid, rho: f.density.si(), drive: &boundary, contrast };
    let (stats, outcome) = match crate::exchange::run_in_process(&mut membrane, fluid, steps) {
        Ok(stats) => (stats, Ok(())),
        Err(e) => (Default::default(), Err(e.to_string())),
    };
    Ok(InProcessRun { membrane, stats, dt_s: dt, steps, outcome })
}

/// The fluid participant of a coupled run `run_id`, publishing recording frames when
/// `frames` ([`crate::feed`]). `Err` only for a scene it cannot run.
pub fn run_fluid_participant(scene: &Scene, scene_path: &Path, out: &Path, run_id: &str, frames: bool) -> Result<ParticipantReport, String> {
    let start = Instant::now();
    let (_, f, _) = parts(scene)?;
    // The marker count the cell will announce: the scene's membrane (same mesh builder).
    let markers_n = CellModel::from_scene(scene).map_err(|e| e.to_string())?.mesh.vertices.len();
    let rho = f.density.si();
    let every = f.series_every.unwrap_or(1).max(1);
    let lz = f.height.si();
    let fail = |e: std::io::Error, what: &str| format!("cannot write {what} in {}: {e}", out.display());
    let mut ep = Endpoint::<crate::transport::ipc::Service>::open(run_id, Role::Fluid, Options::default()).map_err(|e| e.to_string());
    let mut stats_out: crate::exchange::FluidStats = Default::default();
    let mut max_div = 0.0f64;
    let mut steps_done = 0u64;
    // Dropped last (after the files and the report): it waits for the recorder.
    let mut ended_feed = None;
    let mut feed_error: Option<String> = None;
    let outcome: Result<f64, CoupledError> = (|| {
        let ep = ep.as_mut().map_err(|e| CoupledError::Setup(e.clone()))?;
        let dt = fluid_handshake(ep, markers_n, f.time_step.si())?;
        // The solver is planned for the agreed step.
        let topology = &ep.agreement().expect("the handshake succeeded").topology;
        let triangles: Vec<[u32; 3]> = topology.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
        let (drive, mut ns, grid, contrast) = plasma_of(scene, scene_path, dt, triangles).map_err(CoupledError::Setup)?;
        let layout = ns.layout.clone();
        let boundary = |t: f64| drive.boundary(t, &layout);
        let steps = steps_for(scene, dt);
        let mut csv = std::io::BufWriter::new(
            std::fs::File::create(out.join("fluid_series.csv"))
                .map_err(|e| CoupledError::Setup(fail(e, "fluid_series.csv")))?,
        );
        let _ = writeln!(csv, "{FLUID_SERIES_HEADER}");
        let _ = writeln!(csv, "{:.9e},{:.12e},{:.15e},{:.12e},{:.6e},{:.3e}", 0.0, drive.velocity(0.0, lz), 0.0, 0.0, 0.0, 0.0);
        let mut feed = None;
        if frames {
            let centroid = initial_centroid_m(scene).map_err(CoupledError::Setup)?;
            match CoupledFluidFeed::open(run_id, scene, &ns, steps, dt, centroid, drive.velocity(0.0, lz)) {
                Ok(f) => feed = Some(f),
                Err(e) => feed_error = Some(e),
            }
        }
        let fluid = &mut FluidSide { ns: &mut ns, markers: &grid, rho, drive: &boundary, contrast };
        let result = run_fluid_side(ep, fluid, markers_n, steps, STEP_TIMEOUT, |k, ns, st, markers| {
            if let Some(f) = feed.as_mut() {
                f.after_step(k, ns, markers, drive.velocity((k + 1) as f64 * dt, lz), st.last_divergence);
            }
            steps_done = k + 1;
            stats_out = *st;
            let div = st.last_divergence;
            max_div = st.max_divergence;
            if (k + 1) % every == 0 || k + 1 == steps {
                let t = (k + 1) as f64 * dt;
                let q = ns.flow_rate_at(0);
                let _ = writeln!(csv, "{t:.9e},{:.12e},{q:.15e},{:.12e},{div:.6e},{:.3e}", drive.velocity(t, lz), ns.pressure_drop(rho), st.max_force_residual);
            }
        });
        if let Some(f) = feed {
            let (status, message) = match &result {
                Ok(_) => (Status::Ok, "completed".to_string()),
                Err(e) => (status_of(e), e.to_string()),
            };
            let t = steps_done as f64 * dt;
            ended_feed = Some(f.end(steps_done, fluid.ns, drive.velocity(t, lz), max_div, status, &message));
        }
        let stats = result?;
        let _ = csv.flush();
        stats_out = stats;
        Ok(dt)
    })();
    let agreed_dt = ep.as_ref().ok().and_then(|ep| ep.agreement()).map_or(f64::NAN, |a| a.dt_s);
    let (status, message, dt) = match &outcome {
        Ok(dt) => (Status::Ok, "completed".to_string(), *dt),
        Err(e) => (status_of(e), e.to_string(), agreed_dt),
    };
    let results = serde_json::json!({
        "run_id": run_id,
        "dt_s": dt,
        "fluid_max_stable_dt_s": f.time_step.si(),
        "max_force_residual": stats_out.max_force_residual,
        "max_divergence_1_s": max_div,
        "viscosity_ratio": viscosity_ratio(scene)?,
        "max_forcing_m_s2": stats_out.max_forcing,
        "max_forcing_change_m_s2": stats_out.max_forcing_change,
        "frames": frames_report(frames, ended_feed.as_ref().map(|e: &crate::feed::EndedFeed| e.stats), feed_error),
        "files": ["fluid_series.csv"],
    });
    if let Ok(ep) = ep {
        ep.close();
    }
    Ok(report("fluid-proc", status, message, stats_out.steps.max(steps_done), start, results))
}

/// What a participant's report says of its recording frames: null when it published
/// none (no recorder in the run), else the publisher's counts or why the feed failed.
fn frames_report(asked: bool, stats: Option<crate::frames::FrameStats>, error: Option<String>) -> serde_json::Value {
    match (asked, stats, error) {
        (false, _, _) => serde_json::Value::Null,
        (true, Some(s), _) => serde_json::to_value(s).unwrap_or_default(),
        (true, None, e) => serde_json::json!({ "error": e.unwrap_or_else(|| "the run ended before its feed opened".into()) }),
    }
}

/// Joins `cell_series.csv` and `fluid_series.csv` (same rows: step 0 and every
/// `series_every` steps) into `series.csv`; returns the number of rows.
pub fn join_series(out: &Path) -> std::io::Result<usize> {
    let cell = std::fs::read_to_string(out.join("cell_series.csv"))?;
    let fluid = std::fs::read_to_string(out.join("fluid_series.csv"))?;
    let mut text = String::from(SERIES_HEADER);
    text.push('\n');
    let mut rows = 0;
    for (c, f) in cell.lines().skip(1).zip(fluid.lines().skip(1)) {
        let c: Vec<&str> = c.split(',').collect();
        let f: Vec<&str> = f.split(',').collect();
        if c.len() < 6 || f.len() < 6 {
            break;
        }
        // t, U, centroid (3), area, volume, Δp, residual.
        text.push_str(&[c[0], f[1], c[1], c[2], c[3], c[4], c[5], f[3], f[5]].join(","));
        text.push('\n');
        rows += 1;
    }
    std::fs::write(out.join("series.csv"), text)?;
    Ok(rows)
}

/// The `main` of a participant binary (`cell-proc`, `fluid-proc`): parses the shared
/// arguments and runs the scene coupled (`[coupling]`: `coupled(scene, path, out, run_id)`,
/// `--run-id` required) or stand-alone (`alone(scene, path, out)`). Never returns.
pub fn participant_main(
    name: &str,
    args: &scene::participant::ParticipantArgs,
    coupled: impl FnOnce(&Scene, &Path, &Path, &str, bool) -> Result<ParticipantReport, String>,
    alone: impl FnOnce(&Scene, &Path, &Path, Option<&str>) -> Result<ParticipantReport, String>,
) -> ! {
    let run_id = args.run_id.clone();
    let frames = args.frames;
    scene::participant::run_participant(name, args, |scene, scene_path, out| {
        if scene.coupling.is_some() {
            let id = run_id.as_deref().ok_or("a coupled scene needs --run-id (the same for both participants)")?;
            return coupled(scene, scene_path, out, id, frames);
        }
        if frames && run_id.is_none() {
            return Err("--frames needs --run-id (the recorder's run)".into());
        }
        alone(scene, scene_path, out, run_id.as_deref().filter(|_| frames))
    })
}

/// A cell-only scene (free cell or stretching test), publishing recording frames into
/// run `frames_run` when given ([`crate::feed::StandaloneCellFeed`]).
pub fn run_cell_alone(scene: &Scene, out: &Path, frames_run: Option<&str>) -> Result<ParticipantReport, String> {
    let Some(run_id) = frames_run else {
        return cell_proc::report::run_cell_scene(scene, out).map_err(|e| e.to_string());
    };
    let (mut feed, feed_error) = match crate::feed::StandaloneCellFeed::open(run_id, scene) {
        Ok(f) => (Some(f), None),
        Err(e) => (None, Some(e)),
    };
    let mut report = match feed.as_mut() {
        Some(f) => cell_proc::report::run_cell_scene_observed(scene, out, f),
        None => cell_proc::report::run_cell_scene(scene, out),
    }
    .map_err(|e| e.to_string())?;
    if let serde_json::Value::Object(map) = &mut report.results {
        map.insert("frames".into(), frames_report(true, feed.as_ref().map(|f| f.stats()), feed_error));
    }
    Ok(report)
}
