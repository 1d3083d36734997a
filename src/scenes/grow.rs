//! Scene `grow`: a root grows down from `start_depth_m` below the free surface at the centre of a
//! packing (the grains its fixed element would sit inside removed, the overburden kept; 0 = the
//! paper's start on the surface). Parts: grains, walls and gravity as the packing has them, the
//! root. No rod, no lid unless asked for.
//!
//! The step interleaves the two parts in the velocity-Verlet phases: kick-drift both (the root
//! then grows), soil forces, root forces (joints, grain contacts added to the grains, walls),
//! kick both. Stops when the tip is `target_depth_m` below the surface or the grown length reaches
//! `max_length_m`. Records the root's elements every `record_every_m` of growth and the contact
//! force on the tip element averaged over every `force_sample_m` of growth.

use super::driver;
use super::soil_setup::{PreparedSoil, grains_overlapping, load_packing, remove_grains};
use super::warning::Warning;
use crate::analysis::windows::Bulk;
use crate::engine::Soil;
use crate::engine::sleep::SleepConfig;
use crate::engine::timestep::{Mode, Stepping, stiffest};
use crate::error::Result;
use crate::root::{Root, RootConfig};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub mod file;

/// Settings of a growth run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GrowConfig {
    pub root: RootConfig,
    /// Tip depth below the surface at which growth stops, m; default: down to 3 d_max above the floor.
    pub target_depth_m: Option<f64>,
    /// Grown length at which growth stops, m; default 2 × the target depth.
    pub max_length_m: Option<f64>,
    /// Growth between two recorded root frames, m; default 5 ℓ_r.
    pub record_every_m: Option<f64>,
    /// Grain frames (positions, velocities, contact-force sums) are recorded with every
    /// `grain_frame_every`-th root frame and with the last one; 0 records none. Default 1.
    /// Each costs 40 N bytes (N grains) in the growth file and its checkpoints.
    #[serde(skip_serializing_if = "is_one")]
    pub grain_frame_every: u64,
    /// Growth between two tip-force samples, m; default 0.1 ℓ_r.
    pub force_sample_m: Option<f64>,
    /// x of the root's axis, m; default the centre of the box.
    pub start_x_m: Option<f64>,
    /// Depth of the root's start (the end of its fixed element) below the free surface, m;
    /// default [`DEFAULT_START_DEPTH_D`] ⟨d⟩. The grains the fixed element would overlap are
    /// removed, the rest stay as overburden. 0 is the paper's start: just above the first grain
    /// under `start_x_m`, nothing removed.
    pub start_depth_m: Option<f64>,
    /// y of the root's start, m (overrides `start_depth_m`).
    pub start_y_m: Option<f64>,
    /// A root-only plane at the soil surface (R_r above the higher of the start point and the
    /// free surface): the root cannot grow out of the soil. Off by default: the model has no
    /// gravitropism, so a buried soft root that curls upwards reaches the surface and growth
    /// stops with `emerged` (its in-soil part counts); with the lid it would crawl along under
    /// it instead. Grains do not see the lid.
    pub surface_lid: bool,
    /// Sleeping of quiescent grains far from the root (an approximation; off by default, see
    /// [`crate::engine::sleep`]).
    #[serde(skip_serializing_if = "SleepConfig::is_off")]
    pub sleep: SleepConfig,
    /// Time step and stability monitor (`dt_s`, `dt_safety`, `[monitor]`); `dt_safety`
    /// defaults to [`GROWTH_DT_SAFETY`] (0.05), not the other scenes' 0.1.
    #[serde(flatten, deserialize_with = "growth_stepping")]
    pub stepping: Stepping,
}

/// Default `dt_safety` of a growth run, half the other scenes'
/// [`crate::engine::timestep::DEFAULT_SAFETY`], because S's time-step error was measured
/// (issue 10 item 5; BENCHMARKS.md sessions 14 and 18): at union contacts, paper-quick's 8 seeds
/// at dt_safety 0.2, 0.1 and 0.05 give S a first-order error ε(0.1) = +0.08 [−0.07, +0.23] cell
/// sd (+0.12 [−0.06, +0.30] with the 0.1 runs' spreads as the unit), so the largest step whose
/// 95 % interval stays within the bar (half a 10-seed cell's standard error, 0.5/√10 = 0.158
/// sd) is 0.070 (0.053 in the second unit). 0.05 is within it in both units and is itself a
/// measured level (0.1 − 0.05 moved S by −0.05 ± 0.20 sd). It costs twice the growth steps of 0.1.
pub const GROWTH_DT_SAFETY: f64 = 0.05;

