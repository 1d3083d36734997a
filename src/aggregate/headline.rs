//! The paper's headline numbers with intervals over seeds: γ, K_b*/(H⟨d⟩), the straight-root
//! threshold, the trend of S with Φ at fixed K_b and the quality of the H⟨d⟩ collapse.
//!
//! Why a second bootstrap: the fit intervals of [`super::Curve`] treat the cell means as
//! independent points scattered about a line, but the cells of one seed share a packing, and
//! the fit range (points below the break) is itself chosen from the data. Here each draw
//! resamples whole seeds (every run of a drawn seed, all K_b, β and protocols together, so the
//! packing's correlation across cells is kept), re-runs the whole summary on the draw (break,
//! fit range and fit anew) and reads the numbers off it; the interval is the percentile
//! interval of the draws. A draw in which a number is undefined (no break found, S never
//! crosses the straight bound) is counted and left out of that number's interval.

use super::{Collected, GrowthRun, LEVEL, Summary, summarize_view};
use crate::analysis::fit::PowerLawFit;
use crate::analysis::stats::{quantile_sorted, rng_from_seed, uniform_index};
use crate::analysis::windows::MIN_RUNS_FOR_INTERVAL;
use crate::storage::checksum::fnv1a;

/// S below which a root counts as straight, rad: 0.05 rad ≈ 2.9° of re-direction per ⟨d⟩ of
/// growth (rms). A definition, chosen before any ensemble was run, not a fitted value: the
/// stiff roots of the settings studies (K_b ≈ 10 H⟨d⟩) sit near 0.03 rad, soft ones at 0.5.
pub const S_STRAIGHT_RAD: f64 = 0.05;
/// Seed-bootstrap draws of the headline numbers.
pub const HEADLINE_RESAMPLES: usize = 1000;

/// A number with its percentile interval over the seed-bootstrap draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The estimate from all seeds.
    pub value: f64,
    pub lo: f64,
    pub hi: f64,
    /// Draws in which the number was undefined (left out of the interval).
    pub undefined: usize,
}

impl Default for Estimate {
    fn default() -> Self {
        Estimate {
            value: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
            undefined: 0,
        }
    }
}

/// Headline numbers of one S curve: (β, protocol) against K_b (N m), or (β, collapsed)
/// against K_b/(H⟨d⟩).
#[derive(Clone, Debug, Default)]
pub struct CurveHeadline {
    pub beta: f64,
    pub curve: String,
    /// γ of S ∝ x^−γ below the break (1).
    pub gamma: Estimate,
    /// γ over the fixed range K_b ≤ H⟨d⟩ (1; [`super::Curve::gamma_below_h_d_fit`]).
    pub gamma_below_h_d: Estimate,
    /// K_b*/(H⟨d⟩) (1): the break of the two-regime fit over the curve's H⟨d⟩.
    pub kb_star_over_h_d: Estimate,
    /// x where S first falls below [`S_STRAIGHT_RAD`] for good (log-log interpolation), in
    /// units of x.
    pub straight_x: Estimate,
    /// The same over the curve's H⟨d⟩ (1; = `straight_x` on the collapsed curve).
    pub straight_over_h_d: Estimate,
}

/// S of the densest minus the loosest protocol at one (β, K_b) (rad); `kb_n_m` NaN = the mean
/// over the K_b values.
#[derive(Clone, Debug, Default)]
pub struct PhiTrend {
    pub beta: f64,
    pub kb_n_m: f64,
    pub dense: String,
    pub loose: String,
    pub phi_dense: f64,
    pub phi_loose: f64,
    pub delta_s_rad: Estimate,
}

/// Collapse measure with K_b/(H⟨d⟩) over that with raw K_b (1): below 1, normalising by
/// H⟨d⟩ brings the protocols' curves together.
#[derive(Clone, Debug, Default)]
pub struct CollapseHeadline {
    pub beta: f64,
    pub ratio: Estimate,
}

