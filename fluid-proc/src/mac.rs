//! Staggered MAC discretisation of a channel that is periodic in x with no-slip walls at
//! y = 0, L_y and z = 0, L_z (the `periodic-channel` domain of the fluid issue), and its
//! Stokes step: implicit viscosity (backward Euler or BDF2) by exact Helmholtz solves,
//! projection to a divergence-free field by an exact Poisson solve, and a flow-rate
//! constraint Q(t) = U(t) L_y L_z met to round-off.
//!
//! Layout (cells n = [n_x, n_y, n_z], spacing h, x fastest in every array):
//! - u at x-faces x = i h_x (i = 0..n_x, periodic), cell-centred in y and z: n_x × n_y × n_z;
//! - v at interior y-faces y = j h_y (j = 1..n_y−1; the wall faces carry v = 0): n_x × (n_y−1) × n_z;
//! - w at interior z-faces: n_x × n_y × (n_z−1);
//! - p at cell centres: n_x × n_y × n_z.
//!
//! With these operators D·G is the 7-point Laplacian with Neumann walls, so the projected
//! field is divergence-free to solver precision. Advection is not in this step yet (the
//! channel regime has Re ≈ 0.01–0.04; it comes with the full Navier–Stokes step).

use crate::transforms::{Bc, HelmholtzSolver};
use crate::{FluidError, Grid};

/// Time integration of the viscous term.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeScheme {
    /// Backward Euler: first order.
    BackwardEuler,
    /// Second-order backward differentiation (the first step is backward Euler).
    Bdf2,
}

/// Velocity components of a MAC field.
#[derive(Clone, Debug, PartialEq)]
pub struct MacVelocity {
    /// x-velocity at x-faces (m/s).
    pub u: Vec<f64>,
    /// y-velocity at interior y-faces (m/s).
    pub v: Vec<f64>,
    /// z-velocity at interior z-faces (m/s).
    pub w: Vec<f64>,
}

/// The grids of the four unknowns of a periodic channel.
#[derive(Clone, Debug)]
pub struct ChannelGrids {
    /// Cells of the channel.
    pub cells: Grid,
    /// Grid of u (same dims as the cells).
    pub u: Grid,
    /// Grid of v (n_y − 1 interior faces in y).
    pub v: Grid,
    /// Grid of w (n_z − 1 interior faces in z).
    pub w: Grid,
}

impl ChannelGrids {
    /// Grids for `cells`; needs at least 2 cells across y and z.
    pub fn new(cells: Grid) -> Result<Self, FluidError> {
        let [nx, ny, nz] = cells.n;
        if ny < 2 || nz < 2 {
            return Err(FluidError::InvalidGrid(format!(
                "a walled channel needs at least 2 cells across y and z, got {ny} × {nz}"
            )));
        }
        Ok(ChannelGrids {
            u: cells.clone(),
            v: Grid::new([nx, ny - 1, nz], cells.h)?,
            w: Grid::new([nx, ny, nz - 1], cells.h)?,
            cells,
        })
    }

    /// A zero velocity field of the right sizes.
    pub fn zero_velocity(&self) -> MacVelocity {
        MacVelocity { u: vec![0.0; self.u.len()], v: vec![0.0; self.v.len()], w: vec![0.0; self.w.len()] }
    }