fn growth_stepping<'de, D>(d: D) -> std::result::Result<Stepping, D::Error>
where
    D: serde::Deserializer<'de>,
{
    Stepping::deserialize_with_safety(d, GROWTH_DT_SAFETY)
}
fn is_one(v: &u64) -> bool {
    *v == 1
}
impl GrowConfig {
    /// Checks the growth settings that do not need the packing (the root's are checked by
    /// [`RootConfig::validate`]); a job checks them before any run starts.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("target_depth_m", self.target_depth_m),
            ("max_length_m", self.max_length_m),
            ("record_every_m", self.record_every_m),
            ("force_sample_m", self.force_sample_m),
        ] {
            if let Some(v) = v {
                crate::error::require_in(name, v, 1e-9, 1e3)?;
            }
        }
        self.sleep.validate()?;
        self.stepping.validate()
    }
}

impl Default for GrowConfig {
    fn default() -> Self {
        GrowConfig {
            root: RootConfig::default(),
            target_depth_m: None,
            max_length_m: None,
            record_every_m: None,
            grain_frame_every: 1,
            force_sample_m: None,
            start_x_m: None,
            start_depth_m: None,
            start_y_m: None,
            surface_lid: false,
            sleep: SleepConfig::default(),
            stepping: Stepping::with_safety(GROWTH_DT_SAFETY),
        }
    }
}

/// One recorded shape of the root.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RootFrame {
    pub time_s: f64,
    pub grown_length_m: f64,
    pub center: Vec<[f64; 2]>,
    pub angle: Vec<f64>,
    pub length: Vec<f64>,
    pub joint_kb: Vec<f64>,
    pub joint_alpha0: Vec<f64>,
}

impl RootFrame {
    pub fn of(root: &Root, time_s: f64) -> Self {
        RootFrame {
            time_s,
            grown_length_m: root.grown_length(),
            center: root.center.clone(),
            angle: root.angle.clone(),
            length: root.length.clone(),
            joint_kb: root.joint_kb.clone(),
            joint_alpha0: root.joint_alpha0.clone(),
        }
    }
}

/// Grain frames: the soil at some of the root frames (N grains each, rows frame-major).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GrainFrames {
    /// Index into the root frames of each grain frame (same time).
    pub root_frame: Vec<u64>,
    /// Grain centres, m: frame f is rows f N..(f + 1) N.
    pub position: Vec<[f64; 2]>,
    /// Grain velocities, m/s.
    pub velocity: Vec<[f64; 2]>,
    /// Σ |f_c| over each grain's grain and wall contacts (spring part), N.
    pub contact_force_n: Vec<f64>,
}

impl GrainFrames {
    /// Appends the soil's current state as the grain frame of root frame `root_frame`.
    pub fn push(&mut self, soil: &Soil, root_frame: usize) {
        self.root_frame.push(root_frame as u64);
        self.position.extend_from_slice(&soil.grains.pos);
        self.velocity.extend_from_slice(&soil.grains.vel);
        self.contact_force_n.extend(soil.contact_force_sums());
    }
}

/// Tip-force samples (one row per sample).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TipForces {
    pub time_s: Vec<f64>,
    pub grown_length_m: Vec<f64>,
    pub tip: Vec<[f64; 2]>,
    /// −F·u averaged over the sample: the soil's push against growth, N.
    pub axial_n: Vec<f64>,
    /// F·(ẑ × u) averaged over the sample, N.
    pub lateral_n: Vec<f64>,
}

/// The energy balance's time series (one row per sample, J unless stated).
///
/// E = kinetic (grains + root) + elastic (contacts: grain-grain, grain-wall, root-grain,
/// root-wall; root: joints' normal and bending springs) + gravitational potential of the grains.
/// The balance error is E(t) − E(0) − W_growth − W_events + D(t): zero for exact integration
/// (velocity-Verlet leaves an O(dt²) error; anything unaccounted shows up here too).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EnergyLog {
    pub time_s: Vec<f64>,
    pub grown_length_m: Vec<f64>,
    pub kinetic_grains_j: Vec<f64>,
    pub kinetic_root_j: Vec<f64>,
    pub elastic_contacts_j: Vec<f64>,
    pub elastic_root_j: Vec<f64>,
    pub potential_j: Vec<f64>,
    /// W_growth: work of the kinematic elongation on what the tip element touches, Σ ∫ F·v_g dt.
    pub growth_work_j: Vec<f64>,
    /// W_events: energy put in by discrete growth events (new elements' kinetic energy minus
    /// bending energy released at maturation).
    pub event_work_j: Vec<f64>,
    /// D: energy dissipated by contact dashpots, Coulomb slip and joint dashpots.
    pub dissipated_j: Vec<f64>,
    pub balance_error_j: Vec<f64>,
}