/// γ of the thickest root's collapsed curve minus that of the thinnest (1), both ways of
/// fitting: does the exponent depend on β? (The paper: 0.21 at β = 1.54 against 0.16 at 0.86.)
/// Each draw takes both from the same resampled seeds, so their shared packings cancel.
#[derive(Clone, Debug, Default)]
pub struct BetaContrast {
    pub beta_low: f64,
    pub beta_high: f64,
    /// γ(β_high) − γ(β_low), each below its own break.
    pub gamma_delta: Estimate,
    /// The same over the fixed range K_b ≤ H⟨d⟩ (like ranges).
    pub gamma_below_h_d_delta: Estimate,
}

#[derive(Clone, Debug, Default)]
pub struct Headline {
    /// Draws made (0: fewer than [`MIN_RUNS_FOR_INTERVAL`] seeds, nothing resampled).
    pub resamples: usize,
    pub seeds: usize,
    pub curves: Vec<CurveHeadline>,
    pub phi_trend: Vec<PhiTrend>,
    pub collapses: Vec<CollapseHeadline>,
    /// Empty with fewer than two β.
    pub beta_contrast: Vec<BetaContrast>,
}

/// The numbers read off summary `s`, row by row of the full-sample summary `base` (a draw's
/// curve is matched by β and name, so a curve missing from a draw gives NaN, not a shift).
fn numbers(s: &Summary, base: &Summary, order: &[String]) -> Vec<f64> {
    let mut v = Vec::new();
    for b in &base.curves {
        let k = s
            .curves
            .iter()
            .find(|k| k.beta == b.beta && k.protocol == b.protocol);
        v.push(k.and_then(|k| k.gamma_fit).map_or(f64::NAN, |f| f.gamma));
        v.push(
            k.and_then(|k| k.gamma_below_h_d_fit)
                .map_or(f64::NAN, |f| f.gamma),
        );
        v.push(k.map_or(f64::NAN, |k| {
            k.two_regime.map_or(f64::NAN, |t| t.x_break / k.h_d)
        }));
        let (straight, h_d) = k.map_or((f64::NAN, f64::NAN), |k| {
            (straight_crossing(&k.x, &k.s), k.h_d)
        });
        v.push(straight);
        v.push(straight / h_d);
    }
    for (beta, kb) in phi_rows(base, order) {
        v.push(phi_delta(s, order, beta, kb));
    }
    for b in &base.collapses {
        let k = s.collapses.iter().find(|k| k.beta == b.beta);
        v.push(k.map_or(f64::NAN, |k| k.normalized / k.raw));
    }
    if let Some((lo, hi)) = beta_extremes(base) {
        let collapsed = |beta: f64| {
            s.curves
                .iter()
                .find(|k| k.beta == beta && k.protocol == super::COLLAPSED)
        };
        let gamma = |beta: f64, fit: fn(&super::Curve) -> Option<PowerLawFit>| {
            collapsed(beta).and_then(fit).map_or(f64::NAN, |f| f.gamma)
        };
        let delta = |fit| gamma(hi, fit) - gamma(lo, fit);
        v.push(delta(|k| k.gamma_fit));
        v.push(delta(|k| k.gamma_below_h_d_fit));
    }
    v
}

/// The smallest and largest β of the summary's collapsed curves, if they differ.
fn beta_extremes(s: &Summary) -> Option<(f64, f64)> {
    let betas = s.curves.iter().filter(|k| k.protocol == super::COLLAPSED);
    let (lo, hi) = betas.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), k| {
        (lo.min(k.beta), hi.max(k.beta))
    });
    (lo < hi).then_some((lo, hi))
}

/// x where the curve (sorted by x) falls below [`S_STRAIGHT_RAD`] after its last point at or
/// above it, interpolated in log-log; NaN if it never gets there or starts below.
pub fn straight_crossing(x: &[f64], s: &[f64]) -> f64 {
    let above = (0..s.len()).rev().find(|&i| s[i] >= S_STRAIGHT_RAD);
    match above {
        Some(i) if i + 1 < s.len() && s[i + 1] > 0.0 => {
            let (u0, u1) = (x[i].ln(), x[i + 1].ln());
            let (v0, v1) = (s[i].ln(), s[i + 1].ln());
            (u0 + (S_STRAIGHT_RAD.ln() - v0) * (u1 - u0) / (v1 - v0)).exp()
        }
        _ => f64::NAN,
    }
}

