//! `rootdem run --reuse OLD`: a study that changes only growth settings takes over OLD's
//! packings and penetration tests, and its folder is bitwise the folder the same job makes
//! from scratch; a change of anything a packing or a test computes from (the deposit, the rod's
//! speed, the root's growth rate that an unset speed follows) is run again; damaged files, a
//! run begun in the new folder and growths are never taken; a bad `--reuse` is refused first.

mod common;

use common::{BIN, folder_fingerprint, opts, tmpdir};
use rootdem::ensemble::exec::{RunOptions, run};
use rootdem::ensemble::manifest::{Entry, merged};
use rootdem::ensemble::{Job, Runners};
use std::path::Path;

/// One packing, one penetration test, one short growth (`grains` grains, the root growing at
/// `rate_m_s`).
fn job(rate_m_s: f64, extra_growth: &str, extra_pen: &str, grains: u32) -> String {
    format!(
        r#"
[ensemble]
seeds = [4]
protocols = ["dense"]
beta = [1.54]
kb_n_m = [1e-4]
[deposit]
grains = {grains}
[root]
growth_rate_m_s = {rate_m_s:?}
[growth]
max_length_m = 0.006
{extra_growth}
[penetration]
{extra_pen}
"#
    )
}

/// Runs `text` into `out` (one thread), taking over from `reuse`; returns the report's done
/// count.
fn run_into(text: &str, out: &Path, reuse: &[&Path]) -> usize {
    let job = Job::parse(text).unwrap();
    let o = RunOptions {
        reuse: reuse.iter().map(|p| p.to_path_buf()).collect(),
        ..opts(out, 1)
    };
    run(&job, text, &Runners::builtin(), &o).unwrap().done
}

/// Ids the folder's manifests record as taken over.
fn taken(dir: &Path) -> Vec<String> {
    merged(dir)
        .unwrap()
        .into_values()
        .filter(|e| e.reason.contains("--reuse"))
        .map(|e| e.id)
        .collect()
}

/// The folder's manifest entry of the first run whose id starts with `prefix`.
fn entry(dir: &Path, prefix: &str) -> Entry {
    merged(dir)
        .unwrap()
        .into_values()
        .find(|e| e.id.starts_with(prefix))
        .unwrap()
}

#[test]
fn a_growth_study_takes_over_the_soil_and_equals_a_fresh_run() {
    let base = job(0.05, "", "speed_m_s = 0.1", 100);
    let old = tmpdir("old");
    assert_eq!(run_into(&base, &old, &[]), 3);

    // Only the growth's time step differs: packing and test are taken, the growth runs.
    let study = job(0.05, "dt_safety = 0.05", "speed_m_s = 0.1", 100);
    let new = tmpdir("new");
    assert_eq!(run_into(&study, &new, &[&old]), 1, "only the growth runs");
    let mut got = taken(&new);
    got.sort();
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(
        got[0].starts_with("pack-") && got[1].starts_with("pen-"),
        "{got:?}"
    );
    // The same job from scratch gives the same bits in every run, the growth included.
    let fresh = tmpdir("fresh");
    assert_eq!(run_into(&study, &fresh, &[]), 3);
    assert_eq!(folder_fingerprint(&new), folder_fingerprint(&fresh));
    // A second call has nothing left to take or run.
    assert_eq!(run_into(&study, &new, &[&old]), 0);

    // The rod's speed differs: the packing is taken, the test runs again.
    let faster = tmpdir("faster");
    let text = job(0.05, "", "speed_m_s = 0.2", 100);
    assert_eq!(run_into(&text, &faster, &[&old]), 2);
    assert_eq!(taken(&faster).len(), 1);
    assert!(taken(&faster)[0].starts_with("pack-"));

    // No speed set: the rod follows the root's growth rate. At 0.05 m/s that is not OLD's
    // 0.1 m/s test (run again); at 0.1 m/s it is (taken, only the growth runs).
    let follows = tmpdir("follows");
    assert_eq!(run_into(&job(0.05, "", "", 100), &follows, &[&old]), 2);
    let follows_same = tmpdir("follows-same");
    assert_eq!(run_into(&job(0.1, "", "", 100), &follows_same, &[&old]), 1);

    // An OLD that set no speed either: its rod moved at its root's 0.05 m/s, which a new job
    // at 0.05 m/s and no speed means too (taken), and not the baseline's 0.02 m/s.
    let old_unset = tmpdir("old-unset");
    assert_eq!(run_into(&job(0.05, "", "", 100), &old_unset, &[]), 3);
    let unset_study = tmpdir("unset-study");
    let text = job(0.05, "dt_safety = 0.05", "", 100);
    assert_eq!(run_into(&text, &unset_study, &[&old_unset]), 1);

    // Another deposit: nothing is taken.
    let other = tmpdir("other-deposit");
    assert_eq!(
        run_into(&job(0.05, "", "speed_m_s = 0.1", 110), &other, &[&old]),
        3
    );
    assert!(taken(&other).is_empty());
}

