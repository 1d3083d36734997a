//! Grain diameters "uniform in area fraction" on [d_min, d_max] (Voivret et al., PRE 76, 021301):
//! equal solid area per diameter interval, so in 2D the number density is
//!
//!   f(d) = d_min d_max / ((d_max − d_min) d²),   F(d) = d_max (d − d_min) / (d (d_max − d_min)),
//!
//! sampled exactly by inverse CDF: d = d_min d_max / (d_max − u (d_max − d_min)), u ∈ [0, 1).
//! Number mean ⟨d⟩ = d_min d_max ln(d_max/d_min) / (d_max − d_min); ⟨d²⟩ = d_min d_max.

use rand_xoshiro::rand_core::Rng;

/// The size distribution, diameters in m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SizeDistribution {
    pub d_min_m: f64,
    pub d_max_m: f64,
}

/// A uniform double in [0, 1) from the top 53 bits of a u64.
pub fn unit_f64(rng: &mut impl Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

impl SizeDistribution {
    /// Cumulative distribution F(d) of the number density.
    pub fn cdf(&self, d: f64) -> f64 {
        let (a, b) = (self.d_min_m, self.d_max_m);
        if d <= a {
            0.0
        } else if d >= b || b == a {
            1.0
        } else {
            b * (d - a) / (d * (b - a))
        }
    }

    /// Inverse CDF.
    pub fn quantile(&self, u: f64) -> f64 {
        let (a, b) = (self.d_min_m, self.d_max_m);
        a * b / (b - u * (b - a))
    }

    /// n diameters from the seeded stream.
    pub fn sample(&self, n: usize, rng: &mut impl Rng) -> Vec<f64> {
        (0..n).map(|_| self.quantile(unit_f64(rng))).collect()
    }

    /// Number mean diameter ⟨d⟩, m (the ⟨d⟩ used to normalise lengths throughout).
    pub fn mean_diameter(&self) -> f64 {
        let (a, b) = (self.d_min_m, self.d_max_m);
        if (b - a).abs() < 1e-15 * b {
            a
        } else {
            a * b * (b / a).ln() / (b - a)
        }
    }

    /// Mean squared diameter ⟨d²⟩ = d_min d_max, m².
    pub fn mean_square_diameter(&self) -> f64 {
        self.d_min_m * self.d_max_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::SeedableRng;

    /// Kolmogorov-Smirnov: sampled diameters against the analytic CDF. The critical value at
    /// significance 0.001 is 1.949/sqrt(n); several seeds must all pass.
    #[test]
    fn ks_test_against_analytic_cdf() {
        let dist = SizeDistribution {
            d_min_m: 0.002,
            d_max_m: 0.004,
        };
        for seed in 0..5 {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let mut d = dist.sample(5000, &mut rng);
            d.sort_by(f64::total_cmp);
            let n = d.len() as f64;
            let mut dmax: f64 = 0.0;
            for (k, &x) in d.iter().enumerate() {
                let f = dist.cdf(x);
                dmax = dmax
                    .max((f - k as f64 / n).abs())
                    .max(((k + 1) as f64 / n - f).abs());
            }
            assert!(dmax < 1.949 / n.sqrt(), "seed {seed}: KS statistic {dmax}");
        }
    }

    /// The KS test must reject a wrong distribution (uniform in number), or it cannot fail.
    #[test]
    fn ks_test_rejects_uniform_number_density() {
        let dist = SizeDistribution {
            d_min_m: 0.002,
            d_max_m: 0.004,
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut d: Vec<f64> = (0..5000)
            .map(|_| 0.002 + 0.002 * unit_f64(&mut rng))
            .collect();
        d.sort_by(f64::total_cmp);
        let n = d.len() as f64;
        let stat = d
            .iter()
            .enumerate()
            .map(|(k, &x)| (dist.cdf(x) - k as f64 / n).abs())
            .fold(0.0, f64::max);
        assert!(stat > 1.949 / n.sqrt());
    }

    /// Moments from the design notes: ⟨d⟩ = 4 ln 2 mm and ⟨d²⟩ = 8 mm² for [2, 4] mm,
    /// checked against a numerical integral of d f(d).
    #[test]
    fn mean_diameter_matches_numerical_integral() {
        let dist = SizeDistribution {
            d_min_m: 0.002,
            d_max_m: 0.004,
        };
        assert!((dist.mean_diameter() - 0.004 * 2f64.ln()).abs() < 1e-15);
        let n = 100_000;
        let h = 0.002 / n as f64;
        let mut m1 = 0.0;
        let mut m2 = 0.0;
        for k in 0..n {
            let d = 0.002 + (k as f64 + 0.5) * h;
            let f = 0.002 * 0.004 / (0.002 * d * d);
            m1 += d * f * h;
            m2 += d * d * f * h;
        }
        assert!((m1 - dist.mean_diameter()).abs() / m1 < 1e-8);
        assert!((m2 - dist.mean_square_diameter()).abs() / m2 < 1e-8);
    }
}
