//! Executing a plan: folder lock, physics check, manifest, signals, the rayon pool, progress
//! and the closing summary.
//!
//! The coordinator (the calling thread) owns the manifest and the display; runs execute on a
//! rayon pool of `threads` workers, at most `threads` at a time, started in plan order as their
//! dependencies finish; HDF5 goes through the one I/O thread (see [`super::runners`]). Each run is
//! deterministic and its force loop gives the same bits on one thread or split; while fewer runs
//! are active than threads, the idle workers help the active runs' force loops
//! ([`crate::engine::contacts::Helpers`]). Results do not depend on the thread count.
//!
//! Signals (SIGINT, SIGTERM, SIGUSR1) set a stop flag: no new run starts, each active run saves a
//! checkpoint and returns, the manifest records them as interrupted, and `run` returns with
//! `interrupted = true` (the CLI exits with code 130). A second SIGINT/SIGTERM exits at once
//! (code 130) — checkpoints already on disk stay valid.

use super::job::Job;
use super::manifest::{Entry, Manifest, Status, manifest_name, merged, now_unix_s};
use super::observer::{Ended, Lines, Observer, PlannedRun, Silent};
use super::physics::Physics;
use super::plan::{Plan, Shard, Task};
use super::runners::Runners;
use super::runners::context::{DepOutput, Event, Io, RunContext, TaskOutcome};
use super::status::RunStatus;
use super::verify::{self, Check};
use crate::engine::contacts::Helpers;
use crate::error::{Error, Result};
use crate::scenes::warning::Warning;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

pub use super::lock::{FolderLock, folder_busy, lock_folder};
pub use super::status::{JOB_COPY, StatusRow, folder_status, folder_status_checked};

pub use super::physics::PHYSICS_FILE;
/// Exit code of a run stopped by a signal.
pub const EXIT_INTERRUPTED: i32 = 130;

/// How to run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    pub out: PathBuf,
    /// Worker threads (0: the job's `run.threads`, and if that is 0 too, all cores).
    pub threads: usize,
    pub shard: Option<Shard>,
    /// Run only these failed (or any) runs again.
    pub retry: Vec<String>,
    /// Overrides `run.checkpoint_interval_s`.
    pub checkpoint_interval_s: Option<f64>,
    /// No progress lines ([`run`] only; [`run_observed`] shows what its observer shows).
    pub quiet: bool,
    /// Folders whose finished packings and penetration tests with the same inputs are taken
    /// over instead of run again ([`super::reuse`]).
    pub reuse: Vec<PathBuf>,
}

/// One line of the closing summary.
#[derive(Clone, Debug)]
pub struct SummaryRow {
    pub id: String,
    pub status: RunStatus,
    pub wall_s: f64,
    pub note: String,
}

/// What a call to [`run`] did.
#[derive(Clone, Debug, Default)]
pub struct RunReport {
    pub done: usize,
    pub skipped: usize,
    pub failed: usize,
    pub blocked: usize,
    pub interrupted: bool,
    pub rows: Vec<SummaryRow>,
    /// Done runs whose results were lost or damaged, done again: (id, what was wrong).
    pub redone: Vec<(String, String)>,
    /// Force evaluations that idle workers helped with (split over the pool while fewer runs
    /// were active than threads; bitwise the same results).
    pub helped_force_evaluations: u64,
}

/// Binds `dir` to the job's physics, or refuses a job whose physics differ from the folder's.
pub fn check_physics(dir: &Path, job: &Job) -> Result<()> {
    let path = dir.join(PHYSICS_FILE);
    let mine = job.physics();
    if path.exists() {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| Error::bad_file(path.display(), format!("cannot read: {e}")))?;
        let theirs = Physics::parse(&text)?.without_defaults();
        let diff = theirs.diff(&mine);
        if !diff.is_empty() {
            return Err(Error::input(
                "job physics",
                format!("{} differences from {}", diff.len(), path.display()),
                format!(
                    "must equal the physics the folder was started with (use another --out for new physics):\n  {}",
                    diff.join("\n  ")
                ),
            ));
        }
        Ok(())
    } else {
        // The manifests record the physics hash too: a folder whose physics file was lost
        // still refuses other physics, and gets its file back from a job with the same.
        let hash = mine.hash();
        for m in super::manifest::manifest_files(dir) {
            let theirs = Manifest::read(&m)?.physics_hash;
            if !theirs.is_empty() && theirs != hash {
                return Err(Error::input(
                    "job physics",
                    format!("hash {hash}"),
                    format!(
                        "must equal the physics the folder was started with: {} records physics hash {theirs} ({PHYSICS_FILE} is missing, so the differences cannot be listed; use another --out for new physics)",
                        m.display()
                    ),
                ));
            }
        }
        crate::storage::atomic::write_text(&path, &mine.canonical())
    }
}

