//! The cell solver: state, force evaluation and the modified velocity-Verlet step of
//! membrane vertices and cytosol particles together, with run-time stability checks.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::containment;
use crate::dpd::{self, Space};
use crate::forces::{BilayerContact, ForceTerm, GlobalArea, KantorBending, LocalArea, MembraneViscosity, Volume, WlcPow};
use crate::geometry::{area_and_volume, Vec3};
use crate::model::{CellModel, CytosolParams, ModelError};
use crate::noise;

/// Positions and velocities of every particle: membrane vertices first, then cytosol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellState {
    /// Positions (model units).
    pub x: Vec<Vec3>,
    /// Velocities.
    pub v: Vec<Vec3>,
    /// Forces at the current positions (kept between steps for velocity-Verlet).
    pub f: Vec<Vec3>,
    /// Number of membrane vertices (the first entries).
    pub n_membrane: usize,
    /// Steps completed.
    pub step: u64,
    /// Model time.
    pub time: f64,
}

impl CellState {
    /// Membrane vertex positions.
    pub fn membrane(&self) -> &[Vec3] {
        &self.x[..self.n_membrane]
    }
    /// Cytosol particle positions.
    pub fn cytosol(&self) -> &[Vec3] {
        &self.x[self.n_membrane..]
    }
}

/// A numerical check that failed: which, where and when.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Instability {
    /// A position, velocity or force is NaN or infinite.
    #[error("non-finite {quantity} at particle {index} (step {step})")]
    NonFinite { quantity: &'static str, index: usize, step: u64 },
    /// An edge reached its maximum length: the WLC spring diverges there.
    #[error("edge {edge} (vertices {i}-{j}) reached l/l_max = {ratio:.4} ≥ {limit} (step {step})")]
    EdgeAtMaxLength { edge: usize, i: usize, j: usize, ratio: f64, limit: f64, step: u64 },
    /// Two adjacent triangles folded onto each other beyond the fold check's limit.
    #[error(
        "inverted triangle at dihedral {dihedral} (vertices {vertices:?}): fold angle {angle_deg:.1} deg > run.max_fold_angle = {limit_deg} deg (step {step})"
    )]
    InvertedTriangle { dihedral: usize, vertices: [usize; 4], angle_deg: f64, limit_deg: f64, step: u64 },
    /// A particle moved further in one step than the explicit integrator can resolve.
    #[error("particle {index} moved {distance:.3e} model lengths in one step, more than {limit:.3e} (half the shortest rest edge): time step too large (step {step})")]
    StepTooLarge { index: usize, distance: f64, limit: f64, step: u64 },
    /// Cytosol particles left the membrane.
    #[error("{count} cytosol particle(s) escaped the membrane, first {first} (step {step})")]
    EscapedParticles { count: usize, first: usize, step: u64 },
    /// The enclosed volume drifted beyond the accepted tolerance.
    #[error("volume drift |V-V0|/V0 = {drift:.4} > {limit} (step {step})")]
    VolumeDrift { drift: f64, limit: f64, step: u64 },
    /// The coupled membrane's viscous velocity solve did not converge.
    #[error("membrane-viscosity velocity solve: relative residual {residual:.2e} after {iterations} CG iterations (step {step})")]
    ViscousSolve { residual: f64, iterations: usize, step: u64 },
}

/// Extension ratio l/l_max at which a run is stopped: the WLC force diverges at 1.
pub const MAX_EXTENSION_LIMIT: f64 = 0.99;
/// Below this many vertices the membrane terms run one after the other: the hand-off to
/// the thread pool costs more than it saves (measured with `cell_bench`).
pub const PARALLEL_TERMS_MIN_VERTICES: usize = 2000;

/// Energies of the last force evaluation, per term (model units).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Energies {
    /// (term name, energy) for each conservative membrane term.
    pub membrane: Vec<(&'static str, f64)>,
    /// Conservative DPD energy of the cytosol (internal and with the membrane).
    pub cytosol: f64,
}

