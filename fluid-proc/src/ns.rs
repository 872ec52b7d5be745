//! The incompressible Navier–Stokes step on a [`MacLayout`] (NUMERICS §2): implicit
//! viscosity (backward Euler or BDF2) by exact transform solves, explicit advection
//! (extrapolated to the new time for BDF2), and the incremental pressure correction in
//! rotational form (Guermond, Minev & Shen 2006). With α = 1/Δt (BE) or 3/(2Δt) (BDF2)
//! and the history h (uⁿ/Δt, or (4uⁿ − uⁿ⁻¹)/(2Δt)):
//!
//! 1. (α − ν L) ũ = h − ∇pⁿ − N* + f, ũ = the boundary data at tⁿ⁺¹ (moved to the
//!    right-hand side), N* = Nⁿ (BE) or 2Nⁿ − Nⁿ⁻¹ (BDF2);
//! 2. L φ = α D ũ; uⁿ⁺¹ = ũ − ∇φ/α (divergence-free to round-off);
//! 3. pⁿ⁺¹ = pⁿ + φ − ν D ũ.
//!
//! A periodic-in-x layout may add the flow-rate constraint Q(tⁿ⁺¹) = Q: the step drives
//! with a uniform x-acceleration c (ρc is the mean pressure gradient). The previous step's
//! c enters the right-hand side of step 1; after the projection the step adds
//! δc × (the one-step response to a unit x-acceleration at the plasma's viscosity, which is
//! x-independent, along x, divergence-free and zero on the walls) with δc chosen so that
//! the flow rate is Q to round-off; c = c_prev + δc.
//!
//! **Variable viscosity** ([`NavierStokes::set_viscosity_field`], periodic and walled axes):
//! step 1 becomes (α + A_ν) ũ = … with the stress form A_ν = −∇·[ν(x)(∇ + ∇ᵀ)] of
//! [`crate::variable_viscosity`] (kinematic ν(x) at the cell centres), split as
//! A_ref + (A_ν − A_ref) with the constant ν_ref = max ν solved by the transforms and the
//! difference explicit at the extrapolated velocity ([`NavierStokes::set_viscosity_field`];
//! no iterative solve in the step), and the rotational update uses ν(x):
//! pⁿ⁺¹ = pⁿ + φ − ν(x) D ũ. With constant
//! ν, A_ν ũ = −ν L ũ − ν G D ũ differs from the Laplacian form only by the grad-div term,
//! which the projection removes. Only δc sees the plasma's response (exact where ν = ν_o;
//! inside the cell, an error of δc (ν_i/ν_o − 1) in the forcing, and δc ≪ c once the flow
//! is driven: [`StepInfo::forcing_change`] reports δc).
//!
//! Every step ends with three checks on the new state before it replaces the old one (a
//! failed step leaves the state untouched: the last good state is kept): finite values,
//! the advective limit (the Courant number Σ_c max|u_c| Δt/h_c ≤ [`MAX_COURANT`], or
//! viscosity in control: cell Reynolds number ≤ [`MAX_CELL_REYNOLDS`] and |u|²Δt/ν ≤
//! [`MAX_ADVECTIVE_DIFFUSIVE`], the Stokes regime of the channels), and the divergence
//! after projection ≤ [`MAX_RELATIVE_DIVERGENCE`] × max|u|/h_min.
//!
//! Pressures inside the solver are kinematic (p/ρ, m²/s²); [`NavierStokes::pressure_pa`]
//! converts.

use crate::mac::{AxisKind, BoundaryValues, MacLayout, MacVelocity, Padded};
use rayon::prelude::*;

use crate::fluctuations::{StressViscosity, ThermalFluctuations};
use crate::transforms::apply_operator;
use crate::transforms::HelmholtzSolver;
use crate::variable_viscosity::{EdgeAverage, StressOperator, ViscosityField};
use crate::FluidError;

/// Time integration of the viscous term.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeScheme {
    /// Backward Euler: first order.
    BackwardEuler,
    /// Second-order backward differentiation (the first step is backward Euler).
    Bdf2,
}

/// Largest accepted advective Courant number Σ_c max|u_c| Δt / h_c unless viscosity
/// controls the explicit advection ([`MAX_CELL_REYNOLDS`], [`MAX_ADVECTIVE_DIFFUSIVE`]).
/// Explicit advection with the BDF2 extrapolation is stable below about this value;
/// beyond both limits the run is stopped before it blows up.
pub const MAX_COURANT: f64 = 1.0;

/// Largest cell Reynolds number max|u_c| h_c/ν at which viscosity is taken to control the
/// explicit advection beyond [`MAX_COURANT`] (with [`MAX_ADVECTIVE_DIFFUSIVE`]); half the
/// von Neumann bound 2.
pub const MAX_CELL_REYNOLDS: f64 = 1.0;

/// Largest |u|²Δt/ν at which viscosity is taken to control the explicit advection beyond
/// [`MAX_COURANT`]. Von Neumann analysis of central advection (explicit) with implicit
/// diffusion: a Fourier mode with advective number C = |u|Δt sin(kh)/h and diffusive
/// number D = ν k̂² Δt is stable when C² ≤ 2D + D² (forward Euler advection; the BDF2
/// extrapolation has a similar bound); over all modes this holds when U h/ν ≤ 2 and
/// U²Δt/ν ≤ 2. Probed with the check off (Poiseuille at 1 m/s mean in a 12 × 10 µm
/// channel, h = 0.5 µm, cell Reynolds number 0.83, transverse noise): stable at
/// |u|²Δt/ν = 1 over 12 000 steps (Courant 1.24), blowing up at 2 (step 1035), 4 and
/// 67; so the accepted bound is 0.5.
pub const MAX_ADVECTIVE_DIFFUSIVE: f64 = 0.5;

/// Largest accepted max|D u| after projection, relative to max|u|/h_min. The exact
/// projection leaves ≈ 1e-14; anything near this bound means the solve went wrong.
pub const MAX_RELATIVE_DIVERGENCE: f64 = 1e-8;

/// Which stability check failed.
#[derive(Clone, Debug, PartialEq)]
pub struct Instability {
    /// The check: `"finite values"`, `"CFL"` or `"divergence"`.
    pub check: &'static str,
    /// What it saw, with the location.
    pub detail: String,
}

