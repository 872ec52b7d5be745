//! The membrane as the cell side of an immersed-boundary coupling (transport-agnostic):
//! massless markers that carry the membrane forces to the fluid and move with the
//! velocity the fluid interpolates back, x ← x + Δt V (or the plasma's BDF2,
//! [`CoupledMembrane::set_marker_scheme`]). Everything that crosses this
//! interface is SI (m, N, m/s, s); the conversion to the model units of [`CellModel`] is
//! made here, once.
//!
//! What the membrane force contains: every conservative term of the cell solver (WLC–POW,
//! bending, global and local area, volume, bilayer contact) and, once
//! [`CoupledMembrane::enable_membrane_viscosity`] is called, the membrane viscosity's
//! dissipative pair force F^D(V) = −K V (PHYSICS §3, K symmetric positive semi-definite
//! over the edges) in its **central** form, F^D_ij = −γ^C (v_ij·ê)ê with γ^C = 4η_m/√3
//! (the same η_m = √3γ^T + √3γ^C/4 with γ^T = 0). The stand-alone solver's γ^T part (the
//! paper's γ^C = γ^T/3) pairs with the thermal noise, which the coupled membrane does not
//! have, and it resists a rigid rotation (v_ij = ω × x_ij), which in an IB coupling puts a
//! spurious torque into the plasma and brakes tank-treading; the central form is
//! invariant under rigid motions. Measured: the slipper's rim fold came at 22.9 ms with
//! γ^T, 26.4 ms without (docs/coupling.md). With [`CoupledMembrane::enable_thermal_noise`]
//! the random force paired with that central friction, F^R_ij = √(2k_BT γ^C/Δt) ξ_ij ê_ij
//! (PHYSICS §3 with γ^T = 0), is added to the force the markers carry. The split step lags
//! −K Vⁿ⁻¹, which is right for smooth motion and wrong for a white random velocity, and a
//! cell at rest heats; with the exchanges iterated ("Implicit through the plasma" below)
//! it does not (docs/coupling.md, "Thermal noise"; the swelling the split also caused is
//! gone since the local correction carries no volume flux). A model with a DPD
//! cytosol gets a [`cytosol::CoupledCytosol`], sub-stepped inside the moving markers; its
//! reaction on the membrane is part of the force the markers carry.
//!
//! # Membrane viscosity, semi-implicit
//! Explicitly (the force of the last velocities, spread with the elastic force) the term is
//! unstable: the pair coefficient times a marker's IB mobility, γ m ≈ 1.3 per edge and ≈ 9
//! over a vertex's edges at h = 0.4 µm, is ≫ 1. The exact implicit step, V = M (F_el −
//! K V) with M the spread–solve–interpolate mobility, would need one fluid solve per
//! iteration. Instead the mobility is split, M = m I + (M − m I), with the local part m
//! implicit and the rest lagged: the fluid spreads F_el − K Vⁿ⁻¹ and returns U; the
//! markers then move with V solving (I + m K) V = U + m K Vⁿ⁻¹ (a small SPD system on the
//! mesh, by the workspace's one conjugate-gradient solver, [`krylov`]). At a steady state V = U, the velocity of the fluid that
//! felt the whole viscous force; in between, the local part relaxes the fastest relative
//! modes at the rate m K, which is what the membrane viscosity does at the mesh scale (its
//! Boussinesq number there is η_m/(μ Δs) ≈ 46). m is the Stokes mobility of a sphere of
//! the grid spacing, 1/(6πμh), above a kernel's self-mobility: the split's analogue of
//! taking ν_ref ≥ max ν (over-damping the local part is the stable side).
//!
//! # Two levels (`coupling.viscous_patches`, experimental)
//! The split is stable for a mode when (M_k − 2m) K_k < 1. The cell-scale shape modes have a
//! plasma mobility M_k far above the local m and M_k K_k ≈ Bq ≈ 5: they are outside the
//! bound, held only by the plasma's inertia, and thermal noise heats them
//! (docs/notes/2026-12-23-coupled-noise-both.md). With
//! [`CoupledMembrane::enable_coarse_mobility`] the implicit part is M_a = m I + B W Bᵀ, the
//! local mobility plus an approximate plasma mobility of patches of vertices
//! ([`coarse_mobility`]): (I + M_a K) V = U + M_a K Vⁿ⁻¹, solved as the SPD system
//! (M_a⁻¹ + K) V = M_a⁻¹ U + K Vⁿ⁻¹ by CG preconditioned with M_a. The steady state is still
//! V = U. With M_a equal to the plasma's mobility this is the exact implicit step, and a
//! membrane under a known Rotne–Prager mobility then samples equilibrium with both noises
//! (`coupling/tests/point_mobility_noise.rs`); the patch approximation of M_a runs hot
//! (docs/notes/2026-12-23-two-level-viscosity.md). Not with a DPD cytosol.
//!
//! # Implicit through the plasma (`coupling.viscous_exchanges`)
//! The exact implicit step V = M (F_el − K V) needs the plasma's own one-step mobility M,
//! which only a fluid step applies. With [`CoupledMembrane::set_viscous_exchanges`] a step
//! iterates the exchange: the plasma answers the force F_el − K V^j with U^j (correcting
//! its step for the change of the force at each further attempt); the local solve gives V^{j+1} from U^j and the
//! lag V^j ([`CoupledMembrane::viscous_trial`]); the next lag is the Anderson mixture of the
//! iterates ([`krylov::anderson`], [`ANDERSON_DEPTH`]), until ‖V^{j+1} − V^j‖/‖V^{j+1}‖ is
//! below the tolerance or the step has made its exchanges. At the fixed point V = U(F_el −
//! K V): the membrane viscosity is implicit through the plasma for every mode, the
//! cell-scale ones included, which the split's m cannot be. One exchange is the split. The
//! plain iteration's error factor is −(M_k − m)K_k/(1 + m K_k) per mode: modes that the
//! kernel hides from the plasma (M_k ≈ 0) converge slowly (factor m K_k/(1 + m K_k), up to
//! ≈ 0.98), which Anderson's history shortens; the steps that run out of exchanges are
//! counted ([`ExchangeStats`]). The cost is one fluid step for the first exchange and a
//! correction of it (about half a step) for each further one.
//!
//! # The local correction carries no volume flux
//! The correction V − U of the local solve (membrane viscosity and the cytosol's friction)
//! stands for internal forces of the cell that, in the exact IB step, would move the
//! markers through the incompressible plasma, so it could not change the enclosed volume.
//! The local mobility m short-circuits the plasma and is not divergence-free, so each step
//! removes from V − U its component along ∂V/∂x (the minimal change that makes
//! Σ ∂V/∂x_i · (V_i − U_i) = 0): the volume then changes only with the plasma's
//! velocity. With smooth flows the removed part is second order; with the plasma's
//! thermal fluctuations it is what keeps the volume: a cell at rest with
//! `coupling.thermal_noise = "fluid"` swelled by +0.38 %/ms without it (Nv = 500,
//! h = 0.5 µm; linear in the temperature, so a drift of second order in the noise: the
//! correction's dampers act along edges that the last random step turned), and by
//! +2.8e-3 %/ms with the membrane viscosity off (docs/notes/2026-12-18-thermal-noise.md).

