//! The ensemble commands: check, run, status, aggregate.

use crate::ensemble::exec::{self, EXIT_INTERRUPTED, RunOptions, folder_status};
use crate::ensemble::plan::{Plan, Shard, TaskKind};
use crate::ensemble::{Job, Runners};
use crate::error::{Error, Result};
use clap::Args;
use std::path::{Path, PathBuf};

/// The built-in demo job (`rootdem run` without a job file).
pub const DEMO_JOB: &str = include_str!("../../jobs/demo.toml");

/// Particle-steps per second of one thread assumed by the cost estimate: the dense-packing
/// benchmark with a root (BENCHMARKS.md: ~3.7e7 soil only, ×1/1.2 with a root).
pub const ASSUMED_RATE: f64 = 3.0e7;

#[derive(Args, Debug)]
pub struct RunArgs {
    /// Job file (TOML); without it, the built-in demo job.
    pub job: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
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
}

fn load(job: Option<&Path>) -> Result<(Job, String)> {
    match job {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| Error::bad_file(p.display(), format!("cannot read: {e}")))?;
            Ok((Job::load(p)?, text))
        }
        None => Ok((Job::parse(DEMO_JOB)?, DEMO_JOB.to_string())),
    }
}

pub fn check(job: &Path) -> Result<()> {
    let (job, _) = load(Some(job))?;
    let plan = Plan::new(&job)?;
    let all: Vec<usize> = (0..plan.tasks.len()).collect();
    let (p, q, g) = plan.counts(&all);
    println!(
        "job valid: {} runs: {p} packings, {q} penetrations, {g} growths; physics hash {}",
        plan.tasks.len(),
        job.physics().hash()
    );
    let mut total = 0.0;
    for t in &plan.tasks {
        total += t.cost;
        let deps: Vec<&str> = t.deps.iter().map(|&d| plan.tasks[d].id.as_str()).collect();
        println!(
            "  {:50} {:12} {:10.2e} particle-steps{}",
            t.id,
            t.kind_name(),
            t.cost,
            if deps.is_empty() {
                String::new()
            } else {
                format!("  needs {}", deps.join(", "))
            }
        );
    }
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    println!(
        "estimated cost: {total:.2e} particle-steps = {:.1} core-hours at {ASSUMED_RATE:.1e} particle-steps/s per core, ~{:.2} h on {threads} cores",
        total / ASSUMED_RATE / 3600.0,
        total / ASSUMED_RATE / 3600.0 / threads as f64
    );
    println!(
        "cost model: N × T / dt with T = t_fall + 2 min_phase_time + 0.25 s (packing), travel depth / speed (penetration), 1.5 × travel depth / v_g (growth); travel depth = settled height − 3 d_max"
    );
    Ok(())
}

/// Runs the job; returns the exit code (0, or `EXIT_INTERRUPTED` after a signal).
pub fn run(a: RunArgs) -> Result<i32> {
    crate::storage::outputs::check_output_folder("--out", &a.out, a.job.as_deref())?;
    let (job, text) = load(a.job.as_deref())?;
    if let Some(s) = a.checkpoint_interval_s
        && !(s.is_finite() && s >= 0.0)
    {
        return Err(Error::input(
            "--checkpoint-interval-s",
            s,
            "must be a finite number >= 0",
        ));
    }
    let opts = RunOptions {
        out: a.out.clone(),
        threads: a.threads,
        shard: a.shard,
        retry: a.retry,
        checkpoint_interval_s: a.checkpoint_interval_s,
        quiet: false,
    };
    let report = exec::run(&job, &text, &Runners::builtin(), &opts)?;
    // Aggregate what is there (also after failures); shards leave it to the aggregation step.
    if !report.interrupted && a.shard.is_none() {
        aggregate(&a.out)?;
    }
    if report.interrupted {
        eprintln!(
            "rootdem: stopped by a signal; active runs were checkpointed. Run the same command again to resume (exit code {EXIT_INTERRUPTED})."
        );
        return Ok(EXIT_INTERRUPTED);
    }
    if report.failed > 0 || report.blocked > 0 {
        return Err(Error::Other(format!(
            "{} runs failed and {} are blocked by them; see `rootdem status {}`, retry with --retry ID",
            report.failed,
            report.blocked,
            a.out.display()
        )));
    }
    println!(
        "rootdem run: {} runs done now, {} were already done, in {}",
        report.done,
        report.skipped,
        a.out.display()
    );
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
            .filter(|r| !matches!(r.status.as_str(), "done" | "failed" | "blocked"))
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
    let w = rows.iter().map(|r| r.id.len()).max().unwrap_or(2).max(2);
    println!(
        "{:w$}  {:11}  {:11}  {:>10}  {:>8}  reason",
        "id", "kind", "status", "wall (s)", "attempts"
    );
    for r in &rows {
        println!(
            "{:w$}  {:11}  {:11}  {:>10.1}  {:>8}  {}",
            r.id, r.kind, r.status, r.wall_s, r.attempts, r.reason
        );
    }
    let count = |s: &str| rows.iter().filter(|r| r.status == s).count();
    println!(
        "{} runs: {} done, {} running, {} interrupted, {} stale, {} failed, {} blocked, {} pending",
        rows.len(),
        count("done"),
        count("running"),
        count("interrupted"),
        count("stale"),
        count("failed"),
        count("blocked"),
        count("pending")
    );
    Ok(())
}

