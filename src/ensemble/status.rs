//! A folder's run states for `rootdem status` (and summary.csv), from its job copy, all its
//! manifests, its locks and the checks of done runs' result files.

use super::job::Job;
use super::lock::{folder_busy, run_held, shard_lock_busy};
use super::manifest::{Entry, Status, merged};
use super::plan::Plan;
use super::verify::{self, Check};
use crate::error::{Error, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Copy of the last job file run in the folder (read by `rootdem status`).
pub const JOB_COPY: &str = "job.toml";

/// What `rootdem status` says of a run: a manifest [`Status`], or one derived from the folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    Pending,
    Running,
    Interrupted,
    /// Marked running, but no runner holds the folder (it was killed); resumes on the next run.
    Stale,
    Failed,
    /// A dependency failed (or is blocked).
    Blocked,
    Done,
}

impl RunStatus {
    pub fn name(&self) -> &'static str {
        match self {
            RunStatus::Pending => "pending",
            RunStatus::Running => "running",
            RunStatus::Interrupted => "interrupted",
            RunStatus::Stale => "stale",
            RunStatus::Failed => "failed",
            RunStatus::Blocked => "blocked",
            RunStatus::Done => "done",
        }
    }

    /// Every status, in the order `rootdem status` counts them.
    pub const ALL: [RunStatus; 7] = [
        RunStatus::Done,
        RunStatus::Running,
        RunStatus::Interrupted,
        RunStatus::Stale,
        RunStatus::Failed,
        RunStatus::Blocked,
        RunStatus::Pending,
    ];

    /// Failed and blocked runs need `--retry`; done ones nothing: the rest is work left.
    pub fn has_work_left(&self) -> bool {
        !matches!(
            self,
            RunStatus::Done | RunStatus::Failed | RunStatus::Blocked
        )
    }
}

impl From<Status> for RunStatus {
    fn from(s: Status) -> Self {
        match s {
            Status::Pending => RunStatus::Pending,
            Status::Running => RunStatus::Running,
            Status::Interrupted => RunStatus::Interrupted,
            Status::Failed => RunStatus::Failed,
            Status::Done => RunStatus::Done,
        }
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

impl PartialEq<str> for RunStatus {
    fn eq(&self, other: &str) -> bool {
        self.name() == other
    }
}

impl PartialEq<&str> for RunStatus {
    fn eq(&self, other: &&str) -> bool {
        self.name() == *other
    }
}

/// A run's state for `rootdem status`.
#[derive(Clone, Debug, Serialize)]
pub struct StatusRow {
    pub id: String,
    pub kind: String,
    /// A growth run (priced at the root's cost).
    #[serde(skip)]
    pub growth: bool,
    pub status: RunStatus,
    pub wall_s: f64,
    pub attempts: u32,
    pub reason: String,
    /// Fraction done: 1 when done, the last checkpoint's for an interrupted run, the last saved
    /// for a running one ([`crate::ensemble::manifest::Entry::progress`]), else 0.
    pub progress: f64,
    /// Estimated cost still to do (the plan's cost model × (1 − progress)), particle-steps;
    /// 0 for done runs and for failed and blocked ones (they wait for `--retry`).
    pub remaining_cost: f64,
    /// The run's shard of N (with `--pending-shards N`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard_of: Option<u32>,
}

/// Status of every run of the folder's job (`job.toml` in the folder) from all its manifests,
/// with the cheap check of done runs' result files.
pub fn folder_status(dir: &Path, shards: Option<u32>) -> Result<Vec<StatusRow>> {
    folder_status_checked(dir, shards, Check::Cheap)
}

/// As [`folder_status`], checking done runs' result files as thoroughly as `check` says: a run
/// whose files are lost or damaged is pending again, with the reason.
pub fn folder_status_checked(
    dir: &Path,
    shards: Option<u32>,
    check: Check,
) -> Result<Vec<StatusRow>> {
    let job_path = dir.join(JOB_COPY);
    if !job_path.exists() {
        return Err(Error::input(
            "DIR",
            dir.display(),
            "must be an output folder of rootdem run (no job.toml in it)",
        ));
    }
    let job = Job::load(&job_path)?;
    let plan = Plan::new(&job)?;
    let entries: BTreeMap<String, Entry> = merged(dir)?;
    let busy = folder_busy(dir) || shard_lock_busy(dir);
    let mut rows: Vec<StatusRow> = Vec::with_capacity(plan.tasks.len());
    for t in &plan.tasks {
        let e = entries.get(&t.id);
        let (status, reason) = run_status(dir, e, check, busy);
        // Plan order puts dependencies first, so their rows exist.
        let blocker = t
            .deps
            .iter()
            .find(|&&d| matches!(rows[d].status, RunStatus::Failed | RunStatus::Blocked));
        let (status, reason) = match blocker {
            Some(&d)
                if matches!(
                    status,
                    RunStatus::Pending | RunStatus::Interrupted | RunStatus::Stale
                ) =>
            {
                (RunStatus::Blocked, format!("needs {}", plan.tasks[d].id))
            }
            _ => (status, reason),
        };
        let progress = match status {
            RunStatus::Done => 1.0,
            RunStatus::Pending => 0.0,
            _ => e.map(|e| e.progress.clamp(0.0, 1.0)).unwrap_or(0.0),
        };
        let remaining_cost = if status.has_work_left() {
            t.cost * (1.0 - progress)
        } else {
            0.0
        };
        rows.push(StatusRow {
            id: t.id.clone(),
            kind: t.kind_name().into(),
            growth: t.is_growth(),
            status,
            wall_s: e.map(|e| e.wall_time_s).unwrap_or(0.0),
            attempts: e.map(|e| e.attempts).unwrap_or(0),
            reason,
            progress,
            remaining_cost,
            shard_of: shards.map(|n| t.shard(n)),
        });
    }
    Ok(rows)
}

/// A run's status and reason from its manifest entry, the check of its result files and
/// whether a runner holds the folder (before looking at its dependencies).
fn run_status(dir: &Path, e: Option<&Entry>, check: Check, busy: bool) -> (RunStatus, String) {
    let Some(e) = e else {
        return (RunStatus::Pending, String::new());
    };
    if e.status == Status::Done
        && let Some(why) = verify::problem(dir, e, check)
    {
        return (
            RunStatus::Pending,
            format!("was done, but {why}; the next run does it again"),
        );
    }
    if e.status == Status::Running && !busy {
        return (
            RunStatus::Stale,
            "marked running but no runner holds the folder (killed); resumes on the next run"
                .into(),
        );
    }
    if e.status == Status::Running && !run_held(&dir.join("runs").join(&e.id)) {
        return (
            RunStatus::Stale,
            "marked running but no runner holds its lock (its runner was killed; other runners are alive); resumes on the next run"
                .into(),
        );
    }
    (e.status.into(), e.reason.clone())
}