    /// Cell-centred divergence of `vel` (1/s); wall faces carry zero normal velocity.
    pub fn divergence(&self, vel: &MacVelocity, div: &mut [f64]) {
        let g = &self.cells;
        let [nx, ny, nz] = g.n;
        let [hx, hy, hz] = g.h;
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let ip = (i + 1) % nx;
                    let du = vel.u[g.idx(ip, j, k)] - vel.u[g.idx(i, j, k)];
                    let v_hi = if j + 1 < ny { vel.v[self.v.idx(i, j, k)] } else { 0.0 };
                    let v_lo = if j > 0 { vel.v[self.v.idx(i, j - 1, k)] } else { 0.0 };
                    let w_hi = if k + 1 < nz { vel.w[self.w.idx(i, j, k)] } else { 0.0 };
                    let w_lo = if k > 0 { vel.w[self.w.idx(i, j, k - 1)] } else { 0.0 };
                    div[g.idx(i, j, k)] = du / hx + (v_hi - v_lo) / hy + (w_hi - w_lo) / hz;
                }
            }
        }
    }

    /// Subtracts `scale` × ∇φ (φ cell-centred) from the face velocities.
    pub fn subtract_gradient(&self, phi: &[f64], scale: f64, vel: &mut MacVelocity) {
        let g = &self.cells;
        let [nx, ny, nz] = g.n;
        let [hx, hy, hz] = g.h;
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let im = (i + nx - 1) % nx;
                    vel.u[g.idx(i, j, k)] -= scale * (phi[g.idx(i, j, k)] - phi[g.idx(im, j, k)]) / hx;
                    if j + 1 < ny {
                        vel.v[self.v.idx(i, j, k)] -= scale * (phi[g.idx(i, j + 1, k)] - phi[g.idx(i, j, k)]) / hy;
                    }
                    if k + 1 < nz {
                        vel.w[self.w.idx(i, j, k)] -= scale * (phi[g.idx(i, j, k + 1)] - phi[g.idx(i, j, k)]) / hz;
                    }
                }
            }
        }
    }

    /// Volume flow rate through the plane x = 0 (m³/s).
    pub fn flow_rate(&self, vel: &MacVelocity) -> f64 {
        let g = &self.cells;
        let [_, ny, nz] = g.n;
        let da = g.h[1] * g.h[2];
        (0..nz).flat_map(|k| (0..ny).map(move |j| (j, k))).map(|(j, k)| vel.u[g.idx(0, j, k)]).sum::<f64>() * da
    }
}

/// Boundary conditions of each unknown's Helmholtz/Poisson problem.
const U_BC: [Bc; 3] = [Bc::Periodic, Bc::DirichletFace, Bc::DirichletFace];
const V_BC: [Bc; 3] = [Bc::Periodic, Bc::DirichletNode, Bc::DirichletFace];
const W_BC: [Bc; 3] = [Bc::Periodic, Bc::DirichletFace, Bc::DirichletNode];
const P_BC: [Bc; 3] = [Bc::Periodic, Bc::NeumannFace, Bc::NeumannFace];

/// Projection onto divergence-free fields: u ← u − ∇φ with L_h φ = D u.
pub struct Projection {
    grids: ChannelGrids,
    poisson: HelmholtzSolver,
    div: Vec<f64>,
    phi: Vec<f64>,
}

impl Projection {
    /// The projection for a channel.
    pub fn new(grids: ChannelGrids) -> Result<Self, FluidError> {
        let n = grids.cells.len();
        // (0·I − 1·L_h) φ = −D u: the transform solver's sign convention.
        let poisson = HelmholtzSolver::new(grids.cells.clone(), P_BC, 0.0, 1.0)?;
        Ok(Projection { grids, poisson, div: vec![0.0; n], phi: vec![0.0; n] })
    }

    /// Makes `vel` divergence-free (in place); returns the max |div| before projection.
    pub fn project(&mut self, vel: &mut MacVelocity) -> f64 {
        self.grids.divergence(vel, &mut self.div);
        let before = self.div.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        self.div.iter_mut().for_each(|d| *d = -*d);
        self.poisson.solve(&self.div, &mut self.phi);
        self.grids.subtract_gradient(&self.phi, 1.0, vel);
        before
    }

    /// Max |div| of `vel` (1/s).
    pub fn max_divergence(&mut self, vel: &MacVelocity) -> f64 {
        self.grids.divergence(vel, &mut self.div);
        self.div.iter().fold(0.0f64, |m, d| m.max(d.abs()))
    }
}

/// The Stokes step of a flow-rate-driven periodic channel.
pub struct StokesChannel {
    /// The grids.
    pub grids: ChannelGrids,
    /// Kinematic viscosity ν (m²/s).
    pub nu: f64,
    /// Time step (s).
    pub dt: f64,
    /// Scheme for the viscous term.
    pub scheme: TimeScheme,
    /// Current velocity.
    pub vel: MacVelocity,
    previous: Option<MacVelocity>,
    /// Helmholtz solvers of u, v, w for the backward-Euler [0] and BDF2 [1] coefficients.
    solvers: [[HelmholtzSolver; 3]; 2],
    projection: Projection,
    /// Response of one step to a unit uniform x-forcing (BE and BDF2 coefficient): adding
    /// c × this field changes the flow rate without breaking no-slip or incompressibility
    /// (it is x-independent and along x), with the flow rate it carries.
    unit_response: [(Vec<f64>, f64); 2],
    forcing: f64,
    steps: u64,
}

