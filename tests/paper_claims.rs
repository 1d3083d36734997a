//! A scaled-down paper-quick (issue 14 item 6): one small ensemble through the whole pipeline,
//! checked against the qualitative claims any honest run of the model must show (Fakih et al.
//! 2017, Figs. 4-5), not against numbers this program printed:
//! - S decreases with K_b over the tortuous range (K_b below K_b* ≈ H⟨d⟩);
//! - roots well above K_b* are straight: S below the report's straight bound;
//! - P(θ) is peaked at zero and widens as K_b falls.
//!
//! 3 seeds × dense × β = 1.54 × K_b = 1e-5, 1e-4, 1e-2 N m on 300 grains: about a minute on
//! two cores.

mod common;

use common::{rootdem, tmpdir};
use rootdem::aggregate::headline::S_STRAIGHT_RAD;
use std::f64::consts::PI;

const JOB: &str = r#"
[ensemble]
seeds = { start = 1, count = 3 }
protocols = ["dense"]
beta = [1.54]
kb_n_m = [1e-5, 1e-4, 1e-2]

[deposit]
grains = 300

[root]
growth_rate_m_s = 0.04

[growth]
dt_safety = 0.1   # half the steps of the growth default 0.05; the claims are qualitative

[penetration]

[run]
checkpoint_interval_s = 0
threads = 0
"#;

struct Cell {
    kb_n_m: f64,
    s_rad: f64,
    kb_over_h_d: f64,
    /// Pooled θ counts in the 36 bins over [−π, π].
    counts: Vec<u64>,
}

fn read_cells(path: &std::path::Path) -> Vec<Cell> {
    let f = hdf5::File::open(path).unwrap();
    let col = |g: &str, n: &str| -> Vec<f64> {
        f.dataset(&format!("{g}/{n}")).unwrap().read_raw().unwrap()
    };
    let kb = col("cells", "kb_n_m");
    let s = col("cells", "shape_parameter_rad");
    let x = col("cells", "kb_over_h_d");
    let cell: Vec<u64> = f.dataset("p_theta/cell").unwrap().read_raw().unwrap();
    let count: Vec<u64> = f.dataset("p_theta/count").unwrap().read_raw().unwrap();
    let mut cells: Vec<Cell> = (0..kb.len())
        .map(|i| Cell {
            kb_n_m: kb[i],
            s_rad: s[i],
            kb_over_h_d: x[i],
            counts: cell
                .iter()
                .zip(&count)
                .filter(|(c, _)| **c as usize == i)
                .map(|(_, n)| *n)
                .collect(),
        })
        .collect();
    cells.sort_by(|a, b| a.kb_n_m.total_cmp(&b.kb_n_m));
    cells
}

/// (θ density in |θ| < π/18, the two bins beside zero; mean θ density over π/18 < |θ| < π),
/// 1/rad, and the share of θ outside |θ| < π/18.
fn peak(counts: &[u64]) -> (f64, f64, f64) {
    let n: u64 = counts.iter().sum();
    let width = 2.0 * PI / counts.len() as f64;
    let centre = (counts[counts.len() / 2 - 1] + counts[counts.len() / 2]) as f64;
    let rest = n as f64 - centre;
    let centre_density = centre / n as f64 / (2.0 * width);
    let rest_density = rest / n as f64 / (2.0 * PI - 2.0 * width);
    (centre_density, rest_density, rest / n as f64)
}

#[test]
fn a_small_ensemble_shows_the_papers_qualitative_claims() {
    let dir = tmpdir("paper-claims");
    std::fs::write(dir.join("job.toml"), JOB).unwrap();
    let (code, err) = rootdem(&["-q", "run", "job.toml", "--out", "out"], &dir);
    assert_eq!(code, 0, "{err}");
    let cells = read_cells(&dir.join("out/aggregate.h5"));
    assert_eq!(cells.len(), 3);
    let (soft, mid, stiff) = (&cells[0], &cells[1], &cells[2]);
    for c in &cells {
        let n: u64 = c.counts.iter().sum();
        assert!(n >= 10, "K_b = {}: only {n} θ", c.kb_n_m);
    }
    // The range: the soft and middle roots below or near K_b*, the stiff one far above.
    assert!(
        soft.kb_over_h_d < 1.0,
        "soft K_b/(H<d>) = {}",
        soft.kb_over_h_d
    );
    assert!(
        stiff.kb_over_h_d > 10.0,
        "stiff K_b/(H<d>) = {}",
        stiff.kb_over_h_d
    );
    // S decreases with K_b; the stiff root is straight.
    assert!(
        soft.s_rad > mid.s_rad && mid.s_rad > stiff.s_rad,
        "S = {} {} {}",
        soft.s_rad,
        mid.s_rad,
        stiff.s_rad
    );
    assert!(stiff.s_rad < S_STRAIGHT_RAD, "stiff S = {}", stiff.s_rad);
    // P(θ) peaked at zero: the density beside zero at least twice the mean density elsewhere.
    let p: Vec<(f64, f64, f64)> = cells.iter().map(|c| peak(&c.counts)).collect();
    for (c, (centre, rest, _)) in cells.iter().zip(&p) {
        assert!(
            *centre > 2.0 * rest,
            "K_b = {}: density {centre} beside zero, {rest} elsewhere",
            c.kb_n_m
        );
    }
    // ... and widening as K_b falls: more θ away from zero for softer roots.
    assert!(
        p[0].2 > p[1].2 && p[1].2 >= p[2].2,
        "shares away from zero {:?}",
        p.iter().map(|x| x.2).collect::<Vec<_>>()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