impl std::error::Error for Instability {}

impl std::fmt::Display for Instability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "check `{}` failed: {}", self.check, self.detail)
    }
}

/// What a step measured on its new state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    /// Max |D u| after the step (1/s).
    pub max_divergence: f64,
    /// Σ_c max|u_c| Δt / h_c.
    pub courant: f64,
    /// δc of the flow-rate constraint (m/s²): the change of the driving acceleration c over
    /// the step (0 without a constraint).
    pub forcing_change: f64,
}

/// The variable-viscosity part of a step (periodic channel): the stress operator of ν(x),
/// the transform solvers at the splitting viscosity ν_ref ≥ max ν, and scratch.
struct VariableViscous {
    op: StressOperator,
    /// The splitting viscosity (m²/s).
    nu_ref: f64,
    /// u, v, w solvers at ν_ref for the BE [0] and BDF2 [1] coefficient.
    solvers: [[HelmholtzSolver; 3]; 2],
    extrapolated: MacVelocity,
    applied: MacVelocity,
}

/// Everything of a [`NavierStokes`] that changes during a run: the velocity, the pressure
/// and the boundary values of the current time, the scheme's history (uⁿ⁻¹ and Nⁿ⁻¹;
/// absent before the first step, when the step is backward Euler), the flow-rate forcing
/// c, the step count, and the splitting viscosity ν_ref of a variable viscosity (fixed by
/// its first field, so it is state). The solvers are planned again from the scene; a solver
/// of the same layout, ν and Δt given this snapshot continues bit for bit
/// ([`NavierStokes::restore`]). The variable viscosity's field itself is not kept: the
/// coupled step sets it from the markers before every step.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NsSnapshot {
    vel: MacVelocity,
    pressure: Vec<f64>,
    boundary: BoundaryValues,
    previous: Option<MacVelocity>,
    advection_previous: Option<MacVelocity>,
    forcing: f64,
    steps: u64,
    nu_ref: Option<f64>,
}