/// Runs the job's plan (or one shard of it) into `opts.out`, showing plain progress lines on
/// stderr unless `opts.quiet`.
pub fn run(job: &Job, job_text: &str, runners: &Runners, opts: &RunOptions) -> Result<RunReport> {
    if opts.quiet {
        run_observed(job, job_text, runners, opts, &mut Silent)
    } else {
        run_observed(job, job_text, runners, opts, &mut Lines::default())
    }
}

/// Runs the job's plan (or one shard of it) into `opts.out`, telling `obs` what happens; the
/// closing table goes to `obs` too.
pub fn run_observed(
    job: &Job,
    job_text: &str,
    runners: &Runners,
    opts: &RunOptions,
    obs: &mut dyn Observer,
) -> Result<RunReport> {
    let out = &opts.out;
    let (threads, interval) = run_settings(job, opts)?;
    // What the tables alone cannot validate (costs, step counts, the root's start), before the
    // folder is touched.
    let plan = Plan::new(job)?;
    super::plan::check_geometry(job)?;
    let sources = open_sources(out, job, &opts.reuse)?;
    let _lock = prepare_folder(out, opts.shard, job, job_text)?;
    let selected = plan.select(opts.shard);
    check_retry(&plan, &selected, &opts.retry)?;
    let manifest_path = out.join(manifest_name(opts.shard));
    let mut manifest = if manifest_path.exists() {
        Manifest::read(&manifest_path)?
    } else {
        Manifest::new(&job.physics().hash())
    };
    manifest.physics_hash = job.physics().hash();
    for src in &sources {
        let got = super::reuse::adopt(job, &plan, &selected, &mut manifest, out, src)?;
        obs.line(&format!(
            "reuse {}: took over {} packings and {} penetration tests{}",
            src.dir.display(),
            got.packings,
            got.penetrations,
            match got.differing {
                0 => String::new(),
                n => format!("; {n} done there with other settings, run here"),
            }
        ));
    }
    manifest.write(&manifest_path)?;
    let mut s = Scheduler::new(&plan, &selected, manifest, manifest_path, opts)?;
    let stop = Arc::new(AtomicBool::new(false));
    let signals = Signals::register(&stop)?;
    let (io, io_thread) = Io::start();
    let todo: Vec<PlannedRun> = s.todo(&selected);
    // At most one worker per run to do, unless the idle ones help the running runs (then a
    // single run on 2 threads is split over both from the start).
    let threads = match job.run.tail_help {
        true => threads,
        false => threads.min(todo.len().max(1)),
    };
    let helpers = Arc::new(Helpers::default());
    let attach = helpers.clone();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|k| format!("rootdem-run-{k}"))
        .start_handler(move |_| attach.attach())
        .build()
        .map_err(|e| Error::Other(format!("thread pool: {e}")))?;
    obs.begin(&todo);
    obs.line(&format!(
        "rootdem run: {} runs in {}{}, {} already done, {} to do, {threads} threads, checkpoint every {interval} s",
        selected.len(),
        out.display(),
        opts.shard.map(|s| format!(" (shard {}/{})", s.index, s.count)).unwrap_or_default(),
        s.report.skipped,
        todo.len()
    ));
    for (id, why) in &s.report.redone {
        obs.line(&format!("redo {id}: it was done, but {why}"));
    }
    let shared = Shared {
        job: Arc::new(job.clone()),
        runners,
        io: io.clone(),
        interval,
        stop: stop.clone(),
        helpers: helpers.clone(),
        started: Arc::new(AtomicUsize::new(0)),
    };
    s.drive(&pool, &shared, threads, obs);
    s.report.helped_force_evaluations = helpers.helped();
    drop(shared);
    drop(io);
    let _ = io_thread.join();
    drop(signals);
    obs.end();
    if stop.load(Ordering::SeqCst) {
        s.report.interrupted = true;
    }
    obs.line(&summary_table(&s.report.rows));
    match s.first_error {
        Some(e) => Err(e),
        None => Ok(s.report),
    }
}

