//! `rootdem aggregate DIR --from AGGREGATE`: a job run whole in one folder, and the same job
//! run as two shards in two folders, the second given to the first only as its aggregate.h5
//! (run files lost, or aggregated at another site). The merged aggregate must equal the whole
//! one in every table, bit for bit, except the wall times; a source with other physics is
//! refused before anything is written.

mod common;

use common::{opts, tmpdir};
use rootdem::ensemble::exec::run;
use rootdem::ensemble::plan::{Plan, Shard};
use rootdem::ensemble::{Job, Runners};
use rootdem::pipeline::aggregate_folder_from;
use std::path::{Path, PathBuf};

const JOB: &str = "[ensemble]\nseeds = [1, 2, 3]\nprotocols = ['dense']\nbeta = [1.54]\nkb_n_m = [1e-6, 1e-4]\n[deposit]\ngrains = 200\n[growth]\nmax_length_m = 0.02\ndt_safety = DT\n[root]\ngrowth_rate_m_s = 0.05\n";

fn job_text(dt: f64) -> String {
    JOB.replace("DT", &dt.to_string())
}

/// Runs the job (or one shard of it) into a new folder `name`; aggregates it.
fn ensemble(name: &str, dt: f64, shard: Option<Shard>) -> common::TestDir {
    let text = job_text(dt);
    let job = Job::parse(&text).unwrap();
    let out = tmpdir(name);
    let o = rootdem::ensemble::exec::RunOptions {
        shard,
        ..opts(&out, 2)
    };
    let report = run(&job, &text, &Runners::builtin(), &o).unwrap();
    assert_eq!(report.failed, 0);
    aggregate_folder_from(&out, &[]).unwrap();
    out
}

/// The smallest shard count that splits the three seeds' packings, and a shard holding one of
/// them but not all: the plan's own shard function decides.
fn split_shards() -> (Shard, Shard) {
    let plan = Plan::new(&Job::parse(&job_text(0.1)).unwrap()).unwrap();
    for count in 2..16 {
        let shards: Vec<u32> = plan.tasks.iter().map(|t| t.shard(count)).collect();
        let first = shards[0];
        if let Some(&other) = shards.iter().find(|&&s| s != first) {
            return (
                Shard {
                    index: first,
                    count,
                },
                Shard {
                    index: other,
                    count,
                },
            );
        }
    }
    panic!("no shard count below 16 splits three packings");
}

/// Every dataset of every table group of an aggregate.h5, as bits (strings as bytes), without
/// the wall times (run wall clocks) and `/missing` and `/taken_over` (which say how the runs
/// got there).
fn tables(path: &Path) -> Vec<(String, Vec<u64>)> {
    let f = hdf5::File::open(path).unwrap();
    let mut out = Vec::new();
    for g in f.member_names().unwrap() {
        if ["missing", "taken_over", "plan"].contains(&g.as_str()) {
            continue;
        }
        let grp = f.group(&g).unwrap();
        for d in grp.member_names().unwrap() {
            if d.contains("wall_time") {
                continue;
            }
            let ds = grp.dataset(&d).unwrap();
            let bits: Vec<u64> = match ds.read_raw::<f64>() {
                Ok(v) => v.iter().map(|x| x.to_bits()).collect(),
                Err(_) => match ds.read_raw::<u64>() {
                    Ok(v) => v,
                    Err(_) => rootdem::storage::h5util::read_strings(&grp, &d)
                        .unwrap()
                        .iter()
                        .flat_map(|s| s.bytes().map(u64::from).chain([0]))
                        .collect(),
                },
            };
            out.push((format!("{g}/{d}"), bits));
        }
    }
    out
}

fn column(path: &Path, group: &str, name: &str) -> Vec<String> {
    let f = hdf5::File::open(path).unwrap();
    rootdem::storage::h5util::read_strings(&f.group(group).unwrap(), name).unwrap()
}

/// summary.csv's `shape_parameter_bulk_rad` of every growth, done here or taken over, is the S
/// of its row in aggregate.h5 `/runs` (the report's), to the last bit; other kinds leave it empty.
fn bulk_s_is_the_aggregate_s(dir: &Path) {
    let f = hdf5::File::open(dir.join("aggregate.h5")).unwrap();
    let ids = column(&dir.join("aggregate.h5"), "runs", "id");
    let s: Vec<f64> = (f.dataset("runs/shape_parameter_rad").unwrap())
        .read_raw()
        .unwrap();
    let mut reader = csv::Reader::from_path(dir.join("summary.csv")).unwrap();
    let header = reader.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (id, kind, bulk) = (col("id"), col("kind"), col("shape_parameter_bulk_rad"));
    let mut growths = 0;
    for row in reader.records().map(|r| r.unwrap()) {
        if row[kind] != *"growth" {
            assert!(row[bulk].is_empty(), "{row:?}");
            continue;
        }
        let k = ids.iter().position(|i| *i == row[id]).unwrap();
        let got: f64 = row[bulk].parse().unwrap();
        assert_eq!(got.to_bits(), s[k].to_bits(), "{}", &row[id]);
        growths += 1;
    }
    assert_eq!(growths, ids.len());
}

