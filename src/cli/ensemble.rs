//! The ensemble commands: check, run, status, aggregate.

use super::progress::Progress;
use crate::ensemble::exec::{self, EXIT_INTERRUPTED, RunOptions};
use crate::ensemble::observer::human_duration;
use crate::ensemble::plan::{Plan, Shard};
use crate::ensemble::{RunStatus, Runners};
use crate::error::{Error, Result};
use crate::pipeline::{load_job, run_job};
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Estimated core-hours above which `run` refuses to start without `--allow-cost`: about 5
/// times the paper's job (`jobs/paper.toml`, 202 core-hours with its growths at 4.4e7
/// particle-steps/s per core), a day of a 40-core node. A job above it is most often a slip (a
/// seed count or a stiffness off by powers of ten).
pub const COST_GUARD_CORE_HOURS: f64 = 1000.0;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Job file (TOML); without it, the built-in demo job.
    pub job: Option<PathBuf>,
    /// Output folder [default: out/NAME for a job file NAME.toml, out/demo for the demo].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: the job's run.threads, else all cores).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Run only shard I of N (0 <= I < N), e.g. $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Retry this failed run (repeatable); only the listed runs run.
    #[arg(long)]
    pub retry: Vec<String>,
    /// Override run.checkpoint_interval_s (never changes results).
    #[arg(long)]
    pub checkpoint_interval_s: Option<f64>,
    /// Run even when the estimated cost of the runs to do exceeds the guard of
    /// 1000 core-hours (`rootdem check` prints the estimate).
    #[arg(long)]
    pub allow_cost: bool,
    /// Take over the finished packings and penetration tests of this folder whose settings
    /// equal the job's (hard links; repeatable), instead of running them again.
    #[arg(long, value_name = "DIR")]
    pub reuse: Vec<PathBuf>,
}

#[derive(Args, Debug)]
pub struct StatusArgs {
    /// Output folder of `rootdem run`.
    pub dir: PathBuf,
    /// Print only the shard indices (comma-separated, for sbatch --array) of N shards that
    /// still have runs to do (failed and blocked runs do not count).
    #[arg(long)]
    pub pending_shards: Option<u32>,
    /// Re-compute the checksum of every done run's result files (default: a cheap check of
    /// their presence, size and recorded checksum).
    #[arg(long)]
    pub verify: bool,
    /// Print the status as JSON (the runs, the counts and the cost left) instead of a table.
    #[arg(long, conflicts_with = "pending_shards")]
    pub json: bool,
}

pub fn check(job: &Path) -> Result<()> {
    let (job, _) = load_job(Some(job))?;
    let plan = Plan::new(&job)?;
    crate::ensemble::plan::check_geometry(&job)?;
    let all: Vec<usize> = (0..plan.tasks.len()).collect();
    let (p, q, g) = plan.counts(&all);
    println!(
        "job valid: {} runs: {p} packings, {q} penetrations, {g} growths; physics hash {}",
        plan.tasks.len(),
        job.physics().hash()
    );
    let mut total = 0.0;
    // One write per block, not per line (stdout is line-buffered): a million runs list in
    // about a second.
    let mut listing = std::io::BufWriter::new(std::io::stdout().lock());
    for t in &plan.tasks {
        total += t.cost;
        let deps: Vec<&str> = t.deps.iter().map(|&d| plan.tasks[d].id.as_str()).collect();
        writeln!(
            listing,
            "  {:50} {:12} {:10.2e} particle-steps{}",
            t.id,
            t.kind_name(),
            t.cost,
            if deps.is_empty() {
                String::new()
            } else {
                format!("  needs {}", deps.join(", "))
            }
        )?;
    }
    drop(listing);
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let speed = super::speed::machine_speed();
    let core_s: f64 = plan
        .tasks
        .iter()
        .map(|t| speed.core_s(t.is_growth(), t.cost))
        .sum();
    let hours = core_s / 3600.0;
    println!(
        "estimated cost: {total:.2e} particle-steps = {}{} of core time at {:.2e} particle-steps/s per core for growths, {:.2e} for packings and penetration tests ({}), about {} on {threads} cores{}",
        human_duration(core_s),
        if hours >= 0.1 {
            format!(" ({hours:.1} core-hours)")
        } else {
            String::new()
        },
        speed.growth_rate(),
        speed.soil_rate,
        speed.source,
        human_duration(core_s / threads as f64),
        if hours > COST_GUARD_CORE_HOURS {
            format!(
                "; above the {COST_GUARD_CORE_HOURS} core-hour guard: `rootdem run` needs --allow-cost"
            )
        } else {
            String::new()
        }
    );
    println!(
        "cost model: N × T / dt with T = t_fall + 2 min_phase_time + 0.25 s (packing), travel depth / speed (penetration), 1.5 × travel depth / v_g (growth, at the step its root allows: a fixed inertia_scaling below the automatic one shortens it); travel depth = settled height − 3 d_max"
    );
    Ok(())
}

