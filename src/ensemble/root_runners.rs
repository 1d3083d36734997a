//! The penetration and growth runners: load the run's packing, resume from the last checkpoint
//! if there is one, advance in chunks, checkpoint between whole steps, write the result file.
//! A growth run also reads H from its penetration run (K_b / (H⟨d⟩) goes into its results).

use super::plan::{Task, TaskKind};
use super::runner::{RunContext, TaskOutcome, TaskRunner};
use crate::error::{Error, Result};
use crate::scenes::grow::Growth;
use crate::scenes::penetrate::Penetration;
use crate::scenes::results::{growth_results, resistance_results, run_attrs};
use crate::storage::root_file::{
    fill_growth, fill_penetration, load_growth, load_penetration, write_growth, write_penetration,
};
use crate::storage::soil_file::open_checked;
use crate::storage::{Attrs, Value};
use std::path::PathBuf;
use std::time::Instant;

/// Result file of a penetration run.
pub const PENETRATION_FILE: &str = "penetration.h5";
/// Result file of a growth run.
pub const GROWTH_FILE: &str = "growth.h5";
/// Steps between two looks at the clock (checkpoint, stop, progress).
const CHUNK_STEPS: u64 = 20_000;

fn packing(ctx: &RunContext) -> Result<PathBuf> {
    ctx.packing_file()
        .map(|p| p.to_path_buf())
        .ok_or_else(|| Error::Other("the run's packing is missing".into()))
}

/// `/run` attributes of a checkpoint: dt_s, steps, physical_time_s (as a result file, without
/// the wall time, which the manifest keeps).
fn step_attrs(soil: &crate::engine::Soil) -> Attrs {
    let mut a = run_attrs(soil.dt, soil.step, soil.time, 0.0);
    a.retain(|(k, _)| k != "wall_time_s");
    a
}

/// A scene that advances in chunks and can be written into a checkpoint.
trait Resumable: Clone + Send + 'static {
    /// Advances up to `steps`; true when finished.
    fn advance_by(&mut self, steps: u64) -> Result<bool>;
    /// Writes the whole state into an open checkpoint file.
    fn fill(f: &hdf5::File, state: &Self) -> Result<()>;
    /// Fraction done and a one-line status, for progress bars and logs.
    fn status(&self) -> (f64, String);
    /// Steps taken.
    fn steps(&self) -> u64;
    /// `file_kind` of its result file.
    const KIND: &'static str;
    /// Writes the result file (crash-safe).
    fn write_result(
        path: &std::path::Path,
        state: &Self,
        run: &Attrs,
        results: &Attrs,
    ) -> Result<()>;
    /// Reads a result file or checkpoint back.
    fn load(f: &hdf5::File, path: &std::path::Path) -> Result<Self>;
}

/// Writes the result file `name` of a finished scene on the I/O thread, then re-reads it and
/// checks it holds the same number of steps (a write that went wrong is caught here).
fn write_verified<S: Resumable>(
    ctx: &mut RunContext,
    name: &str,
    state: S,
    run: Attrs,
    results: Attrs,
) -> Result<PathBuf> {
    let steps = state.steps();
    ctx.write_output(
        name,
        move |path| S::write_result(path, &state, &run, &results),
        move |path| {
            let f = open_checked(path, &[S::KIND])?;
            if S::load(&f, path)?.steps() != steps {
                return Err(Error::bad_file(
                    path.display(),
                    "re-read file differs from the one written",
                ));
            }
            Ok(())
        },
    )
}

