//! The DPD cytosol inside the coupled membrane (`[cell.cytosol]` in a coupled scene).
//!
//! The membrane markers move with the velocity the plasma interpolates; within one coupled
//! step Δt they move on straight lines, x_m(t) = x_mⁿ + V t, and the cytosol particles are
//! sub-stepped inside that prescribed, moving wall: the Groot–Warren modified
//! velocity-Verlet step with the cytosol–cytosol and cytosol–membrane DPD pair forces
//! (the membrane vertices' velocity V enters the dissipative and random parts) and
//! bounce-back on the moving triangles as on an infinitely heavy wall
//! ([`containment::Wall::Prescribed`]). What the cytosol does to the membrane — the time
//! average of the cross forces over the sub-steps (trapezoidal, as the Verlet update
//! uses them) plus the bounce-back impulses, divided by Δt — is the **reaction**, a force
//! on each marker that the membrane passes to the plasma with its own forces at the next
//! step (explicit, one step lagged). Momentum is exchanged exactly: the cytosol's momentum
//! change over a step is minus the reaction times Δt, to round-off.
//!
//! # The particle mass
//! The Fedosov model unit of mass (E*τ²/L*² ≈ 3 × 10⁻⁹ kg at the paper's scaling) makes
//! a particle 10⁷ times heavier than the water it stands for: a cytosol that takes
//! ρR²/μ ≈ 30 s to follow its membrane. The physical one (ρ = 1000 kg/m³) follows in
//! ≈ 1 µs, and its DPD friction time m/γ_eff ≈ 0.1 ns would need 10⁵ sub-steps per coupled
//! step. The coupled cytosol therefore gets the mass for a chosen viscous relaxation time
//! t_ν = ρ_eff R_v²/μ_c ([`CytosolParams::mass_for_relaxation_time`], R_v the
//! equal-volume radius): a cytosol that follows the membrane within t_ν, faster than the
//! flow changes (ramps of 10–30 ms, tank-treading periods ≥ 40 ms) when t_ν ≲ 1 ms. The
//! number of sub-steps per coupled step is Δt / (safety × 2m/γ_eff): for a given viscosity
//! t_ν/(sub-step) is about 3 500 whatever m, so the sub-steps and the cost scale as 1/t_ν
//! (176 per 5 µs at t_ν = 0.1 ms, 18 at 1 ms).

use crate::containment::{self, Wall};
use crate::dpd::{self, Space};
use crate::geometry::Vec3;
use crate::model::{CellModel, CytosolParams, ModelError};
use crate::solver::{initial_cytosol, Instability};

/// Sub-step as a fraction of the friction limit 2m/γ_eff. The stand-alone stretching
/// test's 2 ms step is 0.095 of it; at 0.25 the coupled tests keep the particles at
/// 0.93–0.98 k_BT.
pub const SUBSTEP_SAFETY: f64 = 0.25;

/// Below this many particles the sub-steps run on one thread of their own: at the scenes'
/// 300 the two-thread pair, cross-force and bounce-back loops are no faster (`cell_bench`'s
/// cytosol section), and waking the second thread for each of them several times a sub-step
/// doubled the coupled run's system time (3.7 against 1.7 s for 1 ms of the harness scene).
/// The result does not depend on the threads either way.
pub const SERIAL_SUBSTEPS_BELOW: usize = 1024;

/// Counters of the coupled cytosol.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CytosolCounters {
    /// Sub-steps taken.
    pub substeps: u64,
    /// Sub-steps of the last coupled step.
    pub substeps_per_step: usize,
    /// Bounce-backs on the membrane.
    pub collisions: u64,
    /// Inside tests run (particles × checks).
    pub inside_tests: u64,
}

/// The dynamic state of a [`CoupledCytosol`] (model units): positions, velocities, the
/// reaction on the markers over the last step, the counters. Its random streams are
/// counter-based (seed, step), so nothing else is needed to continue bit for bit.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CytosolSnapshot {
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    reaction: Vec<Vec3>,
    counters: CytosolCounters,
}

/// The cytosol particles of a coupled membrane (model units).
#[derive(Clone)]
pub struct CoupledCytosol {
    /// DPD parameters (the particle mass already the coupled one).
    pub params: CytosolParams,
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    /// The cytosol's force on every marker over the last coupled step (model units).
    reaction: Vec<Vec3>,
    lambda: f64,
    seed: u64,
    /// Run counters.
    pub counters: CytosolCounters,
    /// The one-thread pool of a small cytosol ([`SERIAL_SUBSTEPS_BELOW`]); `None`: the caller's.
    serial: Option<std::sync::Arc<rayon::ThreadPool>>,
}

