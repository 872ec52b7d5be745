//! The coupling plan: everything a coupled run derives from its scene, derived **once**,
//! by the same function ([`derive`]) in both participants and in process. The handshake
//! then only verifies that both sides hold the same plan (`ipc::transport`): the same
//! marker count and topology, the same Δt bit for bit.
//!
//! The plan fixes:
//! - the interface: the scene's membrane mesh (marker count, triangles) placed at
//!   [`initial_centroid_m`];
//! - Δt and why, the step rule: the smallest of `coupling.safety` × the membrane's
//!   explicit-coupling estimate ([`CoupledMembrane::stable_step_s`], NUMERICS §3, at the
//!   grid's viscosity ratio), `coupling.strain_per_step` over the drive's peak shear rate
//!   (the flow's limit) and `fluid.time_step` (the plasma's largest step) — [`StepLimit`];
//! - the number of steps ([`scene::steps_for`] of `fluid.duration`);
//! - the IB kernel, the local mobilities of the semi-implicit membrane viscosity and of
//!   the DPD cytosol's friction, and the viscosity contrast;
//! - each side's set-up: the membrane ([`Derived::membrane`]) and the plasma
//!   ([`CouplingPlan::plasma`]).

use std::path::Path;

use cell_proc::coupled::{CoupledMembrane, StableStep};
use cell_proc::model::{CellModel, ModelError};
use fluid_proc::fluctuations::ThermalFluctuations;
use fluid_proc::ib::Kernel;
use fluid_proc::indicator::ViscosityContrast;
use fluid_proc::markers::MarkerGrid;
use scene::{CellSpec, CouplingSpec, FluidSpec, IbKernel, Scene, SceneError};

use crate::step::{Drive, FluidSide};

/// Why a coupled scene has no plan.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The scene lacks one of the three tables.
    #[error("not a coupled scene: [cell], [fluid] and [coupling] are all needed")]
    NotCoupled,
    /// The cell model could not be built.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The plasma solver could not be built.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A key's value cannot be planned for.
    #[error("{key}: {message}")]
    Key {
        /// The dotted key.
        key: &'static str,
        /// What is wrong and what would work.
        message: String,
    },
}

/// Which bound set the coupled step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepLimit {
    /// `coupling.safety` × the membrane's explicit-coupling estimate (the cell side).
    Cell,
    /// `coupling.strain_per_step` over the drive's peak shear rate (the flow).
    Flow,
    /// `fluid.time_step` (the plasma's largest step).
    Fluid,
}

impl StepLimit {
    /// The side's name in reports and `rbc check` (`cell`, `fluid`).
    pub fn name(self) -> &'static str {
        match self {
            StepLimit::Cell => "cell",
            StepLimit::Flow => "flow",
            StepLimit::Fluid => "fluid",
        }
    }

    /// The rule behind the limit, with its keys.
    pub fn rule(self) -> &'static str {
        match self {
            StepLimit::Cell => "coupling.safety × the membrane's explicit-coupling estimate",
            StepLimit::Flow => "coupling.strain_per_step over the drive's peak shear rate",
            StepLimit::Fluid => "fluid.time_step",
        }
    }
}

