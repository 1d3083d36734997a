//! The ensemble runner: exact resume after SIGINT and kill -9 (bitwise against an uninterrupted
//! run), thread-count independence, shards, failure isolation and retry, physics refusal, lock.

mod common;

use common::{BIN, FolderPrint, folder_fingerprint, opts, tmpdir};
use rootdem::ensemble::exec::{lock_folder, run};
use rootdem::ensemble::manifest::{Status, merged};
use rootdem::ensemble::runners::{PackingRunner, Runners, TaskOutcome, TaskRunner};
use rootdem::ensemble::{Job, RunContext, Task, TaskKind};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

const JOB: &str = r#"
[ensemble]
seeds = [1, 2]
protocols = ["dense", "loose"]
[deposit]
grains = 100
"#;

/// The job file in its own folder (kept while the folder lives).
fn job_file(name: &str) -> (common::TestDir, PathBuf) {
    let dir = tmpdir(&format!("job-{name}"));
    let p = dir.join("job.toml");
    std::fs::write(&p, JOB).unwrap();
    (dir, p)
}

/// The uninterrupted reference (2 threads, default checkpoint interval: no checkpoint).
fn reference() -> &'static FolderPrint {
    static REF: OnceLock<FolderPrint> = OnceLock::new();
    REF.get_or_init(|| {
        let out = tmpdir("reference");
        let job = Job::parse(JOB).unwrap();
        let r = run(&job, JOB, &Runners::builtin(), &opts(&out, 2)).unwrap();
        assert_eq!(r.done, 4);
        let fp = folder_fingerprint(&out);
        assert_eq!(fp.len(), 4);
        fp
    })
}