impl CoupledCytosol {
    /// The cytosol `cy` placed inside the rest mesh of `model` (Maxwell velocities at k_BT
    /// for `cy`'s particle mass, no net momentum), the Verlet parameter λ of the model.
    pub fn new(model: &CellModel, cy: CytosolParams) -> Result<Self, ModelError> {
        let (x, v) = initial_cytosol(model, &cy)?;
        let nv = model.mesh.vertices.len();
        // Without a thread of its own (the system refused one) it runs on the caller's pool:
        // the same result, only slower.
        let serial = (x.len() < SERIAL_SUBSTEPS_BELOW).then(|| rayon::ThreadPoolBuilder::new().num_threads(1).build().ok().map(std::sync::Arc::new)).flatten();
        Ok(CoupledCytosol { params: cy, x, v, reaction: vec![Vec3::zeros(); nv], lambda: model.lambda, seed: model.seed, counters: Default::default(), serial })
    }

    /// The particles' dynamic state: what a checkpoint keeps ([`CytosolSnapshot`]).
    pub fn snapshot(&self) -> CytosolSnapshot {
        CytosolSnapshot { x: self.x.clone(), v: self.v.clone(), reaction: self.reaction.clone(), counters: self.counters }
    }

    /// Puts back a [`Self::snapshot`] of a cytosol of the same scene; an error names the
    /// count that differs.
    pub fn restore(&mut self, s: CytosolSnapshot) -> Result<(), String> {
        if s.x.len() != self.x.len() || s.v.len() != s.x.len() || s.reaction.len() != self.reaction.len() {
            return Err(format!(
                "the checkpoint's cytosol has {} particles and {} reaction entries, the scene's {} and {}",
                s.x.len(),
                s.reaction.len(),
                self.x.len(),
                self.reaction.len()
            ));
        }
        (self.x, self.v, self.reaction, self.counters) = (s.x, s.v, s.reaction, s.counters);
        Ok(())
    }

    /// Particle positions (model units).
    pub fn positions(&self) -> &[Vec3] {
        &self.x
    }

    /// Particle velocities (model units).
    pub fn velocities(&self) -> &[Vec3] {
        &self.v
    }

    /// The cytosol's force on every membrane vertex over the last coupled step (model units).
    pub fn reaction(&self) -> &[Vec3] {
        &self.reaction
    }

    /// Total momentum Σ m v (model units).
    pub fn momentum(&self) -> Vec3 {
        self.v.iter().sum::<Vec3>() * self.params.dpd.mass
    }

    /// Angular momentum Σ m (x − o) × v about `o` (model units).
    pub fn angular_momentum(&self, o: &Vec3) -> Vec3 {
        self.x.iter().zip(&self.v).map(|(x, v)| (x - o).cross(v)).sum::<Vec3>() * self.params.dpd.mass
    }

    /// The largest sub-step (model units): [`SUBSTEP_SAFETY`] × 2m/γ_eff.
    pub fn substep_limit(&self) -> f64 {
        SUBSTEP_SAFETY * self.params.friction_step_limit()
    }

    /// Sub-steps needed for a coupled step `dt` (model units).
    pub fn substeps_for(&self, dt: f64) -> usize {
        (dt / self.substep_limit()).ceil().max(1.0) as usize
    }

    /// DPD forces on the particles and on the membrane vertices at particle state (x, v)
    /// and membrane state (xm, vm); random samples of sub-step `key_step`, width `h`.
    fn forces(&self, x: &[Vec3], v: &[Vec3], xm: &[Vec3], vm: &[Vec3], key_step: u64, h: f64) -> (Vec<Vec3>, Vec<Vec3>) {
        let rc = self.params.dpd.rc;
        let space = Space::enclosing(x, xm, rc);
        let mut fc = vec![Vec3::zeros(); x.len()];
        let mut fm = vec![Vec3::zeros(); xm.len()];
        dpd::add_pair_forces(&self.params.dpd, x, v, &mut fc, &space, self.seed, key_step, h);
        dpd::add_cross_forces(&self.params.membrane_dpd, x, v, &mut fc, xm, vm, &mut fm, &space, self.seed, key_step, h, x.len());
        (fc, fm)
    }

    /// Advances the particles over the coupled step `dt` (model units) while the markers
    /// move from `xm_old` with the constant velocity `vm`, and sets the reaction
    /// (module docs). `step` is the coupled step's index (for the messages). On `Err` the
    /// state is not a valid step; the caller keeps its copy.
    pub fn advance(&mut self, xm_old: &[Vec3], vm: &[Vec3], dt: f64, triangles: &[[usize; 3]], step: u64) -> Result<(), Instability> {
        let pool = self.serial.clone();
        on_own_thread(pool.as_deref(), || self.substeps(xm_old, vm, dt, triangles, step))
    }

