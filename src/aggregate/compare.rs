//! `rootdem compare A B`: two ensembles that differ in one setting (λ, v_g, dt_safety, …) and
//! share everything else, judged run against run. Each is read by [`load`]: its run folder or
//! its aggregate.h5 alone, which give the same comparison.
//!
//! Root paths are chaotic: any perturbation sends a tip round the other side of a grain after a
//! few ⟨d⟩, so |S_A − S_B| of one packing measures that sensitivity, not a bias. What a setting
//! may not change is the *distribution* of S. The runs of A and B on the same packing (seed,
//! protocol, β, K_b) are paired; per cell (β, protocol, K_b) and pooled over cells this reports
//! the mean paired difference ΔS = S_B − S_A with its standard error, its 95 % Student-t interval
//! and the two-sided p-value of the exact sign-flip permutation test
//! ([`crate::analysis::stats::sign_flip_p_value`]); the statistical error it is judged against is
//! the standard error of a cell's mean S over its seeds (sd(S_A)/√n). The two settings "agree"
//! in a cell when the interval of ΔS contains 0. Also per cell: the root's share of the kinetic
//! energy, Σ_t KE_root / Σ_t (KE_root + KE_grains) over the growth file's `/energy` samples
//! (a ratio of time sums, so quiet instants do not dominate), and the mean wall time per run.

use super::read_back::load;
use super::study::CELL_SEEDS;
use super::study::t_half_width;
use super::{Collected, GrowthRun, LEVEL};
use crate::analysis::stats::{mean_std_err, sign_flip_p_value};
use crate::error::{Error, Result};
use std::path::Path;

/// Paired values of A and B: the mean difference B − A with its interval and test.
#[derive(Clone, Debug)]
pub struct Paired {
    pub pairs: usize,
    pub a_mean: f64,
    pub b_mean: f64,
    /// Mean of B − A over the pairs.
    pub diff_mean: f64,
    pub diff_stderr: f64,
    /// Half-width of the 95 % Student-t interval of the mean difference.
    pub diff_half_width: f64,
    /// Two-sided exact sign-flip p-value of the mean difference.
    pub p_value: f64,
    /// Standard error of the mean of A over its pairs (the cell's statistical error).
    pub a_stderr: f64,
    /// What the pairs are, which sets the bias bound.
    pub scope: Scope,
}

/// What a [`Paired`] holds; it decides the bound a discretisation error is judged against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scope {
    /// One cell: the bound is half the standard error of a 10-seed cell of A.
    Cell,
    /// All pairs of all cells in their units: the spread of A mixes cells of different mean S,
    /// so it sets no cell's error; no bound (NaN, blank verdicts).
    Pool,
    /// All pairs of all cells, each divided by its cell's sd of A: the mean difference is in
    /// units of a cell's seed spread, so the bound is ½/√10 of one sd for every cell at once.
    Standardized,
}

impl Paired {
    /// Pairs `(a_i, b_i)` of finite values (pairs with a non-finite member are left out).
    pub fn new(pairs: &[(f64, f64)]) -> Paired {
        let (a, b): (Vec<f64>, Vec<f64>) = pairs
            .iter()
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .copied()
            .unzip();
        let diffs: Vec<f64> = a.iter().zip(&b).map(|(a, b)| b - a).collect();
        let (d, d_se) = mean_std_err(&diffs);
        let (a_mean, a_stderr) = mean_std_err(&a);
        Paired {
            pairs: diffs.len(),
            a_mean,
            b_mean: mean_std_err(&b).0,
            diff_mean: d,
            diff_stderr: d_se,
            diff_half_width: t_half_width(d_se, diffs.len(), LEVEL),
            p_value: sign_flip_p_value(&diffs),
            a_stderr,
            scope: Scope::Cell,
        }
    }

    /// The interval of the mean difference contains 0 (false when it is undefined).
    pub fn agree(&self) -> bool {
        self.diff_mean.abs() <= self.diff_half_width
    }

