//! `scripts/setting_change.py` (what one changed setting does to S, from two folders'
//! summary.csv) against folders built with a known bias: every pair of a cell moves by
//! sd_cell × (δ ± a), so the standardized mean is δ exactly and its 95 % half-width is
//! t(59) a / √59 (60 pairs), whatever the cells' levels and spreads.

mod common;

use std::fmt::Write as _;
use std::path::Path;

const SEEDS: u32 = 10;
const KB: [f64; 3] = [1e-5, 1e-4, 1e-3];
const PROTOCOLS: [&str; 2] = ["dense", "loose"];

/// Student-t 97.5 % quantiles for 59, 29 and 19 degrees of freedom (tables).
const T975_59: f64 = 2.0010;
const T975_29: f64 = 2.0452;
const T975_19: f64 = 2.0930;

/// A summary.csv with the growth rows of 2 protocols × 3 K_b × 10 seeds, S from `s_of`, plus a
/// packing row, a growth row with S = NaN and (if `extra`) a K_b of no other folder.
fn write_summary(dir: &Path, kb_scale: f64, extra: bool, s_of: impl Fn(usize, u32) -> f64) {
    write_protocols(dir, kb_scale, extra, &PROTOCOLS, s_of);
}

/// [`write_summary`] with the growth rows of `protocols` only (cells numbered as in all).
fn write_protocols(
    dir: &Path,
    kb_scale: f64,
    extra: bool,
    protocols: &[&str],
    s_of: impl Fn(usize, u32) -> f64,
) {
    let mut csv = String::from(
        "id,kind,seed,protocol,beta,kb_n_m,status,wall_time_s,packing_fraction,contacts_per_grain,penetration_resistance_n,shape_parameter_rad,theta_count,stop_reason,output\n",
    );
    csv.push_str("pack-s1-dense-0,packing,1,dense,,,done,1.0,0.84,3.9,,,,,runs/p/packing.h5\n");
    for (p, protocol) in PROTOCOLS.iter().enumerate() {
        if !protocols.contains(protocol) {
            continue;
        }
        for (k, kb) in KB.iter().enumerate() {
            let cell = 3 * p + k;
            for seed in 1..=SEEDS {
                let s = s_of(cell, seed);
                let kb = kb * kb_scale;
                writeln!(csv, "g{cell}-{seed},growth,{seed},{protocol},1.54,{kb:e},done,1.0,,,,{s:e},40,target_depth,runs/g/growth.h5").unwrap();
            }
        }
    }
    csv.push_str("gnan,growth,1,dense,1.54,1e-5,done,1.0,,,,NaN,0,emerged,runs/g/growth.h5\n");
    if extra {
        csv.push_str(
            "gx,growth,1,dense,1.54,3e-2,done,1.0,,,,0.1,40,target_depth,runs/g/growth.h5\n",
        );
    }
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("summary.csv"), csv).unwrap();
}

/// The reference folder's S: level 0.5 rad, seed pattern z = seed − 5.5 scaled by σ_c.
fn s_ref(cell: usize, seed: u32) -> f64 {
    0.5 + sigma(cell) * (seed as f64 - 5.5)
}

fn sigma(cell: usize) -> f64 {
    0.01 * (1.0 + cell as f64)
}

/// sd over the 10 seeds of `s_ref` in a cell: σ_c × sd(1..10) = σ_c √(82.5 / 9).
fn sd_ref(cell: usize) -> f64 {
    sigma(cell) * (82.5f64 / 9.0).sqrt()
}