#[test]
fn damaged_or_begun_runs_are_not_taken_and_bad_folders_are_refused() {
    let base = job(0.05, "", "speed_m_s = 0.1", 100);
    let old = tmpdir("d-old");
    assert_eq!(run_into(&base, &old, &[]), 3);
    let study = job(0.05, "dt_safety = 0.05", "speed_m_s = 0.1", 100);

    // A penetration file whose data changed after it was written (its recorded checksum no
    // longer matches) is not taken; the packing still is.
    let pen = old.join(&entry(&old, "pen-").outputs[0]);
    let copy = std::fs::read(&pen).unwrap();
    change_one_value(&pen);
    let damaged = std::fs::read(&pen).unwrap();
    let new = tmpdir("d-new");
    assert_eq!(run_into(&study, &new, &[&old]), 2);
    assert_eq!(taken(&new).len(), 1, "the packing only");
    // OLD's file is left as it was (nothing there is written).
    assert_eq!(std::fs::read(&pen).unwrap(), damaged);
    std::fs::remove_file(&pen).unwrap();
    std::fs::write(&pen, &copy).unwrap();

    // A run begun in the new folder (its folder holds a file) is left to resume, not replaced.
    let begun = tmpdir("d-begun");
    let pack_id = entry(&old, "pack-").id;
    let mark = begun.join("runs").join(&pack_id).join("note.txt");
    std::fs::create_dir_all(mark.parent().unwrap()).unwrap();
    std::fs::write(&mark, "mine").unwrap();
    run_into(&study, &begun, &[&old]);
    assert!(!taken(&begun).iter().any(|id| id == &pack_id));
    assert_eq!(std::fs::read_to_string(&mark).unwrap(), "mine");

    // Bad --reuse folders: one-line errors naming --reuse and the folder, exit code 2, before
    // any work: a folder that is not a run folder, and the output folder itself.
    let job_dir = tmpdir("d-job");
    let job_path = job_dir.join("j.toml");
    std::fs::write(&job_path, &study).unwrap();
    let missing = old.join("no-such-folder");
    let fresh_out = tmpdir("d-bad-out");
    for (reuse, out) in [(&*missing, &*fresh_out), (&*old, &*old)] {
        let before = merged(out).unwrap();
        let o = common::command(BIN)
            .arg("run")
            .arg(&job_path)
            .arg("--out")
            .arg(out)
            .arg("--reuse")
            .arg(reuse)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("--reuse") && err.contains(&*reuse.to_string_lossy()),
            "{err}"
        );
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert_eq!(merged(out).unwrap(), before, "nothing written");
    }
    assert!(!missing.exists());
}

/// Adds 1 to the first element of the first floating-point dataset of the file's first group
/// that has one (the file's recorded checksum stays as written).
fn change_one_value(path: &Path) {
    let f = hdf5::File::open_rw(path).unwrap();
    for g in f.groups().unwrap() {
        for name in g.member_names().unwrap() {
            if let Ok(ds) = g.dataset(&name)
                && let Ok(mut v) = ds.read_raw::<f64>()
                && !v.is_empty()
            {
                v[0] += 1.0;
                ds.write_raw(&v).unwrap();
                return;
            }
        }
    }
    panic!("no f64 dataset in {}", path.display());
}