    /// Half the standard error of a [`CELL_SEEDS`]-seed cell's mean of A (sd of A over the pairs
    /// / √10 / 2): the bound a discretisation error must stay under. NaN for the pool.
    pub fn half_cell_stderr(&self) -> f64 {
        let cells = (CELL_SEEDS as f64).sqrt();
        match self.scope {
            Scope::Cell => 0.5 * self.a_stderr * (self.pairs as f64).sqrt() / cells,
            Scope::Pool => f64::NAN,
            Scope::Standardized => 0.5 / cells,
        }
    }

    /// The estimated bias |B − A| is at most [`Self::half_cell_stderr`] (None for the pool).
    pub fn bias_passes(&self) -> Option<bool> {
        (self.scope != Scope::Pool).then(|| self.diff_mean.abs() <= self.half_cell_stderr())
    }

    /// The whole 95 % interval of the bias lies within ± [`Self::half_cell_stderr`] (None for
    /// the pool).
    pub fn bias_resolved(&self) -> Option<bool> {
        (self.scope != Scope::Pool)
            .then(|| self.diff_mean.abs() + self.diff_half_width <= self.half_cell_stderr())
    }
}

/// One (β, protocol, K_b) cell of growth runs, or the pool of all (`protocol` = "all", NaN β
/// and K_b).
#[derive(Clone, Debug)]
pub struct CellComparison {
    pub beta: f64,
    pub protocol: String,
    pub kb_n_m: f64,
    /// Headline S (rad) of the runs done in both folders on the same packing.
    pub s: Paired,
    /// Root share of the kinetic energy, mean over the runs of A and of B.
    pub ke_root_share_a: f64,
    pub ke_root_share_b: f64,
    /// Mean wall time per growth run, s.
    pub wall_a_s: f64,
    pub wall_b_s: f64,
}

/// Penetration tests of one (β, protocol) on the same packings.
#[derive(Clone, Debug)]
pub struct HComparison {
    pub beta: f64,
    pub protocol: String,
    /// Window H (total rod force over the steady window), N.
    pub h: Paired,
    /// Cap force over the same window, N.
    pub h_cap: Paired,
    pub wall_a_s: f64,
    pub wall_b_s: f64,
}

/// The comparison of two folders.
#[derive(Clone, Debug)]
pub struct Comparison {
    pub cells: Vec<CellComparison>,
    /// All pairs of all cells together.
    pub pooled: Option<CellComparison>,
    /// All pairs of the cells with at least two pairs and a nonzero spread of A, each pair
    /// divided by its cell's sd of A ([`Scope::Standardized`]); None when no cell qualifies.
    pub standardized: Option<Paired>,
    /// The same for the cells of each β alone, when the pairs have more than one β: a change
    /// whose sign differs between β cancels in the pool and shows here.
    pub standardized_by_beta: Vec<(f64, Paired)>,
    /// Penetration tests per (β, protocol).
    pub h: Vec<HComparison>,
    /// Growth runs done in only one of the folders (not paired).
    pub unpaired: usize,
}

/// A and B read once for [`compare_collected`] and [`headline_deltas_of`].
pub fn load_pair(a: &Path, b: &Path) -> Result<(Collected, Collected)> {
    Ok((load("A", a)?, load("B", b)?))
}

/// Compares the finished growth runs and penetration tests of folders `a` and `b` (see the
/// module docs).
pub fn compare(a: &Path, b: &Path) -> Result<Comparison> {
    let (ca, cb) = load_pair(a, b)?;
    compare_collected(&ca, &cb, b)
}

