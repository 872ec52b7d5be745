//! `rbc check`: everything a scene implies, printed before anything runs.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use cell_proc::model::CellModel;
use coupling::Derived;
use fluid_proc::scene_run::Drive;
use scene::Scene;

/// Why `rbc check` or `rbc run`'s pre-flight refuses a scene (exit code 2). Each names the
/// scene file or the `[output]` key, the value and what is accepted.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    /// The cell model or its initial state cannot be built.
    #[error("scene {}: {source}", path.display())]
    Cell { path: PathBuf, source: cell_proc::model::ModelError },
    /// The fluid solver or its waveform cannot be built (the error names the scene).
    #[error(transparent)]
    Fluid(#[from] scene::SceneError),
    /// The coupling plan cannot be derived.
    #[error("scene {}: {source}", path.display())]
    Plan { path: PathBuf, source: coupling::plan::PlanError },
    /// The fluid grid cannot hold the markers' layout.
    #[error("scene {}: {source}", path.display())]
    Grid { path: PathBuf, source: fluid_proc::FluidError },
    /// The cell starts closer to a wall or the inflow than the kernel's support.
    #[error(
        "scene {}: keys {keys}: the cell's marker {marker} at ({:.3}, {:.3}, {:.3}) um is closer to a wall or the inflow than the {kernel} kernel's support; accepted: a position where every marker clears the walls of the {:.3} x {:.3} um section by the kernel support (a smaller radial shift, a disc axis that keeps the disc off the walls, or a finer grid)",
        path.display(), position_m[0] * 1e6, position_m[1] * 1e6, position_m[2] * 1e6, section_m[0] * 1e6, section_m[1] * 1e6
    )]
    CellAtWall {
        path: PathBuf,
        /// The placing keys and their values (`coupling.initial_x`, `radial_shift`, `initial_axis`).
        keys: String,
        marker: usize,
        position_m: [f64; 3],
        kernel: String,
        section_m: [f64; 2],
    },
    /// A path of `[output]` cannot be written.
    #[error("output.{key}: cannot {action} {}: {source}", path.display())]
    Output { key: &'static str, action: &'static str, path: PathBuf, source: std::io::Error },
}

/// Builds what the participants will build (model, initial state, fluid solver and
/// waveform) so that a scene that cannot run is refused with exit code 2 before any
/// process starts. The error names the scene file.
pub fn preflight(scene: &Scene, path: &Path) -> Result<(), CheckError> {
    if scene.cell.is_some() {
        let named = |source| CheckError::Cell { path: path.to_path_buf(), source };
        let model = CellModel::from_scene(scene).map_err(named)?;
        let run = scene.run_spec();
        cell_proc::solver::CellSolver::new(model, run.check_every.unwrap_or(1), run.max_volume_drift).map_err(named)?;
        if let Some(sp) = &scene.stretch {
            cell_proc::stretch::reference_points(sp).map_err(named)?;
        }
    }
    if scene.fluid.is_some() {
        fluid_proc::scene_run::preflight(scene, path)?;
    }
    if let (Some(cp), Some(f)) = (&scene.coupling, &scene.fluid) {
        // The cell must clear the walls by the kernel support before any process starts.
        let Derived { plan, membrane } = coupling::derive(scene, path).map_err(|source| CheckError::Plan { path: path.to_path_buf(), source })?;
        let grid = fluid_proc::scene_run::grid_of(f);
        let layout = fluid_proc::mac::MacLayout::new(grid, fluid_proc::scene_run::axis_kinds(f.backend))
            .map_err(|source| CheckError::Grid { path: path.to_path_buf(), source })?;
        let markers = fluid_proc::markers::MarkerGrid::new(layout, plan.kernel);
        let positions = membrane.positions_m();
        if let Some(m) = markers.first_unsupported(&positions) {
            return Err(CheckError::CellAtWall {
                path: path.to_path_buf(),
                keys: format!(
                    "`coupling.initial_x` = {:e} m, `coupling.radial_shift` = {:e} m, `coupling.initial_axis` = {:?}",
                    cp.initial_x.si(),
                    cp.radial_shift.map_or(0.0, |r| r.si()),
                    cp.initial_axis.unwrap_or(scene::DEFAULT_INITIAL_AXIS)
                ),
                marker: m,
                position_m: positions[m],
                kernel: format!("{:?}", cp.kernel),
                section_m: [f.width.si(), f.height.si()],
            });
        }
    }
    Ok(())
}