/// Creates the folder, locks it, clears dead writers' temporaries, binds it to the job's
/// physics and keeps a copy of the job.
fn prepare_folder(
    out: &Path,
    shard: Option<Shard>,
    job: &Job,
    job_text: &str,
) -> Result<FolderLock> {
    crate::storage::outputs::check_output_folder("--out", out, None)?;
    std::fs::create_dir_all(out).map_err(|e| {
        Error::Other(format!(
            "cannot create the output folder {}: {e}",
            out.display()
        ))
    })?;
    let lock = lock_folder(out, shard)?;
    // Temporaries of killed writers, anywhere in the folder (other shards may be writing theirs).
    use crate::storage::atomic::{Cleaning, clean_temporaries};
    clean_temporaries(
        out,
        if lock.exclusive {
            Cleaning::All
        } else {
            Cleaning::DeadWriters
        },
    );
    check_physics(out, job)?;
    crate::storage::atomic::write_text(&out.join(JOB_COPY), job_text)?;
    std::fs::create_dir_all(out.join("runs"))?;
    Ok(lock)
}

/// Opens the `--reuse` folders (refusing the output folder itself) before any work starts.
fn open_sources(out: &Path, job: &Job, dirs: &[PathBuf]) -> Result<Vec<super::reuse::Source>> {
    let same = |d: &Path| match (d.canonicalize(), out.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    dirs.iter()
        .map(|d| {
            if same(d) {
                return Err(Error::input(
                    "--reuse",
                    d.display(),
                    "must be another folder than --out (a folder resumes its own runs)",
                ));
            }
            super::reuse::Source::open(d, job)
        })
        .collect()
}

/// Refuses `--retry` ids that are not runs of the job or not in the shard.
fn check_retry(plan: &Plan, selected: &[usize], retry: &[String]) -> Result<()> {
    for id in retry {
        match plan.index_of(id) {
            Some(i) if selected.contains(&i) => {}
            Some(_) => return Err(Error::input("--retry", id, "is not in this shard")),
            None => {
                return Err(Error::input(
                    "--retry",
                    id,
                    "must be a run id of the job (see rootdem check)",
                ));
            }
        }
    }
    Ok(())
}

/// The worker count (the option, else the job's `run.threads`, else all cores) and checkpoint
/// interval (the option, else the job's) of a run, checked against their limits: workers at
/// most [`super::job::THREADS_PER_CORE`] per available core.
fn run_settings(job: &Job, opts: &RunOptions) -> Result<(usize, f64)> {
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let (field, threads) = match (opts.threads, job.run.threads) {
        (0, 0) => ("--threads", cores),
        (0, t) => ("run.threads", t),
        (t, _) => ("--threads", t),
    };
    super::job::check_threads(field, threads, Some(cores))?;
    let interval = match opts.checkpoint_interval_s {
        Some(s) => {
            super::job::check_checkpoint_interval("--checkpoint-interval-s", s)?;
            s
        }
        None => job.run.checkpoint_interval_s,
    };
    Ok((threads, interval))
}

/// SIGINT, SIGTERM and SIGUSR1 set the stop flag; a second SIGINT/SIGTERM while stopping exits
/// at once. Unregistered on drop.
struct Signals(Vec<signal_hook::SigId>);

impl Signals {
    fn register(stop: &Arc<AtomicBool>) -> Result<Signals> {
        use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
        let mut ids = Vec::new();
        for sig in [SIGINT, SIGTERM] {
            ids.push(
                signal_hook::flag::register_conditional_shutdown(
                    sig,
                    EXIT_INTERRUPTED,
                    stop.clone(),
                )
                .map_err(Error::Io)?,
            );
        }
        for sig in [SIGINT, SIGTERM, SIGUSR1] {
            ids.push(signal_hook::flag::register(sig, stop.clone()).map_err(Error::Io)?);
        }
        Ok(Signals(ids))
    }
}

impl Drop for Signals {
    fn drop(&mut self) {
        for id in self.0.drain(..) {
            signal_hook::low_level::unregister(id);
        }
    }
}

/// What every run of a session shares.
struct Shared<'a> {
    job: Arc<Job>,
    runners: &'a Runners,
    io: Io,
    interval: f64,
    stop: Arc<AtomicBool>,
    /// The idle workers' help to the active runs' force loops.
    helpers: Arc<Helpers>,
    /// Runs that have begun executing on the pool (see [`Scheduler::spawned`]).
    started: Arc<AtomicUsize>,
}