/// [`compare`] of two loaded ensembles; `b` names B in the error when nothing pairs.
pub fn compare_collected(ca: &Collected, cb: &Collected, b: &Path) -> Result<Comparison> {
    let (ra, rb) = (with_s(ca), with_s(cb));
    let mut pairs: Vec<(&GrowthRun, &GrowthRun)> = Vec::new();
    for &x in &ra {
        if let Some(&y) = rb.iter().find(|y| same_case(x, y)) {
            pairs.push((x, y));
        }
    }
    let h = compare_h(ca, cb);
    if pairs.is_empty() && h.is_empty() {
        return Err(Error::input(
            "B",
            b.display(),
            "has no growth run or penetration test on the same packing as a done run of A",
        ));
    }
    let unpaired = ra.len() + rb.len() - 2 * pairs.len();
    let mut keys: Vec<(f64, String, f64)> = Vec::new();
    for (x, _) in &pairs {
        let k = (x.beta, x.protocol.clone(), x.kb_n_m);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.sort_by(|p, q| p.partial_cmp(q).unwrap_or(std::cmp::Ordering::Equal));
    let cells: Vec<CellComparison> = keys
        .into_iter()
        .map(|(beta, protocol, kb)| {
            let in_cell: Vec<_> = pairs
                .iter()
                .filter(|(x, _)| in_cell(x, beta, &protocol, kb))
                .copied()
                .collect();
            summarize(beta, protocol, kb, &in_cell)
        })
        .collect();
    let pooled = (!pairs.is_empty()).then(|| {
        let mut all = summarize(f64::NAN, "all".into(), f64::NAN, &pairs);
        all.s.scope = Scope::Pool;
        all
    });
    let standardized = standardize(&cells, &pairs);
    let standardized_by_beta = by_beta(&cells, &pairs);
    Ok(Comparison {
        cells,
        pooled,
        standardized,
        standardized_by_beta,
        h,
        unpaired,
    })
}

/// The S pairs of every cell with ≥ 2 pairs and sd(S_A) > 0, divided by that sd: one
/// [`Scope::Standardized`] sample in which each cell weighs by its pairs. A bias of δ sd in
/// every cell shows as δ; biases of opposite sign in different cells cancel, so the per-cell
/// rows stay the test of a bias that changes sign with K_b.
fn standardize(cells: &[CellComparison], pairs: &[(&GrowthRun, &GrowthRun)]) -> Option<Paired> {
    let mut scaled = Vec::new();
    for c in cells {
        let sd = c.s.a_stderr * (c.s.pairs as f64).sqrt();
        if c.s.pairs < 2 || sd.is_nan() || sd <= 0.0 {
            continue;
        }
        let of_cell = pairs
            .iter()
            .filter(|(x, _)| in_cell(x, c.beta, &c.protocol, c.kb_n_m));
        scaled
            .extend(of_cell.map(|(x, y)| (x.shape_parameter_rad / sd, y.shape_parameter_rad / sd)));
    }
    (!scaled.is_empty()).then(|| Paired {
        scope: Scope::Standardized,
        ..Paired::new(&scaled)
    })
}

/// [`standardize`] over the cells of each β, in the cells' order; empty for one β.
fn by_beta(cells: &[CellComparison], pairs: &[(&GrowthRun, &GrowthRun)]) -> Vec<(f64, Paired)> {
    let mut betas: Vec<f64> = cells.iter().map(|c| c.beta).collect();
    betas.dedup();
    if betas.len() < 2 {
        return Vec::new();
    }
    let of =
        |b: f64| -> Vec<CellComparison> { cells.iter().filter(|c| c.beta == b).cloned().collect() };
    (betas.into_iter())
        .filter_map(|b| standardize(&of(b), pairs).map(|p| (b, p)))
        .collect()
}

/// Penetration tests of the same (seed, protocol, β) in both folders, per (β, protocol).
fn compare_h(a: &Collected, b: &Collected) -> Vec<HComparison> {
    let mut keys: Vec<(f64, String)> = Vec::new();
    for p in &a.penetrations {
        if !keys.contains(&(p.beta, p.protocol.clone())) {
            keys.push((p.beta, p.protocol.clone()));
        }
    }
    keys.sort_by(|p, q| p.partial_cmp(q).unwrap_or(std::cmp::Ordering::Equal));
    keys.into_iter()
        .filter_map(|(beta, protocol)| {
            let pairs: Vec<_> = a
                .penetrations
                .iter()
                .filter(|p| p.beta == beta && p.protocol == protocol)
                .filter_map(|p| {
                    b.penetrations
                        .iter()
                        .find(|q| q.seed == p.seed && q.protocol == p.protocol && q.beta == p.beta)
                        .map(|q| (p, q))
                })
                .collect();
            if pairs.is_empty() {
                return None;
            }
            let of = |f: fn(&super::PenetrationRun) -> f64| -> Vec<(f64, f64)> {
                pairs.iter().map(|(p, q)| (f(p), f(q))).collect()
            };
            let walls = Paired::new(&of(|p| p.wall_time_s));
            Some(HComparison {
                beta,
                protocol,
                h: Paired::new(&of(|p| p.h_n)),
                h_cap: Paired::new(&of(|p| p.h_cap_n)),
                wall_a_s: walls.a_mean,
                wall_b_s: walls.b_mean,
            })
        })
        .collect()
}

/// The same case in both folders: seed, protocol, β, and K_b equal to a relative 1e-9 (two jobs'
/// log grids with different end points give the same K_b up to the last bits).
fn same_case(x: &GrowthRun, y: &GrowthRun) -> bool {
    x.seed == y.seed && x.protocol == y.protocol && x.beta == y.beta && same_kb(x.kb_n_m, y.kb_n_m)
}

/// B with only its runs that pair with one of A's ([`same_case`]), each carrying A's K_b, so the
/// headline numbers of both folders are summarized over the same cells.
fn aligned_to(a: &Collected, b: &Collected) -> Collected {
    let growth = b
        .growth
        .iter()
        .filter_map(|y| {
            let x = a.growth.iter().find(|x| same_case(x, y))?;
            Some(GrowthRun {
                kb_n_m: x.kb_n_m,
                ..y.clone()
            })
        })
        .collect();
    Collected {
        growth,
        kbs: a.kbs.clone(),
        ..b.clone()
    }
}

/// Run `g` belongs to the cell (β, protocol, K_b) (the cell's values are A's own).
fn in_cell(g: &GrowthRun, beta: f64, protocol: &str, kb_n_m: f64) -> bool {
    g.beta == beta && g.protocol == protocol && g.kb_n_m == kb_n_m
}

fn same_kb(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// The growth runs with a finite S (the only ones a comparison pairs).
fn with_s(c: &Collected) -> Vec<&GrowthRun> {
    c.growth
        .iter()
        .filter(|g| g.shape_parameter_rad.is_finite())
        .collect()
}

fn summarize(
    beta: f64,
    protocol: String,
    kb_n_m: f64,
    pairs: &[(&GrowthRun, &GrowthRun)],
) -> CellComparison {
    let of = |f: fn(&GrowthRun) -> f64| -> Paired {
        Paired::new(&pairs.iter().map(|(x, y)| (f(x), f(y))).collect::<Vec<_>>())
    };
    let (ke, wall) = (of(|r| r.ke_root_share), of(|r| r.wall_time_s));
    CellComparison {
        beta,
        protocol,
        kb_n_m,
        s: of(|r| r.shape_parameter_rad),
        ke_root_share_a: ke.a_mean,
        ke_root_share_b: ke.b_mean,
        wall_a_s: wall.a_mean,
        wall_b_s: wall.b_mean,
    }
}

/// One printed or CSV row: what is compared, its cell, the paired statistics and extras.
struct Row<'a> {
    quantity: &'static str,
    unit: &'static str,
    beta: f64,
    protocol: &'a str,
    kb_n_m: f64,
    p: &'a Paired,
    ke: [f64; 2],
    wall: [f64; 2],
}

fn rows<'a>(c: &'a Comparison) -> Vec<Row<'a>> {
    let cell = |r: &'a CellComparison| Row {
        quantity: "S",
        unit: "rad",
        beta: r.beta,
        protocol: &r.protocol,
        kb_n_m: r.kb_n_m,
        p: &r.s,
        ke: [r.ke_root_share_a, r.ke_root_share_b],
        wall: [r.wall_a_s, r.wall_b_s],
    };
    let mut out: Vec<Row> = c.cells.iter().chain(c.pooled.iter()).map(cell).collect();
    let standardized = |beta: f64, p| Row {
        quantity: "S_std",
        unit: "sd",
        beta,
        protocol: "all",
        kb_n_m: f64::NAN,
        p,
        ke: [f64::NAN; 2],
        wall: [f64::NAN; 2],
    };
    out.extend(c.standardized.iter().map(|p| standardized(f64::NAN, p)));
    out.extend(
        c.standardized_by_beta
            .iter()
            .map(|(b, p)| standardized(*b, p)),
    );
    for h in &c.h {
        for (quantity, p) in [("H", &h.h), ("H_cap", &h.h_cap)] {
            out.push(Row {
                quantity,
                unit: "N",
                beta: h.beta,
                protocol: &h.protocol,
                kb_n_m: f64::NAN,
                p,
                ke: [f64::NAN; 2],
                wall: [h.wall_a_s, h.wall_b_s],
            });
        }
    }
    out
}

