//! Gravitational deposit: the scene that makes packings. Parts: grains, a floor, the sides
//! (`sides = "periodic"`, the default: x wraps with period W; or `"walls"`: the paper's
//! rectangular box with left and right walls), gravity. No root, no rod.
//!
//! The box width W is the same for both sides, sqrt(N π ⟨d²⟩ / (4 · 0.8)) unless set: the box is
//! about square at Φ ≈ 0.8, so a periodic packing has the grain count and the aspect of the walled
//! one it replaces (only the side walls are gone).
//!
//! Protocol: n diameters from [`SizeDistribution`] (seeded Xoshiro256++ stream), placed without
//! overlap on a jittered square lattice of pitch 1.1 d_max above the floor, given small random
//! velocities (with periodic sides, less their mean horizontal velocity: see
//! `remove_horizontal_drift`), and let fall with the protocol's deposit friction μ_dep (and,
//! for `loose`, through a viscous drag) until settled; then the friction is reset to the working μ, the drag removed,
//! and the packing relaxed until settled again. Lower μ_dep and harder impacts give denser
//! packings.
//!
//! Settled means, checked every `check_every_steps`: at least `min_phase_time_s` (and, while
//! falling, the free-fall time from the highest grain) has passed, the largest grain speed is
//! below `max_speed_m_s`, and the kinetic energy per unit weight and mean diameter,
//! E_k / (Σ m g ⟨d⟩), is below `kinetic_per_weight`.

use super::driver::{self, OnProgress, Scene};
use super::packing_fraction::{Window, bulk_window, packing_fraction, periodic_packing_fraction};
use super::size_distribution::{SizeDistribution, unit_f64};
use crate::engine::timestep::Stepping;
use crate::engine::{ContactLaw, Grains, Material, PeriodicX, Soil, Walls};
use crate::error::{Error, Result, require_in, require_positive};
use crate::storage::h5util::{attr_f64, attr_str, read_attr_f64, read_attr_str};
use crate::storage::soil_file::{read_soil, write_soil};
use crate::storage::{Attrs, Value};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A named preparation protocol.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Protocol {
    /// Label stored in files and used in run ids.
    pub name: String,
    /// Grain-grain and grain-wall friction during the fall.
    pub deposit_friction: f64,
    /// Viscous drag rate γ during the fall, 1/s: grains rain down at most at g/γ, so they arrive
    /// gently and lock where they land (0: free fall).
    #[serde(default)]
    pub deposit_drag_per_s: f64,
}

impl Protocol {
    /// The built-in protocols: `dense` (free fall, μ_dep = 0), `medium` (free fall, μ_dep = 0.4,
    /// the working friction), `loose` (μ_dep = 2.0, falling through a viscous drag γ = 30 /s).
    /// Measured on 1500 grains (seeds 1-3): Φ ≈ 0.845, 0.823, 0.806.
    pub fn preset(name: &str) -> Result<Protocol> {
        let mu = match name {
            "dense" => 0.0,
            "medium" => 0.4,
            "loose" => 2.0,
            other => {
                return Err(Error::input(
                    "protocol",
                    other,
                    "must be one of dense (μ_dep = 0), medium (0.4), loose (2.0 with drag 30 /s)",
                ));
            }
        };
        Ok(Protocol {
            name: name.into(),
            deposit_friction: mu,
            // The loose packing rains down gently through a viscous fluid (terminal speed
            // g/γ ≈ 0.33 m/s) and locks where it lands.
            deposit_drag_per_s: if name == "loose" { 30.0 } else { 0.0 },
        })
    }
}

/// The side boundaries of a packing (and so of every root scene run on it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sides {
    /// x wraps with period W: no side walls, a bulk sample without wall effects (the default).
    #[default]
    Periodic,
    /// Left and right frictional walls at x = 0 and x = W (the paper's box).
    Walls,
}

impl Sides {
    /// Name stored in files.
    pub fn name(self) -> &'static str {
        match self {
            Sides::Periodic => "periodic",
            Sides::Walls => "walls",
        }
    }
}

