//! The work-precision study (`rootdem study [JOB.toml]`), all of it: one growth case at tight
//! settings (the reference) and the same case with each accuracy-for-speed setting loosened in
//! turn, measuring the error against the reference and the wall time; its files; and what the
//! aggregation reads back from DIR/study.h5 to show the discretisation error beside the
//! statistical intervals.
//!
//! - [`run`]: the runs ([`run_study`]); [`over_seeds`]: the study repeated on several packings
//!   and each setting judged over them.
//! - [`files`]: OUT.h5 (layout in data_schema.md, "Study files"), OUT.csv, OUT.seeds.csv (one
//!   column table each), the reader of OUT.h5, and [`run_to_files`] (all of `rootdem study`
//!   but parsing and printing); [`figure`]: OUT_work_precision.{png,svg}
//!   (error against wall time, log-log, one curve per setting; `scripts/plot_study.py OUT.csv`
//!   draws the same from the CSV).
//! - [`discretisation`]: the study's errors beside the ensemble's statistical ones (report,
//!   aggregate.h5).
//!
//! The packing is made by the deposit scene (default 200 grains, seed 1). Every run starts from
//! the same packing and root start point and grows `grow_length_m` (default 10 mm ≈ 3.6 ⟨d⟩).
//! Settings varied (one at a time, the others at their reference values):
//! - `dt_safety` (dt = safety × the stiffest mode's critical step),
//! - `growth_rate_m_s` (v_g),
//! - `kn_factor` (k_n and k_t of the growth phase × factor; dt ∝ 1/sqrt(k_n)),
//! - `inertia_factor` (λ as a multiple of the automatic λ: below 1 is tighter and costs
//!   dt ∝ sqrt(λ); above 1 buys nothing once the soil sets dt, and measures λ's effect).
//!
//! One more run uses the code's defaults (dt_safety 0.05 growing and 0.1 pushing, v_g
//! 0.02 m/s, k_n as deposited, λ auto): its errors are the discretisation error of the default
//! settings, the number to quote beside the statistical error over seeds.
//!
//! Errors against the reference: tip deviation = max over the reference's tip samples of
//! |tip − tip_ref| at the same grown length (linear interpolation in grown length), in ⟨d⟩;
//! |ΔS| = |S − S_ref| (rad); max overlaps (grain-root / R_r, grain-grain / R_min); the
//! energy balance error.
//!
//! H (`measure_h`, default on): for the reference, the defaults and each loosened setting that
//! applies to a penetration test (`dt_safety`, `growth_rate_m_s` = push speed, `kn_factor`; not
//! `inertia_factor`, the rod has no inertia), the penetration test of
//! [`crate::scenes::penetrate`] runs on the same packing (rod radius, friction and β of the
//! growth case, inner radii from its gap, window and batches from `penetration`), and
//! |ΔH| = |H − H_ref| is reported beside the reference's batch-means standard error. The default
//! window needs the packing deeper than (2 + 3) d_max; the default 200-grain packing is ≈ 10
//! d_max deep.

pub mod discretisation;
pub mod figure;
pub mod files;
pub mod over_seeds;
pub mod run;

pub use discretisation::{Discretisation, HGroup, dominant, h_groups, t_half_width};
pub use figure::{figure_stem, write_figure};
pub use files::{
    HOW_TO_GET, STUDY_FILE, StudyDone, StudyErrors, StudyOutputs, read_study, run_to_files,
    seeds_table, write_csv, write_study,
};
pub use over_seeds::{
    CELL_SEEDS, SeedStudy, SettingOverSeeds, run_study_over_seeds, summarize_over_seeds,
};
pub use run::run_study;

use crate::error::{Error, Result, require_positive};
use crate::scenes::deposit::DepositConfig;
use crate::scenes::grow::GrowConfig;
use crate::scenes::penetrate::PenetrateConfig;
use serde::{Deserialize, Serialize};

/// The study's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StudyConfig {
    /// The packing (defaults: 200 grains, seed 1, the deposit's other defaults).
    pub deposit: DepositConfig,
    /// Judge every setting on several packings: the deposit seeds to repeat the whole study on
    /// ([`run_study_over_seeds`]); empty = the deposit's seed only.
    pub seeds: Vec<u64>,
    /// The growth case (root parameters, monitor); its dt_safety, growth rate and inertia
    /// scaling are replaced by the reference's or a variant's.
    pub grow: GrowConfig,
    /// Grown length of every run, m.
    pub grow_length_m: f64,
    pub reference_dt_safety: f64,
    pub reference_growth_rate_m_s: f64,
    /// λ of the reference as a multiple of the automatic λ.
    pub reference_inertia_factor: f64,
    pub dt_safety: Vec<f64>,
    pub growth_rate_m_s: Vec<f64>,
    pub kn_factor: Vec<f64>,
    pub inertia_factor: Vec<f64>,
    /// Also measure H (penetration tests of the reference, the defaults and the dt_safety,
    /// growth-rate and k_n variants).
    pub measure_h: bool,
    /// The penetration test's window, batches and sampling; its radius, friction and β are the
    /// growth case's root's, its speed and dt_safety the run's growth rate and dt_safety.
    pub penetration: PenetrateConfig,
}

