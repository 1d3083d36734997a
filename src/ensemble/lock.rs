//! The output folder's locks: an unsharded runner holds `.lock` exclusively; a shard holds it
//! shared plus its own `.lock-shard-I-of-N`, so shards run side by side but never twice.

use super::plan::Shard;
use crate::error::{Error, Result};
use std::fs::File;
use std::path::Path;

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
    let take = |f: &File, name: &str, shared: bool| match try_take(f, &dir.join(name), shared)? {
        true => Ok(()),
        false => Err(busy(name)),
    };
    match shard {
        None => {
            take(&main, ".lock", false)?;
            Ok(FolderLock {
                _files: vec![main],
                exclusive: true,
            })
        }
        Some(s) => {
            if !try_take(&main, &dir.join(".lock"), true)? {
                return Err(busy(".lock (an unsharded run)"));
            }
            let name = format!(".lock-{}", s.tag());
            let f = open(&name)?;
            take(&f, &name, false)?;
            Ok(FolderLock {
                _files: vec![main, f],
                exclusive: false,
            })
        }
    }
}

/// Takes the flock(2) of `f` (the file `path`), exclusive or shared, without waiting: false if
/// another holder has it. A file system that cannot lock is an error naming the file, not a
/// busy folder.
fn try_take(f: &File, path: &Path, shared: bool) -> Result<bool> {
    let r = if shared {
        f.try_lock_shared()
    } else {
        f.try_lock()
    };
    match r {
        Ok(()) => Ok(true),
        Err(std::fs::TryLockError::WouldBlock) => Ok(false),
        Err(std::fs::TryLockError::Error(e)) => Err(cannot_lock(path, e)),
    }
}

/// The error of a file system that refuses flock(2).
fn cannot_lock(path: &Path, e: std::io::Error) -> Error {
    Error::Other(format!(
        "cannot lock {}: {e}: rootdem locks its output folder and runs with flock(2), which this file system refuses (Lustre: mount with -o flock; NFS: needs lockd); put --out on a file system with locks",
        path.display()
    ))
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

/// True if some shard runner holds its lock on `dir`.
pub fn shard_lock_busy(dir: &Path) -> bool {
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

/// A run's lock file in its folder `runs/<id>/`: held (flock, exclusive) by the runner running
/// that run, so runners of different shard counts (or shards beside `--retry`) on one folder
/// never run one run at once. The kernel drops it when its holder dies, so it is never stale.
pub const RUN_LOCK: &str = ".run.lock";

/// How a try to take a run's lock went.
pub enum RunClaim {
    /// This runner holds the run until the file is dropped.
    Mine(File),
    /// Another runner (process) holds it.
    Elsewhere,
}

/// Tries to take the lock of the run folder `run_dir` (creating the folder and the file).
pub fn claim_run(run_dir: &Path) -> Result<RunClaim> {
    std::fs::create_dir_all(run_dir)
        .map_err(|e| Error::Other(format!("creating {}: {e}", run_dir.display())))?;
    let path = run_dir.join(RUN_LOCK);
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| {
            Error::Other(format!(
                "cannot create the lock file {}: {e}",
                path.display()
            ))
        })?;
    match try_take(&f, &path, false)? {
        true => Ok(RunClaim::Mine(f)),
        false => Ok(RunClaim::Elsewhere),
    }
}

/// True if a runner holds the lock of the run folder `run_dir` (probed with a try-lock that is
/// released at once; a runner claiming the run at that instant waits one poll and tries again).
pub fn run_held(run_dir: &Path) -> bool {
    match File::open(run_dir.join(RUN_LOCK)) {
        Ok(f) => {
            let held = f.try_lock().is_err();
            let _ = f.unlock();
            held
        }
        Err(_) => false,
    }
}
