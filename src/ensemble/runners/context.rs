//! What a runner gets while it runs: the [`RunContext`] (checkpoints, progress, log, dependency
//! outputs, result files), the I/O thread, the checkpoint files, and driving a scene to its end
//! on them ([`drive_to_end`]).
//!
//! **HDF5 off the critical path.** The HDF5 library serialises every call, so all HDF5 work of a
//! runner goes to one I/O thread ([`Io`]) as closures that own their data: a checkpoint is a
//! clone of the state moved into the closure, and the compute thread goes on at once (it waits
//! only if its previous checkpoint is still being written, i.e. never at sane intervals). Result
//! files and checkpoint loads are synchronous calls on the same thread, once per run.
//!
//! **Checkpoint files** (`runs/<id>/checkpoint.h5`, previous one `checkpoint.h5.prev`): the
//! header of every rootdem file with `file_kind = "checkpoint"`, the runner's own groups, and a
//! `/checkpoint` group whose attributes say what it is (see data_schema.md); `complete = 1` is
//! written last. Written by the crash-safe writer (`storage::atomic`), which renames the current
//! one to `.prev` before renaming the new one in place. Loading tries the current one, then
//! `.prev`, and reports in the run's log why one was refused.

use crate::ensemble::job::Job;
use crate::ensemble::manifest::{iso8601_utc, now_unix_s};
use crate::ensemble::plan::TaskKind;
use crate::error::{Error, Result};
use crate::scenes::driver::{Control, Driven, Scene, drive};
use crate::scenes::warning::Warning;
use crate::storage::h5util::{
    attr_f64, attr_str, attr_u64, read_attr_f64, read_attr_str, read_attr_u64,
};
use crate::storage::soil_file::{open_checked, write_attrs, write_header};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Version of the `/checkpoint` layout.
pub const CHECKPOINT_SCHEMA_VERSION: u64 = 1;

type IoJob = Box<dyn FnOnce() + Send>;

/// Handle to the single HDF5 I/O thread.
#[derive(Clone)]
pub struct Io {
    tx: mpsc::Sender<IoJob>,
}

impl Io {
    /// Starts the I/O thread; it ends when every handle is dropped.
    pub fn start() -> (Io, std::thread::JoinHandle<()>) {
        let (tx, rx) = mpsc::channel::<IoJob>();
        let h = std::thread::Builder::new()
            .name("rootdem-io".into())
            .spawn(move || {
                for job in rx {
                    job();
                }
            })
            .expect("spawn I/O thread");
        (Io { tx }, h)
    }

    /// Runs `f` on the I/O thread and returns a receiver for its result.
    pub fn post<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> mpsc::Receiver<T> {
        let (tx, rx) = mpsc::sync_channel(1);
        let _ = self.tx.send(Box::new(move || {
            let _ = tx.send(f());
        }));
        rx
    }

    /// Runs `f` on the I/O thread and waits for it.
    pub fn call<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> Result<T> + Send + 'static,
    ) -> Result<T> {
        self.post(f)
            .recv()
            .map_err(|_| Error::Other("the I/O thread stopped".into()))?
    }
}

/// What a finished `run` reports.
#[derive(Debug)]
pub enum TaskOutcome {
    /// Finished; the result files (already written and verified through
    /// [`RunContext::write_output`]) and a one-line summary.
    Done {
        outputs: Vec<PathBuf>,
        summary: String,
    },
    /// Stopped on request after saving a checkpoint.
    Interrupted,
}

/// The outputs of a finished dependency.
#[derive(Clone, Debug)]
pub struct DepOutput {
    pub id: String,
    pub kind: TaskKind,
    /// Absolute paths of its result files (for a packing: `[.../packing.h5]`).
    pub outputs: Vec<PathBuf>,
}

/// Messages from runs to the coordinator.
pub(crate) enum Event {
    Progress {
        index: usize,
        fraction: f64,
        msg: String,
    },
    Finished {
        index: usize,
        result: Result<TaskOutcome>,
        warnings: Vec<Warning>,
        wall_s: f64,
    },
    /// A warning for the user while a run goes on (a refused checkpoint, …).
    Warning(String),
}

/// What a runner may use while it runs.
pub struct RunContext {
    index: usize,
    job: Arc<Job>,
    run_dir: PathBuf,
    deps: Vec<DepOutput>,
    io: Io,
    physics_hash: String,
    interval: Duration,
    last_checkpoint: Instant,
    stop: Arc<AtomicBool>,
    events: mpsc::Sender<Event>,
    log: Mutex<Option<std::fs::File>>,
    pending: Option<mpsc::Receiver<Result<()>>>,
    sequence: u64,
    /// Which run this is (run id, packing id, seed, protocol, β, K_b), for its checkpoints.
    provenance: crate::storage::Attrs,
    warnings: Vec<Warning>,
    /// Wall seconds spent on this run in earlier sessions.
    pub earlier_wall_s: f64,
}

