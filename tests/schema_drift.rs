//! Schema drift (issue 13, item 6): the machine-readable listing in data_schema.md against the
//! files the program writes, both ways: every group, dataset and attribute of a fresh file is
//! listed, and everything listed is in the file. File kinds covered: packing, penetration,
//! growth and aggregate (from a tiny ensemble run), the checkpoints of the three run kinds (the
//! same run interrupted in each stage: every chunk checkpointed, then the result write failing as
//! on a full disk), state (`rootdem simulate`) and study (`rootdem study`).

mod common;

use rootdem::ensemble::exec::run;
use rootdem::ensemble::{Job, Runners};
use rootdem::storage::atomic::fail_writes_to;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The listing: kind -> entries `/g/` (group), `/g/@a` (group attribute), `/g/d` (dataset),
/// `/g/d@a` (dataset attribute other than units and description).
fn listing() -> BTreeMap<String, BTreeSet<String>> {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/data_schema.md")).unwrap();
    let start = text
        .find("## Machine-readable listing")
        .expect("data_schema.md has a machine-readable listing");
    let block = &text[start..];
    let block = &block[block.find("```text\n").unwrap() + 8..];
    let block = &block[..block.find("```").unwrap()];
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut kind = String::new();
    for line in block.lines().filter(|l| !l.trim().is_empty()) {
        if let Some(k) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            kind = k.to_string();
            out.entry(kind.clone()).or_default();
            continue;
        }
        let mut words = line.split_whitespace();
        let group = words.next().unwrap();
        assert!(
            group.ends_with('/'),
            "listing line must start with a group: {line}"
        );
        let set = out.entry(kind.clone()).or_default();
        set.insert(group.to_string());
        for w in words {
            set.insert(format!("{group}{w}"));
        }
    }
    out
}

fn walk_group(g: &hdf5::Group, path: &str, out: &mut BTreeSet<String>) {
    out.insert(path.to_string());
    for a in g.attr_names().unwrap() {
        out.insert(format!("{path}@{a}"));
    }
    for m in g.member_names().unwrap() {
        if let Ok(sub) = g.group(&m) {
            walk_group(&sub, &format!("{path}{m}/"), out);
        } else {
            let d = g.dataset(&m).unwrap();
            out.insert(format!("{path}{m}"));
            for a in d.attr_names().unwrap() {
                if a != "units" && a != "description" {
                    out.insert(format!("{path}{m}@{a}"));
                }
            }
        }
    }
}

fn walk(path: &Path) -> BTreeSet<String> {
    let f = hdf5::File::open(path).unwrap();
    let mut out = BTreeSet::new();
    walk_group(&f, "/", &mut out);
    out
}

const JOB: &str = "[ensemble]\nseeds = [1]\nprotocols = ['dense']\nbeta = [1.54]\nkb_n_m = [1e-3]\n[deposit]\ngrains = 100\n[root]\ngrowth_rate_m_s = 0.05\n[growth]\nmax_length_m = 0.008\n[penetration]\nspeed_m_s = 0.1\n";

const STUDY: &str = "grow_length_m = 0.003\nreference_growth_rate_m_s = 0.05\nreference_dt_safety = 0.1\ndt_safety = [0.2]\ngrowth_rate_m_s = []\nkn_factor = []\ninertia_factor = [10.0]\n[deposit]\ngrains = 150\n";

/// The run folder under `out/runs` whose id starts with `prefix` (`pack-`, `pen-`, `grow-`).
fn run_dir(out: &Path, prefix: &str) -> std::path::PathBuf {
    std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.file_name().unwrap().to_string_lossy().starts_with(prefix))
        .unwrap_or_else(|| panic!("no runs/{prefix}*"))
}

/// Runs JOB into `out`, stopping once in each stage with a checkpoint: copies each stage's
/// checkpoint to `dir/<kind>-checkpoint.h5`, then finishes the job and aggregates it.
fn run_with_checkpoints(dir: &Path, out: &Path) {
    let job = Job::parse(JOB).unwrap();
    let mut o = common::opts(out, 1);
    o.checkpoint_interval_s = Some(0.0);
    for (prefix, result, kind) in [
        ("pack-", "packing.h5", "packing"),
        ("pen-", "penetration.h5", "penetration"),
        ("grow-", "growth.h5", "growth"),
    ] {
        fail_writes_to(&[result]);
        let err = run(&job, JOB, &Runners::builtin(), &o);
        fail_writes_to(&[]);
        assert!(err.is_err(), "the {result} write was meant to fail");
        let ckpt = run_dir(out, prefix).join("checkpoint.h5");
        std::fs::copy(&ckpt, dir.join(format!("{kind}-checkpoint.h5"))).unwrap();
    }
    let summary = run(&job, JOB, &Runners::builtin(), &o).unwrap();
    assert_eq!(summary.failed, 0);
    rootdem::aggregate::aggregate(out).unwrap();
}

fn ok(st: std::process::Output) {
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
}

#[test]
fn files_and_data_schema_listing_agree_both_ways() {
    let bin = env!("CARGO_BIN_EXE_rootdem");
    let dir = common::tmpdir("drift");
    let out = dir.join("out");
    run_with_checkpoints(&dir, &out);
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/jobs/examples/bouncing_disk.toml"
    );
    ok(common::command(bin)
        .args(["simulate", scene, "--out"])
        .arg(dir.join("state.h5"))
        .output()
        .unwrap());
    std::fs::write(dir.join("study.toml"), STUDY).unwrap();
    ok(common::command(bin)
        .arg("study")
        .arg(dir.join("study.toml"))
        .arg("--out")
        .arg(dir.join("study.h5"))
        .output()
        .unwrap());
    let find = |name: &str| -> std::path::PathBuf {
        std::fs::read_dir(out.join("runs"))
            .unwrap()
            .map(|e| e.unwrap().path().join(name))
            .find(|p| p.exists())
            .unwrap_or_else(|| panic!("no runs/*/{name}"))
    };
    let files = [
        ("packing", find("packing.h5")),
        ("penetration", find("penetration.h5")),
        ("growth", find("growth.h5")),
        ("aggregate", out.join("aggregate.h5")),
        ("state", dir.join("state.h5")),
        ("packing-checkpoint", dir.join("packing-checkpoint.h5")),
        (
            "penetration-checkpoint",
            dir.join("penetration-checkpoint.h5"),
        ),
        ("growth-checkpoint", dir.join("growth-checkpoint.h5")),
        ("study", dir.join("study.h5")),
    ];
    let doc = listing();
    let mut problems = Vec::new();
    for (kind, path) in &files {
        let Some(listed) = doc.get(*kind) else {
            problems.push(format!("[{kind}] is not in the listing"));
            continue;
        };
        let found = walk(path);
        for x in found.difference(listed) {
            problems.push(format!("[{kind}] {x}: in the file, not in data_schema.md"));
        }
        for x in listed.difference(&found) {
            problems.push(format!("[{kind}] {x}: in data_schema.md, not in the file"));
        }
    }
    assert!(
        problems.is_empty(),
        "schema drift:\n{}",
        problems.join("\n")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