/// Most grains a deposit may have (about 2 GB of grain state and neighbour lists).
pub const MAX_GRAINS: usize = 10_000_000;

/// Settling criteria.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settle {
    pub max_speed_m_s: f64,
    pub kinetic_per_weight: f64,
    pub min_phase_time_s: f64,
    pub max_time_s: f64,
    pub check_every_steps: u64,
}
impl Default for Settle {
    fn default() -> Self {
        Settle {
            max_speed_m_s: 0.005,
            kinetic_per_weight: 1e-5,
            min_phase_time_s: 0.02,
            max_time_s: 10.0,
            check_every_steps: 1000,
        }
    }
}

/// Everything a deposit needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DepositConfig {
    pub grains: usize,
    pub seed: u64,
    pub d_min_m: f64,
    pub d_max_m: f64,
    /// Box width, m (the period W for periodic sides); default sqrt(N π ⟨d²⟩ / (4 · 0.8)),
    /// about square at Φ ≈ 0.8.
    pub box_width_m: Option<f64>,
    /// Side boundaries: `periodic` (default) or `walls`.
    pub sides: Sides,
    /// Gap d_g between inner radii of touching grains, m (R' = R − d_g/2); root scenes may reset it.
    pub gap_m: f64,
    pub protocol: String,
    /// Overrides the preset's deposit friction.
    pub deposit_friction: Option<f64>,
    /// Overrides the preset's deposit drag rate, 1/s.
    pub deposit_drag_per_s: Option<f64>,
    pub gravity_m_s2: f64,
    /// Verlet skin as a fraction of ⟨d⟩.
    pub skin_fraction: f64,
    /// Working contact law (its friction is set after the fall).
    pub contact: ContactLaw,
    pub material: Material,
    pub settle: Settle,
    /// Time step and stability monitor (`dt_s`, `dt_safety`, `[monitor]`).
    #[serde(flatten)]
    pub stepping: Stepping,
}

impl Default for DepositConfig {
    fn default() -> Self {
        DepositConfig {
            grains: 1500,
            seed: 0,
            d_min_m: 0.002,
            d_max_m: 0.004,
            box_width_m: None,
            sides: Sides::default(),
            gap_m: 0.0006,
            protocol: "dense".into(),
            deposit_friction: None,
            deposit_drag_per_s: None,
            gravity_m_s2: 9.81,
            skin_fraction: 0.1,
            contact: ContactLaw::default(),
            material: Material::default(),
            settle: Settle::default(),
            stepping: Stepping::default(),
        }
    }
}

impl DepositConfig {
    /// Checks every field before any work starts.
    pub fn validate(&self) -> Result<()> {
        if self.grains == 0 || self.grains > MAX_GRAINS {
            return Err(Error::input(
                "grains",
                self.grains,
                format!("must be in [1, {MAX_GRAINS}]"),
            ));
        }
        require_positive("d_min_m", self.d_min_m)?;
        require_positive("d_max_m", self.d_max_m)?;
        if self.d_min_m > self.d_max_m {
            return Err(Error::input(
                "d_min_m",
                self.d_min_m,
                format!("must be <= d_max_m = {}", self.d_max_m),
            ));
        }
        if let Some(w) = self.box_width_m {
            require_in("box_width_m", w, 1.2 * self.d_max_m, 1e3)?;
        }
        if self.sides == Sides::Periodic {
            let w = self.width();
            let least = self.min_periodic_width();
            if w < least || w.is_nan() {
                return Err(Error::input(
                    "box_width_m",
                    w,
                    format!(
                        "must be >= 3 (d_max + skin) = {least:.4e} m with periodic sides (3 cells of the neighbour grid, so each pair is seen through one image)"
                    ),
                ));
            }
        }
        if !(self.gap_m >= 0.0 && self.gap_m < self.d_min_m) {
            return Err(Error::input(
                "gap_m",
                self.gap_m,
                format!(
                    "must be in [0, d_min_m = {}) so that inner radii stay positive",
                    self.d_min_m
                ),
            ));
        }
        self.protocol()?;
        require_in("gravity_m_s2", self.gravity_m_s2, 1e-3, 1e3)?;
        require_in("skin_fraction", self.skin_fraction, 0.0, 2.0)?;
        self.contact.validate("contact")?;
        self.material.validate()?;
        self.stepping.monitor.validate()?;
        require_positive("settle.max_speed_m_s", self.settle.max_speed_m_s)?;
        require_positive("settle.kinetic_per_weight", self.settle.kinetic_per_weight)?;
        require_positive("settle.max_time_s", self.settle.max_time_s)?;
        require_in(
            "settle.min_phase_time_s",
            self.settle.min_phase_time_s,
            0.0,
            self.settle.max_time_s,
        )?;
        if self.settle.check_every_steps == 0 {
            return Err(Error::input("settle.check_every_steps", 0, "must be >= 1"));
        }
        Ok(())
    }

