//! The penetration runner: a [`Penetration`] test per (packing, β), resumed from its
//! checkpoint, written to `penetration.h5`.

use super::context::{RunContext, TaskOutcome, drive_to_end, packing};
use super::task::TaskRunner;
use crate::ensemble::plan::{Task, TaskKind};
use crate::error::{Error, Result};
use crate::scenes::penetrate::Penetration;
use crate::scenes::penetrate::file::{load_penetration, write_penetration};
use crate::scenes::results::{resistance_results, run_attrs};
use crate::storage::soil_file::open_checked;
use std::time::Instant;

/// Result file of a penetration run.
pub const PENETRATION_FILE: &str = "penetration.h5";
/// Runs penetration tests.
pub struct PenetrationRunner;

impl TaskRunner for PenetrationRunner {
    fn run(&self, task: &Task, ctx: &mut RunContext) -> Result<TaskOutcome> {
        let TaskKind::Penetration { beta, .. } = &task.kind else {
            return Err(Error::Other(format!(
                "{} is not a penetration run",
                task.id
            )));
        };
        let cfg = ctx.job().penetrate_config(*beta)?;
        let pack = packing(ctx)?;
        let mut p = match ctx.load_checkpoint(load_penetration) {
            Some(p) => p,
            None => {
                ctx.log("started from scratch");
                ctx.io(move || Penetration::new(&pack, cfg))?
            }
        };
        let start = Instant::now();
        if !drive_to_end(&mut p, ctx)? {
            return Ok(TaskOutcome::Interrupted);
        }
        let wall = ctx.earlier_wall_s + start.elapsed().as_secs_f64();
        let r = p.resistance();
        let results = resistance_results(&r, p.mean_diameter_m);
        let mut run = run_attrs(p.soil.dt, p.soil.step, p.soil.time, wall);
        run.extend(task.provenance());
        let path = ctx.write_verified(
            PENETRATION_FILE,
            p.soil.step,
            move |path| write_penetration(path, &p, &run, &results),
            |path| {
                let f = open_checked(path, &["penetration"])?;
                Ok(load_penetration(&f, path)?.soil.step)
            },
        )?;
        let summary = format!(
            "H = {:.4e} ± {:.1e} N ({} samples)",
            r.h_n, r.h_stderr_n, r.samples
        );
        ctx.log(&summary);
        Ok(TaskOutcome::Done {
            outputs: vec![path],
            summary,
        })
    }
}