use crate::forces::area_volume::volume_gradients;
use crate::forces::viscosity::{FrozenDissipation, MembraneViscosity};
use crate::geometry::{area_and_volume, centroid, Vec3};
use crate::model::{CellModel, ModelError};
use crate::solver::{CellSolver, CellState, Counters, Instability};
pub use scene::MarkerScheme;

pub mod coarse_mobility;
pub mod cytosol;
use coarse_mobility::CoarseMobility;
use cytosol::{CoupledCytosol, CytosolSnapshot};

/// Everything of a [`CoupledMembrane`] that changes during a run (model units): the
/// solver's state and counters, Vⁿ⁻¹ of the semi-implicit local step and its largest
/// iteration count, the volume projection's tally, the cytosol. The rest (mesh, model,
/// mobilities, which terms are on) is derived from the scene again, so a membrane built
/// from the same scene and given this snapshot continues bit for bit
/// ([`CoupledMembrane::restore`]). The random forces are counter-based (seed, step), so
/// the step counter is their whole state.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MembraneSnapshot {
    state: CellState,
    counters: Counters,
    viscous_velocity: Option<Vec<Vec3>>,
    max_viscous_iterations: usize,
    volume_corrected: (f64, f64),
    cytosol: Option<CytosolSnapshot>,
    /// What the iterated exchanges took (a checkpoint of an older code is refused by its
    /// code identity, not read with this field missing).
    exchange_stats: ExchangeStats,
    /// Xⁿ⁻¹ of the BDF2 markers ([`CoupledMembrane::set_marker_scheme`]).
    previous_x: Option<Vec<Vec3>>,
}

impl MembraneSnapshot {
    /// The coupled step the snapshot was taken after.
    pub fn step(&self) -> u64 {
        self.state.step
    }
}

/// 2x − p, the linear extrapolation one step on from p (the step before) through x.
fn extrapolate(x: &[Vec3], p: &[Vec3]) -> Vec<Vec3> {
    x.iter().zip(p).map(|(x, p)| 2.0 * x - p).collect()
}

/// Moves the vertices `x` of the closed surface `triangles` along the volume gradient so
/// that its volume is `v0` to first order; returns the relative change (V0 − V)/V0.
fn project_volume(x: &mut [Vec3], triangles: &[[usize; 3]], v0: f64) -> f64 {
    let (_, v) = area_and_volume(x, triangles);
    let grad = volume_gradient(x, triangles);
    let norm: f64 = grad.iter().map(|g| g.norm_squared()).sum();
    let lambda = (v0 - v) / norm;
    for (xi, g) in x.iter_mut().zip(&grad) {
        *xi += lambda * g;
    }
    (v0 - v) / v0
}

/// ∂V/∂x_i of the enclosed volume at every vertex.
fn volume_gradient(x: &[Vec3], triangles: &[[usize; 3]]) -> Vec<Vec3> {
    let mut grad = vec![Vec3::zeros(); x.len()];
    for t in triangles {
        let g = volume_gradients(&x[t[0]], &x[t[1]], &x[t[2]]);
        for (k, gk) in t.iter().zip(g) {
            grad[*k] += gk;
        }
    }
    grad
}

/// Removes from the local implicit correction `moved − u` its volume flux Σ ∂V/∂x_i · (V_i −
/// U_i), so that the enclosed volume changes only with the plasma's velocity U (module
/// docs, "The local correction carries no volume flux"). With `u` zero it removes the whole
/// flux of `moved`. Any consistent units: the result does not depend on the length unit.
pub fn remove_volume_flux(x: &[Vec3], triangles: &[[usize; 3]], u: &[Vec3], moved: &mut [Vec3]) {
    let grad = volume_gradient(x, triangles);
    let norm: f64 = grad.iter().map(|g| g.norm_squared()).sum();
    let flux: f64 = grad.iter().zip(moved.iter().zip(u)).map(|(g, (m, u))| g.dot(&(m - u))).sum();
    let lambda = flux / norm;
    for (m, g) in moved.iter_mut().zip(&grad) {
        *m -= lambda * g;
    }
}

/// The coupled membrane: a [`CellSolver`] whose vertices are IB markers.
pub struct CoupledMembrane {
    solver: CellSolver,
    /// Where the model frame's origin sits in the fluid box (m).
    origin_m: Vec3,
    viscous: Option<ViscousCoupling>,
    cytosol: Option<CoupledCytosol>,
    /// Whether each step ends with the volume projection ([`Self::enable_volume_projection`]).
    volume_projection: bool,
    /// Σ |ΔV|/V0 and the largest |ΔV|/V0 the projection has removed (accepted steps).
    volume_corrected: (f64, f64),
    /// How many exchanges a step may make for the implicit membrane viscosity.
    exchanges: ViscousExchanges,
    /// What those exchanges took so far.
    exchange_stats: ExchangeStats,
    /// The conservative forces at the last positions [`Self::forces_n`] saw: an iterated
    /// step's exchanges change only the viscous lag, so they reuse them.
    conservative: Option<ConservativeForces>,
    /// How a step moves the markers ([`Self::set_marker_scheme`]).
    marker_scheme: MarkerScheme,
    /// Xⁿ⁻¹ (model units) once a BDF2 step of the model's Δt has been taken from it; `None`
    /// before the first step, after [`Self::set_positions_m`], after a change of Δt
    /// ([`Self::set_step_s`]) and with the Euler markers.
    previous_x: Option<Vec<Vec3>>,
}

/// The conservative membrane forces (model units) and energy (J) at one state, the key:
/// the step, the model's Δt and the positions, compared exactly (a cache hit returns
/// what a recomputation would, bit for bit).
struct ConservativeForces {
    step: u64,
    dt: f64,
    x: Vec<Vec3>,
    f: Vec<Vec3>,
    energy_j: f64,
}

/// The implicit membrane viscosity through the plasma (module docs, "Implicit through the
/// plasma"): a step exchanges with the plasma until the markers' velocity changes by less
/// than `tolerance` (relative), at most `max` times. `max` = 1 is the semi-implicit split.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViscousExchanges {
    /// The most exchanges a step makes (≥ 1).
    pub max: u32,
    /// The relative change ‖V^{j+1} − V^j‖/‖V^{j+1}‖ below which a step's iteration stops.
    pub tolerance: f64,
}

impl Default for ViscousExchanges {
    fn default() -> Self {
        ViscousExchanges { max: 1, tolerance: 0.0 }
    }
}

/// What the iterated exchanges of [`ViscousExchanges`] took over the accepted steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExchangeStats {
    /// Steps counted.
    pub steps: u64,
    /// Exchanges made in those steps.
    pub exchanges: u64,
    /// The most exchanges of one step.
    pub max_in_a_step: u32,
    /// Steps whose last change was above the tolerance (the iteration ran out of exchanges).
    pub unconverged_steps: u64,
    /// The largest last change of a step.
    pub worst_change: f64,
}

