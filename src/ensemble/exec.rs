//! Executing a plan: folder lock, physics check, manifest, signals, the rayon pool, progress
//! and the closing summary.
//!
//! The coordinator (the calling thread) owns the manifest and the display; runs execute on a
//! rayon pool of `threads` workers, at most `threads` at a time, started in plan order as their
//! dependencies finish; HDF5 goes through the one I/O thread (see [`super::runner`]). Each run is
//! single-threaded and deterministic, so results do not depend on the thread count.
//!
//! Signals (SIGINT, SIGTERM, SIGUSR1) set a stop flag: no new run starts, each active run saves a
//! checkpoint and returns, the manifest records them as interrupted, and `run` returns with
//! `interrupted = true` (the CLI exits with code 130). A second SIGINT/SIGTERM exits at once
//! (code 130) — checkpoints already on disk stay valid.

use super::job::{Job, Physics};
use super::manifest::{Entry, Manifest, Status, manifest_name, merged, now_unix_s};
use super::plan::{Plan, Shard};
use super::runners::Runners;
use super::runners::context::{DepOutput, Event, Io, RunContext, TaskOutcome};
use super::verify::{self, Check};
use crate::error::{Error, Result};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};
use std::time::{Duration, Instant};

/// The folder's canonical physics file.
pub const PHYSICS_FILE: &str = "job-physics.toml";
/// Copy of the last job file run in the folder (read by `rootdem status`).
pub const JOB_COPY: &str = "job.toml";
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
    /// No progress display (tests).
    pub quiet: bool,
}

/// One line of the closing summary.
#[derive(Clone, Debug)]
pub struct SummaryRow {
    pub id: String,
    pub status: String,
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
}

/// A held lock on the output folder (released on drop).
pub struct FolderLock {
    _files: Vec<File>,
    /// The whole folder is this runner's (an unsharded run): no other writer is alive in it.
    pub exclusive: bool,
}

/// Locks `dir`: an unsharded runner takes `.lock` exclusively; a shard takes `.lock` shared and
/// `.lock-shard-I-of-N` exclusively, so shards run side by side but never twice, and never
/// beside an unsharded runner. (flock(2) via std; on NFS it needs working lockd.)
pub fn lock_folder(dir: &Path, shard: Option<Shard>) -> Result<FolderLock> {
    let open = |name: &str| -> Result<File> {
        std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(dir.join(name))
            .map_err(|e| {
                Error::Other(format!(
                    "cannot create the lock file {}: {e}",
                    dir.join(name).display()
                ))
            })
    };
    let busy = |what: &str| {
        Error::Other(format!(
            "output folder {} is in use by another rootdem run ({what} is locked); wait for it to finish, or use another --out",
            dir.display()
        ))
    };
    let main = open(".lock")?;
    match shard {
        None => {
            main.try_lock().map_err(|_| busy(".lock"))?;
            Ok(FolderLock {
                _files: vec![main],
                exclusive: true,
            })
        }
        Some(s) => {
            main.try_lock_shared()
                .map_err(|_| busy(".lock (an unsharded run)"))?;
            let name = format!(".lock-{}", s.tag());
            let f = open(&name)?;
            f.try_lock().map_err(|_| busy(&name))?;
            Ok(FolderLock {
                _files: vec![main, f],
                exclusive: false,
            })
        }
    }
}

