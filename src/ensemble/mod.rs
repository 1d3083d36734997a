//! The ensemble runner: job files, the plan of runs, their execution on a thread pool with
//! checkpoints and exact resume, failure isolation, progress, folder lock and Slurm shards.
//!
//! - [`job`]: job files (`[ensemble]`, `[deposit]`, `[root]`, `[penetration]`, `[run]`),
//!   validation, the canonical physics and its hash.
//! - [`plan`]: runs (packing, penetration, growth), stable ids, dependencies, shards, cost.
//! - [`runners`]: the [`runners::TaskRunner`] trait, the [`runners::RunContext`] a runner gets
//!   (checkpoints, progress, logs, dependency outputs, result files), the HDF5 I/O thread, and
//!   the packing, penetration and growth runners.
//! - [`manifest`]: per-runner manifest files, the source of truth for what is done.
//! - [`verify`]: checks of a done run's result files (lost, truncated, corrupt).
//! - [`exec`]: the scheduler: physics check, manifest, signals, the worker pool.
//! - [`reuse`]: `run --reuse OLD`, another folder's finished packings and penetration tests
//!   with the same inputs taken over.
//! - [`observer`]: the [`observer::Observer`] trait through which a display follows a run.
//! - [`lock`]: the output folder's locks (unsharded runner, shards).
//! - [`status`]: each run's [`status::RunStatus`] for `rootdem status` and summary.csv.
//!
//! Folder layout and checkpoint groups: data_schema.md, section "Ensemble output folders".

pub mod exec;
pub mod job;
pub mod lock;
pub mod manifest;
pub mod observer;
pub mod physics;
pub mod plan;
pub mod reuse;
pub mod runners;
pub mod status;
pub mod verify;

pub use exec::{RunOptions, RunReport, run, run_observed};
pub use job::Job;
pub use observer::{Ended, Observer, PlannedRun};
pub use plan::{Plan, Shard, Task, TaskKind};
pub use runners::{RunContext, Runners, TaskOutcome, TaskRunner};
pub use status::RunStatus;
