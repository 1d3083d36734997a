//! Issue 12 regression suite: nothing lost, nothing trusted blindly. Each test reproduces one
//! numbered case of the issue (the case is named in the test's comment) on the smallest input
//! that shows it.

mod common;

use common::{opts, rootdem, tmpdir};
use rootdem::ensemble::exec::run;
use rootdem::ensemble::{Job, Plan, Runners, Shard};
use rootdem::storage::atomic::{TEMP_PREFIX, failing_writes, is_temporary};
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
    assert_eq!(
        run(&job, ONE_PACKING, &Runners::builtin(), &opts(&out, 1))
            .unwrap()
            .done,
        1
    );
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
    assert_eq!((r.done, r.skipped), (0, 1));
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
    let err = failing_writes(&["full_disk_fig.png"], || {
        save_png_svg(&dir, "full_disk_fig", (640, 480), &Square)
    });
    assert!(
        matches!(err, Err(rootdem::Error::Storage { .. })),
        "{err:?}"
    );
    assert_eq!(std::fs::read(&png).unwrap(), before);
    assert_eq!(temporaries(&dir), Vec::<PathBuf>::new());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Case 1: `grow pk.h5 … --out pk.h5` turned the packing into a growth file, `penetrate` too, and
/// `deposit` overwrote an existing file silently. Every command refuses an output that is one of
/// its inputs (whatever the path spelling, even with --force) and an existing output without
/// --force, before any work; the files stay as they were. Case 11: `deposit --out DIR` simulated,
/// then failed "Is a directory" with no path.
#[test]
fn no_command_writes_onto_an_input_or_an_existing_file_unasked() {
    let dir = tmpdir("clobber");
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let (code, err) = rootdem(&["deposit", "--grains", "100", "--out", "pk.h5"], &dir);
    assert_eq!(code, 0, "{err}");
    let pk = dir.join("pk.h5");
    let before = std::fs::read(&pk).unwrap();
    std::fs::write(
        dir.join("scene.toml"),
        "duration_s = 1e-4\npacking = \"pk.h5\"\n",
    )
    .unwrap();
    std::fs::write(dir.join("a.data"), "LAMMPS data file\n").unwrap();
    let root = ["--kb", "1e-5", "--beta", "1.54"];
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            [&["grow", "pk.h5"][..], &root, &["--out", "pk.h5"]].concat(),
            "is the input file",
        ),
        (
            [
                &["grow", "pk.h5"][..],
                &root,
                &["--out", "sub/../pk.h5", "--force"],
            ]
            .concat(),
            "is the input file",
        ),
        (
            vec!["penetrate", "pk.h5", "--beta", "1.54", "--out", "./pk.h5"],
            "is the input file",
        ),
        (
            vec!["simulate", "scene.toml", "--out", "pk.h5", "--force"],
            "is the input file",
        ),
        (
            vec!["import-lammps", "a.data", "--out", "a.data", "--force"],
            "is the input file",
        ),
        (
            vec!["deposit", "--grains", "100", "--out", "pk.h5"],
            "--force",
        ),
        (vec!["penetrate", "pk.h5", "--out", "scene.toml"], "--force"),
        (
            vec!["deposit", "--grains", "100", "--out", "sub"],
            "is a folder",
        ),
    ];
    for (args, says) in cases {
        let (code, err) = rootdem(&args, &dir);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(
            err.contains("--out") && err.contains(says),
            "{args:?}: {err}"
        );
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert_eq!(
            std::fs::read(&pk).unwrap(),
            before,
            "{args:?} changed the packing"
        );
    }
    // Without --out the output is out/COMMAND-STEM.h5, refused like any other when it exists.
    std::fs::create_dir_all(dir.join("out")).unwrap();
    std::fs::write(dir.join("out/grow-pk.h5"), "mine").unwrap();
    let (code, err) = rootdem(&[&["grow", "pk.h5"][..], &root].concat(), &dir);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--out") && err.contains("out/grow-pk.h5") && err.contains("--force"));
    assert_eq!(std::fs::read(dir.join("out/grow-pk.h5")).unwrap(), b"mine");
    assert_eq!(std::fs::read(&pk).unwrap(), before);
    // With --force an existing output (not an input) is replaced.
    let (code, err) = rootdem(
        &[
            "deposit", "--grains", "100", "--seed", "2", "--out", "pk.h5", "--force",
        ],
        &dir,
    );
    assert_eq!(code, 0, "{err}");
    assert_ne!(std::fs::read(&pk).unwrap(), before);
    assert_eq!(temporaries(&dir), Vec::<PathBuf>::new());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Case 1: `run --out` into an existing folder of the user's replaced its report.md, summary.csv,
/// job.toml and figures. A non-empty folder that is not a rootdem output folder is refused before
/// anything is written; so is a job file kept where rootdem writes its copy of the job.
#[test]
fn run_refuses_a_folder_that_is_not_a_rootdem_output_folder() {
    let job = Job::parse(ONE_PACKING).unwrap();
    let out = tmpdir("userfolder");
    std::fs::write(out.join("report.md"), "my notes").unwrap();
    let err = run(&job, ONE_PACKING, &Runners::builtin(), &opts(&out, 1)).unwrap_err();
    assert!(matches!(err, rootdem::Error::Input { .. }), "{err}");
    assert!(
        err.to_string().contains("not a rootdem output folder"),
        "{err}"
    );
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("report.md")]);
    assert_eq!(
        std::fs::read_to_string(out.join("report.md")).unwrap(),
        "my notes"
    );

    let here = tmpdir("jobinfolder");
    std::fs::write(here.join("job.toml"), ONE_PACKING).unwrap();
    let (code, err) = rootdem(&["run", "job.toml", "--out", "."], &here);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("holds the job file"), "{err}");
    assert_eq!(
        std::fs::read_to_string(here.join("job.toml")).unwrap(),
        ONE_PACKING
    );
    for d in [out, here] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Flips the lowest bit of the first value of a float dataset, in place (as a bad sector would).
fn flip_bit(path: &Path, dataset: &str) {
    let f = hdf5::File::open_rw(path).unwrap();
    let ds = f.dataset(dataset).unwrap();
    let mut v: Vec<f64> = ds.read_raw().unwrap();
    v[0] = f64::from_bits(v[0].to_bits() ^ 1);
    ds.write_raw(&v).unwrap();
}

/// A one-packing run that is left interrupted with a checkpoint and its previous copy: every
/// chunk is checkpointed, then writing the result fails (as on a full disk).
fn interrupted_packing(name: &str) -> (Job, common::TestDir, PathBuf) {
    let job = Job::parse(ONE_PACKING).unwrap();
    let id = Plan::new(&job).unwrap().tasks[0].id.clone();
    let out = tmpdir(name);
    let run_dir = out.join("runs").join(&id);
    let result = run_dir.join("packing.h5");
    let mut o = opts(&out, 1);
    o.checkpoint_interval_s = Some(0.0);
    let err = failing_writes(&[result.to_str().unwrap()], || {
        run(&job, ONE_PACKING, &Runners::builtin(), &o)
    });
    assert!(
        matches!(err, Err(rootdem::Error::Storage { .. })),
        "{err:?}"
    );
    assert!(run_dir.join("checkpoint.h5").exists() && run_dir.join("checkpoint.h5.prev").exists());
    (job, out, run_dir)
}

/// This session's part of a run's log, which must say its checkpoint.h5 was refused as corrupt.
fn log_refusing_the_checkpoint(run_dir: &Path) -> String {
    let whole = std::fs::read_to_string(run_dir.join("log.txt")).unwrap();
    let log = whole[whole.rfind("(attempt").unwrap()..].to_string();
    assert!(
        log.contains("checkpoint.h5 refused") && log.contains("corrupt"),
        "{log}"
    );
    log
}