    /// Settled height the grains are expected to reach, m: N π⟨d²⟩ / (4 Φ W) with Φ ≈ 0.82.
    pub fn expected_height_m(&self) -> f64 {
        self.grains as f64 * std::f64::consts::PI * self.sizes().mean_square_diameter()
            / (4.0 * 0.82 * self.width())
    }

    /// Refuses a deposit too small for Φ to be measured: the bulk window stays 2 d_max from the
    /// floor and from the free surface, so the expected height must exceed 4 d_max. Names
    /// `grains` (or `box_width_m` when set) with the least grain count that qualifies.
    pub fn check_measurable(&self) -> Result<()> {
        let needed = 4.0 * self.d_max_m;
        let h = self.expected_height_m();
        if h > needed {
            return Ok(());
        }
        let with = |n: usize| DepositConfig {
            grains: n,
            ..self.clone()
        };
        // The height grows with N (as N or √N): bisect for the least N that qualifies.
        let (mut lo, mut hi) = (self.grains, MAX_GRAINS);
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if with(mid).expected_height_m() > needed {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let why = format!(
            "is too few for a packing fraction: {} grains settle about {h:.3e} m deep, and the bulk window where Φ is measured stays 2 d_max from the floor and from the surface (needs > 4 d_max = {needed:.3e} m)",
            self.grains
        );
        Err(match self.box_width_m {
            Some(w) => Error::input(
                "grains",
                self.grains,
                format!(
                    "{why}: with box_width_m = {w:e} m use grains in [{hi}, {MAX_GRAINS}], or a narrower box"
                ),
            ),
            None => Error::input(
                "grains",
                self.grains,
                format!("{why}: must be in [{hi}, {MAX_GRAINS}]"),
            ),
        })
    }

    /// The protocol with any override applied.
    pub fn protocol(&self) -> Result<Protocol> {
        let mut p = Protocol::preset(&self.protocol)?;
        if let Some(mu) = self.deposit_friction {
            require_in("deposit_friction", mu, 0.0, 10.0)?;
            p.deposit_friction = mu;
        }
        if let Some(d) = self.deposit_drag_per_s {
            require_in("deposit_drag_per_s", d, 0.0, 1e4)?;
            p.deposit_drag_per_s = d;
        }
        Ok(p)
    }

    pub fn sizes(&self) -> SizeDistribution {
        SizeDistribution {
            d_min_m: self.d_min_m,
            d_max_m: self.d_max_m,
        }
    }

    /// Narrowest period the neighbour grid allows: 3 cells of side d_max + skin, m.
    pub fn min_periodic_width(&self) -> f64 {
        3.0 * (self.d_max_m + self.skin_fraction * self.sizes().mean_diameter())
    }

    /// The period along x, if the sides are periodic.
    pub fn period(&self) -> Option<PeriodicX> {
        (self.sides == Sides::Periodic).then(|| PeriodicX {
            width_m: self.width(),
        })
    }

    /// Box width, m: `box_width_m`, else sqrt(N π ⟨d²⟩ / (4 · 0.8)) (about square), widened with
    /// periodic sides to [`Self::min_periodic_width`] for tiny N.
    pub fn width(&self) -> f64 {
        self.box_width_m.unwrap_or_else(|| {
            let square =
                (self.grains as f64 * std::f64::consts::PI * self.sizes().mean_square_diameter()
                    / (4.0 * 0.8))
                    .sqrt();
            match self.sides {
                Sides::Periodic => square.max(self.min_periodic_width()),
                Sides::Walls => square,
            }
        })
    }
}

/// Subtracts the mass-weighted mean horizontal velocity. With periodic sides nothing resists a
/// rigid sideways drift of the whole packing while the deposit friction is zero (the `dense`
/// protocol: frictionless floor, no walls, x-momentum conserved), so the random initial
/// velocities' net momentum would keep the packing sliding and never settled.
fn remove_horizontal_drift(g: &mut Grains) {
    let m: f64 = g.mass.iter().sum();
    let p: f64 = g.mass.iter().zip(&g.vel).map(|(m, v)| m * v[0]).sum();
    let drift = p / m;
    for v in &mut g.vel {
        v[0] -= drift;
    }
}

/// Simulated time a deposit is expected to take, s: the fall, then the two settling phases of
/// at least `min_phase_time_s`, and 0.25 s (what 300-1500-grain deposits took beyond t_fall).
pub fn expected_time_s(fall_time_s: f64, settle: &Settle) -> f64 {
    fall_time_s + 2.0 * settle.min_phase_time_s + 0.25
}

/// Where a deposit is in its protocol.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Falling with the deposit friction.
    Falling,
    /// Relaxing with the working friction.
    Relaxing,
    /// Settled with the working friction.
    Done,
}

