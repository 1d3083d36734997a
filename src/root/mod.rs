//! The root model (paper section 2) and the penetrometer rod.
//!
//! - [`params`]: user parameters (R_r, ℓ_r, v_g, K_b, f_s, β, ...) and derived numbers.
//! - [`chain`]: the chain of capsule elements, its joints, growth and maturation.
//! - [`capsule_contacts`]: capsule-grain contacts on the grains' inner radii, with history.
//! - [`rod`]: a rigid rod pushed at constant speed, for the penetration resistance H.
//!
//! ## The stiff-root remedy: root-only inertia scaling
//! Mature joints at f_s K_b (f_s = 1000) and the joints' normal springs are far stiffer, for the
//! root elements' tiny inertia, than any grain contact: left alone they would force a time step
//! 30× to 1000× smaller than the soil needs. rootdem scales the mass and moment of inertia of the
//! root elements (only) by λ, by default the smallest λ ≥ 1 that brings the root's stiffest mode
//! down to the soil's (`inertia_scaling = "auto"`; a number fixes λ, 1 is the unremedied model;
//! `{ auto_times = f }` is f times the automatic λ, for convergence checks).
//! The root grows quasi-statically (v_g ≪ sqrt(g⟨d⟩)), so its inertia plays no physical role;
//! the cost is a heavier root in grain impacts, measured in BENCHMARKS.md and the tests against
//! the unremedied model.

pub mod capsule_contacts;
pub mod chain;
pub mod params;
pub mod rod;

pub use chain::Root;
pub use params::{JointContacts, RootConfig};
