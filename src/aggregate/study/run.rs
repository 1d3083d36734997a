//! The study's runs: one packing, then per setting a growth (and, where it applies, a
//! penetration test) from that same packing, each compared with the reference (the first run).

use super::{HRun, Study, StudyConfig, StudyRun};
use crate::engine::Soil;
use crate::error::{Error, Result};
use crate::root::params::InertiaScaling;
use crate::scenes::deposit::Deposit;
use crate::scenes::grow::{GrowConfig, Growth};
use crate::scenes::penetrate::{Penetration, Resistance};
use crate::scenes::results::growth_results;
use crate::scenes::soil_setup::PreparedSoil;
use crate::storage::Value;
use std::time::Instant;

/// Steps advanced between the checks of a run's end.
const CHUNK_STEPS: u64 = 50_000;

/// The reference and variant settings of one run.
#[derive(Clone, Copy, Debug)]
struct Settings {
    /// The growth's dt_safety.
    dt_safety: f64,
    /// The penetration test's dt_safety (the growth's but in the defaults run, where each
    /// scene takes its own default).
    pen_dt_safety: f64,
    growth_rate: f64,
    kn_factor: f64,
    /// λ as a multiple of the automatic λ; `None`: "auto".
    inertia_factor: Option<f64>,
}

/// One entry of the plan: the setting's name, its value (0 for reference and defaults), and
/// the settings of the run.
type Planned = (String, f64, Settings);

/// Sets one setting to a value.
type Setter = fn(&mut Settings, f64);

/// The deposited packing every run starts from.
struct Packing {
    soil: Soil,
    surface_y_m: f64,
    d_max_m: f64,
    mean_diameter_m: f64,
    /// Surface − floor, in d_max.
    depth_over_dmax: f64,
}

impl Packing {
    /// A fresh copy at time 0 with k_n and k_t scaled by `kn_factor`.
    fn prepared(&self, kn_factor: f64) -> PreparedSoil {
        let mut soil = self.soil.clone();
        let mut law = soil.law;
        law.kn_n_per_m *= kn_factor;
        law.kt_n_per_m *= kn_factor;
        soil.set_law(law);
        soil.time = 0.0;
        soil.step = 0;
        soil.prime();
        PreparedSoil {
            soil,
            surface_y_m: self.surface_y_m,
            floor_y_m: 0.0,
            d_max_m: self.d_max_m,
            mean_diameter_m: self.mean_diameter_m,
        }
    }
}

/// Runs the study; `log` receives one line per finished run.
pub fn run_study(config: StudyConfig, mut log: impl FnMut(&str)) -> Result<Study> {
    config.validate()?;
    let packing = deposit(&config, &mut log)?;
    let lambda_auto = automatic_inertia_scale(&config, &packing)?;
    let mut runs: Vec<StudyRun> = Vec::new();
    let mut unstable = Vec::new();
    for (setting, value, s) in plan(&config) {
        let mut run = match grow_run(&config, &packing, &s, lambda_auto) {
            Ok(run) => run,
            Err(e @ Error::Unstable { .. }) if !runs.is_empty() => {
                log(&format!("{setting} {value}: unstable, left out: {e}"));
                unstable.push(format!("{setting} {value}: {e}"));
                continue;
            }
            Err(e) => return Err(e),
        };
        run.setting = setting.clone();
        run.value = value;
        if let Some(r) = runs.first() {
            run.tip_deviation_d = tip_deviation_m(r, &run) / packing.mean_diameter_m;
            run.abs_delta_s_rad = (run.shape_parameter_rad - r.shape_parameter_rad).abs();
        }
        log(&growth_line(&run));
        if config.measure_h && setting != "inertia_factor" {
            let h_ref = runs.first().and_then(|r| r.h).map(|h| h.h_n);
            let (h, r) = penetration_run(&config, &packing, &s, h_ref)?;
            log(&penetration_line(&setting, value, &h, &r));
            run.h = Some(h);
        }
        runs.push(run);
    }
    if runs.is_empty() {
        return Err(Error::Other("the study has no runs".into()));
    }
    Ok(Study {
        config,
        mean_diameter_m: packing.mean_diameter_m,
        automatic_inertia_scale: lambda_auto,
        depth_over_dmax: packing.depth_over_dmax,
        runs,
        unstable,
    })
}

