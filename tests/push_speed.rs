//! `scripts/push_speed.py` (the default push speed's own error of H, by regression over a
//! sequence of speeds on the same packings) against folders whose H follows a known law:
//! H(v) = H₀ + a v + b v² per packing, so the true error of the default v₀ is a v₀ + b v₀²,
//! and a line through the speeds up to 2 v₀ has the least-squares slope a + b cov(v, v²)/var(v).

mod common;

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
    let mut rows = common::PenetrationRows::default();
    for (c, &(p, b, ..)) in CELLS.iter().enumerate() {
        for s in 1..=SEEDS {
            rows.push(
                format!("pen-s{s}-{p}-b{b}"),
                s,
                p,
                b,
                h(c, s, v),
                0.6 * h(c, s, v),
            );
        }
    }
    rows.write(&f.create_group("penetrations").unwrap());
}

/// The seed spread of H at v₀ in cell c: σ √(82.5/9) from the seed term, the wobble's
/// ± 0.2 a v₀ adding in quadrature over 10 seeds (5 each way) as computed here directly.
fn sd_at_v0(c: usize) -> f64 {
    let hs: Vec<f64> = (1..=SEEDS).map(|s| h(c, s, V0)).collect();
    let m = hs.iter().sum::<f64>() / hs.len() as f64;
    (hs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (hs.len() - 1) as f64).sqrt()
}

/// Least-squares slope of a v + b v² against x(v) over the speeds `vs`.
fn line_slope(a: f64, b: f64, vs: &[f64], x: impl Fn(f64) -> f64) -> f64 {
    let n = vs.len() as f64;
    let xm = vs.iter().map(|&v| x(v)).sum::<f64>() / n;
    let y = |v: f64| a * v + b * v * v;
    let ym = vs.iter().map(|&v| y(v)).sum::<f64>() / n;
    let sxy: f64 = vs.iter().map(|&v| (x(v) - xm) * (y(v) - ym)).sum();
    let sxx: f64 = vs.iter().map(|&v| (x(v) - xm).powi(2)).sum();
    sxy / sxx
}

/// The models of the script's error table.
#[derive(Clone, Copy)]
enum Model {
    /// A line through the speeds up to 2 v₀: ε = slope v₀.
    FirstOrder,
    /// H₀ + c v² over the speeds up to 2 v₀: ε = c v₀².
    PonceletLow,
    /// H₀ + c v² over every speed: ε = c v₀².
    Poncelet,
    /// H₀ + a v + b v² over every speed (exact here): ε = a v₀ + b v₀².
    Quadratic,
}

/// The mean of ε/sd over packings the script should print for `model`.
fn expected(model: Model) -> f64 {
    let mut sum = 0.0;
    for (c, &(.., a, b)) in CELLS.iter().enumerate() {
        for s in 1..=SEEDS {
            let a = a * if s.is_multiple_of(2) { 1.2 } else { 0.8 };
            let eps = match model {
                Model::FirstOrder => line_slope(a, b, &[0.02, 0.04, 0.08], |v| v) * V0,
                Model::PonceletLow => line_slope(a, b, &[0.02, 0.04, 0.08], |v| v * v) * V0 * V0,
                Model::Poncelet => line_slope(a, b, &SPEEDS, |v| v * v) * V0 * V0,
                Model::Quadratic => a * V0 + b * V0 * V0,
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
    args.extend(["--draws".into(), "400".into()]);
    let text = common::script("push_speed.py", &args);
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
    let models = [
        ("first order", Model::FirstOrder),
        ("Poncelet H₀ + c v², v ≤", Model::PonceletLow),
        ("Poncelet H₀ + c v², all", Model::Poncelet),
        ("quadratic", Model::Quadratic),
    ];
    let want: Vec<f64> = models.iter().map(|m| expected(m.1)).collect();
    // The models differ on this law, so each is checked for itself.
    for (i, a) in want.iter().enumerate() {
        for b in &want[i + 1..] {
            assert!((a - b).abs() > 0.01, "{want:?}");
        }
    }
    for kind in ["window", "cap"] {
        for ((name, _), want) in models.iter().zip(&want) {
            let got = eps(kind, name);
            assert!(
                (got - want).abs() < 1.5e-3,
                "{kind} {name}: {got} vs {want}"
            );
        }
    }
    // The paired change of window H from v₀ to 0.32 m/s, % of each cell's mean at v₀.
    let mut change = 0.0;
    for c in 0..CELLS.len() {
        let mean_v0 = (1..=SEEDS).map(|s| h(c, s, V0)).sum::<f64>() / SEEDS as f64;
        for s in 1..=SEEDS {
            change += 100.0 * (h(c, s, 0.32) - h(c, s, V0)) / mean_v0;
        }
    }
    let change = format!("| 0.32 | 40 | {:+.1} ± ", change / 40.0);
    assert!(text.contains(&change), "no `{change}` in\n{text}");
    // The mean H per speed: dense, β 0.86 at 0.32 m/s is level + a v + b v² (seed terms cancel).
    let (_, _, level, _, a, b) = CELLS[0];
    let want = format!("{:.4}", level + a * 0.32 + b * 0.32 * 0.32);
    let row = text
        .lines()
        .find(|l| l.starts_with("| 0.86 | dense |"))
        .unwrap_or_else(|| panic!("no H row in\n{text}"));
    assert!(row.contains(&want), "{row} lacks {want}");
}