/// A deposit in progress: resumable by saving `soil`, `phase` and `phase_start_s`.
#[derive(Clone)]
pub struct Deposit {
    pub config: DepositConfig,
    pub soil: Soil,
    pub phase: Phase,
    /// Physical time at which the current phase began, s.
    pub phase_start_s: f64,
    /// Free-fall time from the highest initial grain, s.
    pub fall_time_s: f64,
}

/// Measured properties of a finished packing.
#[derive(Clone, Debug)]
pub struct PackingStats {
    pub packing_fraction: f64,
    pub window: Window,
    pub contacts_per_grain: f64,
    pub mean_diameter_m: f64,
    pub surface_y_m: f64,
}

/// Where a deposit starts: a square lattice of pitch 1.1 d_max across the box, `columns` wide,
/// filled row by row from the floor.
struct Lattice {
    width_m: f64,
    pitch_m: f64,
    columns: usize,
}

impl Lattice {
    fn of(config: &DepositConfig) -> Result<Lattice> {
        let width_m = config.width();
        let pitch_m = 1.1 * config.d_max_m;
        if width_m < pitch_m {
            return Err(Error::input(
                "box_width_m",
                width_m,
                format!("must be >= 1.1 d_max = {pitch_m} m"),
            ));
        }
        let columns = ((width_m / pitch_m).floor() as usize).max(1);
        Ok(Lattice {
            width_m,
            pitch_m,
            columns,
        })
    }

    /// Height of the top row's lattice points, m (a grain sits within 0.04 d_max of its point).
    fn top_row_y_m(&self, grains: usize) -> f64 {
        ((grains.max(1) - 1) / self.columns) as f64 * self.pitch_m + 0.5 * self.pitch_m
    }
}

/// The contact law of the fall: the working law with the protocol's deposit friction.
fn deposit_law(config: &DepositConfig, protocol: &Protocol) -> ContactLaw {
    let mut law = config.contact;
    law.friction = protocol.deposit_friction;
    law
}

