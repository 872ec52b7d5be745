//! Fluctuating hydrodynamics on the MAC grid: the Landau–Lifshitz random stress of the
//! plasma, discretised so that the discrete fluctuation–dissipation balance holds for the
//! discrete viscous operator (Balboa Usabiaga et al. 2012, "Staggered schemes for
//! fluctuating hydrodynamics"; Delong et al. 2014 for the immersed boundary).
//!
//! # The stress
//! The momentum equation gains ∇·Σ with ⟨Σ_ij(x,t) Σ_kl(x',t')⟩ = 2 k_BT μ (δ_ik δ_jl +
//! δ_il δ_jk) δ(x − x') δ(t − t'). One step of Δt on cells of volume ΔV = h_x h_y h_z
//! draws, at the places where the stress form −∇·[μ(∇u + ∇uᵀ)] of
//! [`crate::variable_viscosity`] keeps its stresses:
//! - normal stresses at the cell centres: Σ_cc = √(4 μ_c k_BT/(ΔV Δt)) ξ;
//! - shear stresses on the cell edges: Σ_cd = Σ_dc = √(2 μ_e k_BT/(ΔV Δt)) ξ, with μ_e the
//!   edge viscosity of the stress form; an edge on one wall takes √2 × (its strain is one-sided,
//!   2u₀/h, over half a control volume: the stress form's weight 2 of the wall link), an
//!   edge on two walls (a corner) none, as the stress form carries no stress there;
//!
//! ξ independent with zero mean and unit variance, and adds its divergence, each velocity
//! row the difference of its stresses over its own control volume, divided by ρ (the step
//! takes accelerations). With B the strains and M the viscosities of the stress form,
//! A = Bᵀ M B, the random force is Bᵀ M^½ ξ √(2k_BT/(ΔV Δt)): its covariance is exactly
//! 2k_BT A/(ΔV Δt), the discrete fluctuation–dissipation theorem for the operator the step
//! inverts. With a constant μ, A differs from −μ L_h by the grad-div term, which the
//! projection removes, so the same holds for the transform solvers' Laplacian.
//!
//! **What that gives, tested** (`fluid-proc/tests/fluid/fluctuations.rs`):
//! - at rest in a periodic box with backward Euler, every divergence-free Fourier mode of
//!   discrete decay rate λ_k holds ⟨|û|²⟩ = k_BT/(ρ ΔV) / (1 + λ_k Δt/2) per velocity
//!   unknown, the exact stationary variance of the scheme (→ equipartition as Δt → 0);
//! - between walls, at λ_max Δt ≪ 1, k_BT/(ρ ΔV) per divergence-free degree of freedom;
//! - the long-time diffusion of anything that moves with the interpolated velocity is
//!   k_BT × its mobility, for any Δt (the scheme's zero-frequency response is the Stokes
//!   solution): a spherical shell of markers diffuses as k_BT M, with M its mobility
//!   measured by a deterministic Stokes solve, and M against Stokes with Hasimoto's
//!   periodic correction.
//!
//! ξ is uniform on ±√3 (the DPD choice: only the second moments enter the balance, and the
//! displacement over many steps is Gaussian), drawn from the counter-based `streams`
//! crate keyed by (seed, step, row of the stress array, stream), so a run is
//! bit-reproducible for a seed, independent of the thread count, and the step count is the
//! noise's whole state (checkpoints need nothing more).
//!
//! Supported on periodic and walled axes (the periodic channel, the shear box, a periodic
//! box); an inflow/outflow axis is refused: the do-nothing outflow's operator is symmetric
//! only in a weighted inner product that this assembly does not carry.

use rayon::prelude::*;

use crate::mac::{AxisKind, MacLayout, MacVelocity};
use crate::stress::{edge_dims, walls_at, StressArrays};
use crate::variable_viscosity::ViscosityField;
use crate::FluidError;
use scene::units::BOLTZMANN;

/// Stream tags of the six stress arrays (the cell side's tags are below 16).
const STREAM_BASE: u64 = 0x5F10_0000;

/// The random stress of one fluid at one temperature.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThermalFluctuations {
    /// k_BT/ρ (m⁵/s²): the thermal energy over the plasma's density.
    pub kt_over_rho: f64,
    /// The run's seed.
    pub seed: u64,
}

