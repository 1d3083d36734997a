//! Explicit scenes from a TOML file, for verifying physics: listed grains (or a saved state),
//! walls and gravity only if given, a duration, and an optional time series.
//!
//! ```toml
//! duration_s = 0.05
//! gravity_m_s2 = [0.0, -9.81]        # omit for no gravity
//! [walls]                            # omit for no walls; each plane optional
//! bottom_y_m = 0.0
//! [[grain]]
//! position_m = [0.01, 0.0012]
//! radius_m = 0.001
//! velocity_m_s = [0.0, 0.0]          # optional
//! angular_velocity_rad_s = 0.0       # optional
//! [output]
//! series_interval_s = 0.001          # optional time series
//! ```

use super::driver::Scene;
use crate::engine::monitor::Bounds;
use crate::engine::timestep::Stepping;
use crate::engine::{ContactLaw, Grains, Material, Soil, Vec2, Walls};
use crate::error::{Error, Result, require_in, require_non_negative, require_positive};
use crate::storage::h5util::*;
use crate::storage::soil_file::{open_checked, read_soil, write_header, write_soil};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `[x, y]` exactly: a third component is refused (the model is 2D), never dropped.
fn vec2<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Vec2, D::Error> {
    let v: Vec<f64> = Vec::deserialize(d)?;
    <[f64; 2]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!(
            "expected [x, y], got {} numbers: rootdem is 2D (no z)",
            v.len()
        ))
    })
}

/// As [`vec2`], for an optional vector.
fn opt_vec2<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Option<Vec2>, D::Error> {
    vec2(d).map(Some)
}

/// One listed grain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GrainSpec {
    #[serde(deserialize_with = "vec2")]
    pub position_m: Vec2,
    pub radius_m: f64,
    #[serde(default)]
    pub inner_radius_m: Option<f64>,
    #[serde(default, deserialize_with = "vec2")]
    pub velocity_m_s: Vec2,
    #[serde(default)]
    pub angular_velocity_rad_s: f64,
}

/// Output options.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Interval between time-series frames, s; no time series if absent.
    #[serde(default)]
    pub series_interval_s: Option<f64>,
}

/// A scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub duration_s: f64,
    #[serde(default, deserialize_with = "opt_vec2")]
    pub gravity_m_s2: Option<Vec2>,
    #[serde(default)]
    pub gap_m: f64,
    #[serde(default)]
    pub skin_m: Option<f64>,
    #[serde(default)]
    pub contact: ContactLaw,
    #[serde(default)]
    pub material: Material,
    #[serde(default)]
    pub walls: Option<Walls>,
    /// Start from a saved packing or state instead of listed grains (its physics is kept).
    #[serde(default)]
    pub packing: Option<PathBuf>,
    #[serde(default)]
    pub grain: Vec<GrainSpec>,
    #[serde(default)]
    pub output: OutputSpec,
    /// Time step and stability monitor (`dt_s`, `dt_safety`, `[monitor]`).
    #[serde(flatten)]
    pub stepping: Stepping,
}

/// Parses TOML with unknown keys refused; errors name the file, or the key, its value and line.
pub fn parse_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::bad_file(path.display(), format!("cannot read: {e}")))?;
    crate::storage::toml_text::from_text(&text, &path.display().to_string())
}