/// The semi-implicit local terms (module docs), in model units: the membrane viscosity
/// K relaxed with the local mobility m, the cytosol's friction on the markers Γ with its
/// own m_Γ (smaller: module docs of [`cytosol`]); V solves (I + A) V = U + A Vⁿ⁻¹ with
/// A = m K + m_Γ Γ.
struct ViscousCoupling {
    /// The dissipative pair term (noise off); `None` with the cytosol's friction alone.
    term: Option<MembraneViscosity>,
    /// Γ_j = Σ_p γ_w ω_D(r_pj) ê êᵀ, the cytosol's friction on each marker at the step's
    /// start (empty without a cytosol).
    friction: Vec<nalgebra::Matrix3<f64>>,
    /// The local mobility m of the membrane viscosity (model units).
    mobility: f64,
    /// The local mobility m_Γ of the cytosol's friction (model units).
    friction_mobility: f64,
    /// Vⁿ⁻¹, the markers' last velocity (model units).
    velocity: Vec<Vec3>,
    /// The lagged velocity of the current step's next exchange when the step iterates the
    /// exchange ([`CoupledMembrane::viscous_trial`]): V^j of the step's fixed-point
    /// iteration, used instead of Vⁿ⁻¹ by the viscous force and the local solve; cleared
    /// when the step ends, accepted or refused (Vⁿ⁻¹ stays the last good state's).
    trial_lag: Option<Vec<Vec3>>,
    /// The last [`CoupledMembrane::viscous_trial`]: the plasma velocity U it was given (model
    /// units) and the V it solved, which [`CoupledMembrane::advance`] reuses when given the
    /// same U (the converged iteration's last solve is the step's).
    trial: Option<(Vec<Vec3>, Vec<Vec3>)>,
    /// The Anderson history of the step's iteration ([`ANDERSON_DEPTH`]).
    anderson: krylov::anderson::Anderson<Vec<Vec3>>,
    /// The CG workspace of the velocity solve.
    cg: krylov::ConjugateGradient<Vec<Vec3>>,
    /// Largest CG iteration count so far.
    max_iterations: usize,
    /// The coarse level of the two-level step (module docs, "Two levels"), if enabled:
    /// the membrane viscosity relaxed with M_a = m I + B W Bᵀ instead of m I.
    coarse: Option<CoarseMobility>,
}

/// Coupled steps between two containment checks of the cytosol (every particle against
/// the membrane, ≈ 1 ms at Nv = 1000 and 300 particles).
pub const CYTOSOL_CHECK_EVERY: u64 = 20;

/// Relative residual of the membrane-viscosity velocity solve. 1e-9 would need about 30 %
/// fewer iterations (92 → 67 on the I4 pilot) but leaves the split's fixed point V = U only
/// to ≈ 2e-8, which its test (cell-proc/tests/cell/coupled.rs) resolves to 1e-9.
const VISCOUS_TOLERANCE: f64 = 1e-12;
/// Differences the Anderson acceleration of a step's iterated exchanges keeps (module docs,
/// "Implicit through the plasma"): the whole history at the exchange counts used. Against a
/// point plasma of 20 × the local mobility (`cell-proc/tests/cell/coupled.rs`) depth 5 and 10
/// stagnate, 20 converges to 1e-9 in 69 exchanges.
pub const ANDERSON_DEPTH: usize = 20;

/// Iteration limit of that solve (its condition number is about 1 + 2 m K_max ≈ 20).
const VISCOUS_MAX_ITERATIONS: usize = 500;

/// The operator of the velocity solve, `V ↦ (I + A) V`, at the step's marker positions.
struct ViscousOperator<'a> {
    term: Option<FrozenDissipation<'a>>,
    friction: &'a [nalgebra::Matrix3<f64>],
    mobility: f64,
    friction_mobility: f64,
}

/// out = scale · K v = −scale · F^D(v), the membrane viscosity's dissipative force (noise
/// off) at the solve's positions.
fn scaled_k(term: &FrozenDissipation, v: &[Vec3], out: &mut [Vec3], scale: f64) {
    out.iter_mut().for_each(|o| *o = Vec3::zeros());
    term.add_forces(v, out);
    out.iter_mut().for_each(|o| *o *= -scale);
}

impl ViscousOperator<'_> {
    /// out = A v = m K v + m_Γ Γ v (K v = −F^D(v)).
    fn apply_a(&self, v: &[Vec3], out: &mut [Vec3]) {
        match &self.term {
            Some(term) => scaled_k(term, v, out, self.mobility),
            None => out.iter_mut().for_each(|o| *o = Vec3::zeros()),
        }
        for ((o, g), v) in out.iter_mut().zip(self.friction).zip(v) {
            *o += g * v * self.friction_mobility;
        }
    }
}

impl krylov::LinearOperator<Vec<Vec3>> for ViscousOperator<'_> {
    fn apply(&mut self, v: &Vec<Vec3>, out: &mut Vec<Vec3>) {
        self.apply_a(v, out);
        for (o, v) in out.iter_mut().zip(v) {
            *o += v;
        }
    }
}

/// The two-level operator `V ↦ (M_a⁻¹ + K) V` (SPD), preconditioned by M_a.
struct TwoLevelOperator<'a> {
    term: FrozenDissipation<'a>,
    coarse: &'a CoarseMobility,
    /// M_a⁻¹ v of the current application (reused across CG iterations).
    inverse: Vec<Vec3>,
}

impl krylov::LinearOperator<Vec<Vec3>> for TwoLevelOperator<'_> {
    fn apply(&mut self, v: &Vec<Vec3>, out: &mut Vec<Vec3>) {
        scaled_k(&self.term, v, out, 1.0);
        self.coarse.apply_inverse(v, &mut self.inverse);
        out.iter_mut().zip(&self.inverse).for_each(|(o, i)| *o += i);
    }
}

/// z = M_a r.
struct TwoLevelPreconditioner<'a>(&'a CoarseMobility);

impl krylov::Preconditioner<Vec<Vec3>> for TwoLevelPreconditioner<'_> {
    fn precondition(&mut self, r: &Vec<Vec3>, z: &mut Vec<Vec3>) {
        self.0.apply(r, z);
    }
}

impl ViscousCoupling {
    /// The lag of the step's next force and local solve: V^j of an iterated step, else
    /// Vⁿ⁻¹ (a function of the two fields, so that a caller may borrow the others).
    fn lag_of<'a>(trial_lag: &'a Option<Vec<Vec3>>, velocity: &'a Vec<Vec3>) -> &'a Vec<Vec3> {
        trial_lag.as_ref().unwrap_or(velocity)
    }

    /// The local solve of a step (module docs): the cytosol's friction at `x` (if any),
    /// V of (I + A) V = U + A V_lag, and V − U without volume flux.
    fn relax(&mut self, x: &[Vec3], triangles: &[[usize; 3]], u: &[Vec3], step: u64, cytosol: Option<&CoupledCytosol>) -> Result<Vec<Vec3>, Instability> {
        if let Some(cy) = cytosol {
            self.friction = cy.friction_blocks(x);
        }
        let mut moved = self.solve(x, u, step)?;
        remove_volume_flux(x, triangles, u, &mut moved);
        Ok(moved)
    }

