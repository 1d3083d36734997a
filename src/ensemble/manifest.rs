//! The manifest: one JSON file per runner (`manifest.json`, or `manifest-shard-I-of-N.json` for a
//! shard) with the state of each run it has touched. A run is done only when its entry says
//! `done`, which is written after its result files were closed and re-opened for verification.
//! Each file is rewritten crash-safe (`storage::atomic`) and only by the runner holding
//! its lock; readers merge all manifest files of a folder.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// State of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    #[default]
    Pending,
    Running,
    Interrupted,
    Failed,
    Done,
}

impl Status {
    pub fn name(&self) -> &'static str {
        match self {
            Status::Pending => "pending",
            Status::Running => "running",
            Status::Interrupted => "interrupted",
            Status::Failed => "failed",
            Status::Done => "done",
        }
    }
}

/// One run's entry.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub id: String,
    pub kind: String,
    pub status: Status,
    /// Failure reason or interruption note.
    #[serde(default)]
    pub reason: String,
    /// Wall-clock seconds spent in this run, summed over sessions.
    #[serde(default)]
    pub wall_time_s: f64,
    /// Number of sessions that started or resumed this run.
    #[serde(default)]
    pub attempts: u32,
    /// Result files, relative to the output folder.
    #[serde(default)]
    pub outputs: Vec<String>,
    /// Size of each result file when it was written, bytes (empty in older manifests).
    #[serde(default)]
    pub output_bytes: Vec<u64>,
    /// Content checksum of each result file when it was written (`storage::checksum`).
    #[serde(default)]
    pub output_checksums: Vec<u64>,
    /// Unix time of the last change, s.
    #[serde(default)]
    pub updated_unix_s: f64,
    /// Fraction of the run done: at its last checkpoint when it was interrupted, as last
    /// reported while it runs (saved every checkpoint interval), 1 when done.
    #[serde(default)]
    pub progress: f64,
}

/// A manifest file's content.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Manifest {
    pub schema_version: u64,
    pub physics_hash: String,
    pub entries: BTreeMap<String, Entry>,
}

/// Version of the manifest layout.
pub const MANIFEST_SCHEMA_VERSION: u64 = 1;

pub fn now_unix_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// A Unix time as ISO 8601 UTC with milliseconds, `2026-12-14T00:41:05.123Z` (the proleptic
/// Gregorian calendar; days from the epoch to a civil date after H. Hinnant's algorithm).
pub fn iso8601_utc(unix_s: f64) -> String {
    let ms_total = (unix_s * 1e3).round() as i64;
    let (days, ms) = (
        ms_total.div_euclid(86_400_000),
        ms_total.rem_euclid(86_400_000),
    );
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let (h, m, sec, milli) = (ms / 3_600_000, ms / 60_000 % 60, ms / 1000 % 60, ms % 1000);
    format!("{year:04}-{month:02}-{day:02}T{h:02}:{m:02}:{sec:02}.{milli:03}Z")
}

impl Manifest {
    pub fn new(physics_hash: &str) -> Self {
        Manifest {
            schema_version: MANIFEST_SCHEMA_VERSION,
            physics_hash: physics_hash.into(),
            entries: BTreeMap::new(),
        }
    }

    /// Reads a manifest file.
    pub fn read(path: &Path) -> Result<Manifest> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::bad_file(path.display(), format!("cannot read: {e}")))?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| Error::bad_file(path.display(), format!("not a manifest: {e}")))?;
        if m.schema_version != MANIFEST_SCHEMA_VERSION {
            return Err(Error::bad_file(
                path.display(),
                format!(
                    "manifest schema_version {}, this program reads {MANIFEST_SCHEMA_VERSION}",
                    m.schema_version
                ),
            ));
        }
        Ok(m)
    }

    /// Writes crash-safe ([`crate::storage::atomic`]).
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).expect("manifest serialises");
        crate::storage::atomic::write_text(path, &text)
    }
}

/// The manifest file name of a runner.
pub fn manifest_name(shard: Option<super::plan::Shard>) -> String {
    match shard {
        None => "manifest.json".into(),
        Some(s) => format!("manifest-{}.json", s.tag()),
    }
}

/// All manifest files of a folder, sorted by name.
pub fn manifest_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("manifest") && n.ends_with(".json"))
        })
        .collect();
    v.sort();
    v
}

/// Merges every manifest of a folder: per run, a `done` entry wins, else the latest change.
pub fn merged(dir: &Path) -> Result<BTreeMap<String, Entry>> {
    let mut out: BTreeMap<String, Entry> = BTreeMap::new();
    for path in manifest_files(dir) {
        let m = Manifest::read(&path)?;
        for (id, e) in m.entries {
            let take = match out.get(&id) {
                None => true,
                Some(old) => {
                    old.status != Status::Done
                        && (e.status == Status::Done || e.updated_unix_s > old.updated_unix_s)
                }
            };
            if take {
                out.insert(id, e);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::iso8601_utc;

    /// Dates whose Unix times are counted by hand: the epoch, a leap day of a century year
    /// divisible by 400 and the days around it, and an instant before the epoch.
    #[test]
    fn iso8601_of_known_instants() {
        assert_eq!(iso8601_utc(0.0), "1970-01-01T00:00:00.000Z");
        // 2000-02-29: 30 years of 365 days + 7 leap days (72, 76, …, 96) + 31 + 28 days.
        let leap_day = ((30 * 365 + 7 + 31 + 28) * 86_400) as f64;
        assert_eq!(iso8601_utc(leap_day), "2000-02-29T00:00:00.000Z");
        assert_eq!(
            iso8601_utc(leap_day + 86_400.0 - 0.001),
            "2000-02-29T23:59:59.999Z"
        );
        assert_eq!(iso8601_utc(leap_day + 86_400.0), "2000-03-01T00:00:00.000Z");
        // One second before the epoch.
        assert_eq!(iso8601_utc(-1.0), "1969-12-31T23:59:59.000Z");
    }
}