/// Refuses, before anything is written, a run whose runs still to do (this shard's, not done
/// in `out`'s manifests) are estimated above [`COST_GUARD_CORE_HOURS`].
fn guard_cost(job: &crate::ensemble::Job, out: &Path, shard: Option<Shard>) -> Result<()> {
    use crate::ensemble::manifest::{Status, merged};
    let plan = Plan::new(job)?;
    let done = merged(out)?;
    let speed = super::speed::machine_speed();
    let core_s: f64 = plan
        .select(shard)
        .into_iter()
        .map(|i| &plan.tasks[i])
        .filter(|t| done.get(&t.id).is_none_or(|e| e.status != Status::Done))
        .map(|t| speed.core_s(t.is_growth(), t.cost))
        .sum();
    let hours = core_s / 3600.0;
    if hours <= COST_GUARD_CORE_HOURS {
        return Ok(());
    }
    Err(Error::input(
        "estimated cost",
        format!("{hours:.3e} core-hours"),
        format!(
            "exceeds the guard of {COST_GUARD_CORE_HOURS} core-hours (at {:.2e} particle-steps/s per core for growths, {:.2e} for the rest; `rootdem check` lists the runs): pass --allow-cost to run it",
            speed.growth_rate(),
            speed.soil_rate
        ),
    ))
}

/// `out/NAME` for a job file `NAME.toml`, `out/demo` for the demo.
fn default_out(job: Option<&Path>) -> PathBuf {
    let name = job
        .and_then(|p| p.file_stem())
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "demo".into());
    Path::new(crate::storage::outputs::DEFAULT_DIR).join(name)
}

/// Runs the job; returns the exit code (0, or `EXIT_INTERRUPTED` after a signal).
pub fn run(a: RunArgs) -> Result<i32> {
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| default_out(a.job.as_deref()));
    crate::storage::outputs::check_output_folder("--out", &out, a.job.as_deref())?;
    let (job, text) = load_job(a.job.as_deref())?;
    if !a.allow_cost {
        guard_cost(&job, &out, a.shard)?;
    }
    let opts = RunOptions {
        out: out.clone(),
        threads: a.threads,
        shard: a.shard,
        retry: a.retry,
        checkpoint_interval_s: a.checkpoint_interval_s,
        quiet: false,
        reuse: a.reuse,
    };
    let mut progress = Progress::ensemble();
    let report = run_job(&job, &text, &Runners::builtin(), &opts, &mut progress)?;
    for line in report.aggregated.iter().flatten() {
        println!("{line}");
    }
    let runs = report.runs;
    if runs.interrupted {
        eprintln!(
            "rootdem: stopped by a signal; active runs were checkpointed. Run the same command again to resume (exit code {EXIT_INTERRUPTED})."
        );
        return Ok(EXIT_INTERRUPTED);
    }
    if runs.failed > 0 || runs.blocked > 0 {
        return Err(Error::Other(format!(
            "{} runs failed and {} are blocked by them; see `rootdem status {}`, retry with --retry ID",
            runs.failed,
            runs.blocked,
            out.display()
        )));
    }
    println!(
        "rootdem run: {} runs done now, {} were already done, in {}",
        runs.done,
        runs.skipped,
        out.display()
    );
    if runs.helped_force_evaluations > 0 {
        println!(
            "rootdem run: idle workers helped {} force evaluations (the tail help, [run] tail_help)",
            runs.helped_force_evaluations
        );
    }
    Ok(0)
}