/// Runs the script on REF and NEW = REF + sd_c (δ + a (−1)^seed); returns its S row's fields:
/// (pairs, pooled ΔS, its half-width, standardized ΔS, its half-width, verdict).
fn run_case(name: &str, delta: f64, a: f64) -> (usize, f64, f64, f64, f64, String) {
    let dir = common::tmpdir(name);
    let (r, n) = (dir.join("ref"), dir.join("new"));
    write_summary(&r, 1.0, false, s_ref);
    let sign = |seed: u32| if seed.is_multiple_of(2) { 1.0 } else { -1.0 };
    // K_b off by a relative 1e-12: the script pairs to 1e-9.
    write_summary(&n, 1.0 + 1e-12, true, |c, seed| {
        s_ref(c, seed) + sd_ref(c) * (delta + a * sign(seed))
    });
    let text = common::script("setting_change.py", &[&r, &n]);
    assert!(text.contains("headline numbers left out"), "{text}");
    let row = text
        .lines()
        .find(|l| l.starts_with("| 60 |"))
        .unwrap_or_else(|| panic!("no S row in\n{text}"));
    let f: Vec<&str> = row.split('|').map(str::trim).collect();
    let pm = |s: &str| -> (f64, f64) {
        let s = s.split(" (").next().unwrap();
        let (m, h) = s.split_once(" ± ").unwrap();
        (m.parse().unwrap(), h.parse().unwrap())
    };
    let (pooled, pooled_hw) = pm(f[3]);
    let (std_mean, std_hw) = pm(f[4]);
    (
        f[1].parse().unwrap(),
        pooled,
        pooled_hw,
        std_mean,
        std_hw,
        f[6].to_string(),
    )
}

#[test]
fn setting_change_measures_a_known_bias_in_cell_spreads() {
    let mean_sd: f64 = (0..6).map(sd_ref).sum::<f64>() / 6.0;
    for (name, delta, a, verdict) in [
        ("sc-above", 0.30, 0.05, "a bias above the bar"),
        ("sc-below", 0.02, 0.05, "resolved below the bar"),
        ("sc-open", 0.10, 0.50, "not resolved at the bar"),
    ] {
        let (pairs, pooled, _, std_mean, std_hw, v) = run_case(name, delta, a);
        assert_eq!(
            pairs, 60,
            "{name}: the NaN row and the lone K_b pair with nothing"
        );
        // The ± a part cancels within each cell (5 seeds each way): the pooled mean is δ ⟨sd⟩.
        assert!((pooled - delta * mean_sd).abs() < 6e-5, "{name}: {pooled}");
        assert!((std_mean - delta).abs() < 6e-4, "{name}: {std_mean}");
        // sd of δ ± a over 60 pairs is a √(60/59); the half-width t(59) a / √59.
        let hw = T975_59 * a / 59f64.sqrt();
        assert!(
            (std_hw - hw).abs() < 6e-4 + 1e-3 * hw,
            "{name}: {std_hw} vs {hw}"
        );
        assert_eq!(v, verdict, "{name}");
    }
}

/// The rows of the subset table: name → (pairs, mean, lower, upper, within ½ SE, within 1 SE).
fn subset_rows(
    text: &str,
) -> std::collections::HashMap<String, (usize, f64, f64, f64, String, String)> {
    let start = text.find("| pairs of |").expect("subset table");
    text[start..]
        .lines()
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let f: Vec<&str> = l.split('|').map(str::trim).collect();
            let (m, ci) = f[3].split_once(" [").unwrap();
            let (lo, hi) = ci.trim_end_matches(']').split_once(", ").unwrap();
            let num = |x: &str| x.parse::<f64>().unwrap();
            let row = (
                f[2].parse().unwrap(),
                num(m),
                num(lo),
                num(hi),
                f[4].into(),
                f[5].into(),
            );
            (f[1].to_string(), row)
        })
        .collect()
}

