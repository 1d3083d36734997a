//! `scripts/push_speed.py` (the default push speed's own error of H, by regression over a
//! sequence of speeds on the same packings) against folders whose H follows a known law:
//! H(v) = H₀ + a v + b v² per packing, so the true error of the default v₀ is a v₀ + b v₀²,
//! and a line through the speeds up to 2 v₀ has the least-squares slope a + b cov(v, v²)/var(v).

mod common;

use rootdem::storage::h5util::{dataset_f64, dataset_str};
use std::path::Path;

const SEEDS: u32 = 10;
const SPEEDS: [f64; 5] = [0.02, 0.04, 0.08, 0.16, 0.32];
const V0: f64 = 0.04;
/// Cells (protocol, β) with their level (N), seed spread scale σ (N), a (N s/m), b (N s²/m²).
const CELLS: [(&str, f64, f64, f64, f64, f64); 4] = [
    ("dense", 0.86, 0.050, 0.004, 0.02, 0.3),
    ("dense", 1.54, 0.065, 0.005, 0.03, 0.2),
    ("loose", 0.86, 0.036, 0.003, 0.01, 0.4),
    ("loose", 1.54, 0.047, 0.004, 0.02, 0.1),
];

/// H of a packing at speed v: level + σ (seed − 5.5) + a (1 ± 0.2) v + b v², the ± alternating
/// with the seed so that each cell's mean slope is a. The cap force is 0.6 × the window H.
fn h(cell: usize, seed: u32, v: f64) -> f64 {
    let (_, _, level, sigma, a, b) = CELLS[cell];
    let wobble = if seed.is_multiple_of(2) { 1.2 } else { 0.8 };
    level + sigma * (seed as f64 - 5.5) + a * wobble * v + b * v * v
}

/// A folder with aggregate.h5 /penetrations for every packing at speed `v`.
fn write_folder(dir: &Path, v: f64) {
    std::fs::create_dir_all(dir).unwrap();
    let f = hdf5::File::create(dir.join("aggregate.h5")).unwrap();
    let g = f.create_group("penetrations").unwrap();
    let (mut id, mut seed, mut prot, mut beta, mut win, mut cap) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for (c, &(p, b, ..)) in CELLS.iter().enumerate() {
        for s in 1..=SEEDS {
            id.push(format!("pen-s{s}-{p}-b{b}"));
            seed.push(s as f64);
            prot.push(p.to_string());
            beta.push(b);
            win.push(h(c, s, v));
            cap.push(0.6 * h(c, s, v));
        }
    }
    dataset_str(&g, "id", &id, "run id").unwrap();
    dataset_f64(&g, "seed", &seed, "1", "seed").unwrap();
    dataset_str(&g, "protocol", &prot, "protocol").unwrap();
    dataset_f64(&g, "beta", &beta, "1", "β").unwrap();
    dataset_f64(&g, "penetration_resistance_n", &win, "N", "window H").unwrap();
    dataset_f64(&g, "penetration_resistance_cap_n", &cap, "N", "cap H").unwrap();
}

/// The seed spread of H at v₀ in cell c: σ √(82.5/9) from the seed term, the wobble's
/// ± 0.2 a v₀ adding in quadrature over 10 seeds (5 each way) as computed here directly.
fn sd_at_v0(c: usize) -> f64 {
    let hs: Vec<f64> = (1..=SEEDS).map(|s| h(c, s, V0)).collect();
    let m = hs.iter().sum::<f64>() / hs.len() as f64;
    (hs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (hs.len() - 1) as f64).sqrt()
}

/// Least-squares slope of a v + b v² against v over `vs`.
fn line_slope(a: f64, b: f64, vs: &[f64]) -> f64 {
    let n = vs.len() as f64;
    let vm = vs.iter().sum::<f64>() / n;
    let y = |v: f64| a * v + b * v * v;
    let ym = vs.iter().map(|&v| y(v)).sum::<f64>() / n;
    let sxy: f64 = vs.iter().map(|&v| (v - vm) * (y(v) - ym)).sum();
    let sxx: f64 = vs.iter().map(|&v| (v - vm).powi(2)).sum();
    sxy / sxx
}

/// The mean of ε/sd over packings the script should print, per model.
fn expected(first_order: bool) -> f64 {
    let mut sum = 0.0;
    for (c, &(.., a, b)) in CELLS.iter().enumerate() {
        for s in 1..=SEEDS {
            let a = a * if s.is_multiple_of(2) { 1.2 } else { 0.8 };
            let eps = if first_order {
                line_slope(a, b, &[0.02, 0.04, 0.08]) * V0
            } else {
                a * V0 + b * V0 * V0
            };
            sum += eps / sd_at_v0(c);
        }
    }
    sum / (CELLS.len() as f64 * SEEDS as f64)
}

#[test]
fn push_speed_recovers_a_known_speed_law() {
    let dir = common::tmpdir("push-speed-law");
    let mut args: Vec<String> = Vec::new();
    for v in SPEEDS {
        let d = dir.join(format!("v{v}"));
        write_folder(&d, v);
        args.push(format!("{v}={}", d.display()));
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/push_speed.py");
    let out = common::command("python3")
        .arg(script)
        .args(&args)
        .args(["--draws", "400"])
        .output()
        .expect("python3");
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "push_speed.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let eps = |kind: &str, model: &str| -> f64 {
        let row = text
            .lines()
            .find(|l| l.starts_with(&format!("| {kind} | {model}")))
            .unwrap_or_else(|| panic!("no {kind} {model} row in\n{text}"));
        let f: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(f[4], "40", "packings: {row}");
        assert_eq!(f[5], "10", "seeds: {row}");
        f[6].split(' ').next().unwrap().parse().unwrap()
    };
    let (first, quad) = (expected(true), expected(false));
    // The first-order line misses the curvature: the two differ, so each is checked for itself.
    assert!((first - quad).abs() > 0.05, "{first} vs {quad}");
    for kind in ["window", "cap"] {
        let got = eps(kind, "first order");
        assert!(
            (got - first).abs() < 1.5e-3,
            "{kind} first order: {got} vs {first}"
        );
        let got = eps(kind, "quadratic");
        assert!(
            (got - quad).abs() < 1.5e-3,
            "{kind} quadratic: {got} vs {quad}"
        );
    }
    // The mean H per speed: dense, β 0.86 at 0.32 m/s is level + a v + b v² (seed terms cancel).
    let (_, _, level, _, a, b) = CELLS[0];
    let want = format!("{:.4}", level + a * 0.32 + b * 0.32 * 0.32);
    let row = text
        .lines()
        .find(|l| l.starts_with("| 0.86 | dense |"))
        .unwrap_or_else(|| panic!("no H row in\n{text}"));
    assert!(row.contains(&want), "{row} lacks {want}");
}