    /// Forgets the step's iteration: its lag, its last trial and the Anderson history.
    fn end_iteration(&mut self) {
        self.trial_lag = None;
        self.trial = None;
        self.anderson.reset();
    }

    /// The two-level step (module docs, "Two levels"): (I + M_a K) V = U + M_a K Vⁿ⁻¹,
    /// solved as (M_a⁻¹ + K) V = M_a⁻¹ U + K Vⁿ⁻¹ by CG preconditioned with M_a, from
    /// Vⁿ⁻¹; stops at a relative residual [`VISCOUS_TOLERANCE`] of that right-hand side.
    fn solve_two_level(&mut self, x: &[Vec3], u: &[Vec3], step: u64) -> Result<Vec<Vec3>, Instability> {
        let (Some(term), Some(coarse)) = (self.term.as_ref(), self.coarse.as_mut()) else { unreachable!("two-level step without its terms") };
        if !coarse.refresh(x) {
            return Err(Instability::ViscousSolve { residual: f64::NAN, iterations: 0, step });
        }
        let coarse = &*coarse;
        let n = u.len();
        let mut op = TwoLevelOperator { term: term.frozen_at(x), coarse, inverse: vec![Vec3::zeros(); n] };
        let mut inv_u = vec![Vec3::zeros(); n];
        coarse.apply_inverse(u, &mut inv_u);
        let lag = Self::lag_of(&self.trial_lag, &self.velocity);
        let mut k_prev = vec![Vec3::zeros(); n];
        scaled_k(&op.term, lag, &mut k_prev, 1.0);
        let b_norm = inv_u.iter().zip(&k_prev).map(|(a, b)| (a + b).norm_squared()).sum::<f64>().sqrt();
        // From Vⁿ⁻¹ the residual is M_a⁻¹ (U − Vⁿ⁻¹).
        let diff: Vec<Vec3> = u.iter().zip(lag).map(|(u, v)| u - v).collect();
        coarse.apply_inverse(&diff, self.cg.residual_mut());
        let mut v = lag.clone();
        let options = krylov::CgOptions { tolerance: VISCOUS_TOLERANCE, max_iterations: VISCOUS_MAX_ITERATIONS };
        match self.cg.solve(&mut op, &mut TwoLevelPreconditioner(coarse), &mut v, b_norm, &options) {
            Ok(stats) => {
                self.max_iterations = self.max_iterations.max(stats.iterations);
                Ok(v)
            }
            Err(e) => Err(Instability::ViscousSolve { residual: e.relative_residual(), iterations: e.iterations(), step }),
        }
    }

    /// Solves (I + A) V = U + A Vⁿ⁻¹ for V by CG ([`krylov`]) from Vⁿ⁻¹; stops at a
    /// relative residual [`VISCOUS_TOLERANCE`] of ‖U + A Vⁿ⁻¹‖.
    fn solve(&mut self, x: &[Vec3], u: &[Vec3], step: u64) -> Result<Vec<Vec3>, Instability> {
        if self.coarse.is_some() {
            return self.solve_two_level(x, u, step);
        }
        let mut op = ViscousOperator {
            term: self.term.as_ref().map(|t| t.frozen_at(x)),
            friction: &self.friction,
            mobility: self.mobility,
            friction_mobility: self.friction_mobility,
        };
        let cg = &mut self.cg;
        let lag = Self::lag_of(&self.trial_lag, &self.velocity);
        // b = U + A Vⁿ⁻¹ (A Vⁿ⁻¹ in the residual's storage first); from the initial guess
        // Vⁿ⁻¹ the residual b − (I + A) Vⁿ⁻¹ is exactly U − Vⁿ⁻¹.
        let r = cg.residual_mut();
        op.apply_a(lag, r);
        let b_norm = u.iter().zip(r.iter()).map(|(u, k)| (u + k).norm_squared()).sum::<f64>().sqrt();
        for ((r, u), v) in r.iter_mut().zip(u).zip(lag) {
            *r = u - v;
        }
        let mut v = lag.clone();
        let options = krylov::CgOptions { tolerance: VISCOUS_TOLERANCE, max_iterations: VISCOUS_MAX_ITERATIONS };
        match cg.solve(&mut op, &mut krylov::Identity, &mut v, b_norm, &options) {
            Ok(stats) => {
                self.max_iterations = self.max_iterations.max(stats.iterations);
                Ok(v)
            }
            Err(e) => Err(Instability::ViscousSolve { residual: e.relative_residual(), iterations: e.iterations(), step }),
        }
    }
}

/// Shape measures of the membrane, SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MembraneSummary {
    /// Centroid of the vertices (m).
    pub centroid_m: [f64; 3],
    /// (A − A0)/A0.
    pub area_rel_err: f64,
    /// (V − V0)/V0.
    pub volume_rel_err: f64,
}

impl CoupledMembrane {
    /// The membrane of `model`, its centroid placed at `centre_m` in the fluid box, with
    /// the model's cytosol (if any) as a [`CoupledCytosol`] of the model's particle mass —
    /// give it the coupled mass first ([`crate::model::CytosolParams::with_particle_mass`],
    /// [`cytosol`] module docs: the Fedosov unit of mass is 10⁷ times too heavy). Particle
    /// containment is checked every [`CYTOSOL_CHECK_EVERY`] steps.
    pub fn new(model: CellModel, centre_m: [f64; 3], max_volume_drift: f64) -> Result<Self, ModelError> {
        let mut model = model;
        let cy = model.cytosol.take();
        let length = model.units.length_m;
        let c = centroid(&model.mesh.vertices);
        let cytosol = cy.map(|cy| CoupledCytosol::new(&model, cy)).transpose()?;
        let mut solver = CellSolver::new(model, 1, max_volume_drift)?;
        solver.disable_membrane_noise();
        let origin_m = Vec3::from(centre_m) - c * length;
        Ok(CoupledMembrane {
            solver,
            origin_m,
            viscous: None,
            cytosol,
            volume_projection: false,
            volume_corrected: (0.0, 0.0),
            exchanges: ViscousExchanges::default(),
            exchange_stats: ExchangeStats::default(),
            conservative: None,
            marker_scheme: MarkerScheme::Euler,
            previous_x: None,
        })
    }

    /// Sets the coupled step (s) the membrane's time-dependent terms use (the membrane
    /// random force, when thermal noise is on): the coupling plan's Δt.
    /// A change of Δt makes the next step of the BDF2 markers Euler again.
    pub fn set_step_s(&mut self, dt_s: f64) {
        let dt = dt_s / self.solver.model.units.time_s;
        if dt != self.solver.model.dt {
            self.previous_x = None;
        }
        self.solver.model.dt = dt;
    }

    /// The membrane's dynamic state ([`MembraneSnapshot`]).
    pub fn snapshot(&self) -> MembraneSnapshot {
        MembraneSnapshot {
            state: self.solver.state.clone(),
            counters: self.solver.counters.clone(),
            viscous_velocity: self.viscous.as_ref().map(|vc| vc.velocity.clone()),
            max_viscous_iterations: self.max_viscous_iterations(),
            volume_corrected: self.volume_corrected,
            cytosol: self.cytosol.as_ref().map(|c| c.snapshot()),
            exchange_stats: self.exchange_stats,
            previous_x: self.previous_x.clone(),
        }
    }

