//! `scripts/h_separation.py` (the protocols' H over the seeds of several aggregate.h5 files) and
//! `scripts/h_change.py` (one setting's change of H, paired run by run) against files whose H is
//! built so that the answers are known by hand. For the separation: per seed, dense − loose
//! = Δ ± e (the sign alternating with the seed, so the mean over 10 seeds is Δ and the sample sd
//! e √(10/9)); the seed's own term cancels in the pairs. The 95 % half-width is then
//! t(9) e √(10/9) / √10 = t(9) e / 3, with t(9) = 2.2622 from the Student-t table.

mod common;

use rootdem::storage::h5util::{dataset_f64, dataset_str};
use std::path::Path;

const SEEDS: u32 = 10;
/// Student-t 0.975 quantile for 9 degrees of freedom (tables).
const T9: f64 = 2.2622;
const E: f64 = 0.002;
const MEAN_D: f64 = 2.8e-3;
/// (β, Δ of the window H dense − loose in N): at 0.86 inside the half-width, at 1.54 far out.
const CELLS: [(f64, f64); 2] = [(0.86, 0.001), (1.54, 0.01)];

/// Window H of one test, N; the cap force is half of it.
fn window_h(beta_cell: usize, protocol: &str, seed: u32) -> f64 {
    let (_, delta) = CELLS[beta_cell];
    let base = 0.05 + 0.02 * beta_cell as f64 + 0.004 * (seed as f64 - 5.5);
    let e = if seed.is_multiple_of(2) { E } else { -E };
    if protocol == "dense" {
        base + delta + e
    } else {
        base
    }
}

/// An aggregate.h5 with /packings and /penetrations of `seeds`; `tamper` adds 1e-9 N to the
/// dense β 0.86 window H of that seed.
fn write(path: &Path, seeds: std::ops::RangeInclusive<u32>, tamper: Option<u32>) {
    write_scaled(path, seeds, tamper, |_| (1.0, 0.0));
}

/// [`write`] with every H of seed s multiplied by `change(s).0` and every Φ raised by
/// `change(s).1`.
fn write_scaled(
    path: &Path,
    seeds: std::ops::RangeInclusive<u32>,
    tamper: Option<u32>,
    change: impl Fn(u32) -> (f64, f64),
) {
    let f = hdf5::File::create(path).unwrap();
    let (mut pid, mut pseed, mut pprot, mut phi) = (vec![], vec![], vec![], vec![]);
    let mut pens = common::PenetrationRows::default();
    for s in seeds {
        for p in ["dense", "loose"] {
            pid.push(format!("pack-s{s}-{p}"));
            pseed.push(s as f64);
            pprot.push(p.to_string());
            let (scale, dphi) = change(s);
            phi.push(if p == "dense" { 0.845 } else { 0.806 } + dphi);
            for (c, &(b, _)) in CELLS.iter().enumerate() {
                let mut h = scale * window_h(c, p, s);
                if tamper == Some(s) && p == "dense" && c == 0 {
                    h += 1e-9;
                }
                pens.push(format!("pen-s{s}-{p}-b{b}"), s, p, b, h, 0.5 * h);
            }
        }
    }
    let g = f.create_group("packings").unwrap();
    dataset_str(&g, "id", &pid, "run id").unwrap();
    dataset_f64(&g, "seed", &pseed, "1", "seed").unwrap();
    dataset_str(&g, "protocol", &pprot, "protocol").unwrap();
    dataset_f64(&g, "packing_fraction", &phi, "1", "Φ").unwrap();
    let g = f.create_group("penetrations").unwrap();
    pens.write(&g);
    let n = pens.id.len();
    dataset_f64(
        &g,
        "force_depth_slope_n_per_m",
        &vec![f64::NAN; n],
        "N/m",
        "slope",
    )
    .unwrap();
    dataset_f64(&g, "mean_diameter_m", &vec![MEAN_D; n], "m", "⟨d⟩").unwrap();
}

/// The numbers of the first table row that starts with `prefix` and contains `mark` (4
/// significant digits as printed).
fn row(out: &str, prefix: &str, mark: &str) -> (Vec<f64>, String) {
    let line = out
        .lines()
        .find(|l| l.starts_with(prefix) && l.contains(mark))
        .unwrap_or_else(|| panic!("no row {prefix} … {mark} in\n{out}"));
    let nums = line
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
        .filter_map(|t| t.parse::<f64>().ok())
        .collect();
    (nums, line.to_string())
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-3 * b.abs()
}

