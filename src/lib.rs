//! rootdem: a 2D discrete-element simulator of a plant root growing through a granular soil
//! (Fakih, Delenne, Radjai, Fourcaud, Powders & Grains 2017), and an ensemble runner around it.
//!
//! Layout (library core under a thin CLI), top layer first; a module imports only the layers
//! below it (`tests/layering.rs` checks it). Every module:
//! - [`cli`]: the command line: parses arguments, calls the library, prints, maps errors to
//!   exit codes. `commands` (deposit, simulate, import-lammps), `root_cmds` (grow, penetrate,
//!   movie), `ensemble` (check, run, status, aggregate, compare), `study`, `bench`, `speed`
//!   (this machine's measured speed for cost estimates), `progress` (the one progress display:
//!   the ensemble's observer; `-q`/`-v`).
//! - [`pipeline`]: a whole job as `rootdem run` does it (runs, summary.csv, aggregation), the
//!   demo job.
//! - [`aggregate`]: an ensemble folder's statistics over seeds and fits (`mod`), the headline
//!   numbers with seed-bootstrap intervals (`headline`), the records'
//!   column tables (`tables`), aggregate.h5 (`write`), summary.csv (`summary`), figures
//!   (`figures`), report.md (`report`), movies and thumbnails (`movie`), XDMF sidecars
//!   (`xdmf`), paired folder comparison (`compare`), and the work-precision study (`study`: its
//!   runs `run`, over seeds `over_seeds`, files `files`, figure `figure`, its errors beside the
//!   statistical ones `discretisation`).
//! - [`ensemble`]: job files (`job`), the plan of runs (`plan`), the scheduler (`exec`), its
//!   observer and cost-weighted progress (`observer`), folder locks (`lock`), run states for
//!   `status` (`status`), manifests (`manifest`), result-file checks (`verify`), and `runners`
//!   (the task trait `task`, the run context with checkpoints `context`, the `packing`,
//!   `penetration` and `growth` runners).
//! - [`scenes`]: the `Scene` trait and its one driver (`driver`), `deposit`, `penetrate` and
//!   `grow` (each with its result file, `penetrate::file`, `grow::file`), scene files
//!   (`scene_file`), LAMMPS-imported soils (`imported`), checks of user-given grains
//!   (`overlaps`), a packing loaded for a root scene
//!   (`soil_setup`), grain sizes (`size_distribution`), Φ in a window (`packing_fraction`),
//!   result attributes (`results`), typed warnings (`warning`).
//! - [`storage`]: HDF5 helpers (`h5util`), column tables (`table`), soil state and file header
//!   (`soil_file`), packing files (`packing_file`), root-chain state (`root_file`), the one
//!   crash-safe writer (`atomic`), checksums (`checksum`), output paths and their defaults
//!   (`outputs`), LAMMPS import (`lammps`), child processes that inherit no open file (`child`).
//! - [`root`]: the root chain (`chain`), its parameters (`params`), capsule-grain contacts
//!   (`capsule_contacts`), the penetrometer rod (`rod`).
//! - [`engine`]: grains (`grains`), material (`material`), the contact law (`contact_law`), walls
//!   (`walls`), periodic sides (`periodic`), cell grid (`cells`), neighbour list (`neighbors`),
//!   the grain-grain contact kernel (`contacts`), sleeping grains (`sleep`), integration phases
//!   (`world`), time step and `Stepping` (`timestep`), stability monitor (`monitor`).
//! - [`analysis`]: re-direction angles and shape parameter (`shape`), θ windows (`windows`),
//!   statistics (`stats`), fits (`fit`); pure math.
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