impl NsSnapshot {
    /// Steps the solver had taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}

/// The scalars and flags of the state before the last step.
/// Kept between steps so that the per-step copy of the boundary values reuses its
/// allocation (`valid` is false before a step, after a failed one and after an undo).
struct Undo {
    valid: bool,
    forcing: f64,
    boundary: BoundaryValues,
    had_previous: bool,
    had_advection_previous: bool,
    /// How the last step was made, for [`NavierStokes::correct_last_step`]: with the BDF2
    /// coefficient, under a flow-rate constraint, and the δc it took.
    bdf2: bool,
    constrained: bool,
    forcing_change: f64,
    /// The viscosity field is still the last step's (a new one makes the step uncorrectable).
    same_field: bool,
}

/// Names of the velocity components, for messages.
const COMPONENT: [&str; 3] = ["u", "v", "w"];

/// The Navier–Stokes solver of one box.
pub struct NavierStokes {
    /// The layout.
    pub layout: MacLayout,
    /// Kinematic viscosity ν (m²/s); the viscous solvers are planned for it.
    nu: f64,
    /// Time step (s); the viscous solvers are planned for it.
    dt: f64,
    /// Scheme of the viscous term.
    scheme: TimeScheme,
    /// Velocity at the current time.
    pub vel: MacVelocity,
    /// Kinematic pressure p/ρ at the current time (m²/s², cells).
    pub pressure: Vec<f64>,
    /// Boundary values of the current time.
    pub boundary: BoundaryValues,
    /// Whether the step checks the advective limit (default true). Switch off only to
    /// probe stability (the tests do, to show the check stops runs that would blow up).
    pub check_advective_limit: bool,
    previous: Option<MacVelocity>,
    advection_previous: Option<MacVelocity>,
    /// u, v, w solvers for the BE [0] and BDF2 [1] coefficient.
    solvers: [[HelmholtzSolver; 3]; 2],
    poisson: HelmholtzSolver,
    /// Response of one step to a unit x-acceleration and its flow rate, per slot
    /// (periodic x only).
    unit_response: Option<[(Vec<f64>, f64); 2]>,
    forcing: f64,
    variable: Option<VariableViscous>,
    /// The plasma's random stress, if the run has thermal fluctuations.
    fluctuations: Option<ThermalFluctuations>,
    steps: u64,
    /// What [`NavierStokes::undo_last_step`] needs besides the work buffers, which hold the
    /// previous state's arrays until the next step.
    undo: Undo,
    pads: [Padded; 3],
    pressure_pad: Padded,
    work: Work,
    /// Names the state an [`ExplicitPart`] is computed from: a fresh value from
    /// [`next_generation`] at every step, undo and restore (unique across solvers, so a part
    /// of another solver is not taken either).
    generation: u64,
    /// The buffers of the last [`ExplicitPart`] a step took, for the next one.
    spare_explicit: Option<(MacVelocity, MacVelocity)>,
}

/// A value never handed out before in this process: the states' [`NavierStokes`] generations.
fn next_generation() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// The part of the next step's right-hand side that depends on the current state only: the
/// advection Nⁿ = N(uⁿ) and the history, (4uⁿ − uⁿ⁻¹)/(2Δt) − (2Nⁿ − Nⁿ⁻¹) (BDF2) or
/// uⁿ/Δt − Nⁿ (the first step, backward Euler). [`NavierStokes::explicit_part`] computes it
/// ahead of the step (the coupled fluid side does, while the cell moves its markers and
/// evaluates their forces: the two processes' work overlaps), and
/// [`NavierStokes::step_ahead`] takes it: the same operations in the same order as
/// [`NavierStokes::step`], so the step is bit-identical. It belongs to the state (and the
/// solver) it was computed from: after a step, an undo or a restore since, or from another
/// solver, the step computes it afresh. Writing the public fields `vel` or `boundary` in
/// between is not seen: do not (nothing outside set-up and tests writes them).
pub struct ExplicitPart {
    generation: u64,
    advection: MacVelocity,
    rhs: MacVelocity,
}

/// Scratch arrays of a step, kept between steps (no allocation or page faults per step).
#[derive(Default)]
struct Work {
    advection: MacVelocity,
    rhs: MacVelocity,
    next: MacVelocity,
    div: Vec<f64>,
    source: Vec<f64>,
    phi: Vec<f64>,
    pressure: Vec<f64>,
    /// The change of the new state in [`NavierStokes::correct_last_step`].
    correction: MacVelocity,
}

impl Work {
    /// Sizes every array for `lay` (a no-op once sized).
    fn ensure(&mut self, lay: &MacLayout) {
        for v in [&mut self.advection, &mut self.rhs, &mut self.next] {
            size_velocity(lay, v);
        }
        let n = lay.cells.len();
        for v in [&mut self.div, &mut self.source, &mut self.phi, &mut self.pressure] {
            v.resize(n, 0.0);
        }
    }
}

/// Sizes each component of `v` for `lay` (a no-op once sized).
fn size_velocity(lay: &MacLayout, v: &mut MacVelocity) {
    for (c, comp) in v.iter_mut().enumerate() {
        comp.resize(lay.component[c].len(), 0.0);
    }
}

/// (index, value) of the largest |v|; the lowest index among ties, so the result does not
/// depend on the thread count.
fn arg_max_abs(v: &[f64]) -> (usize, f64) {
    const CHUNK: usize = 1 << 15;
    let better = |a: (usize, f64), b: (usize, f64)| if b.1 > a.1 || (b.1 == a.1 && b.0 < a.0) { b } else { a };
    v.par_chunks(CHUNK)
        .enumerate()
        .map(|(n, chunk)| {
            let mut best = (usize::MAX, 0.0f64);
            for (m, x) in chunk.iter().enumerate() {
                if x.abs() > best.1 {
                    best = (n * CHUNK + m, x.abs());
                }
            }
            best
        })
        .reduce(|| (usize::MAX, 0.0), better)
}

/// Index of the first non-finite value of `v`, if any.
fn first_non_finite(v: &[f64]) -> Option<usize> {
    const CHUNK: usize = 1 << 15;
    v.par_chunks(CHUNK).enumerate().filter_map(|(n, chunk)| chunk.iter().position(|x| !x.is_finite()).map(|m| n * CHUNK + m)).min()
}

fn max_abs(v: &[f64]) -> f64 {
    v.par_iter().fold(|| 0.0f64, |m, x| m.max(x.abs())).reduce(|| 0.0, f64::max)
}

impl NavierStokes {
    /// A box at rest with walls at rest.
    pub fn new(layout: MacLayout, nu: f64, dt: f64, scheme: TimeScheme) -> Result<Self, FluidError> {
        if !(nu > 0.0 && nu.is_finite() && dt > 0.0 && dt.is_finite()) {
            return Err(FluidError::InvalidCoefficients(format!("ν = {nu} m²/s and dt = {dt} s must be positive and finite")));
        }
        let mut solvers = velocity_solvers(&layout, dt, nu)?;
        let poisson = HelmholtzSolver::new(layout.cells, layout.pressure_bc(), 0.0, 1.0)?;
        let pads = [0, 1, 2].map(|c| layout.padded_component(c));
        let unit_response = (layout.kinds[0] == AxisKind::Periodic).then(|| {
            [0usize, 1].map(|slot| {
                let n = layout.component[0].len();
                let mut g = vec![0.0; n];
                solvers[slot][0].solve(&vec![1.0; n], &mut g);
                let q = face0_flow_rate(&layout, &g);
                (g, q)
            })
        });
        Ok(NavierStokes {
            vel: layout.zero_velocity(),
            pressure: vec![0.0; layout.cells.len()],
            boundary: BoundaryValues::at_rest(&layout),
            check_advective_limit: true,
            previous: None,
            advection_previous: None,
            solvers,
            poisson,
            unit_response,
            forcing: 0.0,
            variable: None,
            fluctuations: None,
            steps: 0,
            undo: Undo {
                valid: false,
                forcing: 0.0,
                boundary: BoundaryValues::at_rest(&layout),
                had_previous: false,
                had_advection_previous: false,
                bdf2: false,
                constrained: false,
                forcing_change: 0.0,
                same_field: false,
            },
            pads,
            pressure_pad: layout.padded_pressure(),
            work: Work::default(),
            generation: next_generation(),
            spare_explicit: None,
            layout,
            nu,
            dt,
            scheme,
        })
    }

    /// Sets a variable kinematic viscosity ν(x) (m²/s, one value per cell centre, x
    /// fastest) for the following steps: the viscosity contrast of a cell. The viscous
    /// step splits A_ν = A_ref + (A_ν − A_ref) with the constant ν_ref = max ν implicit
    /// (the transform solvers) and the difference explicit at the extrapolated velocity
    /// u* = 2uⁿ − uⁿ⁻¹ (BDF2) or uⁿ (BE), as Fai, Griffith, Mori & Peskin (2013) do for
    /// the IB method: one stress evaluation per step instead of a PCG solve (32 iterations
    /// per step on a moving λ = 5 indicator, 10× the step's cost), second order in time,
    /// and exact at steady state. ν_ref ≥ max ν keeps the explicit part dissipative
    /// (their stability condition is ν_ref ≥ max ν / 2). The splitting viscosity is fixed
    /// by the first call (later calls, a moving cell every step, swap the field only) and
    /// must bound every later field. Supported on layouts with periodic and walled axes (the
    /// periodic channel, the shear box with its moving walls: a wall's data enters with the
    /// plasma's ν, the viscosity next to the walls).
    pub fn set_viscosity_field(&mut self, nu_cells: &[f64]) -> Result<(), FluidError> {
        self.undo.same_field = false;
        let bad = |e: crate::variable_viscosity::ViscousError| FluidError::InvalidCoefficients(e.to_string());
        match self.variable.as_mut() {
            Some(var) => {
                // NaN compares false: it passes here and is refused by the refill.
                let max = nu_cells.iter().copied().fold(0.0, f64::max);
                if max > var.nu_ref {
                    return Err(FluidError::InvalidCoefficients(format!(
                        "ν(x) reaches {max:e} m²/s, above the splitting viscosity {:e} m²/s fixed by the first field",
                        var.nu_ref
                    )));
                }
                // In place: the field of a moving cell changes every step.
                var.op.refill_viscosity(nu_cells).map_err(bad)?;
            }
            None => {
                let field = ViscosityField::with_kinds(self.layout.cells, self.layout.kinds, nu_cells.to_vec(), EdgeAverage::Arithmetic).map_err(bad)?;
                let max = field.max();
                let layout = &self.layout;
                let solvers = velocity_solvers(layout, self.dt, max)?;
                let op = StressOperator::new(field).map_err(bad)?;
                self.variable = Some(VariableViscous { op, nu_ref: max, solvers, extrapolated: layout.zero_velocity(), applied: layout.zero_velocity() });
            }
        }
        Ok(())
    }