/// Counters accumulated over a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Counters {
    /// Bounce-back collisions of cytosol particles with the membrane.
    pub collisions: u64,
    /// Escapes found by the inside test (0 in a healthy run).
    pub escaped: u64,
    /// Cytosol particles tested for being inside the membrane, summed over the checks.
    pub inside_tests: u64,
    /// Largest |V−V0|/V0 seen at the checks.
    pub max_volume_drift: f64,
    /// Largest |A−A0|/A0 seen at the checks.
    pub max_area_drift: f64,
    /// Largest l/l_max seen at the checks.
    pub max_extension: f64,
    /// Largest angle between adjacent triangles' normals seen at the checks (degrees).
    #[serde(default)]
    pub max_fold_angle_deg: f64,
}

/// The solver: model, force terms and state.
pub struct CellSolver {
    /// Parameters derived from the scene.
    pub model: CellModel,
    /// Conservative membrane terms.
    pub terms: Vec<Box<dyn ForceTerm>>,
    springs: WlcPow,
    viscosity: MembraneViscosity,
    /// External force on each membrane vertex (e.g. the optical tweezers).
    pub external: Vec<Vec3>,
    /// Current state.
    pub state: CellState,
    /// Energies of the last evaluation.
    pub energies: Energies,
    /// Run counters.
    pub counters: Counters,
    /// Steps between checks.
    pub check_every: usize,
    /// Accepted volume drift.
    pub max_volume_drift: f64,
}

/// Noise stream for the initial cytosol velocities.
const INIT_STREAM: u64 = 0x494E_4954;

impl CellSolver {
    /// Builds the force terms and the initial state (membrane at rest, cytosol placed
    /// uniformly at random inside it with Maxwell velocities at k_BT and no net momentum).
    pub fn new(model: CellModel, check_every: usize, max_volume_drift: f64) -> Result<Self, ModelError> {
        let mesh = &model.mesh;
        let mb = &model.membrane;
        let springs = WlcPow { edges: mesh.edges.clone(), springs: model.springs.clone(), kbt: mb.kbt, m: mb.m };
        let terms: Vec<Box<dyn ForceTerm>> = vec![
            Box::new(springs.clone()),
            Box::new(KantorBending::new(mesh.dihedrals.clone(), mb.kb, mb.bending_energy, &model.dihedral_theta0)),
            Box::new(GlobalArea { triangles: mesh.triangles.clone(), ka: mb.ka, a0: mb.a0 }),
            Box::new(LocalArea { triangles: mesh.triangles.clone(), kd: mb.kd, a0: model.triangle_areas.clone() }),
            Box::new(Volume { triangles: mesh.triangles.clone(), kv: mb.kv, v0: mb.v0 }),
            Box::new(BilayerContact::new(mesh.triangles.clone(), mb.contact_stiffness, mb.contact_distance)),
        ];
        let viscosity = MembraneViscosity { edges: mesh.edges.clone(), gamma_t: mb.gamma_t, gamma_c: mb.gamma_c, kbt: mb.kbt };
        let nv = mesh.vertices.len();
        let mut x = mesh.vertices.clone();
        let mut v = vec![Vec3::zeros(); nv];
        if let Some(cy) = &model.cytosol {
            let (placed, vel) = initial_cytosol(&model, cy)?;
            x.extend(placed);
            v.extend(vel);
        }
        let n = x.len();
        let mut solver = CellSolver {
            external: vec![Vec3::zeros(); nv],
            state: CellState { x, v, f: vec![Vec3::zeros(); n], n_membrane: nv, step: 0, time: 0.0 },
            terms,
            springs,
            viscosity,
            energies: Energies::default(),
            counters: Counters::default(),
            check_every,
            max_volume_drift,
            model,
        };
        let (x, v) = (solver.state.x.clone(), solver.state.v.clone());
        solver.state.f = solver.forces(&x, &v, 0);
        Ok(solver)
    }

    /// Switches off the membrane's thermal random force (the dissipative part stays): for
    /// the coupled membrane, whose plasma has no fluctuating hydrodynamics.
    pub fn disable_membrane_noise(&mut self) {
        self.viscosity.kbt = 0.0;
    }