/// Formats with 4 significant digits, trailing zeros dropped ("200", "0.0833", "1.2e-6").
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-3..6).contains(&e) {
        let decimals = (3 - e).max(0) as usize;
        let t = format!("{x:.decimals$}");
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    } else {
        format!("{x:.3e}")
    }
}

/// The fluid part of `rbc check`.
fn describe_fluid(scene: &Scene, path: &Path, s: &mut String) -> Result<(), CheckError> {
    let Some(f) = &scene.fluid else { return Ok(()) };
    let (drive, solver) = fluid_proc::scene_run::preflight(scene, path)?;
    let g = fluid_proc::scene_run::grid_of(f);
    let (lx, ly, lz) = (f.length.si(), f.width.si(), f.height.si());
    let nu = f.viscosity.si() / f.density.si();
    let _ = writeln!(s, "\nfluid ({}, incompressible Navier-Stokes, explicit advection):", f.backend.name());
    let _ = writeln!(s, "  domain L_x x L_y x L_z = {} x {} x {} um", sig(lx * 1e6), sig(ly * 1e6), sig(lz * 1e6));
    let _ = writeln!(
        s,
        "  grid {} x {} x {} cells ({} unknowns), spacing h = {} x {} x {} um",
        g.n[0],
        g.n[1],
        g.n[2],
        g.len(),
        sig(g.h[0] * 1e6),
        sig(g.h[1] * 1e6),
        sig(g.h[2] * 1e6)
    );
    let _ = writeln!(s, "  axes {:?}", solver.layout.kinds);
    let _ =
        writeln!(s, "  viscosity mu = {} mPa s, density rho = {} kg/m^3, nu = mu/rho = {} m^2/s", sig(f.viscosity.si() * 1e3), sig(f.density.si()), sig(nu));
    let h_min = g.h.iter().cloned().fold(f64::INFINITY, f64::min);
    let peak = match &drive {
        Drive::FlowRate(w) | Drive::Inflow(w, _) => {
            let kind = f.inflow.as_ref().map(|i| format!("{:?}", i.kind)).unwrap_or_default();
            let profile = match &drive {
                Drive::Inflow(..) => format!(", profile {:?}", f.inflow_profile.unwrap_or(scene::InflowProfile::Plug)),
                _ => String::new(),
            };
            let u = w.peak_velocity();
            let _ = writeln!(s, "  inflow {kind}{profile}: peak velocity U = {} mm/s", sig(u * 1e3));
            let _ = writeln!(s, "  peak shear rate U/L_z = {} s^-1", sig(w.peak_shear_rate(lz)));
            let _ = writeln!(s, "  Reynolds number Re = U L_y/nu = {} (length: the width L_y)", sig(w.reynolds(ly, nu)));
            match (w.period(), w.net_displacement_per_period()) {
                (Some(t), Some(d)) => {
                    let _ = writeln!(s, "  period T = {} ms, net plasma displacement per period = {} um", sig(t * 1e3), sig(d * 1e6));
                }
                _ => {
                    let _ = writeln!(s, "  not periodic (no displacement per period)");
                }
            }
            u
        }
        Drive::Shear { rate, period } => {
            let _ = writeln!(
                s,
                "  shear rate {} s^-1 ({}), walls at z = 0, L_z moving at -/+ {} mm/s",
                sig(*rate),
                period.map_or("steady".to_string(), |p| format!("oscillating, period {} ms", sig(p * 1e3))),
                sig(0.5 * rate * lz * 1e3)
            );
            let _ = writeln!(s, "  Reynolds number Re = gamma L_z^2/nu = {}", sig(rate.abs() * lz * lz / nu));
            drive.peak_velocity(lz)
        }
    };
    // The flow's largest speed is about twice the bulk velocity (duct) or the wall speed;
    // the step's advective check (fluid_proc::ns) accepts Courant > 1 while viscosity
    // controls the explicit advection.
    let u_max = (2.0 * peak.abs()).max(f64::MIN_POSITIVE);
    let courant_dt = h_min / u_max;
    let h_max = g.h.iter().cloned().fold(0.0, f64::max);
    let cell_re = u_max * h_max / nu;
    let viscous_dt = fluid_proc::ns::MAX_ADVECTIVE_DIFFUSIVE * nu / (u_max * u_max);
    let limit = if cell_re <= fluid_proc::ns::MAX_CELL_REYNOLDS { courant_dt.max(viscous_dt) } else { courant_dt };
    let _ = writeln!(
        s,
        "  advective limit at 2 x peak velocity: Courant 1 at dt = {} ms; cell Reynolds number {} ({}); time step limit {} ms",
        sig(courant_dt * 1e3),
        sig(cell_re),
        if cell_re <= fluid_proc::ns::MAX_CELL_REYNOLDS {
            format!("<= {}: viscosity controls advection up to dt = {} ms", fluid_proc::ns::MAX_CELL_REYNOLDS, sig(viscous_dt * 1e3))
        } else {
            "too high for viscous control".to_string()
        },
        sig(limit * 1e3)
    );
    if f.time_step.si() > limit {
        let _ = writeln!(
            s,
            "  WARNING: the time step {} ms is beyond the advective limit: the run will stop `unstable` (check `CFL`)",
            sig(f.time_step.si() * 1e3)
        );
    }
    let _ = writeln!(s, "  viscous time L_z^2/nu = {} ms", sig(lz * lz / nu * 1e3));
    let steps = match scene.coupling {
        // The coupled step and its count are the plan's (the coupling section below).
        Some(_) => "the largest step the fluid offers".to_string(),
        None => format!("{} steps", fluid_proc::scene_run::steps_of(f)),
    };
    let _ =
        writeln!(s, "  time step {} ms ({:?}, implicit viscosity), duration {} ms, {steps}", sig(f.time_step.si() * 1e3), f.scheme, sig(f.duration.si() * 1e3));
    Ok(())
}