fn spawn_run(job: &Path, out: &Path, extra: &[&str]) -> std::process::Child {
    common::command(BIN)
        .arg("run")
        .arg(job)
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn one_thread_and_two_threads_give_bitwise_identical_packings() {
    let out = tmpdir("one-thread");
    let job = Job::parse(JOB).unwrap();
    run(&job, JOB, &Runners::builtin(), &opts(&out, 1)).unwrap();
    assert_eq!(&folder_fingerprint(&out), reference());
    // Running again does nothing: the manifest says all is done.
    let again = run(&job, JOB, &Runners::builtin(), &opts(&out, 1)).unwrap();
    assert_eq!((again.done, again.skipped), (0, 4));
}

#[test]
fn sigint_checkpoints_then_resume_is_bitwise_identical_even_with_a_corrupt_checkpoint() {
    let (_job_dir, job) = job_file("sigint");
    let out = tmpdir("sigint");
    let mut child = spawn_run(
        &job,
        &out,
        &["--checkpoint-interval-s", "0", "--threads", "2"],
    );
    std::thread::sleep(Duration::from_millis(400));
    let st = common::command("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let code = child.wait().unwrap().code();
    // 130 if the signal landed while runs were active; 0 if everything had finished.
    assert!(code == Some(130) || code == Some(0), "exit code {code:?}");
    if code == Some(130) {
        let m = merged(&out).unwrap();
        assert!(m.values().any(|e| e.status == Status::Interrupted), "{m:?}");
        // Truncate one checkpoint: resume must report it and use the previous one (or restart).
        let cp = std::fs::read_dir(out.join("runs"))
            .unwrap()
            .flatten()
            .map(|e| e.path().join("checkpoint.h5"))
            .find(|p| p.exists());
        if let Some(cp) = cp {
            let len = std::fs::metadata(&cp).unwrap().len();
            let f = std::fs::OpenOptions::new().write(true).open(&cp).unwrap();
            f.set_len(len / 2).unwrap();
        }
    }
    let st = common::command(BIN)
        .arg("run")
        .arg(&job)
        .arg("--out")
        .arg(&out)
        .stderr(Stdio::null())
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert_eq!(st.code(), Some(0));
    assert_eq!(&folder_fingerprint(&out), reference());
}

#[test]
fn kill_9_at_random_moments_then_resume_is_bitwise_identical() {
    let (_job_dir, job) = job_file("kill9");
    let out = tmpdir("kill9");
    // Fixed pseudo-random kill times (ms), with a checkpoint after every 5000 steps so that many
    // kills land during checkpoint writes.
    let mut x: u64 = 0x9e3779b97f4a7c15;
    let mut kills = 0;
    let mut resumed_logs = 0;
    for _ in 0..6 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let ms = 60 + x % 400;
        let mut child = spawn_run(&job, &out, &["--checkpoint-interval-s", "0"]);
        std::thread::sleep(Duration::from_millis(ms));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
    }
    assert!(kills >= 3, "only {kills} kills landed");
    let t0 = Instant::now();
    let st = common::command(BIN)
        .arg("run")
        .arg(&job)
        .arg("--out")
        .arg(&out)
        .stderr(Stdio::null())
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert_eq!(st.code(), Some(0), "final run");
    assert!(t0.elapsed() < Duration::from_secs(30));
    for e in std::fs::read_dir(out.join("runs")).unwrap().flatten() {
        let log = std::fs::read_to_string(e.path().join("log.txt")).unwrap_or_default();
        resumed_logs += log.matches("resumed from").count();
    }
    assert!(resumed_logs >= 1, "no run resumed from a checkpoint");
    assert_eq!(&folder_fingerprint(&out), reference());
}

#[test]
fn shards_into_one_folder_equal_a_single_run_and_status_merges_them() {
    let out = tmpdir("shards");
    let job = Job::parse(JOB).unwrap();
    // 3 shards of this job hold 3, 0 and 1 packings: one shard is empty, which must work too.
    for i in 0..3 {
        let mut o = opts(&out, 1);
        o.shard = Some(format!("{i}/3").parse().unwrap());
        run(&job, JOB, &Runners::builtin(), &o).unwrap();
        assert!(out.join(format!("manifest-shard-{i}-of-3.json")).exists());
    }
    assert_eq!(&folder_fingerprint(&out), reference());
    let rows = rootdem::ensemble::exec::folder_status(&out, Some(3)).unwrap();
    assert!(rows.iter().all(|r| r.status == "done"));
    let st = common::command(BIN)
        .args(["status", "--pending-shards", "3"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(String::from_utf8_lossy(&st.stdout).trim(), "");
}

/// Fails the packing of seed 2 unless `heal` is set.
struct Flaky {
    heal: bool,
}
impl TaskRunner for Flaky {
    fn run(&self, task: &Task, ctx: &mut RunContext) -> rootdem::Result<TaskOutcome> {
        if let TaskKind::Packing { seed: 2, .. } = task.kind
            && !self.heal
        {
            return Err(rootdem::Error::Unstable {
                time_s: 0.1,
                step: 7,
                cause: "test failure".into(),
            });
        }
        PackingRunner.run(task, ctx)
    }
}
/// A penetration stand-in that checks it receives its packing file.
struct FakePenetration;
impl TaskRunner for FakePenetration {
    fn run(&self, _task: &Task, ctx: &mut RunContext) -> rootdem::Result<TaskOutcome> {
        let p = ctx
            .packing_file()
            .expect("packing dependency")
            .to_path_buf();
        assert!(p.exists());
        Ok(TaskOutcome::Done {
            outputs: vec![],
            summary: format!("read {}", p.display()),
        })
    }
}

#[test]
fn a_failed_run_blocks_only_its_dependents_and_can_be_retried_alone() {
    let text =
        "[ensemble]\nseeds = [1, 2]\nprotocols = ['loose']\nbeta = [1.0]\n[deposit]\ngrains = 60\n";
    let job = Job::parse(text).unwrap();
    let out = tmpdir("failure");
    let runners = |heal| Runners {
        packing: Arc::new(Flaky { heal }),
        penetration: Arc::new(FakePenetration),
        growth: Arc::new(rootdem::ensemble::runners::NotImplemented("growth")),
    };
    let r = run(&job, text, &runners(false), &opts(&out, 2)).unwrap();
    assert_eq!((r.done, r.failed, r.blocked), (2, 1, 1), "{r:?}");
    let m = merged(&out).unwrap();
    let failed: Vec<_> = m.values().filter(|e| e.status == Status::Failed).collect();
    assert_eq!(failed.len(), 1);
    assert!(failed[0].reason.contains("test failure"));
    let rows = rootdem::ensemble::exec::folder_status(&out, None).unwrap();
    let by = |s: &str| rows.iter().filter(|r| r.status == s).count();
    assert_eq!((by("done"), by("failed"), by("blocked")), (2, 1, 1));
    // A plain re-run does not retry the failure.
    let again = run(&job, text, &runners(true), &opts(&out, 2)).unwrap();
    assert_eq!((again.done, again.failed), (0, 0));
    // Retry it alone, then the blocked dependent runs on the next plain run.
    let mut o = opts(&out, 2);
    o.retry = vec![failed[0].id.clone()];
    let r = run(&job, text, &runners(true), &o).unwrap();
    assert_eq!(
        (r.done, r.failed),
        (1, 0),
        "{r:?} {:?}",
        merged(&out).unwrap()
    );
    let r = run(&job, text, &runners(true), &opts(&out, 2)).unwrap();
    assert_eq!(r.done, 1);
    assert!(
        merged(&out)
            .unwrap()
            .values()
            .all(|e| e.status == Status::Done)
    );
}

#[test]
fn changed_physics_and_a_second_runner_are_refused() {
    let text = "[ensemble]\nseeds = [1]\nprotocols = ['loose']\n[deposit]\ngrains = 40\n";
    let out = tmpdir("refuse");
    let job = Job::parse(text).unwrap();
    run(&job, text, &Runners::builtin(), &opts(&out, 1)).unwrap();
    // More seeds: fine. Other physics: refused, naming the field.
    let more = text.replace("[1]", "[1, 2]");
    assert!(
        run(
            &Job::parse(&more).unwrap(),
            &more,
            &Runners::builtin(),
            &opts(&out, 1)
        )
        .is_ok()
    );
    let other = text.replace("grains = 40", "grains = 41\ngap_m = 0.0005");
    let err = run(
        &Job::parse(&other).unwrap(),
        &other,
        &Runners::builtin(),
        &opts(&out, 1),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("deposit.grains: 40 -> 41") && err.contains("deposit.gap_m"),
        "{err}"
    );
    let _held = lock_folder(&out, None).unwrap();
    let err = run(&job, text, &Runners::builtin(), &opts(&out, 1))
        .unwrap_err()
        .to_string();
    assert!(err.contains("in use by another rootdem run"), "{err}");
}

#[test]
fn bad_job_files_are_refused_with_exit_code_2() {
    let dir = tmpdir("badjob");
    for (text, needle) in [
        (
            "[ensemble]\nseeds = []\nprotocols = ['dense']\n",
            "ensemble.seeds",
        ),
        (
            "[ensemble]\nseeds = [1]\nprotocols = ['fluffy']\n",
            "ensemble.protocols[0]",
        ),
        (
            "[ensemble]\nseeds = [1]\nprotocols = ['dense']\nbeta=[1.0]\nkb_n_m = { log_from = -1.0, log_to = 1e-2, count = 3 }\n",
            "ensemble.kb_n_m.log_from",
        ),
        (
            "[ensemble]\nseeds = [1]\nprotocols = ['dense']\ncolour = 3\n",
            "colour",
        ),
        (
            "[ensemble]\nseeds = [1]\nprotocols = ['dense']\n[deposit]\ngrains = 0\n",
            "deposit.grains",
        ),
        (
            "[ensemble]\nseeds = [1]\nprotocols = ['dense']\n[run]\ncheckpoint_interval_s = -1\n",
            "run.checkpoint_interval_s",
        ),
    ] {
        let p = dir.join("bad.toml");
        std::fs::write(&p, text).unwrap();
        let o = common::command(BIN).arg("check").arg(&p).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(needle), "{text}: {err}");
    }
    let o = common::command(BIN)
        .args(["check", "jobs/paper.toml"])
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&o.stdout);
    // jobs/paper.toml: 14 seeds × 3 protocols packings, × 2 β penetration tests, × 14 K_b growths.
    let (pk, pe, gr) = (14 * 3, 14 * 3 * 2, 14 * 3 * 2 * 14);
    let plan = format!(
        "{} runs: {pk} packings, {pe} penetrations, {gr} growths",
        pk + pe + gr
    );
    assert!(s.contains(&plan), "{plan}: {s}");
}

/// A packing stand-in that finishes with a (typed) warning.
struct Warns;
impl TaskRunner for Warns {
    fn run(&self, task: &Task, ctx: &mut RunContext) -> rootdem::Result<TaskOutcome> {
        let out = PackingRunner.run(task, ctx)?;
        ctx.warn(rootdem::scenes::warning::Warning::EnergyBalance {
            relative_error: 0.099,
            limit: 0.05,
            final_error_j: 1e-9,
            growth_work_j: 1e-8,
            dissipated_j: 1e-8,
            dt_s: 1e-6,
        });
        Ok(out)
    }
}

#[test]
fn warnings_of_finished_runs_show_in_status() {
    let text = "[ensemble]\nseeds = [1]\nprotocols = ['dense']\n[deposit]\ngrains = 40\n";
    let job = Job::parse(text).unwrap();
    let out = tmpdir("warn");
    let runners = Runners {
        packing: Arc::new(Warns),
        ..Runners::builtin()
    };
    run(&job, text, &runners, &opts(&out, 1)).unwrap();
    let rows = rootdem::ensemble::exec::folder_status(&out, None).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].status, "done");
    assert!(
        rows[0].reason.contains("WARNING: energy balance"),
        "{:?}",
        rows[0].reason
    );
}
