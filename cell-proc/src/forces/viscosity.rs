//! Membrane viscosity and thermal noise per edge (Fedosov 2010; PHYSICS.md §3):
//! F^D_ij = −γ^T v_ij − γ^C (v_ij·ê)ê and
//! F^R_ij = √(2k_BT/dt) [√(2γ^T) W̄^S + √(3γ^C − γ^T) (tr W/3) 1] · ê,
//! with W a 3×3 matrix of independent zero-mean, unit-variance samples per edge and step
//! (W̄^S the traceless symmetric part). The samples are uniform on ±√3 rather than Gaussian:
//! only the first two moments enter the fluctuation–dissipation balance (as for DPD,
//! Groot & Warren 1997) and they cost a fifth of a Box–Muller pair. Both ends see the same sample: forces are equal and opposite.
//! The γ^T part is not central, so this term does not conserve angular momentum (a known
//! property of the model).

use crate::geometry::Vec3;
use crate::noise;

/// Noise stream tag, distinct from every other random force of the solver.
const STREAM: u64 = 0x4D45_4D42; // "MEMB"

/// Membrane viscosity with its fluctuation–dissipation partner.
#[derive(Clone, Debug)]
pub struct MembraneViscosity {
    /// Edges (i, j).
    pub edges: Vec<[usize; 2]>,
    /// Translational friction γ^T (model units).
    pub gamma_t: f64,
    /// Central friction γ^C (model units); requires γ^T ≤ 3γ^C.
    pub gamma_c: f64,
    /// Thermal energy (0 turns the noise off).
    pub kbt: f64,
}

impl MembraneViscosity {
    /// γ^T and γ^C for a membrane viscosity η_m with the paper's choice γ^C = γ^T/3:
    /// η_m = √3 γ^T + √3 γ^C/4 ⇒ γ^T = 12 η_m/(13√3), γ^C = 4 η_m/(13√3).
    pub fn gammas_for_viscosity(eta_m: f64) -> (f64, f64) {
        let s3 = 3f64.sqrt();
        (12.0 * eta_m / (13.0 * s3), 4.0 * eta_m / (13.0 * s3))
    }

    /// Adds dissipative and random forces for step `step` of length `dt` into `f`.
    pub fn add_forces(&self, x: &[Vec3], v: &[Vec3], f: &mut [Vec3], seed: u64, step: u64, dt: f64) {
        let noise_on = self.kbt > 0.0 && dt > 0.0;
        let a_s = (2.0 * self.gamma_t).sqrt();
        let a_t = (3.0 * self.gamma_c - self.gamma_t).max(0.0).sqrt();
        let pref = if noise_on { (2.0 * self.kbt / dt).sqrt() } else { 0.0 };
        for e in &self.edges {
            let (i, j) = (e[0], e[1]);
            let e_hat = unit(x[i] - x[j]);
            let mut fi = self.dissipative(v[i] - v[j], e_hat);
            if noise_on {
                let key = noise::key(seed, step, i, j, STREAM);
                let mut w = [[0.0; 3]; 3];
                for (r, row) in w.iter_mut().enumerate() {
                    for (c, val) in row.iter_mut().enumerate() {
                        *val = noise::unit_uniform(key, (3 * r + c) as u64);
                    }
                }
                let tr = (w[0][0] + w[1][1] + w[2][2]) / 3.0;
                // The sign of ê follows the (i, j) order of the stored edge, so f_j = −f_i.
                let mut fr = Vec3::zeros();
                for r in 0..3 {
                    for c in 0..3 {
                        let sym = 0.5 * (w[r][c] + w[c][r]) - if r == c { tr } else { 0.0 };
                        let m = a_s * sym + if r == c { a_t * tr } else { 0.0 };
                        fr[r] += m * e_hat[c];
                    }
                }
                fi += pref * fr;
            }
            f[i] += fi;
            f[j] -= fi;
        }
    }

    /// F^D on the first end of an edge of unit vector `e_hat` whose ends' velocity
    /// difference is `vij` (the second end takes −F^D).
    #[inline(always)]
    fn dissipative(&self, vij: Vec3, e_hat: Vec3) -> Vec3 {
        -self.gamma_t * vij - self.gamma_c * vij.dot(&e_hat) * e_hat
    }

    /// The dissipative force at the fixed positions `x`, for the many products of an
    /// implicit solve: the edges' unit vectors computed once ([`FrozenDissipation`]).
    pub fn frozen_at(&self, x: &[Vec3]) -> FrozenDissipation<'_> {
        FrozenDissipation { term: self, e_hat: self.edges.iter().map(|e| unit(x[e[0]] - x[e[1]])).collect() }
    }
}

/// ê of an edge vector.
#[inline(always)]
fn unit(d: Vec3) -> Vec3 {
    d / d.norm()
}

/// [`MembraneViscosity`]'s dissipative force F^D at fixed positions (noise off), linear in
/// the velocities: its products are bit-identical to [`MembraneViscosity::add_forces`] with
/// the noise off at those positions, without a square root and a division per edge.
pub struct FrozenDissipation<'a> {
    term: &'a MembraneViscosity,
    /// ê per edge, in the order of `term.edges`.
    e_hat: Vec<Vec3>,
}

impl FrozenDissipation<'_> {
    /// Adds F^D(v) into `f`.
    pub fn add_forces(&self, v: &[Vec3], f: &mut [Vec3]) {
        for (e, e_hat) in self.term.edges.iter().zip(&self.e_hat) {
            let (i, j) = (e[0], e[1]);
            let fi = self.term.dissipative(v[i] - v[j], *e_hat);
            f[i] += fi;
            f[j] -= fi;
        }
    }
}
