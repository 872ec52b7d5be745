//! The membrane as the cell side of an immersed-boundary coupling (transport-agnostic):
//! massless markers that carry the membrane forces to the fluid and move with the
//! velocity the fluid interpolates back, x ← x + Δt U(x). Everything that crosses this
//! interface is SI (m, N, m/s, s); the conversion to the model units of [`CellModel`] is
//! made here, once.
//!
//! What the membrane force contains: every conservative term of the cell solver (WLC–POW,
//! bending, global and local area, volume, bilayer contact). Not (yet) the membrane
//! viscosity: its dissipative pair force evaluated explicitly with the markers' lagged
//! velocities is unstable in an IB coupling — with the paper's η_m = 2.2e-8 Pa s m the
//! pair coefficient γ ≈ 5e-8 N s/m times a marker's IB mobility 1/(6πμh) ≈ 2e8 m/(N s)
//! (h = 0.25 µm) is ≈ 9 ≫ 1 — so it has to enter implicitly, with the coupling issue. Nor
//! the thermal random force: without fluctuating hydrodynamics in the plasma it would heat
//! the membrane with no matching dissipation. The DPD cytosol is not part of this
//! participant yet.

use crate::geometry::{area_and_volume, centroid, Vec3};
use crate::model::{CellModel, ModelError};
use crate::solver::{CellSolver, Instability};

/// The coupled membrane: a [`CellSolver`] whose vertices are IB markers.
pub struct CoupledMembrane {
    solver: CellSolver,
    /// Where the model frame's origin sits in the fluid box (m).
    origin_m: Vec3,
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
    /// The membrane of `model`, its centroid placed at `centre_m` in the fluid box.
    /// Refuses a model with a DPD cytosol (not part of the coupled participant yet).
    pub fn new(model: CellModel, centre_m: [f64; 3], max_volume_drift: f64) -> Result<Self, ModelError> {
        if model.cytosol.is_some() {
            return Err(ModelError::Invalid {
                key: "cell.cytosol.enabled",
                message: "the DPD cytosol is not part of the coupled membrane yet; set it to false".into(),
            });
        }
        let length = model.units.length_m;
        let c = centroid(&model.mesh.vertices);
        let mut solver = CellSolver::new(model, 1, max_volume_drift)?;
        solver.disable_membrane_noise();
        let origin_m = Vec3::from(centre_m) - c * length;
        Ok(CoupledMembrane { solver, origin_m })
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

    /// Sets the marker positions (m), e.g. a deformed initial shape; velocities stay.
    pub fn set_positions_m(&mut self, positions: &[[f64; 3]]) {
        assert_eq!(positions.len(), self.marker_count(), "one position per marker");
        let l = self.solver.model.units.length_m;
        for (x, p) in self.solver.state.x.iter_mut().zip(positions) {
            *x = (Vec3::from(*p) - self.origin_m) / l;
        }
    }

    /// The conservative membrane force on every marker at the current positions (N), and
    /// the membrane energy (J).
    pub fn forces_n(&mut self) -> (Vec<[f64; 3]>, f64) {
        let nv = self.marker_count();
        let x = self.solver.state.x[..nv].to_vec();
        let step = self.solver.state.step;
        // Zero velocities: the membrane viscosity's pair force vanishes (module docs).
        let f = self.solver.forces(&x, &vec![Vec3::zeros(); nv], step);
        let units = self.solver.model.units;
        let energy = self.solver.energies.membrane.iter().map(|(_, e)| e).sum::<f64>() * units.energy_j;
        (f.iter().map(|f| (f * units.force_n).into()).collect(), energy)
    }

    /// Moves every marker with its velocity (m/s) over `dt_s` (s), then runs the cell
    /// solver's checks (non-finite values, edge extension near l_max, inverted triangles,
    /// volume drift). On a failed check the state is left as it was before the move.
    pub fn advance(&mut self, velocities_m_s: &[[f64; 3]], dt_s: f64) -> Result<(), Instability> {
        let nv = self.marker_count();
        assert_eq!(velocities_m_s.len(), nv, "one velocity per marker");
        let units = self.solver.model.units;
        let to_model = units.time_s / units.length_m;
        let dt = dt_s / units.time_s;
        let saved = self.solver.state.clone();
        for ((x, v), u) in self.solver.state.x.iter_mut().zip(self.solver.state.v.iter_mut()).zip(velocities_m_s) {
            *v = Vec3::from(*u) * to_model;
            *x += *v * dt;
        }
        self.solver.state.step += 1;
        self.solver.state.time += dt;
        if let Err(e) = self.solver.check() {
            self.solver.state = saved;
            return Err(e);
        }
        Ok(())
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
        let ds = mesh.edges.iter().map(|e| (mesh.vertices[e[1]] - mesh.vertices[e[0]]).norm()).sum::<f64>() / mesh.edges.len() as f64
            * m.units.length_m;
        let e2 = m.units.energy_j / (m.units.length_m * m.units.length_m);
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
