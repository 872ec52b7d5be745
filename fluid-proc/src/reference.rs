//! Analytic reference solutions used by the verification tests and the work–precision
//! benchmark (NUMERICS §4).

use std::f64::consts::PI;

/// Fully developed pressure-driven flow in the rectangular duct −a ≤ y ≤ a, −b ≤ z ≤ b
/// with no-slip walls, dynamic viscosity `mu` and pressure gradient G = −dp/dx (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Duct {
    /// Half-width a (m).
    pub a: f64,
    /// Half-height b (m).
    pub b: f64,
    /// −dp/dx (Pa/m).
    pub gradient: f64,
    /// Dynamic viscosity (Pa s).
    pub mu: f64,
}

impl Duct {
    /// Axial velocity at (y, z) measured from the duct centre (m/s).
    ///
    /// The "1" part of the textbook series is summed in closed form,
    /// Σ_{n odd} (−1)^{(n−1)/2} cos(nπy/2a)/n³ = (π³/32)(1 − y²/a²), which leaves a series
    /// whose terms decay like n⁻³ exp(−nπ(b − |z|)/2a): it reaches 1e-18 relative in at
    /// most a few thousand terms even next to the walls.
    pub fn velocity(&self, y: f64, z: f64) -> f64 {
        let (a, b, g, mu) = (self.a, self.b, self.gradient, self.mu);
        let mut sum = 0.0;
        let mut n = 1u32;
        loop {
            let nf = n as f64;
            let q = nf * PI / (2.0 * a);
            // cosh(q z)/cosh(q b) without overflow.
            let ratio = (q * (z.abs() - b)).exp() * (1.0 + (-2.0 * q * z.abs()).exp()) / (1.0 + (-2.0 * q * b).exp());
            let sign = if (n / 2) % 2 == 0 { 1.0 } else { -1.0 };
            let term = ratio / (nf * nf * nf);
            sum += sign * term * (q * y).cos();
            if term < 1e-18 || n > 2_000_001 {
                break;
            }
            n += 2;
        }
        g / (2.0 * mu) * (a * a - y * y) - 16.0 * a * a * g / (mu * PI.powi(3)) * sum
    }

    /// Mean velocity Q/(4ab) from the flow-rate series (terms ∝ n⁻⁵; 10⁴ odd terms leave
    /// a tail below 1e-17).
    pub fn mean_velocity(&self) -> f64 {
        let (a, b) = (self.a, self.b);
        let s: f64 = (0..10_000)
            .map(|m| {
                let n = (2 * m + 1) as f64;
                (n * PI * b / (2.0 * a)).tanh() / n.powi(5)
            })
            .sum();
        a * a * self.gradient / (3.0 * self.mu) * (1.0 - 192.0 * a / (PI.powi(5) * b) * s)
    }

    /// The same duct driven to mean velocity `u_mean` (the gradient scales linearly).
    pub fn with_mean_velocity(self, u_mean: f64) -> Self {
        let unit = Duct { gradient: 1.0, ..self };
        Duct { gradient: u_mean / unit.mean_velocity(), ..self }
    }
}