/// The coupled run a scene asks for, derived once ([`derive`]).
#[derive(Debug, Clone)]
pub struct CouplingPlan {
    /// Lagrangian markers exchanged per step (the membrane's vertices).
    pub markers: usize,
    /// The membrane's triangles (marker indices).
    pub triangles: Vec<[u32; 3]>,
    /// The coupled step (s).
    pub dt_s: f64,
    /// Which bound set [`CouplingPlan::dt_s`] (the cell on a tie).
    pub dt_limit: StepLimit,
    /// The membrane's explicit-coupling estimate at safety 1 (its three limits).
    pub cell_estimate: StableStep,
    /// `coupling.safety` ([`DEFAULT_SAFETY`] when the scene does not set it).
    pub safety: f64,
    /// `coupling.safety` × the estimate (s): the cell's largest step.
    pub cell_max_dt_s: f64,
    /// `fluid.time_step` (s): the plasma's largest step.
    pub fluid_max_dt_s: f64,
    /// `coupling.strain_per_step` ([`DEFAULT_STRAIN_PER_STEP`] when the scene does not set it).
    pub strain_per_step: f64,
    /// The drive's peak bulk velocity U (m/s, [`fluid_proc::scene_run::Drive::peak_velocity`]).
    pub peak_velocity_m_s: f64,
    /// The drive's peak shear rate γ̇ (1/s, [`fluid_proc::scene_run::Drive::peak_shear_rate`]).
    pub peak_shear_rate_1_s: f64,
    /// `strain_per_step`/γ̇ (s): the flow's largest step (infinite without flow).
    pub flow_max_dt_s: f64,
    /// Steps of the run ([`scene::steps_for`] of `fluid.duration` and Δt).
    pub steps: u64,
    /// The IB kernel.
    pub kernel: Kernel,
    /// Local mobility of the semi-implicit membrane viscosity (m/(N s)), [`local_mobility`].
    pub viscous_mobility_m_per_n_s: f64,
    /// Local mobility of the DPD cytosol's friction on the markers (m/(N s)).
    pub friction_mobility_m_per_n_s: f64,
    /// Whether the membrane viscosity is part of the coupled force.
    pub membrane_viscosity: bool,
    /// λ of the grid alone ([`grid_viscosity_ratio`]).
    pub grid_viscosity_ratio: f64,
    /// λ as the membrane sees it ([`viscosity_ratio`]).
    pub viscosity_ratio: f64,
    /// The membrane's centroid at t = 0 (m).
    pub initial_centroid_m: [f64; 3],
    /// Series rows every this many steps (and after the last).
    pub series_every: u64,
    /// Plasma density ρ (kg/m³): force density → acceleration.
    pub plasma_density_kg_m3: f64,
    /// Plasma viscosity μ (Pa s).
    pub plasma_viscosity_pa_s: f64,
    /// The most exchanges a step makes (`coupling.viscous_exchanges`; 1: the split, above
    /// 1: the fluid side serves iterated steps, [`crate::step::serve`]).
    pub viscous_exchanges: u32,
}

/// A plan and the cell side's set-up it was derived with.
pub struct Derived {
    /// The plan.
    pub plan: CouplingPlan,
    /// The membrane, ready for step 0 (the fluid side drops it).
    pub membrane: CoupledMembrane,
}

pub(crate) fn parts(scene: &Scene) -> Result<(&CellSpec, &FluidSpec, &CouplingSpec), PlanError> {
    match (&scene.cell, &scene.fluid, &scene.coupling) {
        (Some(c), Some(f), Some(cp)) => Ok((c, f, cp)),
        _ => Err(PlanError::NotCoupled),
    }
}

/// The default relative change of the markers' velocity that ends a step's iterated
/// exchanges (`coupling.viscous_exchange_tolerance`).
pub const VISCOUS_EXCHANGE_TOLERANCE: f64 = 1e-4;

/// `coupling.safety` of a scene that does not set it, the step rule: the cell's largest
/// step is 4× its explicit-coupling estimate (NUMERICS.md §3). Measured (docs/notes/
/// 2026-12-24-step-rule.md): the paper's U3 flows are stable to at least 8× (the I1 pilot
/// fails at 16×, the I4 pilot and the croissant hold 16× and more), so 4 keeps a margin of
/// 2; faster flows are held by [`DEFAULT_STRAIN_PER_STEP`] (the slipper at U4 fails at 4×).
/// The error of this first-order step at 4× is no larger than the spatial error of the one resolution (Nv = 1000, h = 1/3 µm) on the I4 pilot's
/// centroid and lengths after a period (0.3–1× of it), at an eighth of the default 0.5's
/// cost. The estimate itself is an order of magnitude conservative (the IB kernel filters
/// the mesh-scale modes it takes as the stiffest).
pub const DEFAULT_SAFETY: f64 = 4.0;