/// The checkpoint file of a run folder.
pub fn checkpoint_path(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoint.h5")
}

/// The previous checkpoint file of a run folder.
pub fn previous_checkpoint_path(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoint.h5.prev")
}

impl RunContext {
    /// Records which run this is in every checkpoint it writes (`/checkpoint` attributes).
    pub(crate) fn with_provenance(mut self, provenance: crate::storage::Attrs) -> Self {
        self.provenance = provenance;
        self
    }

    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        index: usize,
        job: Arc<Job>,
        run_dir: PathBuf,
        deps: Vec<DepOutput>,
        io: Io,
        interval_s: f64,
        stop: Arc<AtomicBool>,
        events: mpsc::Sender<Event>,
        earlier_wall_s: f64,
    ) -> Result<Self> {
        std::fs::create_dir_all(&run_dir)
            .map_err(|e| Error::Other(format!("creating {}: {e}", run_dir.display())))?;
        // Temporaries left by a killed session are garbage.
        crate::storage::atomic::clean_temporaries(
            &run_dir,
            crate::storage::atomic::Cleaning::DeadWriters,
        );
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(run_dir.join("log.txt"))
            .map_err(|e| {
                Error::Other(format!("opening the run log in {}: {e}", run_dir.display()))
            })?;
        let physics_hash = job.physics().hash();
        Ok(RunContext {
            index,
            job,
            run_dir,
            deps,
            io,
            physics_hash,
            // Validated up front; a library caller's huge interval means never.
            interval: Duration::try_from_secs_f64(interval_s).unwrap_or(Duration::MAX),
            last_checkpoint: Instant::now(),
            stop,
            events,
            log: Mutex::new(Some(log)),
            pending: None,
            sequence: 0,
            provenance: Vec::new(),
            warnings: Vec::new(),
            earlier_wall_s,
        })
    }

    /// The job (physics and ensemble).
    pub fn job(&self) -> &Job {
        &self.job
    }

    /// This run's folder (`OUT/runs/<id>`), for its result files.
    pub fn run_dir(&self) -> &Path {
        &self.run_dir
    }

    /// The finished dependencies, in the order of `Task::deps`.
    pub fn dependencies(&self) -> &[DepOutput] {
        &self.deps
    }

    /// The packing file this run is built on (None for a packing).
    pub fn packing_file(&self) -> Option<&Path> {
        self.deps
            .iter()
            .find(|d| matches!(d.kind, TaskKind::Packing { .. }))
            .and_then(|d| d.outputs.first())
            .map(|p| p.as_path())
    }

    /// True when the runner should save a checkpoint now: the interval has passed since the last
    /// one (or the start), or a stop was requested.
    pub fn checkpoint_due(&self) -> bool {
        self.stop_requested() || self.last_checkpoint.elapsed() >= self.interval
    }

    /// True after SIGINT/SIGTERM/SIGUSR1: save a checkpoint and return `TaskOutcome::Interrupted`.
    pub fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    /// Appends a line to the run's `log.txt`, stamped with the UTC time (ISO 8601).
    pub fn log(&self, msg: &str) {
        if let Ok(mut g) = self.log.lock()
            && let Some(f) = g.as_mut()
        {
            let _ = writeln!(f, "[{}] {msg}", iso8601_utc(now_unix_s()));
        }
    }

    /// Flags the run's results (e.g. its energy balance): the warning goes to the log, the
    /// closing line and the run's reason in `rootdem status`.
    pub fn warn(&mut self, w: Warning) {
        self.log(&format!("WARNING: {w}"));
        self.warnings.push(w);
    }

    /// The warnings raised so far (the scheduler takes them when the run ends).
    pub(crate) fn take_warnings(&mut self) -> Vec<Warning> {
        std::mem::take(&mut self.warnings)
    }

    /// Shows progress (fraction of the run in [0, 1], and a short message such as steps/s).
    pub fn report_progress(&self, fraction: f64, msg: &str) {
        let _ = self.events.send(Event::Progress {
            index: self.index,
            fraction,
            msg: msg.to_string(),
        });
    }

    /// Runs an HDF5 read (e.g. of a dependency's file) on the I/O thread and waits for it.
    pub fn io<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> Result<T> + Send + 'static,
    ) -> Result<T> {
        self.io.call(f)
    }

    /// Saves a checkpoint without blocking the run: `fill` owns a copy of the state and writes
    /// its groups into the new file on the I/O thread. Waits only for the previous checkpoint of
    /// this run, and returns its error if it failed.
    pub fn save_checkpoint(
        &mut self,
        fill: impl FnOnce(&hdf5::File) -> Result<()> + Send + 'static,
    ) -> Result<()> {
        self.wait_checkpoint()?;
        self.sequence += 1;
        let (path, prev) = (
            checkpoint_path(&self.run_dir),
            previous_checkpoint_path(&self.run_dir),
        );
        let hash = self.physics_hash.clone();
        let id = self
            .run_dir
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let seq = self.sequence;
        let provenance = self.provenance.clone();
        self.pending = Some(self.io.post(move || {
            write_checkpoint(&path, &prev, &id, &hash, seq, |file| {
                fill(file)?;
                let g = file.create_group("checkpoint")?;
                write_attrs(&g, &provenance)
            })
        }));
        self.last_checkpoint = Instant::now();
        self.log(&format!("checkpoint {seq} queued"));
        Ok(())
    }

    /// Waits until the last checkpoint is on disk.
    pub fn wait_checkpoint(&mut self) -> Result<()> {
        if let Some(rx) = self.pending.take() {
            rx.recv()
                .map_err(|_| Error::Other("the I/O thread stopped".into()))??;
        }
        Ok(())
    }

    /// Loads the newest valid checkpoint with `read` (on the I/O thread): `checkpoint.h5`, else
    /// `checkpoint.h5.prev`. A refused file is reported in the log and on the progress line.
    pub fn load_checkpoint<T: Send + 'static>(
        &mut self,
        read: impl Fn(&hdf5::File, &Path) -> Result<T> + Send + 'static,
    ) -> Option<T> {
        let dir = self.run_dir.clone();
        let hash = self.physics_hash.clone();
        let id = dir
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let r = self.io.post(move || {
            let mut notes = Vec::new();
            for path in [checkpoint_path(&dir), previous_checkpoint_path(&dir)] {
                if !path.exists() {
                    continue;
                }
                match validate_checkpoint(&path, &id, &hash)
                    .and_then(|(f, seq)| Ok((read(&f, &path)?, seq)))
                {
                    Ok((t, seq)) => return (Some((t, seq, path)), notes),
                    Err(e) => notes.push(format!("checkpoint {} refused: {e}", path.display())),
                }
            }
            (None, notes)
        });
        let (found, notes) = r
            .recv()
            .unwrap_or((None, vec!["the I/O thread stopped".into()]));
        for n in &notes {
            self.log(n);
            self.report_progress(0.0, n);
            let _ = self.events.send(Event::Warning(n.clone()));
        }
        found.map(|(t, seq, path)| {
            self.sequence = seq;
            self.log(&format!(
                "resumed from {} (checkpoint {seq})",
                path.display()
            ));
            t
        })
    }

    /// Writes a result file `name` in the run folder atomically (on the I/O thread), then
    /// re-opens it and checks it with `verify`; returns its path.
    pub fn write_output(
        &mut self,
        name: &str,
        write: impl FnOnce(&Path) -> Result<()> + Send + 'static,
        verify: impl FnOnce(&Path) -> Result<()> + Send + 'static,
    ) -> Result<PathBuf> {
        let path = self.run_dir.join(name);
        let p = path.clone();
        let shown = path.display().to_string();
        self.io
            .call(move || {
                write(&p).map_err(|e| match e {
                    Error::Storage { .. } => e,
                    other => Error::Storage {
                        path: p.display().to_string(),
                        reason: other.to_string(),
                    },
                })?;
                verify(&p)
            })
            .map_err(|e| match e {
                Error::Io(io) => Error::Storage {
                    path: shown.clone(),
                    reason: io.to_string(),
                },
                other => other,
            })?;
        self.log(&format!("wrote and verified {}", path.display()));
        Ok(path)
    }

    /// [`RunContext::write_output`] for a scene's result file: re-reads it with `read_steps` and
    /// checks it holds the `steps` steps written (a write that went wrong is caught here).
    pub fn write_verified(
        &mut self,
        name: &str,
        steps: u64,
        write: impl FnOnce(&Path) -> Result<()> + Send + 'static,
        read_steps: impl FnOnce(&Path) -> Result<u64> + Send + 'static,
    ) -> Result<PathBuf> {
        self.write_output(name, write, move |path| {
            if read_steps(path)? != steps {
                return Err(Error::bad_file(
                    path.display(),
                    "re-read file differs from the one written",
                ));
            }
            Ok(())
        })
    }

    /// Removes the checkpoints once the run's results are verified (they are no longer needed).
    pub(crate) fn finish(&mut self, done: bool) -> Result<()> {
        self.wait_checkpoint()?;
        if done {
            let _ = std::fs::remove_file(checkpoint_path(&self.run_dir));
            let _ = std::fs::remove_file(previous_checkpoint_path(&self.run_dir));
        }
        Ok(())
    }
}