impl SceneFile {
    /// Builds the soil the scene describes, validated, with dt chosen and forces primed.
    pub fn build(&self, base_dir: &Path) -> Result<Soil> {
        require_positive("duration_s", self.duration_s)?;
        require_non_negative("gap_m", self.gap_m)?;
        self.stepping.monitor.validate()?;
        if let Some(s) = self.output.series_interval_s {
            require_positive("output.series_interval_s", s)?;
        }
        let mut soil = if let Some(p) = &self.packing {
            if !self.grain.is_empty() {
                return Err(Error::input(
                    "grain",
                    "listed",
                    "give either `packing` or `[[grain]]`, not both",
                ));
            }
            let path = base_dir.join(p);
            let file = open_checked(&path, &["packing", "state"])?;
            let soil = read_soil(&file, &path)?;
            let fraction = self.stepping.monitor.max_overlap_fraction;
            super::overlaps::check_saved_soil(&soil, &path, fraction)?;
            soil
        } else {
            self.contact.validate("contact")?;
            self.material.validate()?;
            if self.grain.is_empty() {
                return Err(Error::input(
                    "grain",
                    "none",
                    "a scene needs at least one [[grain]] or a `packing`",
                ));
            }
            let pos = self.grain.iter().map(|g| g.position_m).collect();
            let radius: Vec<f64> = self.grain.iter().map(|g| g.radius_m).collect();
            for (i, g) in self.grain.iter().enumerate() {
                require_positive(&format!("grain[{i}].radius_m"), g.radius_m)?;
            }
            let inner = self
                .grain
                .iter()
                .map(|g| g.inner_radius_m.unwrap_or(g.radius_m - 0.5 * self.gap_m))
                .collect();
            let vel = self.grain.iter().map(|g| g.velocity_m_s).collect();
            let omega = self
                .grain
                .iter()
                .map(|g| g.angular_velocity_rad_s)
                .collect();
            let grains = Grains::with_inner(pos, radius, inner, vel, omega, &self.material)?;
            if let Some(g) = self.gravity_m_s2 {
                for (k, c) in g.iter().enumerate() {
                    require_in(&format!("gravity_m_s2[{k}]"), *c, -1e4, 1e4)?;
                }
            }
            self.check_overlaps(&grains)?;
            let skin = self.skin_m.unwrap_or(0.2 * grains.max_radius());
            require_non_negative("skin_m", skin)?;
            let mut soil = Soil::new(
                grains,
                self.material,
                self.contact,
                self.walls,
                self.gravity_m_s2,
                skin,
            );
            soil.prime();
            soil
        };
        let modes = soil.modes();
        soil.dt = self.stepping.dt(&modes)?;
        self.stepping
            .check_steps(&modes, soil.dt, self.duration_s, "duration_s")?;
        Ok(soil)
    }

    /// Refuses listed grains that overlap each other or a wall by more than the stability
    /// monitor allows (coincident or repeated entries), naming them, before any step.
    fn check_overlaps(&self, g: &Grains) -> Result<()> {
        use super::overlaps::{outside_walls, worst_relative_overlap};
        for (i, p) in g.pos.iter().enumerate() {
            if !(p[0].is_finite() && p[1].is_finite()) {
                return Err(Error::input(
                    format!("grain[{i}].position_m"),
                    format!("[{}, {}]", p[0], p[1]),
                    "must be finite",
                ));
            }
        }
        let fraction = self.stepping.monitor.max_overlap_fraction;
        let allowed = format!(
            "more than the contact model allows (monitor.max_overlap_fraction = {fraction} of the smaller radius)"
        );
        if let Some(o) = worst_relative_overlap(&g.pos, &g.radius, None, fraction) {
            return Err(Error::input(
                format!("grain[{}] and grain[{}]", o.first, o.second),
                format!("overlap {:.3e} m", o.overlap_m),
                format!("{allowed}: coincident or repeated grains"),
            ));
        }
        if let Some(w) = &self.walls
            && let Some((k, wall)) = outside_walls(&g.pos, &g.radius, w, fraction)
        {
            return Err(Error::input(
                format!("grain[{k}].position_m"),
                format!("[{:e}, {:e}]", g.pos[k][0], g.pos[k][1]),
                format!("overlaps the {wall} wall by {allowed}"),
            ));
        }
        Ok(())
    }
}

/// Frames of a time series, kept in memory until the run ends.
#[derive(Clone, Default)]
pub struct Series {
    pub time: Vec<f64>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub omega: Vec<f64>,
    pub kinetic: Vec<f64>,
    pub elastic: Vec<f64>,
    pub potential: Vec<f64>,
}

impl Series {
    fn record(&mut self, soil: &Soil) {
        self.time.push(soil.time);
        self.position.extend(soil.grains.pos.iter().flatten());
        self.velocity.extend(soil.grains.vel.iter().flatten());
        self.omega.extend(&soil.grains.omega);
        self.kinetic.push(soil.kinetic_energy());
        self.elastic.push(soil.elastic_energy());
        self.potential.push(soil.potential_energy());
    }
}

