//! Ensemble statistics: histograms and probability densities, mean ± standard error, percentile
//! bootstrap confidence intervals, and seeded random-number helpers.
//!
//! All randomness goes through [`Xoshiro256PlusPlus`] seeded from a `u64`, so every result is
//! reproducible from its seed. Functions never panic on empty input: they return NaN (or empty
//! vectors) as documented on each.

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::{Rng, SeedableRng};

/// The deterministic generator used throughout the analysis, seeded from `seed`
/// (`Xoshiro256PlusPlus::seed_from_u64`, which expands the seed with SplitMix64).
pub fn rng_from_seed(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

/// A uniform sample in [0, 1) with 53 random bits.
pub fn uniform01(rng: &mut impl Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A uniform index in 0..n (n > 0), by the multiply-shift method (bias < n / 2⁶⁴).
pub fn uniform_index(rng: &mut impl Rng, n: usize) -> usize {
    ((rng.next_u64() as u128 * n as u128) >> 64) as usize
}

/// A standard normal sample N(0, 1) by the Box–Muller transform (one of the pair is used).
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    // 1 − u ∈ (0, 1], so the logarithm is finite.
    let u1 = 1.0 - uniform01(rng);
    let u2 = uniform01(rng);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Histogram of `values` over [lo, hi] in `bins` equal bins.
///
/// Returns (edges, counts): `bins + 1` edges lo, lo + h, …, hi and `bins` counts. Bin k holds
/// values in [edge_k, edge_{k+1}); the last bin also holds values equal to `hi`. Values outside
/// [lo, hi] and NaNs are not counted. Returns two empty vectors when `bins == 0` or the range is
/// not finite with lo < hi.
pub fn histogram(values: &[f64], lo: f64, hi: f64, bins: usize) -> (Vec<f64>, Vec<usize>) {
    if bins == 0 || !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return (Vec::new(), Vec::new());
    }
    let h = (hi - lo) / bins as f64;
    let mut edges: Vec<f64> = (0..=bins).map(|k| lo + h * k as f64).collect();
    edges[bins] = hi;
    let mut counts = vec![0usize; bins];
    for &v in values {
        if !(v >= lo && v <= hi) {
            continue;
        }
        let k = (((v - lo) / h) as usize).min(bins - 1);
        counts[k] += 1;
    }
    (edges, counts)
}

/// Probability density per bin from a histogram: counts_k / (N · width_k), with N the total of
/// `counts` (values that fell inside the range), so the density integrates to 1 over [lo, hi]
/// (unit: 1 / unit of the values). All NaN when N = 0; empty when `edges.len() != counts.len() + 1`.
pub fn density(edges: &[f64], counts: &[usize]) -> Vec<f64> {
    if edges.len() != counts.len() + 1 {
        return Vec::new();
    }
    let total: usize = counts.iter().sum();
    counts
        .iter()
        .zip(edges.windows(2))
        .map(|(&c, e)| {
            if total == 0 {
                f64::NAN
            } else {
                c as f64 / (total as f64 * (e[1] - e[0]))
            }
        })
        .collect()
}

/// [`histogram`] followed by [`density`]: (edges, probability density per bin).
pub fn histogram_density(values: &[f64], lo: f64, hi: f64, bins: usize) -> (Vec<f64>, Vec<f64>) {
    let (edges, counts) = histogram(values, lo, hi, bins);
    let d = density(&edges, &counts);
    (edges, d)
}

/// (mean, standard error of the mean) = (x̄, s / √n) with s the sample standard deviation
/// (n − 1 denominator). (NaN, NaN) for an empty slice; the standard error is NaN for n = 1.
pub fn mean_std_err(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let m = values.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (m, f64::NAN);
    }
    let ss: f64 = values.iter().map(|v| (v - m) * (v - m)).sum();
    (m, (ss / (n - 1) as f64).sqrt() / (n as f64).sqrt())
}

/// The p-quantile (0 ≤ p ≤ 1) of already *sorted* data, linearly interpolated between order
/// statistics (Hyndman–Fan type 7, as R's default). NaN for empty data or p outside [0, 1].
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() || !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * p;
    let i = h.floor() as usize;
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + (h - i as f64) * (sorted[j] - sorted[i])
}