/// The viscosity the stress amplitudes take: constant, or the variable field the step
/// uses (kinematic, m²/s, [`ViscosityField`]'s cells and edges).
#[derive(Clone, Copy, Debug)]
pub enum StressViscosity<'a> {
    /// A constant kinematic viscosity (m²/s).
    Uniform(f64),
    /// The step's variable field (kinematic values).
    Field(&'a ViscosityField),
}

impl ThermalFluctuations {
    /// The random stress at `temperature_k` (K) of a fluid of density `density` (kg/m³).
    pub fn new(temperature_k: f64, density: f64, seed: u64) -> Result<Self, FluidError> {
        if !(temperature_k > 0.0 && temperature_k.is_finite() && density > 0.0 && density.is_finite()) {
            return Err(FluidError::InvalidCoefficients(format!(
                "thermal fluctuations need a positive finite temperature and density, got {temperature_k} K and {density} kg/m³"
            )));
        }
        Ok(ThermalFluctuations { kt_over_rho: BOLTZMANN * temperature_k / density, seed })
    }

    /// Whether `layout` is supported (periodic and walled axes only); the error says why not.
    pub fn check_layout(layout: &MacLayout) -> Result<(), FluidError> {
        match layout.kinds.iter().position(|k| *k == AxisKind::InflowOutflow) {
            None => Ok(()),
            Some(a) => Err(FluidError::InvalidCoefficients(format!(
                "thermal fluctuations are implemented for periodic and walled axes, not the inflow/outflow axis {a} (use a periodic channel)"
            ))),
        }
    }

    /// Adds the divergence of step `step`'s random stress, divided by ρ (m/s²), to `out`
    /// (the step's body acceleration at the velocity unknowns) for a step of `dt` (s).
    ///
    /// # Panics
    /// On an inflow/outflow layout ([`Self::check_layout`]), if `out` does not have the
    /// layout's sizes, or if a viscosity field does not match the layout.
    pub fn add_stress_divergence(&self, layout: &MacLayout, viscosity: StressViscosity<'_>, dt: f64, step: u64, out: &mut MacVelocity) {
        Self::check_layout(layout).expect("ThermalFluctuations::add_stress_divergence");
        let cells = layout.cells;
        let dv: f64 = cells.h.iter().product();
        let base = self.kt_over_rho / (dv * dt);
        // ν at flat index m of the cells (`None`) or of the edges of pair p.
        let nu = |array: Option<usize>, m: usize| match viscosity {
            StressViscosity::Uniform(nu) => nu,
            StressViscosity::Field(f) => array.map_or(f.cell(), |p| f.edges()[p])[m],
        };
        if let StressViscosity::Field(f) = viscosity {
            assert_eq!(f.kinds(), layout.kinds, "the viscosity field's kinds do not match the layout");
        }
        // Normal stresses Σ_cc at the cell centres.
        let normal = [0, 1, 2].map(|c| self.draw(step, c as u64, cells.n, |m, _| (4.0 * base * nu(None, m)).sqrt()));
        // Shear stresses Σ_cd on the edges.
        let shear = [0, 1, 2].map(|p| {
            self.draw(step, 3 + p as u64, edge_dims(layout, p), |m, q| {
                let nu = nu(Some(p), m);
                match walls_at(layout, p, q) {
                    0 => (2.0 * base * nu).sqrt(),
                    1 => (4.0 * base * nu).sqrt(),
                    _ => 0.0,
                }
            })
        });
        StressArrays { normal, shear }.add_divergence(layout, 1.0, out);
    }

    /// One stress array of `dims` (x fastest) with the amplitude `amp(flat index, point)`
    /// times a unit-variance draw of stream `tag`, one key per x-row.
    fn draw(&self, step: u64, tag: u64, dims: [usize; 3], amp: impl Fn(usize, [usize; 3]) -> f64 + Sync) -> Vec<f64> {
        let mut v = vec![0.0; dims.iter().product()];
        v.par_chunks_mut(dims[0]).enumerate().for_each(|(row, out)| {
            let key = streams::key(self.seed, step, row, row, STREAM_BASE + tag);
            let (j, k) = (row % dims[1], row / dims[1]);
            for (i, x) in out.iter_mut().enumerate() {
                let m = i + dims[0] * row;
                *x = amp(m, [i, j, k]) * streams::unit_uniform(key, i as u64);
            }
        });
        v
    }
}
