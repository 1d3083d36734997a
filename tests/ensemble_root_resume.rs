//! Exact resume of penetration and growth runs: a job killed with SIGKILL at pseudo-random
//! moments (checkpointing after every chunk, so kills land during checkpoint writes too) and then
//! resumed gives bitwise the files of an uninterrupted run; and 1 thread equals 2 threads.

mod common;

use common::{BIN, folder_fingerprint as folder, opts, tmpdir};
use rootdem::ensemble::exec::run;
use rootdem::ensemble::{Job, Runners};
use std::process::Stdio;
use std::time::Duration;

const JOB: &str = r#"
[ensemble]
seeds = [5]
protocols = ["dense"]
beta = [1.54]
kb_n_m = [1e-5, 1e-3]
[deposit]
grains = 150
[root]
growth_rate_m_s = 0.05
[growth]
max_length_m = 0.008
[penetration]
speed_m_s = 0.1
"#;

#[test]
fn killed_root_runs_resume_bitwise_and_threads_do_not_matter() {
    let job = Job::parse(JOB).unwrap();
    let reference_dir = tmpdir("reference");
    let r = run(&job, JOB, &Runners::builtin(), &opts(&reference_dir, 2)).unwrap();
    assert_eq!(r.done, 4);
    let reference = folder(&reference_dir);
    assert_eq!(reference.len(), 4);
    assert!(reference.iter().any(|(id, _)| id.starts_with("grow-")));

    let one = tmpdir("one-thread");
    run(&job, JOB, &Runners::builtin(), &opts(&one, 1)).unwrap();
    assert_eq!(folder(&one), reference);

    let job_dir = tmpdir("job");
    let job_path = job_dir.join("job.toml");
    std::fs::write(&job_path, JOB).unwrap();
    let out = tmpdir("killed");
    let mut x: u64 = 0x2545f4914f6cdd1d;
    let mut kills = 0;
    for _ in 0..10 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let ms = 150 + x % 900;
        let mut child = common::command(BIN)
            .arg("run")
            .arg(&job_path)
            .arg("--out")
            .arg(&out)
            .args(["--checkpoint-interval-s", "0"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(ms));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            kills += 1;
        }
        child.wait().unwrap();
    }
    assert!(kills >= 3, "only {kills} kills landed");
    let st = common::command(BIN)
        .arg("run")
        .arg(&job_path)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert_eq!(st.code(), Some(0));
    let mut resumed = 0;
    for e in std::fs::read_dir(out.join("runs")).unwrap().flatten() {
        let id = e.file_name().to_string_lossy().to_string();
        let log = std::fs::read_to_string(e.path().join("log.txt")).unwrap_or_default();
        if !id.starts_with("pack-") {
            resumed += log.matches("resumed from").count();
        }
    }
    assert!(
        resumed >= 1,
        "no penetration or growth run resumed from a checkpoint"
    );
    assert_eq!(folder(&out), reference);
    for d in [reference_dir, one, out] {
        let _ = std::fs::remove_dir_all(d);
    }
}