    /// Total force on every particle at positions `x` with velocities `v` for step `step`.
    pub fn forces(&mut self, x: &[Vec3], v: &[Vec3], step: u64) -> Vec<Vec3> {
        let nv = self.state.n_membrane;
        let dt = self.model.dt;
        let seed = self.model.seed;
        let mut f = vec![Vec3::zeros(); x.len()];
        let mut energies = Energies::default();
        {
            let fm = &mut f[..nv];
            let xm = &x[..nv];
            if nv >= PARALLEL_TERMS_MIN_VERTICES {
                // Terms evaluate concurrently into their own buffers, summed in a fixed order:
                // the result is the same bit for bit whatever the thread count.
                let parts: Vec<(Vec<Vec3>, f64)> = self
                    .terms
                    .par_iter()
                    .map(|t| {
                        let mut buf = vec![Vec3::zeros(); nv];
                        let e = t.add_forces(xm, &mut buf);
                        (buf, e)
                    })
                    .collect();
                for (t, (buf, e)) in self.terms.iter().zip(parts) {
                    fm.iter_mut().zip(&buf).for_each(|(a, b)| *a += b);
                    energies.membrane.push((t.name(), e));
                }
            } else {
                for t in &self.terms {
                    let e = t.add_forces(xm, fm);
                    energies.membrane.push((t.name(), e));
                }
            }
            self.viscosity.add_forces(&x[..nv], &v[..nv], fm, seed, step, dt);
            for (fi, e) in fm.iter_mut().zip(&self.external) {
                *fi += e;
            }
        }
        if let Some(cy) = &self.model.cytosol {
            let (lo, hi) = bounding_box(x, cy.dpd.rc);
            let space = Space::new(lo, hi, [false; 3]);
            let (fmem, fcyt) = f.split_at_mut(nv);
            let s = dpd::add_pair_forces(&cy.dpd, &x[nv..], &v[nv..], fcyt, &space, seed, step, dt);
            let c = dpd::add_cross_forces(&cy.membrane_dpd, &x[nv..], &v[nv..], fcyt, &x[..nv], &v[..nv], fmem, &space, seed, step, dt, x.len());
            energies.cytosol = s.energy + c.energy;
        }
        self.energies = energies;
        f
    }

    /// One modified velocity-Verlet step (Groot & Warren 1997; λ = 0.5 is plain
    /// velocity-Verlet), with cytosol bounce-back on the moving membrane. Non-finite
    /// positions or forces and over-long moves are caught here, every step, before they
    /// reach the neighbour search. On `Err` the state is not a valid step (bounce-back may
    /// have changed velocities): [`advance`](Self::advance) restores the last good state.
    pub fn step(&mut self) -> Result<(), Instability> {
        let dt = self.model.dt;
        let lambda = self.model.lambda;
        let nv = self.state.n_membrane;
        let m = self.model.membrane.vertex_mass;
        let mc = self.model.cytosol.as_ref().map_or(1.0, |c| c.dpd.mass);
        let mass = |i: usize| if i < nv { m } else { mc };
        let old_x = self.state.x.clone();
        let n = old_x.len();
        let mut x_new = old_x.clone();
        for i in 0..n {
            x_new[i] += dt * self.state.v[i] + 0.5 * dt * dt * self.state.f[i] / mass(i);
        }
        let step = self.state.step + 1;
        first_non_finite("position", &x_new, step)?;
        let limit = 0.5 * self.model.membrane.l0.min;
        if let Some((index, d)) = x_new.iter().zip(&old_x).map(|(a, b)| (a - b).norm()).enumerate().find(|(_, d)| *d > limit) {
            return Err(Instability::StepTooLarge { index, distance: d, limit, step });
        }
        if self.model.cytosol.is_some() {
            let (xm_new, xc_new) = x_new.split_at_mut(nv);
            let (vm, vc) = self.state.v.split_at_mut(nv);
            let stats = containment::bounce_back(
                &old_x[nv..],
                xc_new,
                vc,
                mc,
                &old_x[..nv],
                xm_new,
                containment::Wall::Recoiling { velocities: vm, vertex_mass: m },
                &self.model.mesh.triangles,
                dt,
            );
            self.counters.collisions += stats.collisions as u64;
        }
        let v_pred: Vec<Vec3> = (0..n).map(|i| self.state.v[i] + lambda * dt * self.state.f[i] / mass(i)).collect();
        let f_new = self.forces(&x_new, &v_pred, step);
        first_non_finite("force", &f_new, step)?;
        for i in 0..n {
            self.state.v[i] += 0.5 * dt * (self.state.f[i] + f_new[i]) / mass(i);
        }
        self.state.x = x_new;
        self.state.f = f_new;
        self.state.step = step;
        self.state.time += dt;
        Ok(())
    }