/// The time step of a deposit whose lightest grain weighs `m_min` kg, for the deposit law and
/// the working law both, refused (naming the field) when the expected time would take more
/// than the step limit.
fn deposit_dt(
    config: &DepositConfig,
    law: &ContactLaw,
    m_min: f64,
    fall_time_s: f64,
) -> Result<f64> {
    use crate::engine::world::grain_modes;
    let mut modes = grain_modes(law, &config.material, m_min, config.grains);
    modes.extend(grain_modes(
        &config.contact,
        &config.material,
        m_min,
        config.grains,
    ));
    let dt = config.stepping.dt(&modes)?;
    config.stepping.check_steps(
        &modes,
        dt,
        expected_time_s(fall_time_s, &config.settle),
        "the expected deposit time t_fall + 2 settle.min_phase_time_s + 0.25 s",
    )?;
    Ok(dt)
}

/// What the cost model needs of a deposit, from its settings alone: no grain is made, so a plan
/// of 1e7-grain packings costs no memory per grain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepositEstimate {
    /// Time step for grains as light as a d_min grain, s: at most the step the deposit picks
    /// for its sampled grains (none lighter), and equal to it as their least diameter nears d_min.
    pub dt_s: f64,
    /// Free-fall time from the top row of the initial lattice, s (within the 0.04 d_max jitter
    /// of the highest grain's own).
    pub fall_time_s: f64,
    /// Expected simulated time, s ([`expected_time_s`]).
    pub time_s: f64,
}

impl DepositEstimate {
    /// Validates the settings and estimates the deposit's time step and duration.
    pub fn new(config: &DepositConfig) -> Result<DepositEstimate> {
        config.validate()?;
        let protocol = config.protocol()?;
        let top = Lattice::of(config)?.top_row_y_m(config.grains);
        let fall_time_s = (2.0 * top / config.gravity_m_s2).sqrt();
        let m_min = config.material.mass(0.5 * config.d_min_m);
        let dt_s = deposit_dt(config, &deposit_law(config, &protocol), m_min, fall_time_s)?;
        Ok(DepositEstimate {
            dt_s,
            fall_time_s,
            time_s: expected_time_s(fall_time_s, &config.settle),
        })
    }
}

impl Deposit {
    /// Creates the grains above the box and the soil, after validating the configuration.
    pub fn new(config: DepositConfig) -> Result<Self> {
        config.validate()?;
        let protocol = config.protocol()?;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(config.seed);
        let diameters = config.sizes().sample(config.grains, &mut rng);
        let lattice = Lattice::of(&config)?;
        let (width, pitch, columns) = (lattice.width_m, lattice.pitch_m, lattice.columns);
        let x_offset = 0.5 * (width - columns as f64 * pitch);
        let jitter = 0.04 * config.d_max_m;
        let mut pos = Vec::with_capacity(config.grains);
        let mut vel = Vec::with_capacity(config.grains);
        for k in 0..config.grains {
            let (c, r) = (k % columns, k / columns);
            let jx = jitter * (2.0 * unit_f64(&mut rng) - 1.0);
            let jy = jitter * (2.0 * unit_f64(&mut rng) - 1.0);
            pos.push([
                x_offset + (c as f64 + 0.5) * pitch + jx,
                (r as f64 + 0.5) * pitch + jy,
            ]);
            let vx = 0.05 * (2.0 * unit_f64(&mut rng) - 1.0);
            let vy = 0.05 * (2.0 * unit_f64(&mut rng) - 1.0);
            vel.push([vx, vy]);
        }
        let radius: Vec<f64> = diameters.iter().map(|d| 0.5 * d).collect();
        let omega = vec![0.0; config.grains];
        let mut grains = Grains::new(pos, radius, vel, omega, config.gap_m, &config.material)?;
        if config.sides == Sides::Periodic {
            remove_horizontal_drift(&mut grains);
        }
        let top = grains.pos.iter().map(|p| p[1]).fold(0.0, f64::max);
        let fall_time_s = (2.0 * top / config.gravity_m_s2).sqrt();
        let law = deposit_law(&config, &protocol);
        // The time step must hold for the working law as well as the deposit law.
        let dt = deposit_dt(&config, &law, grains.min_mass(), fall_time_s)?;
        let skin = config.skin_fraction * config.sizes().mean_diameter();
        let walls = match config.sides {
            Sides::Walls => Walls::open_box(width),
            Sides::Periodic => Walls {
                left_x_m: None,
                right_x_m: None,
                ..Walls::open_box(width)
            },
        };
        let mut soil = Soil::new(
            grains,
            config.material,
            law,
            Some(walls),
            Some([0.0, -config.gravity_m_s2]),
            skin,
        );
        soil.set_period(config.period());
        soil.dt = dt;
        soil.drag_per_s = protocol.deposit_drag_per_s;
        soil.prime();
        Ok(Deposit {
            fall_time_s,
            config,
            soil,
            phase: Phase::Falling,
            phase_start_s: 0.0,
        })
    }

