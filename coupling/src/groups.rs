//! The dimensionless groups of a coupled scene, as the paper defines them (Akerkouch & Le;
//! `shared/reference/PHYSICS.md` §1.9 for where the paper is inconsistent). `rbc check`
//! prints them and the cell's report in `summary.json` carries them, so a scene that
//! claims to be a paper case can be compared with the paper's case table.
//!
//! With U the bulk velocity scale of the inflow ([`fluid_proc::Waveform::peak_velocity`]:
//! the plateau ψ0 of I0, the forward ψ_f of the stepwise, the amplitude of the sinusoids;
//! in the shear box the wall speed γ̇ L_z/2), γ̄ = U/L_z the paper's mean shear rate (L_z the
//! channel height; in the shear box its rate |γ̇|), A0 the membrane's area,
//! R0 = √(A0/4π), μ the plasma's viscosity, μ0 the shear modulus, L_s = 8 µm:
//!
//! | group | formula | the paper |
//! |---|---|---|
//! | Ca | μ γ̄ R0 / μ0 | the I0 rows' "Ca^f" (0.12 croissant, 0.37 slipper); never written as an equation |
//! | Ca^f | 4 U L_s t_R / L_z², t_R = L_s μ/(2μ0) | its equation, and the stepwise rows (Channel 3 rows are 1.2× off it: report both); channels only |
//! | λ | μ_interior / μ | 5 |
//! | χ | √(A0/π) / L_z | its definition; the text also uses 8 µm / L_z ([`DimensionlessGroups::chi_8um`]) |
//! | Bq | η_m / (μ R0), η_m the 2-D membrane viscosity | not in the paper (CELL-IN-FLOW.md §1) |
//! | Re_f | ρ U L_s / μ | its "Re_f" (1.34e-2 for U3, rounded up from 1.333e-2); `rbc check`'s fluid section prints U L_y/ν besides |

use cell_proc::coupled::CoupledMembrane;
use fluid_proc::waveform::PAPER_LENGTH_SCALE;
use scene::Scene;
use serde::Serialize;

use crate::plan::{parts, CouplingPlan, PlanError};

/// The SI quantities the groups are made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupInputs {
    /// Plasma viscosity μ (Pa s).
    pub plasma_viscosity_pa_s: f64,
    /// Plasma density ρ (kg/m³).
    pub plasma_density_kg_m3: f64,
    /// Membrane shear modulus μ0 (N/m).
    pub shear_modulus_n_m: f64,
    /// 2-D membrane viscosity η_m (Pa s m).
    pub membrane_viscosity_pa_s_m: f64,
    /// Membrane area A0 (m²).
    pub membrane_area_m2: f64,
    /// Channel height L_z (m).
    pub channel_height_m: f64,
    /// Velocity scale U (m/s).
    pub velocity_m_s: f64,
    /// Mean shear rate γ̄ (1/s).
    pub shear_rate_1_s: f64,
    /// Viscosity ratio λ (interior over plasma).
    pub viscosity_ratio: f64,
}

/// The groups ([module docs](self)), with the scales they were made of.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DimensionlessGroups {
    /// U (m/s).
    pub velocity_m_s: f64,
    /// γ̄ (1/s): U / L_z in the channels, |γ̇| in the shear box.
    pub shear_rate_1_s: f64,
    /// R0 = √(A0/4π) (m).
    pub r0_m: f64,
    /// Ca = μ γ̄ R0 / μ0.
    pub ca: f64,
    /// Ca^f = 2 μ U L_s² / (μ0 L_z²).
    pub ca_f: f64,
    /// λ.
    pub lambda: f64,
    /// χ = √(A0/π) / L_z.
    pub chi: f64,
    /// 8 µm / L_z (the confinement the paper's text quotes for Channels 2 and 3).
    pub chi_8um: f64,
    /// Bq = η_m / (μ R0).
    pub bq: f64,
    /// Re_f = ρ U L_s / μ.
    pub re: f64,
}

impl DimensionlessGroups {
    /// The groups of `q`.
    pub fn of(q: &GroupInputs) -> Self {
        let (mu, mu0, lz, u) = (q.plasma_viscosity_pa_s, q.shear_modulus_n_m, q.channel_height_m, q.velocity_m_s);
        let ls = PAPER_LENGTH_SCALE;
        let r0 = (q.membrane_area_m2 / (4.0 * std::f64::consts::PI)).sqrt();
        let shear_rate = q.shear_rate_1_s;
        let relaxation = ls * mu / (2.0 * mu0);
        DimensionlessGroups {
            velocity_m_s: u,
            shear_rate_1_s: shear_rate,
            r0_m: r0,
            ca: mu * shear_rate * r0 / mu0,
            ca_f: 4.0 * u * ls * relaxation / (lz * lz),
            lambda: q.viscosity_ratio,
            chi: 2.0 * r0 / lz,
            // The text's 8 µm is L_s (PHYSICS.md §1.9).
            chi_8um: ls / lz,
            bq: q.membrane_viscosity_pa_s_m / (mu * r0),
            re: q.plasma_density_kg_m3 * u * ls / mu,
        }
    }