/// `coupling.strain_per_step` of a scene that does not set it, the step rule's flow limit:
/// Δt ≤ 0.006/γ̇ with γ̇ the drive's peak shear rate. A calibration from the measured
/// stability map (docs/notes/2026-12-24-step-rule.md): the coupled step failed at γ̇Δt =
/// 0.0176 (the reduced slipper, U4, γ̇ = 600/s, safety 4) and 0.0235 (the I1 pilot, U3,
/// γ̇ = 200/s, safety 16), and held at 0.0132 and 0.0117; 0.006 keeps a margin of about 3
/// below the lowest failure and 2 below the largest step that held. At U3 (30 µs) the
/// membrane's 4× (29.3 µs) still sets the step; at U4 this does (10 µs), where 4× the
/// membrane's estimate fails. It is a stability limit: at U4 the step's error on the
/// slipper's shape is large even at 3.67 µs (the note), so the slipper scenes set 0.0022.
pub const DEFAULT_STRAIN_PER_STEP: f64 = 0.006;

/// Derives the plan of a coupled scene loaded from `scene_path` (the drive's waveform file
/// is relative to it), with the membrane it was derived from.
pub fn derive(scene: &Scene, scene_path: &Path) -> Result<Derived, PlanError> {
    let (cell, f, cp) = parts(scene)?;
    let centre = initial_centroid_m(scene)?;
    let mut model = CellModel::from_scene(scene)?;
    if let Some(a) = cp.initial_axis {
        // The rest quantities (lengths, areas, θ0) are the same after a rigid turn.
        model.mesh.orient_axis(a.into()).map_err(|e| PlanError::Key { key: "coupling.initial_axis", message: e.to_string() })?;
    }
    if let Some(cy) = model.cytosol.take() {
        // The coupled particle mass from the relaxation time (cell_proc::coupled::cytosol docs).
        let t = cytosol_relaxation_time_s(cp);
        let mass = cy.mass_for_relaxation_time(t / model.units.time_s, model.membrane.v0);
        let target = model.units.viscosity_si(cy.target_viscosity);
        model.cytosol = Some(cy.with_particle_mass(mass).ok_or_else(|| PlanError::Key {
            key: "cell.cytosol.viscosity",
            message: format!("no DPD friction reaches {target} Pa s with the particle mass of coupling.cytosol_relaxation_time = {t:e} s; lengthen it"),
        })?);
    }
    let mut membrane = CoupledMembrane::new(model, centre, scene.run_spec().max_volume_drift)?;
    let mu = f.viscosity.si();
    let lambda = grid_viscosity_ratio(scene)?;
    let grid_sphere = grid_sphere_mobility(f);
    // The membrane viscosity and the cytosol's friction, semi-implicit (either may be absent).
    let viscous = local_mobility(cell, mu, lambda, grid_sphere, &membrane) * cp.viscous_mobility_factor.unwrap_or(1.0);
    let friction = CYTOSOL_FRICTION_MOBILITY * grid_sphere;
    let membrane_viscosity = cp.membrane_viscosity.unwrap_or(true);
    membrane.enable_local_implicit(viscous, friction, membrane_viscosity);
    if let Some(patches) = cp.viscous_patches {
        // The coarse level sees the mean of the two viscosities (cell_proc::coupled::coarse_mobility).
        let mu_eff = 0.5 * (1.0 + lambda) * mu;
        membrane.enable_coarse_mobility(patches, mu_eff).map_err(|message| PlanError::Key { key: "coupling.viscous_patches", message })?;
    }
    if let Some(max) = cp.viscous_exchanges {
        let tolerance = cp.viscous_exchange_tolerance.unwrap_or(VISCOUS_EXCHANGE_TOLERANCE);
        membrane.set_viscous_exchanges(cell_proc::coupled::ViscousExchanges { max, tolerance });
    }
    if let Some(scheme) = cp.marker_scheme {
        membrane.set_marker_scheme(scheme).map_err(|message| PlanError::Key { key: "coupling.marker_scheme", message })?;
    }
    // Validation refuses "membrane" noise without the membrane viscosity it pairs with.
    if cp.thermal_noise.in_membrane() {
        membrane.enable_thermal_noise();
    }
    if cp.volume_correction == scene::VolumeCorrection::Projection {
        membrane.enable_volume_projection();
    }
    let cell_estimate = membrane.stable_step_s(mu, lambda, 1.0);
    let safety = cp.safety.unwrap_or(DEFAULT_SAFETY);
    let cell_max_dt_s = safety * cell_estimate.step_s;
    let fluid_max_dt_s = f.time_step.si();
    let strain_per_step = cp.strain_per_step.unwrap_or(DEFAULT_STRAIN_PER_STEP);
    let drive = fluid_proc::scene_run::drive(scene, scene_path)?;
    let (peak_velocity_m_s, peak_shear_rate_1_s) = (drive.peak_velocity(f.height.si()), drive.peak_shear_rate(f.height.si()));
    let flow_max_dt_s = if peak_shear_rate_1_s > 0.0 { strain_per_step / peak_shear_rate_1_s } else { f64::INFINITY };
    // The smallest of the three limits; on a tie the cell, then the flow, names it.
    let (dt_s, dt_limit) = [(cell_max_dt_s, StepLimit::Cell), (flow_max_dt_s, StepLimit::Flow), (fluid_max_dt_s, StepLimit::Fluid)]
        .into_iter()
        .fold((f64::INFINITY, StepLimit::Fluid), |best, c| if c.0 < best.0 { c } else { best });
    let what = format!("fluid.duration over the coupled step of {dt_s:.3e} s ({})", dt_limit.rule());
    scene::validate::within_max_steps(f.duration.si() / dt_s, &what)
        .map_err(|m| PlanError::Key { key: "fluid.duration", message: format!("value {} is not accepted: {m}", f.duration) })?;
    membrane.set_step_s(dt_s);
    let plan = CouplingPlan {
        markers: membrane.marker_count(),
        triangles: membrane.triangles().iter().map(|t| t.map(|i| i as u32)).collect(),
        dt_s,
        dt_limit,
        cell_estimate,
        safety,
        cell_max_dt_s,
        fluid_max_dt_s,
        strain_per_step,
        peak_velocity_m_s,
        peak_shear_rate_1_s,
        flow_max_dt_s,
        steps: scene::steps_for(f.duration.si(), dt_s),
        kernel: kernel(cp.kernel),
        viscous_mobility_m_per_n_s: viscous,
        friction_mobility_m_per_n_s: friction,
        membrane_viscosity,
        grid_viscosity_ratio: lambda,
        viscosity_ratio: viscosity_ratio(scene)?,
        initial_centroid_m: centre,
        series_every: f.series_every.unwrap_or(1).max(1),
        plasma_density_kg_m3: f.density.si(),
        plasma_viscosity_pa_s: mu,
        viscous_exchanges: membrane.viscous_exchanges().max,
    };
    Ok(Derived { plan, membrane })
}