/// The text `rbc check` prints for a scene (or the error that stops it, naming the scene
/// file `path`; a fluid table waveform is read relative to it).
pub fn describe(scene: &Scene, path: &Path) -> Result<String, CheckError> {
    let mut s = String::new();
    let _ = writeln!(s, "scene: {} — {}", scene.scene.name, scene.scene.description);
    let procs: Vec<&str> = scene::Participant::of_scene(scene).iter().map(|p| p.binary()).collect();
    let _ = writeln!(s, "processes: {}", procs.join(", "));
    describe_fluid(scene, path, &mut s)?;
    if scene.cell.is_none() {
        return Ok(s);
    }
    let mut s = describe_cell(scene, s).map_err(|source| CheckError::Cell { path: path.to_path_buf(), source })?;
    describe_coupling(scene, path, &mut s)?;
    Ok(s)
}

/// The coupled part of `rbc check`: the explicit-coupling step estimate and the step the
/// run will use, the kernel, where the cell starts and whether it clears the walls.
fn describe_coupling(scene: &Scene, path: &Path, s: &mut String) -> Result<(), CheckError> {
    let (Some(cp), Some(f)) = (&scene.coupling, &scene.fluid) else { return Ok(()) };
    let Derived { plan, membrane } = coupling::derive(scene, path).map_err(|source| CheckError::Plan { path: path.to_path_buf(), source })?;
    let safety = plan.safety;
    let lambda = plan.viscosity_ratio;
    let grid_lambda = plan.grid_viscosity_ratio;
    let est = plan.cell_estimate;
    let dt = plan.dt_s;
    let steps = plan.steps;
    let grid = fluid_proc::scene_run::grid_of(f);
    let h_min = grid.h.iter().cloned().fold(f64::INFINITY, f64::min);
    let c = membrane.summary().centroid_m;
    let _ = writeln!(
        s,
        "
coupling (immersed boundary, {:?} kernel; the membrane follows the plasma):",
        cp.kernel
    );
    let mut interior = match cp.interior_viscosity {
        Some(mu) => format!("interior {} mPa s through the indicator", sig(mu.si() * 1e3)),
        None => "interior = plasma".to_string(),
    };
    if let Some(cy) = membrane.cytosol() {
        let u = membrane.solver().model.units;
        let mu = u.viscosity_si(cy.params.target_viscosity);
        interior.push_str(&format!(" + DPD cytosol {} mPa s", sig(mu * 1e3)));
    }
    let _ = writeln!(s, "  viscosity ratio lambda = {} ({interior})", sig(lambda));
    let groups = coupling::groups::of_scene(scene, &plan, &membrane).map_err(|source| CheckError::Plan { path: path.to_path_buf(), source })?;
    let _ = writeln!(s, "  dimensionless groups (the paper's definitions, coupling::groups): {}", groups.line());
    let _ = writeln!(
        s,
        "  stable-step estimate (NUMERICS 3, mean edge {} um, the grid's lambda = {}): shear {} us, area dilation {} us, bending {} us",
        sig(est.mean_edge_m * 1e6),
        sig(grid_lambda),
        sig(est.shear_s * 1e6),
        sig(est.area_s * 1e6),
        sig(est.bending_s * 1e6)
    );
    let _ = writeln!(
        s,
        "  cell's largest step = {safety} x the smallest = {} us; flow's = strain_per_step {} / peak shear rate {} 1/s = {} us; fluid.time_step = {} us; coupled step = {} us, set by the {} ({} steps for {} ms)",
        sig(plan.cell_max_dt_s * 1e6),
        sig(plan.strain_per_step),
        sig(plan.peak_shear_rate_1_s),
        if plan.flow_max_dt_s.is_finite() { sig(plan.flow_max_dt_s * 1e6) } else { "none (no flow)".into() },
        sig(plan.fluid_max_dt_s * 1e6),
        sig(dt * 1e6),
        plan.dt_limit.name(),
        steps,
        sig(f.duration.si() * 1e3)
    );
    let _ = writeln!(s, "  membrane spacing / grid spacing = {} (NUMERICS 2: between 0.5 and 1)", sig(est.mean_edge_m / h_min));
    let _ = writeln!(s, "  membrane viscosity: {}; thermal noise \"{}\"", membrane_viscosity_scheme(&membrane), cp.thermal_noise.as_str());
    let markers = match membrane.marker_scheme() {
        cell_proc::coupled::MarkerScheme::Euler => "Euler, X + dt U (first order)",
        cell_proc::coupled::MarkerScheme::Bdf2 => "BDF2 with the plasma's, force at 2X - X_prev (coupling.marker_scheme)",
    };
    let _ = writeln!(s, "  markers: {markers}");
    if let Some(cy) = membrane.cytosol() {
        let u = membrane.solver().model.units;
        let t = coupling::plan::cytosol_relaxation_time_s(cp);
        let n = cy.substeps_for(dt / u.time_s);
        let _ = writeln!(
            s,
            "  DPD cytosol: {} particles of {} kg (relaxation time {} ms), {n} sub-steps of {} ns per coupled step",
            cy.positions().len(),
            sig(cy.params.dpd.mass * u.mass_kg),
            sig(t * 1e3),
            sig(dt / n as f64 * 1e9)
        );
        let cells = cy.params.dpd.mass * u.mass_kg / (f.density.si() * h_min.powi(3));
        let _ = writeln!(s, "  a DPD particle weighs {} grid cells of plasma (rho h^3 at the smallest spacing)", sig(cells));
        if cells > coupling::plan::CYTOSOL_MASS_WARNING_CELLS {
            let _ = writeln!(
                s,
                "  WARNING: above {} grid cells a particle's bounce-backs destabilised the plasma (the croissant's grid failed the CFL check at 0.4 ms; docs/coupling.md): a shorter coupling.cytosol_relaxation_time makes the particles lighter (mass in proportion), at more sub-steps",
                coupling::plan::CYTOSOL_MASS_WARNING_CELLS
            );
        }
    }
    let _ = writeln!(s, "  initial centroid ({}, {}, {}) um", sig(c[0] * 1e6), sig(c[1] * 1e6), sig(c[2] * 1e6));
    let a = cell_proc::geometry::Vec3::from(cp.initial_axis.unwrap_or(scene::DEFAULT_INITIAL_AXIS)).normalize();
    let _ = writeln!(
        s,
        "  initial disc axis ({}, {}, {}) (coupling.initial_axis; the disc lies across it; x is the flow, z the channel height or the shear box's wall normal)",
        sig(a.x),
        sig(a.y),
        sig(a.z)
    );
    let layout = fluid_proc::mac::MacLayout::new(grid, fluid_proc::scene_run::axis_kinds(f.backend))
        .map_err(|source| CheckError::Grid { path: path.to_path_buf(), source })?;
    match fluid_proc::markers::MarkerGrid::new(layout, plan.kernel).first_unsupported(&membrane.positions_m()) {
        None => {
            let _ = writeln!(s, "  every marker clears the walls and the inflow by the kernel support");
        }
        Some(m) => {
            let _ = writeln!(s, "  WARNING: marker {m} is closer to a wall or the inflow than the kernel support: the run will stop at step 0");
        }
    }
    let _ = writeln!(s, "  (a coupled run takes its step from this plan and checks the membrane every step: [run] has no time_step or check_every)");
    Ok(())
}

