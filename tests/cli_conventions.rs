//! The command line's conventions (issue 13 item 7), checked on the built binary: global
//! `-q`/`-v`, cost-weighted overall progress in piped logs, ISO-8601 UTC stamps in log.txt,
//! `status` with progress, cost left and `--json`, human durations in `check`, and one `--out`
//! spelling with the old flag names kept as aliases.

mod common;

use common::{BIN, tmpdir};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::Stdio;

/// Two small packings of different seeds (a second or so).
const TINY: &str = "[ensemble]\nseeds = [1, 2]\nprotocols = ['dense']\n[deposit]\ngrains = 40\n";

/// Runs the binary in `cwd`: (exit code, stdout, stderr).
fn rootdem(args: &[&str], cwd: &Path) -> (i32, String, String) {
    let o = common::command(BIN)
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The per-run costs `rootdem check` prints (id → particle-steps), the plan's cost model.
fn check_costs(dir: &Path) -> Vec<(String, f64)> {
    let (code, out, err) = rootdem(&["check", "job.toml"], dir);
    assert_eq!(code, 0, "{err}");
    out.lines()
        .filter(|l| l.contains("particle-steps") && l.starts_with("  "))
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w[0].to_string(), w[2].parse().unwrap())
        })
        .collect()
}

/// A piped run's log gets, after each finished run, the overall count and the share of the
/// estimated cost, which grows to 100 %; `-q` says nothing on stderr; `-v` lists the runs with
/// their cost weights first.
#[test]
fn piped_logs_show_cost_weighted_progress_and_q_v_change_what_is_said() {
    let dir = tmpdir("piped");
    std::fs::write(dir.join("job.toml"), TINY).unwrap();
    let (code, _, err) = rootdem(&["run", "job.toml", "--out", "a"], &dir);
    assert_eq!(code, 0, "{err}");
    let overall: Vec<&str> = err.lines().filter(|l| l.starts_with('[')).collect();
    assert_eq!(
        overall.len(),
        2,
        "one overall line per finished run:\n{err}"
    );
    assert!(overall[0].starts_with("[1/2 runs, "), "{err}");
    assert!(
        overall[1].starts_with("[2/2 runs, 100% of the estimated cost"),
        "{err}"
    );
    assert!(
        overall
            .iter()
            .all(|l| l.contains(" left]") || l.contains("not known yet"))
    );
    // Each overall line follows a run's closing line.
    let lines: Vec<&str> = err.lines().collect();
    for (k, _) in lines.iter().enumerate().filter(|(_, l)| l.starts_with('[')) {
        assert!(lines[k - 1].starts_with("done "), "{err}");
    }

    let (code, out, err) = rootdem(&["-q", "run", "job.toml", "--out", "b"], &dir);
    assert_eq!(code, 0);
    assert!(err.is_empty(), "-q printed on stderr: {err}");
    assert!(out.contains("rootdem run: 2 runs done now"), "{out}");

    let (code, _, err) = rootdem(&["run", "job.toml", "--out", "c", "--verbose"], &dir);
    assert_eq!(code, 0);
    let costs = check_costs(&dir);
    let total: f64 = costs.iter().map(|c| c.1).sum();
    for (id, cost) in &costs {
        let line = err
            .lines()
            .find(|l| l.starts_with(&format!("plan {id} ")))
            .unwrap_or_else(|| panic!("-v lists no plan line for {id}:\n{err}"));
        let share: f64 = line
            .split('(')
            .nth(1)
            .and_then(|s| s.split('%').next())
            .unwrap()
            .parse()
            .unwrap();
        assert!((share - 100.0 * cost / total).abs() < 0.1, "{line}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Days since 1970-01-01 of a civil date, counted year by year and month by month (a
/// different route from the program's closed formula).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let leap = |y: i64| (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let mut days: i64 = (1970..y).map(|y| if leap(y) { 366 } else { 365 }).sum();
    let month = [31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31];
    days += (1..m).map(|k| month[k as usize - 1]).sum::<i64>();
    if m > 2 && leap(y) {
        days += 1;
    }
    days + d - 1
}

/// Every line of a run's log.txt starts with an ISO-8601 UTC stamp
/// (`[YYYY-MM-DDTHH:MM:SS.mmmZ]`) within a minute of the clock.
#[test]
fn run_logs_are_stamped_in_iso_8601_utc() {
    let dir = tmpdir("iso");
    std::fs::write(dir.join("job.toml"), TINY).unwrap();
    let before = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let (code, _, err) = rootdem(&["-q", "run", "job.toml", "--out", "o"], &dir);
    assert_eq!(code, 0, "{err}");
    let mut lines = 0;
    for e in std::fs::read_dir(dir.join("o/runs")).unwrap().flatten() {
        for l in std::fs::read_to_string(e.path().join("log.txt"))
            .unwrap()
            .lines()
        {
            let b = l.as_bytes();
            assert!(b.len() > 26 && b[0] == b'[' && &b[24..26] == b"Z]", "{l}");
            let num = |r: std::ops::Range<usize>| l[r].parse::<i64>().unwrap();
            assert_eq!(
                (b[5], b[8], b[11], b[14], b[17], b[20]),
                (b'-', b'-', b'T', b':', b':', b'.'),
                "{l}"
            );
            let t = days_from_civil(num(1..5), num(6..8), num(9..11)) * 86_400
                + num(12..14) * 3600
                + num(15..17) * 60
                + num(18..20);
            let t = t as f64 + num(21..24) as f64 / 1e3;
            assert!(
                t >= before - 1.0 && t <= before + 60.0,
                "{l}: {t} vs {before}"
            );
            lines += 1;
        }
    }
    assert!(lines >= 4, "{lines} log lines");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run interrupted by SIGINT after it showed progress: `status` shows its progress (strictly
/// between 0 and 100 %, while it runs and after) and the cost left, (1 − progress) × the plan's
/// cost; `--json` says the same as data.
#[test]
fn status_shows_progress_and_cost_left_of_an_interrupted_run() {
    let dir = tmpdir("status");
    // One packing big enough to be interrupted mid-run.
    let job = "[ensemble]\nseeds = [1]\nprotocols = ['dense']\n[deposit]\ngrains = 600\n";
    std::fs::write(dir.join("job.toml"), job).unwrap();
    let mut child = common::command(BIN)
        .args([
            "run",
            "job.toml",
            "--out",
            "o",
            "--checkpoint-interval-s",
            "0",
        ])
        .current_dir(&dir)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    // The first progress line of the run (after "start ...").
    while err.read_line(&mut line).unwrap() > 0 && !line.contains("%") {
        line.clear();
    }
    std::thread::sleep(std::time::Duration::from_millis(1500));
    // While it runs, `status` shows how far it is (saved every checkpoint interval, at least
    // once a second), not 0 %.
    let (code, out, e) = rootdem(&["status", "o", "--json"], &dir);
    assert_eq!(code, 0, "{e}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["runs"][0]["status"], "running", "{out}");
    let running = v["runs"][0]["progress"].as_f64().unwrap();
    assert!(running > 0.0 && running < 1.0, "running progress {running}");
    let st = common::command("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let rest: String = err
        .lines()
        .map_while(|l| l.ok())
        .collect::<Vec<_>>()
        .join("\n");
    assert_eq!(child.wait().unwrap().code(), Some(130), "{rest}");

    let (code, out, e) = rootdem(&["status", "o", "--json"], &dir);
    assert_eq!(code, 0, "{e}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let run = &v["runs"][0];
    assert_eq!(run["status"], "interrupted", "{out}");
    let p = run["progress"].as_f64().unwrap();
    assert!(p > 0.0 && p < 1.0, "progress {p}");
    let cost = check_costs(&dir)[0].1;
    let left = run["remaining_cost"].as_f64().unwrap();
    // check prints the cost to 3 digits.
    assert!(
        (left - (1.0 - p) * cost).abs() <= 0.01 * cost,
        "{left} vs {}",
        (1.0 - p) * cost
    );
    assert_eq!(v["remaining_particle_steps"].as_f64().unwrap(), left);
    assert_eq!(v["counts"]["interrupted"], 1);

    let (code, table, _) = rootdem(&["status", "o"], &dir);
    assert_eq!(code, 0);
    assert!(table.contains(&format!("{:.1}%", 100.0 * p)), "{table}");
    assert!(table.contains("left to do: "), "{table}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `check` states durations as a person would ("0.8 s", "3 min 20 s", "27 h"), never
/// "0.00 h"; the paper's job takes tens of core-hours.
#[test]
fn check_prints_human_durations() {
    let dir = tmpdir("check");
    std::fs::write(dir.join("job.toml"), TINY).unwrap();
    let (code, out, err) = rootdem(&["check", "job.toml"], &dir);
    assert_eq!(code, 0, "{err}");
    let line = out
        .lines()
        .find(|l| l.starts_with("estimated cost"))
        .unwrap();
    assert!(
        !line.contains("0.00 h") && !line.contains("0.0 core-hours"),
        "{line}"
    );
    // The cost (packings only) over the assumed soil-only rate, as seconds with one decimal.
    let total: f64 = check_costs(&dir).iter().map(|c| c.1).sum();
    let rate: f64 = line
        .split(" per core for growths, ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        line.contains(&format!("= {:.1} s of core time", total / rate)),
        "{line}"
    );
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("jobs/paper.toml");
    let (code, out, _) = rootdem(&["check", paper.to_str().unwrap()], &dir);
    assert_eq!(code, 0);
    let line = out
        .lines()
        .find(|l| l.starts_with("estimated cost"))
        .unwrap();
    // Tens of core-hours: stated in hours or days, with the core-hours beside them.
    assert!(
        (line.contains(" h (") || line.contains(" days (")) && line.contains("core-hours)"),
        "{line}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every command that writes takes its output as `--out`, optional everywhere (defaults under
/// out/ or beside the input, an existing file refused without --force: see reliability.rs);
/// renamed flags keep their old spelling (`grow --kb`, `compare --csv`) as hidden aliases;
/// `-q`/`-v` are global.
#[test]
fn out_is_spelled_the_same_everywhere_and_old_spellings_still_parse() {
    let dir = tmpdir("flags");
    for (cmd, required) in [
        ("deposit", false),
        ("simulate", false),
        ("import-lammps", false),
        ("grow", false),
        ("penetrate", false),
        ("movie", false),
        ("run", false),
        ("study", false),
        ("compare", false),
    ] {
        let (code, help, _) = rootdem(&[cmd, "--help"], &dir);
        assert_eq!(code, 0);
        assert!(
            help.lines().any(|l| l.trim_start().starts_with("--out")),
            "{cmd} has no --out:\n{help}"
        );
        let usage = help.lines().find(|l| l.starts_with("Usage:")).unwrap();
        assert_eq!(usage.contains("--out"), required, "{cmd}: {usage}");
        assert!(help.contains("-q, --quiet") && help.contains("-v, --verbose"));
    }
    // The study's default output lies under out/ like every other command's.
    let (_, help, _) = rootdem(&["study", "--help"], &dir);
    assert!(help.contains("out/study"), "{help}");
    // The long forms with units; the old spellings parse (and fail only on the missing file).
    let (_, help, _) = rootdem(&["grow", "--help"], &dir);
    assert!(
        help.contains("--kb-n-m") && !help.contains("--kb <"),
        "{help}"
    );
    let (code, _, err) = rootdem(
        &["grow", "missing.h5", "--kb", "1e-5", "--out", "g.h5"],
        &dir,
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("missing.h5"), "{err}");
    let (code, _, err) = rootdem(&["compare", "x", "y", "--csv", "t.csv"], &dir);
    assert_eq!(code, 2, "{err}");
    assert!(!err.contains("unexpected argument"), "{err}");
    assert!(
        err.contains("A = x") && err.contains("does not exist"),
        "{err}"
    );
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    let (code, _, err) = rootdem(&["compare", "empty", "y"], &dir);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("A = empty") && err.contains("aggregate.h5"),
        "{err}"
    );
    // -q after the command: a deposit says nothing on stderr.
    let (code, _, err) = rootdem(&["deposit", "--grains", "100", "--out", "p.h5", "-q"], &dir);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "{err}");
    assert!(dir.join("p.h5").exists());
    // Without --out: out/deposit.h5 (out/ created), printed; not again without --force.
    let (code, stdout, err) = rootdem(&["deposit", "--grains", "100", "-q"], &dir);
    assert_eq!(code, 0, "{err}");
    assert!(dir.join("out/deposit.h5").exists() && stdout.contains("out/deposit.h5"));
    let (code, _, err) = rootdem(&["deposit", "--grains", "100", "-q"], &dir);
    assert_eq!(code, 2, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A packing stand-in that reports progress in quarters: in the first session seed 1 stops at
/// half way on a storage error (as on a full disk: the run stays resumable and the session
/// stops, as on SIGINT); in the second it goes on from there, and seed 2 runs whole.
struct Halves {
    first_session: bool,
}

impl rootdem::ensemble::TaskRunner for Halves {
    fn run(
        &self,
        task: &rootdem::ensemble::Task,
        ctx: &mut rootdem::ensemble::RunContext,
    ) -> rootdem::Result<rootdem::ensemble::TaskOutcome> {
        use rootdem::ensemble::{TaskKind, TaskOutcome};
        let TaskKind::Packing { seed, .. } = task.kind else {
            unreachable!("packings only")
        };
        let (from, to) = match (self.first_session, seed) {
            (true, _) => (0, 2),
            (false, 1) => (2, 4),
            (false, _) => (0, 4),
        };
        for q in from..=to {
            ctx.report_progress(q as f64 / 4.0, "quarter");
        }
        if to < 4 {
            return Err(rootdem::Error::Storage {
                path: "checkpoint.h5".into(),
                reason: "no space left on device (test)".into(),
            });
        }
        Ok(TaskOutcome::Done {
            outputs: vec![],
            summary: "done".into(),
        })
    }
}

/// Follows a run as the CLI's display does (its `CostProgress`), recording what the scheduler
/// planned and the overall fraction after each finished run.
#[derive(Default)]
struct Recorder {
    planned: Vec<(String, f64)>,
    cost: rootdem::ensemble::observer::CostProgress,
    after_each: Vec<f64>,
}

impl rootdem::ensemble::Observer for Recorder {
    fn begin(&mut self, runs: &[rootdem::ensemble::PlannedRun]) {
        self.planned = runs.iter().map(|r| (r.id.clone(), r.done)).collect();
        self.cost = rootdem::ensemble::observer::CostProgress::new(runs);
    }
    fn progress(&mut self, index: usize, _id: &str, fraction: f64, _msg: &str) {
        self.cost.progress(index, fraction);
    }
    fn finished(&mut self, index: usize, _id: &str, how: rootdem::ensemble::Ended) {
        self.cost.finished(index, how);
        self.after_each.push(self.cost.fraction());
    }
}

/// Issue 13 leftover: a resumed session counted an interrupted run's earlier share as its own
/// work. Of two equal-cost runs, one interrupted at half way, the resumed session's cost is
/// 1.5 runs: finishing the half-done one is 1/3 of it (it said 1/2), the scheduler tells the
/// display the run's recorded progress, and the fresh one ends the session at 100 %.
#[test]
fn a_resumed_session_counts_only_the_remaining_cost() {
    use rootdem::ensemble::{Job, Plan, Runners, run_observed};
    use std::sync::Arc;
    let dir = tmpdir("resumed-cost");
    let job = Job::parse(TINY).unwrap();
    let plan = Plan::new(&job).unwrap();
    assert_eq!(plan.tasks[0].cost, plan.tasks[1].cost, "equal runs");
    let runners = |first_session| Runners {
        packing: Arc::new(Halves { first_session }),
        ..Runners::builtin()
    };
    let o = common::opts(&dir.join("o"), 1);
    let mut first = Recorder::default();
    // One worker: seed 1 runs first, and no other run starts once the session stops.
    let r = run_observed(&job, TINY, &runners(true), &o, &mut first);
    assert!(matches!(r, Err(rootdem::Error::Storage { .. })), "{r:?}");
    // (Another test thread's child between its fork and its exec holds a copy of the folder
    // lock for that instant: `lock_folder` waits it out.)
    let mut again = Recorder::default();
    run_observed(&job, TINY, &runners(false), &o, &mut again).unwrap();
    let ids: Vec<String> = plan.tasks.iter().map(|t| t.id.clone()).collect();
    assert_eq!(
        again.planned,
        vec![(ids[0].clone(), 0.5), (ids[1].clone(), 0.0)]
    );
    assert_eq!(again.after_each.len(), 2);
    assert!(
        (again.after_each[0] - 1.0 / 3.0).abs() < 1e-12,
        "{:?}",
        again.after_each
    );
    assert_eq!(again.after_each[1], 1.0);
    let _ = std::fs::remove_dir_all(&dir);
}