/// Protocols ordered from the highest to the lowest mean packing fraction.
fn protocols_by_phi(c: &Collected) -> Vec<(String, f64)> {
    let mut v: Vec<(String, f64)> = c
        .protocols
        .iter()
        .map(|p| {
            let phis: Vec<f64> = c
                .packings
                .iter()
                .filter(|k| &k.protocol == p)
                .map(|k| k.packing_fraction)
                .collect();
            (p.clone(), crate::analysis::shape::mean(&phis))
        })
        .filter(|(_, phi)| phi.is_finite())
        .collect();
    v.sort_by(|a, b| b.1.total_cmp(&a.1));
    v
}

/// (β, K_b) rows of the Φ trend (K_b NaN = the mean over K_b), when there are two protocols.
fn phi_rows(s: &Summary, order: &[String]) -> Vec<(f64, f64)> {
    if order.len() < 2 {
        return Vec::new();
    }
    let mut rows = Vec::new();
    let betas: Vec<f64> = s.collapses.iter().map(|k| k.beta).collect();
    for &beta in &betas {
        let mut kbs: Vec<f64> = s
            .cells
            .iter()
            .filter(|k| k.beta == beta && k.protocol == order[0])
            .map(|k| k.kb_n_m)
            .collect();
        kbs.sort_by(f64::total_cmp);
        rows.extend(kbs.iter().map(|&kb| (beta, kb)));
        rows.push((beta, f64::NAN));
    }
    rows
}

fn cell_s(s: &Summary, beta: f64, protocol: &str, kb: f64) -> f64 {
    s.cells
        .iter()
        .find(|k| k.beta == beta && k.protocol == protocol && k.kb_n_m == kb)
        .map_or(f64::NAN, |k| k.s_rad)
}

/// S(densest) − S(loosest) at (β, K_b), or its mean over K_b when `kb` is NaN.
fn phi_delta(s: &Summary, order: &[String], beta: f64, kb: f64) -> f64 {
    let (dense, loose) = (&order[0], &order[order.len() - 1]);
    if kb.is_finite() {
        return cell_s(s, beta, dense, kb) - cell_s(s, beta, loose, kb);
    }
    let d: Vec<f64> = phi_rows(s, order)
        .into_iter()
        .filter(|&(b, k)| b == beta && k.is_finite())
        .map(|(_, k)| phi_delta(s, order, beta, k))
        .collect();
    crate::analysis::shape::mean(&d)
}

/// For each of [`numbers`]' numbers, in its order, how many seeds have the runs it is read
/// from: a curve's (β, protocol), or β for a collapsed curve and a collapse; the Φ trend the
/// fewer of its two protocols'; the β contrast the fewer of its two β.
fn seeds_behind(c: &Collected, s: &Summary, order: &[String]) -> Vec<usize> {
    let count = |beta: f64, protocol: Option<&str>| {
        let mut seeds: Vec<u64> = (c.growth.iter())
            .filter(|g| g.beta == beta && protocol.is_none_or(|p| g.protocol == p))
            .map(|g| g.seed)
            .collect();
        seeds.sort_unstable();
        seeds.dedup();
        seeds.len()
    };
    let mut v = Vec::new();
    for k in &s.curves {
        let protocol = (k.protocol != super::COLLAPSED).then_some(k.protocol.as_str());
        v.extend([count(k.beta, protocol); 5]);
    }
    for (beta, _) in phi_rows(s, order) {
        let (dense, loose) = (order[0].as_str(), order[order.len() - 1].as_str());
        v.push(count(beta, Some(dense)).min(count(beta, Some(loose))));
    }
    v.extend(s.collapses.iter().map(|k| count(k.beta, None)));
    if let Some((lo, hi)) = beta_extremes(s) {
        v.extend([count(lo, None).min(count(hi, None)); 2]);
    }
    v
}

/// The runs of each seed, by increasing seed.
fn runs_by_seed(c: &Collected) -> Vec<Vec<&GrowthRun>> {
    seed_groups(&c.growth.iter().collect::<Vec<_>>())
}

/// The headline numbers of `s` (the summary of all of `c`) with seed-bootstrap intervals.
pub fn headline(c: &Collected, s: &Summary) -> Headline {
    headline_with(c, s, HEADLINE_RESAMPLES)
}