/// Deposits the packing, logs it, and checks it is deep enough for the penetration window.
fn deposit(config: &StudyConfig, log: &mut impl FnMut(&str)) -> Result<Packing> {
    let t0 = Instant::now();
    let mut dep = Deposit::new(config.deposit.clone())?;
    dep.run(|_| {})?;
    let stats = dep.stats();
    let soil = dep.soil;
    let d_max = 2.0 * soil.grains.max_radius();
    let floor = soil.walls.and_then(|w| w.bottom_y_m).unwrap_or(0.0);
    let depth_over_dmax = (stats.surface_y_m - floor) / d_max;
    log(&format!(
        "packing: {} grains, Φ = {:.3}, surface {:.1} mm = {:.1} d_max, ⟨d⟩ = {:.3} mm ({:.1} s)",
        soil.grains.len(),
        stats.packing_fraction,
        1e3 * stats.surface_y_m,
        depth_over_dmax,
        1e3 * stats.mean_diameter_m,
        t0.elapsed().as_secs_f64()
    ));
    let need = config.penetration.surface_exclusion_dmax + config.penetration.bottom_exclusion_dmax;
    if config.measure_h && depth_over_dmax <= need {
        return Err(Error::input(
            "deposit.grains",
            config.deposit.grains,
            format!(
                "the packing is {depth_over_dmax:.2} d_max deep; measuring H needs more than {need} d_max (more grains, a narrower box, or measure_h = false)"
            ),
        ));
    }
    Ok(Packing {
        soil,
        surface_y_m: stats.surface_y_m,
        d_max_m: d_max,
        mean_diameter_m: stats.mean_diameter_m,
        depth_over_dmax,
    })
}

/// The reference's settings with λ automatic.
fn probe(config: &StudyConfig) -> Settings {
    Settings {
        dt_safety: config.reference_dt_safety,
        pen_dt_safety: config.reference_dt_safety,
        growth_rate: config.reference_growth_rate_m_s,
        kn_factor: 1.0,
        inertia_factor: None,
    }
}

/// The automatic λ of the reference soil.
fn automatic_inertia_scale(config: &StudyConfig, packing: &Packing) -> Result<f64> {
    let g = Growth::from_prepared(
        packing.prepared(1.0),
        grow_config(config, &probe(config), 1.0),
    )?;
    Ok(g.root.inertia_scale)
}

/// The growth case with the run's settings: grows `grow_length_m`, never stops on depth.
fn grow_config(config: &StudyConfig, s: &Settings, lambda_auto: f64) -> GrowConfig {
    let mut g = config.grow.clone();
    g.stepping.dt_safety = s.dt_safety;
    g.stepping.dt_s = None;
    g.root.growth_rate_m_s = s.growth_rate;
    g.root.inertia_scaling = match s.inertia_factor {
        Some(f) => InertiaScaling::Factor(InertiaScaling::AutoTimes(f).resolve(lambda_auto)),
        None => InertiaScaling::Auto,
    };
    g.max_length_m = Some(config.grow_length_m);
    g.target_depth_m = Some(10.0);
    g
}

/// Reference, defaults, then each list of loosened values with the others at the reference.
fn plan(config: &StudyConfig) -> Vec<Planned> {
    let reference = Settings {
        inertia_factor: Some(config.reference_inertia_factor),
        ..probe(config)
    };
    let defaults = Settings {
        dt_safety: crate::scenes::grow::GROWTH_DT_SAFETY,
        pen_dt_safety: crate::engine::timestep::DEFAULT_SAFETY,
        growth_rate: crate::root::RootConfig::default().growth_rate_m_s,
        kn_factor: 1.0,
        inertia_factor: None,
    };
    let mut plan: Vec<Planned> = vec![
        ("reference".into(), 0.0, reference),
        ("defaults".into(), 0.0, defaults),
    ];
    let vary: [(&str, &Vec<f64>, Setter); 4] = [
        ("dt_safety", &config.dt_safety, |s, v| {
            s.dt_safety = v;
            s.pen_dt_safety = v
        }),
        ("growth_rate_m_s", &config.growth_rate_m_s, |s, v| {
            s.growth_rate = v
        }),
        ("kn_factor", &config.kn_factor, |s, v| s.kn_factor = v),
        ("inertia_factor", &config.inertia_factor, |s, v| {
            s.inertia_factor = Some(v)
        }),
    ];
    for (name, values, set) in vary {
        for &v in values {
            let mut s = reference;
            set(&mut s, v);
            plan.push((name.into(), v, s));
        }
    }
    plan
}