/// Percentile-bootstrap confidence interval of `statistic` at confidence `level` (e.g. 0.9).
///
/// Returns (estimate, lo, hi): the estimate is `statistic(samples)`; `resamples` data sets of
/// the same size are drawn with replacement (Xoshiro256++ from `seed`), and lo / hi are the
/// (1 − level)/2 and (1 + level)/2 quantiles ([`quantile_sorted`]) of their statistics.
/// Non-finite bootstrap statistics are discarded. All three are NaN for empty `samples`,
/// `resamples == 0` or `level` outside (0, 1); lo and hi are NaN if every bootstrap statistic
/// was non-finite.
///
/// The percentile interval of a mean under-covers slightly for small n (its width is that of a
/// normal interval with the plug-in variance, missing both the t-quantile and the n/(n − 1)
/// factors: about 87 % actual coverage for a nominal 90 % at n = 20).
pub fn bootstrap_ci<F>(
    samples: &[f64],
    statistic: F,
    level: f64,
    resamples: usize,
    seed: u64,
) -> (f64, f64, f64)
where
    F: Fn(&[f64]) -> f64,
{
    let nan = (f64::NAN, f64::NAN, f64::NAN);
    if samples.is_empty() || resamples == 0 || !(level > 0.0 && level < 1.0) {
        return nan;
    }
    let estimate = statistic(samples);
    let mut rng = rng_from_seed(seed);
    let n = samples.len();
    let mut buf = vec![0.0; n];
    let mut stats: Vec<f64> = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        for b in buf.iter_mut() {
            *b = samples[uniform_index(&mut rng, n)];
        }
        let s = statistic(&buf);
        if s.is_finite() {
            stats.push(s);
        }
    }
    stats.sort_by(f64::total_cmp);
    let alpha = 0.5 * (1.0 - level);
    (
        estimate,
        quantile_sorted(&stats, alpha),
        quantile_sorted(&stats, 1.0 - alpha),
    )
}

/// Two-sided p-value of the paired sign-flip (permutation) test of "the differences are
/// symmetric about 0": the share of the 2ⁿ sign assignments whose |mean| is at least the
/// observed |mean|. Exact for n ≤ [`SIGN_FLIP_EXACT_MAX`]; above, `SIGN_FLIP_DRAWS` random
/// assignments from a fixed seed (deterministic) plus the observed one. NaN for n = 0.
/// Distribution-free, so it suits S differences, which are far from normal for few seeds.
pub fn sign_flip_p_value(diffs: &[f64]) -> f64 {
    let n = diffs.len();
    if n == 0 || diffs.iter().any(|d| !d.is_finite()) {
        return f64::NAN;
    }
    let observed = diffs.iter().sum::<f64>().abs();
    // Sums equal to the observed up to round-off count as "at least as extreme".
    let tol = 1e-12 * diffs.iter().map(|d| d.abs()).sum::<f64>();
    let flipped_sum = |mask: u64| -> f64 {
        diffs
            .iter()
            .enumerate()
            .map(|(i, d)| if mask >> i & 1 == 1 { -d } else { *d })
            .sum::<f64>()
    };
    if n <= SIGN_FLIP_EXACT_MAX {
        let total = 1u64 << n;
        let hits = (0..total)
            .filter(|&m| flipped_sum(m).abs() >= observed - tol)
            .count();
        return hits as f64 / total as f64;
    }
    let mut rng = rng_from_seed(0x5167_f11b);
    let mut hits = 1usize; // the observed assignment itself
    for _ in 0..SIGN_FLIP_DRAWS {
        let s: f64 = diffs
            .iter()
            .map(|d| if uniform01(&mut rng) < 0.5 { -d } else { *d })
            .sum();
        if s.abs() >= observed - tol {
            hits += 1;
        }
    }
    hits as f64 / (SIGN_FLIP_DRAWS + 1) as f64
}

