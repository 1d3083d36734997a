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

/// Student-t 97.5 % quantile for 59 degrees of freedom (tables: 2.0010).
const T975_59: f64 = 2.0010;

/// A summary.csv with the growth rows of 2 protocols × 3 K_b × 10 seeds, S from `s_of`, plus a
/// packing row, a growth row with S = NaN and (if `extra`) a K_b of no other folder.
fn write_summary(dir: &Path, kb_scale: f64, extra: bool, s_of: impl Fn(usize, u32) -> f64) {
    let mut csv = String::from(
        "id,kind,seed,protocol,beta,kb_n_m,status,wall_time_s,packing_fraction,contacts_per_grain,penetration_resistance_n,shape_parameter_rad,theta_count,stop_reason,output\n",
    );
    csv.push_str("pack-s1-dense-0,packing,1,dense,,,done,1.0,0.84,3.9,,,,,runs/p/packing.h5\n");
    for (p, protocol) in PROTOCOLS.iter().enumerate() {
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
