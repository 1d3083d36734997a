//! The study repeated on several packings: each setting judged by its mean error over the seeds
//! against the statistical error of a 10-seed cell.

use super::{Study, StudyConfig, StudyRun, run_study};
use crate::error::{Error, Result};

/// Seeds of the cell the discretisation error is compared with (the acceptance rule is stated
/// for a 10-seed cell).
pub const CELL_SEEDS: usize = 10;

/// One setting judged over the seeds' studies.
#[derive(Clone, Debug, PartialEq)]
pub struct SettingOverSeeds {
    pub setting: String,
    pub value: f64,
    /// Seeds where this setting ran (and stayed stable).
    pub seeds: usize,
    /// Mean over seeds of |ΔS| against the same seed's reference, and its standard error, rad.
    /// Paths branch after a few ⟨d⟩, so this measures path sensitivity (it stays near the seed
    /// spread of S however fine the setting), not a bias: reported, not used to judge.
    pub abs_delta_s_mean_rad: f64,
    pub abs_delta_s_stderr_rad: f64,
    /// Mean over seeds of the signed ΔS = S − S_ref (same packing), and its standard error, rad:
    /// the estimate of the setting's bias (its discretisation error) and how well it is known.
    pub delta_s_mean_rad: f64,
    pub delta_s_stderr_rad: f64,
    /// Mean over seeds of |ΔH|, N (NaN where no penetration test applies).
    pub abs_delta_h_mean_n: f64,
    /// Mean wall time of the growth run, s.
    pub wall_time_mean_s: f64,
}

/// The study repeated on several packings.
#[derive(Clone, Debug)]
pub struct SeedStudy {
    pub seeds: Vec<u64>,
    pub studies: Vec<Study>,
    pub settings: Vec<SettingOverSeeds>,
    /// Standard deviation over seeds of the reference S, / sqrt([`CELL_SEEDS`]): the standard
    /// error of a 10-seed cell's mean S, rad.
    pub s_cell_stderr_rad: f64,
    /// The same for H, N.
    pub h_cell_stderr_n: f64,
}

impl SettingOverSeeds {
    /// The acceptance rule: the estimated discretisation error (the mean signed ΔS over the
    /// seeds, a bias) is at most half the statistical error of a 10-seed cell.
    pub fn acceptable(&self, s_cell_stderr_rad: f64) -> bool {
        self.delta_s_mean_rad.abs() <= 0.5 * s_cell_stderr_rad
    }

    /// Stricter: the whole 95 % interval of the bias lies within ± half the 10-seed cell's
    /// statistical error (needs many seeds: the interval shrinks as 1/√seeds).
    pub fn resolved(&self, s_cell_stderr_rad: f64) -> bool {
        let hw = crate::analysis::fit::student_t_quantile(0.975, (self.seeds.max(2) - 1) as f64)
            * self.delta_s_stderr_rad;
        self.seeds >= 2 && self.delta_s_mean_rad.abs() + hw <= 0.5 * s_cell_stderr_rad
    }
}

/// Runs the study on each of `config.seeds` (a fresh packing per seed) and judges each setting
/// over them. `log` receives the per-run lines, prefixed with the seed.
pub fn run_study_over_seeds(config: StudyConfig, mut log: impl FnMut(&str)) -> Result<SeedStudy> {
    if config.seeds.len() < 2 {
        return Err(Error::input(
            "seeds",
            format!("{:?}", config.seeds),
            "needs at least 2 deposit seeds to judge a setting over packings",
        ));
    }
    let mut studies = Vec::new();
    for &seed in &config.seeds {
        let mut c = config.clone();
        c.seeds = Vec::new();
        c.deposit.seed = seed;
        studies.push(run_study(c, |l| log(&format!("seed {seed}: {l}")))?);
    }
    Ok(summarize_over_seeds(config.seeds.clone(), studies))
}

