//! Analysis of root shapes and ensemble statistics (pure math, no I/O).
//!
//! - [`shape`]: centre-line geometry — resampling, re-direction angles θ_i over windows of ⟨d⟩,
//!   the shape parameter S (Fakih et al. 2017, eq. 2), tortuosity.
//! - [`stats`]: histograms / densities, percentile bootstrap, mean ± standard error, seeded RNG
//!   helpers.
//! - [`fit`]: least-squares line with Student-t intervals, power law S ∝ K_b^−γ, two-regime
//!   (break-point K_b*) fit in log-log, and a data-collapse quality measure.

pub mod fit;
pub mod shape;
pub mod stats;
pub mod windows;