impl CouplingPlan {
    /// The fluid side's set-up for this plan: the drive, the solver planned for Δt, its IB
    /// view and the viscosity contrast of the plan's membrane.
    pub fn plasma(&self, scene: &Scene, scene_path: &Path) -> Result<FluidSide, PlanError> {
        let (_, f, cp) = parts(scene)?;
        let (drive, ns) = fluid_proc::scene_run::solver_for(scene, scene_path, self.dt_s)?;
        let markers = MarkerGrid::new(ns.layout.clone(), self.kernel);
        let contrast = match cp.interior_viscosity {
            None => None,
            Some(mu_i) => {
                let rho = f.density.si();
                let c = ViscosityContrast::new(&ns.layout, self.triangles.clone(), f.viscosity.si() / rho, mu_i.si() / rho)
                    .map_err(|e| PlanError::Key { key: "coupling.interior_viscosity", message: e.to_string() })?;
                Some(c)
            }
        };
        let mut ns = ns;
        if cp.thermal_noise.in_plasma() {
            let (cell, _, _) = parts(scene)?;
            let fl = ThermalFluctuations::new(cell.temperature.si(), f.density.si(), scene.run_spec().seed)
                .map_err(|e| PlanError::Key { key: "coupling.thermal_noise", message: e.to_string() })?;
            ns.set_thermal_fluctuations(Some(fl)).map_err(|e| PlanError::Key { key: "coupling.thermal_noise", message: e.to_string() })?;
        }
        let drive = SceneDrive { layout: ns.layout.clone(), height_m: f.height.si(), drive };
        Ok(FluidSide::new(ns, markers, self.plasma_density_kg_m3, Box::new(drive), contrast))
    }