/// Largest n for which [`sign_flip_p_value`] enumerates all 2ⁿ assignments.
pub const SIGN_FLIP_EXACT_MAX: usize = 20;
/// Random assignments of [`sign_flip_p_value`] above [`SIGN_FLIP_EXACT_MAX`].
pub const SIGN_FLIP_DRAWS: usize = 200_000;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_flip_p_values_match_hand_enumeration() {
        // ±1 ± 2 ± 3 takes 6, 4, 2, 0, 0, −2, −4, −6: only ±6 reach |6|, so p = 2/8.
        assert_eq!(sign_flip_p_value(&[1.0, 2.0, 3.0]), 0.25);
        // A mean of exactly zero is reached by every assignment.
        assert_eq!(sign_flip_p_value(&[1.0, -1.0]), 1.0);
        // Order and overall sign do not matter.
        assert_eq!(
            sign_flip_p_value(&[3.0, -1.0, 2.0]),
            sign_flip_p_value(&[-2.0, 1.0, -3.0])
        );
        assert!(sign_flip_p_value(&[]).is_nan());
        // Above the exact limit: 24 equal differences, exact p = 2/2²⁴; the Monte-Carlo estimate
        // is bounded by (1 + a few hits)/(draws + 1).
        let p = sign_flip_p_value(&[1.0; 24]);
        assert!(p > 0.0 && p < 1e-4, "{p}");
        let alternating: Vec<f64> = (0..30)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        assert_eq!(sign_flip_p_value(&alternating), 1.0);
    }

    #[test]
    fn sign_flip_test_holds_its_level_under_the_null() {
        // Differences symmetric about 0: P(p ≤ 0.05) ≤ 0.05 for an exact permutation test. 2000
        // replicates of n = 8 normal differences: binomial standard error 0.005.
        let mut rng = rng_from_seed(11);
        let reps = 2000;
        let rejected = (0..reps)
            .filter(|_| {
                let d: Vec<f64> = (0..8).map(|_| standard_normal(&mut rng)).collect();
                sign_flip_p_value(&d) <= 0.05
            })
            .count() as f64
            / reps as f64;
        assert!(rejected < 0.065 && rejected > 0.02, "{rejected}");
        // And it has power: a shift of 1.5 standard deviations is found most of the time.
        let found = (0..200)
            .filter(|_| {
                let d: Vec<f64> = (0..8).map(|_| 1.5 + standard_normal(&mut rng)).collect();
                sign_flip_p_value(&d) <= 0.05
            })
            .count();
        assert!(found > 150, "{found}");
    }

    fn plain_mean(x: &[f64]) -> f64 {
        x.iter().sum::<f64>() / x.len() as f64
    }

    #[test]
    fn rng_is_deterministic_and_uniform() {
        let mut a = rng_from_seed(7);
        let mut b = rng_from_seed(7);
        for _ in 0..10 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
        let mut r = rng_from_seed(1);
        let n = 100_000;
        let u: Vec<f64> = (0..n).map(|_| uniform01(&mut r)).collect();
        assert!(u.iter().all(|&x| (0.0..1.0).contains(&x)));
        // Mean 1/2 with sd 1/√(12 n) ≈ 9e-4.
        assert!((plain_mean(&u) - 0.5).abs() < 4e-3);
        let z: Vec<f64> = (0..n).map(|_| standard_normal(&mut r)).collect();
        let (m, se) = mean_std_err(&z);
        assert!(m.abs() < 5.0 * se);
        let var = z.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1) as f64;
        assert!((var - 1.0).abs() < 0.02); // sd of the variance estimate ≈ √(2/n) ≈ 0.0045
        let idx: Vec<usize> = (0..1000).map(|_| uniform_index(&mut r, 3)).collect();
        assert!(idx.iter().all(|&i| i < 3));
        assert!((0..3).all(|k| idx.contains(&k)));
    }

    #[test]
    fn histogram_counts_and_density() {
        let v = [0.0, 0.1, 0.25, 0.5, 0.99, 1.0, -0.1, 1.1, f64::NAN];
        let (e, c) = histogram(&v, 0.0, 1.0, 4);
        assert_eq!(e, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(c, vec![2, 1, 1, 2]);
        let d = density(&e, &c);
        assert_eq!(d.len(), 4);
        let integral: f64 = d
            .iter()
            .zip(e.windows(2))
            .map(|(d, w)| d * (w[1] - w[0]))
            .sum();
        assert!((integral - 1.0).abs() < 1e-12);
        assert!((d[0] - 2.0 / (6.0 * 0.25)).abs() < 1e-12);
        let (e2, d2) = histogram_density(&v, 0.0, 1.0, 4);
        assert_eq!((e2, d2), (e, d));
    }

    #[test]
    fn histogram_degenerate() {
        let (e, c) = histogram(&[], 0.0, 1.0, 3);
        assert_eq!(e.len(), 4);
        assert_eq!(c, vec![0, 0, 0]);
        assert!(density(&e, &c).iter().all(|d| d.is_nan()));
        assert_eq!(histogram(&[1.0], 0.0, 1.0, 0), (vec![], vec![]));
        assert_eq!(histogram(&[1.0], 1.0, 1.0, 3), (vec![], vec![]));
        assert_eq!(histogram(&[1.0], 0.0, f64::NAN, 3), (vec![], vec![]));
        assert!(density(&[0.0], &[1]).is_empty());
    }

    #[test]
    fn mean_std_err_known() {
        let (m, se) = mean_std_err(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert!((m - 5.0).abs() < 1e-12);
        // Sample variance 32/7.
        assert!((se - (32.0f64 / 7.0 / 8.0).sqrt()).abs() < 1e-12);
        let (m, se) = mean_std_err(&[3.0]);
        assert_eq!(m, 3.0);
        assert!(se.is_nan());
        let (m, se) = mean_std_err(&[]);
        assert!(m.is_nan() && se.is_nan());
    }

    #[test]
    fn quantiles() {
        let s = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile_sorted(&s, 0.0), 1.0);
        assert_eq!(quantile_sorted(&s, 1.0), 5.0);
        assert_eq!(quantile_sorted(&s, 0.5), 3.0);
        assert!((quantile_sorted(&s, 0.1) - 1.4).abs() < 1e-12);
        assert!(quantile_sorted(&[], 0.5).is_nan());
        assert!(quantile_sorted(&s, 1.5).is_nan());
    }

    #[test]
    fn bootstrap_degenerate_and_deterministic() {
        let (e, lo, hi) = bootstrap_ci(&[], plain_mean, 0.9, 100, 1);
        assert!(e.is_nan() && lo.is_nan() && hi.is_nan());
        assert!(bootstrap_ci(&[1.0], plain_mean, 1.0, 100, 1).0.is_nan());
        assert!(bootstrap_ci(&[1.0], plain_mean, 0.9, 0, 1).0.is_nan());
        assert_eq!(
            bootstrap_ci(&[2.5], plain_mean, 0.9, 50, 1),
            (2.5, 2.5, 2.5)
        );
        let x = [1.0, 3.0, 2.0, 8.0, 5.0];
        let a = bootstrap_ci(&x, plain_mean, 0.9, 500, 42);
        assert_eq!(a, bootstrap_ci(&x, plain_mean, 0.9, 500, 42));
        assert!(a.1 < a.0 && a.0 < a.2);
        assert!(a.1 >= 1.0 && a.2 <= 8.0);
    }

    /// Coverage of the 90 % percentile-bootstrap interval of the mean over 1000 synthetic normal
    /// data sets of size n = 20 (1000 resamples each).
    ///
    /// The percentile interval under-covers slightly for small n: it is ≈ x̄ ± z₀.₉₅ s √((n−1)/n)/√n
    /// (normal quantile and plug-in variance), whose exact coverage for normal data is
    /// c = P(|t₁₉| ≤ 1.6449 √(19/20)) ≈ 0.874, not 0.90 (a long seeded run gives 0.876). A band
    /// centred on the nominal 0.90 would be tested against the wrong expectation (and would fail
    /// for a sizeable fraction of seeds), so the honest test is: (i) the coverage lies within a
    /// binomial 3σ band around the predicted c; (ii) c itself is within 0.03 of nominal
    /// ("slight" under-coverage). Deterministic with fixed seeds.
    #[test]
    fn bootstrap_mean_coverage() {
        use crate::analysis::fit::student_t_cdf;
        let (trials, n, level) = (1000usize, 20usize, 0.9);
        let (mu, sigma) = (1.5, 0.7);
        let z95 = 1.644_853_626_951_472_2;
        let k = z95 * ((n - 1) as f64 / n as f64).sqrt();
        let predicted = 2.0 * student_t_cdf(k, (n - 1) as f64) - 1.0;
        assert!((predicted - 0.874).abs() < 0.002 && level - predicted < 0.03);
        let mut rng = rng_from_seed(2017);
        let mut covered = 0usize;
        for t in 0..trials {
            let x: Vec<f64> = (0..n)
                .map(|_| mu + sigma * standard_normal(&mut rng))
                .collect();
            let (_, lo, hi) = bootstrap_ci(&x, plain_mean, level, 1000, 1000 + t as u64);
            if lo <= mu && mu <= hi {
                covered += 1;
            }
        }
        let rate = covered as f64 / trials as f64;
        let band = 3.0 * (predicted * (1.0 - predicted) / trials as f64).sqrt();
        assert!(
            (rate - predicted).abs() <= band,
            "coverage {rate} outside {predicted} ± {band}"
        );
    }
}