    /// Switches the plasma's thermal fluctuations on (`Some`) or off for the following
    /// steps: every step adds the divergence of a random stress drawn from (seed, step)
    /// ([`crate::fluctuations`]). An inflow/outflow layout is refused.
    pub fn set_thermal_fluctuations(&mut self, fluctuations: Option<ThermalFluctuations>) -> Result<(), FluidError> {
        if fluctuations.is_some() {
            ThermalFluctuations::check_layout(&self.layout)?;
        }
        self.fluctuations = fluctuations;
        Ok(())
    }

    /// The plasma's thermal fluctuations, if on.
    pub fn thermal_fluctuations(&self) -> Option<ThermalFluctuations> {
        self.fluctuations
    }

    /// The solver's dynamic state ([`NsSnapshot`]).
    pub fn snapshot(&self) -> NsSnapshot {
        NsSnapshot {
            vel: self.vel.clone(),
            pressure: self.pressure.clone(),
            boundary: self.boundary.clone(),
            previous: self.previous.clone(),
            advection_previous: self.advection_previous.clone(),
            forcing: self.forcing,
            steps: self.steps,
            nu_ref: self.variable.as_ref().map(|v| v.nu_ref),
        }
    }

    /// Puts back a [`Self::snapshot`] of a solver of the same layout, ν and Δt. An error
    /// names the array whose size differs (and leaves the solver as it was).
    pub fn restore(&mut self, s: NsSnapshot) -> Result<(), FluidError> {
        let lay = &self.layout;
        let sized = |name: &str, v: &MacVelocity| -> Result<(), FluidError> {
            for (c, comp) in v.iter().enumerate() {
                if comp.len() != lay.component[c].len() {
                    return Err(FluidError::InvalidCoefficients(format!(
                        "the checkpoint's {name} {} has {} values, this grid's {}",
                        COMPONENT[c],
                        comp.len(),
                        lay.component[c].len()
                    )));
                }
            }
            Ok(())
        };
        sized("velocity", &s.vel)?;
        for (name, v) in [("previous velocity", &s.previous), ("previous advection", &s.advection_previous)] {
            if let Some(v) = v {
                sized(name, v)?;
            }
        }
        if s.pressure.len() != lay.cells.len() || s.boundary.inflow.len() != self.boundary.inflow.len() {
            return Err(FluidError::InvalidCoefficients(format!(
                "the checkpoint's pressure has {} cells and its inflow {} values, this grid {} and {}",
                s.pressure.len(),
                s.boundary.inflow.len(),
                lay.cells.len(),
                self.boundary.inflow.len()
            )));
        }
        let cells = lay.cells.len();
        self.variable = None;
        if let Some(nu_ref) = s.nu_ref {
            // The splitting viscosity is fixed by the first field: set a uniform one at
            // ν_ref (the coupled step replaces it before the next step).
            self.set_viscosity_field(&vec![nu_ref; cells])?;
        }
        self.vel = s.vel;
        self.pressure = s.pressure;
        self.boundary = s.boundary;
        self.previous = s.previous;
        self.advection_previous = s.advection_previous;
        self.forcing = s.forcing;
        self.steps = s.steps;
        self.undo.valid = false;
        self.generation = next_generation();
        Ok(())
    }

    /// Whether the step uses a variable viscosity.
    pub fn has_viscosity_field(&self) -> bool {
        self.variable.is_some()
    }

    /// The time step (s) the solver was planned for.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The kinematic viscosity ν (m²/s) the solver was planned for (outside a viscosity
    /// field).
    pub fn nu(&self) -> f64 {
        self.nu
    }