fn write_checkpoint(
    path: &Path,
    prev: &Path,
    id: &str,
    hash: &str,
    seq: u64,
    fill: impl FnOnce(&hdf5::File) -> Result<()>,
) -> Result<()> {
    crate::storage::atomic::write_hdf5_keeping(path, Some(prev), |file| {
        write_header(file, "checkpoint")?;
        attr_str(file, "source", "rootdem run")?;
        fill(file)?;
        let g = file.group("checkpoint")?;
        attr_u64(&g, "checkpoint_schema_version", CHECKPOINT_SCHEMA_VERSION)?;
        attr_str(&g, "task_id", id)?;
        attr_str(&g, "physics_hash", hash)?;
        attr_u64(&g, "sequence", seq)?;
        attr_f64(&g, "written_unix_s", now_unix_s())?;
        attr_u64(&g, "complete", 1)?;
        Ok(())
    })
    .map_err(|e| match e {
        Error::Storage { .. } => e,
        other => Error::Storage {
            path: path.display().to_string(),
            reason: other.to_string(),
        },
    })
}

/// Opens a checkpoint and checks schema, run id, physics hash and completeness.
pub fn validate_checkpoint(path: &Path, id: &str, hash: &str) -> Result<(hdf5::File, u64)> {
    let f = open_checked(path, &["checkpoint"])?;
    let shown = path.display().to_string();
    let g = f
        .group("checkpoint")
        .map_err(|_| Error::bad_file(&shown, "no /checkpoint group (incomplete)"))?;
    let get_u = |n: &str| {
        read_attr_u64(&g, n)
            .map_err(|_| Error::bad_file(&shown, format!("no /checkpoint attribute {n}")))
    };
    let v = get_u("checkpoint_schema_version")?;
    if v != CHECKPOINT_SCHEMA_VERSION {
        return Err(Error::bad_file(
            &shown,
            format!(
                "checkpoint_schema_version {v}, this program reads {CHECKPOINT_SCHEMA_VERSION}"
            ),
        ));
    }
    if get_u("complete")? != 1 {
        return Err(Error::bad_file(&shown, "incomplete"));
    }
    // open_checked verified the checksum if there is one; a checkpoint must have one.
    if crate::storage::checksum::recorded(&f).is_none() {
        return Err(Error::bad_file(&shown, "no checksum"));
    }
    let fid = read_attr_str(&g, "task_id")?;
    if fid != id {
        return Err(Error::bad_file(
            &shown,
            format!("belongs to run {fid}, not {id}"),
        ));
    }
    let fh = read_attr_str(&g, "physics_hash")?;
    if fh != hash {
        return Err(Error::bad_file(
            &shown,
            format!("physics hash {fh}, the job's is {hash}"),
        ));
    }
    let seq = get_u("sequence")?;
    let _ = read_attr_f64(&g, "written_unix_s");
    Ok((f, seq))
}