#[test]
fn a_shard_given_only_as_its_aggregate_completes_the_other_bit_for_bit() {
    let (mine, theirs) = split_shards();
    let whole = ensemble("take-whole", 0.1, None);
    let a = ensemble("take-a", 0.1, Some(mine));
    let b = ensemble("take-b", 0.1, Some(theirs));
    // Only the other shards' aggregates are kept: a source's run files are never read.
    let files = tmpdir("take-files");
    let keep = |d: &Path, name: &str| {
        let f = files.join(format!("{name}.h5"));
        std::fs::copy(d.join("aggregate.h5"), &f).unwrap();
        f
    };
    let b_file = keep(&b, "b");
    drop(b);
    let rest: Vec<PathBuf> = (0..mine.count)
        .filter(|&i| i != mine.index && i != theirs.index)
        .map(|index| {
            let shard = Shard {
                index,
                count: mine.count,
            };
            keep(
                &ensemble(&format!("take-r{index}"), 0.1, Some(shard)),
                &format!("r{index}"),
            )
        })
        .collect();
    let mut from = vec![b_file.clone()];
    from.extend(rest.iter().cloned());
    let lines = aggregate_folder_from(&a, &from).unwrap();
    let merged = a.join("aggregate.h5");
    let whole_tables = tables(&whole.join("aggregate.h5"));
    assert_eq!(tables(&merged).len(), whole_tables.len());
    for ((name, x), (name_w, y)) in tables(&merged).iter().zip(&whole_tables) {
        assert_eq!(name, name_w);
        assert!(x == y, "{name} differs from the whole job's");
    }
    // Every run of the other shards is listed as taken over, with its source; none missing.
    let taken = column(&merged, "taken_over", "id");
    let plan = Plan::new(&Job::parse(&job_text(0.1)).unwrap()).unwrap();
    let others: Vec<&str> = (plan.tasks.iter())
        .filter(|t| t.shard(mine.count) != mine.index)
        .map(|t| t.id.as_str())
        .collect();
    assert_eq!(taken.len(), others.len(), "{taken:?}");
    assert!(others.iter().all(|id| taken.iter().any(|t| t == id)));
    assert!(column(&merged, "missing", "id").is_empty());
    let from_b = b_file.display().to_string();
    assert!(column(&merged, "taken_over", "source").contains(&from_b));
    assert!(
        lines
            .iter()
            .any(|l| l.starts_with(&format!("from {from_b}: "))),
        "{lines:?}"
    );
    // summary.csv says so, naming the source as the run's output.
    let csv = std::fs::read_to_string(a.join("summary.csv")).unwrap();
    let taken_rows: Vec<&str> = csv.lines().filter(|l| l.contains(",taken_over,")).collect();
    assert_eq!(taken_rows.len(), others.len(), "{csv}");
    for folder in [&a, &whole] {
        bulk_s_is_the_aggregate_s(folder);
    }
    // No sidecar for a growth whose files are elsewhere.
    for id in taken.iter().filter(|id| id.starts_with("grow-")) {
        assert!(!a.join("runs").join(id).exists());
    }

    // The whole folder as a source: nothing to take, every run of the shard checked equal.
    let whole_file = whole.join("aggregate.h5");
    let lines = aggregate_folder_from(&a, std::slice::from_ref(&whole_file)).unwrap();
    let mine_runs = plan.tasks.len() - others.len();
    let said = format!(
        "from {}: {} runs taken over, {mine_runs} runs in both found equal to the last bit",
        whole_file.display(),
        others.len()
    );
    assert!(lines.contains(&said), "{lines:?}");
}

#[test]
fn a_source_with_other_physics_is_refused_before_anything_is_written() {
    let (mine, theirs) = split_shards();
    let a = ensemble("take-phys-a", 0.1, Some(mine));
    let b = ensemble("take-phys-b", 0.2, Some(theirs));
    let before = std::fs::read(a.join("aggregate.h5")).unwrap();
    let err = aggregate_folder_from(&a, &[b.join("aggregate.h5")])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("--from") && err.contains("growth.dt_safety"),
        "{err}"
    );
    assert_eq!(std::fs::read(a.join("aggregate.h5")).unwrap(), before);
}