/// A selected run's state in this session.
#[derive(Clone, Copy, PartialEq, Debug)]
enum State {
    Todo,
    Active,
    Done,
    Failed,
    Blocked,
    /// Not this session's: another shard's, or not among `--retry`.
    Skipped,
}

/// The coordinator's state: each run's [`State`], the outputs of done runs, the manifest.
struct Scheduler<'p> {
    plan: &'p Plan,
    out: PathBuf,
    state: Vec<State>,
    outputs: HashMap<usize, Vec<PathBuf>>,
    manifest: Manifest,
    manifest_path: PathBuf,
    report: RunReport,
    active: usize,
    /// Latest progress fraction of each active run (recorded when it is interrupted, and in
    /// the running entries every checkpoint interval: [`Scheduler::save_progress`]).
    progress: HashMap<usize, f64>,
    /// When the running entries' progress was last written to the manifest.
    progress_saved: Instant,
    first_error: Option<Error>,
    /// Run locks held for the active runs (released once the manifest records the outcome).
    run_locks: HashMap<usize, std::fs::File>,
    /// Runs to do that another runner holds: started here if it lets go of them undone.
    elsewhere: std::collections::BTreeSet<usize>,
    /// Runs queued on the pool so far.
    spawned: usize,
}

impl<'p> Scheduler<'p> {
    /// The state of every run: done (with verified files), failed before, to do or skipped.
    fn new(
        plan: &'p Plan,
        selected: &[usize],
        manifest: Manifest,
        manifest_path: PathBuf,
        opts: &RunOptions,
    ) -> Result<Self> {
        let out = opts.out.clone();
        let known = merged(&out)?;
        let mut s = Scheduler {
            plan,
            out,
            state: vec![State::Skipped; plan.tasks.len()],
            outputs: HashMap::new(),
            manifest,
            manifest_path,
            report: RunReport::default(),
            active: 0,
            progress: HashMap::new(),
            progress_saved: Instant::now(),
            first_error: None,
            run_locks: HashMap::new(),
            elsewhere: Default::default(),
            spawned: 0,
        };
        for (i, t) in plan.tasks.iter().enumerate() {
            let entry = s.manifest.entries.get(&t.id).or_else(|| known.get(&t.id));
            if let Some(e) = entry.filter(|e| e.status == Status::Done) {
                // A done run of this runner whose results are lost or damaged is done again:
                // every byte of its files is verified (results are deterministic, so runs built
                // on a redone one stay valid).
                match selected
                    .contains(&i)
                    .then(|| verify::problem(&s.out, e, Check::Full))
                    .flatten()
                {
                    None => {
                        s.state[i] = State::Done;
                        let files = e.outputs.iter().map(|p| s.out.join(p)).collect();
                        s.outputs.insert(i, files);
                        continue;
                    }
                    Some(p) => s.report.redone.push((t.id.clone(), p)),
                }
            }
            if !selected.contains(&i) {
                continue;
            }
            let failed = entry.is_some_and(|e| e.status == Status::Failed);
            s.state[i] = if !opts.retry.is_empty() {
                if opts.retry.contains(&t.id) {
                    State::Todo
                } else {
                    State::Skipped
                }
            } else if failed {
                State::Failed
            } else {
                State::Todo
            };
        }
        s.report.skipped = selected
            .iter()
            .filter(|&&i| s.state[i] == State::Done)
            .count();
        Ok(s)
    }

    /// The runs to do, with their cost and the share an interrupted one has done already.
    fn todo(&self, selected: &[usize]) -> Vec<PlannedRun> {
        selected
            .iter()
            .filter(|&&i| self.state[i] == State::Todo)
            .map(|&i| {
                let id = self.plan.tasks[i].id.clone();
                let done = self
                    .manifest
                    .entries
                    .get(&id)
                    .filter(|e| e.status == Status::Interrupted)
                    .map_or(0.0, |e| e.progress.clamp(0.0, 1.0));
                PlannedRun {
                    index: i,
                    id,
                    cost: self.plan.tasks[i].cost,
                    done,
                }
            })
            .collect()
    }

