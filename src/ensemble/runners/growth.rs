//! The growth runner: a root [`Growth`] per (packing, β, K_b), resumed from its checkpoint,
//! written to `growth.h5`. It also reads H from its penetration run (K_b / (H⟨d⟩) goes into its
//! results).

use super::context::{RunContext, TaskOutcome, drive_to_end, packing};
use super::task::TaskRunner;
use crate::ensemble::plan::{Task, TaskKind};
use crate::error::{Error, Result};
use crate::scenes::grow::Growth;
use crate::scenes::grow::file::{load_growth, write_growth};
use crate::scenes::results::{growth_results, run_attrs};
use crate::storage::Value;
use crate::storage::h5util::read_attr_f64;
use crate::storage::soil_file::open_checked;
use std::path::Path;
use std::time::Instant;

/// Result file of a growth run.
pub const GROWTH_FILE: &str = "growth.h5";

/// H, its standard error and ⟨d⟩ from a penetration result file.
fn read_h(path: &Path) -> Result<(f64, f64, f64)> {
    let f = open_checked(path, &["penetration"])?;
    let r = f.group("results")?;
    Ok((
        read_attr_f64(&r, "penetration_resistance_n")?,
        read_attr_f64(&r, "penetration_resistance_stderr_n")?,
        read_attr_f64(&r, "mean_diameter_m")?,
    ))
}

/// Runs root growths.
pub struct GrowthRunner;

impl TaskRunner for GrowthRunner {
    fn run(&self, task: &Task, ctx: &mut RunContext) -> Result<TaskOutcome> {
        let TaskKind::Growth { beta, kb_n_m, .. } = &task.kind else {
            return Err(Error::Other(format!("{} is not a growth run", task.id)));
        };
        let cfg = ctx.job().grow_config(*kb_n_m, *beta)?;
        let pack = packing(ctx)?;
        let pen = ctx
            .dependencies()
            .iter()
            .find(|d| matches!(d.kind, TaskKind::Penetration { .. }))
            .and_then(|d| d.outputs.first().cloned());
        let h = match pen {
            Some(p) => Some(ctx.io(move || read_h(&p))?),
            None => None,
        };
        let mut g = match ctx.load_checkpoint(load_growth) {
            Some(g) => g,
            None => {
                ctx.log("started from scratch");
                ctx.io(move || Growth::new(&pack, cfg))?
            }
        };
        let start = Instant::now();
        if !drive_to_end(&mut g, ctx)? {
            return Ok(TaskOutcome::Interrupted);
        }
        let wall = ctx.earlier_wall_s + start.elapsed().as_secs_f64();
        let mut results = growth_results(&g);
        if let Some((h, h_err, d)) = h {
            results.push(("penetration_resistance_n".into(), Value::F64(h)));
            results.push(("penetration_resistance_stderr_n".into(), Value::F64(h_err)));
            results.push((
                "kb_over_h_d".into(),
                Value::F64(g.config.root.kb_n_m / (h * d)),
            ));
        }
        results.push((
            "stop_reason".into(),
            Value::Str(g.stop_reason.name().into()),
        ));
        let mut run = run_attrs(g.soil.dt, g.soil.step, g.soil.time, wall);
        run.extend(task.provenance());
        let steps = g.soil.step;
        let summary = format!(
            "length {:.1} mm, depth {:.1} mm, {} ({} steps)",
            1e3 * g.root.grown_length(),
            1e3 * g.tip_depth(),
            g.stop_reason,
            steps
        );
        if let Some(w) = g.energy_warning() {
            ctx.warn(w);
        }
        let path = ctx.write_verified(
            GROWTH_FILE,
            steps,
            move |path| write_growth(path, &g, &run, &results),
            |path| {
                let f = open_checked(path, &["growth"])?;
                Ok(load_growth(&f, path)?.soil.step)
            },
        )?;
        ctx.log(&summary);
        Ok(TaskOutcome::Done {
            outputs: vec![path],
            summary,
        })
    }
}