    /// Puts back a [`Self::snapshot`] taken of a membrane built from the same scene. An
    /// error names what does not match (vertex or particle counts, a local implicit step or
    /// a cytosol on one side only) and leaves the membrane as it was.
    pub fn restore(&mut self, s: MembraneSnapshot) -> Result<(), String> {
        let here = &self.solver.state;
        if s.state.n_membrane != here.n_membrane || s.state.x.len() != here.x.len() || s.state.v.len() != here.v.len() {
            return Err(format!(
                "the checkpoint's membrane has {} vertices ({} particles), the scene's {} ({})",
                s.state.n_membrane,
                s.state.x.len(),
                here.n_membrane,
                here.x.len()
            ));
        }
        let has = |b: bool| if b { "has" } else { "has no" };
        if s.viscous_velocity.is_some() != self.viscous.is_some() {
            return Err(format!("the checkpoint {} local implicit step, the scene {}", has(s.viscous_velocity.is_some()), has(self.viscous.is_some())));
        }
        if s.cytosol.is_some() != self.cytosol.is_some() {
            return Err(format!("the checkpoint {} cytosol, the scene {}", has(s.cytosol.is_some()), has(self.cytosol.is_some())));
        }
        if s.previous_x.is_some() && self.marker_scheme != MarkerScheme::Bdf2 {
            return Err("the checkpoint has BDF2 markers, the scene coupling.marker_scheme = \"euler\"".into());
        }
        if s.previous_x.is_none() && s.state.step > 0 && self.marker_scheme == MarkerScheme::Bdf2 {
            return Err(format!("the checkpoint (step {}) has Euler markers, the scene coupling.marker_scheme = \"bdf2\"", s.state.step));
        }
        if s.previous_x.as_ref().is_some_and(|p| p.len() != self.marker_count()) {
            return Err(format!(
                "the checkpoint's previous positions have {} entries, the scene {} markers",
                s.previous_x.as_ref().map_or(0, Vec::len),
                self.marker_count()
            ));
        }
        if let (Some(v), Some(_)) = (&s.viscous_velocity, &self.viscous) {
            if v.len() != self.marker_count() {
                return Err(format!("the checkpoint's viscous velocity has {} entries, the scene {} markers", v.len(), self.marker_count()));
            }
        }
        if let (Some(cs), Some(cy)) = (s.cytosol, self.cytosol.as_mut()) {
            cy.restore(cs)?;
        }
        if let (Some(v), Some(vc)) = (s.viscous_velocity, self.viscous.as_mut()) {
            vc.velocity = v;
            vc.end_iteration();
            vc.max_iterations = s.max_viscous_iterations;
        }
        self.solver.state = s.state;
        self.solver.counters = s.counters;
        self.volume_corrected = s.volume_corrected;
        self.exchange_stats = s.exchange_stats;
        self.previous_x = s.previous_x;
        self.conservative = None;
        Ok(())
    }

    /// The DPD cytosol, if the membrane has one.
    pub fn cytosol(&self) -> Option<&CoupledCytosol> {
        self.cytosol.as_ref()
    }

    /// Cytosol positions (m); empty without a cytosol.
    pub fn cytosol_positions_m(&self) -> Vec<[f64; 3]> {
        let l = self.solver.model.units.length_m;
        self.cytosol.iter().flat_map(|c| c.positions().iter().map(|x| (x * l + self.origin_m).into())).collect()
    }

    /// Adds the membrane viscosity (the model's η_m, central form) to the coupled force, treated
    /// semi-implicitly with the local mobility `mobility_m_per_n_s` (m/(N s); the module
    /// docs: 1/(6πμh) for a grid spacing h in plasma of viscosity μ). For a membrane
    /// without a cytosol; with one, [`Self::enable_local_implicit`] gives the friction its
    /// own mobility (this mobility would lag the markers and shrink the cell).
    pub fn enable_membrane_viscosity(&mut self, mobility_m_per_n_s: f64) {
        assert!(self.cytosol.is_none(), "a membrane with a cytosol needs enable_local_implicit (the friction's own mobility)");
        self.enable_local_implicit(mobility_m_per_n_s, mobility_m_per_n_s, true);
    }

    /// The semi-implicit local step: the membrane viscosity (if `membrane_viscosity`) with
    /// the local mobility `mobility_m_per_n_s` (m/(N s)), and the cytosol's friction on the
    /// markers (if the membrane has a cytosol) with `friction_mobility_m_per_n_s`. Lagged,
    /// the friction's reaction grows ×3–13 per step; relaxed with the membrane viscosity's
    /// m (8.7× a grid sphere's at Nv = 500) it lags the markers behind the plasma, which
    /// shrinks the cell (docs/coupling.md). Without either term the step has no local
    /// implicit part (V = U).
    pub fn enable_local_implicit(&mut self, mobility_m_per_n_s: f64, friction_mobility_m_per_n_s: f64, membrane_viscosity: bool) {
        let m = &self.solver.model;
        let units = m.units;
        // Central friction only, at the same η_m = √3 γ^C/4 (module docs).
        let term = membrane_viscosity.then(|| MembraneViscosity {
            edges: m.mesh.edges.clone(),
            gamma_t: 0.0,
            gamma_c: 4.0 * m.membrane.eta_m / 3f64.sqrt(),
            kbt: 0.0,
        });
        if term.is_none() && self.cytosol.is_none() {
            self.viscous = None;
            return;
        }
        // m (m/(N s)) to model units: velocity/force.
        let to_model = units.force_n * units.time_s / units.length_m;
        let nv = self.marker_count();
        self.viscous = Some(ViscousCoupling {
            term,
            friction: Vec::new(),
            mobility: mobility_m_per_n_s * to_model,
            friction_mobility: friction_mobility_m_per_n_s * to_model,
            velocity: vec![Vec3::zeros(); nv],
            trial_lag: None,
            trial: None,
            anderson: krylov::anderson::Anderson::new(ANDERSON_DEPTH),
            cg: krylov::ConjugateGradient::new(vec![Vec3::zeros(); nv]),
            max_iterations: 0,
            coarse: None,
        });
    }

    /// Makes the membrane viscosity's implicit step two-level (module docs, "Two
    /// levels"): the local mobility plus the coarse mobility of `patches` patches in a
    /// fluid of viscosity `mu_eff_pa_s` (Pa s; (μ_o + μ_i)/2). Needs the membrane viscosity
    /// on ([`Self::enable_local_implicit`] first) and no cytosol; the error says which.
    pub fn enable_coarse_mobility(&mut self, patches: usize, mu_eff_pa_s: f64) -> Result<(), String> {
        let m = &self.solver.model;
        let (units, rest) = (m.units, &m.mesh.vertices);
        if patches < 2 || patches > rest.len() {
            return Err(format!("{patches} patches for {} vertices; accepted: 2 to the vertex count", rest.len()));
        }
        let Some(local) = self.viscous.as_ref().filter(|vc| vc.term.is_some()).map(|vc| vc.mobility) else {
            return Err("the two-level step needs the membrane viscosity in the coupled force".into());
        };
        // 1/μ in model units: a mobility geometry factor (1/length, model) times this is
        // velocity/force in model units.
        let inverse_viscosity = units.force_n * units.time_s / (units.length_m * units.length_m * mu_eff_pa_s);
        let coarse = CoarseMobility::new(rest, m.membrane.a0, patches, inverse_viscosity, local);
        self.set_coarse_mobility(coarse)
    }