/// Columns of [`csv_text`].
pub const CSV_COLUMNS: [&str; 21] = [
    "quantity",
    "unit",
    "beta",
    "protocol",
    "kb_n_m",
    "pairs",
    "a_mean",
    "b_mean",
    "diff_mean",
    "diff_stderr",
    "diff_half_width_95",
    "sign_flip_p",
    "agree",
    "a_cell_stderr",
    "half_cell10_stderr",
    "bias_passes",
    "bias_resolved",
    "ke_root_share_a",
    "ke_root_share_b",
    "wall_a_s",
    "wall_b_s",
];

/// A bias verdict in the CSV: true, false, or blank where it is undefined (the pool).
fn verdict(v: Option<bool>) -> String {
    v.map(|b| b.to_string()).unwrap_or_default()
}

/// The comparison as CSV text: S rows per growth cell then the pool, H and H_cap rows per
/// (β, protocol); `unit` says the unit of the value columns.
pub fn csv_text(c: &Comparison) -> Result<String> {
    let mut records = vec![CSV_COLUMNS.map(String::from).to_vec()];
    for r in rows(c) {
        let num = |x: f64| x.to_string();
        records.push(vec![
            r.quantity.to_string(),
            r.unit.to_string(),
            num(r.beta),
            r.protocol.to_string(),
            num(r.kb_n_m),
            r.p.pairs.to_string(),
            num(r.p.a_mean),
            num(r.p.b_mean),
            num(r.p.diff_mean),
            num(r.p.diff_stderr),
            num(r.p.diff_half_width),
            num(r.p.p_value),
            r.p.agree().to_string(),
            num(r.p.a_stderr),
            num(r.p.half_cell_stderr()),
            verdict(r.p.bias_passes()),
            verdict(r.p.bias_resolved()),
            num(r.ke[0]),
            num(r.ke[1]),
            num(r.wall[0]),
            num(r.wall[1]),
        ]);
    }
    crate::storage::table::csv_text("compare CSV", "", records)
}