/// Writes DIR/summary.csv (one line per run with its status and, for packings, Φ and z), then
/// DIR/aggregate.h5, DIR/figures, DIR/report.md and the runs' XDMF sidecars
/// ([`crate::aggregate::aggregate`]).
pub fn aggregate(dir: &Path) -> Result<()> {
    summary_csv(dir)?;
    crate::aggregate::aggregate(dir)?;
    Ok(())
}

/// `rootdem compare A B [--csv OUT]`: prints the paired comparison, optionally writes it as CSV.
pub fn compare(a: &Path, b: &Path, csv: Option<&Path>, force: bool) -> Result<()> {
    let c = crate::aggregate::compare::compare(a, b)?;
    print!("{}", crate::aggregate::compare::table_text(&c));
    if let Some(out) = csv {
        crate::storage::outputs::check_output_file("--csv", out, &[a, b], force)?;
        crate::storage::atomic::write_text(out, &crate::aggregate::compare::csv_text(&c)?)?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

/// Columns of DIR/summary.csv (empty where a value does not apply or the run is not done).
const SUMMARY_COLUMNS: [&str; 15] = [
    "id",
    "kind",
    "seed",
    "protocol",
    "beta",
    "kb_n_m",
    "status",
    "wall_time_s",
    "packing_fraction",
    "contacts_per_grain",
    "penetration_resistance_n",
    "shape_parameter_rad",
    "theta_count",
    "stop_reason",
    "output",
];

/// The result columns of a finished run's file: Φ, z, H, S, θ count, stop reason.
fn summary_results(path: &Path) -> Result<[String; 6]> {
    use crate::storage::h5util::{read_attr_str, read_attr_u64};
    use crate::storage::soil_file::{open_checked, read_result_f64};
    let f = open_checked(path, &["packing", "penetration", "growth"])?;
    let num = |name: &str| {
        read_result_f64(&f, name)
            .map(|x| x.to_string())
            .unwrap_or_default()
    };
    let count = f
        .group("results")
        .ok()
        .and_then(|r| read_attr_u64(&r, "redirection_count").ok())
        .map(|n| n.to_string())
        .unwrap_or_default();
    let stop = f
        .group("run")
        .ok()
        .and_then(|r| read_attr_str(&r, "stop_reason").ok())
        .unwrap_or_default();
    Ok([
        num("packing_fraction"),
        num("contacts_per_grain"),
        num("penetration_resistance_n"),
        num("shape_parameter_rad"),
        count,
        stop,
    ])
}

/// Writes DIR/summary.csv (the `csv` crate: RFC 4180 quoting): one line per run with its
/// status, wall time and, when done, Φ and z (packings), H (penetrations and growths), S, θ
/// count and stop reason (growths), read from its result file.
pub fn summary_csv(dir: &Path) -> Result<()> {
    let rows = folder_status(dir, None)?;
    let job = Job::load(&dir.join(exec::JOB_COPY))?;
    let plan = Plan::new(&job)?;
    let entries = crate::ensemble::manifest::merged(dir)?;
    let mut w = csv::Writer::from_writer(Vec::new());
    let io = |e: csv::Error| Error::Other(format!("summary.csv: {e}"));
    w.write_record(SUMMARY_COLUMNS).map_err(io)?;
    for (t, r) in plan.tasks.iter().zip(&rows) {
        let (seed, protocol, beta, kb) = match &t.kind {
            TaskKind::Packing { seed, protocol } => (*seed, protocol, None, None),
            TaskKind::Penetration {
                seed,
                protocol,
                beta,
            } => (*seed, protocol, Some(*beta), None),
            TaskKind::Growth {
                seed,
                protocol,
                beta,
                kb_n_m,
            } => (*seed, protocol, Some(*beta), Some(*kb_n_m)),
        };
        let out = entries
            .get(&t.id)
            .and_then(|e| e.outputs.first())
            .filter(|_| r.status == "done");
        let results = match out {
            // An unreadable file is reported by `status` and `aggregate`; its cells stay empty.
            Some(o) => summary_results(&dir.join(o)).unwrap_or_default(),
            None => Default::default(),
        };
        let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
        let mut rec = vec![
            t.id.clone(),
            t.kind_name().to_string(),
            seed.to_string(),
            protocol.clone(),
            opt(beta),
            opt(kb),
            r.status.clone(),
            format!("{:.3}", r.wall_s),
        ];
        rec.extend(results);
        rec.push(out.cloned().unwrap_or_default());
        w.write_record(&rec).map_err(io)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Other(format!("summary.csv: {e}")))?;
    let text = String::from_utf8(bytes).map_err(|e| Error::Other(e.to_string()))?;
    let path = dir.join("summary.csv");
    crate::storage::atomic::write_text(&path, &text)?;
    let done = rows.iter().filter(|r| r.status == "done").count();
    println!("{}: {} runs, {done} done", path.display(), rows.len());
    Ok(())
}