/// How the coupled membrane viscosity is stepped, in words.
fn membrane_viscosity_scheme(m: &cell_proc::coupled::CoupledMembrane) -> String {
    let x = m.viscous_exchanges();
    match (m.has_membrane_viscosity(), m.coarse_mobility().is_some(), x.max) {
        (false, _, _) => "off".into(),
        (true, true, _) => "two-level split (coupling.viscous_patches)".into(),
        (true, false, 1) => "semi-implicit split (one exchange per step)".into(),
        (true, false, n) => format!("implicit through the plasma, up to {n} exchanges per step (a fluid step each) to a relative change of {:e}", x.tolerance),
    }
}

fn describe_cell(scene: &Scene, mut s: String) -> Result<String, cell_proc::model::ModelError> {
    let model = CellModel::from_scene(scene)?;
    let u = &model.units;
    let mb = &model.membrane;
    let _ = writeln!(s, "\nunit scales (Fedosov 2010):");
    let _ = writeln!(s, "  length L* = {:.5} um   energy E* = {:.4e} J   time tau = {:.4} s", u.length_m * 1e6, u.energy_j, u.time_s);
    let _ = writeln!(s, "  mass M* = {:.4e} kg   force F* = {:.4} pN (1 pN = {:.3} model)", u.mass_kg, u.force_n * 1e12, 1e-12 / u.force_n);
    let q = model.mesh.quality();
    let shape = match scene.cell.as_ref().map(|c| c.shape) {
        Some(scene::CellShape::Sphere) => "sphere",
        _ => "Evans-Fung",
    };
    let _ = writeln!(s, "\nmesh ({shape}, Nv = {}): {} triangles, {} edges", mb.nv, model.mesh.triangles.len(), model.mesh.edges.len());
    let _ = writeln!(s, "  {q}");
    let _ = writeln!(
        s,
        "  area A0 = {:.3} um^2 ({:.3} model)   volume V0 = {:.3} um^3 ({:.3} model)",
        mb.a0 * u.length_m.powi(2) * 1e12,
        mb.a0,
        mb.v0 * u.length_m.powi(3) * 1e18,
        mb.v0
    );
    let e2 = u.modulus_si(1.0);
    let _ = writeln!(s, "\nmembrane, model units (physical in brackets):");
    let _ = writeln!(s, "  k_BT = {:.5}", mb.kbt);
    let _ = writeln!(
        s,
        "  mu0 = {:.3} [{:.3} uN/m]   K = {:.1} [{:.3e} N/m]   Y = {:.3} [{:.3} uN/m]",
        mb.mu0,
        model.mu0_si() * 1e6,
        mb.area_compression_modulus,
        mb.area_compression_modulus * e2,
        mb.young_modulus,
        mb.young_modulus * e2 * 1e6
    );
    let _ = writeln!(s, "  x0 = {:.5}   m = {}   (mu0 = {:.4} k_BT/(p l0))", mb.x0, mb.m, model.shear_coefficient());
    let nm = model.network_moduli();
    let _ = writeln!(
        s,
        "  measured on the mesh at rest: mu = {:.3} [{:.3} uN/m] = {:.4} mu0 (per triangle {:.3}..{:.3})   K_local = {:.1}   K = {:.1}   Y = {:.3} [{:.3} uN/m]   mean sum(l^2)/(4 sqrt3 A) = {:.4}",
        nm.shear_modulus,
        nm.shear_modulus * e2 * 1e6,
        nm.shear_modulus / mb.mu0,
        nm.shear_modulus_min,
        nm.shear_modulus_max,
        nm.local_area_modulus,
        nm.area_modulus,
        nm.young_modulus,
        nm.young_modulus * e2 * 1e6,
        nm.weitzenboeck_ratio
    );
    let lu = u.length_m;
    for (name, sp, scale, unit) in [("l0", &mb.l0, lu * 1e6, "um"), ("l_max", &mb.l_max, lu * 1e6, "um"), ("p", &mb.p, lu * 1e9, "nm")] {
        let _ = writeln!(
            s,
            "  {name:5} min/mean/max = {:.5} / {:.5} / {:.5}  [{:.4} / {:.4} / {:.4} {unit}]",
            sp.min,
            sp.mean,
            sp.max,
            sp.min * scale,
            sp.mean * scale,
            sp.max * scale
        );
    }
    let kp_si = u.energy_j * lu.powf(mb.m - 1.0);
    let _ = writeln!(
        s,
        "  k_p   min/mean/max = {:.5e} / {:.5e} / {:.5e}  [{:.4e} / {:.4e} / {:.4e} N m^{}]",
        mb.k_p.min,
        mb.k_p.mean,
        mb.k_p.max,
        mb.k_p.min * kp_si,
        mb.k_p.mean * kp_si,
        mb.k_p.max * kp_si,
        mb.m
    );
    let _ = writeln!(
        s,
        "  k_b = {:.4} [{:.3e} J]   k_c = {:.4} [{:.3e} J]   theta0 = {:.3} deg (min/max over dihedrals {:.3} / {:.3})",
        mb.kb,
        mb.kb * u.energy_j,
        mb.kc,
        mb.kc * u.energy_j,
        mb.theta0.mean.to_degrees(),
        mb.theta0.min.to_degrees(),
        mb.theta0.max.to_degrees()
    );
    let _ = writeln!(s, "  k_a = {:.1}   k_d = {:.2}   k_v = {:.1}", mb.ka, mb.kd, mb.kv);
    let _ = writeln!(s, "  eta_m = {:.4}   gamma_T = {:.4}   gamma_C = {:.4}", mb.eta_m, mb.gamma_t, mb.gamma_c);
    let _ = writeln!(s, "  contact k_bs = {:.4}  d_a = {:.4}", mb.contact_stiffness, mb.contact_distance);
    match &model.cytosol {
        Some(cy) => {
            let _ = writeln!(s, "\ncytosol (Groot-Warren DPD): {} particles, n = {:.4} per model volume", cy.particles, cy.number_density);
            let _ = writeln!(s, "  a = {:.4}  gamma = {:.3}  sigma = {:.3}  r_c = {:.4}  k = {}", cy.dpd.a, cy.dpd.gamma, cy.dpd.sigma(), cy.dpd.rc, cy.dpd.k);
            let _ = writeln!(
                s,
                "  with membrane vertices: a = {:.4}  gamma = {:.3} (per vertex; the bulk's repulsion at the wall, the friction of the missing half-sphere)",
                cy.membrane_dpd.a, cy.membrane_dpd.gamma
            );
            let _ =
                writeln!(s, "  transport-formula viscosity = {:.4} model = {:.3} mPa s", cy.predicted_viscosity, u.viscosity_si(cy.predicted_viscosity) * 1e3);
        }
        None => {
            let _ = writeln!(s, "\ncytosol: none");
        }
    }
    let stable = model.stable_time_step();
    // A coupled scene's step is its plan's, printed with the coupling.
    if scene.coupling.is_none() {
        let _ = writeln!(
            s,
            "\ntime step: {:.3e} model = {:.3e} s; stable-step estimate {:.3e} model = {:.3e} s (dt/estimate = {:.2}){}",
            model.dt,
            model.dt * u.time_s,
            stable,
            stable * u.time_s,
            model.dt / stable,
            if model.dt > stable { "  WARNING: above the estimate, expect an unstable run" } else { "" }
        );
    }
    if let Some(sp) = &scene.stretch {
        let p = cell_proc::stretch::StretchProtocol::from_spec(sp, &model);
        let _ = writeln!(
            s,
            "\nstretch: 0 to {:.1} pN in {} levels on {:.1} % of the vertices at each end; {} + {} steps per level, {} in all",
            sp.max_force.si() * 1e12,
            p.levels.len(),
            sp.vertex_fraction * 100.0,
            p.relax_steps,
            p.average_steps,
            (p.relax_steps + p.average_steps) * p.levels.len() as u64
        );
        let (points, name) = cell_proc::stretch::reference_points(sp)?;
        let (lo, hi) = (points[0].force_pn, points[points.len() - 1].force_pn);
        let _ = writeln!(s, "  reference: {name}: {} points, {lo:.1} to {hi:.1} pN", points.len());
    }
    Ok(s)
}