    /// The scheme of the viscous term.
    pub fn scheme(&self) -> TimeScheme {
        self.scheme
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The forcing coefficient c of the last step (m/s²): the uniform x-acceleration the
    /// flow-rate constraint added. −dp/dx = ρc, so the mean pressure drop over a periodic
    /// length L_x is ρ c L_x. Zero without a constraint.
    pub fn forcing(&self) -> f64 {
        self.forcing
    }

    /// Advances one step to tⁿ⁺¹ = tⁿ + Δt with boundary values `boundary` (at tⁿ⁺¹), the
    /// flow rate `flow_rate` (m³/s, periodic x only; `None`: no constraint) and an optional
    /// body acceleration `force` (m/s², force density / ρ, at the velocity unknowns).
    ///
    /// On a failed check the state is left as it was (the last good state) and the
    /// failure is returned.
    ///
    /// # Panics
    /// If `flow_rate` is given on a layout that is not periodic in x, or `boundary` or
    /// `force` has the wrong sizes.
    pub fn step(&mut self, boundary: &BoundaryValues, flow_rate: Option<f64>, force: Option<&MacVelocity>) -> Result<StepInfo, Instability> {
        self.step_ahead(None, boundary, flow_rate, force)
    }

    /// The [`ExplicitPart`] of the next step, from the current state; the state does not
    /// change (an undo of the last step stays possible).
    pub fn explicit_part(&mut self) -> ExplicitPart {
        let (mut advection, mut rhs) = self.spare_explicit.take().unwrap_or_default();
        size_velocity(&self.layout, &mut advection);
        size_velocity(&self.layout, &mut rhs);
        self.explicit_rhs(&mut advection, &mut rhs);
        ExplicitPart { generation: self.generation, advection, rhs }
    }

    /// [`Self::step`] with the explicit part `ahead` computed before ([`Self::explicit_part`]);
    /// computed here when `None` or stale. The same step, bit for bit.
    pub fn step_ahead(
        &mut self,
        ahead: Option<ExplicitPart>,
        boundary: &BoundaryValues,
        flow_rate: Option<f64>,
        force: Option<&MacVelocity>,
    ) -> Result<StepInfo, Instability> {
        self.undo.valid = false;
        let bdf2 = self.scheme == TimeScheme::Bdf2 && self.previous.is_some();
        let slot = usize::from(bdf2);
        let dt = self.dt;
        let alpha = if bdf2 { 1.5 / dt } else { 1.0 / dt };
        let mut w = std::mem::take(&mut self.work);
        w.ensure(&self.layout);

        // Right-hand side: history − ∇pⁿ − N* + f + ν × (boundary data at tⁿ⁺¹). The
        // history and N* first (taken from `ahead` when it is of this state): the work
        // buffers held the previous state's arrays only for an undo, which this step ends.
        // A stale part's buffers are kept for the next part all the same.
        match ahead {
            Some(ExplicitPart { generation, mut advection, mut rhs }) if generation == self.generation => {
                std::mem::swap(&mut w.advection, &mut advection);
                std::mem::swap(&mut w.rhs, &mut rhs);
                self.spare_explicit = Some((advection, rhs));
            }
            stale => {
                if let Some(part) = stale {
                    self.spare_explicit = Some((part.advection, part.rhs));
                }
                self.explicit_rhs(&mut w.advection, &mut w.rhs);
            }
        }
        for c in 0..3 {
            let now = &self.vel[c];
            let f = force.map(|f| {
                assert_eq!(f[c].len(), now.len(), "NavierStokes::step: force component {c} has the wrong length");
                f[c].as_slice()
            });
            let r = &mut w.rhs[c];
            if let Some(f) = f {
                r.par_iter_mut().zip(f).for_each(|(r, f)| *r += f);
            }
            if c == 0 && flow_rate.is_some() && self.forcing != 0.0 {
                let c_prev = self.forcing;
                r.par_iter_mut().for_each(|r| *r += c_prev);
            }
            self.layout.add_boundary_data(c, boundary, self.nu, r);
        }
        if let Some(fl) = &self.fluctuations {
            let viscosity = match &self.variable {
                Some(var) => StressViscosity::Field(var.op.viscosity()),
                None => StressViscosity::Uniform(self.nu),
            };
            fl.add_stress_divergence(&self.layout, viscosity, dt, self.steps, &mut w.rhs);
        }
        self.layout.pad(None, &self.pressure, boundary, &mut self.pressure_pad);
        self.layout.subtract_gradient(&self.pressure_pad, 1.0, &mut w.rhs);

        // Viscous solves; with ν(x), the split (α − ν_ref L) ũ = rhs − (A_ν u* + ν_ref L u*).
        match self.variable.as_mut() {
            None => {
                for c in 0..3 {
                    self.solvers[slot][c].solve(&w.rhs[c], &mut w.next[c]);
                }
            }
            Some(var) => {
                let prev = if bdf2 { self.previous.as_ref() } else { None };
                for c in 0..3 {
                    let (now, x) = (&self.vel[c], &mut var.extrapolated[c]);
                    match prev {
                        Some(p) => x.par_iter_mut().zip(now).zip(&p[c]).for_each(|((x, n), p)| *x = 2.0 * n - p),
                        None => x.copy_from_slice(now),
                    }
                }
                var.op.apply(0.0, &var.extrapolated, &mut var.applied);
                for c in 0..3 {
                    let g = self.layout.component[c];
                    apply_operator(&g, self.layout.velocity_bc(c), 0.0, -var.nu_ref, &var.extrapolated[c], &mut w.next[c]);
                    w.rhs[c].par_iter_mut().zip(&var.applied[c]).zip(&w.next[c]).for_each(|((r, a), l)| *r -= a + l);
                    var.solvers[slot][c].solve(&w.rhs[c], &mut w.next[c]);
                }
            }
        }

        // Projection and rotational pressure update pⁿ⁺¹ = pⁿ + φ − ν D ũ.
        self.project_into(&mut w, boundary, alpha);
        self.rotational_pressure(Some(&self.pressure), &w.phi, &w.div, &mut w.pressure);

        // Flow-rate constraint: the correction δc on top of the previous step's c.
        let mut forcing = 0.0;
        let mut forcing_change = 0.0;
        if let Some(q) = flow_rate {
            let delta = self.meet_flow_rate(slot, q, &mut w.next[0]);
            forcing = self.forcing + delta;
            forcing_change = delta;
        }

        // Checks on the new state; a failure leaves the state as it was.
        let info = match self.check(&w.next, &w.pressure, boundary, &mut w.div) {
            Ok(info) => StepInfo { forcing_change, ..info },
            Err(e) => {
                self.work = w;
                return Err(e);
            }
        };

        // Commit, recycling the buffers of the old state as the next step's scratch (they
        // keep it until the next step: what undo_last_step puts back).
        let u = &mut self.undo;
        (u.valid, u.forcing, u.had_previous, u.had_advection_previous) = (true, self.forcing, self.previous.is_some(), self.advection_previous.is_some());
        (u.bdf2, u.constrained, u.forcing_change, u.same_field) = (bdf2, flow_rate.is_some(), forcing_change, true);
        // The old boundary values into the undo's buffer, the new ones into the old one's.
        std::mem::swap(&mut u.boundary, &mut self.boundary);
        let old_vel = std::mem::replace(&mut self.vel, std::mem::take(&mut w.next));
        w.next = self.previous.replace(old_vel).unwrap_or_default();
        w.advection = self.advection_previous.replace(std::mem::take(&mut w.advection)).unwrap_or_default();
        std::mem::swap(&mut self.pressure, &mut w.pressure);
        self.work = w;
        self.boundary.clone_from(boundary);
        self.forcing = forcing;
        self.steps += 1;
        self.generation = next_generation();
        Ok(info)
    }

    /// Makes the last step again with its force changed by `force_change` (m/s², the
    /// layout's unknowns), from its result rather than from the state before it. The step
    /// is affine in its force: the advection, the history, the pressure gradient, the
    /// boundary data, the plasma's random stress and the split's stress of the extrapolated
    /// velocity do not depend on it. So the change is the step's response to
    /// `force_change` alone: the viscous solves, the projection and the pressure update
    /// with homogeneous boundary values, and the flow-rate correction that keeps the
    /// constraint. Equal to [`Self::undo_last_step`] and [`Self::step`] with the new force
    /// up to rounding (tested), at about half the cost: what the coupled fluid side does
    /// for each further exchange of a step that iterates the membrane viscosity through
    /// the plasma. The viscosity field must be the step's (the markers have not moved).
    ///
    /// The new state is checked as a step is. On a failure the step is taken back (the
    /// state is the one before it, as after a failed step made again) and the failure is
    /// returned. `None`, with nothing changed, when there is no step to make again (none
    /// yet, a failed one or an undo since) or the viscosity field was set since.
    ///
    /// # Panics
    /// If `force_change` has the wrong sizes.
    pub fn correct_last_step(&mut self, force_change: &MacVelocity) -> Option<Result<StepInfo, Instability>> {
        if !(self.undo.valid && self.undo.same_field) {
            return None;
        }
        let (bdf2, constrained) = (self.undo.bdf2, self.undo.constrained);
        let slot = usize::from(bdf2);
        let alpha = if bdf2 { 1.5 / self.dt } else { 1.0 / self.dt };
        let homogeneous = BoundaryValues::at_rest(&self.layout);
        let mut w = std::mem::take(&mut self.work);
        // The undo's arrays stay in `w.next`, `w.advection` and `w.pressure`: the change is
        // made in `w.correction`, moved into `w.next` only for the projection.
        let mut d = std::mem::take(&mut w.correction);
        size_velocity(&self.layout, &mut d);
        for c in 0..3 {
            assert_eq!(force_change[c].len(), d[c].len(), "NavierStokes::correct_last_step: force component {c} has the wrong length");
            let solver = match self.variable.as_mut() {
                Some(var) => &mut var.solvers[slot][c],
                None => &mut self.solvers[slot][c],
            };
            solver.solve(&force_change[c], &mut d[c]);
        }
        std::mem::swap(&mut w.next, &mut d);
        self.project_into(&mut w, &homogeneous, alpha);
        std::mem::swap(&mut w.next, &mut d);
        let mut pressure = std::mem::take(&mut self.pressure);
        self.rotational_pressure(None, &w.phi, &w.div, &mut pressure);
        self.pressure = pressure;
        let mut forcing_change = self.undo.forcing_change;
        if constrained {
            // The change keeps the flow rate: it carries none.
            let delta = self.meet_flow_rate(slot, 0.0, &mut d[0]);
            self.forcing += delta;
            forcing_change += delta;
        }
        for (v, d) in self.vel.iter_mut().zip(&d) {
            v.par_iter_mut().zip(d).for_each(|(v, d)| *v += d);
        }
        w.correction = d;
        let (vel, pressure, boundary) = (std::mem::take(&mut self.vel), std::mem::take(&mut self.pressure), std::mem::replace(&mut self.boundary, homogeneous));
        let checked = self.check(&vel, &pressure, &boundary, &mut w.div);
        (self.vel, self.pressure, self.boundary, self.work) = (vel, pressure, boundary, w);
        self.generation = next_generation();
        Some(match checked {
            Ok(info) => {
                self.undo.forcing_change = forcing_change;
                Ok(StepInfo { forcing_change, ..info })
            }
            Err(e) => {
                self.undo_last_step();
                Err(e)
            }
        })
    }

    /// The explicit part of the next step from the current state into `advection` (Nⁿ,
    /// with the current boundary values) and `rhs` (the history minus N*), each sized for
    /// the layout ([`ExplicitPart`]).
    fn explicit_rhs(&mut self, advection: &mut MacVelocity, rhs: &mut MacVelocity) {
        let bdf2 = self.scheme == TimeScheme::Bdf2 && self.previous.is_some();
        let dt = self.dt;
        for c in 0..3 {
            self.layout.pad(Some(c), &self.vel[c], &self.boundary, &mut self.pads[c]);
        }
        self.layout.advection(&self.pads, advection);
        let prev = if bdf2 { self.previous.as_ref() } else { None };
        let adv_old = if bdf2 { self.advection_previous.as_ref() } else { None };
        for c in 0..3 {
            let (now, adv, r) = (&self.vel[c], &advection[c], &mut rhs[c]);
            match (prev.map(|p| p[c].as_slice()), adv_old.map(|a| a[c].as_slice())) {
                (Some(b), Some(o)) => r.par_iter_mut().zip(now).zip(b).zip(adv).zip(o).for_each(|((((r, n), b), a), o)| {
                    *r = (4.0 * n - b) / (2.0 * dt) - (2.0 * a - o);
                }),
                _ => r.par_iter_mut().zip(now).zip(adv).for_each(|((r, n), a)| *r = n / dt - a),
            }
        }
    }

    /// Takes back the last step, bit for bit, if nothing has happened since: the state of
    /// the previous step is still in the scratch buffers the step recycled (uⁿ⁻¹ is the
    /// history, uⁿ⁻² and Nⁿ⁻¹ and pⁿ⁻¹ the scratch), so nothing is copied. Returns false
    /// (and changes nothing) when there is no step to take back: none yet, a failed step
    /// since, or an undo already. The coupled fluid side uses it to write a last good
    /// state of the same step as the cell's when the cell refused the step the plasma made.
    pub fn undo_last_step(&mut self) -> bool {
        if !self.undo.valid {
            return false;
        }
        let Some(old_vel) = self.previous.take() else { return false };
        self.undo.valid = false;
        let u = &mut self.undo;
        let w = &mut self.work;
        let new_vel = std::mem::replace(&mut self.vel, old_vel);
        if u.had_previous {
            self.previous = Some(std::mem::replace(&mut w.next, new_vel));
        } else {
            w.next = new_vel;
        }
        let n_now = self.advection_previous.take();
        if u.had_advection_previous {
            self.advection_previous = Some(std::mem::take(&mut w.advection));
        }
        if let Some(n) = n_now {
            w.advection = n;
        }
        std::mem::swap(&mut self.pressure, &mut w.pressure);
        self.forcing = u.forcing;
        std::mem::swap(&mut self.boundary, &mut u.boundary);
        self.steps -= 1;
        self.generation = next_generation();
        true
    }

    /// The rotational pressure update pⁿ⁺¹ = `base` + φ − ν D ũ into `out` (`base`: pⁿ;
    /// `None`: `out`'s own values), with ν the cells' viscosity field where there is one.
    fn rotational_pressure(&self, base: Option<&[f64]>, phi: &[f64], div: &[f64], out: &mut [f64]) {
        let field = self.variable.as_ref().map(|var| var.op.viscosity().cell());
        let nu = self.nu;
        out.par_iter_mut().enumerate().for_each(|(m, q)| {
            let p = base.map_or(*q, |b| b[m]);
            let nu = field.map_or(nu, |f| f[m]);
            *q = p + phi[m] - nu * div[m];
        });
    }

    /// Adds δc × the step's unit response (slot `slot`) to `u` (the x-velocity) so that its
    /// flow rate becomes `target` (m³/s); returns δc (m/s²).
    ///
    /// # Panics
    /// On a layout that is not periodic in x (no unit response).
    fn meet_flow_rate(&self, slot: usize, target: f64, u: &mut [f64]) -> f64 {
        let response = self.unit_response.as_ref().expect("NavierStokes::step: a flow-rate constraint needs a layout periodic in x");
        let (g, q_unit) = &response[slot];
        let delta = (target - face0_flow_rate(&self.layout, u)) / q_unit;
        u.par_iter_mut().zip(g).for_each(|(u, g)| *u += delta * g);
        delta
    }

    /// Projects `w.next` (with boundary values `boundary`) onto divergence-free fields:
    /// L φ = α D u, u ← u − ∇φ/α; leaves φ in `w.phi` and D u before the projection in
    /// `w.div`.
    fn project_into(&mut self, w: &mut Work, boundary: &BoundaryValues, alpha: f64) {
        let lay = &self.layout;
        for c in 0..3 {
            lay.pad(Some(c), &w.next[c], boundary, &mut self.pads[c]);
        }
        lay.divergence(&self.pads, &mut w.div);
        w.source.par_iter_mut().zip(&w.div).for_each(|(s, d)| *s = -alpha * d);
        self.poisson.solve(&w.source, &mut w.phi);
        lay.pad(None, &w.phi, boundary, &mut self.pressure_pad);
        lay.subtract_gradient(&self.pressure_pad, 1.0 / alpha, &mut w.next);
    }

    /// Projects an arbitrary field `vel` onto the divergence-free fields with the boundary
    /// values `boundary` (the discrete Leray projection of the step); returns max |D u|
    /// before and after.
    pub fn project(&mut self, vel: &mut MacVelocity, boundary: &BoundaryValues) -> (f64, f64) {
        let mut w = std::mem::take(&mut self.work);
        w.ensure(&self.layout);
        std::mem::swap(&mut w.next, vel);
        self.project_into(&mut w, boundary, 1.0);
        let before = max_abs(&w.div);
        for c in 0..3 {
            self.layout.pad(Some(c), &w.next[c], boundary, &mut self.pads[c]);
        }
        self.layout.divergence(&self.pads, &mut w.div);
        let after = max_abs(&w.div);
        std::mem::swap(&mut w.next, vel);
        self.work = w;
        (before, after)
    }

    /// The three checks of a step on a candidate state.
    fn check(&mut self, next: &MacVelocity, pressure: &[f64], boundary: &BoundaryValues, div: &mut [f64]) -> Result<StepInfo, Instability> {
        let lay = &self.layout;
        for (c, comp) in next.iter().enumerate() {
            if let Some(m) = first_non_finite(comp) {
                let [i, j, k] = lay.component[c].ijk(m);
                return Err(Instability {
                    check: "finite values",
                    detail: format!("{} = {} at {} index ({i}, {j}, {k}), {}", COMPONENT[c], comp[m], COMPONENT[c], self.where_is(c, m)),
                });
            }
        }
        if let Some(m) = first_non_finite(pressure) {
            let [i, j, k] = lay.cells.ijk(m);
            return Err(Instability { check: "finite values", detail: format!("p = {} at cell ({i}, {j}, {k})", pressure[m]) });
        }
        let mut courant = 0.0;
        let mut worst = (0.0, 0usize, 0usize);
        let mut u_max = 0.0f64;
        let mut cell_reynolds = 0.0f64;
        let mut speed2 = 0.0;
        for (c, comp) in next.iter().enumerate() {
            let (m, v) = arg_max_abs(comp);
            let term = v * self.dt / lay.cells.h[c];
            courant += term;
            u_max = u_max.max(v);
            cell_reynolds = cell_reynolds.max(v * lay.cells.h[c] / self.nu);
            speed2 += v * v;
            if term > worst.0 {
                worst = (term, c, m);
            }
        }
        let damping = speed2 * self.dt / self.nu;
        let viscous_control = cell_reynolds <= MAX_CELL_REYNOLDS && damping <= MAX_ADVECTIVE_DIFFUSIVE;
        if self.check_advective_limit && courant > MAX_COURANT && !viscous_control {
            let (term, c, m) = worst;
            let [i, j, k] = lay.component[c].ijk(m);
            let dt_ok =
                (self.dt * MAX_COURANT / courant).max(if cell_reynolds <= MAX_CELL_REYNOLDS { self.dt * MAX_ADVECTIVE_DIFFUSIVE / damping } else { 0.0 });
            return Err(Instability {
                check: "CFL",
                detail: format!(
                    "Courant number Σ max|u_c| Δt/h_c = {courant:.3} > {MAX_COURANT} (Δt = {:.3e} s) and viscosity does not control the explicit advection (cell Reynolds number {cell_reynolds:.3} (≤ {MAX_CELL_REYNOLDS} needed), |u|²Δt/ν = {damping:.3} (≤ {MAX_ADVECTIVE_DIFFUSIVE} needed)); the largest Courant term {term:.3} is |{}| = {:.4e} m/s at {} index ({i}, {j}, {k}), {}; reduce the time step below {dt_ok:.3e} s",
                    self.dt,
                    COMPONENT[c],
                    next[c][m].abs(),
                    COMPONENT[c],
                    self.where_is(c, m),
                ),
            });
        }
        for c in 0..3 {
            lay.pad(Some(c), &next[c], boundary, &mut self.pads[c]);
        }
        lay.divergence(&self.pads, div);
        let (m, max_div) = arg_max_abs(div);
        let h_min = lay.cells.h.iter().cloned().fold(f64::INFINITY, f64::min);
        let scale = (u_max + boundary_speed(boundary)) / h_min;
        if max_div > MAX_RELATIVE_DIVERGENCE * scale && max_div > 0.0 {
            let [i, j, k] = lay.cells.ijk(m);
            return Err(Instability {
                check: "divergence",
                detail: format!(
                    "max |div u| = {max_div:.3e} 1/s at cell ({i}, {j}, {k}) after projection, {:.1e} × max|u|/h (accepted ≤ {MAX_RELATIVE_DIVERGENCE:e})",
                    max_div / scale
                ),
            });
        }
        Ok(StepInfo { max_divergence: max_div, courant, forcing_change: 0.0 })
    }

    /// Physical position of unknown `m` of component `c`, for messages.
    fn where_is(&self, c: usize, m: usize) -> String {
        let x = self.position(c, m);
        format!("x = ({:.4e}, {:.4e}, {:.4e}) m", x[0], x[1], x[2])
    }

    /// Physical position (m) of unknown `m` of component `c`, the box corner at the origin.
    pub fn position(&self, c: usize, m: usize) -> [f64; 3] {
        self.layout.position(c, self.layout.component[c].ijk(m))
    }

    /// Max |D u| of the current state (1/s).
    pub fn max_divergence(&mut self) -> f64 {
        for c in 0..3 {
            self.layout.pad(Some(c), &self.vel[c], &self.boundary, &mut self.pads[c]);
        }
        let mut div = vec![0.0; self.layout.cells.len()];
        self.layout.divergence(&self.pads, &mut div);
        div.iter().fold(0.0f64, |m, d| m.max(d.abs()))
    }

    /// Flow rate through the face x = i (m³/s), i = 0..n_x, of the current state.
    pub fn flow_rate_at(&mut self, i: usize) -> f64 {
        self.flow_rates_at([i])[0]
    }

    /// Flow rates through several x-faces (m³/s), padding u once.
    pub fn flow_rates_at<const N: usize>(&mut self, faces: [usize; N]) -> [f64; N] {
        self.layout.pad(Some(0), &self.vel[0], &self.boundary, &mut self.pads[0]);
        faces.map(|i| self.layout.flow_rate_at(&self.pads[0], i))
    }

    /// The pressure in Pa for density `rho` (kg/m³), cells.
    pub fn pressure_pa(&self, rho: f64) -> Vec<f64> {
        self.pressure.iter().map(|p| rho * p).collect()
    }

    /// Mean pressure drop along x over the whole length L_x (Pa) for density `rho`:
    /// periodic x: ρ c L_x from the flow-rate forcing; inflow/outflow: the difference of
    /// the cross-section means of the first and last cell layers, scaled by
    /// L_x/(L_x − h_x) to the full length (exact for a linear pressure).
    pub fn pressure_drop(&self, rho: f64) -> f64 {
        let g = &self.layout.cells;
        let [nx, ny, nz] = g.n;
        match self.layout.kinds[0] {
            AxisKind::InflowOutflow if nx >= 2 => {
                let layer =
                    |i: usize| (0..nz).flat_map(|k| (0..ny).map(move |j| (j, k))).map(|(j, k)| self.pressure[g.idx(i, j, k)]).sum::<f64>() / (ny * nz) as f64;
                rho * (layer(0) - layer(nx - 1)) * nx as f64 / (nx as f64 - 1.0)
            }
            AxisKind::InflowOutflow => 0.0,
            _ => rho * self.forcing * g.extent()[0],
        }
    }
}

/// The u, v, w transform solvers of `layout` at viscosity `nu` for the BE [0] and BDF2 [1]
/// coefficients of step `dt`.
fn velocity_solvers(layout: &MacLayout, dt: f64, nu: f64) -> Result<[[HelmholtzSolver; 3]; 2], FluidError> {
    let build = |alpha: f64| -> Result<[HelmholtzSolver; 3], FluidError> {
        let solver = |c: usize| HelmholtzSolver::new(layout.component[c], layout.velocity_bc(c), alpha, nu);
        Ok([solver(0)?, solver(1)?, solver(2)?])
    };
    Ok([build(1.0 / dt)?, build(1.5 / dt)?])
}

/// Largest boundary speed (m/s), so that a divergence check of a field at rest between
/// moving walls has a scale.
fn boundary_speed(bv: &BoundaryValues) -> f64 {
    let walls = bv.wall.iter().flatten().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    bv.inflow.iter().fold(walls, |m, v| m.max(v.abs()))
}

/// Flow rate through the face x = 0 of a layout periodic in x (array index 0 along x).
fn face0_flow_rate(lay: &MacLayout, u: &[f64]) -> f64 {
    let g = &lay.component[0];
    let [nx, ny, nz] = g.n;
    u.iter().step_by(nx).take(ny * nz).sum::<f64>() * g.h[1] * g.h[2]
}

/// The fully developed inflow profile f(y, z) of a walled cross-section with mean 1: the
/// discrete solution of −L_yz f = const with f = 0 on the walls (the 2-D duct problem at
/// the u points of the inlet face), so that a channel fed with U f is x-independent to
/// round-off when fully developed. n_y × n_z values, y fastest.
pub fn developed_profile(cells: &crate::Grid) -> Result<Vec<f64>, FluidError> {
    use crate::transforms::Bc;
    let [_, ny, nz] = cells.n;
    let plane = crate::Grid::new([1, ny, nz], cells.h)?;
    let mut solver = HelmholtzSolver::new(plane, [Bc::Periodic, Bc::DirichletFace, Bc::DirichletFace], 0.0, 1.0)?;
    let mut f = vec![0.0; ny * nz];
    solver.solve(&vec![1.0; ny * nz], &mut f);
    let mean = f.iter().sum::<f64>() / f.len() as f64;
    Ok(f.iter().map(|v| v / mean).collect())
}