    /// Simulated time after `step` steps (s).
    pub fn time_s(&self, step: u64) -> f64 {
        step as f64 * self.dt_s
    }

    /// Whether the series gets a row after step index `k` (0-based): every
    /// `series_every` steps and after the last.
    pub fn series_row_after(&self, k: u64) -> bool {
        (k + 1).is_multiple_of(self.series_every) || k + 1 == self.steps
    }
}

/// Where a coupled scene places the cell's centroid: (x0, L_y/2 + r/√2, L_z/2 + r/√2) (m).
pub fn initial_centroid_m(scene: &Scene) -> Result<[f64; 3], PlanError> {
    let (_, f, cp) = parts(scene)?;
    let r = cp.radial_shift.map_or(0.0, |r| r.si()) / std::f64::consts::SQRT_2;
    Ok([cp.initial_x.si(), 0.5 * f.width.si() + r, 0.5 * f.height.si() + r])
}

/// The local mobility m (m/(N s)) of the semi-implicit membrane viscosity
/// (cell_proc::coupled module docs): the larger of a grid sphere's Stokes mobility
/// 1/(6πμh) and half the split's stability estimate. With M the IB mobility, the lagged
/// part (M − m)K is stable for the modes where (M_k − 2m) K_k < 1; on a membrane between
/// fluids μ and λμ a mode of wavenumber k has M_k ≈ 1/((1 + λ)μ k Δs²) per marker and
/// K_k ≈ η_m k² Δs², so the worst mode asks for m ≥ η_m / (8 (1 + λ)² μ² Δs²). Too large
/// an m lags the markers behind the fluid and fails too, so the window was measured
/// (docs/notes): at Nv = 500, h = 0.5 µm, λ = 1 the grid sphere's mobility blows up
/// within 14 steps while 8.7× (half the estimate, the default), 17× and 35× it run; at
/// Nv = 1000, h = 0.4 µm, λ = 5 (estimate 3×) 1× and 1.5× (the default) run, 3× blows up
/// (volume) after 30 ms and 6× after 8 ms. `coupling.viscous_mobility_factor` scales the
/// result. These windows are calibrations: the runs they were measured on do not validate
/// them.
fn local_mobility(cell: &CellSpec, mu: f64, lambda: f64, grid_sphere: f64, membrane: &CoupledMembrane) -> f64 {
    let ds = membrane.stable_step_s(mu, 1.0, 1.0).mean_edge_m;
    let bound = 0.5 * cell.membrane_viscosity.si() / (8.0 * (1.0 + lambda).powi(2) * mu * mu * ds * ds);
    grid_sphere.max(bound)
}

/// The local mobility of the DPD cytosol's friction on the markers, in grid-sphere
/// mobilities 1/(6πμh). A calibration: measured window (Nv 500, h 0.5 µm, 3 ms with a
/// 2.5 ms ramp to 2 mm/s; docs/notes): 0.5, 1 and 2 blow up within 8 steps; 3, 4.35, 6
/// and 8.7 run, with a volume error of +0.55 %, −0.06 %, −0.46 % and −1.08 % (the markers
/// lag the plasma by an amount that changes sign across the window).
pub const CYTOSOL_FRICTION_MOBILITY: f64 = 4.0;

