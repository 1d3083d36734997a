//! The one crash-safe writer of the program. Every file rootdem writes (HDF5 results and
//! checkpoints, manifests, job copies, figures, reports, CSVs, sidecars) goes through
//! [`write_with`]: the content is written to a temporary file beside the target, flushed and
//! fsynced, optionally the current file is renamed to a `.prev` copy, the temporary is renamed
//! over the target and the folder is fsynced. A kill or a full disk at any instant leaves the old
//! file or the new one under the final name, never a partial one; on error the temporary is
//! removed.
//!
//! Temporary names are `.rootdem-tmp.<host>.<pid>.<n>.<name>`: hidden, unique per host, process
//! and call (`n` is a process-wide counter, so two threads never share one), and they end with
//! the target's own name so that writers choosing a format by extension (figures) still work.
//! [`clean_temporaries`] removes the leftovers of killed writers from a whole output folder.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// Start of every temporary file name.
pub const TEMP_PREFIX: &str = ".rootdem-tmp.";

static SEQUENCE: AtomicU64 = AtomicU64::new(0);
static FAIL_FOR_TESTS: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// Fault injection for tests: from now on, writes of files whose path ends with one of `names`
/// (whole components: a file name, or a longer tail of the path) fail after
/// their content was written to the temporary, as on a full disk (an empty list restores normal
/// writing).
#[doc(hidden)]
pub fn fail_writes_to(names: &[&str]) {
    if let Ok(mut g) = FAIL_FOR_TESTS.lock() {
        *g = names.iter().map(|s| s.to_string()).collect();
    }
}

/// Fault injection for one test among parallel ones: writes of files whose path ends with one
/// of `names` fail (as [`fail_writes_to`]) while `f` runs; other tests' names stay in force, and
/// only these are removed afterwards.
#[doc(hidden)]
pub fn failing_writes<R>(names: &[&str], f: impl FnOnce() -> R) -> R {
    if let Ok(mut g) = FAIL_FOR_TESTS.lock() {
        g.extend(names.iter().map(|s| s.to_string()));
    }
    let r = f();
    if let Ok(mut g) = FAIL_FOR_TESTS.lock() {
        for n in names {
            if let Some(k) = g.iter().position(|x| x == n) {
                g.remove(k);
            }
        }
    }
    r
}

fn injected_failure(path: &Path) -> bool {
    FAIL_FOR_TESTS
        .lock()
        .map(|g| g.iter().any(|tail| path.ends_with(tail)))
        .unwrap_or(false)
}

/// This machine's host name, with dots replaced so that it is one field of a temporary name.
fn host() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: gethostname writes at most buf.len() bytes into buf.
    let ok = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) } == 0;
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    let name = if ok {
        String::from_utf8_lossy(&buf[..end]).to_string()
    } else {
        String::new()
    };
    let clean: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if clean.is_empty() {
        "host".into()
    } else {
        clean
    }
}

/// A fresh temporary name for writing `path` (never returned twice by one process).
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let n = SEQUENCE.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(
        "{TEMP_PREFIX}{}.{}.{n}.{name}",
        host(),
        std::process::id()
    ))
}

/// The writer (host, pid) recorded in a temporary file name, if `name` is one.
fn temp_writer(name: &str) -> Option<(String, u32)> {
    let rest = name.strip_prefix(TEMP_PREFIX)?;
    let mut it = rest.splitn(4, '.');
    let host = it.next()?.to_string();
    let pid = it.next()?.parse().ok()?;
    Some((host, pid))
}

/// True if `name` is a temporary file name of this writer.
pub fn is_temporary(name: &str) -> bool {
    temp_writer(name).is_some()
}

fn process_alive(pid: u32) -> bool {
    // SAFETY: signal 0 only checks whether the process exists.
    let r = unsafe { libc::kill(pid as libc::pid_t, 0) };
    r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

/// Which temporaries [`clean_temporaries`] may remove.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cleaning {
    /// All of them: the caller holds the folder exclusively, so no writer is alive.
    All,
    /// Only those of processes of this host that no longer exist (other runners may be writing).
    DeadWriters,
}

/// Removes leftover temporaries in `dir` and all its subfolders; returns how many.
pub fn clean_temporaries(dir: &Path, which: Cleaning) -> usize {
    let me = host();
    let mut removed = 0;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let Ok(kind) = e.file_type() else { continue };
            if kind.is_dir() {
                stack.push(e.path());
                continue;
            }
            let name = e.file_name().to_string_lossy().to_string();
            let Some((host, pid)) = temp_writer(&name) else {
                continue;
            };
            let stale = which == Cleaning::All || (host == me && !process_alive(pid));
            if stale && std::fs::remove_file(e.path()).is_ok() {
                removed += 1;
            }
        }
    }
    removed
}

