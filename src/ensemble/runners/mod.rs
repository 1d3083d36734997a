//! The runners of the ensemble's tasks, one module per task kind, and what they share.
//!
//! - [`task`]: the [`TaskRunner`] trait.
//! - [`context`]: the [`RunContext`] a runner gets (checkpoints, progress, log, dependency
//!   outputs, result files), the [`TaskOutcome`] it reports, the HDF5 I/O thread, checkpoint
//!   files.
//! - [`packing`], [`penetration`], [`growth`]: the built-in runners; each builds its scene,
//!   resumes it from the last checkpoint if there is one, advances it with
//!   [`crate::scenes::driver::drive`] and writes its verified result file.

pub mod context;
pub mod growth;
pub mod packing;
pub mod penetration;
pub mod task;

pub use context::{DepOutput, RunContext, TaskOutcome};
pub use growth::GrowthRunner;
pub use packing::PackingRunner;
pub use penetration::PenetrationRunner;
pub use task::TaskRunner;

use crate::ensemble::plan::{Task, TaskKind};
use crate::error::{Error, Result};
use std::sync::Arc;

/// The runner for each task kind ([`Runners::builtin`]: packing, penetration, growth); tests
/// swap in their own.
#[derive(Clone)]
pub struct Runners {
    pub packing: Arc<dyn TaskRunner>,
    pub penetration: Arc<dyn TaskRunner>,
    pub growth: Arc<dyn TaskRunner>,
}

impl Runners {
    /// The built-in runners: packings, penetration tests, growths.
    pub fn builtin() -> Runners {
        Runners {
            packing: Arc::new(PackingRunner),
            penetration: Arc::new(PenetrationRunner),
            growth: Arc::new(GrowthRunner),
        }
    }

    pub fn for_task(&self, task: &Task) -> &Arc<dyn TaskRunner> {
        match task.kind {
            TaskKind::Packing { .. } => &self.packing,
            TaskKind::Penetration { .. } => &self.penetration,
            TaskKind::Growth { .. } => &self.growth,
        }
    }
}

/// A runner that fails with "not implemented yet".
pub struct NotImplemented(pub &'static str);

impl TaskRunner for NotImplemented {
    fn run(&self, _task: &Task, _ctx: &mut RunContext) -> Result<TaskOutcome> {
        Err(Error::Other(format!(
            "{} runs are not implemented yet",
            self.0
        )))
    }
}