    /// Starts what is ready and handles events until no run is active.
    fn drive(
        &mut self,
        pool: &rayon::ThreadPool,
        shared: &Shared,
        threads: usize,
        obs: &mut dyn Observer,
    ) {
        let (tx, rx) = mpsc::channel::<Event>();
        loop {
            self.block_dependents();
            let stopping = shared.stop.load(Ordering::SeqCst) || self.first_error.is_some();
            if !stopping {
                self.start_ready(pool, shared, threads, &tx, obs);
            }
            // Workers without a run of their own help the running runs' force loops (bitwise
            // the same results), once every queued run has begun (see engine::contacts::Helpers).
            let all_started = shared.started.load(Ordering::SeqCst) == self.spawned;
            let idle = threads.saturating_sub(self.active);
            let help = all_started && shared.job.run.tail_help;
            shared.helpers.offer(if help { idle } else { 0 });
            // Runs another runner holds are waited for (polled every 200 ms below).
            if self.active == 0 && (stopping || self.elsewhere.is_empty()) {
                shared.helpers.offer(0);
                break;
            }
            let wait = if all_started { 200 } else { 1 };
            match rx.recv_timeout(Duration::from_millis(wait)) {
                Ok(Event::Progress {
                    index,
                    fraction,
                    msg,
                }) => {
                    self.progress.insert(index, fraction);
                    self.save_progress(shared.interval);
                    obs.progress(index, &self.plan.tasks[index].id, fraction, &msg)
                }
                Ok(Event::Finished {
                    index,
                    result,
                    warnings,
                    wall_s,
                }) => self.finished(index, result, &warnings, wall_s, &shared.stop, obs),
                Ok(Event::Warning(text)) => obs.warning(&text),
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    }

    /// Blocks runs whose dependency failed or is blocked.
    fn block_dependents(&mut self) {
        for i in 0..self.plan.tasks.len() {
            if self.state[i] != State::Todo {
                continue;
            }
            let Some(&d) = self.plan.tasks[i]
                .deps
                .iter()
                .find(|&&d| matches!(self.state[d], State::Failed | State::Blocked))
            else {
                continue;
            };
            self.state[i] = State::Blocked;
            self.report.blocked += 1;
            self.report.rows.push(SummaryRow {
                id: self.plan.tasks[i].id.clone(),
                status: RunStatus::Blocked,
                wall_s: 0.0,
                note: format!("needs {}", self.plan.tasks[d].id),
            });
        }
    }

    /// Starts, in plan order, runs whose dependencies are done, up to `threads` active.
    fn start_ready(
        &mut self,
        pool: &rayon::ThreadPool,
        shared: &Shared,
        threads: usize,
        tx: &mpsc::Sender<Event>,
        obs: &mut dyn Observer,
    ) {
        for i in 0..self.plan.tasks.len() {
            if self.active >= threads {
                break;
            }
            let t = &self.plan.tasks[i];
            if self.state[i] != State::Todo || !t.deps.iter().all(|&d| self.state[d] == State::Done)
            {
                continue;
            }
            match self.claim(i, obs) {
                Ok(true) => {}
                Ok(false) => continue,
                Err(e) => {
                    self.first_error = Some(e);
                    break;
                }
            }
            let t = &self.plan.tasks[i];
            let earlier = self.mark_running(t);
            if let Err(e) = self.manifest.write(&self.manifest_path) {
                self.first_error = Some(e);
                break;
            }
            let ctx = RunContext::new(
                i,
                shared.job.clone(),
                self.out.join("runs").join(&t.id),
                self.dep_outputs(t),
                shared.io.clone(),
                shared.interval,
                shared.stop.clone(),
                tx.clone(),
                earlier,
            )
            .map(|c| c.with_provenance(t.provenance()));
            self.state[i] = State::Active;
            self.active += 1;
            obs.started(i, &t.id);
            obs.line(&format!("start {}", t.id));
            let runner = shared.runners.for_task(t).clone();
            let (t, txc) = (t.clone(), tx.clone());
            // No worker may be waiting inside another run's force loop when this run is queued.
            shared.helpers.withdraw();
            self.spawned += 1;
            let started = shared.started.clone();
            pool.spawn(move || {
                started.fetch_add(1, Ordering::SeqCst);
                let t0 = Instant::now();
                let (result, warnings) = match ctx {
                    Err(e) => (Err(e), Vec::new()),
                    Ok(ctx) => run_one(&t, ctx, runner.as_ref()),
                };
                let _ = txc.send(Event::Finished {
                    index: i,
                    result,
                    warnings,
                    wall_s: t0.elapsed().as_secs_f64(),
                });
            });
        }
    }

    /// Takes run `i`'s lock so that no other runner on the folder (another shard count) runs it
    /// at once. True: this runner runs it. False: another runner holds it (waited for), or has
    /// finished it meanwhile (then it is done here too, with its verified files).
    fn claim(&mut self, i: usize, obs: &mut dyn Observer) -> Result<bool> {
        use super::lock::{RunClaim, claim_run};
        let id = &self.plan.tasks[i].id;
        let lock = match claim_run(&self.out.join("runs").join(id))? {
            RunClaim::Mine(f) => f,
            RunClaim::Elsewhere => {
                if self.elsewhere.insert(i) {
                    obs.line(&format!("wait {id}: another runner is running it"));
                }
                return Ok(false);
            }
        };
        self.elsewhere.remove(&i);
        // Held now: did another runner finish it since this session read the manifests?
        let theirs = merged(&self.out)?.remove(id);
        if let Some(e) = theirs.filter(|e| e.status == Status::Done)
            && verify::problem(&self.out, &e, Check::Full).is_none()
        {
            obs.line(&format!("skip {id}: done by another runner"));
            obs.finished(i, id, Ended::Dropped);
            let files = e.outputs.iter().map(|p| self.out.join(p)).collect();
            self.outputs.insert(i, files);
            self.state[i] = State::Done;
            self.report.skipped += 1;
            return Ok(false);
        }
        self.run_locks.insert(i, lock);
        Ok(true)
    }

    /// The manifest entry of a run that starts: running, one more attempt. Returns the wall
    /// time of its earlier sessions.
    fn mark_running(&mut self, t: &Task) -> f64 {
        let entry = self
            .manifest
            .entries
            .entry(t.id.clone())
            .or_insert_with(|| Entry {
                id: t.id.clone(),
                kind: t.kind_name().into(),
                ..Default::default()
            });
        entry.status = Status::Running;
        entry.reason.clear();
        entry.attempts += 1;
        entry.updated_unix_s = now_unix_s();
        entry.wall_time_s
    }

    /// The result files of a run's dependencies.
    fn dep_outputs(&self, t: &Task) -> Vec<DepOutput> {
        t.deps
            .iter()
            .map(|&d| DepOutput {
                id: self.plan.tasks[d].id.clone(),
                kind: self.plan.tasks[d].kind.clone(),
                outputs: self.outputs.get(&d).cloned().unwrap_or_default(),
            })
            .collect()
    }

    /// Writes the active runs' latest progress into their running entries, at most once per
    /// checkpoint interval (and once a second), so that `rootdem status` shows how far a run
    /// is while it runs. Between saves a run may have checkpointed less far; the figure is for
    /// display and cost-left estimates, a resumed run goes on from its checkpoint regardless.
    fn save_progress(&mut self, interval_s: f64) {
        if self.progress_saved.elapsed().as_secs_f64() < interval_s.max(1.0) {
            return;
        }
        self.progress_saved = Instant::now();
        for (&index, &fraction) in &self.progress {
            if let Some(e) = self.manifest.entries.get_mut(&self.plan.tasks[index].id) {
                e.progress = fraction;
            }
        }
        if let Err(e) = self.manifest.write(&self.manifest_path) {
            self.first_error.get_or_insert(e);
        }
    }

    /// Records a finished run in the manifest, the states and the report.
    fn finished(
        &mut self,
        index: usize,
        result: Result<TaskOutcome>,
        warnings: &[Warning],
        wall_s: f64,
        stop: &AtomicBool,
        obs: &mut dyn Observer,
    ) {
        self.active -= 1;
        let id = self.plan.tasks[index].id.clone();
        let progress = self.progress.remove(&index);
        let entry = self.manifest.entries.get_mut(&id).expect("entry");
        entry.wall_time_s += wall_s;
        entry.updated_unix_s = now_unix_s();
        let (status, note) = match result {
            Ok(TaskOutcome::Done { outputs, summary }) => {
                entry.status = Status::Done;
                entry.progress = 1.0;
                // A finished run's warnings (e.g. its energy balance) show in `status`.
                let flagged: Vec<String> =
                    warnings.iter().map(|w| format!("WARNING: {w}")).collect();
                entry.reason = flagged.join("; ");
                entry.outputs = outputs
                    .iter()
                    .map(|p| p.strip_prefix(&self.out).unwrap_or(p).display().to_string())
                    .collect();
                let prints: Vec<(u64, u64)> =
                    outputs.iter().map(|p| verify::fingerprint(p)).collect();
                entry.output_bytes = prints.iter().map(|p| p.0).collect();
                entry.output_checksums = prints.iter().map(|p| p.1).collect();
                self.outputs.insert(index, outputs);
                self.state[index] = State::Done;
                self.report.done += 1;
                let note = std::iter::once(summary).chain(flagged).collect::<Vec<_>>();
                (RunStatus::Done, note.join("; "))
            }
            Ok(TaskOutcome::Interrupted) => {
                entry.status = Status::Interrupted;
                entry.progress = progress.unwrap_or(entry.progress);
                entry.reason = "stopped by a signal after a checkpoint".into();
                self.state[index] = State::Todo;
                self.report.interrupted = true;
                (RunStatus::Interrupted, "checkpointed".to_string())
            }
            Err(e @ Error::Storage { .. }) => {
                // Disk full or permissions: not the run's fault. It stays resumable from its
                // last good checkpoint; every active run is asked to stop.
                entry.status = Status::Interrupted;
                entry.progress = progress.unwrap_or(entry.progress);
                entry.reason = e.to_string();
                self.state[index] = State::Todo;
                self.report.interrupted = true;
                stop.store(true, Ordering::SeqCst);
                let note = e.to_string();
                self.first_error.get_or_insert(e);
                (RunStatus::Interrupted, note)
            }
            Err(e) => {
                entry.status = Status::Failed;
                entry.reason = e.to_string();
                self.state[index] = State::Failed;
                self.report.failed += 1;
                (RunStatus::Failed, e.to_string())
            }
        };
        let wall_total = entry.wall_time_s;
        if let Err(e) = self.manifest.write(&self.manifest_path) {
            // Disk full or permissions: stop starting runs; checkpoints stay intact.
            self.first_error.get_or_insert(e);
        }
        // Only now may another runner take the run: it finds the outcome in the manifest.
        self.run_locks.remove(&index);
        obs.line(&format!("{status} {id} ({wall_s:.1} s): {note}"));
        let how = if status == RunStatus::Done {
            Ended::Completed
        } else {
            Ended::Dropped
        };
        obs.finished(index, &id, how);
        self.report.rows.push(SummaryRow {
            id,
            status,
            wall_s: wall_total,
            note,
        });
    }
}

/// Runs one task on a worker thread: log line, the runner (a panic becomes an error), the
/// context's closing; returns the outcome and the warnings the runner raised.
fn run_one(
    t: &Task,
    mut ctx: RunContext,
    runner: &dyn super::runners::TaskRunner,
) -> (Result<TaskOutcome>, Vec<Warning>) {
    ctx.log(&format!(
        "run {} (attempt, program {})",
        t.id,
        crate::VERSION
    ));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| runner.run(t, &mut ctx)))
        .unwrap_or_else(|p| {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(Error::Other(format!("panic: {msg}")))
        });
    let done = matches!(r, Ok(TaskOutcome::Done { .. }));
    let fin = ctx.finish(done);
    if let Err(e) = &r {
        ctx.log(&format!("failed: {e}"));
    }
    let warnings = ctx.take_warnings();
    let result = match (r, fin) {
        (Ok(o), Ok(())) => Ok(o),
        (Err(e), _) | (Ok(_), Err(e)) => Err(e),
    };
    (result, warnings)
}

/// The closing summary table.
pub fn summary_table(rows: &[SummaryRow]) -> String {
    let w = rows.iter().map(|r| r.id.len()).max().unwrap_or(2).max(2);
    let mut s = format!("{:w$}  {:11}  {:>10}  note\n", "id", "status", "wall (s)");
    for r in rows {
        s.push_str(&format!(
            "{:w$}  {:11}  {:>10.1}  {}\n",
            r.id, r.status, r.wall_s, r.note
        ));
    }
    s
}