/// [`headline`] with `resamples` draws.
pub fn headline_with(c: &Collected, s: &Summary, resamples: usize) -> Headline {
    let phi = protocols_by_phi(c);
    let order: Vec<String> = phi.iter().map(|p| p.0.clone()).collect();
    let by_seed = runs_by_seed(c);
    // As for a cell's S: with fewer seeds a percentile interval has too few distinct draws.
    let resamples = if by_seed.len() < MIN_RUNS_FOR_INTERVAL {
        0
    } else {
        resamples
    };
    let base = numbers(s, s, &order);
    let mut draws: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); base.len()];
    let mut rng = rng_from_seed(fnv1a(b"headline seed bootstrap"));
    let mut draw = c.view();
    for _ in 0..resamples {
        draw.growth.clear();
        for _ in 0..by_seed.len() {
            draw.growth
                .extend(&by_seed[uniform_index(&mut rng, by_seed.len())]);
        }
        let v = numbers(&summarize_view(&draw, 0), s, &order);
        for (d, x) in draws.iter_mut().zip(v) {
            d.push(x);
        }
    }
    let seeds = seeds_behind(c, s, &order);
    debug_assert_eq!(seeds.len(), base.len());
    let mut est = (base.iter().zip(draws).zip(seeds)).map(|((&value, d), n)| {
        // A folder of 5 seeds may hold a curve of one: its draws would all repeat that seed.
        if n < MIN_RUNS_FOR_INTERVAL {
            estimate(value, Vec::new())
        } else {
            estimate(value, d)
        }
    });
    let mut h = Headline {
        resamples,
        seeds: by_seed.len(),
        ..Default::default()
    };
    for k in &s.curves {
        h.curves.push(CurveHeadline {
            beta: k.beta,
            curve: k.protocol.clone(),
            gamma: est.next().unwrap_or_default(),
            gamma_below_h_d: est.next().unwrap_or_default(),
            kb_star_over_h_d: est.next().unwrap_or_default(),
            straight_x: est.next().unwrap_or_default(),
            straight_over_h_d: est.next().unwrap_or_default(),
        });
    }
    for (beta, kb) in phi_rows(s, &order) {
        h.phi_trend.push(PhiTrend {
            beta,
            kb_n_m: kb,
            dense: phi[0].0.clone(),
            loose: phi[phi.len() - 1].0.clone(),
            phi_dense: phi[0].1,
            phi_loose: phi[phi.len() - 1].1,
            delta_s_rad: est.next().unwrap_or_default(),
        });
    }
    for k in &s.collapses {
        h.collapses.push(CollapseHeadline {
            beta: k.beta,
            ratio: est.next().unwrap_or_default(),
        });
    }
    if let Some((beta_low, beta_high)) = beta_extremes(s) {
        h.beta_contrast.push(BetaContrast {
            beta_low,
            beta_high,
            gamma_delta: est.next().unwrap_or_default(),
            gamma_below_h_d_delta: est.next().unwrap_or_default(),
        });
    }
    h
}

/// One headline number of two ensembles over their common runs.
#[derive(Clone, Debug)]
pub struct HeadlineDelta {
    /// Which number: the quantity, then its curve, β or K_b.
    pub label: String,
    pub a: f64,
    pub b: f64,
    /// B − A, with the percentile interval of the paired seed bootstrap: each draw resamples
    /// the common seeds once and takes the same seeds in A and in B, so the packing-to-packing
    /// spread both share cancels and what is left is the setting's effect and path branching.
    pub delta: Estimate,
}