/// The ensemble's side of [`crate::scenes::driver::drive`]: checkpoints when due (a clone of the
/// scene persisted on the I/O thread), stop requests, progress.
impl<S: Scene> Control<S> for RunContext {
    fn checkpoint_due(&self) -> bool {
        RunContext::checkpoint_due(self)
    }
    fn save_checkpoint(&mut self, scene: &S) -> Result<()> {
        let snapshot = scene.clone();
        RunContext::save_checkpoint(self, move |f| snapshot.persist(f))
    }
    fn stop_requested(&self) -> bool {
        RunContext::stop_requested(self)
    }
    fn progress(&mut self, scene: &S) {
        self.report_progress(scene.progress(), &scene.status());
    }
}

/// Steps between two looks at the clock (checkpoint, stop, progress), for root scenes.
pub const CHUNK_STEPS: u64 = 20_000;

/// The run's packing file.
pub fn packing(ctx: &RunContext) -> Result<PathBuf> {
    ctx.packing_file()
        .map(|p| p.to_path_buf())
        .ok_or_else(|| Error::Other("the run's packing is missing".into()))
}

/// Drives a root scene to its end; false if it stopped on request (checkpoint on disk).
pub fn drive_to_end<S: Scene>(scene: &mut S, ctx: &mut RunContext) -> Result<bool> {
    if drive(scene, CHUNK_STEPS, ctx)? == Driven::Stopped {
        ctx.wait_checkpoint()?;
        ctx.log(&format!(
            "interrupted at step {} ({})",
            scene.steps(),
            scene.status()
        ));
        return Ok(false);
    }
    Ok(true)
}
