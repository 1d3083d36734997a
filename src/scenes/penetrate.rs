//! Scene `penetrate`: the penetration resistance H. Parts: grains, walls and gravity as the
//! packing has them, a rigid rod (the root's radius and rounded tip) pushed down at constant
//! speed. No root, no growth.
//!
//! The rod's force is split by where each grain touches it: on the cap (the grain's centre below
//! the cap's centre, so the contact is on the rounded tip) or on the shaft (the cylinder: only
//! friction there has a vertical part). A tip-growing root feels the cap force only.
//!
//! The window H is the mean axial force over a steady depth window that excludes the surface
//! layer (the first `surface_exclusion_dmax` = 2 d_max of depth, where the free surface lets
//! grains escape) and the bottom layer (the last `bottom_exclusion_dmax` = 3 d_max above the
//! floor, where the floor's reaction adds in; the push stops there). Its standard error comes
//! from batch means: the window is cut into `batches` equal depth intervals, whose means are
//! treated as independent. The force rises with depth (the overburden), so the window H depends
//! on the box height; a least-squares line of force against depth over the window is recorded
//! with it, and the aggregation uses the cap force over the depth band of each root's counted θ
//! windows ([`band_mean`]) to normalise K_b.

use super::driver;
use super::soil_setup::{PreparedSoil, load_packing};
use crate::engine::Soil;
use crate::engine::timestep::Stepping;
use crate::error::{Error, Result, require_in};
use crate::root::rod::Rod;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub mod file;

/// Settings of a penetration test.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PenetrateConfig {
    /// Rod radius, m (the root's R_r).
    pub radius_m: f64,
    /// β: sets the gap d_g = 2 R_r/β as for the root.
    pub beta: f64,
    /// Pushing speed, m/s (the root's growth rate by default).
    pub speed_m_s: f64,
    /// Grain-rod friction.
    pub friction: f64,
    /// Depth excluded below the surface, in units of d_max.
    pub surface_exclusion_dmax: f64,
    /// Layer excluded above the floor, in units of d_max (the rod stops there).
    pub bottom_exclusion_dmax: f64,
    /// Batches for the standard error.
    pub batches: usize,
    /// Depth between two force samples, m; default R_r/5.
    pub sample_m: Option<f64>,
    /// x of the rod's axis, m; default the centre of the box.
    pub start_x_m: Option<f64>,
    /// Time step and stability monitor (`dt_s`, `dt_safety`, `[monitor]`).
    #[serde(flatten)]
    pub stepping: Stepping,
}
impl Default for PenetrateConfig {
    fn default() -> Self {
        PenetrateConfig {
            radius_m: 0.5e-3,
            beta: 1.54,
            speed_m_s: 0.02,
            friction: 0.4,
            surface_exclusion_dmax: 2.0,
            bottom_exclusion_dmax: 3.0,
            batches: 10,
            sample_m: None,
            start_x_m: None,
            stepping: Stepping::default(),
        }
    }
}

/// Force samples and the result.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PenetrationRecord {
    pub depth_m: Vec<f64>,
    pub axial_n: Vec<f64>,
    pub lateral_n: Vec<f64>,
    /// Upward force of the grains touching the cap, averaged over the sample, N.
    pub cap_axial_n: Vec<f64>,
}

/// H with its uncertainty.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resistance {
    pub h_n: f64,
    pub h_stderr_n: f64,
    /// Mean cap force over the window and its batch-means standard error, N.
    pub cap_h_n: f64,
    pub cap_h_stderr_n: f64,
    /// Least-squares slope of the total and of the cap force against depth over the window,
    /// with standard errors, N/m (NaN below 3 samples).
    pub slope_n_per_m: f64,
    pub slope_stderr_n_per_m: f64,
    pub cap_slope_n_per_m: f64,
    pub cap_slope_stderr_n_per_m: f64,
    pub window_top_depth_m: f64,
    pub window_bottom_depth_m: f64,
    pub samples: usize,
}

/// A penetration test in progress (resumable: everything here is saved in a checkpoint).
#[derive(Clone)]
pub struct Penetration {
    pub config: PenetrateConfig,
    pub soil: Soil,
    pub rod: Rod,
    pub surface_y_m: f64,
    pub floor_y_m: f64,
    pub d_max_m: f64,
    pub mean_diameter_m: f64,
    pub start_y_m: f64,
    pub record: PenetrationRecord,
    /// (axial sum, lateral sum, steps, cap axial sum) of the current sample.
    pub accumulator: [f64; 4],
    pub done: bool,
    /// Scratch: the grains' forces before the rod's contacts are added (derived, not state).
    pub force_before: Vec<crate::engine::Vec2>,
}