    /// The sub-steps of [`Self::advance`], on the current thread pool.
    fn substeps(&mut self, xm_old: &[Vec3], vm: &[Vec3], dt: f64, triangles: &[[usize; 3]], step: u64) -> Result<(), Instability> {
        let n_sub = self.substeps_for(dt);
        let h = dt / n_sub as f64;
        let m = self.params.dpd.mass;
        let nv = xm_old.len();
        let at = |t: f64| -> Vec<Vec3> { xm_old.iter().zip(vm).map(|(x, v)| x + v * t).collect() };
        let mut impulses = vec![Vec3::zeros(); nv];
        let mut exchanged = vec![Vec3::zeros(); nv];
        let mut xm = xm_old.to_vec();
        // One triangle grid for the whole step (the markers' straight paths): every
        // sub-step's search gives what its own grid would.
        let grid = containment::TriangleGrid::swept(xm_old, &at(n_sub as f64 * h), triangles);
        let (mut f, mut fm) = self.forces(&self.x, &self.v, &xm, vm, self.counters.substeps, h);
        for k in 0..n_sub {
            let xm_next = at((k + 1) as f64 * h);
            let mut x_new: Vec<Vec3> = self.x.iter().zip(&self.v).zip(&f).map(|((x, v), f)| x + v * h + f * (0.5 * h * h / m)).collect();
            let wall = Wall::Prescribed { impulses: &mut impulses };
            let stats = containment::bounce_back_on_grid(&grid, &self.x, &mut x_new, &mut self.v, m, &xm, &xm_next, wall, triangles, h);
            self.counters.collisions += stats.collisions as u64;
            let v_pred: Vec<Vec3> = self.v.iter().zip(&f).map(|(v, f)| v + f * (self.lambda * h / m)).collect();
            self.counters.substeps += 1;
            let (f_new, fm_new) = self.forces(&x_new, &v_pred, &xm_next, vm, self.counters.substeps, h);
            for ((v, a), b) in self.v.iter_mut().zip(&f).zip(&f_new) {
                *v += (a + b) * (0.5 * h / m);
            }
            for ((e, a), b) in exchanged.iter_mut().zip(&fm).zip(&fm_new) {
                *e += (a + b) * (0.5 * h);
            }
            self.x = x_new;
            f = f_new;
            fm = fm_new;
            xm = xm_next;
        }
        self.counters.substeps_per_step = n_sub;
        for (r, (e, j)) in self.reaction.iter_mut().zip(exchanged.iter().zip(&impulses)) {
            *r = (e + j) / dt;
        }
        for (quantity, values) in [("cytosol position", &self.x), ("cytosol velocity", &self.v), ("cytosol reaction", &self.reaction)] {
            if let Some(index) = values.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
                return Err(Instability::NonFinite { quantity, index, step });
            }
        }
        Ok(())
    }

    /// Γ_j = Σ_p γ_w ω_D(r_pj) ê êᵀ for every membrane vertex at `xm`: the linear
    /// response of the cytosol's dissipative force on vertex j to the vertex's velocity,
    /// the stiff part of the reaction that the coupled step treats implicitly.
    pub fn friction_blocks(&self, xm: &[Vec3]) -> Vec<nalgebra::Matrix3<f64>> {
        on_own_thread(self.serial.as_deref(), || self.friction_blocks_here(xm))
    }

    /// [`Self::friction_blocks`] on the current thread pool.
    fn friction_blocks_here(&self, xm: &[Vec3]) -> Vec<nalgebra::Matrix3<f64>> {
        use rayon::prelude::*;
        let p = &self.params.membrane_dpd;
        let rc2 = p.rc * p.rc;
        let particles = dpd::CellList::new(&self.x, &Space::enclosing(&self.x, xm, p.rc), p.rc);
        xm.par_iter()
            .map_init(Vec::new, |near, xj| {
                // The particles within r_c, summed in index order (as a scan of all of them would).
                near.clear();
                particles.for_each_candidate(xj, |i| {
                    let d = xj - self.x[i];
                    let r2 = d.norm_squared();
                    if r2 < rc2 && r2 > 0.0 {
                        near.push((i, d, r2));
                    }
                });
                near.sort_unstable_by_key(|n| n.0);
                let mut g = nalgebra::Matrix3::zeros();
                for &(_, d, r2) in near.iter() {
                    let r = r2.sqrt();
                    let e = d / r;
                    g += e * e.transpose() * (p.gamma * (1.0 - r / p.rc).powf(2.0 * p.k));
                }
                g
            })
            .collect()
    }

    /// Fails with [`Instability::EscapedParticles`] if a particle is outside the membrane
    /// `xm` (ray-parity test of every particle).
    pub fn check_contained(&mut self, xm: &[Vec3], triangles: &[[usize; 3]], step: u64) -> Result<(), Instability> {
        let outside = containment::outside_indices(&self.x, xm, triangles);
        self.counters.inside_tests += self.x.len() as u64;
        match outside.first() {
            Some(&first) => Err(Instability::EscapedParticles { count: outside.len(), first, step }),
            None => Ok(()),
        }
    }

    /// Kinetic temperature of the particles about their mean velocity (model energy units).
    pub fn temperature(&self) -> f64 {
        dpd::kinetic_temperature(&self.v, self.params.dpd.mass)
    }
}

/// Runs `f` on `pool` (a small cytosol's own thread, [`SERIAL_SUBSTEPS_BELOW`]), or on the
/// caller's pool without one.
fn on_own_thread<R: Send>(pool: Option<&rayon::ThreadPool>, f: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(pool) => pool.install(f),
        None => f(),
    }
}