    /// The geometric checks of [`Self::check`] (finite, edge extension, fold) on membrane
    /// positions `xm` other than the state's, e.g. an extrapolation; counters unchanged.
    pub fn check_positions(&self, xm: &[Vec3]) -> Result<(), Instability> {
        let step = self.state.step;
        first_non_finite("position", xm, step)?;
        self.extension(xm, step).1?;
        self.fold(xm, step).1
    }

    /// The largest l/l_max in `xm`, and the failure if it reaches [`MAX_EXTENSION_LIMIT`].
    fn extension(&self, xm: &[Vec3], step: u64) -> (f64, Result<(), Instability>) {
        let (ratio, edge) = self.springs.max_extension(xm);
        if ratio >= MAX_EXTENSION_LIMIT {
            let [i, j] = self.model.mesh.edges[edge];
            return (ratio, Err(Instability::EdgeAtMaxLength { edge, i, j, ratio, limit: MAX_EXTENSION_LIMIT, step }));
        }
        (ratio, Ok(()))
    }

    /// The largest fold in `xm` (the angle between two adjacent triangles' normals, degrees)
    /// and, if it is beyond the model's `fold_limit_deg`, the failure at the first hinge that is.
    fn fold(&self, xm: &[Vec3], step: u64) -> (f64, Result<(), Instability>) {
        let limit = self.model.fold_limit_deg;
        let cos_limit = limit.to_radians().cos();
        let mut first = Ok(());
        let mut lowest_cos = 1.0f64;
        for (k, d) in self.model.mesh.dihedrals.iter().enumerate() {
            let c = crate::geometry::fold_cos(xm, d);
            lowest_cos = lowest_cos.min(c);
            if first.is_ok() && c < cos_limit {
                first = Err(Instability::InvertedTriangle { dihedral: k, vertices: *d, angle_deg: c.acos().to_degrees(), limit_deg: limit, step });
            }
        }
        (lowest_cos.acos().to_degrees(), first)
    }

    /// Runs every check on the current state; the first failure is returned.
    pub fn check(&mut self) -> Result<(), Instability> {
        let step = self.state.step;
        let s = &self.state;
        for (quantity, values) in [("position", &s.x), ("velocity", &s.v), ("force", &s.f)] {
            first_non_finite(quantity, values, step)?;
        }
        let nv = s.n_membrane;
        let xm = &s.x[..nv];
        let (ratio, extended) = self.extension(xm, step);
        self.counters.max_extension = self.counters.max_extension.max(ratio);
        extended?;
        let (fold_deg, folded) = self.fold(xm, step);
        self.counters.max_fold_angle_deg = self.counters.max_fold_angle_deg.max(fold_deg);
        folded?;
        let (a, v) = area_and_volume(xm, &self.model.mesh.triangles);
        let mb = &self.model.membrane;
        let drift = (v - mb.v0).abs() / mb.v0;
        self.counters.max_volume_drift = self.counters.max_volume_drift.max(drift);
        self.counters.max_area_drift = self.counters.max_area_drift.max((a - mb.a0).abs() / mb.a0);
        if drift > self.max_volume_drift {
            return Err(Instability::VolumeDrift { drift, limit: self.max_volume_drift, step });
        }
        if self.model.cytosol.is_some() {
            // The winding-number test is O(particles × triangles): the costliest check, in parallel.
            let triangles = &self.model.mesh.triangles;
            let outside = containment::outside_indices(&s.x[nv..], xm, triangles);
            self.counters.inside_tests += (s.x.len() - nv) as u64;
            if let Some(&first) = outside.first() {
                self.counters.escaped += outside.len() as u64;
                return Err(Instability::EscapedParticles { count: outside.len(), first, step });
            }
        }
        Ok(())
    }