/// One column of [`EnergyLog`]: dataset name under `/energy`, unit, description, and the field
/// (read and written through the same entry, so the file and the struct cannot drift apart).
pub struct EnergyColumn {
    pub name: &'static str,
    pub unit: &'static str,
    pub description: &'static str,
    pub get: fn(&EnergyLog) -> &Vec<f64>,
    pub get_mut: fn(&mut EnergyLog) -> &mut Vec<f64>,
}

/// An [`EnergyColumn`] of the field `$field`.
macro_rules! energy_column {
    ($field:ident, $name:literal, $unit:literal, $description:literal) => {
        EnergyColumn {
            name: $name,
            unit: $unit,
            description: $description,
            get: |e| &e.$field,
            get_mut: |e| &mut e.$field,
        }
    };
}

impl EnergyLog {
    /// The columns in file order: the one list the log is written, read and described by.
    #[rustfmt::skip]
    pub const COLUMNS: [EnergyColumn; 11] = [
        energy_column!(time_s, "time", "s", "time of each sample (s)"),
        energy_column!(grown_length_m, "grown_length", "m", "grown root length at each sample (m)"),
        energy_column!(kinetic_grains_j, "kinetic_grains", "J",
            "kinetic energy of the grains, translation + rotation"),
        energy_column!(kinetic_root_j, "kinetic_root", "J",
            "kinetic energy of the root elements (with the inertia scaling λ)"),
        energy_column!(elastic_contacts_j, "elastic_contacts", "J",
            "elastic energy of grain-grain, grain-wall, grain-root and root-wall contacts, ½ k_n δ² + ½ k_t s²"),
        energy_column!(elastic_root_j, "elastic_root", "J",
            "elastic energy of the root's joints, ½ k_j |gap|² + ½ K (α − α0)²"),
        energy_column!(potential_j, "potential", "J",
            "gravitational potential energy of the grains relative to y = 0"),
        energy_column!(growth_work_j, "growth_work", "J",
            "W_growth: work of the kinematic elongation on what the tip element touches, ∫ Σ F·(s/ℓ) v_g u dt (trapezoidal)"),
        energy_column!(event_work_j, "event_work", "J",
            "W_events: kinetic energy of new elements minus bending energy released when maturing joints reset α0"),
        energy_column!(dissipated_j, "dissipated", "J",
            "D: energy dissipated by contact dashpots, Coulomb slip and joint dashpots"),
        energy_column!(balance_error_j, "balance_error", "J",
            "E(t) − E(0) − W_growth − W_events + D(t), E = kinetic + elastic + potential"),
    ];
}

/// Why a growth stopped; files store [`StopReason::name`] as `/run@stop_reason`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// Not stopped yet (stored as "").
    Growing,
    /// The tip reached the target depth.
    TargetDepth,
    /// The root reached its largest length.
    MaxLength,
    /// The tip came back out above the surface by more than d_max: nothing then holds a root
    /// without gravitropism.
    Emerged,
    /// The tip's cap reached the box's floor wall: the domain ends there.
    Floor,
}

impl StopReason {
    const ALL: [StopReason; 5] = [
        StopReason::Growing,
        StopReason::TargetDepth,
        StopReason::MaxLength,
        StopReason::Emerged,
        StopReason::Floor,
    ];

    pub fn name(&self) -> &'static str {
        match self {
            StopReason::Growing => "",
            StopReason::TargetDepth => "target_depth",
            StopReason::MaxLength => "max_length",
            StopReason::Emerged => "emerged",
            StopReason::Floor => "floor",
        }
    }

    /// The reason a file names, None for a name no version of the program writes.
    pub fn from_name(name: &str) -> Option<StopReason> {
        Self::ALL.into_iter().find(|r| r.name() == name)
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

impl PartialEq<&str> for StopReason {
    fn eq(&self, other: &&str) -> bool {
        self.name() == *other
    }
}

/// Running sums of a growth's energy balance and the overlap maxima of its checks (restart
/// state: saved in checkpoints as `/energy/account`, in field order).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyAccount {
    /// E(0), J.
    pub initial_j: f64,
    /// W_growth so far, J.
    pub growth_work_j: f64,
    /// W_events so far, J.
    pub event_work_j: f64,
    /// D so far, J.
    pub dissipated_j: f64,
    /// Growth power at the last step (for the trapezoidal rule), W.
    pub growth_power_w: f64,
    /// Largest grain-root overlap seen at the checks, m.
    pub max_root_overlap_m: f64,
    /// Largest grain-grain or grain-wall overlap seen at the checks, m.
    pub max_grain_overlap_m: f64,
}