/// The headline numbers of B against A over their common runs, with paired seed-bootstrap
/// intervals ([`super::headline::paired_delta`]).
pub fn headline_deltas(a: &Path, b: &Path) -> Result<Vec<super::headline::HeadlineDelta>> {
    let (ca, cb) = load_pair(a, b)?;
    Ok(headline_deltas_of(&ca, &cb))
}

/// [`headline_deltas`] of two loaded ensembles.
pub fn headline_deltas_of(ca: &Collected, cb: &Collected) -> Vec<super::headline::HeadlineDelta> {
    super::headline::paired_delta(ca, &aligned_to(ca, cb), super::headline::HEADLINE_RESAMPLES)
}

/// [`headline_deltas`] as aligned text: A, B, B − A and its 95 % interval per number.
pub fn headline_text(d: &[super::headline::HeadlineDelta]) -> String {
    if d.is_empty() {
        return "headline numbers: none (no growth runs in common)\n".into();
    }
    let mut s = format!(
        "{:<62} {:>10} {:>10} {:>10} {:>24}\n",
        "headline number (common runs)", "A", "B", "B − A", "95 % paired seed bootstrap"
    );
    // Numbers span N m (K_b thresholds, ~1e-4) to dimensionless ratios (~10).
    let num = |x: f64| {
        if x != 0.0 && x.abs() < 1e-2 {
            format!("{x:+.3e}")
        } else {
            format!("{x:+.4}")
        }
    };
    for x in d {
        s.push_str(&format!(
            "{:<62} {:>10} {:>10} {:>10} [{:>10}, {:>10}]{}\n",
            x.label,
            num(x.a),
            num(x.b),
            num(x.delta.value),
            num(x.delta.lo),
            num(x.delta.hi),
            if x.delta.undefined > 0 {
                format!(" ({} draws undefined)", x.delta.undefined)
            } else {
                String::new()
            }
        ));
    }
    s
}