#[test]
fn merged_files_give_the_paired_separation_and_the_kb_coverage_known_by_hand() {
    let dir = common::tmpdir("h_separation");
    let (a, b) = (dir.join("a.h5"), dir.join("b.h5"));
    // Seed 5 in both files, identical: a merge takes it once.
    write(&a, 1..=5, None);
    write(&b, 5..=SEEDS, None);
    let out = common::script(
        "h_separation.py",
        &[
            "--kb",
            "1e-6",
            "1e-2",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
        ],
    );
    let half = T9 * E / 3.0;
    for (c, &(beta, delta)) in CELLS.iter().enumerate() {
        let (nums, line) = row(&out, &format!("| {beta} | dense − loose | 10 |"), "[");
        // β, 10, then window mean, lo, hi, cap mean, lo, hi ("−" of "dense − loose" is not ASCII).
        let want = [
            delta,
            delta - half,
            delta + half,
            delta / 2.0,
            (delta - half) / 2.0,
            (delta + half) / 2.0,
        ];
        for (k, w) in want.iter().enumerate() {
            assert!(close(nums[2 + k], *w), "{line}: value {k} should be {w}");
        }
        let sep = if delta > half { "yes" } else { "no" };
        assert_eq!(line.matches(&format!("| {sep} |")).count(), 2, "{line}");
        // Coverage: K_b = 1e-6 … 1e-2 over the mean cap H⟨d⟩, and over the smallest … largest
        // (the span every test covers).
        for p in ["dense", "loose"] {
            let hd: Vec<f64> = (1..=SEEDS)
                .map(|s| 0.5 * window_h(c, p, s) * MEAN_D)
                .collect();
            let (lo, hi) = hd
                .iter()
                .fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
            let mean = hd.iter().sum::<f64>() / hd.len() as f64;
            // The coverage table's row (the H table's row of the cell has no "…").
            let (nums, line) = row(&out, &format!("| {beta} | {p} | 10 |"), "…");
            let want = [mean, lo, hi, 1e-6 / mean, 1e-2 / mean, 1e-6 / lo, 1e-2 / hi];
            assert_eq!(nums.len(), 2 + want.len(), "{line}");
            for (k, w) in want.iter().enumerate() {
                assert!(close(nums[2 + k], *w), "{line}: value {k} should be {w}");
            }
        }
    }
}

#[test]
fn a_run_that_differs_between_files_or_a_bad_range_stops_the_script() {
    let dir = common::tmpdir("h_separation_bad");
    let (a, b) = (dir.join("a.h5"), dir.join("b.h5"));
    write(&a, 1..=5, None);
    write(&b, 5..=SEEDS, Some(5));
    let (ok, _, err) = common::script_status(
        "h_separation.py",
        &[a.to_str().unwrap(), b.to_str().unwrap()],
    );
    assert!(
        !ok && err.contains("pen-s5-dense-b0.86") && err.contains("differs"),
        "{err}"
    );
    let (ok, _, err) = common::script_status(
        "h_separation.py",
        &["--kb", "1e-2", "1e-6", a.to_str().unwrap()],
    );
    assert!(
        !ok && err.contains("--kb") && err.lines().count() == 1,
        "{err}"
    );
}

/// NEW = OLD × (1.05 ± 0.01), the sign alternating with the seed, Φ + 0.001: over the 40 paired
/// tests the change is +5 % with sd 1 % × √(40/39), so the 95 % half-width is t(39) × 1 % / √39
/// (t(39) = 2.0227 from the table); Φ moves by exactly +0.001.
#[test]
fn h_change_gives_the_paired_relative_change_known_by_hand() {
    let dir = common::tmpdir("h_change");
    let (old, new) = (dir.join("old.h5"), dir.join("new.h5"));
    write(&old, 1..=SEEDS, None);
    let wobble = |s: u32| if s.is_multiple_of(2) { 0.01 } else { -0.01 };
    write_scaled(&new, 1..=SEEDS, None, |s| (1.05 + wobble(s), 0.001));
    let out = common::script(
        "h_change.py",
        &[old.to_str().unwrap(), new.to_str().unwrap()],
    );
    let half = 2.0227 * 1.0 / 39f64.sqrt();
    for name in ["| window H (%) | 40 |", "| cap force (%) | 40 |"] {
        let (nums, line) = row(&out, name, "[");
        let n = nums.len();
        for (got, want) in nums[n - 3..].iter().zip([5.0, 5.0 - half, 5.0 + half]) {
            assert!(close(*got, want), "{line}: {got} should be {want}");
        }
    }
    let (nums, line) = row(&out, "| Φ | 20 |", "[");
    assert!(
        nums[nums.len() - 3..].iter().all(|x| close(*x, 0.001)),
        "{line}"
    );
    // Per β: 20 pairs each, the same mean.
    let (nums, line) = row(&out, "| window H (%), β = 1.54 | 20 |", "[");
    assert!(close(nums[nums.len() - 3], 5.0), "{line}");
}
