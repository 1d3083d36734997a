//! Verifying a done run's result files before they are trusted. The manifest records, per result
//! file, its size and content checksum when the run finished (see `storage::checksum`). The
//! cheap check: every file exists, has the recorded size, opens as HDF5 and carries the recorded
//! checksum (entries and files from before checksums have none, and are taken as they are). The full check also re-computes the checksum from the data. A run that fails either
//! is no longer done: `status` shows it pending with the reason, and `run` does it again (results
//! are deterministic, so runs built on it stay valid).

use super::manifest::Entry;
use crate::storage::checksum;
use std::path::Path;

/// How thoroughly to check.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Check {
    /// Existence, size, header checksum attribute (no data read).
    Cheap,
    /// Cheap, then the checksum re-computed from every dataset and attribute.
    Full,
}

/// The size and checksum of a result file just written, for its manifest entry.
pub fn fingerprint(path: &Path) -> (u64, u64) {
    let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    let sum = hdf5::File::open(path)
        .ok()
        .and_then(|f| checksum::recorded(&f))
        .unwrap_or(0);
    (size, sum)
}

/// Why the results of done run `e` in folder `dir` cannot be trusted, or None if they pass.
pub fn problem(dir: &Path, e: &Entry, check: Check) -> Option<String> {
    for (k, rel) in e.outputs.iter().enumerate() {
        let path = dir.join(rel);
        let Ok(meta) = std::fs::metadata(&path) else {
            return Some(format!("result file {rel} is missing"));
        };
        if let Some(&want) = e.output_bytes.get(k)
            && meta.len() != want
        {
            return Some(format!(
                "result file {rel} has {} bytes, {want} when it was written",
                meta.len()
            ));
        }
        let file = match hdf5::File::open(&path) {
            Ok(f) => f,
            Err(err) => return Some(format!("result file {rel} is not readable HDF5 ({err})")),
        };
        let sum = checksum::recorded(&file);
        let want = e.output_checksums.get(k).copied();
        if want.is_some() && sum.is_none() {
            return Some(format!("result file {rel} has no checksum"));
        }
        if let (Some(sum), Some(want)) = (sum, want)
            && sum != want
        {
            return Some(format!(
                "result file {rel} is not the one written (checksum {sum:016x}, recorded {want:016x})"
            ));
        }
        // A file from before checksums (none recorded, none in the file) is read as it is.
        if check == Check::Full
            && sum.is_some()
            && let Err(err) = checksum::verify(&file, &path)
        {
            return Some(match err {
                crate::Error::BadFile { reason, .. } => format!("result file {rel} is {reason}"),
                other => other.to_string(),
            });
        }
    }
    None
}
