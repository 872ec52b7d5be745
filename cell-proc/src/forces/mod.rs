//! Membrane interactions. Every conservative term implements [`ForceTerm`]: it adds its
//! forces into a buffer and returns its energy, so one generic test checks force = −∇E
//! for all of them.

use crate::geometry::Vec3;

/// A conservative interaction on the membrane vertices.
pub trait ForceTerm: Send + Sync {
    /// Short name used in diagnostics and energy reports (e.g. `"wlc_pow"`).
    fn name(&self) -> &'static str;
    /// Adds the force on every vertex (−∂E/∂x_i) into `f` and returns the energy E.
    /// `x` and `f` have one entry per membrane vertex.
    fn add_forces(&self, x: &[Vec3], f: &mut [Vec3]) -> f64;
    /// The energy alone (default: evaluates the forces into a scratch buffer).
    fn energy(&self, x: &[Vec3]) -> f64 {
        let mut scratch = vec![Vec3::zeros(); x.len()];
        self.add_forces(x, &mut scratch)
    }
}

pub mod area_volume;
pub mod bending;
pub mod contact;
pub mod viscosity;
pub mod wlc_pow;

pub use area_volume::{GlobalArea, LocalArea, Volume};
pub use bending::{BendingEnergy, KantorBending};
pub use contact::BilayerContact;
pub use viscosity::MembraneViscosity;
pub use wlc_pow::{SpringParams, WlcPow};

#[cfg(test)]
mod tests;
