//! rootdem: a 2D discrete-element simulator of a plant root growing through a granular soil
//! (Fakih, Delenne, Radjai, Fourcaud, Powders & Grains 2017), and an ensemble runner around it.
//!
//! Layout (library core under a thin CLI):
//! - [`engine`]: grains, contacts, walls, cell lists, integrator, time step, stability monitor.
//! - [`scenes`]: deposit, explicit scene files; each composes only the parts it needs.
//! - [`storage`]: HDF5 packing/state files and LAMMPS data import.
//! - [`analysis`]: re-direction angles, shape parameter, statistics and fits.
//! - [`error`]: the error type; user-input errors map to exit code 2.

pub mod aggregate;
pub mod analysis;
pub mod cli;
pub mod engine;
pub mod ensemble;
pub mod error;
pub mod root;
pub mod scenes;
pub mod storage;

pub use error::{Error, Result};

/// Program version written into every file.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