    /// Makes the membrane viscosity's implicit step use the given mobility `coarse` (model
    /// units; e.g. [`CoarseMobility::frozen`]), for checks of the split. The same
    /// conditions as [`Self::enable_coarse_mobility`].
    pub fn set_coarse_mobility(&mut self, coarse: CoarseMobility) -> Result<(), String> {
        if self.cytosol.is_some() {
            return Err("the two-level membrane viscosity is not available with a DPD cytosol (its friction has its own mobility)".into());
        }
        match self.viscous.as_mut().filter(|vc| vc.term.is_some()) {
            Some(vc) => {
                vc.coarse = Some(coarse);
                Ok(())
            }
            None => Err("the two-level step needs the membrane viscosity in the coupled force".into()),
        }
    }

    /// The coarse level of the two-level step, if enabled.
    pub fn coarse_mobility(&self) -> Option<&CoarseMobility> {
        self.viscous.as_ref().and_then(|vc| vc.coarse.as_ref())
    }

    /// Pairs the coupled membrane viscosity with its thermal random force at the model's
    /// k_BT (module docs). Returns false, and changes nothing, without a membrane
    /// viscosity. The step must be set ([`Self::set_step_s`]) before the first force.
    pub fn enable_thermal_noise(&mut self) -> bool {
        let kbt = self.solver.model.membrane.kbt;
        match self.viscous.as_mut().and_then(|vc| vc.term.as_mut()) {
            Some(term) => {
                term.kbt = kbt;
                true
            }
            None => false,
        }
    }

    /// Whether the membrane's thermal random force is on.
    pub fn has_thermal_noise(&self) -> bool {
        self.viscous.as_ref().and_then(|vc| vc.term.as_ref()).is_some_and(|t| t.kbt > 0.0)
    }

    /// Ends every step by projecting the markers back onto the enclosed volume V0: each
    /// moves along the volume gradient, x_i += λ ∂V/∂x_i with λ = (V0 − V)/|∂V/∂x|² (the
    /// smallest displacement that restores V to first order; the per-step change is ~1e-7,
    /// so the second-order rest is ~1e-14). Why: the plasma is incompressible, so the
    /// volume penalty k_v acts only through the immersed boundary's leak, and explicit
    /// marker steps inflate a convex surface at second order in the displacement
    /// (|x + δ|² = R² + δ² for a tangential δ). Negligible for smooth deterministic motion,
    /// this is a systematic +0.1 %/ms with the thermal random force (docs/coupling.md,
    /// "Thermal noise"). It also removes the immersed boundary's own leak, which is not
    /// negligible in strong flow (the full slipper at U4 loses 1.1 % of V0 by 41 ms without
    /// it; docs/notes/2026-12-25-slipper-past-the-fold-check.md). The amount removed is
    /// reported ([`Self::volume_corrected`]).
    pub fn enable_volume_projection(&mut self) {
        self.volume_projection = true;
    }

    /// (Σ |ΔV|/V0, max |ΔV|/V0) over the accepted steps: what the volume projection
    /// removed (zeros without it).
    pub fn volume_corrected(&self) -> (f64, f64) {
        self.volume_corrected
    }

    /// Whether the membrane viscosity is part of the coupled force.
    pub fn has_membrane_viscosity(&self) -> bool {
        self.viscous.as_ref().is_some_and(|v| v.term.is_some())
    }

    /// Largest CG iteration count of the viscous velocity solves so far (0 without).
    pub fn max_viscous_iterations(&self) -> usize {
        self.viscous.as_ref().map_or(0, |v| v.max_iterations)
    }

    /// m K_max, the local mobility times the largest diagonal block of K (the stiffness
    /// of the implicit part; 0 without membrane viscosity).
    pub fn viscous_stiffness(&self) -> f64 {
        let Some(vc) = &self.viscous else { return 0.0 };
        let mut diag = vec![0.0; self.marker_count()];
        let Some(term) = &vc.term else { return 0.0 };
        for e in &term.edges {
            diag[e[0]] += term.gamma_t + term.gamma_c;
            diag[e[1]] += term.gamma_t + term.gamma_c;
        }
        vc.mobility * diag.iter().cloned().fold(0.0, f64::max)
    }

    /// The solver behind the membrane (model units).
    pub fn solver(&self) -> &CellSolver {
        &self.solver
    }

    /// Number of markers (membrane vertices).
    pub fn marker_count(&self) -> usize {
        self.solver.state.n_membrane
    }

    /// The triangles (vertex indices), for area-weighted spreading and inside tests.
    pub fn triangles(&self) -> &[[usize; 3]] {
        &self.solver.model.mesh.triangles
    }

    /// Marker positions (m).
    pub fn positions_m(&self) -> Vec<[f64; 3]> {
        let l = self.solver.model.units.length_m;
        self.solver.state.membrane().iter().map(|x| (x * l + self.origin_m).into()).collect()
    }

    /// Sets the marker positions (m), e.g. a deformed initial shape; velocities stay. Not
    /// for a membrane with a cytosol: its particles were placed in the rest mesh.
    pub fn set_positions_m(&mut self, positions: &[[f64; 3]]) {
        assert_eq!(positions.len(), self.marker_count(), "one position per marker");
        assert!(self.cytosol.is_none(), "the cytosol was placed in the rest mesh");
        let l = self.solver.model.units.length_m;
        for (x, p) in self.solver.state.x.iter_mut().zip(positions) {
            *x = (Vec3::from(*p) - self.origin_m) / l;
        }
        self.previous_x = None;
    }

    /// Makes every step move the markers with `scheme` (default [`MarkerScheme::Euler`]).
    /// BDF2 is refused with a cytosol: its bounce-back follows the Euler step's motion.
    pub fn set_marker_scheme(&mut self, scheme: MarkerScheme) -> Result<(), String> {
        if scheme == MarkerScheme::Bdf2 && self.cytosol.is_some() {
            return Err("the BDF2 markers are not available with a DPD cytosol (its bounce-back follows the Euler step)".into());
        }
        self.marker_scheme = scheme;
        if scheme == MarkerScheme::Euler {
            self.previous_x = None;
        }
        Ok(())
    }

    /// How a step moves the markers.
    pub fn marker_scheme(&self) -> MarkerScheme {
        self.marker_scheme
    }

    /// Where this step's force is evaluated and the plasma spreads it and interpolates
    /// (model units): Xⁿ, or with the BDF2 markers the extrapolation 2Xⁿ − Xⁿ⁻¹ to tⁿ⁺¹,
    /// where the plasma's BDF2 takes its force (Xⁿ on the first step, which is backward
    /// Euler on both sides).
    fn exchange_x(&self) -> Vec<Vec3> {
        let x = &self.solver.state.x[..self.marker_count()];
        match &self.previous_x {
            Some(prev) => extrapolate(x, prev),
            None => x.to_vec(),
        }
    }

