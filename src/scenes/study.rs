//! Work-precision study: one growth case at tight settings (the reference) and
//! the same case with each accuracy-for-speed setting loosened in turn, measuring the error
//! against the reference and the wall time.
//!
//! The packing is made by the deposit scene (default 200 grains, seed 1). Every run starts from
//! the same packing and root start point and grows `grow_length_m` (default 10 mm ≈ 3.6 ⟨d⟩). Settings varied (one at a
//! time, the others at their reference values):
//! - `dt_safety` (dt = safety × the stiffest mode's critical step),
//! - `growth_rate_m_s` (v_g),
//! - `kn_factor` (k_n and k_t of the growth phase × factor; dt ∝ 1/sqrt(k_n)),
//! - `inertia_factor` (λ as a multiple of the automatic λ: below 1 is tighter and costs
//!   dt ∝ sqrt(λ); above 1 buys nothing once the soil sets dt, and measures λ's effect).
//!
//! One more run uses the code's defaults (dt_safety 0.1, v_g 0.02 m/s, k_n as deposited, λ auto):
//! its errors are the discretisation error of the default settings, the number to quote beside
//! the statistical error over seeds.
//!
//! Errors against the reference: tip deviation = max over the reference's tip samples of
//! |tip − tip_ref| at the same grown length (linear interpolation in grown length), in ⟨d⟩;
//! |ΔS| = |S − S_ref| (rad); max overlaps (grain-root / R_r, grain-grain / R_min); the
//! energy balance error.
//!
//! H (`measure_h`, default on): for the reference, the defaults and each loosened setting that
//! applies to a penetration test (`dt_safety`, `growth_rate_m_s` = push speed, `kn_factor`; not
//! `inertia_factor`, the rod has no inertia), the penetration test of [`super::penetrate`] runs
//! on the same packing (rod radius, friction and β of the growth case, inner radii from its gap,
//! window and batches from `penetration`), and |ΔH| = |H − H_ref| is reported beside the
//! reference's batch-means standard error. The default window needs the packing deeper than
//! (2 + 3) d_max; the default 200-grain packing is ≈ 10 d_max deep.

use super::deposit::{Deposit, DepositConfig};
use super::grow::{GrowConfig, Growth};
use super::penetrate::{PenetrateConfig, Penetration};
use super::results::growth_results;
use super::soil_setup::PreparedSoil;
use crate::engine::Soil;
use crate::error::{Error, Result, require_positive};
use crate::root::params::InertiaScaling;
use crate::storage::Value;
use serde::{Deserialize, Serialize};
use std::time::Instant;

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

/// The reference and variant settings of one run.
#[derive(Clone, Copy, Debug)]
struct Settings {
    dt_safety: f64,
    growth_rate: f64,
    kn_factor: f64,
    /// λ as a multiple of the automatic λ; `None`: "auto".
    inertia_factor: Option<f64>,
}

fn prepared(soil: &Soil, surface: f64, d_max: f64, mean_d: f64, kn_factor: f64) -> PreparedSoil {
    let mut soil = soil.clone();
    let mut law = soil.law;
    law.kn_n_per_m *= kn_factor;
    law.kt_n_per_m *= kn_factor;
    soil.set_law(law);
    soil.time = 0.0;
    soil.step = 0;
    soil.prime();
    PreparedSoil {
        soil,
        surface_y_m: surface,
        floor_y_m: 0.0,
        d_max_m: d_max,
        mean_diameter_m: mean_d,
    }
}

/// Linear interpolation of the tip track at grown length `l`.
fn tip_at(track: &[[f64; 3]], l: f64) -> Option<[f64; 2]> {
    let k = track.iter().position(|p| p[0] >= l)?;
    if k == 0 {
        return Some([track[0][1], track[0][2]]);
    }
    let (a, b) = (track[k - 1], track[k]);
    let w = if b[0] > a[0] {
        (l - a[0]) / (b[0] - a[0])
    } else {
        1.0
    };
    Some([a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2])])
}