/// The headline numbers of B against A over their common runs (same seed, protocol, β and
/// K_b): the change a setting makes to γ, K_b*/(H⟨d⟩), the straight threshold, the Φ trend and
/// the collapse, each with a paired seed-bootstrap interval (none below
/// [`MIN_RUNS_FOR_INTERVAL`] common seeds). Numbers undefined in both are left out.
pub fn paired_delta(a: &Collected, b: &Collected, resamples: usize) -> Vec<HeadlineDelta> {
    let key = |g: &GrowthRun| {
        (
            g.seed,
            g.protocol.clone(),
            g.beta.to_bits(),
            g.kb_n_m.to_bits(),
        )
    };
    let in_b: std::collections::HashSet<_> = b.growth.iter().map(key).collect();
    let in_a: std::collections::HashSet<_> = a.growth.iter().map(key).collect();
    let (mut va, mut vb) = (a.view(), b.view());
    va.growth.retain(|g| in_b.contains(&key(g)));
    vb.growth.retain(|g| in_a.contains(&key(g)));
    let order: Vec<String> = protocols_by_phi(a).into_iter().map(|p| p.0).collect();
    let (sa, sb) = (summarize_view(&va, 0), summarize_view(&vb, 0));
    let labels = labels(&sa, &order);
    let (na, nb) = (numbers(&sa, &sa, &order), numbers(&sb, &sa, &order));
    let (ga, gb) = (seed_groups(&va.growth), seed_groups(&vb.growth));
    let resamples = if ga.len() < MIN_RUNS_FOR_INTERVAL {
        0
    } else {
        resamples
    };
    let mut draws: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); na.len()];
    let mut rng = rng_from_seed(fnv1a(b"headline paired seed bootstrap"));
    let (mut da, mut db) = (a.view(), b.view());
    for _ in 0..resamples {
        da.growth.clear();
        db.growth.clear();
        for _ in 0..ga.len() {
            let i = uniform_index(&mut rng, ga.len());
            da.growth.extend(&ga[i]);
            db.growth.extend(&gb[i]);
        }
        let x = numbers(&summarize_view(&da, 0), &sa, &order);
        let y = numbers(&summarize_view(&db, 0), &sa, &order);
        for (d, (x, y)) in draws.iter_mut().zip(x.into_iter().zip(y)) {
            d.push(y - x);
        }
    }
    labels
        .into_iter()
        .zip(na.into_iter().zip(nb))
        .zip(draws)
        .filter(|((_, (x, y)), _)| x.is_finite() || y.is_finite())
        .map(|((label, (x, y)), d)| HeadlineDelta {
            label,
            a: x,
            b: y,
            delta: estimate(y - x, d),
        })
        .collect()
}

/// The runs of a view grouped by seed, by increasing seed.
fn seed_groups<'a>(runs: &[&'a GrowthRun]) -> Vec<Vec<&'a GrowthRun>> {
    let mut seeds: Vec<u64> = runs.iter().map(|g| g.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    seeds
        .iter()
        .map(|&s| runs.iter().filter(|g| g.seed == s).copied().collect())
        .collect()
}

/// Names of the entries of [`numbers`] with `base` as the base, in its order.
fn labels(base: &Summary, order: &[String]) -> Vec<String> {
    let mut v = Vec::new();
    for k in &base.curves {
        let c = format!("β = {}, {}", k.beta, k.protocol);
        v.push(format!("γ ({c})"));
        v.push(format!("γ for K_b ≤ H⟨d⟩ ({c})"));
        v.push(format!("K_b*/(H⟨d⟩) ({c})"));
        v.push(format!("straight above x ({c})"));
        v.push(format!("straight above K_b/(H⟨d⟩) ({c})"));
    }
    for (beta, kb) in phi_rows(base, order) {
        v.push(if kb.is_finite() {
            format!("S(Φ max) − S(Φ min) (β = {beta}, K_b = {kb:.3e} N m)")
        } else {
            format!("S(Φ max) − S(Φ min), mean over K_b (β = {beta})")
        });
    }
    for k in &base.collapses {
        v.push(format!("collapse ratio (β = {})", k.beta));
    }
    if let Some((lo, hi)) = beta_extremes(base) {
        v.push(format!("γ(β = {hi}) − γ(β = {lo}), collapsed"));
        v.push(format!(
            "γ(β = {hi}) − γ(β = {lo}) for K_b ≤ H⟨d⟩, collapsed"
        ));
    }
    v
}