impl Resumable for Penetration {
    const KIND: &'static str = "penetration";
    fn write_result(path: &std::path::Path, p: &Self, run: &Attrs, results: &Attrs) -> Result<()> {
        write_penetration(path, p, run, results)
    }
    fn load(f: &hdf5::File, path: &std::path::Path) -> Result<Self> {
        load_penetration(f, path)
    }
    fn advance_by(&mut self, steps: u64) -> Result<bool> {
        self.advance(steps)
    }
    fn fill(f: &hdf5::File, p: &Self) -> Result<()> {
        fill_penetration(f, p, &step_attrs(&p.soil), &Attrs::new())
    }
    fn status(&self) -> (f64, String) {
        let msg = format!(
            "depth {:.1} mm, F = {:.2e} N",
            1e3 * self.depth(),
            self.rod.axial_force()
        );
        (self.progress(), msg)
    }
    fn steps(&self) -> u64 {
        self.soil.step
    }
}

impl Resumable for Growth {
    const KIND: &'static str = "growth";
    fn write_result(path: &std::path::Path, g: &Self, run: &Attrs, results: &Attrs) -> Result<()> {
        write_growth(path, g, run, results)
    }
    fn load(f: &hdf5::File, path: &std::path::Path) -> Result<Self> {
        load_growth(f, path)
    }
    fn advance_by(&mut self, steps: u64) -> Result<bool> {
        self.advance(steps)
    }
    fn fill(f: &hdf5::File, g: &Self) -> Result<()> {
        fill_growth(f, g, &step_attrs(&g.soil), &Attrs::new())
    }
    fn status(&self) -> (f64, String) {
        let msg = format!(
            "length {:.1} mm, depth {:.1} mm",
            1e3 * self.root.grown_length(),
            1e3 * self.tip_depth()
        );
        (self.progress(), msg)
    }
    fn steps(&self) -> u64 {
        self.soil.step
    }
}

/// Advances a scene to its end, checkpointing between whole chunks when due; returns false if a
/// stop was requested (the state is then checkpointed and on disk).
fn drive<S: Resumable>(state: &mut S, ctx: &mut RunContext) -> Result<bool> {
    while !state.advance_by(CHUNK_STEPS)? {
        let (fraction, msg) = state.status();
        if ctx.checkpoint_due() {
            let snapshot = state.clone();
            ctx.save_checkpoint(move |f| S::fill(f, &snapshot))?;
            if ctx.stop_requested() {
                ctx.wait_checkpoint()?;
                ctx.log(&format!("interrupted at step {} ({msg})", state.steps()));
                return Ok(false);
            }
        }
        ctx.report_progress(fraction, &msg);
    }
    Ok(true)
}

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
        if !drive(&mut p, ctx)? {
            return Ok(TaskOutcome::Interrupted);
        }
        let wall = ctx.earlier_wall_s + start.elapsed().as_secs_f64();
        let r = p.resistance();
        let results = resistance_results(&r, p.mean_diameter_m);
        let mut run = run_attrs(p.soil.dt, p.soil.step, p.soil.time, wall);
        run.extend(task.provenance());
        let path = write_verified(ctx, PENETRATION_FILE, p, run, results)?;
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

/// H and ⟨d⟩ from a penetration result file.
fn read_h(path: &std::path::Path) -> Result<(f64, f64, f64)> {
    let f = open_checked(path, &["penetration"])?;
    let r = f.group("results")?;
    use crate::storage::h5util::read_attr_f64;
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
        if !drive(&mut g, ctx)? {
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
        results.push(("stop_reason".into(), Value::Str(g.stop_reason.clone())));
        let mut run = run_attrs(g.soil.dt, g.soil.step, g.soil.time, wall);
        run.extend(task.provenance());
        let steps = g.soil.step;
        let mut summary = format!(
            "length {:.1} mm, depth {:.1} mm, {} ({} steps)",
            1e3 * g.root.grown_length(),
            1e3 * g.tip_depth(),
            g.stop_reason,
            steps
        );
        if let Some(w) = g.energy_warning() {
            ctx.log(&format!("WARNING: {w}"));
            summary.push_str(&format!("; WARNING: {w}"));
        }
        let path = write_verified(ctx, GROWTH_FILE, g, run, results)?;
        ctx.log(&summary);
        Ok(TaskOutcome::Done {
            outputs: vec![path],
            summary,
        })
    }
}