    /// The positions (m) this step sends to the plasma with its force ([`Self::exchange_x`]):
    /// [`Self::positions_m`] with the Euler markers.
    pub fn exchange_positions_m(&self) -> Vec<[f64; 3]> {
        let l = self.solver.model.units.length_m;
        self.exchange_x().iter().map(|x| (x * l + self.origin_m).into()).collect()
    }

    /// The membrane force on every marker at this step's exchange positions (N; the current
    /// positions with the Euler markers, [`Self::exchange_positions_m`]; the energy and the
    /// solver's [`Energies`](crate::solver::Energies) are those of the same positions): the conservative
    /// terms, plus the viscous force of the last velocities when enabled and the cytosol's
    /// reaction over the last step when it has one; and the membrane energy (J).
    pub fn forces_n(&mut self) -> (Vec<[f64; 3]>, f64) {
        let nv = self.marker_count();
        let step = self.solver.state.step;
        let units = self.solver.model.units;
        let dt = self.solver.model.dt;
        let x = self.exchange_x();
        let cached = self.conservative.take().filter(|c| c.step == step && c.dt == dt && c.x == x);
        let conservative = match cached {
            Some(c) => c,
            None => {
                // Zero velocities: the conservative terms only; the viscous force is added below.
                let f = self.solver.forces(&x, &vec![Vec3::zeros(); nv], step);
                let energy_j = self.solver.energies.membrane.iter().map(|(_, e)| e).sum::<f64>() * units.energy_j;
                ConservativeForces { step, dt, x, f, energy_j }
            }
        };
        let (x, mut f, energy) = (&conservative.x, conservative.f.clone(), conservative.energy_j);
        if let Some((vc, term)) = self.viscous.as_ref().and_then(|vc| vc.term.as_ref().map(|t| (vc, t))) {
            // With thermal noise on (term.kbt > 0), the random force of this step: a pure
            // function of (seed, step, edge), so a run is bit-reproducible for its seed.
            let model = &self.solver.model;
            term.add_forces(x, ViscousCoupling::lag_of(&vc.trial_lag, &vc.velocity), &mut f, model.seed, step, model.dt);
        }
        if let Some(cy) = &self.cytosol {
            f.iter_mut().zip(cy.reaction()).for_each(|(f, r)| *f += r);
        }
        self.conservative = Some(conservative);
        (f.iter().map(|f| (f * units.force_n).into()).collect(), energy)
    }

    /// Moves every marker over `dt_s` (s) with the fluid's velocity U (m/s) — or, with
    /// the local implicit terms, with V of (I + A) V = U + A Vⁿ⁻¹, A = m K + m_Γ Γ (module
    /// docs) — sub-stepping the cytosol inside, then runs the cell solver's checks
    /// (non-finite values, edge extension near l_max, inverted triangles, volume drift;
    /// the cytosol's containment every [`CYTOSOL_CHECK_EVERY`] steps). On a failed check
    /// the membrane and the cytosol are left as they were before the move.
    pub fn advance(&mut self, velocities_m_s: &[[f64; 3]], dt_s: f64) -> Result<(), Instability> {
        let nv = self.marker_count();
        assert_eq!(velocities_m_s.len(), nv, "one velocity per marker");
        let units = self.solver.model.units;
        let to_model = units.time_s / units.length_m;
        let dt = dt_s / units.time_s;
        let saved = self.solver.state.clone();
        let u: Vec<Vec3> = velocities_m_s.iter().map(|u| Vec3::from(*u) * to_model).collect();
        let step = self.solver.state.step;
        let x_exchange = self.exchange_x();
        let moved = match self.viscous.as_mut() {
            None => u,
            Some(vc) => {
                // The step's iteration (if any) ends here, accepted or refused.
                let cached = vc.trial.take().filter(|(trial_u, _)| *trial_u == u).map(|(_, v)| v);
                let moved = match cached {
                    Some(v) => Ok(v),
                    None => vc.relax(&x_exchange, &self.solver.model.mesh.triangles, &u, step, self.cytosol.as_ref()),
                };
                vc.end_iteration();
                moved?
            }
        };
        let saved_cytosol = self.cytosol.clone();
        if let Some(cy) = self.cytosol.as_mut() {
            if let Err(e) = cy.advance(&self.solver.state.x[..nv], &moved, dt, &self.solver.model.mesh.triangles, step + 1) {
                self.cytosol = saved_cytosol;
                return Err(e);
            }
        }
        let now = (self.marker_scheme == MarkerScheme::Bdf2).then(|| self.solver.state.x[..nv].to_vec());
        // Xⁿ⁻¹ is kept for a step of the model's Δt only (the exchange positions assumed it).
        let bdf2_step = dt == self.solver.model.dt;
        let previous = std::mem::replace(&mut self.previous_x, if bdf2_step { now } else { None });
        match previous.as_ref().filter(|_| bdf2_step) {
            // BDF2: Xⁿ⁺¹ = (4Xⁿ − Xⁿ⁻¹)/3 + (2Δt/3) V.
            Some(prev) => {
                for (((x, v), m), p) in self.solver.state.x.iter_mut().zip(self.solver.state.v.iter_mut()).zip(&moved).zip(prev) {
                    *v = *m;
                    *x = (4.0 * *x - p) / 3.0 + *v * (2.0 * dt / 3.0);
                }
            }
            None => {
                for ((x, v), m) in self.solver.state.x.iter_mut().zip(self.solver.state.v.iter_mut()).zip(&moved) {
                    *v = *m;
                    *x += *v * dt;
                }
            }
        }
        self.solver.state.step += 1;
        self.solver.state.time += dt;
        let correction = if self.volume_projection {
            project_volume(&mut self.solver.state.x[..nv], &self.solver.model.mesh.triangles, self.solver.model.membrane.v0)
        } else {
            0.0
        };
        let mut checked = self.solver.check();
        if let (Ok(()), Some(prev)) = (&checked, &self.previous_x) {
            // The next step's force and kernels sit at 2Xⁿ⁺¹ − Xⁿ: checked like Xⁿ⁺¹.
            checked = self.solver.check_positions(&extrapolate(&self.solver.state.x[..nv], prev));
        }
        if let (Ok(()), Some(cy)) = (&checked, self.cytosol.as_mut()) {
            if self.solver.state.step.is_multiple_of(CYTOSOL_CHECK_EVERY) {
                checked = cy.check_contained(&self.solver.state.x[..nv], &self.solver.model.mesh.triangles, self.solver.state.step);
            }
        }
        if let Err(e) = checked {
            self.solver.state = saved;
            self.cytosol = saved_cytosol;
            self.previous_x = previous;
            return Err(e);
        }
        if let Some(vc) = self.viscous.as_mut() {
            vc.velocity = moved;
        }
        self.volume_corrected = (self.volume_corrected.0 + correction.abs(), self.volume_corrected.1.max(correction.abs()));
        Ok(())
    }

