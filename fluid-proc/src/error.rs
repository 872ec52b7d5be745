//! Errors of the fluid solver.

/// Everything that can go wrong when a fluid-solver object is built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FluidError {
    /// The grid has a zero cell count or a non-positive / non-finite spacing.
    #[error("invalid grid: {0}")]
    InvalidGrid(String),
    /// The operator coefficients make the problem ill-posed (negative, non-finite, or
    /// α = β = 0).
    #[error("invalid operator coefficients: {0}")]
    InvalidCoefficients(String),
}