/// The percentile interval at [`LEVEL`] of the finite draws.
fn estimate(value: f64, mut draws: Vec<f64>) -> Estimate {
    let total = draws.len();
    draws.retain(|x| x.is_finite());
    draws.sort_by(f64::total_cmp);
    let alpha = 0.5 * (1.0 - LEVEL);
    Estimate {
        value,
        lo: quantile_sorted(&draws, alpha),
        hi: quantile_sorted(&draws, 1.0 - alpha),
        undefined: total - draws.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aggregate::testutil::run;
    use crate::aggregate::{PackingRun, summarize, summarize_with};
    use crate::analysis::stats::standard_normal;

    const KBS: [f64; 6] = [1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1];

    /// Seeds × {dense, loose} × [`KBS`]: S = f(seed) · 0.5 (K_b/1e-6)^-γ, H set per protocol.
    fn ensemble(gamma: f64, seed_factor: impl Fn(u64) -> f64, seeds: u64) -> Collected {
        let mut c = Collected {
            protocols: vec!["dense".into(), "loose".into()],
            betas: vec![1.54],
            kbs: KBS.to_vec(),
            seeds: (1..=seeds).collect(),
            ..Default::default()
        };
        for seed in 1..=seeds {
            for (protocol, phi, scale, h) in [("dense", 0.84, 1.2, 0.2), ("loose", 0.80, 1.0, 0.1)]
            {
                c.packings.push(PackingRun {
                    id: format!("p{seed}{protocol}"),
                    seed,
                    protocol: protocol.into(),
                    packing_fraction: phi,
                    mean_diameter_m: 1e-3,
                    wall_time_s: 0.0,
                });
                for kb in KBS {
                    let a = scale * seed_factor(seed) * 0.5 * (kb / 1e-6f64).powf(-gamma);
                    c.growth.push(run(seed, protocol, kb, a, h));
                }
            }
        }
        c.planned = c.growth.len();
        c
    }

    /// Six seeds at β = 1.54 and only seed 1 at β = 0.86: the β = 1.54 numbers get intervals,
    /// every number read from β = 0.86 (its curves, collapse and the β contrast) gets none. A
    /// draw lacking seed 1 has no β = 0.86 curve and a draw with it repeats it: the interval
    /// would be the one value.
    #[test]
    fn a_curve_with_fewer_seeds_than_the_folder_gets_no_interval() {
        let mut c = ensemble(0.2, |seed| 1.0 + 0.1 * seed as f64, 6);
        let lone: Vec<GrowthRun> = (c.growth.iter())
            .filter(|g| g.seed == 1)
            .map(|g| GrowthRun {
                id: format!("{}-b086", g.id),
                beta: 0.86,
                ..g.clone()
            })
            .collect();
        c.growth.extend(lone);
        c.betas = vec![0.86, 1.54];
        let s = summarize(&c);
        let h = &s.headline;
        assert_eq!(h.seeds, 6);
        let has = |e: &Estimate| e.lo.is_finite() && e.hi.is_finite();
        for k in &h.curves {
            assert_eq!(has(&k.gamma), k.beta == 1.54, "{k:?}");
            assert!(k.gamma.value.is_finite(), "the value stays: {k:?}");
        }
        for k in &h.collapses {
            assert_eq!(has(&k.ratio), k.beta == 1.54, "{k:?}");
        }
        assert!(!h.beta_contrast.is_empty());
        assert!(h.beta_contrast.iter().all(|b| !has(&b.gamma_delta)));
    }

    #[test]
    fn identical_seeds_give_the_exact_gamma_and_a_degenerate_interval() {
        // A pure power law (no break: the two-regime fit may still place one; γ is the same on
        // either side), every seed alike: every draw equals the full sample.
        let c = ensemble(0.2, |_| 1.0, 6);
        let s = summarize(&c);
        let h = &s.headline;
        assert_eq!((h.resamples, h.seeds), (HEADLINE_RESAMPLES, 6));
        let dense = h.curves.iter().find(|k| k.curve == "dense").unwrap();
        assert!((dense.gamma.value - 0.2).abs() < 1e-9, "{:?}", dense.gamma);
        assert!((dense.gamma.hi - dense.gamma.lo).abs() < 1e-9);
        // Dense S is 1.2 × loose S at every K_b: ΔS = 0.2 S_loose, S_loose = 0.5 (kb/1e-6)^-0.2.
        for t in h.phi_trend.iter().filter(|t| t.kb_n_m.is_finite()) {
            let want = 0.2 * 0.5 * (t.kb_n_m / 1e-6f64).powf(-0.2);
            assert!((t.delta_s_rad.value - want).abs() < 1e-9, "{t:?}");
        }
        assert_eq!(
            (h.phi_trend[0].dense.as_str(), h.phi_trend[0].loose.as_str()),
            ("dense", "loose")
        );
        // Raw K_b: ln S_dense − ln S_loose = ln 1.2 at every K_b. Against K_b/(H⟨d⟩), H_dense =
        // 2 H_loose moves the dense curve by 1/2 in x; along S ∝ x^−0.2 that is a factor 2^−0.2
        // in S, so the gap becomes ln 1.2 − 0.2 ln 2 and the ratio of the squared gaps follows.
        let want = ((1.2f64.ln() - 0.2 * 2f64.ln()) / 1.2f64.ln()).powi(2);
        let got = h.collapses[0].ratio.value;
        assert!(
            (got - want).abs() < 1e-9,
            "collapse ratio {got}, want {want}"
        );
    }

    #[test]
    fn paired_delta_cancels_the_seed_spread_both_share() {
        // B is A with every θ scaled by 1.5 (so every S by 1.5) on seed-scattered ensembles:
        // γ (a log-log slope) and the breaks are unchanged in every draw, so Δγ is 0 with a
        // zero-width interval only if each draw takes the same seeds in A and B; the Φ trend
        // scales by 1.5, so its change is 0.5 × A's trend.
        let scatter = |seed: u64| 1.0 + 0.3 * (seed as f64).sin();
        let a = ensemble(0.2, scatter, 6);
        let mut b = a.clone();
        for g in &mut b.growth {
            for t in g.phase_theta_rad.iter_mut().flatten() {
                *t *= 1.5;
            }
        }
        let d = paired_delta(&a, &b, 200);
        let sa = summarize_with(&a, 0);
        let order: Vec<String> = protocols_by_phi(&a).into_iter().map(|p| p.0).collect();
        assert_eq!(labels(&sa, &order).len(), numbers(&sa, &sa, &order).len());
        let find = |l: &str| {
            d.iter()
                .find(|x| x.label == l)
                .unwrap_or_else(|| panic!("{l}: {d:?}"))
        };
        let g = find("γ (β = 1.54, dense)");
        assert!(
            g.delta.value.abs() < 1e-9 && g.delta.lo.abs() < 1e-9 && g.delta.hi.abs() < 1e-9,
            "{g:?}"
        );
        let t = find("S(Φ max) − S(Φ min), mean over K_b (β = 1.54)");
        assert!(
            (t.delta.value - 0.5 * t.a).abs() < 1e-9 && t.a > 0.0,
            "{t:?}"
        );
        assert!(
            t.delta.hi > t.delta.lo,
            "the trend's change varies with the seeds drawn: {t:?}"
        );
    }

    /// β = 0.86 with S ∝ K_b^−0.2 and β = 1.54 with K_b^−0.3, both protocols alike (so each
    /// collapsed curve is one pure power law), every seed scaled by its own factor in both β:
    /// γ(1.54) − γ(0.86) is 0.1 in every draw, both ways of fitting, with a zero-width interval;
    /// with one β there is no contrast.
    #[test]
    fn beta_contrast_is_the_difference_of_the_exponents() {
        let scatter = |seed: u64| 1.0 + 0.3 * (seed as f64).sin();
        let mut c = Collected {
            protocols: vec!["dense".into(), "loose".into()],
            betas: vec![0.86, 1.54],
            kbs: KBS.to_vec(),
            seeds: (1..=6).collect(),
            ..Default::default()
        };
        for seed in 1..=6u64 {
            for protocol in ["dense", "loose"] {
                c.packings.push(PackingRun {
                    id: format!("p{seed}{protocol}"),
                    seed,
                    protocol: protocol.into(),
                    packing_fraction: 0.82,
                    mean_diameter_m: 1e-3,
                    wall_time_s: 0.0,
                });
                for (beta, gamma) in [(0.86, 0.2), (1.54, 0.3)] {
                    for kb in KBS {
                        let a = scatter(seed) * 0.5 * (kb / 1e-6f64).powf(-gamma);
                        let mut g = run(seed, protocol, kb, a, 0.1);
                        g.beta = beta;
                        g.id = format!("{}b{beta}", g.id);
                        c.growth.push(g);
                    }
                }
            }
        }
        c.planned = c.growth.len();
        let h = summarize(&c).headline;
        let b = &h.beta_contrast[0];
        assert_eq!((b.beta_low, b.beta_high), (0.86, 1.54));
        for e in [b.gamma_delta, b.gamma_below_h_d_delta] {
            assert!((e.value - 0.1).abs() < 1e-9, "{e:?}");
            assert!(
                (e.lo - 0.1).abs() < 1e-9 && (e.hi - 0.1).abs() < 1e-9,
                "{e:?}"
            );
        }
        let one = summarize(&ensemble(0.2, scatter, 6)).headline;
        assert!(one.beta_contrast.is_empty());
    }

    #[test]
    fn straight_threshold_of_a_power_law() {
        // S = 0.5 (K_b/1e-6)^-0.2 reaches 0.05 at K_b = 1e-6 · 10^(1/0.2) = 0.1: at the last
        // point, so use γ = 0.25: 1e-6 · 10^4 = 1e-2, inside the range (loose curve, scale 1).
        let c = ensemble(0.25, |_| 1.0, 3);
        let h = headline(&c, &summarize_with(&c, 0));
        // 3 seeds: the value, but no interval (too few distinct draws).
        assert_eq!(h.resamples, 0);
        let loose = h.curves.iter().find(|k| k.curve == "loose").unwrap();
        assert!(
            (loose.straight_x.value / 1e-2 - 1.0).abs() < 1e-9,
            "{:?}",
            loose.straight_x
        );
    }

    #[test]
    fn seed_bootstrap_interval_of_gamma_covers_the_truth() {
        // 20 synthetic ensembles of 10 seeds: each (seed, K_b) cell's S scattered by a
        // log-normal factor (σ = 0.2), true γ = 0.3. A 95 % interval should cover 0.3 in about
        // 19 of 20 (the percentile bootstrap under-covers a little at 10 seeds); ≤ 14 would
        // be a broken resampling (e.g. draws that ignore the seeds, giving zero width).
        let mut rng = rng_from_seed(42);
        let mut covered = 0;
        for _ in 0..20 {
            let noise: Vec<f64> = (0..10 * 2 * KBS.len())
                .map(|_| (0.2 * standard_normal(&mut rng)).exp())
                .collect();
            let mut c = ensemble(0.3, |_| 1.0, 10);
            for (g, f) in c.growth.iter_mut().zip(&noise) {
                for t in g.phase_theta_rad.iter_mut().flatten() {
                    *t *= f;
                }
            }
            let h = headline_with(&c, &summarize_with(&c, 0), 200);
            let g = h.curves.iter().find(|k| k.curve == "dense").unwrap().gamma;
            assert!(g.hi > g.lo, "{g:?}");
            covered += usize::from(g.lo <= 0.3 && g.hi >= 0.3);
        }
        assert!(covered >= 15, "covered {covered} of 20");
    }

    #[test]
    fn straight_crossing_interpolates_in_log_log() {
        // S = 0.5 (x/1e-5)^-1: S = 0.05 at x = 1e-4 exactly; points at 1e-5, 3e-5, 3e-4.
        let x = [1e-5, 3e-5, 3e-4];
        let s: Vec<f64> = x.iter().map(|&x| 0.5 * 1e-5 / x).collect();
        let xs = straight_crossing(&x, &s);
        assert!((xs / 1e-4 - 1.0).abs() < 1e-12, "{xs}");
    }

    #[test]
    fn straight_crossing_takes_the_last_fall_and_needs_one() {
        // Falls below, rises above again, falls for good between the 3rd and 4th points.
        let x = [1.0, 10.0, 100.0, 1000.0];
        let s = [0.2, 0.04, 0.1, 0.01];
        let xs = straight_crossing(&x, &s);
        assert!(xs > 100.0 && xs < 1000.0, "{xs}");
        assert!(straight_crossing(&x, &[0.2, 0.1, 0.09, 0.06]).is_nan());
        assert!(straight_crossing(&x, &[0.04, 0.03, 0.02, 0.01]).is_nan());
    }

    #[test]
    fn estimate_drops_undefined_draws_and_brackets() {
        let e = estimate(2.0, vec![1.0, f64::NAN, 3.0, 2.0, 2.5]);
        assert_eq!(e.undefined, 1);
        assert!(e.lo <= 2.0 && e.hi >= 2.0 && e.lo >= 1.0 && e.hi <= 3.0);
    }
}