/// The DPD particle mass, in grid cells of plasma ρh³ (smallest spacing), above which
/// `rbc check` warns. A calibration from four runs
/// (docs/notes/2026-12-25-dpd-cytosol-cost-and-stability.md): the harness (h = 0.5 µm,
/// 301 cells) and the croissant's grid at t_ν = 0.05 ms (254) ran; the croissant's grid at
/// the default t_ν (1 019) failed the plasma's CFL check at 0.4 ms and at t_ν = 1 ms (5 100)
/// within 6 steps.
pub const CYTOSOL_MASS_WARNING_CELLS: f64 = 500.0;

/// The Stokes mobility 1/(6πμh) of a sphere of the grid's smallest spacing h in the
/// plasma (m/(N s)).
fn grid_sphere_mobility(f: &FluidSpec) -> f64 {
    let h = fluid_proc::scene_run::grid_of(f).h.iter().cloned().fold(f64::INFINITY, f64::min);
    1.0 / (6.0 * std::f64::consts::PI * f.viscosity.si() * h)
}

/// λ = μ_i/μ_o of a coupled scene, as the membrane sees it: what the grid carries inside
/// the membrane (`coupling.interior_viscosity`, else the plasma's) plus the DPD cytosol's
/// (`cell.cytosol.viscosity` when enabled). Both fluids fill the interior and follow the
/// same membrane; in Stokes flow two fluids driven by the same boundary velocity have the
/// same field, so their stresses add (docs/coupling.md).
pub fn viscosity_ratio(scene: &Scene) -> Result<f64, PlanError> {
    let (c, f, _) = parts(scene)?;
    let dpd = c.cytosol.as_ref().filter(|cy| cy.enabled).map_or(0.0, |cy| cy.viscosity.si());
    Ok(grid_viscosity_ratio(scene)? + dpd / f.viscosity.si())
}

/// λ of the grid alone (`coupling.interior_viscosity` over the plasma's, 1 without): the
/// one the step estimate and the local mobility use. The DPD cytosol's share is not
/// credited. Measured (docs/notes/2026-12-25-dpd-cytosol-cost-and-stability.md): the
/// harness (Nv 500, h 0.5 µm) runs 6 ms at the credited step, but on the croissant's grid
/// (h 1/3 µm), with the default `coupling.cytosol_relaxation_time`, every step from the
/// rule's 9.8 µs to 24 µs fails within 2.4 ms.
pub fn grid_viscosity_ratio(scene: &Scene) -> Result<f64, PlanError> {
    let (_, f, cp) = parts(scene)?;
    Ok(cp.interior_viscosity.map_or(1.0, |mu| mu.si() / f.viscosity.si()))
}

/// Default `coupling.cytosol_relaxation_time` (s): the DPD cytosol follows its membrane
/// within 0.2 ms, its interior Reynolds number ρ_eff U R/μ_c ≲ 0.05 at 1 mm/s.
pub const DEFAULT_CYTOSOL_RELAXATION_S: f64 = 2e-4;

/// `coupling.cytosol_relaxation_time` (s), or its default.
pub fn cytosol_relaxation_time_s(cp: &CouplingSpec) -> f64 {
    cp.cytosol_relaxation_time.map_or(DEFAULT_CYTOSOL_RELAXATION_S, |t| t.si())
}

/// The fluid solver's kernel for the scene's choice.
pub fn kernel(k: IbKernel) -> Kernel {
    match k {
        IbKernel::Peskin4 => Kernel::Peskin4,
        IbKernel::Roma3 => Kernel::Roma3,
    }
}

/// The scene's inflow waveform on the solver's layout.
struct SceneDrive {
    drive: fluid_proc::scene_run::Drive,
    layout: fluid_proc::mac::MacLayout,
    height_m: f64,
}

impl Drive for SceneDrive {
    fn at(&self, t: f64) -> (fluid_proc::mac::BoundaryValues, Option<f64>) {
        self.drive.boundary(t, &self.layout)
    }
    fn bulk_velocity(&self, t: f64) -> f64 {
        self.drive.velocity(t, self.height_m)
    }
}