/// A bias of δ_dense = 0.05 and δ_loose = 0.25 cell sd (± a = 0.05 by seed): each protocol's
/// row has its δ with half-width t(29) a / √29, the whole set (δ_d + δ_l)/2 with half-width
/// t(59) √((a² + (δ_l − δ_d)²/4) / 59); the one β and each K_b third hold both protocols, so they
/// equal the whole set. The verdicts follow: dense inside ½ SE; loose outside it but inside 1 SE;
/// all inside ½ SE as an estimate only. The reference split by protocol into two folders joined
/// by "+" gives the same table.
#[test]
fn setting_change_breaks_a_bias_down_by_subset_and_pools_a_reference_in_pieces() {
    let (dd, dl, a) = (0.05, 0.25, 0.05);
    let dir = common::tmpdir("sc-subsets");
    let (r, n) = (dir.join("ref"), dir.join("new"));
    write_summary(&r, 1.0, false, s_ref);
    let (rd, rl) = (dir.join("ref-dense"), dir.join("ref-loose"));
    write_protocols(&rd, 1.0, false, &["dense"], s_ref);
    write_protocols(&rl, 1.0, false, &["loose"], s_ref);
    let sign = |seed: u32| if seed.is_multiple_of(2) { 1.0 } else { -1.0 };
    // Cells 0-2 are dense, 3-5 loose (write_protocols' numbering).
    write_summary(&n, 1.0, false, |c, seed| {
        let d = if c < 3 { dd } else { dl };
        s_ref(c, seed) + sd_ref(c) * (d + a * sign(seed))
    });
    let whole = common::script("setting_change.py", &[&r, &n]);
    let pieces = format!("{}+{}", rd.display(), rl.display());
    let split = common::script("setting_change.py", &[pieces.as_str(), n.to_str().unwrap()]);
    assert!(split.contains("a reference in pieces"), "{split}");
    let (rows, split_rows) = (subset_rows(&whole), subset_rows(&split));
    assert_eq!(
        rows, split_rows,
        "a reference in pieces pools to the same pairs"
    );
    let check = |name: &str, pairs: usize, mean: f64, hw: f64, half: &str, one: &str| {
        let (p, m, lo, hi, h, o) = rows
            .get(name)
            .unwrap_or_else(|| panic!("no {name} in\n{whole}"));
        assert_eq!(*p, pairs, "{name}");
        assert!((m - mean).abs() < 6e-4, "{name}: {m} vs {mean}");
        let got = 0.5 * (hi - lo);
        assert!(
            (got - hw).abs() < 1.5e-3 + 1e-3 * hw,
            "{name}: half-width {got} vs {hw}"
        );
        assert_eq!((h.as_str(), o.as_str()), (half, one), "{name}");
    };
    check("dense", 30, dd, T975_29 * a / 29f64.sqrt(), "yes", "yes");
    check("loose", 30, dl, T975_29 * a / 29f64.sqrt(), "no", "yes");
    let all_hw = T975_59 * ((a * a + 0.25 * (dl - dd) * (dl - dd)) / 59.0).sqrt();
    let mid = 0.5 * (dd + dl);
    check("all", 60, mid, all_hw, "estimate only", "yes");
    check("β = 1.54", 60, mid, all_hw, "estimate only", "yes");
    for third in [
        "soft K_b 1e-05 … 1e-05",
        "middle K_b 0.0001 … 0.0001",
        "stiff K_b 0.001 … 0.001",
    ] {
        let name = format!("β = 1.54, {third} N m");
        let hw = T975_19 * ((a * a + 0.25 * (dl - dd) * (dl - dd)) / 19.0).sqrt();
        check(&name, 20, mid, hw, "estimate only", "yes");
    }
}

/// A summary.csv of session 25 on: the script reads each growth's bulk S (the report's) from
/// `shape_parameter_bulk_rad`, not the file's whole-line S beside it, and counts a run taken over
/// from another aggregate as done. Rewritten so (file S scrambled row by row, one row taken
/// over), the folders give the table the old layout gave.
#[test]
fn setting_change_reads_the_bulk_s_and_taken_over_runs() {
    let dir = common::tmpdir("sc-bulk");
    let (r, n) = (dir.join("ref"), dir.join("new"));
    write_summary(&r, 1.0, false, s_ref);
    write_summary(&n, 1.0, false, |c, seed| s_ref(c, seed) + 0.3 * sd_ref(c));
    let before = common::script("setting_change.py", &[&r, &n]);
    for folder in [&r, &n] {
        let path = folder.join("summary.csv");
        let text = std::fs::read_to_string(&path).unwrap();
        let mut out = String::new();
        for (i, line) in text.lines().enumerate() {
            let mut f: Vec<String> = line.split(',').map(String::from).collect();
            let file_s = match f[11].parse::<f64>() {
                Ok(s) if i > 0 => (3.0 * s + 0.01 * i as f64).to_string(),
                _ => f[11].clone(),
            };
            let bulk = if i == 0 {
                "shape_parameter_bulk_rad".into()
            } else {
                f[11].clone()
            };
            f[11] = file_s;
            f.insert(12, bulk);
            if i == 5 {
                f[6] = "taken_over".into();
            }
            writeln!(out, "{}", f.join(",")).unwrap();
        }
        std::fs::write(&path, out).unwrap();
    }
    let after = common::script("setting_change.py", &[&r, &n]);
    assert_eq!(after, before);
}
