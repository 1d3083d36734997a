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