/// True if some runner holds a lock on `dir`.
pub fn folder_busy(dir: &Path) -> bool {
    match File::open(dir.join(".lock")) {
        Ok(f) => {
            let busy = f.try_lock().is_err();
            let _ = f.unlock();
            busy
        }
        Err(_) => false,
    }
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

fn task_display(threads: usize, quiet: bool, total: usize) -> Display {
    let term = !quiet && std::io::stderr().is_terminal();
    let multi = term.then(MultiProgress::new);
    let overall = multi.as_ref().map(|m| {
        let b = m.add(ProgressBar::new(total as u64));
        b.set_style(
            ProgressStyle::with_template("runs [{bar:40}] {pos}/{len} ({elapsed} < {eta}) {msg}")
                .expect("template")
                .progress_chars("=> "),
        );
        b
    });
    Display {
        multi,
        overall,
        bars: HashMap::new(),
        last_line: HashMap::new(),
        quiet,
        _threads: threads,
    }
}

struct Display {
    multi: Option<MultiProgress>,
    overall: Option<ProgressBar>,
    bars: HashMap<usize, ProgressBar>,
    last_line: HashMap<usize, Instant>,
    quiet: bool,
    _threads: usize,
}

impl Display {
    fn line(&self, s: &str) {
        if self.quiet {
            return;
        }
        match &self.multi {
            Some(m) => {
                let _ = m.println(s);
            }
            None => eprintln!("{s}"),
        }
    }
    fn start(&mut self, index: usize, id: &str) {
        if let Some(m) = &self.multi {
            let b = m.add(ProgressBar::new(1000));
            b.set_style(
                ProgressStyle::with_template("  {prefix:40} [{bar:30}] {percent:>3}% {msg}")
                    .expect("template")
                    .progress_chars("=> "),
            );
            b.set_prefix(id.to_string());
            self.bars.insert(index, b);
        }
    }
    fn progress(&mut self, index: usize, id: &str, f: f64, msg: &str) {
        let f = f.clamp(0.0, 1.0);
        if let Some(b) = self.bars.get(&index) {
            b.set_position((f * 1000.0) as u64);
            b.set_message(msg.to_string());
        } else if !self.quiet {
            let due = self
                .last_line
                .get(&index)
                .is_none_or(|t| t.elapsed() >= Duration::from_secs(10));
            if due {
                eprintln!("  {id}: {:5.1}% {msg}", 100.0 * f);
                self.last_line.insert(index, Instant::now());
            }
        }
    }
    fn finish(&mut self, index: usize, done: u64) {
        if let Some(b) = self.bars.remove(&index) {
            b.finish_and_clear();
            if let Some(m) = &self.multi {
                m.remove(&b);
            }
        }
        if let Some(o) = &self.overall {
            o.set_position(done);
        }
    }
}

/// Runs the job's plan (or one shard of it) into `opts.out`.
pub fn run(job: &Job, job_text: &str, runners: &Runners, opts: &RunOptions) -> Result<RunReport> {
    let out = &opts.out;
    crate::storage::outputs::check_output_folder("--out", out, None)?;
    std::fs::create_dir_all(out).map_err(|e| {
        Error::Other(format!(
            "cannot create the output folder {}: {e}",
            out.display()
        ))
    })?;
    let lock = lock_folder(out, opts.shard)?;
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
    let plan = Plan::new(job)?;
    let selected = plan.select(opts.shard);
    for id in &opts.retry {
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
    let hash = job.physics().hash();
    let manifest_path = out.join(manifest_name(opts.shard));
    let mut manifest = if manifest_path.exists() {
        Manifest::read(&manifest_path)?
    } else {
        Manifest::new(&hash)
    };
    manifest.physics_hash = hash.clone();
    manifest.write(&manifest_path)?;
    let known = merged(out)?;
    let threads = match (opts.threads, job.run.threads) {
        (0, 0) => std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        (0, t) => t,
        (t, _) => t,
    };
    let interval = opts
        .checkpoint_interval_s
        .unwrap_or(job.run.checkpoint_interval_s);

    // State of every selected run.
    #[derive(Clone, Copy, PartialEq, Debug)]
    enum S {
        Todo,
        Active,
        Done,
        Failed,
        Blocked,
        Skipped,
    }
    let n = plan.tasks.len();
    let mut state = vec![S::Skipped; n];
    let mut outputs: HashMap<usize, Vec<PathBuf>> = HashMap::new();
    let mut report = RunReport::default();
    let entry_of = |i: usize| {
        let id = &plan.tasks[i].id;
        manifest.entries.get(id).or_else(|| known.get(id))
    };
    for (i, t) in plan.tasks.iter().enumerate() {
        let entry = entry_of(i);
        if let Some(e) = entry.filter(|e| e.status == Status::Done) {
            // A done run of this runner whose results are lost or damaged is done again: every
            // byte of its files is verified (results are deterministic, so runs built on a
            // redone one stay valid).
            match selected
                .contains(&i)
                .then(|| verify::problem(out, e, Check::Full))
                .flatten()
            {
                None => {
                    state[i] = S::Done;
                    outputs.insert(i, e.outputs.iter().map(|p| out.join(p)).collect());
                    continue;
                }
                Some(p) => report.redone.push((t.id.clone(), p)),
            }
        }
        if !selected.contains(&i) {
            continue;
        }
        let failed = entry.is_some_and(|e| e.status == Status::Failed);
        state[i] = if !opts.retry.is_empty() {
            if opts.retry.contains(&t.id) {
                S::Todo
            } else {
                S::Skipped
            }
        } else if failed {
            S::Failed
        } else {
            S::Todo
        };
    }
    report.skipped = selected.iter().filter(|&&i| state[i] == S::Done).count();

    // Signals.
    let stop = Arc::new(AtomicBool::new(false));
    let mut sig_ids = Vec::new();
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // A second signal while stopping exits at once.
        sig_ids.push(
            signal_hook::flag::register_conditional_shutdown(sig, EXIT_INTERRUPTED, stop.clone())
                .map_err(Error::Io)?,
        );
    }
    for sig in [
        signal_hook::consts::SIGINT,
        signal_hook::consts::SIGTERM,
        signal_hook::consts::SIGUSR1,
    ] {
        sig_ids.push(signal_hook::flag::register(sig, stop.clone()).map_err(Error::Io)?);
    }

    let (io, io_thread) = Io::start();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|k| format!("rootdem-run-{k}"))
        .build()
        .map_err(|e| Error::Other(format!("thread pool: {e}")))?;
    let (tx, rx) = mpsc::channel::<Event>();
    let job_arc = Arc::new(job.clone());
    let todo_total = selected.iter().filter(|&&i| state[i] == S::Todo).count();
    let mut display = task_display(threads, opts.quiet, todo_total);
    display.line(&format!(
        "rootdem run: {} runs in {}{}, {} already done, {} to do, {threads} threads, checkpoint every {interval} s",
        selected.len(),
        out.display(),
        opts.shard.map(|s| format!(" (shard {}/{})", s.index, s.count)).unwrap_or_default(),
        report.skipped,
        todo_total
    ));
    for (id, why) in &report.redone {
        display.line(&format!("redo {id}: it was done, but {why}"));
    }
    let mut active = 0usize;
    let mut started: HashMap<usize, Instant> = HashMap::new();
    let mut finished = 0u64;
    let save = |m: &Manifest| -> Result<()> { m.write(&manifest_path) };
    let mut first_error: Option<Error> = None;

    loop {
        // Block runs whose dependency failed or is blocked.
        for i in 0..n {
            if state[i] == S::Todo
                && plan.tasks[i]
                    .deps
                    .iter()
                    .any(|&d| matches!(state[d], S::Failed | S::Blocked))
            {
                state[i] = S::Blocked;
                report.blocked += 1;
                let dep = plan.tasks[i]
                    .deps
                    .iter()
                    .find(|&&d| matches!(state[d], S::Failed | S::Blocked))
                    .map(|&d| plan.tasks[d].id.clone())
                    .unwrap_or_default();
                report.rows.push(SummaryRow {
                    id: plan.tasks[i].id.clone(),
                    status: "blocked".into(),
                    wall_s: 0.0,
                    note: format!("needs {dep}"),
                });
            }
        }
        // Start what is ready.
        let stopping = stop.load(Ordering::SeqCst) || first_error.is_some();
        if !stopping {
            for i in 0..n {
                if active >= threads {
                    break;
                }
                if state[i] != S::Todo || !plan.tasks[i].deps.iter().all(|&d| state[d] == S::Done) {
                    continue;
                }
                let t = plan.tasks[i].clone();
                let deps: Vec<DepOutput> = t
                    .deps
                    .iter()
                    .map(|&d| DepOutput {
                        id: plan.tasks[d].id.clone(),
                        kind: plan.tasks[d].kind.clone(),
                        outputs: outputs.get(&d).cloned().unwrap_or_default(),
                    })
                    .collect();
                let entry = manifest
                    .entries
                    .entry(t.id.clone())
                    .or_insert_with(|| Entry {
                        id: t.id.clone(),
                        kind: t.kind_name().into(),
                        status: Status::Pending,
                        reason: String::new(),
                        wall_time_s: 0.0,
                        attempts: 0,
                        outputs: vec![],
                        output_bytes: vec![],
                        output_checksums: vec![],
                        updated_unix_s: 0.0,
                    });
                entry.status = Status::Running;
                entry.reason.clear();
                entry.attempts += 1;
                entry.updated_unix_s = now_unix_s();
                let earlier = entry.wall_time_s;
                if let Err(e) = save(&manifest) {
                    first_error = Some(e);
                    break;
                }
                let ctx = RunContext::new(
                    i,
                    job_arc.clone(),
                    out.join("runs").join(&t.id),
                    deps,
                    io.clone(),
                    interval,
                    stop.clone(),
                    tx.clone(),
                    earlier,
                )
                .map(|c| c.with_provenance(t.provenance()));
                state[i] = S::Active;
                active += 1;
                started.insert(i, Instant::now());
                display.start(i, &t.id);
                display.line(&format!("start {}", t.id));
                let runner = runners.for_task(&t).clone();
                let txc = tx.clone();
                pool.spawn(move || {
                    let t0 = Instant::now();
                    let result = match ctx {
                        Err(e) => Err(e),
                        Ok(mut ctx) => {
                            ctx.log(&format!(
                                "run {} (attempt, program {})",
                                t.id,
                                crate::VERSION
                            ));
                            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                                runner.run(&t, &mut ctx)
                            }))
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
                            match (r, fin) {
                                (Ok(o), Ok(())) => Ok(o),
                                (Err(e), _) | (Ok(_), Err(e)) => Err(e),
                            }
                        }
                    };
                    let _ = txc.send(Event::Finished {
                        index: i,
                        result,
                        wall_s: t0.elapsed().as_secs_f64(),
                    });
                });
            }
        }
        if active == 0 {
            break;
        }
        match rx.recv_timeout(Duration::from_millis(200)) {
            Ok(Event::Progress {
                index,
                fraction,
                msg,
            }) => display.progress(index, &plan.tasks[index].id, fraction, &msg),
            Ok(Event::Finished {
                index,
                result,
                wall_s,
            }) => {
                active -= 1;
                finished += 1;
                let t = &plan.tasks[index];
                let entry = manifest.entries.get_mut(&t.id).expect("entry");
                entry.wall_time_s += wall_s;
                entry.updated_unix_s = now_unix_s();
                let (status, note) = match result {
                    Ok(TaskOutcome::Done {
                        outputs: o,
                        summary,
                    }) => {
                        entry.status = Status::Done;
                        // A finished run's warnings (e.g. its energy balance) show in `status`.
                        entry.reason = summary
                            .find("WARNING")
                            .map(|k| summary[k..].to_string())
                            .unwrap_or_default();
                        entry.outputs = o
                            .iter()
                            .map(|p| p.strip_prefix(out).unwrap_or(p).display().to_string())
                            .collect();
                        let prints: Vec<(u64, u64)> =
                            o.iter().map(|p| verify::fingerprint(p)).collect();
                        entry.output_bytes = prints.iter().map(|p| p.0).collect();
                        entry.output_checksums = prints.iter().map(|p| p.1).collect();
                        outputs.insert(index, o);
                        state[index] = S::Done;
                        report.done += 1;
                        ("done", summary)
                    }
                    Ok(TaskOutcome::Interrupted) => {
                        entry.status = Status::Interrupted;
                        entry.reason = "stopped by a signal after a checkpoint".into();
                        state[index] = S::Todo;
                        report.interrupted = true;
                        ("interrupted", "checkpointed".to_string())
                    }
                    Err(e @ Error::Storage { .. }) => {
                        // Disk full or permissions: not the run's fault. It stays resumable from
                        // its last good checkpoint; every active run is asked to stop.
                        entry.status = Status::Interrupted;
                        entry.reason = e.to_string();
                        state[index] = S::Todo;
                        report.interrupted = true;
                        stop.store(true, Ordering::SeqCst);
                        let note = e.to_string();
                        first_error.get_or_insert(e);
                        ("interrupted", note)
                    }
                    Err(e) => {
                        entry.status = Status::Failed;
                        entry.reason = e.to_string();
                        state[index] = S::Failed;
                        report.failed += 1;
                        ("failed", e.to_string())
                    }
                };
                let wall_total = entry.wall_time_s;
                if let Err(e) = save(&manifest) {
                    // Disk full or permissions: stop starting runs; checkpoints stay intact.
                    first_error.get_or_insert(e);
                }
                display.finish(index, finished);
                display.line(&format!("{status} {} ({wall_s:.1} s): {note}", t.id));
                report.rows.push(SummaryRow {
                    id: t.id.clone(),
                    status: status.into(),
                    wall_s: wall_total,
                    note,
                });
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
    }
    drop(tx);
    drop(io);
    let _ = io_thread.join();
    for id in sig_ids {
        signal_hook::low_level::unregister(id);
    }
    if let Some(o) = &display.overall {
        o.finish_and_clear();
    }
    if stop.load(Ordering::SeqCst) {
        report.interrupted = true;
    }
    if !opts.quiet {
        eprintln!("{}", summary_table(&report.rows));
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(report),
    }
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

/// A run's state for `rootdem status`.
#[derive(Clone, Debug)]
pub struct StatusRow {
    pub id: String,
    pub kind: String,
    /// done, running, interrupted, failed, blocked, pending, stale (running but no runner)
    pub status: String,
    pub wall_s: f64,
    pub attempts: u32,
    pub reason: String,
    pub shard_of: Option<u32>,
}

/// Status of every run of the folder's job (`job.toml` in the folder) from all its manifests,
/// with the cheap check of done runs' result files.
pub fn folder_status(dir: &Path, shards: Option<u32>) -> Result<Vec<StatusRow>> {
    folder_status_checked(dir, shards, Check::Cheap)
}

/// As [`folder_status`], checking done runs' result files as thoroughly as `check` says: a run
/// whose files are lost or damaged is pending again, with the reason.
pub fn folder_status_checked(
    dir: &Path,
    shards: Option<u32>,
    check: Check,
) -> Result<Vec<StatusRow>> {
    let job_path = dir.join(JOB_COPY);
    if !job_path.exists() {
        return Err(Error::input(
            "DIR",
            dir.display(),
            "must be an output folder of rootdem run (no job.toml in it)",
        ));
    }
    let job = Job::load(&job_path)?;
    let plan = Plan::new(&job)?;
    let entries: BTreeMap<String, Entry> = merged(dir)?;
    let busy = folder_busy(dir) || shard_lock_busy(dir);
    let mut st: Vec<String> = Vec::with_capacity(plan.tasks.len());
    let mut rows = Vec::new();
    for t in &plan.tasks {
        let e = entries.get(&t.id);
        let mut status = e
            .map(|e| e.status.name().to_string())
            .unwrap_or_else(|| "pending".into());
        let mut reason = e.map(|e| e.reason.clone()).unwrap_or_default();
        if let Some(why) = e
            .filter(|e| e.status == Status::Done)
            .and_then(|e| verify::problem(dir, e, check))
        {
            status = "pending".into();
            reason = format!("was done, but {why}; the next run does it again");
        }
        if status == "running" && !busy {
            status = "stale".into();
            reason =
                "marked running but no runner holds the folder (killed); resumes on the next run"
                    .into();
        }
        if (status == "pending" || status == "interrupted" || status == "stale")
            && let Some(&d) = t
                .deps
                .iter()
                .find(|&&d| st[d] == "failed" || st[d] == "blocked")
        {
            status = "blocked".into();
            reason = format!("needs {}", plan.tasks[d].id);
        }
        st.push(status.clone());
        rows.push(StatusRow {
            id: t.id.clone(),
            kind: t.kind_name().into(),
            status,
            wall_s: e.map(|e| e.wall_time_s).unwrap_or(0.0),
            attempts: e.map(|e| e.attempts).unwrap_or(0),
            reason,
            shard_of: shards.map(|n| t.shard(n)),
        });
    }
    Ok(rows)
}

fn shard_lock_busy(dir: &Path) -> bool {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(".lock-shard"))
        .any(|e| match File::open(e.path()) {
            Ok(f) => {
                let busy = f.try_lock().is_err();
                let _ = f.unlock();
                busy
            }
            Err(_) => false,
        })
}