    /// One line for `rbc check` and the logs.
    pub fn line(&self) -> String {
        format!(
            "Ca = {:.4} (mu gamma R0/mu0), Ca^f = {:.4} (the paper's equation), lambda = {:.3}, chi = {:.3} (sqrt(A0/pi)/L_z; 8 um/L_z = {:.3}), Bq = {:.3}, Re_f = {:.3e} (rho U L_s/mu; U = {:.4} mm/s, gamma = {:.4} 1/s, R0 = {:.3} um)",
            self.ca,
            self.ca_f,
            self.lambda,
            self.chi,
            self.chi_8um,
            self.bq,
            self.re,
            self.velocity_m_s * 1e3,
            self.shear_rate_1_s,
            self.r0_m * 1e6
        )
    }
}

/// The groups of a coupled scene at its plan: U and γ̄ the plan's (from the scene's drive,
/// [`CouplingPlan::peak_velocity_m_s`], [`CouplingPlan::peak_shear_rate_1_s`]), A0 from
/// the plan's membrane, λ the plan's.
pub fn of_scene(scene: &Scene, plan: &CouplingPlan, membrane: &CoupledMembrane) -> Result<DimensionlessGroups, PlanError> {
    let (cell, f, _) = parts(scene)?;
    let lz = f.height.si();
    let model = &membrane.solver().model;
    Ok(DimensionlessGroups::of(&GroupInputs {
        plasma_viscosity_pa_s: plan.plasma_viscosity_pa_s,
        plasma_density_kg_m3: plan.plasma_density_kg_m3,
        shear_modulus_n_m: cell.shear_modulus.si(),
        membrane_viscosity_pa_s_m: cell.membrane_viscosity.si(),
        membrane_area_m2: model.membrane.a0 * model.units.length_m.powi(2),
        channel_height_m: lz,
        velocity_m_s: plan.peak_velocity_m_s,
        shear_rate_1_s: plan.peak_shear_rate_1_s,
        viscosity_ratio: plan.viscosity_ratio,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's cell (A0 = 135 µm², μ0 = 6.3 µN/m, η_m = 22 mPa s × 1 µm) in plasma of
    /// 1.2 mPa s.
    fn paper(velocity_m_s: f64, channel_height_m: f64) -> DimensionlessGroups {
        DimensionlessGroups::of(&GroupInputs {
            plasma_viscosity_pa_s: 1.2e-3,
            plasma_density_kg_m3: 1000.0,
            shear_modulus_n_m: 6.3e-6,
            membrane_viscosity_pa_s_m: 2.2e-8,
            membrane_area_m2: 135e-12,
            channel_height_m,
            velocity_m_s,
            shear_rate_1_s: velocity_m_s / channel_height_m,
            viscosity_ratio: 5.0,
        })
    }

    /// Against the paper's case table. It prints 2–3 digits and does not always round to
    /// nearest (Re_f 1.333e-2 is printed 1.34e-2, χ 0.6555 is printed 0.65): each value
    /// is asserted within one unit of the last printed digit.
    #[test]
    fn the_groups_reproduce_the_papers_case_table() {
        // I0 U3 in Channel 1 (L_z = 10 µm): Ca^f 0.12 (= μγ̄R0/μ0), Re_f 1.34e-2, χ 0.65.
        let croissant = paper(2e-3, 10e-6);
        assert!((croissant.ca - 0.12).abs() < 0.01, "{croissant:?}");
        assert!((croissant.re - 1.34e-2).abs() < 0.01e-2 && (croissant.chi - 0.65).abs() < 0.01, "{croissant:?}");
        // I0 U4: Ca^f 0.37, Re_f 4e-2.
        let slipper = paper(6e-3, 10e-6);
        assert!((slipper.ca - 0.37).abs() < 0.01 && (slipper.re - 4e-2).abs() < 0.1e-2, "{slipper:?}");
        // Stepwise ψ1..ψ3 in Channel 2 (L_z = 16 µm): Ca^f 0.10, 0.15, 0.20 by its equation;
        // χ2 = 0.4 (definition) and 0.5 (8 µm / L_z, the text).
        for (psi, ca_f) in [(1.05e-3, 0.10), (1.56e-3, 0.15), (2.1e-3, 0.20)] {
            let g = paper(psi, 16e-6);
            assert!((g.ca_f - ca_f).abs() < 0.01, "ψ = {psi}: {g:?}");
            assert!((g.chi - 0.41).abs() < 0.01 && (g.chi_8um - 0.5).abs() < 1e-12, "{g:?}");
        }
        // Bq of the paper's membrane viscosity read as 2-D (22 mPa s × 1 µm).
        assert!((croissant.bq - 5.59).abs() < 0.01, "{croissant:?}");
        assert_eq!(croissant.lambda, 5.0);
    }
}
