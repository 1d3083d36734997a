//! The [`TaskRunner`] trait: what the scheduler calls to run one task.

use super::context::{RunContext, TaskOutcome};
use crate::ensemble::plan::Task;
use crate::error::Result;

/// Runs one kind of task. Implementations must be deterministic given the task and the job
/// (threads, checkpoint interval and interruptions must not change results): checkpoint only
/// between whole steps and restore everything the next step reads.
pub trait TaskRunner: Send + Sync {
    fn run(&self, task: &Task, ctx: &mut RunContext) -> Result<TaskOutcome>;
}