/// ½SE(10) for the terminal: 4 decimals, – where undefined (the pool).
fn half_cell(p: &Paired) -> String {
    let h = p.half_cell_stderr();
    if h.is_nan() {
        "–".into()
    } else {
        format!("{h:.4}")
    }
}

/// The comparison as aligned text for the terminal.
pub fn table_text(c: &Comparison) -> String {
    let mut s = format!(
        "{:<6} {:<6} {:<6} {:<8} {:<10} {:>5} {:>10} {:>10} {:>22} {:>7} {:>7} {:>9} {:>13} {:>13}\n",
        "",
        "unit",
        "β",
        "protocol",
        "K_b (N m)",
        "pairs",
        "A",
        "B",
        "B − A (95 % CI)",
        "",
        "p",
        "½SE(10)",
        "KE root A/B",
        "wall A/B (s)"
    );
    for r in rows(c) {
        s.push_str(&format!(
            "{:<6} {:<6} {:<6.3} {:<8} {:<10.2e} {:>5} {:>10.4} {:>10.4} {:>+11.4} ± {:<8.4} {:>7} {:>7.3} {:>9} {:>6.2}/{:<6.2} {:>6.1}/{:<6.1}\n",
            r.quantity,
            r.unit,
            r.beta,
            r.protocol,
            r.kb_n_m,
            r.p.pairs,
            r.p.a_mean,
            r.p.b_mean,
            r.p.diff_mean,
            r.p.diff_half_width,
            if r.p.agree() { "agree" } else { "DIFFER" },
            r.p.p_value,
            half_cell(r.p),
            r.ke[0],
            r.ke[1],
            r.wall[0],
            r.wall[1],
        ));
    }
    s.push_str(
        "½SE(10): half the standard error of a 10-seed cell of A; the CSV says whether |B − A| and \
         its whole 95 % interval are within it (bias_passes, bias_resolved); – for the pool of all \
         cells, whose spread mixes cells; S_std: every pair divided by its cell's sd of A, so its \
         bound ½/√10 = 0.158 sd holds for all cells at once (β NaN: all cells; else that β's)\n",
    );
    if c.unpaired > 0 {
        s.push_str(&format!(
            "{} growth runs done in only one folder were left out\n",
            c.unpaired
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paired_statistics_match_hand_computation() {
        // Differences 1, 2, 3: mean 2, sd 1, SE 1/√3; t(0.975, 2 dof) = 4.302653; the sign-flip
        // p is 2/8 (only ±6 reach |6|). The NaN pair is left out.
        let p = Paired::new(&[(1.0, 2.0), (2.0, 4.0), (f64::NAN, 1.0), (3.0, 6.0)]);
        assert_eq!(p.pairs, 3);
        assert_eq!((p.a_mean, p.b_mean, p.diff_mean), (2.0, 4.0, 2.0));
        assert!((p.diff_stderr - 1.0 / 3f64.sqrt()).abs() < 1e-12);
        assert!((p.diff_half_width - 4.302653 / 3f64.sqrt()).abs() < 1e-5);
        assert_eq!(p.p_value, 0.25);
        assert!((p.a_stderr - 1.0 / 3f64.sqrt()).abs() < 1e-12);
        assert!(p.agree(), "2 ± 2.48 contains 0");
        let q = Paired::new(&[(0.0, 1.0), (0.0, 1.1), (0.0, 0.9), (0.0, 1.0)]);
        assert!(!q.agree(), "{q:?}");
        assert!(
            !Paired::new(&[(1.0, 2.0)]).agree(),
            "one pair has no interval"
        );
    }

    /// 1e-5 from the grids 1e-6 … 1e-3 (10 values) and 1e-6 … 1e-4 (7 values) differ in the last
    /// bits; they are one K_b, a tenth of a per cent apart are not.
    #[test]
    fn kb_of_two_log_grids_pair_up_to_round_off() {
        use crate::ensemble::job::Values;
        let grid = |log_to, count| {
            Values::Log {
                log_from: 1e-6,
                log_to,
                count,
            }
            .expand()[3]
        };
        let (a, b) = (grid(1e-3, 10), grid(1e-4, 7));
        assert_ne!(a, b, "the two grids differ in the last bits");
        assert!(same_kb(a, b) && same_kb(1e-5, a));
        assert!(!same_kb(1e-5, 1.001e-5));
    }

    /// `--headline` pairs K_b like the cell table: B = A with every K_b one ulp off pairs every
    /// run, so every headline number changes by exactly 0 (paired exactly on bits, B shares no
    /// run with A and there is no number at all).
    #[test]
    fn headline_pairs_kb_up_to_round_off() {
        use crate::aggregate::testutil::run;
        let mut a = Collected {
            protocols: vec!["dense".into()],
            betas: vec![1.54],
            seeds: (1..=4).collect(),
            kbs: (0..6).map(|i| 1e-6 * 10f64.powi(i)).collect(),
            ..Default::default()
        };
        for seed in 1..=4u64 {
            for &kb in &a.kbs.clone() {
                let s = (1.0 + 0.1 * seed as f64) * 0.5 * (kb / 1e-6).powf(-0.2);
                a.growth.push(run(seed, "dense", kb, s, 0.05));
            }
        }
        let mut b = a.clone();
        for g in b.growth.iter_mut() {
            g.kb_n_m = f64::from_bits(g.kb_n_m.to_bits() + 1);
        }
        let exact = super::super::headline::paired_delta(&a, &b, 50);
        assert!(exact.is_empty(), "{exact:?}");
        let d = super::super::headline::paired_delta(&a, &aligned_to(&a, &b), 50);
        assert!(!d.is_empty());
        for x in &d {
            assert_eq!(x.delta.value, 0.0, "{}", x.label);
        }
    }

    /// A cell's bound is half its A spread scaled to 10 seeds; the pool of cells has none.
    #[test]
    fn the_pool_of_cells_has_no_half_cell_bound() {
        // A = 1, 2, 3 (sd 1), B − A = 0.1: ½ · 1/√10 = 0.158 > 0.1, so the bias passes.
        let mut p = Paired::new(&[(1.0, 1.1), (2.0, 2.1), (3.0, 3.1)]);
        assert!((p.half_cell_stderr() - 0.5 / 10f64.sqrt()).abs() < 1e-12);
        assert_eq!(p.bias_passes(), Some(true));
        p.scope = Scope::Pool;
        assert!(p.half_cell_stderr().is_nan());
        assert_eq!((p.bias_passes(), p.bias_resolved()), (None, None));
        assert_eq!(half_cell(&p), "–");
    }

    /// Opposite biases at two β (+δ sd at one, −δ at the other) cancel in the standardized pool
    /// and show, each with its sign, in the per-β rows.
    #[test]
    fn per_beta_standardized_rows_show_what_the_pool_cancels() {
        use crate::aggregate::testutil::run;
        let (mut a, mut b) = (Collected::default(), Collected::default());
        let delta = 0.3;
        for (beta, sign) in [(0.86, 1.0), (1.54, -1.0)] {
            for seed in 1..=4u64 {
                for kb in [1e-5f64, 1e-4] {
                    let s = 0.1 * seed as f64 + kb.log10().abs() * 0.01;
                    let mut x = run(seed, "dense", kb, s, 0.05);
                    x.beta = beta;
                    // The cell's A values are 0.1 … 0.4 + const: sd = 0.1 · sd(1, 2, 3, 4).
                    let sd = 0.1 * (5.0f64 / 3.0).sqrt();
                    let mut y = x.clone();
                    y.shape_parameter_rad += sign * delta * sd;
                    a.growth.push(x);
                    b.growth.push(y);
                }
            }
        }
        let c = compare_collected(&a, &b, Path::new("B")).unwrap();
        assert!(c.standardized.as_ref().unwrap().diff_mean.abs() < 1e-12);
        let by: Vec<(f64, f64)> = (c.standardized_by_beta.iter())
            .map(|(beta, p)| (*beta, p.diff_mean))
            .collect();
        assert_eq!(by.len(), 2);
        assert!((by[0].0, by[1].0) == (0.86, 1.54), "{by:?}");
        assert!(
            (by[0].1 - delta).abs() < 1e-9 && (by[1].1 + delta).abs() < 1e-9,
            "{by:?}"
        );
        let text = table_text(&c);
        assert_eq!(text.lines().filter(|l| l.starts_with("S_std")).count(), 3);
        // One β: no per-β rows.
        let one = |x: &Collected| Collected {
            growth: x
                .growth
                .iter()
                .filter(|g| g.beta == 1.54)
                .cloned()
                .collect(),
            ..Default::default()
        };
        let c1 = compare_collected(&one(&a), &one(&b), Path::new("B")).unwrap();
        assert!(c1.standardized_by_beta.is_empty());
    }

    /// Standardized pairs: B = A + δ·sd in every cell gives a mean difference of exactly δ in sd
    /// units, whatever the cells' scales, judged against ½/√10.
    #[test]
    fn standardized_pool_measures_bias_in_seed_spreads() {
        // Two cells of very different scale; A values 1,2,3 (sd 1) and 10,20,30 (sd 10).
        let cell = |a: [f64; 3], sd: f64, delta: f64| -> Vec<(f64, f64)> {
            a.iter().map(|&x| (x / sd, (x + delta * sd) / sd)).collect()
        };
        for (delta, resolved) in [(0.1, true), (0.2, false)] {
            let mut all = cell([1.0, 2.0, 3.0], 1.0, delta);
            all.extend(cell([10.0, 20.0, 30.0], 10.0, delta));
            let p = Paired {
                scope: Scope::Standardized,
                ..Paired::new(&all)
            };
            assert!((p.diff_mean - delta).abs() < 1e-12, "{p:?}");
            assert!((p.half_cell_stderr() - 0.5 / 10f64.sqrt()).abs() < 1e-15);
            assert_eq!(p.bias_resolved(), Some(resolved), "δ = {delta}");
        }
    }
}