impl Default for StudyConfig {
    fn default() -> Self {
        StudyConfig {
            deposit: DepositConfig {
                grains: 200,
                seed: 1,
                ..Default::default()
            },
            seeds: Vec::new(),
            grow: GrowConfig::default(),
            grow_length_m: 10.0e-3,
            reference_dt_safety: 0.05,
            reference_growth_rate_m_s: 0.01,
            reference_inertia_factor: 0.5,
            dt_safety: vec![0.1, 0.2, 0.4],
            growth_rate_m_s: vec![0.02, 0.05, 0.1],
            kn_factor: vec![0.3, 0.1],
            inertia_factor: vec![1.0, 10.0, 100.0],
            measure_h: true,
            penetration: PenetrateConfig::default(),
        }
    }
}

impl StudyConfig {
    pub fn validate(&self) -> Result<()> {
        self.deposit.validate()?;
        require_positive("grow_length_m", self.grow_length_m)?;
        require_positive("reference_growth_rate_m_s", self.reference_growth_rate_m_s)?;
        require_positive("reference_inertia_factor", self.reference_inertia_factor)?;
        for (name, list) in [
            ("dt_safety", &self.dt_safety),
            ("growth_rate_m_s", &self.growth_rate_m_s),
            ("kn_factor", &self.kn_factor),
            ("inertia_factor", &self.inertia_factor),
        ] {
            for &v in list {
                require_positive(name, v)?;
            }
        }
        if self.measure_h && self.penetration.batches < 2 {
            return Err(Error::input(
                "penetration.batches",
                self.penetration.batches,
                "must be >= 2",
            ));
        }
        Ok(())
    }
}

/// One run of the study and its errors against the reference.
#[derive(Clone, Debug, Default)]
pub struct StudyRun {
    /// `reference`, `defaults`, `dt_safety`, `growth_rate_m_s`, `kn_factor` or `inertia_factor`.
    pub setting: String,
    pub value: f64,
    pub wall_time_s: f64,
    pub steps: u64,
    pub dt_s: f64,
    pub inertia_scale: f64,
    pub shape_parameter_rad: f64,
    /// max |tip − tip_ref| at equal grown length / ⟨d⟩.
    pub tip_deviation_d: f64,
    pub abs_delta_s_rad: f64,
    pub max_root_overlap_r: f64,
    pub max_grain_overlap_r: f64,
    pub energy_relative_error: f64,
    /// Tip samples (grown length, x, y) for the deviation.
    pub tip_track: Vec<[f64; 3]>,
    /// The penetration test of this setting (None: not measured or not applicable).
    pub h: Option<HRun>,
}

/// A penetration test of the study.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HRun {
    pub h_n: f64,
    /// Batch-means standard error of H, N.
    pub h_stderr_n: f64,
    /// |H − H_ref|, N (0 for the reference).
    pub abs_delta_h_n: f64,
    pub wall_time_s: f64,
    pub steps: u64,
    pub dt_s: f64,
}

/// The finished study.
#[derive(Clone, Debug)]
pub struct Study {
    pub config: StudyConfig,
    pub mean_diameter_m: f64,
    pub automatic_inertia_scale: f64,
    /// Packing depth (surface − floor) in units of d_max.
    pub depth_over_dmax: f64,
    pub runs: Vec<StudyRun>,
    /// Loosened settings that went unstable ("setting value: cause"): a data point of the
    /// study (that setting is too loose), not a failure of it.
    pub unstable: Vec<String>,
}

impl Study {
    pub fn reference(&self) -> &StudyRun {
        &self.runs[0]
    }
    pub fn defaults(&self) -> Option<&StudyRun> {
        self.runs.iter().find(|r| r.setting == "defaults")
    }
}

#[cfg(test)]
mod tests {
    use super::StudyConfig;

    /// The struct-level defaults are what an empty table gives.
    #[test]
    fn defaults_equal_an_empty_table() {
        assert_eq!(
            toml::from_str::<StudyConfig>("").unwrap(),
            StudyConfig::default()
        );
    }
}