/// Whether a run's log says it resumed from the previous checkpoint.
fn resumed_from_prev(log: &str) -> bool {
    log.contains("resumed from") && log.contains("checkpoint.h5.prev")
}

/// The warnings an ensemble run reports to its observer.
#[derive(Default)]
struct Warnings(Vec<String>);

impl rootdem::ensemble::Observer for Warnings {
    fn warning(&mut self, text: &str) {
        self.0.push(text.to_string());
    }
}

/// Case 2: one flipped bit in a checkpoint's /grains/position was resumed silently, giving a
/// different result. A corrupt checkpoint is refused (logged), the run resumes from `.prev`, or
/// starts over when both are corrupt; either way the result equals the uninterrupted run's.
#[test]
fn a_corrupt_checkpoint_is_refused_and_the_run_falls_back() {
    let reference = tmpdir("corrupt-reference");
    let job = Job::parse(ONE_PACKING).unwrap();
    run(&job, ONE_PACKING, &Runners::builtin(), &opts(&reference, 1)).unwrap();
    let id = Plan::new(&job).unwrap().tasks[0].id.clone();
    let expected = common::fingerprint(&reference.join("runs").join(&id).join("packing.h5"));
    for both in [false, true] {
        let (job, out, run_dir) =
            interrupted_packing(if both { "corrupt-both" } else { "corrupt-one" });
        flip_bit(&run_dir.join("checkpoint.h5"), "grains/position");
        if both {
            flip_bit(&run_dir.join("checkpoint.h5.prev"), "grains/velocity");
        }
        let mut seen = Warnings::default();
        let r = rootdem::ensemble::run_observed(
            &job,
            ONE_PACKING,
            &Runners::builtin(),
            &opts(&out, 1),
            &mut seen,
        )
        .unwrap();
        assert_eq!(r.done, 1);
        let log = log_refusing_the_checkpoint(&run_dir);
        // The refusal also reaches the user as a warning, through the observer.
        assert!(
            seen.0.iter().any(|w| w.contains("checkpoint.h5 refused")),
            "{:?}",
            seen.0
        );
        if both {
            assert!(log.contains("checkpoint.h5.prev refused"), "{log}");
            assert!(log.contains("started from scratch"), "{log}");
        } else {
            assert!(resumed_from_prev(&log), "{log}");
            assert!(!log.contains("started from scratch"), "{log}");
        }
        assert_eq!(common::fingerprint(&run_dir.join("packing.h5")), expected);
        let _ = std::fs::remove_dir_all(&out);
    }
    let _ = std::fs::remove_dir_all(&reference);
}