impl PenetrateConfig {
    /// Checks every setting that does not need the packing (a job checks them all before any
    /// run starts).
    pub fn validate(&self) -> Result<()> {
        require_in("penetration.radius_m", self.radius_m, 1e-6, 1.0)?;
        require_in("penetration.beta", self.beta, 1e-3, 1e3)?;
        require_in("penetration.speed_m_s", self.speed_m_s, 1e-9, 10.0)?;
        require_in("penetration.friction", self.friction, 0.0, 10.0)?;
        require_in(
            "penetration.surface_exclusion_dmax",
            self.surface_exclusion_dmax,
            0.0,
            1e3,
        )?;
        require_in(
            "penetration.bottom_exclusion_dmax",
            self.bottom_exclusion_dmax,
            0.0,
            1e3,
        )?;
        if !(2..=1_000_000).contains(&self.batches) {
            return Err(Error::input(
                "penetration.batches",
                self.batches,
                "must be in [2, 1000000]",
            ));
        }
        if let Some(s) = self.sample_m {
            require_in("penetration.sample_m", s, 1e-9, 1.0)?;
        }
        self.stepping
            .validate()
            .map_err(|e| crate::error::prefix_field(e, "penetration."))
    }
}

impl Penetration {
    pub fn new(packing: &Path, config: PenetrateConfig) -> Result<Self> {
        require_in("penetration.radius_m", config.radius_m, 1e-6, 1.0)?;
        require_in("penetration.beta", config.beta, 1e-3, 1e3)?;
        let fraction = config.stepping.monitor.max_overlap_fraction;
        let mut prep = load_packing(packing, 0.0, fraction)?;
        let half_gap = config.radius_m / config.beta;
        let r_min = prep.soil.grains.min_radius();
        if half_gap >= r_min {
            return Err(Error::input(
                "penetration.beta",
                config.beta,
                format!(
                    "must exceed R_r / R_min = {:.4}: the gap d_g = 2 R_r/β = {:.3e} m would leave the smallest grain (R = {r_min:.3e} m) no inner radius",
                    config.radius_m / r_min,
                    2.0 * half_gap
                ),
            ));
        }
        let g = &mut prep.soil.grains;
        for i in 0..g.len() {
            g.inner_radius[i] = g.radius[i] - half_gap;
        }
        Self::from_prepared(prep, config)
    }

    pub fn from_prepared(prep: PreparedSoil, config: PenetrateConfig) -> Result<Self> {
        config.validate()?;
        prep.check_width_for("penetration.radius_m", config.radius_m)?;
        let start = prep.start_point(
            config.start_x_m.unwrap_or_else(|| prep.centre_x()),
            config.radius_m,
        );
        let depth_total = prep.surface_y_m - prep.floor_y_m;
        let top = config.surface_exclusion_dmax * prep.d_max_m;
        let bottom = depth_total - config.bottom_exclusion_dmax * prep.d_max_m;
        if bottom <= top {
            return Err(Error::input(
                "packing height",
                depth_total,
                format!(
                    "the packing is too shallow for a steady window: need more than ({} + {}) d_max = {:.3e} m",
                    config.surface_exclusion_dmax,
                    config.bottom_exclusion_dmax,
                    top + depth_total - bottom
                ),
            ));
        }
        let PreparedSoil {
            mut soil,
            surface_y_m,
            floor_y_m,
            d_max_m,
            mean_diameter_m,
        } = prep;
        let law = crate::engine::ContactLaw {
            friction: config.friction,
            ..soil.law
        };
        let length = (start[1] - floor_y_m) + 4.0 * d_max_m;
        let rod = Rod::new(
            start,
            length,
            config.radius_m,
            config.speed_m_s,
            law.coefficients(),
            soil.neighbors.skin_m,
            soil.period(),
        );
        // A kinematic rod adds a grain contact of m_eff = m_grain: softer than grain pairs, so the
        // soil's modes set the step.
        let modes = soil.modes();
        soil.dt = config.stepping.dt(&modes)?;
        config.stepping.check_steps(
            &modes,
            soil.dt,
            depth_total / config.speed_m_s,
            "the travel depth / penetration.speed_m_s",
        )?;
        soil.prime();
        let mut p = Penetration {
            config,
            soil,
            rod,
            surface_y_m,
            floor_y_m,
            d_max_m,
            mean_diameter_m,
            start_y_m: start[1],
            record: PenetrationRecord::default(),
            accumulator: [0.0; 4],
            done: false,
            force_before: Vec::new(),
        };
        p.rod.compute_forces(&mut p.soil.grains, 0.0, None);
        Ok(p)
    }

    /// Tip depth below the surface, m.
    pub fn depth(&self) -> f64 {
        self.surface_y_m - self.rod.tip[1]
    }

