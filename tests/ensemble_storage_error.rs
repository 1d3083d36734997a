//! A storage failure (here: every checkpoint write fails, as on a full or read-only disk) stops the runner cleanly with a storage error; the run is left resumable, no
//! partial file is left under a final name, and the next run finishes it with the same result.

mod common;

use common::tmpdir;
use rootdem::Error;
use rootdem::ensemble::exec::{RunOptions, run};
use rootdem::ensemble::manifest::{Status, merged};
use rootdem::ensemble::{Job, Plan, Runners};
use std::path::Path;

const JOB: &str = "[ensemble]\nseeds = [3]\nprotocols = ['dense']\n[deposit]\ngrains = 100\n";

fn opts(out: &Path, interval: Option<f64>) -> RunOptions {
    RunOptions {
        out: out.to_path_buf(),
        threads: 1,
        quiet: true,
        checkpoint_interval_s: interval,
        ..Default::default()
    }
}

fn positions(path: &Path) -> Vec<u64> {
    let f = hdf5::File::open(path).unwrap();
    let v: Vec<f64> = f.dataset("grains/position").unwrap().read_raw().unwrap();
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn a_failed_checkpoint_write_stops_cleanly_and_the_run_resumes() {
    let job = Job::parse(JOB).unwrap();
    let id = Plan::new(&job).unwrap().tasks[0].id.clone();
    let reference = tmpdir("reference");
    run(&job, JOB, &Runners::builtin(), &opts(&reference, None)).unwrap();

    let out = tmpdir("blocked");
    let run_dir = out.join("runs").join(&id);
    std::fs::create_dir_all(&run_dir).unwrap();
    // Every checkpoint write fails, as on a full disk.
    rootdem::storage::atomic::fail_writes_to(&["checkpoint.h5"]);
    let err = run(&job, JOB, &Runners::builtin(), &opts(&out, Some(0.0))).unwrap_err();
    assert!(matches!(err, Error::Storage { .. }), "{err}");
    let m = merged(&out).unwrap();
    let e = &m[&id];
    assert_eq!(e.status, Status::Interrupted, "{e:?}");
    assert!(e.reason.contains("storage error"), "{}", e.reason);
    assert!(!run_dir.join("checkpoint.h5").exists());
    assert!(!run_dir.join("packing.h5").exists());

    let names: Vec<String> = std::fs::read_dir(&run_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| !rootdem::storage::atomic::is_temporary(n)),
        "{names:?}"
    );
    rootdem::storage::atomic::fail_writes_to(&[]);
    let r = run(&job, JOB, &Runners::builtin(), &opts(&out, None)).unwrap();
    assert_eq!(r.done, 1);
    assert_eq!(
        positions(&run_dir.join("packing.h5")),
        positions(&reference.join("runs").join(&id).join("packing.h5"))
    );
    for d in [reference, out] {
        let _ = std::fs::remove_dir_all(d);
    }
}