/// Checks, before any process starts, that the recording file and the VTK directory of
/// `[output]` can be written (relative paths are in the run directory `out`): a byte is
/// written into the file (removed again if it was new), the directory created and a probe
/// file written in it. The error
/// names the key, the path and the reason.
pub fn recording_preflight(scene: &Scene, out: &std::path::Path) -> Result<(), CheckError> {
    if let Some(path) = scene.output.record_path(out) {
        // One byte written and flushed: a full disk or a read-only place fails here. The
        // recorder overwrites the file.
        let existed = path.exists();
        let written = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .and_then(|mut f| std::io::Write::write_all(&mut f, b"\0").and_then(|_| f.sync_all()));
        if !existed {
            let _ = std::fs::remove_file(&path);
        }
        written.map_err(|source| CheckError::Output { key: "record", action: "write the recording", path, source })?;
    }
    if let Some(dir) = scene.output.vtk_dir(out) {
        let failed = |action, source| CheckError::Output { key: "vtk", action, path: dir.clone(), source };
        std::fs::create_dir_all(&dir).map_err(|e| failed("create the VTK directory", e))?;
        let probe = dir.join(".rbc-write-probe");
        std::fs::write(&probe, b"").map_err(|e| failed("write in the VTK directory", e))?;
        let _ = std::fs::remove_file(&probe);
    }
    Ok(())
}
