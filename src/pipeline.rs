//! A whole job, as `rootdem run` does it: the runs ([`crate::ensemble::exec`]), then, unless
//! interrupted or a shard, summary.csv and the aggregation ([`crate::aggregate`]). The top
//! library layer: the CLI parses, calls these and prints.

use crate::aggregate::summary::summary_csv;
use crate::ensemble::exec::{RunOptions, RunReport, run_observed};
use crate::ensemble::{Job, Observer, Runners};
use crate::error::{Error, Result};
use std::path::Path;

/// The built-in demo job (`rootdem run` without a job file).
pub const DEMO_JOB: &str = include_str!("../jobs/demo.toml");

/// A job file's parsed content and its text (kept in the folder), or the demo's.
pub fn load_job(path: Option<&Path>) -> Result<(Job, String)> {
    match path {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| Error::bad_file(p.display(), format!("cannot read: {e}")))?;
            Ok((Job::load(p)?, text))
        }
        None => Ok((Job::parse(DEMO_JOB)?, DEMO_JOB.to_string())),
    }
}

/// What [`run_job`] did: the runs, and the aggregation's report lines (None when it was left
/// to a later `rootdem aggregate`: interrupted, or one shard).
#[derive(Debug)]
pub struct JobReport {
    pub runs: RunReport,
    pub aggregated: Option<Vec<String>>,
}

/// Runs the job into `opts.out`, then writes summary.csv and aggregates what is there (also
/// after failures); `obs` follows the runs.
pub fn run_job(
    job: &Job,
    job_text: &str,
    runners: &Runners,
    opts: &RunOptions,
    obs: &mut dyn Observer,
) -> Result<JobReport> {
    let runs = run_observed(job, job_text, runners, opts, obs)?;
    let aggregated = if !runs.interrupted && opts.shard.is_none() {
        Some(aggregate_folder(&opts.out)?)
    } else {
        None
    };
    Ok(JobReport { runs, aggregated })
}

/// `rootdem aggregate DIR`: summary.csv, then aggregate.h5, figures, report.md and the XDMF
/// sidecars; returns the lines that say what was written and what is missing.
pub fn aggregate_folder(dir: &Path) -> Result<Vec<String>> {
    aggregate_folder_from(dir, &[])
}

/// `rootdem aggregate DIR --from FILE...`: [`aggregate_folder`], with the runs the folder lacks
/// taken from those aggregates ([`crate::aggregate::take_over`]); every source is read and
/// checked before anything is written.
pub fn aggregate_folder_from(dir: &Path, from: &[std::path::PathBuf]) -> Result<Vec<String>> {
    let mut sources = crate::aggregate::take_over::open_sources(dir, from)?;
    let (c, s) = match crate::aggregate::aggregate_with(dir, &mut sources) {
        Ok(cs) => cs,
        Err(e) => {
            // From the run files alone, so that a failed aggregation still leaves it.
            summary_csv(dir, None)?;
            return Err(e);
        }
    };
    let mut lines = vec![summary_csv(dir, Some(&c))?];
    lines.extend(sources.iter().map(|s| s.outcome()));
    lines.extend(crate::aggregate::outcome_lines(dir, &c, &s));
    Ok(lines)
}