/// Case 2 as the issue found it: one flipped bit in `/root/elements/angle` of a growth
/// checkpoint was resumed silently (tip depth 4.533 → 4.938 mm). The growth checkpoint is
/// refused (logged), the run resumes from `.prev`, and the result equals the uninterrupted run's.
#[test]
fn a_corrupt_growth_checkpoint_is_refused_and_the_run_falls_back() {
    // A 4 mm root (several checkpoints) after a fast penetration test.
    let text =
        format!("{GROWTH_JOB}[growth]\nmax_length_m = 0.004\n[penetration]\nspeed_m_s = 0.1\n");
    let job = Job::parse(&text).unwrap();
    let plan = Plan::new(&job).unwrap();
    let id = plan
        .tasks
        .iter()
        .find(|t| t.kind_name() == "growth")
        .unwrap()
        .id
        .clone();
    let reference = tmpdir("corrupt-growth-reference");
    run(&job, &text, &Runners::builtin(), &opts(&reference, 1)).unwrap();
    let expected = common::fingerprint(&reference.join("runs").join(&id).join("growth.h5"));
    let out = tmpdir("corrupt-growth");
    let run_dir = out.join("runs").join(&id);
    let result = run_dir.join("growth.h5");
    let mut o = opts(&out, 1);
    o.checkpoint_interval_s = Some(0.0);
    let err = failing_writes(&[result.to_str().unwrap()], || {
        run(&job, &text, &Runners::builtin(), &o)
    });
    assert!(
        matches!(err, Err(rootdem::Error::Storage { .. })),
        "{err:?}"
    );
    assert!(run_dir.join("checkpoint.h5.prev").exists());
    flip_bit(&run_dir.join("checkpoint.h5"), "root/elements/angle");
    let r = run(&job, &text, &Runners::builtin(), &opts(&out, 1)).unwrap();
    assert_eq!(r.done, 1);
    let log = log_refusing_the_checkpoint(&run_dir);
    assert!(resumed_from_prev(&log), "{log}");
    assert_eq!(common::fingerprint(&result), expected);
    for d in [out, reference] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Case 3: after `rm runs/…/growth.h5` status said done, run and --retry skipped it, aggregate
/// failed outright for a lost packing. A done run whose file is lost or corrupt is pending in
/// `status` (corruption found by `--verify`), aggregate lists it as missing, and `run` (also
/// with `--retry ID`) does it again with the same result.
#[test]
fn a_lost_or_corrupt_result_is_detected_and_done_again() {
    use rootdem::ensemble::exec::{folder_status, folder_status_checked};
    use rootdem::ensemble::verify::Check;
    let job = Job::parse(ONE_PACKING).unwrap();
    let id = Plan::new(&job).unwrap().tasks[0].id.clone();
    let out = tmpdir("lost");
    run(&job, ONE_PACKING, &Runners::builtin(), &opts(&out, 1)).unwrap();
    let file = out.join("runs").join(&id).join("packing.h5");
    let expected = common::fingerprint(&file);
    let status = |check| folder_status_checked(&out, None, check).unwrap()[0].clone();

    std::fs::remove_file(&file).unwrap();
    let s = folder_status(&out, None).unwrap()[0].clone();
    assert_eq!(s.status, "pending", "{s:?}");
    assert!(s.reason.contains("missing"), "{s:?}");
    let (code, err) = rootdem(&["aggregate", out.to_str().unwrap()], &out);
    assert_eq!(code, 0, "{err}");
    let r = run(&job, ONE_PACKING, &Runners::builtin(), &opts(&out, 1)).unwrap();
    assert_eq!((r.done, r.redone.len()), (1, 1), "{r:?}");
    assert_eq!(common::fingerprint(&file), expected);
    // `--retry ID` of a done run whose file is lost does it again too.
    std::fs::remove_file(&file).unwrap();
    let mut retry = opts(&out, 1);
    retry.retry = vec![id.clone()];
    let r = run(&job, ONE_PACKING, &Runners::builtin(), &retry).unwrap();
    assert_eq!((r.done, r.redone.len()), (1, 1), "{r:?}");
    assert_eq!(common::fingerprint(&file), expected);

    flip_bit(&file, "grains/velocity");
    assert_eq!(status(Check::Cheap).status, "done");
    let s = status(Check::Full);
    assert_eq!(s.status, "pending", "{s:?}");
    assert!(s.reason.contains("corrupt"), "{s:?}");
    let r = run(&job, ONE_PACKING, &Runners::builtin(), &opts(&out, 1)).unwrap();
    assert_eq!((r.done, r.redone.len()), (1, 1), "{r:?}");
    assert_eq!(common::fingerprint(&file), expected);
    assert_eq!(status(Check::Full).status, "done");
    let _ = std::fs::remove_dir_all(&out);
}

/// A job with growth runs, to which a test appends tables.
const GROWTH_JOB: &str = "[ensemble]\nseeds = [3]\nprotocols = ['dense']\nbeta = [1.54]\nkb_n_m = [1e-5]\n[deposit]\ngrains = 100\n";

fn job_error(extra: &str) -> String {
    match Job::parse(&format!("{GROWTH_JOB}{extra}")) {
        Ok(_) => panic!("accepted: {extra}"),
        Err(e) => {
            assert_eq!(e.exit_code(), 2, "{e}");
            e.to_string()
        }
    }
}

/// Case 5: `check` passed what `run` refused only after the packings were built (and the bad
/// value was frozen in job-physics.toml). Every table is validated with the job, before any work.
#[test]
fn every_table_is_validated_before_any_work() {
    for (extra, field) in [
        ("[penetration]\nspeed_m_s = 0.0\n", "penetration.speed_m_s"),
        (
            "[penetration]\nspeed_m_s = -0.01\n",
            "penetration.speed_m_s",
        ),
        ("[penetration]\nbatches = 0\n", "penetration.batches"),
        ("[penetration]\ndt_safety = 0.0\n", "penetration.dt_safety"),
        ("[growth]\nmax_length_m = 0.0\n", "growth.max_length_m"),
        ("[growth]\nmax_length_m = -1.0\n", "growth.max_length_m"),
        (
            "[growth]\ntarget_depth_m = -0.01\n",
            "growth.target_depth_m",
        ),
        ("[growth]\ndt_safety = 0.0\n", "growth.dt_safety"),
        ("[growth]\nrecord_every_m = 0.0\n", "growth.record_every_m"),
        ("[growth]\ndt_s = -1e-6\n", "growth.dt_s"),
        (
            "[root]\ninertia_scaling = { auto_times = 0.0 }\n",
            "root.inertia_scaling.auto_times",
        ),
        (
            "[root]\ninertia_scaling = \"fast\"\n",
            "root.inertia_scaling",
        ),
        (
            "[root]\ninertia_scaling = { times = 2.0 }\n",
            "root.inertia_scaling",
        ),
    ] {
        let e = job_error(extra);
        assert!(e.contains(field), "{extra}: {e}");
    }
}

/// Case 10: `[deposit] seed/protocol` and `[root] beta/kb_n_m` were silently ignored (the latter
/// still changing the physics hash), and an explicit default in `[root]` was a physics change.
#[test]
fn per_run_keys_are_refused_and_explicit_defaults_are_no_change() {
    for (extra, field) in [
        ("seed = 4\n", "deposit.seed"),
        ("protocol = 'loose'\n", "deposit.protocol"),
    ] {
        let e = job_error(extra);
        assert!(e.contains(field) && e.contains("per run"), "{e}");
    }
    for (extra, field) in [
        ("[root]\nbeta = 2.0\n", "root.beta"),
        ("[root]\nkb_n_m = 1e-3\n", "root.kb_n_m"),
    ] {
        let e = job_error(extra);
        assert!(e.contains(field) && e.contains("per run"), "{e}");
    }
    let hash = |extra: &str| {
        Job::parse(&format!("{GROWTH_JOB}{extra}"))
            .unwrap()
            .physics()
            .hash()
    };
    let plain = hash("");
    let root = rootdem::root::RootConfig::default();
    let pen = rootdem::scenes::penetrate::PenetrateConfig::default();
    assert_eq!(
        hash(&format!(
            "[root]\ngrowth_rate_m_s = {:?}\n",
            root.growth_rate_m_s
        )),
        plain
    );
    assert_eq!(
        hash(&format!("[penetration]\nbatches = {}\n", pen.batches)),
        plain
    );
    assert_ne!(
        hash(&format!(
            "[root]\ngrowth_rate_m_s = {:?}\n",
            2.0 * root.growth_rate_m_s
        )),
        plain
    );
}

/// Case 4: with job-physics.toml deleted, a job with other physics was accepted against finished
/// runs and the manifest's physics hash overwritten. The manifests guard the physics too.
#[test]
fn the_physics_guard_survives_a_lost_physics_file() {
    let job = Job::parse(ONE_PACKING).unwrap();
    let out = tmpdir("physics");
    run(&job, ONE_PACKING, &Runners::builtin(), &opts(&out, 1)).unwrap();
    let physics = out.join("job-physics.toml");
    let kept = std::fs::read_to_string(&physics).unwrap();
    std::fs::remove_file(&physics).unwrap();
    let other_text = ONE_PACKING.replace("grains = 100", "grains = 100\nd_max_m = 0.0039");
    let other = Job::parse(&other_text).unwrap();
    let manifest = std::fs::read(out.join("manifest.json")).unwrap();
    let err = run(&other, &other_text, &Runners::builtin(), &opts(&out, 1)).unwrap_err();
    assert!(matches!(err, rootdem::Error::Input { .. }), "{err}");
    assert!(err.to_string().contains("manifest.json"), "{err}");
    assert_eq!(std::fs::read(out.join("manifest.json")).unwrap(), manifest);
    let r = run(&job, ONE_PACKING, &Runners::builtin(), &opts(&out, 1)).unwrap();
    assert_eq!(r.skipped, 1);
    assert_eq!(std::fs::read_to_string(&physics).unwrap(), kept);
    let _ = std::fs::remove_dir_all(&out);
}

/// One line, exit code 2, naming `field`: the CLI's answer to a bad value.
fn refused_naming(args: &[&str], cwd: &Path, field: &str) -> String {
    let (code, err) = rootdem(args, cwd);
    assert_eq!(code, 2, "{args:?}: {err}");
    assert!(err.contains(field), "{args:?}: {err}");
    assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    err
}

/// Case 6: `seeds = { start = 1, count = 1e10 }` aborted allocating 80 GB before the range
/// check, `start = u64::MAX, count = 2` wrapped to seed 0, `kn_n_per_m = 1e300` / `dt_s = 1e-300`
/// ran forever at 0.0 %, and a 20 000-value K_b list took 47 s to check (quadratic). All are
/// refused (or checked) before anything is allocated or simulated, naming the field.
#[test]
fn limits_are_checked_before_anything_is_allocated() {
    let head = "[ensemble]\nprotocols = ['dense']\n";
    let refused = |text: &str, field: &str| {
        let e = Job::parse(text).and_then(|j| Plan::new(&j).map(|_| ()));
        match e {
            Err(e @ rootdem::Error::Input { .. }) => {
                let m = e.to_string();
                assert!(m.contains(field), "{text}: {m}");
                assert!(m.len() < 400, "{m}");
                m
            }
            other => panic!("{text}: accepted or wrong error: {other:?}"),
        }
    };
    refused(
        &format!("{head}seeds = {{ start = 1, count = 10000000000 }}\n"),
        "ensemble.seeds.count",
    );
    refused(
        &format!("{head}seeds = {{ start = {}, count = 2 }}\n", u64::MAX),
        "ensemble.seeds.start",
    );
    // The last seed of the range is u64::MAX itself: allowed.
    let j = Job::parse(&format!(
        "{head}seeds = {{ start = {}, count = 2 }}\n",
        u64::MAX - 1
    ))
    .unwrap();
    assert_eq!(j.ensemble.seeds.expand(), vec![u64::MAX - 1, u64::MAX]);
    let pack = format!("{head}seeds = [1]\n[deposit]\ngrains = 100\n");
    let m = refused(
        &format!("{pack}[deposit.contact]\nkn_n_per_m = 1e300\n"),
        "deposit.contact.kn_n_per_m",
    );
    assert!(m.contains("steps"), "{m}");
    refused(&format!("{pack}dt_s = 1e-300\n"), "deposit.dt_s");
    // A root that grows at 1 nm/s would take ~1e13 steps.
    refused(
        &format!(
            "{head}seeds = [1]\nbeta = [1.54]\nkb_n_m = [1e-5]\n[deposit]\ngrains = 100\n[root]\ngrowth_rate_m_s = 1e-9\n"
        ),
        "root.growth_rate_m_s",
    );

    // 20 000 distinct K_b values (4 significant digits apart) and the same list with the last
    // value repeating entry 123: the repeat is found and both entries named.
    let values: Vec<String> = (0..20_000)
        .map(|i| format!("{:.3}e{}", 1.0 + (i % 9000) as f64 / 1000.0, -8 + i / 9000))
        .collect();
    let job = |extra: &str| {
        format!(
            "[ensemble]\nseeds = [1]\nprotocols = ['dense']\nbeta = [1.0]\nkb_n_m = [{}{extra}]\n[deposit]\ngrains = 100\n",
            values.join(", ")
        )
    };
    let j = Job::parse(&job("")).unwrap();
    assert_eq!(j.ensemble.kb_n_m.expand().len(), 20_000);
    let m = refused(
        &job(&format!(", {}", values[123])),
        "ensemble.kb_n_m[20000]",
    );
    assert!(m.contains("entry 123"), "{m}");
}

/// Case 6: seeds × protocols × β × K_b multiplied past any plan (3.33e7 runs here, gigabytes
/// of plan) was accepted and allocated. The run count is refused from the list lengths alone.
#[test]
fn a_job_of_too_many_runs_is_refused_before_planning() {
    let text = "[ensemble]\nseeds = { start = 1, count = 100000 }\nprotocols = ['dense', 'medium', 'loose']\nbeta = { from = 1.0, to = 2.0, count = 10 }\nkb_n_m = { log_from = 1e-6, log_to = 1e-2, count = 10 }\n";
    match Job::parse(text) {
        Err(e @ rootdem::Error::Input { .. }) => {
            let m = e.to_string();
            assert!(m.contains("ensemble") && m.contains("3.330e7 runs"), "{m}");
            assert!(
                m.contains(&rootdem::ensemble::job::MAX_RUNS.to_string()),
                "{m}"
            );
        }
        other => panic!("accepted or wrong error: {other:?}"),
    }
    // 3000 seeds × 3 × (1 + 10 (1 + 10)) = 999 000 runs fit.
    let fits = text.replace("count = 100000", "count = 3000");
    assert!(Job::parse(&fits).is_ok());
}

/// Waits for `child` and returns its exit code and its own peak resident memory, KiB
/// (wait4's rusage: the child's alone, whatever else this test process runs meanwhile).
fn wait_with_peak_memory(child: std::process::Child) -> (i32, i64) {
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: rusage is plain data; wait4 fills it and the status for our own child.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let got = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(got, pid);
    assert!(libc::WIFEXITED(status), "status {status}");
    (libc::WEXITSTATUS(status), usage.ru_maxrss)
}

/// Issue 12 leftover of case 6: `check` of a 1e7-grain job built a whole soil (1.9 GB, 8-11 s
/// of silence) to estimate the cost. The estimate comes from the counts now: the check's peak
/// memory stays far below what a single position array of 1e7 grains takes (160 MB), and it
/// still prints the cost of every run.
#[test]
fn check_estimates_a_huge_job_without_building_it() {
    let dir = tmpdir("huge-check");
    // dt_safety 0.1: at the growth default 0.05 the 8.6 m deep box's growth would be 1.5e9
    // steps, past MAX_STEPS (refused, exit 2), which is not what this test is about.
    let text = "[ensemble]\nseeds = [1, 2]\nprotocols = ['dense', 'loose']\nbeta = [1.54]\nkb_n_m = [1e-5]\n[deposit]\ngrains = 10000000\n[growth]\ndt_safety = 0.1\n";
    std::fs::write(dir.join("job.toml"), text).unwrap();
    let child = common::command(common::BIN)
        .args(["check", "job.toml"])
        .current_dir(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // 4 packings × 3 runs of a few lines: far below a pipe's buffer, so waiting first is safe.
    let mut child = child;
    let stdout = child.stdout.take().unwrap();
    let (code, peak_kib) = wait_with_peak_memory(child);
    let text = std::io::read_to_string(stdout).unwrap();
    assert_eq!(code, 0, "{text}");
    assert!(peak_kib < 100 * 1024, "check peaked at {peak_kib} KiB");
    let costs: Vec<f64> = text
        .lines()
        .filter(|l| l.contains(" particle-steps") && l.starts_with("  "))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(costs.len(), 12, "{text}");
    // T >= 0.25 s (the model's constant) at dt < 2/ω = 2 √(m_eff/k_n) ≈ 1.5e-5 s of the default
    // grains: more than 1.6e4 steps of 1e7 grains.
    assert!(costs.iter().all(|&c| c > 1e11), "{costs:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Case 6: `--checkpoint-interval-s 1e300` panicked (exit 101) and `--threads 100000` spawned
/// thousands of threads. Both are refused with the limit before the output folder is made.
#[test]
fn run_flags_are_capped() {
    let dir = tmpdir("flags");
    std::fs::write(dir.join("job.toml"), ONE_PACKING).unwrap();
    for bad in ["1e300", "NaN", "-1", "inf"] {
        let flag = format!("--checkpoint-interval-s={bad}");
        let m = refused_naming(
            &["run", "job.toml", "--out", "o", &flag],
            &dir,
            "--checkpoint-interval-s",
        );
        assert!(m.contains("1e7"), "{m}");
    }
    let cores = std::thread::available_parallelism().unwrap().get();
    let cap = rootdem::ensemble::job::THREADS_PER_CORE * cores;
    let m = refused_naming(
        &["run", "job.toml", "--out", "o", "--threads", "100000"],
        &dir,
        "--threads",
    );
    assert!(m.contains(&format!("[0, {cap}]")), "{m}");
    let m = refused_naming(
        &[
            "run",
            "job.toml",
            "--out",
            "o",
            "--threads",
            &(cap + 1).to_string(),
        ],
        &dir,
        "--threads",
    );
    assert!(m.contains("per core"), "{m}");
    assert!(!dir.join("o").exists(), "nothing is written");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Case 6: with the most threads allowed, SIGTERM still stops a run at once: it checkpoints,
/// exits 130, and the same command resumes it.
#[test]
fn sigterm_is_honoured_at_the_thread_cap() {
    let dir = tmpdir("sigterm");
    let text = "[ensemble]\nseeds = [1, 2]\nprotocols = ['dense']\n[deposit]\ngrains = 400\n";
    std::fs::write(dir.join("job.toml"), text).unwrap();
    let cap = rootdem::ensemble::job::THREADS_PER_CORE
        * std::thread::available_parallelism().unwrap().get();
    let mut child = common::command(common::BIN)
        .args([
            "run",
            "job.toml",
            "--out",
            "o",
            "--threads",
            &cap.to_string(),
        ])
        .current_dir(&dir)
        .stderr(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Once both runs have started (their logs exist), ask it to stop.
    let logs = || {
        std::fs::read_dir(dir.join("o").join("runs"))
            .map(|d| {
                d.flatten()
                    .filter(|e| e.path().join("log.txt").exists())
                    .count()
            })
            .unwrap_or(0)
    };
    let t0 = std::time::Instant::now();
    while logs() < 2 && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let asked = std::time::Instant::now();
    unsafe { libc_kill(child.id() as i32, 15) };
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{status:?}");
    assert!(asked.elapsed().as_secs() < 20);
    let _ = std::fs::remove_dir_all(&dir);
}

unsafe extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}

/// Case 6: a 29-million core-hour job was "valid" without a word. `check` prints the estimate
/// and the guard; `run` refuses a job above the guard before writing anything, naming
/// --allow-cost.
#[test]
fn run_refuses_a_job_above_the_cost_guard() {
    let dir = tmpdir("cost");
    // 2 × 100 000 packings of 1500 grains: over 1000 core-hours.
    let text =
        "[ensemble]\nseeds = { start = 1, count = 100000 }\nprotocols = ['dense', 'loose']\n";
    std::fs::write(dir.join("job.toml"), text).unwrap();
    let m = refused_naming(&["run", "job.toml", "--out", "o"], &dir, "--allow-cost");
    assert!(m.contains("core-hours") && m.contains("1000"), "{m}");
    assert!(!dir.join("o").exists(), "nothing is written");
    let out = common::command(common::BIN)
        .args(["check", "job.toml"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    let cost = text
        .lines()
        .find(|l| l.starts_with("estimated cost"))
        .unwrap();
    assert!(
        cost.contains("core-hours") && cost.contains("--allow-cost"),
        "{cost}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Prices this host's packings and penetration tests at `rate` particle-steps/s per core in a
/// speed file (what `rootdem bench` stores: the soil-only figure; growths at it / 1.29).
fn speed_file(dir: &Path, rate: f64) -> PathBuf {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    let file = dir.join("speed.json");
    let stored = format!(
        "{{\"dense_particle_steps_per_s\": {:e}, \"host\": \"{}\", \"measured_unix_s\": 0, \"version\": \"t\"}}",
        rate,
        host.trim()
    );
    std::fs::write(&file, stored).unwrap();
    file
}

/// Three 100-grain packings, priced so that the whole job is 2000 core-hours (twice the
/// guard) and each packing a third of it: returns the folder, the speed file and the job.
fn job_at_twice_the_guard(name: &str) -> (common::TestDir, PathBuf, Job) {
    let dir = tmpdir(name);
    let text = "[ensemble]\nseeds = [1, 2, 3]\nprotocols = ['dense']\n[deposit]\ngrains = 100\n";
    std::fs::write(dir.join("job.toml"), text).unwrap();
    let job = Job::parse(text).unwrap();
    let total: f64 = Plan::new(&job).unwrap().tasks.iter().map(|t| t.cost).sum();
    let file = speed_file(&dir, total / (2000.0 * 3600.0));
    (dir, file, job)
}

/// The core-hours a refusal of the cost guard names.
fn refused_hours(message: &str) -> f64 {
    let at = message.find(" core-hours").unwrap();
    message[..at].rsplit(' ').next().unwrap().parse().unwrap()
}

/// Issue 12 leftover of case 6: `rootdem run --shard I/N` applies the cost guard to the runs of
/// its shard. With the job at twice the guard and three equal packings, a shard of two or three
/// packings (4/3 and 2 × the guard) is refused naming its own cost, one of at most one packing
/// (1/3) runs, and the refused costs are the shares of the whole (they add up over shards).
#[test]
fn the_cost_guard_of_a_shard_is_its_own_cost() {
    let (dir, speed, job) = job_at_twice_the_guard("shard-guard");
    let run_with = |args: &[&str]| {
        let out = common::command(common::BIN)
            .args(args)
            .env("ROOTDEM_SPEED_FILE", &speed)
            .current_dir(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        (out.status.code(), err)
    };
    let base = ["run", "job.toml", "--out", "o", "--threads", "1"];
    let (code, err) = run_with(&base);
    assert_eq!(code, Some(2), "{err}");
    assert!((refused_hours(&err) / 2000.0 - 1.0).abs() < 1e-3, "{err}");
    let plan = Plan::new(&job).unwrap();
    let mut refused_sum = 0.0;
    for index in 0..2 {
        let shard = Shard { index, count: 2 };
        let runs = plan.select(Some(shard)).len();
        let arg = format!("{index}/2");
        let (code, err) = run_with(&[&base[..], &["--shard", &arg]].concat());
        if runs >= 2 {
            assert_eq!(code, Some(2), "shard {arg} of {runs} runs: {err}");
            assert!(err.contains("--allow-cost"), "{err}");
            let share = refused_hours(&err) / 2000.0;
            assert!((share - runs as f64 / 3.0).abs() < 1e-3, "{err}");
            refused_sum += share;
        } else {
            assert_eq!(code, Some(0), "shard {arg} of {runs} runs: {err}");
            refused_sum += runs as f64 / 3.0;
        }
    }
    assert!((refused_sum - 1.0).abs() < 2e-3, "{refused_sum}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 12 leftover of case 6: `submit.sh` had no way past the guard, and a job split into
/// shards below the guard each escaped it. submit.sh refuses the whole job above the guard
/// (exit 2, naming --allow-cost, nothing submitted), and with --allow-cost submits tasks that
/// run `rootdem run --allow-cost` (shown by --dry-run; no Slurm needed).
#[test]
fn submit_guards_the_whole_job_and_passes_allow_cost_on() {
    let (dir, speed, _) = job_at_twice_the_guard("submit-guard");
    let submit = |extra: &[&str]| {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/slurm/submit.sh");
        let out = common::command("bash")
            .arg(script)
            .args([
                "--dry-run",
                "--max-array-size",
                "100",
                "--rootdem",
                common::BIN,
            ])
            .args(extra)
            .args(["job.toml", "o", "3"])
            .env("ROOTDEM_SPEED_FILE", &speed)
            .current_dir(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        (out.status.code(), err)
    };
    // Each of 3 shards holds at most 2 of 3 packings, but the job is refused as a whole.
    let (code, err) = submit(&[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--allow-cost") && err.contains("core-hour"),
        "{err}"
    );
    assert!(!err.contains("sbatch "), "nothing submitted: {err}");
    let (code, err) = submit(&["--allow-cost"]);
    assert_eq!(code, Some(0), "{err}");
    let arrays: Vec<&str> = err.lines().filter(|l| l.contains("array.sbatch")).collect();
    assert!(!arrays.is_empty(), "{err}");
    assert!(
        arrays
            .iter()
            .all(|l| l.trim_end().ends_with("--allow-cost")),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Case 6: `--grains 1e7` allocated 1.9 GB with no progress shown. A large deposit says what it
/// is setting up at once, then shows progress within seconds (chunks of bounded work).
#[test]
fn a_large_deposit_shows_progress_from_the_start() {
    use std::io::{BufRead, BufReader};
    let dir = tmpdir("progress");
    let mut child = common::command(common::BIN)
        .args(["deposit", "--grains", "200000", "--out", "big.h5"])
        .current_dir(&dir)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    assert!(first.contains("placing 200000 grains"), "{first}");
    let second = lines.next().unwrap().unwrap();
    assert!(
        second.starts_with("deposit:") && second.contains('%'),
        "{second}"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

/// Case 11: deposits of <= 10 grains wrote Φ = NaN with exit 0, `--grains 1` was refused naming
/// `box_width_m`, negative `settle.min_phase_time_s` was accepted, and messages carried
/// 300-digit numbers. Each is refused up front, naming the field and its range, in one short
/// line.
#[test]
fn deposit_inputs_are_refused_with_the_field_and_its_range() {
    let dir = tmpdir("deposit-input");
    for n in ["1", "10"] {
        let m = refused_naming(&["deposit", "--grains", n, "--out", "p.h5"], &dir, "grains");
        assert!(
            m.contains("packing fraction") && m.contains("10000000]"),
            "{m}"
        );
        assert!(!m.contains("box_width_m"), "{m}");
    }
    std::fs::write(dir.join("c.toml"), "[settle]\nmin_phase_time_s = -0.1\n").unwrap();
    refused_naming(
        &["deposit", "--config", "c.toml", "--out", "p.h5"],
        &dir,
        "settle.min_phase_time_s",
    );
    std::fs::write(dir.join("g.toml"), "gravity_m_s2 = 1e300\n").unwrap();
    let m = refused_naming(
        &["deposit", "--config", "g.toml", "--out", "p.h5"],
        &dir,
        "gravity_m_s2",
    );
    assert!(m.contains("1e300") && m.len() < 200, "{m}");
    assert!(!dir.join("p.h5").exists());
    let e = Job::parse(&format!(
        "{}[deposit]\ngrains = 10\n",
        ONE_PACKING.split("[deposit]").next().unwrap()
    ))
    .unwrap_err();
    assert!(e.to_string().contains("deposit.grains"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Case 7: concurrent shard runners with different N on one folder ran the same runs and
/// collided on checkpoint renames. Each run is locked by the runner running it: a runner of
/// another shard count waits for it (or finds it done) instead, so every run runs once.
#[test]
fn runners_of_different_shard_counts_never_run_one_run_twice() {
    let text = "[ensemble]\nseeds = [1, 2]\nprotocols = ['dense']\n[deposit]\ngrains = 100\n";
    let job = Job::parse(text).unwrap();
    let plan = Plan::new(&job).unwrap();
    // The shard of 2 holding the first packing, which the unsplit runner starts with too.
    let shard = plan.tasks[0].shard(2);
    let dir = tmpdir("shards");
    std::fs::write(dir.join("job.toml"), text).unwrap();
    let spawn = |s: &str| {
        common::command(common::BIN)
            .args([
                "run",
                "job.toml",
                "--out",
                "o",
                "--threads",
                "1",
                "--shard",
                s,
            ])
            .current_dir(&dir)
            .stderr(std::process::Stdio::piped())
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    // The folder exists first, so neither runner is refused for creating it.
    std::fs::create_dir_all(dir.join("o")).unwrap();
    let a = spawn("0/1");
    let b = spawn(&format!("{shard}/2"));
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let said = |o: &std::process::Output| String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(a.status.code(), Some(0), "{}", said(&a));
    assert_eq!(b.status.code(), Some(0), "{}", said(&b));
    for t in &plan.tasks {
        let log = std::fs::read_to_string(dir.join("o/runs").join(&t.id).join("log.txt")).unwrap();
        assert_eq!(log.matches("(attempt").count(), 1, "{}: {log}", t.id);
    }
    let both = said(&a) + &said(&b);
    assert!(
        both.contains("another runner is running it") || both.contains("done by another runner"),
        "the runners did not meet: {both}"
    );
    let m = rootdem::ensemble::manifest::merged(&dir.join("o")).unwrap();
    assert!(
        plan.tasks
            .iter()
            .all(|t| m[&t.id].status == rootdem::ensemble::manifest::Status::Done)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Sets `/results@surface_y_m` (or the first value of a float dataset) of a packing to NaN, as
/// a hand edit would, and drops the checksum (a hand-made file carries none).
fn poison(path: &Path, what: &str) {
    let f = hdf5::File::open_rw(path).unwrap();
    f.delete_attr(rootdem::storage::checksum::ATTR).unwrap();
    if what == "surface_y_m" {
        let r = f.group("results").unwrap();
        r.attr("surface_y_m")
            .unwrap()
            .write_scalar(&f64::NAN)
            .unwrap();
    } else {
        let ds = f.dataset(what).unwrap();
        let mut v: Vec<f64> = ds.read_raw().unwrap();
        v[0] = f64::NAN;
        ds.write_raw(&v).unwrap();
    }
}

/// Case 9: a packing with NaN `/results/surface_y_m` made `penetrate` hang ("NaN% depth") and
/// `grow` write NaN. A non-finite stored number is refused on load, naming where it is.
#[test]
fn a_packing_with_a_non_finite_value_is_refused_naming_it() {
    let dir = tmpdir("nan-packing");
    let (code, err) = rootdem(&["deposit", "--grains", "100", "--out", "pk.h5"], &dir);
    assert_eq!(code, 0, "{err}");
    for (what, named) in [
        ("surface_y_m", "/results@surface_y_m"),
        ("grains/velocity", "/grains/velocity[0]"),
    ] {
        std::fs::copy(dir.join("pk.h5"), dir.join("bad.h5")).unwrap();
        poison(&dir.join("bad.h5"), what);
        for args in [
            vec!["penetrate", "bad.h5", "--beta", "1.54", "--out", "o.h5"],
            vec![
                "grow", "bad.h5", "--kb", "1e-5", "--beta", "1.54", "--out", "o.h5",
            ],
        ] {
            let m = refused_naming(&args, &dir, named);
            assert!(m.contains("NaN") && m.contains("bad.h5"), "{m}");
        }
        assert!(!dir.join("o.h5").exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Scales the radius of grain `k` of a packing by `factor`, as a hand edit would, and drops the
/// checksum (a hand-made file carries none).
fn inflate_grain(path: &Path, k: usize, factor: f64) {
    let f = hdf5::File::open_rw(path).unwrap();
    f.delete_attr(rootdem::storage::checksum::ATTR).unwrap();
    let ds = f.dataset("grains/radius").unwrap();
    let mut r: Vec<f64> = ds.read_raw().unwrap();
    r[k] *= factor;
    ds.write_raw(&r).unwrap();
}

/// The pair (i < j) of largest overlap relative to its smaller radius, by brute force over all
/// pairs and their images across the period (read here with plain HDF5), with the overlap, m,
/// and that fraction.
fn worst_pair_brute_force(path: &Path) -> (usize, usize, f64, f64) {
    let f = hdf5::File::open(path).unwrap();
    let p: Vec<f64> = f.dataset("grains/position").unwrap().read_raw().unwrap();
    let r: Vec<f64> = f.dataset("grains/radius").unwrap().read_raw().unwrap();
    let w: f64 = f
        .group("box")
        .unwrap()
        .attr("periodic_width_m")
        .unwrap()
        .read_scalar()
        .unwrap();
    let mut worst = (0, 0, 0.0, f64::NEG_INFINITY);
    for i in 0..r.len() {
        for j in i + 1..r.len() {
            let dy = p[2 * j + 1] - p[2 * i + 1];
            let d = [-w, 0.0, w]
                .iter()
                .map(|s| (p[2 * j] + s - p[2 * i]).hypot(dy))
                .fold(f64::INFINITY, f64::min);
            let o = r[i] + r[j] - d;
            if o / r[i].min(r[j]) > worst.3 {
                worst = (i, j, o, o / r[i].min(r[j]));
            }
        }
    }
    worst
}

/// Issue 12 leftover of case 9: a saved packing was not checked for overlaps, so a damaged or
/// hand-made one failed at the first step with a time-step message. `grow`, `penetrate` and
/// `simulate` with the packing refuse a pair overlapping by more than monitor.max_overlap_fraction
/// (0.2) of the smaller radius, in one line naming both grains, the overlap and the bound. The
/// bound is exact: just above the worst pair's fraction the packing loads, just below it not.
#[test]
fn a_saved_packing_with_overlapping_grains_is_refused_naming_them() {
    use rootdem::scenes::soil_setup::load_packing;
    let dir = tmpdir("overlap-packing");
    let (code, err) = rootdem(&["deposit", "--grains", "100", "--out", "pk.h5"], &dir);
    assert_eq!(code, 0, "{err}");
    // As deposited, every pair is far within the bound (settled: ~1e-3 of a radius).
    let settled = worst_pair_brute_force(&dir.join("pk.h5"));
    assert!(settled.3 < 0.02, "{settled:?}");
    assert!(load_packing(&dir.join("pk.h5"), 0.0, 0.2).is_ok());
    // Grain 12 made 1.6 times larger overlaps its neighbours by ~0.6 of its radius.
    std::fs::copy(dir.join("pk.h5"), dir.join("bad.h5")).unwrap();
    inflate_grain(&dir.join("bad.h5"), 12, 1.6);
    let (i, j, overlap, fraction) = worst_pair_brute_force(&dir.join("bad.h5"));
    assert!((i == 12 || j == 12) && fraction > 0.2, "{i} {j} {fraction}");
    std::fs::write(
        dir.join("scene.toml"),
        "duration_s = 1e-4\npacking = \"bad.h5\"\n",
    )
    .unwrap();
    for args in [
        vec!["penetrate", "bad.h5", "--beta", "1.54", "--out", "o.h5"],
        vec![
            "grow", "bad.h5", "--kb", "1e-5", "--beta", "1.54", "--out", "o.h5",
        ],
        vec!["simulate", "scene.toml", "--out", "o.h5"],
    ] {
        let m = refused_naming(&args, &dir, "bad.h5");
        assert!(m.contains(&format!("grains {i} and {j}")), "{m}");
        assert!(
            m.contains(&format!("{overlap:.3e} m = {fraction:.3}")),
            "{m}"
        );
        assert!(m.contains("max_overlap_fraction = 0.2"), "{m}");
        assert!(!m.contains("dt"), "{m}");
        assert!(!dir.join("o.h5").exists());
    }
    let bad = dir.join("bad.h5");
    assert!(load_packing(&bad, 0.0, fraction * (1.0 + 1e-9)).is_ok());
    let e = load_packing(&bad, 0.0, fraction * (1.0 - 1e-9))
        .err()
        .unwrap();
    assert!(
        e.to_string().contains(&format!("grains {i} and {j}")),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A LAMMPS data file of atom_style sphere with the given box and Atoms lines.
fn lammps_file(dir: &Path, x: &str, atoms: &[&str]) -> &'static str {
    let text = format!(
        "LAMMPS data file\n\n{} atoms\n1 atom types\n\n{x} xlo xhi\n0 0.05 ylo yhi\n-0.002 0.002 zlo zhi\n\nAtoms # sphere\n\n{}\n",
        atoms.len(),
        atoms.join("\n")
    );
    std::fs::write(dir.join("a.data"), text).unwrap();
    "a.data"
}

/// Case 9: `import-lammps` accepted xlo > xhi, atoms outside the box, duplicate ids and
/// coincident atoms, which later failed with a time-step message blaming the wrong thing; a
/// scene file with coincident grains too; `position_m = [x, y, z]` was accepted, z dropped.
/// Each is refused before any step, naming the atoms (ids) or grains.
#[test]
fn imported_and_listed_grains_are_checked_before_any_step() {
    let dir = tmpdir("bad-grains");
    let import = |x: &str, atoms: &[&str], named: &str| {
        let f = lammps_file(&dir, x, atoms);
        let m = refused_naming(&["import-lammps", f, "--out", "p.h5"], &dir, named);
        assert!(!dir.join("p.h5").exists(), "{m}");
        m
    };
    let a = "1 1 0.002 2600 0.010 0.010 0";
    let b = "2 1 0.002 2600 0.020 0.010 0";
    // A well-formed file imports.
    let f = lammps_file(&dir, "0 0.05", &[a, b]);
    let (code, err) = rootdem(&["import-lammps", f, "--out", "ok.h5"], &dir);
    assert_eq!(code, 0, "{err}");
    import("0.05 0", &[a, b], "lo must be below hi");
    import("0 0.05", &[a, "2 1 0.002 2600 0.080 0.010 0"], "atom 2");
    import(
        "0 0.05",
        &[a, "1 1 0.002 2600 0.020 0.010 0"],
        "atom id 1 appears twice",
    );
    let m = import(
        "0 0.05",
        &[a, b, "7 1 0.002 2600 0.0101 0.010 0"],
        "atoms 1 and 7",
    );
    assert!(m.contains("overlap") && !m.contains("dt"), "{m}");
    let m = import("0 0.05", &[a, "2 1 0.004 2600 0.0005 0.010 0"], "atom 2");
    assert!(m.contains("left wall"), "{m}");

    let scene = |grains: &str| {
        std::fs::write(
            dir.join("s.toml"),
            format!("duration_s = 1e-3\n[walls]\nbottom_y_m = 0.0\n{grains}"),
        )
        .unwrap();
    };
    let grain = |x: f64| format!("[[grain]]\nposition_m = [{x}, 0.01]\nradius_m = 0.001\n");
    scene(&[grain(0.01), grain(0.02), grain(0.0100001)].concat());
    let m = refused_naming(
        &["simulate", "s.toml", "--out", "s.h5"],
        &dir,
        "grain[0] and grain[2]",
    );
    assert!(m.contains("coincident") && !m.contains("dt"), "{m}");
    scene("[[grain]]\nposition_m = [0.01, 0.01, 0.5]\nradius_m = 0.001\n");
    let m = refused_naming(&["simulate", "s.toml", "--out", "s.h5"], &dir, "2D");
    assert!(m.contains("line"), "{m}");
    assert!(!dir.join("s.h5").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Open item (flaky under load): HDF5 "unable to lock file, errno = 11" in the ensemble and
/// reliability tests. Cause: HDF5 opens files without close-on-exec and locks them with flock,
/// so a child started (by any test thread) while a file is open for writing inherits its
/// descriptor and keeps the write lock after the file is closed and renamed; opening it again
/// fails until the child exits. Children started through `without_open_files` inherit nothing.
#[test]
fn a_child_process_keeps_no_hdf5_file_locked() {
    let dir = tmpdir("h5lock");
    let tmp = dir.join("tmp.h5");
    let file = hdf5::File::create(&tmp).unwrap();
    file.new_dataset::<f64>()
        .shape(3)
        .create("x")
        .unwrap()
        .write_raw(&[1.0, 2.0, 3.0])
        .unwrap();
    let mut child = common::command("sleep").arg("30").spawn().unwrap();
    file.close().unwrap();
    std::fs::rename(&tmp, dir.join("final.h5")).unwrap();
    let reopened = hdf5::File::open(dir.join("final.h5"));
    child.kill().unwrap();
    child.wait().unwrap();
    let x: Vec<f64> = reopened.unwrap().dataset("x").unwrap().read_raw().unwrap();
    assert_eq!(x, vec![1.0, 2.0, 3.0]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The rest of that open item, why CI still turned HDF5's locks off: even a child that
/// inherits nothing holds every descriptor between its fork and its exec, and under load
/// (here a child that waits 300 ms after its fork) another thread closes and re-opens the
/// file in that window. A `SafeCommand` forks and execs under HDF5's library lock, so the
/// close waits for the exec and the file opens.
#[test]
fn a_child_between_fork_and_exec_keeps_no_hdf5_file_locked() {
    use std::os::unix::process::CommandExt;
    let dir = tmpdir("h5fork");
    let tmp = dir.join("tmp.h5");
    let file = hdf5::File::create(&tmp).unwrap();
    file.new_dataset::<f64>()
        .shape(1)
        .create("x")
        .unwrap()
        .write_raw(&[4.0])
        .unwrap();
    let mut cmd = common::command("true");
    let forked = dir.join("forked");
    let marker = std::ffi::CString::new(forked.to_str().unwrap()).unwrap();
    // SAFETY: only open(2), close(2) and nanosleep(2) run in the forked child before exec.
    unsafe {
        cmd.inner().pre_exec(move || {
            libc::close(libc::open(
                marker.as_ptr(),
                libc::O_CREAT | libc::O_WRONLY,
                0o644,
            ));
            std::thread::sleep(std::time::Duration::from_millis(300));
            Ok(())
        })
    };
    let spawner = std::thread::spawn(move || cmd.status().unwrap());
    // The child has forked (holding the file) and waits before its exec.
    while !forked.exists() {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    file.close().unwrap();
    std::fs::rename(&tmp, dir.join("final.h5")).unwrap();
    let reopened = hdf5::File::open(dir.join("final.h5"));
    assert!(spawner.join().unwrap().success());
    let x: Vec<f64> = reopened.unwrap().dataset("x").unwrap().read_raw().unwrap();
    assert_eq!(x, vec![4.0]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Case 7, `status`: a run left `running` by a killed shard runner was shown running while any
/// other shard runner was alive. A run whose lock no runner holds is stale; one whose lock is
/// held is running.
#[test]
fn status_tells_a_killed_runners_run_from_a_live_one() {
    use rootdem::ensemble::RunStatus;
    use rootdem::ensemble::exec::folder_status;
    use rootdem::ensemble::lock::{RunClaim, claim_run, lock_folder};
    use rootdem::ensemble::manifest::{Manifest, Status};
    let job = Job::parse(ONE_PACKING).unwrap();
    let id = Plan::new(&job).unwrap().tasks[0].id.clone();
    let out = tmpdir("stale-run");
    run(&job, ONE_PACKING, &Runners::builtin(), &opts(&out, 1)).unwrap();
    // As a runner killed mid-run leaves it: marked running in its manifest.
    let path = out.join("manifest.json");
    let mut m = Manifest::read(&path).unwrap();
    m.entries.get_mut(&id).unwrap().status = Status::Running;
    m.write(&path).unwrap();
    // Another shard runner is alive: the folder is busy.
    let _alive = lock_folder(&out, Some("0/3".parse().unwrap())).unwrap();
    let s = folder_status(&out, None).unwrap()[0].clone();
    assert_eq!(s.status, RunStatus::Stale, "{s:?}");
    let RunClaim::Mine(_held) = claim_run(&out.join("runs").join(&id)).unwrap() else {
        panic!("the run lock is free");
    };
    let s = folder_status(&out, None).unwrap()[0].clone();
    assert_eq!(s.status, RunStatus::Running, "{s:?}");
    let _ = std::fs::remove_dir_all(&out);
}

/// Grains of radii 1 mm (far off) and 2 mm, the two big ones overlapping by `fraction` of their
/// 2 mm, optionally a third big one `fraction` of its radius into a floor at y = 0; forces
/// primed, no gravity.
fn big_pair_beside_a_small_grain(pair: f64, floor: Option<f64>) -> rootdem::engine::Soil {
    use rootdem::engine::{ContactLaw, Grains, Material, Soil, Walls};
    let (small, big) = (0.001, 0.002);
    let mut pos = vec![
        [0.05, 0.05],
        [0.01, 0.02],
        [0.01 + 2.0 * big - pair * big, 0.02],
    ];
    let mut radius = vec![small, big, big];
    if let Some(f) = floor {
        pos.push([0.03, big - f * big]);
        radius.push(big);
    }
    let n = pos.len();
    let m = Material::default();
    let g = Grains::new(pos, radius, vec![[0.0; 2]; n], vec![0.0; n], 0.0, &m).unwrap();
    let walls = floor.map(|_| Walls {
        left_x_m: None,
        right_x_m: None,
        bottom_y_m: Some(0.0),
        top_y_m: None,
    });
    let mut s = Soil::new(g, m, ContactLaw::default(), walls, None, 0.2 * small);
    s.prime();
    s
}

/// Issue 12 leftover: the running monitor bounded overlaps by 0.2 of the packing's smallest
/// radius while a loaded packing was checked against 0.2 of each pair's smaller radius, so a
/// pair between the two (here 0.19 of 2 mm = 0.38 mm, above 0.2 of 1 mm) loaded and then
/// stopped at the first check. Both now use the pair's smaller radius (the grain's own at a
/// wall): at 0.19 the check passes, at 0.21 it stops naming the pair (or the grain and wall).
#[test]
fn the_monitor_bounds_each_pair_by_its_own_smaller_radius() {
    let bounds = rootdem::engine::monitor::Bounds::default();
    assert_eq!(bounds.max_overlap_fraction, 0.2);
    let inside = big_pair_beside_a_small_grain(0.19, Some(0.19));
    assert!(
        inside.last_max_overlap > 0.2 * 0.001,
        "the old bound is exceeded"
    );
    inside.check(&bounds).unwrap();
    let e = big_pair_beside_a_small_grain(0.21, None)
        .check(&bounds)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("grains 1 and 2") && e.contains("0.210 of the smaller radius 2.000e-3 m"),
        "{e}"
    );
    let e = big_pair_beside_a_small_grain(0.19, Some(0.21))
        .check(&bounds)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("grain 3 overlaps the bottom wall") && e.contains("0.210 of its radius"),
        "{e}"
    );
}

/// The same boundary end to end: a scene file whose two big grains overlap by 0.19 of their
/// radius beside a small grain loads and runs with a check at every step; at 0.21 it is refused
/// before any step, naming both grains.
#[test]
fn a_pair_inside_its_own_bound_loads_and_runs_past_the_monitor() {
    let dir = tmpdir("pair-bound");
    let scene = |fraction: f64| {
        let (small, big) = (0.001, 0.002);
        let x2 = 0.01 + 2.0 * big - fraction * big;
        format!(
            "duration_s = 2e-6\n[monitor]\ncheck_interval_steps = 1\n\
             [[grain]]\nposition_m = [0.05, 0.05]\nradius_m = {small}\n\
             [[grain]]\nposition_m = [0.01, 0.02]\nradius_m = {big}\n\
             [[grain]]\nposition_m = [{x2}, 0.02]\nradius_m = {big}\n"
        )
    };
    std::fs::write(dir.join("in.toml"), scene(0.19)).unwrap();
    let (code, err) = rootdem(&["simulate", "in.toml", "--out", "in.h5"], &dir);
    assert_eq!(code, 0, "{err}");
    std::fs::write(dir.join("out.toml"), scene(0.21)).unwrap();
    let (code, err) = rootdem(&["simulate", "out.toml", "--out", "out.h5"], &dir);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("grain[1] and grain[2]"), "{err}");
    assert!(!dir.join("out.h5").exists());
}

/// Case 5 found again by hand in session 5: a growth job of 60 grains passed `check`, built its
/// packing and penetration test, then failed at the growth ("start_depth_m must be in [0,
/// 8.4e-3)": the root starts 4 <d> = 11 mm down, below the 8.4 mm where growth stops). The plan
/// estimates the settled height (4.8 % high here) and refuses a start that could not fit even in
/// a box 5 % deeper, naming deposit.grains, before anything is written; an explicit
/// growth.start_depth_m below growth.target_depth_m is refused naming it; 300 grains pass.
#[test]
fn a_growth_that_cannot_start_above_its_stop_is_refused_before_any_work() {
    let dir = tmpdir("shallow");
    let job = |grains: u32, growth: &str| {
        format!(
            "[ensemble]\nseeds = [1]\nprotocols = ['dense']\nbeta = [1.54]\nkb_n_m = [1e-4]\n[deposit]\ngrains = {grains}\n[growth]\n{growth}"
        )
    };
    std::fs::write(dir.join("shallow.toml"), job(60, "")).unwrap();
    let m = refused_naming(&["check", "shallow.toml"], &dir, "deposit.grains = 60");
    assert!(m.contains("use more grains"), "{m}");
    for extra in [None, Some("--allow-cost")] {
        let mut args = vec!["run", "shallow.toml", "--out", "o"];
        args.extend(extra);
        let m = refused_naming(&args, &dir, "deposit.grains");
        assert!(!dir.join("o").exists(), "{m}");
    }
    std::fs::write(
        dir.join("deep.toml"),
        job(300, "target_depth_m = 0.01\nstart_depth_m = 0.012\n"),
    )
    .unwrap();
    refused_naming(
        &["check", "deep.toml"],
        &dir,
        "growth.start_depth_m = 1.2e-2",
    );
    std::fs::write(dir.join("ok.toml"), job(300, "")).unwrap();
    let (code, err) = rootdem(&["check", "ok.toml"], &dir);
    assert_eq!(code, 0, "{err}");
    // A folder whose job an older rootdem accepted still shows its status.
    let old = dir.join("old");
    std::fs::create_dir(&old).unwrap();
    std::fs::copy(dir.join("shallow.toml"), old.join("job.toml")).unwrap();
    let (code, err) = rootdem(&["status", "old"], &dir);
    assert_eq!(code, 0, "{err}");
}