/// One field of [`EnergyAccount`]: what it is, its unit, and the field.
pub type AccountField = (
    &'static str,
    &'static str,
    fn(&mut EnergyAccount) -> &mut f64,
);

impl EnergyAccount {
    /// The fields in file order (`/energy/account`), with what they are and their unit: the one
    /// list the account is written, read and described by.
    #[rustfmt::skip]
    pub const FIELDS: [AccountField; 7] = [
        ("E(0)", "J", |a| &mut a.initial_j),
        ("W_growth", "J", |a| &mut a.growth_work_j),
        ("W_events", "J", |a| &mut a.event_work_j),
        ("D", "J", |a| &mut a.dissipated_j),
        ("growth power of the last step", "W", |a| &mut a.growth_power_w),
        ("largest grain-root overlap", "m", |a| &mut a.max_root_overlap_m),
        ("largest grain-grain/grain-wall overlap", "m", |a| &mut a.max_grain_overlap_m),
    ];

    /// Number of fields (the length of `/energy/account`).
    pub const LEN: usize = Self::FIELDS.len();

    /// The fields in file order.
    pub fn to_array(&self) -> [f64; Self::LEN] {
        let mut a = *self;
        Self::FIELDS.map(|(_, _, field)| *field(&mut a))
    }

    /// From the fields in file order.
    pub fn from_array(values: [f64; Self::LEN]) -> Self {
        let mut a = EnergyAccount::default();
        for ((_, _, field), v) in Self::FIELDS.iter().zip(values) {
            *field(&mut a) = v;
        }
        a
    }
}

/// Relative balance error |E − E0 − W + D| / max(W_growth + |W_events|, D, |E − E0|) above which a
/// run's results carry `energy_balance_warning`.
pub const ENERGY_WARNING_RELATIVE: f64 = 0.05;
/// Energy scale below which the relative error is not meaningful (nothing happened), J.
pub const ENERGY_FLOOR_J: f64 = 1e-12;

/// Default start depth below the free surface, in ⟨d⟩. A θ window counts only d_max + R_r below
/// the surface (about 1.5-2 ⟨d⟩ for the polydisperse packings here), so a root started at the
/// surface loses its first windows, and a soft root that turns early never reaches the bulk;
/// 4 ⟨d⟩ puts the start two grain layers below that band, under an overburden of about four
/// layers, while leaving most of the box's depth (≥ 17 ⟨d⟩ even for 300 grains) to grow into.
pub const DEFAULT_START_DEPTH_D: f64 = 4.0;

/// Where the root's fixed element starts: `start_y_m` if given, else `start_depth_m` (default
/// [`DEFAULT_START_DEPTH_D`] ⟨d⟩) below the surface, refused unless above the depth where
/// growth stops and with the tip's cap above the floor; 0 = on the surface grains.
fn start_point(config: &GrowConfig, prep: &PreparedSoil, target_depth_m: f64) -> Result<[f64; 2]> {
    let x = config.start_x_m.unwrap_or_else(|| prep.centre_x());
    match config.start_y_m {
        Some(y) => Ok([x, y]),
        None => {
            let depth = config
                .start_depth_m
                .unwrap_or(DEFAULT_START_DEPTH_D * prep.mean_diameter_m);
            // Above the depth where growth stops, and the tip's cap above the floor.
            let deepest =
                target_depth_m.min(prep.surface_y_m - prep.floor_y_m - config.root.radius_m);
            if !(depth >= 0.0 && depth < deepest) {
                return Err(crate::Error::input(
                    "start_depth_m",
                    depth,
                    format!(
                        "must be in [0, {deepest:.3e}) m: the root must start above target_depth_m = {target_depth_m:.3e} m, where growth stops, and R_r above the floor, {:.3e} m below the surface",
                        prep.surface_y_m - prep.floor_y_m
                    ),
                ));
            }
            if depth > 0.0 {
                Ok([x, prep.surface_y_m - depth])
            } else {
                Ok(prep.start_point(x, config.root.radius_m))
            }
        }
    }
}

