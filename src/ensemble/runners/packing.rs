//! The packing runner: a [`Deposit`] per (seed, protocol), resumed from its checkpoint (the
//! soil plus the `/deposit` group, [`crate::scenes::driver::Scene::persist`]), written to
//! `packing.h5`.

use super::context::{RunContext, TaskOutcome};
use super::task::TaskRunner;
use crate::ensemble::plan::{Task, TaskKind};
use crate::error::{Error, Result};
use crate::scenes::deposit::{Deposit, deposit_provenance};
use crate::scenes::driver::{Driven, Scene, drive};
use crate::scenes::results::packing_results;
use crate::storage::packing_file::write_packing;
use crate::storage::soil_file::{open_checked, read_soil};
use std::time::Instant;

/// Result file of a packing run.
pub const PACKING_FILE: &str = "packing.h5";

/// Builds a packing with [`Deposit`].
pub struct PackingRunner;

impl TaskRunner for PackingRunner {
    fn run(&self, task: &Task, ctx: &mut RunContext) -> Result<TaskOutcome> {
        let TaskKind::Packing { seed, protocol } = &task.kind else {
            return Err(Error::Other(format!("{} is not a packing", task.id)));
        };
        let cfg = ctx.job().deposit_config(*seed, protocol);
        let fresh = Deposit::new(cfg)?;
        let blank = fresh.clone();
        let resumed = ctx.load_checkpoint(move |f, path| {
            let mut d = blank.clone();
            d.resume_from(f, path)?;
            Ok(d)
        });
        let mut dep = match resumed {
            Some(d) => d,
            None => {
                ctx.log("started from scratch");
                fresh
            }
        };
        // Chunks of whole check periods: the clock is read about every 5000 steps (fewer for
        // large soils, so signals are seen within a second).
        let every = dep.check_interval();
        let chunk = (every * 5000u64.div_ceil(every)).min(crate::scenes::driver::chunk_steps(
            dep.soil.grains.len(),
            u64::MAX,
        ));
        let start = Instant::now();
        if drive(&mut dep, chunk, ctx)? == Driven::Stopped {
            ctx.wait_checkpoint()?;
            ctx.log(&format!(
                "interrupted at step {} ({})",
                dep.soil.step,
                dep.status()
            ));
            return Ok(TaskOutcome::Interrupted);
        }
        let stats = dep.stats();
        stats.check(dep.soil.grains.len())?;
        let wall = ctx.earlier_wall_s + start.elapsed().as_secs_f64();
        let mut provenance = deposit_provenance(&dep.config)?;
        provenance.extend(
            task.provenance()
                .into_iter()
                .filter(|(k, _)| k == "run_id" || k == "packing_id"),
        );
        let results = packing_results(&stats, dep.soil.time, wall);
        let soil = dep.soil.clone();
        let (n, steps) = (soil.grains.len(), soil.step);
        let path = ctx.write_output(
            PACKING_FILE,
            move |p| write_packing(p, &soil, &provenance, &results, "rootdem run"),
            move |p| {
                let f = open_checked(p, &["packing"])?;
                let s = read_soil(&f, p)?;
                if s.grains.len() != n || s.step != steps {
                    return Err(Error::bad_file(
                        p.display(),
                        "re-read packing differs from the one written",
                    ));
                }
                Ok(())
            },
        )?;
        let summary = format!(
            "Φ = {:.4}, z = {:.2}, settled at t = {:.3} s, {} steps",
            stats.packing_fraction, stats.contacts_per_grain, dep.soil.time, dep.soil.step
        );
        ctx.log(&summary);
        Ok(TaskOutcome::Done {
            outputs: vec![path],
            summary,
        })
    }
}