/// A scene file's run as a [`Scene`] for the one driver: `duration_s / dt` steps counted from
/// the run's start, the monitor's bounds checked every `check_interval_steps` and at the last
/// step, and (with `output.series_interval_s`) a checked frame every so many steps.
#[derive(Clone)]
pub struct SceneRun {
    pub soil: Soil,
    pub series: Option<Series>,
    bounds: Bounds,
    total_steps: u64,
    taken: u64,
    check_every: u64,
    frame_every: Option<u64>,
}

impl SceneRun {
    /// The run of `scene` on its built `soil` (frame 0 recorded if a series is asked for).
    pub fn new(scene: &SceneFile, soil: Soil) -> SceneRun {
        let frame_every = scene
            .output
            .series_interval_s
            .map(|s| ((s / soil.dt).round() as u64).max(1));
        let mut series = frame_every.map(|_| Series::default());
        if let Some(s) = series.as_mut() {
            s.record(&soil);
        }
        SceneRun {
            total_steps: (scene.duration_s / soil.dt).round().max(1.0) as u64,
            taken: 0,
            check_every: scene.stepping.monitor.check_interval_steps.max(1),
            bounds: scene.stepping.monitor,
            frame_every,
            series,
            soil,
        }
    }
}

impl Scene for SceneRun {
    fn step(&mut self) {
        self.soil.step();
        self.taken += 1;
    }
    /// Every step: the monitor's and the series' own intervals are tested in [`Scene::check`].
    fn check_interval(&self) -> u64 {
        1
    }
    fn check(&mut self) -> Result<()> {
        let k = self.taken;
        if k.is_multiple_of(self.check_every) || k == self.total_steps {
            self.soil.check(&self.bounds)?;
        }
        if let (Some(s), Some(e)) = (self.series.as_mut(), self.frame_every)
            && k.is_multiple_of(e)
        {
            self.soil.check(&self.bounds)?;
            s.record(&self.soil);
        }
        Ok(())
    }
    fn done(&self) -> bool {
        self.taken >= self.total_steps
    }
    fn steps(&self) -> u64 {
        self.taken
    }
    fn progress(&self) -> f64 {
        self.taken as f64 / self.total_steps as f64
    }
    fn status(&self) -> String {
        format!(
            "t = {:.4e} s, step {} of {}",
            self.soil.time, self.taken, self.total_steps
        )
    }
    fn persist(&self, file: &hdf5::File) -> Result<()> {
        write_soil(file, &self.soil)
    }
}

/// Writes the final state and the optional series.
pub fn write_state(path: &Path, soil: &Soil, series: Option<&Series>, source: &str) -> Result<()> {
    crate::storage::atomic::write_hdf5_atomically(path, |f| {
        write_header(f, "state")?;
        attr_str(f, "source", source)?;
        write_soil(f, soil)?;
        if let Some(s) = series {
            let n = soil.grains.len();
            let t = s.time.len();
            let g = f.create_group("time_series")?;
            dataset_f64(&g, "time", &s.time, "s", "frame times")?;
            dataset(
                &g,
                "position",
                &[t, n, 2],
                &s.position,
                "m",
                "grain centres per frame",
            )?;
            dataset(
                &g,
                "velocity",
                &[t, n, 2],
                &s.velocity,
                "m/s",
                "grain velocities per frame",
            )?;
            dataset(
                &g,
                "angular_velocity",
                &[t, n],
                &s.omega,
                "rad/s",
                "angular velocities per frame",
            )?;
            dataset_f64(
                &g,
                "kinetic_energy",
                &s.kinetic,
                "J",
                "translational + rotational kinetic energy",
            )?;
            dataset_f64(
                &g,
                "elastic_energy",
                &s.elastic,
                "J",
                "energy in contact springs (normal + tangential)",
            )?;
            dataset_f64(
                &g,
                "potential_energy",
                &s.potential,
                "J",
                "gravitational potential energy, zero at the origin",
            )?;
        }
        Ok(())
    })
}