    /// Settling measure E_k / (Σ m g ⟨d⟩).
    pub fn kinetic_per_weight(&self) -> f64 {
        let weight: f64 = self.soil.grains.mass.iter().sum::<f64>() * self.config.gravity_m_s2;
        self.soil.kinetic_energy() / (weight * self.config.sizes().mean_diameter())
    }

    /// Advances by up to `max_steps` steps; returns when done or the budget is used
    /// ([`driver::advance`]: checks on multiples of the check interval). Fails if the monitor
    /// trips or the deposit does not settle within `settle.max_time_s`.
    pub fn advance(&mut self, max_steps: u64) -> Result<Phase> {
        driver::advance(self, max_steps)?;
        Ok(self.phase)
    }

    fn update_phase(&mut self) -> Result<()> {
        let s = &self.config.settle;
        let in_phase = self.soil.time - self.phase_start_s;
        let min_time = match self.phase {
            Phase::Falling => s.min_phase_time_s.max(self.fall_time_s),
            _ => s.min_phase_time_s,
        };
        let settled = in_phase >= min_time
            && self.soil.grains.max_speed() < s.max_speed_m_s
            && self.kinetic_per_weight() < s.kinetic_per_weight;
        if settled {
            match self.phase {
                Phase::Falling => {
                    self.soil.set_law(self.config.contact);
                    self.soil.drag_per_s = 0.0;
                    self.phase = Phase::Relaxing;
                    self.phase_start_s = self.soil.time;
                }
                Phase::Relaxing => self.phase = Phase::Done,
                Phase::Done => {}
            }
        } else if self.soil.time > s.max_time_s {
            return Err(Error::Unstable {
                time_s: self.soil.time,
                step: self.soil.step,
                cause: format!(
                    "deposit not settled after settle.max_time_s = {} s (max speed {:.3e} m/s, E_k/(W<d>) = {:.3e}); raise max_time_s or loosen the criteria",
                    s.max_time_s,
                    self.soil.grains.max_speed(),
                    self.kinetic_per_weight()
                ),
            });
        }
        Ok(())
    }

    /// Runs to completion, calling `progress` between chunks and at the end.
    pub fn run(&mut self, progress: impl FnMut(&Deposit)) -> Result<()> {
        let chunk = driver::chunk_steps(self.soil.grains.len(), 20_000);
        driver::drive(self, chunk, &mut OnProgress(progress))?;
        Ok(())
    }

    /// Continues from a checkpoint written by [`Scene::persist`] (this deposit must have been
    /// made from the same configuration).
    pub fn resume_from(&mut self, f: &hdf5::File, path: &Path) -> Result<()> {
        let soil = read_soil(f, path)?;
        if soil.grains.len() != self.soil.grains.len() {
            return Err(Error::Other(
                "checkpoint grain count differs from the job's".into(),
            ));
        }
        let g = f.group("deposit")?;
        let phase = match read_attr_str(&g, "phase")?.as_str() {
            "falling" => Phase::Falling,
            "relaxing" => Phase::Relaxing,
            "done" => Phase::Done,
            other => {
                return Err(Error::bad_file(
                    path.display(),
                    format!("unknown phase '{other}'"),
                ));
            }
        };
        self.soil = soil;
        // The protocol's fall-time drag is part of the physics of the falling phase.
        if phase == Phase::Falling {
            self.soil.drag_per_s = self.config.protocol()?.deposit_drag_per_s;
        }
        self.phase = phase;
        self.phase_start_s = read_attr_f64(&g, "phase_start_s")?;
        self.fall_time_s = read_attr_f64(&g, "fall_time_s")?;
        Ok(())
    }