    /// Depth at which the push ends, m.
    pub fn final_depth(&self) -> f64 {
        self.surface_y_m - self.floor_y_m - self.config.bottom_exclusion_dmax * self.d_max_m
    }

    pub fn progress(&self) -> f64 {
        ((self.start_y_m - self.rod.tip[1])
            / (self.start_y_m - self.surface_y_m + self.final_depth()))
        .clamp(0.0, 1.0)
    }

    fn sample_m(&self) -> f64 {
        self.config.sample_m.unwrap_or(0.2 * self.config.radius_m)
    }

    /// Upward force on the rod's cap from the last evaluation, N: minus the vertical force the
    /// rod added to each candidate grain whose centre lies below the cap's centre.
    fn cap_axial_force(&self) -> f64 {
        let g = &self.soil.grains;
        let tip_y = self.rod.tip[1];
        self.rod
            .contacts
            .grain
            .iter()
            .map(|&k| k as usize)
            .filter(|&k| g.pos[k][1] < tip_y)
            .map(|k| -(g.force[k][1] - self.force_before[k][1]))
            .sum()
    }

    pub fn step(&mut self) {
        let dt = self.soil.dt;
        self.soil.kick_drift();
        self.rod.drift(dt);
        self.soil.compute_forces();
        self.force_before.clone_from(&self.soil.grains.force);
        let soil_list = Some(self.soil.neighbors.view());
        self.rod
            .compute_forces(&mut self.soil.grains, dt, soil_list);
        let cap = self.cap_axial_force();
        self.soil.kick();
        self.accumulator[0] += self.rod.axial_force();
        self.accumulator[1] += self.rod.force[0];
        self.accumulator[2] += 1.0;
        self.accumulator[3] += cap;
        let depth = self.depth();
        let last = self
            .record
            .depth_m
            .last()
            .copied()
            .unwrap_or(self.surface_y_m - self.start_y_m);
        if depth - last >= self.sample_m() {
            let n = self.accumulator[2];
            self.record.depth_m.push(depth);
            self.record.axial_n.push(self.accumulator[0] / n);
            self.record.lateral_n.push(self.accumulator[1] / n);
            self.record.cap_axial_n.push(self.accumulator[3] / n);
            self.accumulator = [0.0; 4];
        }
    }

    /// Advances up to `max_steps`; true when the rod has reached its final depth
    /// ([`driver::advance`]: checks on multiples of the monitor's interval).
    pub fn advance(&mut self, max_steps: u64) -> Result<bool> {
        driver::advance(self, max_steps)
    }

    /// The monitor, the grain-rod overlap and the final depth (every check interval).
    fn check_and_stop(&mut self) -> Result<()> {
        let b = self.config.stepping.monitor;
        self.soil.check(&b)?;
        if self.rod.last_max_overlap > b.max_overlap_fraction * self.config.radius_m {
            return Err(Error::Unstable {
                time_s: self.soil.time,
                step: self.soil.step,
                cause: format!(
                    "grain-rod overlap {:.3e} m exceeds {} R_r: the rod pushes faster than the soil can respond (speed {} m/s, k_n = {:.3e} N/m)",
                    self.rod.last_max_overlap,
                    b.max_overlap_fraction,
                    self.config.speed_m_s,
                    self.soil.law.kn_n_per_m
                ),
            });
        }
        if self.depth() >= self.final_depth() {
            self.done = true;
        }
        Ok(())
    }

    /// H over the steady window, with its batch-means standard error.
    pub fn resistance(&self) -> Resistance {
        resistance(
            &self.record,
            self.config.surface_exclusion_dmax * self.d_max_m,
            self.final_depth(),
            self.config.batches,
        )
    }
}

/// Mean of `values` and its batch-means standard error over `batches` equal consecutive parts
/// (NaN when there are fewer samples than batches).
fn batch_mean(vals: &[f64], batches: usize) -> (f64, f64) {
    let n = vals.len();
    let mean = if n > 0 {
        vals.iter().sum::<f64>() / n as f64
    } else {
        f64::NAN
    };
    let per = n / batches.max(1);
    let stderr = if per >= 1 && batches >= 2 {
        let means: Vec<f64> = (0..batches)
            .map(|b| vals[b * per..(b + 1) * per].iter().sum::<f64>() / per as f64)
            .collect();
        let m = means.iter().sum::<f64>() / batches as f64;
        let var = means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (batches - 1) as f64;
        (var / batches as f64).sqrt()
    } else {
        f64::NAN
    };
    (mean, stderr)
}