    /// Advances `steps` steps, checking every `check_every`; on a failed check the state
    /// is rolled back to the last state that passed (kept in memory) and the error returned.
    pub fn advance(&mut self, steps: u64, mut each_step: impl FnMut(&CellSolver)) -> Result<(), Instability> {
        let mut last_good = self.state.clone();
        for k in 0..steps {
            if let Err(e) = self.step() {
                self.state = last_good;
                return Err(e);
            }
            each_step(self);
            if (k + 1) % self.check_every as u64 == 0 || k + 1 == steps {
                if let Err(e) = self.check() {
                    self.state = last_good;
                    return Err(e);
                }
                last_good = self.state.clone();
            }
        }
        Ok(())
    }

    /// Kinetic temperature of the membrane vertices, m⟨|v − v_cm|²⟩/3.
    pub fn membrane_temperature(&self) -> f64 {
        kinetic_temperature(&self.state.v[..self.state.n_membrane], self.model.membrane.vertex_mass)
    }
}

/// The first non-finite entry of `values`, as an instability of `quantity` at `step`.
fn first_non_finite(quantity: &'static str, values: &[Vec3], step: u64) -> Result<(), Instability> {
    match values.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        Some(index) => Err(Instability::NonFinite { quantity, index, step }),
        None => Ok(()),
    }
}

pub use crate::dpd::kinetic_temperature;

/// The axis-aligned box of the points `x` grown by `margin` on every side (the DPD
/// solvers' open space).
pub(crate) fn bounding_box(x: &[Vec3], margin: f64) -> (Vec3, Vec3) {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for p in x {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo - Vec3::repeat(margin), hi + Vec3::repeat(margin))
}

/// The cytosol's initial state in the rest mesh of `model`: `cy.particles` positions drawn
/// uniformly inside it, a quarter cut-off away from every vertex, and Maxwell velocities at
/// k_BT for the particle mass with no net momentum (deterministic for the model's seed).
pub fn initial_cytosol(model: &CellModel, cy: &CytosolParams) -> Result<(Vec<Vec3>, Vec<Vec3>), ModelError> {
    let mesh = &model.mesh;
    let clearance = 0.25 * cy.dpd.rc;
    let placed = place_inside(&mesh.vertices, &mesh.triangles, cy.particles, clearance, model.seed);
    if placed.len() < cy.particles {
        return Err(ModelError::Invalid {
            key: "cell.cytosol.particles",
            message: format!("only {} of {} particles fit inside the membrane {clearance:.3} model units away from every vertex", placed.len(), cy.particles),
        });
    }
    let sd = (cy.dpd.kbt / cy.dpd.mass).sqrt();
    let mut vel: Vec<Vec3> = (0..placed.len())
        .map(|i| {
            let k = noise::key(model.seed, 0, i, i, INIT_STREAM);
            Vec3::new(noise::gaussian(k, 0), noise::gaussian(k, 1), noise::gaussian(k, 2)) * sd
        })
        .collect();
    let mean = vel.iter().sum::<Vec3>() / vel.len() as f64;
    vel.iter_mut().for_each(|u| *u -= mean);
    Ok((placed, vel))
}

/// `count` points drawn uniformly inside the closed mesh, each at least `clearance` from
/// every vertex (rejection sampling in the bounding box; deterministic for a seed).
fn place_inside(x: &[Vec3], triangles: &[[usize; 3]], count: usize, clearance: f64, seed: u64) -> Vec<Vec3> {
    let (lo, hi) = bounding_box(x, 0.0);
    let mut out = Vec::with_capacity(count);
    let mut trial = 0usize;
    while out.len() < count && trial < 10_000 * count.max(1) {
        let k = noise::key(seed, u64::MAX, trial, trial, INIT_STREAM);
        trial += 1;
        let p =
            Vec3::new(lo.x + (hi.x - lo.x) * noise::uniform(k, 0), lo.y + (hi.y - lo.y) * noise::uniform(k, 1), lo.z + (hi.z - lo.z) * noise::uniform(k, 2));
        if containment::is_inside(&p, x, triangles) && x.iter().all(|q| (q - p).norm() >= clearance) {
            out.push(p);
        }
    }
    out
}