    /// One fixed-point iteration of the implicit membrane viscosity within a step
    /// (`coupling.viscous_exchanges`, module docs "Implicit through the plasma"): from the
    /// plasma's velocity U^j (m/s) that answered the force with the lagged −K V^j, the local
    /// solve's V^{j+1} (the velocity [`Self::advance`] would move with). Returns
    /// ‖V^{j+1} − V^j‖ / ‖V^{j+1}‖ (0 without membrane viscosity). Then either
    /// [`Self::retry_viscous_trial`] makes V^{j+1} the lag of the step's next force and
    /// exchange, or [`Self::advance`] with the same U moves with V^{j+1} (not solved again).
    pub fn viscous_trial(&mut self, velocities_m_s: &[[f64; 3]]) -> Result<f64, Instability> {
        let to_model = self.solver.model.units.time_s / self.solver.model.units.length_m;
        let step = self.solver.state.step;
        let x = self.exchange_x();
        let Some(vc) = self.viscous.as_mut().filter(|vc| vc.term.is_some()) else { return Ok(0.0) };
        let u: Vec<Vec3> = velocities_m_s.iter().map(|u| Vec3::from(*u) * to_model).collect();
        let next = vc.relax(&x, &self.solver.model.mesh.triangles, &u, step, self.cytosol.as_ref())?;
        let lag = ViscousCoupling::lag_of(&vc.trial_lag, &vc.velocity);
        let change = next.iter().zip(lag).map(|(a, b)| (a - b).norm_squared()).sum::<f64>().sqrt();
        let size = next.iter().map(|a| a.norm_squared()).sum::<f64>().sqrt();
        vc.trial = Some((u, next));
        Ok(if size > 0.0 { change / size } else { change })
    }

    /// Sets how many exchanges a step may make for the implicit membrane viscosity.
    pub fn set_viscous_exchanges(&mut self, exchanges: ViscousExchanges) {
        self.exchanges = exchanges;
    }

    /// How many exchanges a step may make ([`ViscousExchanges::default`]: one, the split).
    pub fn viscous_exchanges(&self) -> ViscousExchanges {
        self.exchanges
    }

    /// What the iterated exchanges took so far.
    pub fn exchange_stats(&self) -> ExchangeStats {
        self.exchange_stats
    }

    /// Counts a step that made `exchanges` exchanges and ended its iteration with the
    /// relative change `change` (call it once the step was accepted).
    pub fn count_exchanges(&mut self, exchanges: u32, change: f64) {
        let s = &mut self.exchange_stats;
        s.steps += 1;
        s.exchanges += exchanges as u64;
        s.max_in_a_step = s.max_in_a_step.max(exchanges);
        s.worst_change = s.worst_change.max(change);
        if change > self.exchanges.tolerance {
            s.unconverged_steps += 1;
        }
    }

    /// Abandons the step's iteration (a failed exchange or trial): the next force and solve
    /// take Vⁿ⁻¹, the last good state's, again. [`Self::advance`] ends it itself.
    pub fn abandon_iteration(&mut self) {
        if let Some(vc) = self.viscous.as_mut() {
            vc.end_iteration();
        }
    }

    /// Makes the last [`Self::viscous_trial`]'s V^{j+1} the lag of this step's next force
    /// ([`Self::forces_n`]) and local solve. False (nothing changed) without a trial.
    pub fn retry_viscous_trial(&mut self) -> bool {
        let Some(vc) = self.viscous.as_mut() else { return false };
        match vc.trial.take() {
            Some((_, next)) => {
                let lag = ViscousCoupling::lag_of(&vc.trial_lag, &vc.velocity);
                vc.trial_lag = Some(vc.anderson.next(lag, &next));
                true
            }
            None => false,
        }
    }

    /// Where a failed check of [`Self::advance`] happened: the position (m) of the first
    /// vertex it names, in the state kept (the last good one); `None` for a global check
    /// (volume drift, the viscous solve) or a cytosol particle.
    pub fn place_m(&self, failure: &Instability) -> Option<[f64; 3]> {
        let vertex = match *failure {
            Instability::NonFinite { index, .. } | Instability::StepTooLarge { index, .. } => index,
            Instability::EdgeAtMaxLength { i, .. } => i,
            Instability::InvertedTriangle { vertices, .. } => vertices[1],
            Instability::EscapedParticles { .. } | Instability::VolumeDrift { .. } | Instability::ViscousSolve { .. } => return None,
        };
        (vertex < self.marker_count()).then(|| (self.solver.state.x[vertex] * self.solver.model.units.length_m + self.origin_m).into())
    }

    /// Centroid, area and volume errors of the current shape.
    pub fn summary(&self) -> MembraneSummary {
        let s = &self.solver;
        let xm = s.state.membrane();
        let (a, v) = area_and_volume(xm, &s.model.mesh.triangles);
        let mb = &s.model.membrane;
        let c = centroid(xm) * s.model.units.length_m + self.origin_m;
        MembraneSummary { centroid_m: c.into(), area_rel_err: (a - mb.a0) / mb.a0, volume_rel_err: (v - mb.v0) / mb.v0 }
    }

    /// The largest stable explicit-coupling step (s) of this membrane in a fluid of
    /// viscosity `mu` (Pa s) with interior/exterior viscosity ratio `lambda` (NUMERICS §3,
    /// flat-sheet Stokes analysis, forward Euler Δt < 2/σ_max with k_max ≈ π/Δs): the
    /// smallest of the shear, area-dilation and bending limits at the mean edge length
    /// Δs, times `safety` (published codes run 2–5× below the estimate: 0.2–0.5).
    pub fn stable_step_s(&self, mu: f64, lambda: f64, safety: f64) -> StableStep {
        let m = &self.solver.model;
        let mesh = &m.mesh;
        let ds = mesh.edges.iter().map(|e| (mesh.vertices[e[1]] - mesh.vertices[e[0]]).norm()).sum::<f64>() / mesh.edges.len() as f64 * m.units.length_m;
        let e2 = m.units.modulus_si(1.0);
        let g = m.membrane.mu0 * e2;
        let k = m.membrane.area_compression_modulus * e2;
        let kc = m.membrane.kc * m.units.energy_j;
        let pi = std::f64::consts::PI;
        let shear = 2.0 * mu * (1.0 + lambda) * ds / (pi * g);
        let area = 4.0 * mu * (1.0 + lambda) * ds / (pi * (k + g));
        let bending = 4.0 * mu * (1.0 + lambda) * ds.powi(3) / (pi.powi(3) * kc);
        StableStep { mean_edge_m: ds, shear_s: shear, area_s: area, bending_s: bending, step_s: safety * shear.min(area).min(bending) }
    }
}

/// The explicit-coupling step estimate of [`CoupledMembrane::stable_step_s`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StableStep {
    /// Mean edge length Δs (m).
    pub mean_edge_m: f64,
    /// Shear limit 2μ(1+λ)Δs/(πG_s) (s).
    pub shear_s: f64,
    /// Area-dilation limit 4μ(1+λ)Δs/(π(K+G_s)) (s).
    pub area_s: f64,
    /// Bending limit 4μ(1+λ)Δs³/(π³κ) (s).
    pub bending_s: f64,
    /// The smallest of the three times the safety factor (s).
    pub step_s: f64,
}