/// (slope, its standard error) of the least-squares line of `y` on `x`; NaN below 3 points.
fn slope(x: &[f64], y: &[f64]) -> (f64, f64) {
    match crate::analysis::fit::linear_fit(x, y) {
        Some(f) if f.n >= 3 => (f.slope, f.slope_stderr),
        _ => (f64::NAN, f64::NAN),
    }
}

/// Total and cap force of the samples with depth in [top, bottom] (means with batch-means
/// standard errors, slopes against depth).
pub fn resistance(rec: &PenetrationRecord, top: f64, bottom: f64, batches: usize) -> Resistance {
    let sel: Vec<usize> = (0..rec.depth_m.len())
        .filter(|&k| rec.depth_m[k] >= top && rec.depth_m[k] <= bottom)
        .collect();
    let pick = |v: &[f64]| -> Vec<f64> { sel.iter().filter_map(|&k| v.get(k).copied()).collect() };
    let (depth, total, cap) = (
        pick(&rec.depth_m),
        pick(&rec.axial_n),
        pick(&rec.cap_axial_n),
    );
    let (h_n, h_stderr_n) = batch_mean(&total, batches);
    let (cap_h_n, cap_h_stderr_n) = batch_mean(&cap, batches);
    let (slope_n_per_m, slope_stderr_n_per_m) = slope(&depth, &total);
    let (cap_slope_n_per_m, cap_slope_stderr_n_per_m) = if cap.len() == depth.len() {
        slope(&depth, &cap)
    } else {
        (f64::NAN, f64::NAN)
    };
    Resistance {
        h_n,
        h_stderr_n,
        cap_h_n,
        cap_h_stderr_n,
        slope_n_per_m,
        slope_stderr_n_per_m,
        cap_slope_n_per_m,
        cap_slope_stderr_n_per_m,
        window_top_depth_m: top,
        window_bottom_depth_m: bottom,
        samples: total.len(),
    }
}

/// Mean of the samples `force` whose depth lies in [top, bottom] (m), and how many there were:
/// the resistance over a depth band (the aggregation's band of a root's θ windows). NaN with
/// no sample in the band.
pub fn band_mean(depth_m: &[f64], force_n: &[f64], top: f64, bottom: f64) -> (f64, usize) {
    let v: Vec<f64> = depth_m
        .iter()
        .zip(force_n)
        .filter(|(d, _)| **d >= top && **d <= bottom)
        .map(|(_, f)| *f)
        .collect();
    (crate::analysis::shape::mean(&v), v.len())
}

impl Penetration {
    /// Depth and rod force, for progress lines.
    fn status_line(&self) -> String {
        format!(
            "depth {:.1} mm, F = {:.2e} N",
            1e3 * self.depth(),
            self.rod.axial_force()
        )
    }
}

driver::packing_scene!(
    Penetration,
    file::fill_penetration,
    Penetration::status_line
);

#[cfg(test)]
mod tests {
    use super::*;

    /// A force rising linearly with depth, f = a + b z, sampled every 1 mm from 0 to 100 mm,
    /// with the cap carrying a fixed fraction of it.
    fn linear_record(a: f64, b: f64, cap_share: f64) -> PenetrationRecord {
        let depth_m: Vec<f64> = (0..=100).map(|k| 1e-3 * k as f64).collect();
        let axial_n: Vec<f64> = depth_m.iter().map(|z| a + b * z).collect();
        PenetrationRecord {
            cap_axial_n: axial_n.iter().map(|f| cap_share * f).collect(),
            lateral_n: vec![0.0; depth_m.len()],
            axial_n,
            depth_m,
        }
    }

    #[test]
    fn window_mean_slope_and_band_of_a_linear_profile() {
        let rec = linear_record(0.02, 4.0, 0.25);
        let r = resistance(&rec, 0.010, 0.090, 10);
        // Samples at 10..90 mm: mean depth 50 mm.
        assert_eq!(r.samples, 81);
        assert!((r.h_n - (0.02 + 4.0 * 0.05)).abs() < 1e-12);
        assert!((r.cap_h_n - 0.25 * r.h_n).abs() < 1e-12);
        assert!((r.slope_n_per_m - 4.0).abs() < 1e-9 && r.slope_stderr_n_per_m < 1e-9);
        assert!((r.cap_slope_n_per_m - 1.0).abs() < 1e-9);
        // The band mean is the force at the band's mid-depth; a band with no sample is NaN.
        let (h, n) = band_mean(&rec.depth_m, &rec.cap_axial_n, 0.020, 0.040);
        assert_eq!(n, 21);
        assert!((h - 0.25 * (0.02 + 4.0 * 0.030)).abs() < 1e-12);
        let (h, n) = band_mean(&rec.depth_m, &rec.cap_axial_n, 0.2, 0.3);
        assert!(h.is_nan() && n == 0);
    }
}