impl StokesChannel {
    /// A channel at rest.
    pub fn new(cells: Grid, nu: f64, dt: f64, scheme: TimeScheme) -> Result<Self, FluidError> {
        if !(nu > 0.0 && nu.is_finite() && dt > 0.0 && dt.is_finite()) {
            return Err(FluidError::InvalidCoefficients(format!("ν = {nu} m²/s and dt = {dt} s must be positive")));
        }
        let grids = ChannelGrids::new(cells)?;
        let projection = Projection::new(grids.clone())?;
        let build = |alpha: f64| -> Result<[HelmholtzSolver; 3], FluidError> {
            Ok([
                HelmholtzSolver::new(grids.u.clone(), U_BC, alpha, nu)?,
                HelmholtzSolver::new(grids.v.clone(), V_BC, alpha, nu)?,
                HelmholtzSolver::new(grids.w.clone(), W_BC, alpha, nu)?,
            ])
        };
        let mut solvers = [build(1.0 / dt)?, build(1.5 / dt)?];
        let unit_response = [0usize, 1].map(|slot| {
            let mut g = vec![0.0; grids.u.len()];
            solvers[slot][0].solve(&vec![1.0; grids.u.len()], &mut g);
            let vel = MacVelocity { u: g, v: vec![0.0; grids.v.len()], w: vec![0.0; grids.w.len()] };
            let q = grids.flow_rate(&vel);
            (vel.u, q)
        });
        Ok(StokesChannel {
            vel: grids.zero_velocity(),
            previous: None,
            solvers,
            projection,
            unit_response,
            grids,
            nu,
            dt,
            scheme,
            forcing: 0.0,
            steps: 0,
        })
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Advances one step with the flow rate `flow_rate` (m³/s) imposed at the new time, or
    /// no constraint when `None` (a freely decaying field).
    pub fn step(&mut self, flow_rate: Option<f64>) {
        let bdf2 = self.scheme == TimeScheme::Bdf2 && self.previous.is_some();
        let slot = usize::from(bdf2);
        // BDF2: (3uⁿ⁺¹ − 4uⁿ + uⁿ⁻¹)/(2dt) = ν L uⁿ⁺¹; BE: (uⁿ⁺¹ − uⁿ)/dt = ν L uⁿ⁺¹.
        let dt = self.dt;
        let rhs = |now: &[f64], before: Option<&[f64]>| -> Vec<f64> {
            match before {
                Some(b) => now.iter().zip(b).map(|(n, b)| (4.0 * n - b) / (2.0 * dt)).collect(),
                None => now.iter().map(|n| n / dt).collect(),
            }
        };
        let prev = if bdf2 { self.previous.as_ref() } else { None };
        let mut next = self.grids.zero_velocity();
        let [su, sv, sw] = &mut self.solvers[slot];
        su.solve(&rhs(&self.vel.u, prev.map(|p| p.u.as_slice())), &mut next.u);
        sv.solve(&rhs(&self.vel.v, prev.map(|p| p.v.as_slice())), &mut next.v);
        sw.solve(&rhs(&self.vel.w, prev.map(|p| p.w.as_slice())), &mut next.w);
        self.projection.project(&mut next);
        if let Some(q) = flow_rate {
            let (g, q_unit) = &self.unit_response[slot];
            let c = (q - self.grids.flow_rate(&next)) / q_unit;
            next.u.iter_mut().zip(g).for_each(|(u, g)| *u += c * g);
            self.forcing = c;
        } else {
            self.forcing = 0.0;
        }
        self.previous = Some(std::mem::replace(&mut self.vel, next));
        self.steps += 1;
    }

    /// The forcing coefficient c of the last step (m/s², SI): the uniform x-acceleration
    /// that the flow-rate constraint added (the added field is c × the one-step response
    /// to a unit acceleration). It is the body force per unit mass of a mean pressure
    /// gradient: −dp/dx = ρ c, so the pressure drop over the periodic length is
    /// Δp = ρ c L_x. Zero before the first step and after an unconstrained step.
    pub fn forcing(&self) -> f64 {
        self.forcing
    }

    /// Max |div| of the current field (1/s).
    pub fn max_divergence(&mut self) -> f64 {
        self.projection.max_divergence(&self.vel)
    }
}
