//! Issue 12 regression suite: nothing lost, nothing trusted blindly. Each test reproduces one
//! numbered case of the issue (the case is named in the test's comment) on the smallest input
//! that shows it.

mod common;

use common::{opts, tmpdir};
use rootdem::ensemble::exec::run;
use rootdem::ensemble::{Job, Plan, Runners};
use rootdem::storage::atomic::{TEMP_PREFIX, fail_writes_to, is_temporary};
use std::path::{Path, PathBuf};

/// One 100-grain packing: the smallest real run.
const ONE_PACKING: &str =
    "[ensemble]\nseeds = [3]\nprotocols = ['dense']\n[deposit]\ngrains = 100\n";

/// Every temporary file name anywhere under `dir`.
fn temporaries(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            if e.file_type().unwrap().is_dir() {
                stack.push(e.path());
            } else if is_temporary(&e.file_name().to_string_lossy()) {
                found.push(e.path());
            }
        }
    }
    found
}

/// A temporary name as a killed writer of this host would have left it (the pid is above any
/// Linux pid_max, so no such process exists).
fn dead_writer_temp(dir: &Path, name: &str) -> PathBuf {
    let host = rootdem::storage::atomic::temp_path(Path::new("x"))
        .to_string_lossy()
        .strip_prefix(TEMP_PREFIX)
        .and_then(|r| r.split('.').next().map(str::to_string))
        .unwrap();
    dir.join(format!("{TEMP_PREFIX}{host}.2147483646.7.{name}"))
}

/// Case 8: kill -9 left `job.toml.tmpPID`, `manifest.json.tmpPID`, `aggregate.h5.tmpPID` forever.
/// A run cleans the temporaries of killed writers in the whole folder before it starts.
#[test]
fn temporaries_of_killed_writers_are_cleaned_from_the_whole_folder() {
    let job = Job::parse(ONE_PACKING).unwrap();
    let id = Plan::new(&job).unwrap().tasks[0].id.clone();
    let out = tmpdir("leftovers");
    std::fs::create_dir_all(out.join("runs").join(&id)).unwrap();
    std::fs::create_dir_all(out.join("figures")).unwrap();
    let left = [
        dead_writer_temp(&out, "job.toml"),
        dead_writer_temp(&out, "manifest.json"),
        dead_writer_temp(&out, "aggregate.h5"),
        dead_writer_temp(&out.join("figures"), "fig5_s_vs_kb.png"),
        dead_writer_temp(&out.join("runs").join(&id), "checkpoint.h5"),
    ];
    for p in &left {
        std::fs::write(p, b"half-written").unwrap();
    }
    let user_file = out.join("figures").join("notes.tmp123");
    std::fs::write(&user_file, b"mine").unwrap();
    let r = run(&job, ONE_PACKING, &Runners::builtin(), &opts(&out, 1)).unwrap();
    assert_eq!(r.done, 1);
    assert_eq!(temporaries(&out), Vec::<PathBuf>::new());
    assert!(
        user_file.exists(),
        "a file that is not rootdem's temporary is kept"
    );
    let _ = std::fs::remove_dir_all(&out);
}

struct Square;
impl rootdem::aggregate::figures::Figure for Square {
    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> rootdem::aggregate::figures::DrawResult
    where
        DB::ErrorType: 'static,
    {
        root.fill(&plotters::prelude::WHITE)?;
        Ok(())
    }
}

/// Case 8: a full disk left a truncated `figures/fig5_s_vs_kb.png` under its final name. A figure
/// whose write fails leaves the previous figure intact and no temporary.
#[test]
fn a_full_disk_never_leaves_a_truncated_figure() {
    use rootdem::aggregate::figures::save_png_svg;
    let dir = tmpdir("figure");
    save_png_svg(&dir, "full_disk_fig", (64, 48), &Square).unwrap();
    let png = dir.join("full_disk_fig.png");
    let before = std::fs::read(&png).unwrap();
    assert_eq!(&before[1..4], b"PNG");
    fail_writes_to(&["full_disk_fig.png"]);
    let err = save_png_svg(&dir, "full_disk_fig", (640, 480), &Square);
    fail_writes_to(&[]);
    assert!(
        matches!(err, Err(rootdem::Error::Storage { .. })),
        "{err:?}"
    );
    assert_eq!(std::fs::read(&png).unwrap(), before);
    assert_eq!(temporaries(&dir), Vec::<PathBuf>::new());
    let _ = std::fs::remove_dir_all(&dir);
}
