//! rootdem: a 2D discrete-element simulator of a plant root growing through a granular soil
//! (Fakih, Delenne, Radjai, Fourcaud, Powders & Grains 2017), and an ensemble runner around it.
//!
//! Layout (library core under a thin CLI), top layer first; a module imports only the layers
//! below it (`tests/layering.rs` checks it):
//! - [`cli`]: the command line: parses arguments, calls the library, prints (its progress
//!   display is the ensemble's observer), maps errors to exit codes.
//! - [`pipeline`]: a whole job as `rootdem run` does it (runs, summary.csv, aggregation), the
//!   demo job.
//! - [`aggregate`]: an ensemble folder's statistics over seeds, fits, figures, report,
//!   aggregate.h5 and XDMF sidecars.
//! - [`ensemble`]: job files, the plan of runs, the scheduler with checkpoints and exact resume,
//!   manifests, shards.
//! - [`scenes`]: deposit, penetration, growth, scene files, the work-precision study; each
//!   composes only the parts it needs.
//! - [`storage`]: HDF5 helpers, soil/packing and root files, crash-safe writes, LAMMPS import.
//! - [`root`]: the root chain, capsule-grain contacts, the penetrometer rod.
//! - [`engine`]: grains, contacts, walls, cell lists, integrator, time step, stability monitor.
//! - [`analysis`]: re-direction angles, shape parameter, statistics and fits (pure math).
//! - [`error`]: the error type; user-input errors map to exit code 2.

pub mod aggregate;
pub mod analysis;
pub mod cli;
pub mod engine;
pub mod ensemble;
pub mod error;
pub mod pipeline;
pub mod root;
pub mod scenes;
pub mod storage;

pub use error::{Error, Result};

/// Program version written into every file.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// Git commit of the build (12 hex digits, `-dirty` with uncommitted changes, or `unknown`).
pub const GIT_HASH: &str = env!("ROOTDEM_GIT_HASH");