/// Growth per step must be a small part of an element (else an element would be born longer
/// than ℓ_r, and contacts would be hit rather than loaded).
fn check_growth_per_step(root: &RootConfig, dt_s: f64) -> Result<()> {
    let per_step = root.growth_rate_m_s * dt_s;
    if per_step > MAX_GROWTH_PER_STEP * root.element_length_m {
        return Err(crate::Error::input(
            "root.growth_rate_m_s",
            root.growth_rate_m_s,
            format!(
                "grows v_g dt = {per_step:.3e} m per step (dt = {:.3e} s): must be <= {MAX_GROWTH_PER_STEP} ℓ_r = {:.3e} m, i.e. v_g <= {:.3e} m/s",
                dt_s,
                MAX_GROWTH_PER_STEP * root.element_length_m,
                MAX_GROWTH_PER_STEP * root.element_length_m / dt_s
            ),
        ));
    }
    Ok(())
}

/// Largest growth per time step as a fraction of ℓ_r.
pub const MAX_GROWTH_PER_STEP: f64 = 0.01;

/// A growth run in progress (resumable: everything here is saved in a checkpoint).
#[derive(Clone)]
pub struct Growth {
    pub config: GrowConfig,
    pub soil: Soil,
    pub root: Root,
    pub surface_y_m: f64,
    pub floor_y_m: f64,
    pub mean_diameter_m: f64,
    /// Largest grain diameter, m.
    pub d_max_m: f64,
    pub target_depth_m: f64,
    pub max_length_m: f64,
    pub frames: Vec<RootFrame>,
    /// The soil at (some of) the root frames, see `GrowConfig::grain_frame_every`.
    pub grain_frames: GrainFrames,
    pub tip_forces: TipForces,
    /// Running sums of the current force sample: (axial, lateral, steps).
    pub accumulator: [f64; 3],
    /// Energy balance time series.
    pub energy: EnergyLog,
    /// Running sums of the energy balance and overlap maxima.
    pub energy_account: EnergyAccount,
    /// What limits the time step.
    pub stiffest_mode: String,
    pub done: bool,
    /// Why growth stopped ([`StopReason::Growing`] until it does).
    pub stop_reason: StopReason,
    /// Height of the root-only lid, m (None without a lid).
    pub lid_y_m: Option<f64>,
}

impl Growth {
    /// Loads the packing, sets the gap from β, places the root, chooses dt.
    pub fn new(packing: &Path, config: GrowConfig) -> Result<Self> {
        // Load with no gap; `from_prepared` validates β against this packing's smallest grain
        // (naming root.beta) and then sets the inner radii from the root's gap.
        let fraction = config.stepping.monitor.max_overlap_fraction;
        let prep = load_packing(packing, 0.0, fraction)?;
        Self::from_prepared(prep, config)
    }

    pub fn from_prepared(prep: PreparedSoil, config: GrowConfig) -> Result<Self> {
        let r_min = prep.soil.grains.min_radius();
        config.root.validate(r_min)?;
        config.stepping.monitor.validate()?;
        prep.check_width_for("root.radius_m", config.root.radius_m)?;
        let PreparedSoil {
            mut soil,
            surface_y_m,
            floor_y_m,
            d_max_m,
            mean_diameter_m,
        } = prep;
        let gap = config.root.gap_m();
        for i in 0..soil.grains.len() {
            soil.grains.inner_radius[i] = soil.grains.radius[i] - 0.5 * gap;
        }
        let default_depth =
            (surface_y_m - floor_y_m - 3.0 * d_max_m).max(config.root.element_length_m);
        config.validate()?;
        let target_depth_m = config.target_depth_m.unwrap_or(default_depth);
        let max_length_m = config.max_length_m.unwrap_or(2.0 * target_depth_m);
        let soil_modes = soil.modes();
        let soil_crit = stiffest(&soil_modes)
            .map(|m| m.dt_crit_s)
            .unwrap_or(f64::INFINITY);
        let prep = PreparedSoil {
            soil,
            surface_y_m,
            floor_y_m,
            d_max_m,
            mean_diameter_m,
        };
        let start = start_point(&config, &prep, target_depth_m)?;
        let config_lid = config
            .surface_lid
            .then(|| start[1].max(surface_y_m) + config.root.radius_m);
        let mut soil = prep.soil;
        let fixed = [start, [start[0], start[1] + config.root.element_length_m]];
        let inside = grains_overlapping(&soil.grains, fixed, config.root.radius_m);
        remove_grains(&mut soil, &inside);
        if config.sleep.enabled {
            // Compact patches of grains per kernel block, so that sleeping ones are skipped.
            soil.reorder_spatially(mean_diameter_m);
        }
        let m_min = soil.grains.min_mass();
        let root = Root::new(
            config.root.clone(),
            &soil.law,
            start,
            soil.neighbors.skin_m,
            soil_crit,
            m_min,
            soil.period(),
        );
        let mut modes: Vec<Mode> = soil_modes;
        modes.extend(root.modes(m_min));
        soil.dt = config.stepping.dt(&modes)?;
        config.stepping.check_steps(
            &modes,
            soil.dt,
            max_length_m / config.root.growth_rate_m_s,
            "growth.max_length_m / root.growth_rate_m_s",
        )?;
        check_growth_per_step(&config.root, soil.dt)?;
        let stiffest_mode = stiffest(&modes).map(|m| m.what.clone()).unwrap_or_default();
        let mut g = Growth {
            config,
            soil,
            root,
            surface_y_m,
            floor_y_m,
            mean_diameter_m,
            d_max_m,
            target_depth_m,
            max_length_m,
            frames: Vec::new(),
            grain_frames: GrainFrames::default(),
            tip_forces: TipForces::default(),
            accumulator: [0.0; 3],
            energy: EnergyLog::default(),
            energy_account: EnergyAccount::default(),
            stiffest_mode,
            done: false,
            stop_reason: StopReason::Growing,
            lid_y_m: config_lid,
        };
        g.soil.account_energy = true;
        g.soil.prime();
        let walls = g.root_walls();
        g.root
            .compute_forces(&mut g.soil.grains, walls.as_ref(), 0.0, None);
        g.soil.set_sleep(g.config.sleep);
        g.pin_near_root();
        g.push_frame(false);
        g.energy_account.initial_j = g.total_energy();
        g.energy_account.growth_power_w = g.root.last_growth_power_w;
        g.record_energy();
        Ok(g)
    }

