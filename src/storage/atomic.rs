//! Crash-safe file replacement: write a temporary file beside the target, flush, fsync, rename
//! over the target, fsync the folder. A kill at any instant leaves either the old file or the
//! new one, never a half-written file under the final name. On error the temporary is removed.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The temporary name used while writing `path`.
pub fn temp_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(format!(".tmp{}", std::process::id()));
    path.with_file_name(name)
}

/// Writes an HDF5 file atomically: `fill` receives a fresh file at a temporary path.
pub fn write_hdf5_atomically(
    path: &Path,
    fill: impl FnOnce(&hdf5::File) -> Result<()>,
) -> Result<()> {
    let tmp = temp_path(path);
    let result = (|| -> Result<()> {
        let file = hdf5::File::create(&tmp)?;
        fill(&file)?;
        file.flush()?;
        file.close()?;
        std::fs::File::open(&tmp)?.sync_all()?;
        std::fs::rename(&tmp, path)?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            // Persist the rename itself; not all file systems support fsync on a folder.
            if let Ok(d) = std::fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e| match e {
        Error::Hdf5(h) => Error::Other(format!("writing {}: {h}", path.display())),
        other => other,
    })
}