/// Writes `path` crash-safe: `fill` writes the whole content into the temporary path it gets.
/// With `previous`, an existing `path` is first renamed to it (a kill between the two renames
/// leaves the previous copy, which readers try next).
pub fn write_with(
    path: &Path,
    previous: Option<&Path>,
    fill: impl FnOnce(&Path) -> Result<()>,
) -> Result<()> {
    let tmp = temp_path(path);
    let storage = |reason: String| Error::Storage {
        path: path.display().to_string(),
        reason,
    };
    let result = (|| -> Result<()> {
        fill(&tmp)?;
        if injected_failure(path) {
            return Err(storage(
                "no space left on device (injected by a test)".into(),
            ));
        }
        std::fs::File::open(&tmp)?.sync_all()?;
        if let Some(prev) = previous
            && path.exists()
        {
            std::fs::rename(path, prev)?;
        }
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
        Error::Hdf5(h) => storage(h.to_string()),
        Error::Io(io) => storage(io.to_string()),
        other => other,
    })
}

/// Writes bytes (text, CSV, JSON, SVG) crash-safe.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_with(path, None, |tmp| Ok(std::fs::write(tmp, bytes)?))
}

/// Writes a text file crash-safe.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    write_bytes(path, text.as_bytes())
}

/// Writes an HDF5 file crash-safe: `fill` receives a fresh file at a temporary path; the file is
/// sealed with its content checksum ([`super::checksum`]) before it is renamed into place.
pub fn write_hdf5_atomically(
    path: &Path,
    fill: impl FnOnce(&hdf5::File) -> Result<()>,
) -> Result<()> {
    write_hdf5_keeping(path, None, fill)
}

/// As [`write_hdf5_atomically`], renaming an existing `path` to `previous` first.
pub fn write_hdf5_keeping(
    path: &Path,
    previous: Option<&Path>,
    fill: impl FnOnce(&hdf5::File) -> Result<()>,
) -> Result<()> {
    write_with(path, previous, |tmp| {
        let file = hdf5::File::create(tmp)?;
        fill(&file)?;
        super::checksum::seal(&file)?;
        file.flush()?;
        file.close()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rootdem-atomic-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn temporary_names_are_unique_across_threads_and_keep_the_extension() {
        let p = Path::new("/x/fig.png");
        let names: Vec<PathBuf> = std::thread::scope(|s| {
            let hs: Vec<_> = (0..4).map(|_| s.spawn(|| temp_path(p))).collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len());
        for n in &names {
            let name = n.file_name().unwrap().to_str().unwrap();
            assert!(name.ends_with(".fig.png") && is_temporary(name), "{name}");
            assert_eq!(temp_writer(name).unwrap().1, std::process::id());
        }
        assert!(!is_temporary("fig.png") && !is_temporary(".rootdem-tmp.h.notapid.0.x"));
    }

    #[test]
    fn replaces_keeps_the_previous_copy_and_leaves_no_temporary() {
        let d = dir("replace");
        let p = d.join("a.txt");
        let prev = d.join("a.txt.prev");
        write_text(&p, "one").unwrap();
        write_with(&p, Some(&prev), |t| Ok(std::fs::write(t, "two")?)).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "two");
        assert_eq!(std::fs::read_to_string(&prev).unwrap(), "one");
        let err = write_with(&p, None, |t| {
            std::fs::write(t, "half")?;
            Err(Error::Other("disk full".into()))
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "two");
        let names: Vec<String> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        assert!(names.iter().all(|n| !is_temporary(n)), "{names:?}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn cleaning_removes_dead_writers_temporaries_only() {
        let d = dir("clean");
        std::fs::create_dir_all(d.join("runs/r1")).unwrap();
        let me = host();
        // pid 0x7fffffff does not exist; our own pid does.
        let dead = d.join(format!("{TEMP_PREFIX}{me}.2147483646.0.manifest.json"));
        let deep = d.join(format!(
            "runs/r1/{TEMP_PREFIX}{me}.2147483646.3.checkpoint.h5"
        ));
        let alive = d.join(format!(
            "{TEMP_PREFIX}{me}.{}.9.job.toml",
            std::process::id()
        ));
        let elsewhere = d.join(format!("{TEMP_PREFIX}otherhost.1.0.report.md"));
        let user = d.join("notes.tmp1234");
        for f in [&dead, &deep, &alive, &elsewhere, &user] {
            std::fs::write(f, "x").unwrap();
        }
        assert_eq!(clean_temporaries(&d, Cleaning::DeadWriters), 2);
        assert!(!dead.exists() && !deep.exists());
        assert!(alive.exists() && elsewhere.exists() && user.exists());
        assert_eq!(clean_temporaries(&d, Cleaning::All), 2);
        assert!(user.exists());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
