//! `rootdem run JOB --out NEW --reuse OLD`: the packings and penetration tests that folder OLD
//! finished with the same settings are taken over (hard links of their result files, copies
//! across file systems, with their manifest entries) instead of being run again. A study that
//! changes only growth settings (dt_safety, λ, the root's contact model) then spends its time
//! on growths alone.
//!
//! A run is taken over only when what it computes from is equal: a packing's
//! [`Job::deposit_config`], a penetration test's `deposit_config` and [`Job::penetrate_config`]
//! (the runners read nothing else; the run ids fix seed, protocol and β). OLD's settings are
//! its `job-physics.toml` read as it was written, keys it leaves out at the baseline (as
//! [`super::physics`] defines them), so a default changed since OLD was made is never taken for
//! OLD's. Its result files must pass the full check ([`super::verify`]). Growth runs are never
//! taken over: they depend on every setting, and a folder with the same physics is resumed, not
//! copied.

use super::job::Job;
use super::manifest::{Entry, Manifest, Status, merged, now_unix_s};
use super::physics::{PHYSICS_FILE, Physics};
use super::plan::{Plan, TaskKind};
use super::verify::{self, Check};
use crate::error::{Error, Result};
use crate::scenes::baseline::{baseline, fill_missing};
use std::path::{Path, PathBuf};

/// A folder to take finished runs from, read and checked before any work starts.
pub struct Source {
    pub dir: PathBuf,
    /// The job as OLD's physics defines it (this job's ensemble and run tables).
    job: Job,
}

/// What [`adopt`] took over from one source.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Adopted {
    pub packings: usize,
    pub penetrations: usize,
    /// Runs OLD has done but whose settings differ here (not taken).
    pub differing: usize,
}

impl Source {
    /// Opens `dir` as a source for `job`; the error names `--reuse` and the folder.
    pub fn open(dir: &Path, job: &Job) -> Result<Source> {
        let path = dir.join(PHYSICS_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            Error::input(
                "--reuse",
                dir.display(),
                format!("must be a folder of `rootdem run` with {PHYSICS_FILE} ({e})"),
            )
        })?;
        let physics = Physics::parse(&text)?;
        Ok(Source {
            dir: dir.to_path_buf(),
            job: job_with_physics(job, &physics)
                .map_err(|e| Error::input("--reuse", dir.display(), e.to_string()))?,
        })
    }
}

/// Keys of OLD's `[penetration]` not filled from the baseline: the rod takes radius, friction
/// and β from the root and the run, and an absent speed means the root's growth rate.
const PENETRATION_UNFILLED: [&str; 4] = ["radius_m", "friction", "beta", "speed_m_s"];

/// `job` with its physical tables replaced by `physics`'s, each key `physics` leaves out set
/// to its baseline value (what its silence means).
fn job_with_physics(job: &Job, physics: &Physics) -> Result<Job> {
    let full = |table: &toml::Table, name: &str, unfilled: &[&str]| {
        let mut base = baseline(name);
        base.retain(|k, _| !unfilled.contains(&k));
        let mut t = table.clone();
        fill_missing(&mut t, base);
        t
    };
    let mut deposit = physics.deposit.clone();
    deposit.insert("seed".into(), toml::Value::Integer(0));
    deposit.insert("protocol".into(), toml::Value::String("dense".into()));
    Ok(Job {
        deposit: crate::storage::toml_text::from_table(&deposit, "deposit")?,
        root: full(&physics.root, "root", &[]),
        growth: full(&physics.growth, "growth", &[]),
        penetration: full(&physics.penetration, "penetration", &PENETRATION_UNFILLED),
        ..job.clone()
    })
}

/// A typed config as the TOML table it writes: every field, floats in round-trip text.
fn table<T: serde::Serialize>(config: &T) -> Option<toml::Table> {
    toml::Table::try_from(config).ok()
}

/// Whether run `kind` computes the same thing under jobs `a` and `b`; growths never do here.
fn same_inputs(kind: &TaskKind, a: &Job, b: &Job) -> Result<bool> {
    Ok(match kind {
        TaskKind::Packing { seed, protocol } => {
            table(&a.deposit_config(*seed, protocol)) == table(&b.deposit_config(*seed, protocol))
        }
        TaskKind::Penetration {
            seed,
            protocol,
            beta,
        } => {
            table(&a.deposit_config(*seed, protocol)) == table(&b.deposit_config(*seed, protocol))
                && table(&a.penetrate_config(*beta)?) == table(&b.penetrate_config(*beta)?)
        }
        TaskKind::Growth { .. } => false,
    })
}

/// Takes over from `src` every selected packing and penetration test that is not done in
/// `out` (nor begun there: a run folder with files in it is left to resume), is done in
/// `src` with result files that pass the full check, and has the same inputs. Entries go into
/// `manifest` (the caller writes it); files are hard-linked, or copied where links fail.
pub fn adopt(
    job: &Job,
    plan: &Plan,
    selected: &[usize],
    manifest: &mut Manifest,
    out: &Path,
    src: &Source,
) -> Result<Adopted> {
    let theirs = merged(&src.dir)?;
    let ours = merged(out)?;
    let mut got = Adopted::default();
    for &i in selected {
        let task = &plan.tasks[i];
        let done_here = |id: &str| {
            ours.get(id)
                .or(manifest.entries.get(id))
                .is_some_and(|e| e.status == Status::Done)
        };
        let Some(e) = theirs.get(&task.id).filter(|e| e.status == Status::Done) else {
            continue;
        };
        if matches!(task.kind, TaskKind::Growth { .. }) || done_here(&task.id) {
            continue;
        }
        if !same_inputs(&task.kind, job, &src.job)? {
            got.differing += 1;
            continue;
        }
        if begun(&out.join("runs").join(&task.id))
            || verify::problem(&src.dir, e, Check::Full).is_some()
        {
            continue;
        }
        link_outputs(&src.dir, out, e)?;
        manifest
            .entries
            .insert(task.id.clone(), taken_over(e, &src.dir));
        match task.kind {
            TaskKind::Packing { .. } => got.packings += 1,
            _ => got.penetrations += 1,
        }
    }
    Ok(got)
}

/// Whether a run folder exists with anything in it.
fn begun(run_dir: &Path) -> bool {
    std::fs::read_dir(run_dir).is_ok_and(|mut d| d.next().is_some())
}

/// `e` as this folder records it: done, saying where from.
fn taken_over(e: &Entry, from: &Path) -> Entry {
    Entry {
        reason: format!("taken over from {} (--reuse)", from.display()),
        updated_unix_s: now_unix_s(),
        ..e.clone()
    }
}

/// Hard-links (or copies) the result files of `e` from folder `from` into folder `to`.
fn link_outputs(from: &Path, to: &Path, e: &Entry) -> Result<()> {
    for rel in &e.outputs {
        let (src, dst) = (from.join(rel), to.join(rel));
        if let Some(parent) = dst.parent() {
            std::fs::create_dir_all(parent)?;
        }
        if std::fs::hard_link(&src, &dst).is_err() {
            std::fs::copy(&src, &dst).map_err(|err| {
                Error::Other(format!(
                    "cannot copy {} to {}: {err}",
                    src.display(),
                    dst.display()
                ))
            })?;
        }
    }
    Ok(())
}