    /// Kinetic energy of grains and root, J.
    pub fn kinetic_energies(&self) -> (f64, f64) {
        (self.soil.kinetic_energy(), self.root.kinetic_energy())
    }

    /// Total mechanical energy E (kinetic + elastic + potential), J.
    pub fn total_energy(&self) -> f64 {
        self.soil.kinetic_energy()
            + self.root.kinetic_energy()
            + self.soil.elastic_energy()
            + self.root.last_contact_elastic_j
            + self.root.elastic_energy()
            + self.soil.potential_energy()
    }

    /// E(t) − E(0) − W_growth − W_events + D(t), J.
    pub fn balance_error(&self) -> f64 {
        let a = &self.energy_account;
        self.total_energy() - a.initial_j - a.growth_work_j - a.event_work_j + a.dissipated_j
    }

    /// The energy scale the balance error is compared with: max(W_growth + |W_events|, D, |E − E0|), J.
    pub fn energy_scale(&self) -> f64 {
        let a = &self.energy_account;
        (a.growth_work_j.abs() + a.event_work_j.abs())
            .max(a.dissipated_j.abs())
            .max((self.total_energy() - a.initial_j).abs())
    }

    /// Largest |balance error| / scale over the recorded rows, the scale being the largest so far
    /// of W_growth + |W_events|, D, |E − E0| and the kinetic + elastic energy present (0 while it
    /// is below [`ENERGY_FLOOR_J`]).
    pub fn max_relative_balance_error(&self) -> f64 {
        let e = &self.energy;
        let mut running: f64 = 0.0;
        (0..e.time_s.len())
            .map(|k| {
                let present = e.kinetic_grains_j[k]
                    + e.kinetic_root_j[k]
                    + e.elastic_contacts_j[k]
                    + e.elastic_root_j[k];
                let scale = (e.growth_work_j[k].abs() + e.event_work_j[k].abs())
                    .max(present)
                    .max(e.dissipated_j[k].abs())
                    .max(
                        (e.kinetic_grains_j[k]
                            + e.kinetic_root_j[k]
                            + e.elastic_contacts_j[k]
                            + e.elastic_root_j[k]
                            + e.potential_j[k]
                            - self.energy_account.initial_j)
                            .abs(),
                    );
                running = running.max(scale);
                if running > ENERGY_FLOOR_J {
                    e.balance_error_j[k].abs() / running
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max)
    }

    /// The warning a run carries if its balance is off by more than [`ENERGY_WARNING_RELATIVE`].
    pub fn energy_warning(&self) -> Option<Warning> {
        let rel = self.max_relative_balance_error();
        (rel > ENERGY_WARNING_RELATIVE).then(|| Warning::EnergyBalance {
            relative_error: rel,
            limit: ENERGY_WARNING_RELATIVE,
            final_error_j: self.balance_error(),
            growth_work_j: self.energy_account.growth_work_j,
            dissipated_j: self.energy_account.dissipated_j,
            dt_s: self.soil.dt,
        })
    }

    /// Appends a row to the energy series.
    fn record_energy(&mut self) {
        let (kg, kr) = self.kinetic_energies();
        let ec = self.soil.elastic_energy() + self.root.last_contact_elastic_j;
        let er = self.root.elastic_energy();
        let pot = self.soil.potential_energy();
        let a = self.energy_account;
        let err = kg + kr + ec + er + pot - a.initial_j - a.growth_work_j - a.event_work_j
            + a.dissipated_j;
        let e = &mut self.energy;
        e.time_s.push(self.soil.time);
        e.grown_length_m.push(self.root.grown_length());
        e.kinetic_grains_j.push(kg);
        e.kinetic_root_j.push(kr);
        e.elastic_contacts_j.push(ec);
        e.elastic_root_j.push(er);
        e.potential_j.push(pot);
        e.growth_work_j.push(a.growth_work_j);
        e.event_work_j.push(a.event_work_j);
        e.dissipated_j.push(a.dissipated_j);
        e.balance_error_j.push(err);
    }

    /// Records a root frame and, every `grain_frame_every`-th frame and at the `last`, the grains.
    /// A frame at the time of the previous one (growth stopped on a recording step) is not
    /// repeated, so frame times increase strictly.
    fn push_frame(&mut self, last: bool) {
        if self
            .frames
            .last()
            .is_none_or(|f| f.time_s != self.soil.time)
        {
            self.frames.push(RootFrame::of(&self.root, self.soil.time));
        }
        let k = self.frames.len() - 1;
        let every = self.config.grain_frame_every;
        let due = every > 0 && (last || (k as u64).is_multiple_of(every));
        if due && self.grain_frames.root_frame.last() != Some(&(k as u64)) {
            self.grain_frames.push(&self.soil, k);
        }
    }

    fn record_every(&self) -> f64 {
        self.config
            .record_every_m
            .unwrap_or(5.0 * self.config.root.element_length_m)
    }

    fn force_sample(&self) -> f64 {
        self.config
            .force_sample_m
            .unwrap_or(0.1 * self.config.root.element_length_m)
    }

    /// Tip depth below the surface, m.
    pub fn tip_depth(&self) -> f64 {
        self.surface_y_m - self.root.tip()[1]
    }

    /// Fraction of the way to the stopping condition.
    pub fn progress(&self) -> f64 {
        (self.tip_depth() / self.target_depth_m)
            .max(self.root.grown_length() / self.max_length_m)
            .clamp(0.0, 1.0)
    }

    /// The bulk where the root's θ windows count: d_max + R_r inside the floor, the free surface
    /// and any side wall (see [`crate::analysis::windows`]).
    pub fn bulk(&self) -> Bulk {
        Bulk {
            floor_y_m: self.floor_y_m,
            surface_y_m: self.surface_y_m,
            walls_x_m: self
                .soil
                .walls
                .and_then(|w| Some([w.left_x_m?, w.right_x_m?])),
            margin_m: self.d_max_m + self.config.root.radius_m,
        }
    }

    /// The planes the root touches: the soil's walls and, if set, the lid as a top wall.
    pub fn root_walls(&self) -> Option<crate::engine::Walls> {
        match (self.soil.walls, self.lid_y_m) {
            (w, None) => w,
            (Some(w), Some(y)) => Some(crate::engine::Walls {
                top_y_m: Some(y),
                ..w
            }),
            (None, Some(y)) => Some(crate::engine::Walls {
                left_x_m: None,
                right_x_m: None,
                bottom_y_m: None,
                top_y_m: Some(y),
            }),
        }
    }

    /// With sleeping on, keeps awake the grains within `sleep.root_margin_d` ⟨d⟩ of the
    /// root's surface.
    fn pin_near_root(&mut self) {
        if self.soil.sleep.is_none() {
            return;
        }
        let margin = self.config.sleep.root_margin_d * self.mean_diameter_m;
        let pins = crate::root::capsule_contacts::grains_near(
            &self.root.segments(),
            self.config.root.radius_m,
            &self.soil.grains,
            margin,
            self.soil.period(),
        );
        self.soil.set_pinned(pins);
    }

    /// One step of soil and root, and the step's tip-force and frame records.
    pub fn step(&mut self) {
        let dt = self.soil.dt;
        self.soil.kick_drift();
        self.root.kick_drift(dt);
        self.soil.compute_forces();
        let walls = self.root_walls();
        let soil_list = Some(self.soil.neighbors.view());
        self.root
            .compute_forces(&mut self.soil.grains, walls.as_ref(), dt, soil_list);
        if self.soil.sleep_due() {
            self.pin_near_root();
        }
        self.soil.kick();
        self.root.kick(dt);
        // Energy balance: trapezoidal growth work, dissipation and growth events of the step.
        let a = &mut self.energy_account;
        let p = self.root.last_growth_power_w;
        a.growth_work_j += 0.5 * dt * (a.growth_power_w + p);
        a.growth_power_w = p;
        a.dissipated_j += self.soil.last_dissipated_j + self.root.last_dissipated_j;
        a.event_work_j += self.root.last_event_energy_j;
        // Tip force sample.
        let t = self.root.len() - 1;
        let u = self.root.axis(t);
        let f = self.root.contact_force[t];
        self.accumulator[0] += -(f[0] * u[0] + f[1] * u[1]);
        self.accumulator[1] += -f[0] * u[1] + f[1] * u[0];
        self.accumulator[2] += 1.0;

        self.record();
    }

    fn record(&mut self) {
        let grown = self.root.grown_length();
        let sample = self.force_sample();
        let last_f = self
            .tip_forces
            .grown_length_m
            .last()
            .copied()
            .unwrap_or(0.0);
        if grown - last_f >= sample && self.accumulator[2] > 0.0 {
            let n = self.accumulator[2];
            self.tip_forces.time_s.push(self.soil.time);
            self.tip_forces.grown_length_m.push(grown);
            self.tip_forces.tip.push(self.root.tip());
            self.tip_forces.axial_n.push(self.accumulator[0] / n);
            self.tip_forces.lateral_n.push(self.accumulator[1] / n);
            self.accumulator = [0.0; 3];
        }
        let last_frame = self.frames.last().map(|f| f.grown_length_m).unwrap_or(0.0);
        if grown - last_frame >= self.record_every() {
            self.push_frame(false);
        }
    }

    /// Advances up to `max_steps`; returns true when growth is finished ([`driver::advance`]:
    /// checks on multiples of `monitor.check_interval_steps`, so the trajectory and the stopping
    /// step do not depend on how the run is cut into calls).
    pub fn advance(&mut self, max_steps: u64) -> Result<bool> {
        driver::advance(self, max_steps)
    }

    /// The monitor, the root's own bounds and the stop conditions (every check interval).
    fn check_and_stop(&mut self) -> Result<()> {
        let b = self.config.stepping.monitor;
        let a = &mut self.energy_account;
        a.max_root_overlap_m = a.max_root_overlap_m.max(self.root.last_max_overlap);
        let mut grain_overlap = self.soil.last_max_overlap;
        if let Some(w) = &self.soil.walls {
            grain_overlap = grain_overlap.max(w.max_overlap(&self.soil.grains));
        }
        a.max_grain_overlap_m = a.max_grain_overlap_m.max(grain_overlap);
        self.soil.check(&b)?;
        self.root.check(
            self.soil.time,
            self.soil.step,
            self.soil.dt,
            b.max_overlap_fraction,
            b.max_speed_m_s,
        )?;
        let reason = if self.tip_depth() >= self.target_depth_m {
            StopReason::TargetDepth
        } else if self.root.grown_length() >= self.max_length_m {
            StopReason::MaxLength
        } else if self
            .soil
            .walls
            .and_then(|w| w.bottom_y_m)
            .is_some_and(|floor| self.root.tip()[1] - self.root.cfg.radius_m <= floor)
        {
            StopReason::Floor
        } else if self.tip_depth() < -self.d_max_m {
            StopReason::Emerged
        } else {
            StopReason::Growing
        };
        if reason != StopReason::Growing {
            self.done = true;
            self.stop_reason = reason;
            self.push_frame(true);
        }
        let last = self.energy.grown_length_m.last().copied().unwrap_or(0.0);
        if self.done || self.root.grown_length() - last >= self.force_sample() {
            self.record_energy();
        }
        Ok(())
    }
}

impl Growth {
    /// Length, tip depth and (with sleeping on) the sleeping grains, for progress lines.
    fn status_line(&self) -> String {
        let sleeping = match &self.soil.sleep {
            Some(s) => format!(", {} of {} grains asleep", s.sleeping, s.asleep.len()),
            None => String::new(),
        };
        format!(
            "length {:.1} mm, depth {:.1} mm{sleeping}",
            1e3 * self.root.grown_length(),
            1e3 * self.tip_depth()
        )
    }
}

driver::packing_scene!(Growth, file::fill_growth, Growth::status_line);