/// Per-setting means over the seeds' studies and the 10-seed cell's statistical errors.
pub fn summarize_over_seeds(seeds: Vec<u64>, studies: Vec<Study>) -> SeedStudy {
    use crate::analysis::stats::mean_std_err;
    let mut keys: Vec<(String, f64)> = Vec::new();
    for st in &studies {
        for r in &st.runs {
            if !keys.iter().any(|(k, v)| *k == r.setting && *v == r.value) {
                keys.push((r.setting.clone(), r.value));
            }
        }
    }
    let settings = keys
        .into_iter()
        .map(|(setting, value)| {
            let with_ref: Vec<(&StudyRun, f64)> = studies
                .iter()
                .flat_map(|st| {
                    let s_ref = st.reference().shape_parameter_rad;
                    st.runs.iter().map(move |r| (r, s_ref))
                })
                .filter(|(r, _)| r.setting == setting && r.value == value)
                .collect();
            let runs: Vec<&StudyRun> = with_ref.iter().map(|(r, _)| *r).collect();
            let ds: Vec<f64> = runs.iter().map(|r| r.abs_delta_s_rad).collect();
            let (m, se) = mean_std_err(&ds);
            let signed: Vec<f64> = with_ref
                .iter()
                .map(|(r, s_ref)| r.shape_parameter_rad - s_ref)
                .collect();
            let (bias, bias_se) = mean_std_err(&signed);
            let dh: Vec<f64> = runs
                .iter()
                .filter_map(|r| r.h)
                .map(|h| h.abs_delta_h_n)
                .collect();
            let wall: Vec<f64> = runs.iter().map(|r| r.wall_time_s).collect();
            SettingOverSeeds {
                setting,
                value,
                seeds: runs.len(),
                abs_delta_s_mean_rad: m,
                abs_delta_s_stderr_rad: se,
                delta_s_mean_rad: bias,
                delta_s_stderr_rad: bias_se,
                abs_delta_h_mean_n: mean_std_err(&dh).0,
                wall_time_mean_s: mean_std_err(&wall).0,
            }
        })
        .collect();
    let sd_over_cell = |v: Vec<f64>| {
        let (_, se) = mean_std_err(&v); // s/√n
        se * (v.len() as f64).sqrt() / (CELL_SEEDS as f64).sqrt()
    };
    let s_ref: Vec<f64> = studies
        .iter()
        .map(|s| s.reference().shape_parameter_rad)
        .collect();
    let h_ref: Vec<f64> = studies
        .iter()
        .filter_map(|s| s.reference().h)
        .map(|h| h.h_n)
        .collect();
    SeedStudy {
        seeds,
        s_cell_stderr_rad: sd_over_cell(s_ref),
        h_cell_stderr_n: sd_over_cell(h_ref),
        studies,
        settings,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(s_ref: f64, deltas: &[(&str, f64, f64)]) -> Study {
        let mut runs = vec![StudyRun {
            setting: "reference".into(),
            shape_parameter_rad: s_ref,
            wall_time_s: 4.0,
            ..Default::default()
        }];
        runs.extend(deltas.iter().map(|&(k, v, d)| StudyRun {
            setting: k.into(),
            value: v,
            shape_parameter_rad: s_ref + d,
            abs_delta_s_rad: d.abs(),
            wall_time_s: 1.0,
            ..Default::default()
        }));
        Study {
            config: StudyConfig::default(),
            mean_diameter_m: 1e-3,
            automatic_inertia_scale: 1.0,
            depth_over_dmax: 10.0,
            runs,
            unstable: Vec::new(),
        }
    }

    #[test]
    fn a_setting_that_only_reshuffles_paths_has_no_bias() {
        // Paths branch: ΔS of ±0.3 rad on each seed, but they cancel over the seeds. The mean
        // |ΔS| (0.3) is far above half the cell's statistical error; the bias (0) is not.
        let st = vec![
            study(0.2, &[("growth_rate_m_s", 0.04, 0.3)]),
            study(0.9, &[("growth_rate_m_s", 0.04, -0.3)]),
            study(0.5, &[("growth_rate_m_s", 0.04, 0.3)]),
            study(0.6, &[("growth_rate_m_s", 0.04, -0.3)]),
        ];
        let s = summarize_over_seeds(vec![1, 2, 3, 4], st);
        let r = &s
            .settings
            .iter()
            .find(|r| r.setting == "growth_rate_m_s")
            .unwrap();
        assert!((r.abs_delta_s_mean_rad - 0.3).abs() < 1e-12);
        assert!(r.delta_s_mean_rad.abs() < 1e-12);
        // sd of ±0.3 (n − 1 = 3): 0.3·√(4/3); its standard error over 4 seeds: 0.3/√3.
        assert!((r.delta_s_stderr_rad - 0.3 / 3f64.sqrt()).abs() < 1e-12);
        assert!(r.acceptable(s.s_cell_stderr_rad));
        assert!(
            !r.resolved(s.s_cell_stderr_rad),
            "4 seeds cannot resolve it"
        );
    }

    #[test]
    fn settings_are_judged_on_the_mean_over_seeds_against_a_ten_seed_cell() {
        // Reference S over three seeds: 0.2, 0.4, 0.6 (sd 0.2): a 10-seed cell's standard error
        // is 0.2/√10 ≈ 0.0632; half of it 0.0316.
        let st = vec![
            study(0.2, &[("dt_safety", 0.1, 0.01), ("dt_safety", 0.4, 0.05)]),
            study(0.4, &[("dt_safety", 0.1, 0.03), ("dt_safety", 0.4, 0.07)]),
            study(0.6, &[("dt_safety", 0.1, 0.02)]), // 0.4 unstable on this seed
        ];
        let s = summarize_over_seeds(vec![1, 2, 3], st);
        assert!((s.s_cell_stderr_rad - 0.2 / 10f64.sqrt()).abs() < 1e-12);
        let row = |v: f64| {
            s.settings
                .iter()
                .find(|r| r.value == v && r.setting == "dt_safety")
                .unwrap()
        };
        let (a, b) = (row(0.1), row(0.4));
        assert_eq!((a.seeds, b.seeds), (3, 2));
        assert!((a.abs_delta_s_mean_rad - 0.02).abs() < 1e-12);
        assert!((a.abs_delta_s_stderr_rad - 0.01 / 3f64.sqrt()).abs() < 1e-12);
        assert!((b.abs_delta_s_mean_rad - 0.06).abs() < 1e-12);
        // All ΔS are positive here, so the bias equals the mean |ΔS|.
        assert!((a.delta_s_mean_rad - 0.02).abs() < 1e-12);
        assert!(a.acceptable(s.s_cell_stderr_rad) && !b.acceptable(s.s_cell_stderr_rad));
        // 0.02 ± t(0.975, 2)·0.00577 = 0.02 ± 0.0248 reaches past 0.0316: not resolved.
        assert!(!a.resolved(s.s_cell_stderr_rad));
        assert!((a.wall_time_mean_s - 1.0).abs() < 1e-12);
    }
}