    /// Φ in the bulk window (2 d_max from the walls, the floor and the free surface; the whole
    /// period across with periodic sides), the coordination number, ⟨d⟩.
    pub fn stats(&self) -> PackingStats {
        let g = &self.soil.grains;
        let margin = 2.0 * self.config.d_max_m;
        let mut window = bulk_window(&g.pos, &g.radius, 0.0, self.config.width(), 0.0, margin);
        let surface = window.y1 + margin;
        let phi = match self.soil.period() {
            Some(p) => {
                (window.x0, window.x1) = (0.0, p.width_m);
                periodic_packing_fraction(&g.pos, &g.radius, &window, p)
            }
            None => packing_fraction(&g.pos, &g.radius, &window),
        };
        PackingStats {
            packing_fraction: phi,
            window,
            contacts_per_grain: 2.0 * self.soil.contact_count() as f64 / g.len() as f64,
            mean_diameter_m: self.config.sizes().mean_diameter(),
            surface_y_m: surface,
        }
    }
}

impl PackingStats {
    /// Refuses a Φ the window could not measure (empty window: too few grains for its margins),
    /// so no packing is ever written with Φ = NaN.
    pub fn check(&self, grains: usize) -> Result<()> {
        if self.packing_fraction.is_finite() && self.packing_fraction > 0.0 {
            return Ok(());
        }
        Err(Error::input(
            "grains",
            grains,
            format!(
                "too few for a packing fraction: the bulk window (2 d_max from the floor and from the surface) is y = {:.3e} to {:.3e} m, empty; use more grains",
                self.window.y0, self.window.y1
            ),
        ))
    }
}

impl Phase {
    /// Name stored in checkpoints.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Falling => "falling",
            Phase::Relaxing => "relaxing",
            Phase::Done => "done",
        }
    }
}

impl Scene for Deposit {
    fn step(&mut self) {
        self.soil.step()
    }
    fn step_n(&mut self, n: u64) {
        self.soil.steps(n)
    }
    /// The settling check period or the monitor's, whichever is shorter.
    fn check_interval(&self) -> u64 {
        self.config
            .settle
            .check_every_steps
            .min(self.config.stepping.monitor.check_interval_steps)
            .max(1)
    }
    fn check(&mut self) -> Result<()> {
        self.soil.check(&self.config.stepping.monitor)?;
        if self
            .soil
            .step
            .is_multiple_of(self.config.settle.check_every_steps)
        {
            self.update_phase()?;
        }
        Ok(())
    }
    fn done(&self) -> bool {
        self.phase == Phase::Done
    }
    fn steps(&self) -> u64 {
        self.soil.step
    }
    fn progress(&self) -> f64 {
        let horizon = self.config.settle.max_time_s.min(self.fall_time_s + 0.4);
        self.soil.time / horizon.max(1e-9)
    }
    fn status(&self) -> String {
        format!("t = {:.3} s, {:?}", self.soil.time, self.phase)
    }
    /// The soil (as in a packing file) and the `/deposit` group: phase, phase_start_s,
    /// fall_time_s.
    fn persist(&self, f: &hdf5::File) -> Result<()> {
        write_soil(f, &self.soil)?;
        let g = f.create_group("deposit")?;
        attr_str(&g, "phase", self.phase.name())?;
        attr_f64(&g, "phase_start_s", self.phase_start_s)?;
        attr_f64(&g, "fall_time_s", self.fall_time_s)?;
        Ok(())
    }
}