/// One growth run with its own measures (the errors against the reference are left 0).
fn grow_run(
    config: &StudyConfig,
    packing: &Packing,
    s: &Settings,
    lambda_auto: f64,
) -> Result<StudyRun> {
    let start = Instant::now();
    let p = packing.prepared(s.kn_factor);
    let mut g = Growth::from_prepared(p, grow_config(config, s, lambda_auto))?;
    while !g.advance(CHUNK_STEPS)? {}
    let wall = start.elapsed().as_secs_f64();
    let tf = &g.tip_forces;
    let a = &g.energy_account;
    Ok(StudyRun {
        wall_time_s: wall,
        steps: g.soil.step,
        dt_s: g.soil.dt,
        inertia_scale: g.root.inertia_scale,
        shape_parameter_rad: all_windows_shape(&g),
        max_root_overlap_r: a.max_root_overlap_m / g.root.cfg.radius_m,
        max_grain_overlap_r: a.max_grain_overlap_m / g.soil.grains.min_radius(),
        energy_relative_error: g.max_relative_balance_error(),
        tip_track: (0..tf.tip.len())
            .map(|k| [tf.grown_length_m[k], tf.tip[k][0], tf.tip[k][1]])
            .collect(),
        ..Default::default()
    })
}

/// S over every window of the whole grown line (phase 0): the study's roots are short and start
/// at the surface, and the settings are compared on the same path, so the bulk filter (which
/// the ensemble's S uses) would leave nothing to compare.
fn all_windows_shape(g: &Growth) -> f64 {
    growth_results(g)
        .iter()
        .find(|(k, _)| k == "shape_parameter_all_windows_rad")
        .and_then(|(_, v)| match v {
            Value::F64(x) => Some(*x),
            _ => None,
        })
        .unwrap_or(0.0)
}

/// max over the reference's tip samples of |tip − tip_ref| at the same grown length, m.
fn tip_deviation_m(reference: &StudyRun, run: &StudyRun) -> f64 {
    let mut dev: f64 = 0.0;
    for p in &reference.tip_track {
        if let Some(q) = tip_at(&run.tip_track, p[0]) {
            dev = dev.max(((q[0] - p[1]).powi(2) + (q[1] - p[2]).powi(2)).sqrt());
        }
    }
    dev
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

/// The penetration test of a setting on the study packing: the growth case's rod radius,
/// friction and β, inner radii from its gap, the setting's speed and penetration dt_safety.
fn penetration_run(
    config: &StudyConfig,
    packing: &Packing,
    s: &Settings,
    h_ref: Option<f64>,
) -> Result<(HRun, Resistance)> {
    let start = Instant::now();
    let mut pc = config.penetration.clone();
    pc.radius_m = config.grow.root.radius_m;
    pc.friction = config.grow.root.friction;
    pc.beta = config.grow.root.beta;
    pc.speed_m_s = s.growth_rate;
    pc.stepping.dt_safety = s.pen_dt_safety;
    pc.stepping.dt_s = None;
    let mut p = packing.prepared(s.kn_factor);
    let gap = config.grow.root.gap_m();
    for i in 0..p.soil.grains.len() {
        p.soil.grains.inner_radius[i] = p.soil.grains.radius[i] - 0.5 * gap;
    }
    let mut pen = Penetration::from_prepared(p, pc)?;
    while !pen.advance(CHUNK_STEPS)? {}
    let r = pen.resistance();
    let h = HRun {
        h_n: r.h_n,
        h_stderr_n: r.h_stderr_n,
        abs_delta_h_n: h_ref.map(|h| (r.h_n - h).abs()).unwrap_or(0.0),
        wall_time_s: start.elapsed().as_secs_f64(),
        steps: pen.soil.step,
        dt_s: pen.soil.dt,
    };
    Ok((h, r))
}

fn growth_line(run: &StudyRun) -> String {
    format!(
        "{} {}: {:.1} s wall, {} steps, dt = {:.3e} s, λ = {:.3e}, S = {:.4} rad, tip deviation {:.3e} ⟨d⟩, |ΔS| = {:.3e} rad, max overlap root {:.3e} R_r grain {:.3e} R_min, energy error {:.2e}",
        run.setting,
        run.value,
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
    )
}

fn penetration_line(setting: &str, value: f64, h: &HRun, r: &Resistance) -> String {
    format!(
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
    )
}