/// Runs the study; `log` receives one line per finished run.
pub fn run_study(config: StudyConfig, mut log: impl FnMut(&str)) -> Result<Study> {
    config.validate()?;
    let t0 = Instant::now();
    let mut dep = Deposit::new(config.deposit.clone())?;
    dep.run(|_| {})?;
    let stats = dep.stats();
    let soil = dep.soil;
    let d_max = 2.0 * soil.grains.max_radius();
    let mean_d = stats.mean_diameter_m;
    let surface = stats.surface_y_m;
    let floor = soil.walls.and_then(|w| w.bottom_y_m).unwrap_or(0.0);
    let depth_over_dmax = (surface - floor) / d_max;
    log(&format!(
        "packing: {} grains, Φ = {:.3}, surface {:.1} mm = {:.1} d_max, ⟨d⟩ = {:.3} mm ({:.1} s)",
        soil.grains.len(),
        stats.packing_fraction,
        1e3 * surface,
        depth_over_dmax,
        1e3 * mean_d,
        t0.elapsed().as_secs_f64()
    ));
    if config.measure_h {
        let need =
            config.penetration.surface_exclusion_dmax + config.penetration.bottom_exclusion_dmax;
        if depth_over_dmax <= need {
            return Err(Error::input(
                "deposit.grains",
                config.deposit.grains,
                format!(
                    "the packing is {depth_over_dmax:.2} d_max deep; measuring H needs more than {need} d_max (more grains, a narrower box, or measure_h = false)"
                ),
            ));
        }
    }
    let base = |s: &Settings, lambda_auto: f64| -> GrowConfig {
        let mut g = config.grow.clone();
        g.stepping.dt_safety = s.dt_safety;
        g.stepping.dt_s = None;
        g.root.growth_rate_m_s = s.growth_rate;
        g.root.inertia_scaling = match s.inertia_factor {
            Some(f) => InertiaScaling::Factor((f * lambda_auto).max(1.0)),
            None => InertiaScaling::Auto,
        };
        g.max_length_m = Some(config.grow_length_m);
        g.target_depth_m = Some(10.0);
        g
    };
    // The automatic λ of the reference soil.
    let probe = Settings {
        dt_safety: config.reference_dt_safety,
        growth_rate: config.reference_growth_rate_m_s,
        kn_factor: 1.0,
        inertia_factor: None,
    };
    let lambda_auto = Growth::from_prepared(
        prepared(&soil, surface, d_max, mean_d, 1.0),
        base(&probe, 1.0),
    )?
    .root
    .inertia_scale;
    let reference = Settings {
        inertia_factor: Some(config.reference_inertia_factor),
        ..probe
    };
    let mut plan: Vec<(String, f64, Settings)> = vec![
        ("reference".into(), 0.0, reference),
        (
            "defaults".into(),
            0.0,
            Settings {
                dt_safety: crate::engine::timestep::DEFAULT_SAFETY,
                growth_rate: crate::root::RootConfig::default().growth_rate_m_s,
                kn_factor: 1.0,
                inertia_factor: None,
            },
        ),
    ];
    for &v in &config.dt_safety {
        plan.push((
            "dt_safety".into(),
            v,
            Settings {
                dt_safety: v,
                ..reference
            },
        ));
    }
    for &v in &config.growth_rate_m_s {
        plan.push((
            "growth_rate_m_s".into(),
            v,
            Settings {
                growth_rate: v,
                ..reference
            },
        ));
    }
    for &v in &config.kn_factor {
        plan.push((
            "kn_factor".into(),
            v,
            Settings {
                kn_factor: v,
                ..reference
            },
        ));
    }
    for &v in &config.inertia_factor {
        plan.push((
            "inertia_factor".into(),
            v,
            Settings {
                inertia_factor: Some(v),
                ..reference
            },
        ));
    }
    let mut runs: Vec<StudyRun> = Vec::new();
    let mut unstable = Vec::new();
    for (setting, value, s) in plan {
        let start = Instant::now();
        let p = prepared(&soil, surface, d_max, mean_d, s.kn_factor);
        let mut g = Growth::from_prepared(p, base(&s, lambda_auto))?;
        let outcome = loop {
            match g.advance(50_000) {
                Ok(true) => break Ok(()),
                Ok(false) => {}
                Err(e) => break Err(e),
            }
        };
        match outcome {
            Ok(()) => {}
            Err(e @ crate::Error::Unstable { .. }) if !runs.is_empty() => {
                log(&format!("{setting} {value}: unstable, left out: {e}"));
                unstable.push(format!("{setting} {value}: {e}"));
                continue;
            }
            Err(e) => return Err(e),
        }
        let wall = start.elapsed().as_secs_f64();
        let res = growth_results(&g);
        // Every window of the whole grown line (phase 0): the study's roots are short and start
        // at the surface, and the settings are compared on the same path, so the bulk filter
        // (which the ensemble's S uses) would leave nothing to compare.
        let shape = res
            .iter()
            .find(|(k, _)| k == "shape_parameter_all_windows_rad")
            .and_then(|(_, v)| match v {
                Value::F64(x) => Some(*x),
                _ => None,
            })
            .unwrap_or(0.0);
        let tf = &g.tip_forces;
        let tip_track: Vec<[f64; 3]> = (0..tf.tip.len())
            .map(|k| [tf.grown_length_m[k], tf.tip[k][0], tf.tip[k][1]])
            .collect();
        let a = &g.energy_account;
        let mut run = StudyRun {
            setting: setting.clone(),
            value: if setting == "reference" || setting == "defaults" {
                0.0
            } else {
                value
            },
            wall_time_s: wall,
            steps: g.soil.step,
            dt_s: g.soil.dt,
            inertia_scale: g.root.inertia_scale,
            shape_parameter_rad: shape,
            max_root_overlap_r: a.max_root_overlap_m / g.root.cfg.radius_m,
            max_grain_overlap_r: a.max_grain_overlap_m / g.soil.grains.min_radius(),
            energy_relative_error: g.max_relative_balance_error(),
            tip_track,
            ..Default::default()
        };
        if let Some(r) = runs.first() {
            let mut dev: f64 = 0.0;
            for p in &r.tip_track {
                if let Some(q) = tip_at(&run.tip_track, p[0]) {
                    dev = dev.max(((q[0] - p[1]).powi(2) + (q[1] - p[2]).powi(2)).sqrt());
                }
            }
            run.tip_deviation_d = dev / mean_d;
            run.abs_delta_s_rad = (run.shape_parameter_rad - r.shape_parameter_rad).abs();
        }
        log(&format!(
            "{setting} {value}: {:.1} s wall, {} steps, dt = {:.3e} s, λ = {:.3e}, S = {:.4} rad, tip deviation {:.3e} ⟨d⟩, |ΔS| = {:.3e} rad, max overlap root {:.3e} R_r grain {:.3e} R_min, energy error {:.2e}",
            run.wall_time_s,
            run.steps,
            run.dt_s,
            run.inertia_scale,
            run.shape_parameter_rad,
            run.tip_deviation_d,
            run.abs_delta_s_rad,
            run.max_root_overlap_r,
            run.max_grain_overlap_r,
            run.energy_relative_error
        ));
        if config.measure_h && setting != "inertia_factor" {
            let start = Instant::now();
            let mut pc = config.penetration.clone();
            pc.radius_m = config.grow.root.radius_m;
            pc.friction = config.grow.root.friction;
            pc.beta = config.grow.root.beta;
            pc.speed_m_s = s.growth_rate;
            pc.stepping.dt_safety = s.dt_safety;
            pc.stepping.dt_s = None;
            let mut p = prepared(&soil, surface, d_max, mean_d, s.kn_factor);
            let gap = config.grow.root.gap_m();
            for i in 0..p.soil.grains.len() {
                p.soil.grains.inner_radius[i] = p.soil.grains.radius[i] - 0.5 * gap;
            }
            let mut pen = Penetration::from_prepared(p, pc)?;
            while !pen.advance(50_000)? {}
            let r = pen.resistance();
            let h_ref = runs.first().and_then(|r| r.h).map(|h| h.h_n);
            run.h = Some(HRun {
                h_n: r.h_n,
                h_stderr_n: r.h_stderr_n,
                abs_delta_h_n: h_ref.map(|h| (r.h_n - h).abs()).unwrap_or(0.0),
                wall_time_s: start.elapsed().as_secs_f64(),
                steps: pen.soil.step,
                dt_s: pen.soil.dt,
            });
            let h = run.h.unwrap();
            log(&format!(
                "{setting} {value}: penetration {:.1} s wall, {} steps, dt = {:.3e} s, H = {:.4e} ± {:.1e} N ({} samples, depths {:.1}-{:.1} mm), |ΔH| = {:.3e} N",
                h.wall_time_s,
                h.steps,
                h.dt_s,
                h.h_n,
                h.h_stderr_n,
                r.samples,
                1e3 * r.window_top_depth_m,
                1e3 * r.window_bottom_depth_m,
                h.abs_delta_h_n
            ));
        }
        runs.push(run);
    }
    if runs.is_empty() {
        return Err(Error::Other("the study has no runs".into()));
    }
    Ok(Study {
        config,
        mean_diameter_m: mean_d,
        automatic_inertia_scale: lambda_auto,
        depth_over_dmax,
        runs,
        unstable,
    })
}

/// Seeds of the cell the discretisation error is compared with (issue 10: "the statistical error
/// of a 10-seed cell").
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