/// How a deposit was made, as attributes.
pub fn deposit_provenance(cfg: &DepositConfig) -> Result<Attrs> {
    let p = cfg.protocol()?;
    let s = &cfg.settle;
    Ok(vec![
        ("seed".into(), Value::U64(cfg.seed)),
        ("grain_count".into(), Value::U64(cfg.grains as u64)),
        ("d_min_m".into(), Value::F64(cfg.d_min_m)),
        ("d_max_m".into(), Value::F64(cfg.d_max_m)),
        (
            "size_distribution".into(),
            Value::Str("uniform in area fraction: number density ∝ 1/d²".into()),
        ),
        ("gap_m".into(), Value::F64(cfg.gap_m)),
        ("box_width_m".into(), Value::F64(cfg.width())),
        ("sides".into(), Value::Str(cfg.sides.name().into())),
        ("protocol".into(), Value::Str(p.name)),
        ("deposit_friction".into(), Value::F64(p.deposit_friction)),
        (
            "deposit_drag_per_s".into(),
            Value::F64(p.deposit_drag_per_s),
        ),
        ("working_friction".into(), Value::F64(cfg.contact.friction)),
        ("gravity_m_s2".into(), Value::F64(cfg.gravity_m_s2)),
        ("dt_safety".into(), Value::F64(cfg.stepping.dt_safety)),
        ("settle_max_speed_m_s".into(), Value::F64(s.max_speed_m_s)),
        (
            "settle_kinetic_per_weight".into(),
            Value::F64(s.kinetic_per_weight),
        ),
        (
            "settle_min_phase_time_s".into(),
            Value::F64(s.min_phase_time_s),
        ),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The count-based estimate against the deposit it stands for, for both protocols' laws and
    /// both sides: dt scales as √m (ω = √(k/m)), so dt_est / dt = √(m(d_min) / m_min) with m_min
    /// the lightest sampled grain; t_fall = √(2 y/g) moves by at most 0.04 d_max / (g t_fall)
    /// for the 0.04 d_max jitter of the highest grain.
    #[test]
    fn estimate_matches_the_built_deposit() {
        for (grains, protocol, sides) in [
            (40, "dense", Sides::Periodic),
            (300, "loose", Sides::Walls),
            (1000, "medium", Sides::Periodic),
        ] {
            let config = DepositConfig {
                grains,
                protocol: protocol.into(),
                sides,
                seed: 7,
                ..Default::default()
            };
            let e = DepositEstimate::new(&config).unwrap();
            let d = Deposit::new(config.clone()).unwrap();
            let m_d_min = config.material.mass(0.5 * config.d_min_m);
            let ratio = (m_d_min / d.soil.grains.min_mass()).sqrt();
            assert!(ratio <= 1.0);
            assert!(
                (e.dt_s / d.soil.dt - ratio).abs() < 1e-12,
                "{grains}: {} {} {ratio}",
                e.dt_s,
                d.soil.dt
            );
            let bound = 0.04 * config.d_max_m / (config.gravity_m_s2 * d.fall_time_s);
            assert!(
                (e.fall_time_s - d.fall_time_s).abs() <= 1.01 * bound,
                "{grains}: {} {} {bound}",
                e.fall_time_s,
                d.fall_time_s
            );
            assert_eq!(e.time_s, expected_time_s(e.fall_time_s, &config.settle));
        }
    }

    /// A deposit the step limit refuses is refused by the estimate too, naming the same field.
    #[test]
    fn estimate_refuses_what_the_deposit_refuses() {
        let mut config = DepositConfig {
            grains: 300,
            ..Default::default()
        };
        config.stepping.dt_s = Some(1e-300);
        let a = DepositEstimate::new(&config).unwrap_err().to_string();
        let b = Deposit::new(config).err().unwrap().to_string();
        for m in [&a, &b] {
            assert!(
                m.contains("dt_s = 1e-300") && m.contains("steps per run"),
                "{m}"
            );
        }
    }
}