pub fn status(a: StatusArgs) -> Result<()> {
    if let Some(0) = a.pending_shards {
        return Err(Error::input("--pending-shards", 0, "must be >= 1"));
    }
    let check = if a.verify {
        crate::ensemble::verify::Check::Full
    } else {
        crate::ensemble::verify::Check::Cheap
    };
    let rows = exec::folder_status_checked(&a.dir, a.pending_shards, check)?;
    if let Some(n) = a.pending_shards {
        let mut shards: Vec<u32> = rows
            .iter()
            .filter(|r| r.status.has_work_left())
            .filter_map(|r| r.shard_of)
            .collect();
        shards.sort();
        shards.dedup();
        let _ = n;
        println!(
            "{}",
            shards
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(",")
        );
        return Ok(());
    }
    let counts: Vec<(RunStatus, usize)> = RunStatus::ALL
        .iter()
        .map(|&st| (st, rows.iter().filter(|r| r.status == st).count()))
        .collect();
    let left: f64 = rows.iter().map(|r| r.remaining_cost).sum();
    let speed = super::speed::machine_speed();
    let left_core_s: f64 = rows
        .iter()
        .map(|r| speed.core_s(r.growth, r.remaining_cost))
        .sum();
    let rate = speed.growth_rate();
    if a.json {
        let json = serde_json::json!({
            "dir": a.dir.display().to_string(),
            "runs": rows,
            "counts": counts.iter().map(|(st, n)| (st.name(), n)).collect::<std::collections::BTreeMap<_, _>>(),
            "remaining_particle_steps": left,
            "remaining_core_s": left_core_s,
            "particle_steps_per_core_s": rate,
            "soil_particle_steps_per_core_s": speed.soil_rate,
        });
        println!("{json:#}");
        return Ok(());
    }
    print_status_table(&rows);
    let counts: Vec<String> = counts.iter().map(|(st, n)| format!("{n} {st}")).collect();
    println!("{} runs: {}", rows.len(), counts.join(", "));
    println!(
        "left to do: {left:.2e} particle-steps, about {} of core time at {rate:.2e} particle-steps/s per core for growths, {:.2e} for the rest (failed and blocked runs not counted)",
        human_duration(left_core_s),
        speed.soil_rate
    );
    Ok(())
}

/// One line per run: kind, status, progress, cost left, wall time, attempts, reason.
fn print_status_table(rows: &[crate::ensemble::status::StatusRow]) {
    let w = rows.iter().map(|r| r.id.len()).max().unwrap_or(2).max(2);
    println!(
        "{:w$}  {:11}  {:11}  {:>6}  {:>9}  {:>10}  {:>8}  reason",
        "id", "kind", "status", "done", "left", "wall (s)", "attempts"
    );
    for r in rows {
        println!(
            "{:w$}  {:11}  {:11}  {:>5.1}%  {:>9.2e}  {:>10.1}  {:>8}  {}",
            r.id,
            r.kind,
            r.status,
            100.0 * r.progress,
            r.remaining_cost,
            r.wall_s,
            r.attempts,
            r.reason
        );
    }
}

/// `rootdem aggregate DIR [--from AGGREGATE]...`: summary.csv, aggregate.h5, figures,
/// report.md, XDMF sidecars.
pub fn aggregate(dir: &Path, from: &[std::path::PathBuf]) -> Result<()> {
    for line in crate::pipeline::aggregate_folder_from(dir, from)? {
        println!("{line}");
    }
    Ok(())
}

/// `rootdem compare A B [--out CSV] [--headline]`: prints the paired comparison (and the
/// headline numbers' changes), optionally writes the cell table as CSV.
pub fn compare(a: &Path, b: &Path, csv: Option<&Path>, force: bool, headline: bool) -> Result<()> {
    use crate::aggregate::compare as cmp;
    // Each read once: a folder's growth files are read whole.
    let (ca, cb) = cmp::load_pair(a, b)?;
    let c = cmp::compare_collected(&ca, &cb, b)?;
    print!("{}", cmp::table_text(&c));
    if headline {
        print!("{}", cmp::headline_text(&cmp::headline_deltas_of(&ca, &cb)));
    }
    if let Some(out) = csv {
        crate::storage::outputs::check_output_file("--out", out, &[a, b], force)?;
        crate::storage::atomic::write_text(out, &crate::aggregate::compare::csv_text(&c)?)?;
        println!("wrote {}", out.display());
    }
    Ok(())
}
