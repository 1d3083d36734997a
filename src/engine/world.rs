//! The soil: grains, optional walls and gravity, the neighbour list, and the velocity-Verlet
//! step split into phases so that a scene can interleave other parts (a root, a rod):
//!
//! 1. [`Soil::kick_drift`]:   v ← v + ½ dt F/m,  ω ← ω + ½ dt τ/I,  x ← x + dt v
//! 2. [`Soil::compute_forces`]: F, τ at the new positions; dashpots and tangential springs read
//!    the velocities predicted at the new time (v + ½ dt F/m), not the half-step ones
//! 3. [`Soil::kick`]:          v ← v + ½ dt F/m,  ω ← ω + ½ dt τ/I
//!
//! This is the scheme of LAMMPS's `fix nve/sphere` apart from that predicted velocity. Forces are part of the state: a saved state
//! carries them so that a resumed run continues bitwise.
//!
//! Sides: walls (the [`Walls`] planes) or periodic along x ([`Soil::set_period`]): the drift
//! wraps every grain back into [0, W) and pairs interact through their nearest image.

use super::contact_law::LawCoefficients;
use super::contacts::{
    PAIR_CHUNK, PREFETCH_FROM_GRAINS, PairInputs, PairSlice, PairTable, Scatter, enter_helped,
    pair_pass, pool_helpers,
};
use super::crew::CrewSlot;
use super::monitor::Bounds;
use super::neighbors::NeighborList;
use super::periodic::{PeriodicX, displacement};
use super::sleep::{SleepConfig, SleepState};
use super::split::{MIN_SHARE_GRAINS, Shares, split_contacts};
use super::split_choice::SplitChoice;
use super::timestep::Mode;
use super::verlet::{Drive, Motion, body_force};
use super::{ContactLaw, Grains, Material, Vec2, Walls};
use crate::error::{Error, Result};

/// Grains with their contacts, walls and gravity.
#[derive(Clone, Debug)]
pub struct Soil {
    pub grains: Grains,
    pub material: Material,
    pub law: ContactLaw,
    coeffs: LawCoefficients,
    /// Box walls, if the scene has any.
    pub walls: Option<Walls>,
    /// Tangential history per grain and wall (left, right, bottom, top); empty without walls.
    pub wall_shear: Vec<[f64; 4]>,
    /// Gravitational acceleration, m/s², if the scene has gravity.
    pub gravity: Option<Vec2>,
    pub neighbors: NeighborList,
    /// Time step, s.
    pub dt: f64,
    /// Physical time, s.
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Largest grain-grain overlap seen in the last force computation, m.
    pub last_max_overlap: f64,
    /// Energy dissipated by grain-grain and grain-wall contacts (dashpots and Coulomb slip) in the
    /// last force computation, J (0 when histories were not advanced).
    pub last_dissipated_j: f64,
    /// Whether force evaluations add up the dissipated energy (growth runs' energy balance);
    /// off, the hot loop skips that work.
    pub account_energy: bool,
    /// Viscous drag rate γ on every grain, 1/s (0: none). Only a preparation protocol uses it.
    pub drag_per_s: f64,
    /// Threads the contact passes may split over (1: one loop, unless the ensemble pool the soil
    /// runs on has idle workers, see [`super::contacts::Helpers`]). The passes give bitwise the same
    /// forces either way; split, they run on the soil's crew, helpers from the current rayon
    /// pool (see [`super::crew`]).
    pub force_threads: usize,
    /// Per-pair constants and force buffers, in neighbour-list order.
    pairs: PairTable,
    /// The grains' shares when the contact pass is split (see [`super::split`]), and the
    /// helpers that run them.
    shares: Shares,
    crew: CrewSlot,
    /// Per wall, the grains that can reach it before the next list build.
    wall_near: WallNear,
    /// Sleeping grains, if on (see [`super::sleep`]); None: every grain is integrated.
    pub sleep: Option<SleepState>,
    /// Whether offered help is worth taking (timing only; no effect on results).
    split: SplitChoice,
    /// Left by [`Soil::kick_drift`] for the force evaluation of the same step, which takes it.
    drifted: Option<Drifted>,
}

/// What [`Soil::kick_drift`] did beyond kicking and drifting, for the force evaluation that
/// follows: the accumulators hold the body forces, and the grains' largest squared
/// displacement since the last list build (m²) is known, if the list had been built.
#[derive(Clone, Copy, Debug)]
struct Drifted {
    worst_move_d2: Option<f64>,
}

/// The grains that can touch each wall before the next neighbour-list build: those within their
/// radius plus one skin of it when the list was built (a grain moves at most half a skin from
/// its position at the build, and the wall list is made at most half a skin after it).
#[derive(Clone, Debug, Default)]
struct WallNear {
    /// List generation and walls the lists were made for.
    made_for: Option<(u64, Walls)>,
    grains: [Vec<u32>; 4],
}

impl Soil {
    /// Assembles a soil. `skin_m` is the Verlet skin. The time step is set later by the scene
    /// (it may depend on other parts); forces are computed once here so the first kick is valid.
    pub fn new(
        grains: Grains,
        material: Material,
        law: ContactLaw,
        walls: Option<Walls>,
        gravity: Option<Vec2>,
        skin_m: f64,
    ) -> Self {
        let n = grains.len();
        let wall_shear = if walls.is_some() {
            vec![[0.0; 4]; n]
        } else {
            Vec::new()
        };
        Soil {
            grains,
            material,
            coeffs: law.coefficients(),
            law,
            walls,
            wall_shear,
            gravity,
            neighbors: NeighborList::new(skin_m),
            dt: 0.0,
            time: 0.0,
            step: 0,
            last_max_overlap: 0.0,
            last_dissipated_j: 0.0,
            account_energy: false,
            drag_per_s: 0.0,
            force_threads: 1,
            pairs: PairTable::default(),
            shares: Shares::default(),
            crew: CrewSlot::default(),
            wall_near: WallNear::default(),
            sleep: None,
            split: SplitChoice::default(),
            drifted: None,
        }
    }

    /// Makes the sides periodic with period W along x (or not, with `None`): grains are wrapped
    /// into [0, W) and the neighbour list is rebuilt on the next force evaluation. Side walls,
    /// if any, must be removed by the caller (a periodic soil has none).
    pub fn set_period(&mut self, period: Option<PeriodicX>) {
        if let Some(p) = period {
            for x in &mut self.grains.pos {
                x[0] = p.wrap(x[0]);
            }
        }
        let skin = self.neighbors.skin_m;
        let mut nl = NeighborList::new(skin);
        nl.period = period;
        if !self.neighbors.is_empty() {
            // Carry the histories over to a list built with the new geometry.
            let old = std::mem::take(&mut self.neighbors);
            nl.build(&self.grains.pos, &self.grains.radius);
            for k in 0..old.len() {
                nl.set_shear(old.first[k], old.second[k], old.shear[k]);
            }
        }
        self.neighbors = nl;
    }

    /// Renumbers the grains in Z (Morton) order of cells of side `cell_m`, so that grains near
    /// each other in space are near each other in the arrays and in the pair list (a block of
    /// the contact kernel then covers a compact patch, which sleeping can skip whole). Histories
    /// move with their pairs; the physics is unchanged, the summation order (round-off) is not.
    /// Returns the order (new grain k is old grain `order[k]`).
    pub fn reorder_spatially(&mut self, cell_m: f64) -> Vec<usize> {
        let g = &self.grains;
        let lo = g
            .pos
            .iter()
            .fold([f64::INFINITY; 2], |m, p| [m[0].min(p[0]), m[1].min(p[1])]);
        let cell = |v: f64, o: f64| (((v - o) / cell_m).max(0.0) as u64).min(u32::MAX as u64);
        let key = |p: &Vec2| morton(cell(p[0], lo[0]), cell(p[1], lo[1]));
        let mut order: Vec<usize> = (0..g.len()).collect();
        order.sort_by_key(|&i| (key(&g.pos[i]), i));
        let mut new_of = vec![0u32; order.len()];
        for (k, &i) in order.iter().enumerate() {
            new_of[i] = k as u32;
        }
        let old = std::mem::take(&mut self.neighbors);
        self.grains = self.grains.permuted(&order);
        if !self.wall_shear.is_empty() {
            self.wall_shear = order.iter().map(|&i| self.wall_shear[i]).collect();
        }
        let mut nl = NeighborList::new(old.skin_m);
        nl.period = old.period;
        if !old.is_empty() {
            nl.build(&self.grains.pos, &self.grains.radius);
            for k in 0..old.len() {
                let (i, j) = (
                    new_of[old.first[k] as usize],
                    new_of[old.second[k] as usize],
                );
                nl.set_shear(i, j, old.shear[k]);
            }
        }
        self.neighbors = nl;
        self.wall_near = WallNear::default();
        self.sleep = None;
        order
    }

    /// The period along x, if the sides are periodic.
    pub fn period(&self) -> Option<PeriodicX> {
        self.neighbors.period
    }

    /// Changes the contact law (e.g. the friction after a deposit protocol).
    pub fn set_law(&mut self, law: ContactLaw) {
        self.law = law;
        self.coeffs = law.coefficients();
    }

    /// The stiffest grain modes (normal and rolling-tangential) for the time step.
    pub fn modes(&self) -> Vec<Mode> {
        if self.grains.is_empty() {
            return Vec::new();
        }
        grain_modes(
            &self.law,
            &self.material,
            self.grains.min_mass(),
            self.grains.len(),
        )
    }

    /// Turns sleeping on (all grains awake) or off (`enabled` false: all awake, the exact
    /// model from here on).
    pub fn set_sleep(&mut self, config: SleepConfig) {
        self.sleep = config
            .enabled
            .then(|| SleepState::new(config, self.grains.len()));
    }

    /// Sets the grains the scene keeps awake (a pinned sleeper wakes at the end of this step).
    pub fn set_pinned(&mut self, pinned: Vec<bool>) {
        if let Some(s) = self.sleep.as_mut() {
            s.pinned = pinned;
        }
    }

    /// Whether the step now being taken ends with grains falling asleep (a scene sets its pins
    /// before then).
    pub fn sleep_due(&self) -> bool {
        self.sleep
            .as_ref()
            .is_some_and(|s| s.falls_due(self.step + 1))
    }

    /// Phase 1 of a step: half kick with the current forces, then drift; then (the forces'
    /// last use) the accumulators reset to the body forces of [`body_force`] and zero
    /// torque, and each grain's displacement since the last list build measured for the list
    /// check, in the same pass: at 10⁶ grains each separate pass over the grains cost a tenth
    /// of the step in memory traffic. Nothing reads the grain forces or moves a grain between
    /// this and [`Soil::compute_forces`], which adds the contact forces to these.
    pub fn kick_drift(&mut self) {
        if self.sleep.is_some() {
            return self.kick_drift_awake();
        }
        self.kick_drift_fused::<false>();
    }

    /// [`Soil::kick_drift`] without sleeping; with `CLOSE`, the previous step's closing kick
    /// ([`Soil::kick`], same forces, same operations) first, in the same pass. Split over the
    /// crew by the contact pass's shares while that pass is split.
    fn kick_drift_fused<const CLOSE: bool>(&mut self) {
        let drive = Drive {
            dt: self.dt,
            gravity: self.gravity,
            drag_per_s: self.drag_per_s,
            period: self.neighbors.period,
        };
        let refs = self.neighbors.ref_positions();
        let refs = if refs.len() == self.grains.len() {
            refs
        } else {
            &[]
        };
        let n = self.grains.len();
        let all = Motion::whole(&mut self.grains, refs);
        // The list check's displacements, from the positions as they are written (none before
        // the first build).
        let worst_move_d2 = match self.crew.split_with(self.shares.bounds(), n) {
            None => all.kick_drift::<CLOSE>(drive),
            Some((crew, bounds)) => {
                let worst = crew.map(all.cut(bounds), &|p| p.kick_drift::<CLOSE>(drive));
                let worst = worst.into_iter().flatten();
                (!refs.is_empty()).then(|| worst.fold(0.0, super::larger))
            }
        };
        self.drifted = Some(Drifted { worst_move_d2 });
    }

    /// [`Soil::kick_drift`] of the awake grains only (the same operations per grain).
    fn kick_drift_awake(&mut self) {
        let (dt, h) = (self.dt, 0.5 * self.dt);
        let g = &mut self.grains;
        let asleep = &self.sleep.as_ref().expect("sleeping on").asleep;
        let period = self.neighbors.period;
        let linear = (g.pos.iter_mut().zip(g.vel.iter_mut()))
            .zip(g.vel_pred.iter_mut())
            .zip(g.force.iter().zip(&g.inv_mass));
        for ((((x, v), vp), (f, &im)), _) in linear.zip(asleep).filter(|(_, a)| !**a) {
            for a in 0..2 {
                v[a] += h * f[a] * im;
                x[a] += dt * v[a];
                vp[a] = v[a] + h * f[a] * im;
            }
            if let Some(p) = period {
                x[0] = p.wrap(x[0]);
            }
        }
        let angular = (g.omega.iter_mut().zip(g.omega_pred.iter_mut()))
            .zip(g.torque.iter().zip(&g.inv_inertia));
        for (((w, wp), (t, &ii)), _) in angular.zip(asleep).filter(|(_, a)| !**a) {
            *w += h * t * ii;
            *wp = *w + h * t * ii;
        }
    }

    /// Phase 3 of a step: second half kick (then, with sleeping, the wakes and sleeps of
    /// [`SleepState`]; the kinetic energy of grains falling asleep joins `last_dissipated_j`).
    pub fn kick(&mut self) {
        let (g, dt) = (&mut self.grains, self.dt);
        match (
            self.sleep.as_ref(),
            self.crew.split_with(self.shares.bounds(), g.len()),
        ) {
            (Some(sleep), _) => Self::kick_awake(g, &sleep.asleep, dt),
            (None, None) => Motion::whole(g, &[]).kick(dt),
            (None, Some((crew, bounds))) => {
                crew.map(Motion::whole(g, &[]).cut(bounds), &|p| p.kick(dt));
            }
        }
        self.time += self.dt;
        self.step += 1;
        if let Some(s) = self.sleep.as_mut() {
            let g_m_s2 = self.gravity.map_or(0.0, |[gx, gy]| gx.hypot(gy));
            let taken = s.after_kick(
                &mut self.grains,
                &self.neighbors,
                &mut self.pairs,
                g_m_s2,
                self.step,
            );
            self.last_dissipated_j += taken;
        }
    }

    /// [`Soil::kick`]'s kick of the grains not `asleep` (the same operations per grain).
    fn kick_awake(g: &mut Grains, asleep: &[bool], dt: f64) {
        let h = 0.5 * dt;
        let kick =
            |v: &mut Vec2, f: &Vec2, im: f64| *v = [v[0] + h * f[0] * im, v[1] + h * f[1] * im];
        let linear = g.vel.iter_mut().zip(&g.force).zip(&g.inv_mass);
        for (((v, f), &im), _) in linear.zip(asleep).filter(|(_, a)| !**a) {
            kick(v, f, im);
        }
        let spins = g.omega.iter_mut().zip(&g.torque).zip(&g.inv_inertia);
        for (((w, t), &ii), _) in spins.zip(asleep).filter(|(_, a)| !**a) {
            *w += h * t * ii;
        }
    }

    /// Phase 2 of a step: gravity, grain-grain and grain-wall forces. Contact histories advance
    /// by `dt`; pass `advance_history = false` to evaluate forces without moving them (priming).
    pub fn compute_forces_with(&mut self, advance_history: bool) {
        let dt = if advance_history { self.dt } else { 0.0 };
        let g = &mut self.grains;
        let drifted = self.drifted.take();
        if drifted.is_none() {
            let (gravity, drag) = (self.gravity, self.drag_per_s);
            let per_grain = g.force.iter_mut().zip(g.mass.iter().zip(&g.vel_pred));
            for (f, (&m, &vp)) in per_grain {
                *f = body_force(gravity, drag, m, vp);
            }
            g.torque.iter_mut().for_each(|t| *t = 0.0);
        }
        let worst_move_d2 = drifted.and_then(|d| d.worst_move_d2);
        self.neighbors.update(&g.pos, &g.radius, worst_move_d2);
        self.pairs.sync(&self.neighbors, &g.radius, &g.mass);
        if let Some(s) = self.sleep.as_mut() {
            s.sync_mask(&self.neighbors, &mut self.pairs);
        }
        let (max_overlap, mut dissipated) = self.grain_contacts(dt);
        if let Some(s) = self.sleep.as_mut() {
            s.after_forces(&self.pairs, &self.grains.radius);
        }
        self.last_max_overlap = max_overlap;
        if let Some(walls) = self.walls {
            dissipated += self.wall_contacts(walls, dt);
        }
        self.last_dissipated_j = dissipated;
    }

    /// Grain-grain forces over the neighbour list ([`super::contacts`]): split into shares
    /// ([`super::split`]) run by the soil's crew when there is enough work and more than one
    /// `force_threads`, or when the pool offers help and [`SplitChoice`] finds splitting
    /// faster. Returns the largest overlap, m, and the energy the pairs dissipated, J (0
    /// without accounting): their sum in pair order either way.
    fn grain_contacts(&mut self, dt: f64) -> (f64, f64) {
        let g = &mut self.grains;
        let nl = &mut self.neighbors;
        let table = &mut self.pairs;
        let inp = PairInputs {
            pos: &g.pos,
            vel: &g.vel_pred,
            omega: &g.omega_pred,
            radius: &g.radius,
            law: &self.coeffs,
            width: nl.period.map_or(0.0, |p| p.width_m),
            dt,
            recompute_frozen: self.sleep.as_ref().is_some_and(|s| s.recompute),
            prefetch: g.pos.len() >= PREFETCH_FROM_GRAINS,
            keep_pair_forces: false,
        };
        let sleep = self.sleep.is_some();
        let pass = match (self.account_energy, nl.period.is_some(), sleep) {
            (true, false, false) => pair_pass::<true, false, false>,
            (false, false, false) => pair_pass::<false, false, false>,
            (true, true, false) => pair_pass::<true, true, false>,
            (false, true, false) => pair_pass::<false, true, false>,
            (true, false, true) => pair_pass::<true, false, true>,
            (false, false, true) => pair_pass::<false, false, true>,
            (true, true, true) => pair_pass::<true, true, true>,
            (false, true, true) => pair_pass::<false, true, true>,
        };
        let shares = rayon::current_num_threads().min(g.len() / MIN_SHARE_GRAINS);
        let worth = shares > 1 && nl.len() >= 2 * PAIR_CHUNK;
        // Held until the split loop ends (see Helpers::withdraw).
        let helped = if worth && self.force_threads <= 1 {
            enter_helped()
        } else {
            None
        };
        let split = match &helped {
            Some(_) => self.split.next(std::time::Instant::now()),
            None => {
                self.split.interrupt();
                worth && self.force_threads > 1
            }
        };
        // Helpers are recruited as soon as help is offered, so that they are serving by the
        // time the first split is timed against the one loop.
        let crew = (helped.is_some() || split)
            .then(|| self.crew.crew.get_or_insert_with(Default::default).clone());
        if let Some(crew) = &crew {
            let help = (self.force_threads <= 1).then(pool_helpers).flatten();
            crew.recruit(shares - 1, help);
        }
        let acc = (&mut g.force[..], &mut g.torque[..]);
        let (max_overlap, dissipated_j) = if let (true, Some(crew)) = (split, &crew) {
            let how = (sleep, self.account_energy);
            let parts = (&mut self.shares, shares, &**crew);
            split_contacts(acc, nl, table, parts, &inp, pass, how)
        } else {
            one_loop_contacts(acc, nl, table, &inp, pass)
        };
        self.crew.active = split && !sleep;
        if let (Some(h), true) = (&helped, split) {
            h.split();
        }
        (max_overlap, dissipated_j)
    }

    /// Grain-wall forces; returns the energy dissipated, J. Right after a list build every grain
    /// is visited (which also clears the history of any grain off its wall) and the grains
    /// within reach are listed; until the next build only those are visited, which gives the
    /// same forces and the same sums.
    fn wall_contacts(&mut self, walls: Walls, dt: f64) -> f64 {
        let stamp = (self.neighbors.generation(), walls);
        let g = &mut self.grains;
        if self.wall_near.made_for != Some(stamp) {
            self.wall_near.grains = walls.grains_near(g, self.neighbors.skin_m);
            self.wall_near.made_for = Some(stamp);
            return walls.add_forces(g, &mut self.wall_shear, &self.coeffs, dt);
        }
        let near = &self.wall_near.grains;
        let near = [&near[0][..], &near[1][..], &near[2][..], &near[3][..]];
        walls.add_forces_near(g, &mut self.wall_shear, &self.coeffs, dt, near)
    }

    /// Phase 2 with history advancing (the normal case).
    pub fn compute_forces(&mut self) {
        self.compute_forces_with(true);
    }

    /// Evaluates forces on a fresh state without advancing histories, so the first kick is valid.
    pub fn prime(&mut self) {
        self.grains.vel_pred.clone_from(&self.grains.vel);
        self.grains.omega_pred.clone_from(&self.grains.omega);
        self.compute_forces_with(false);
    }

    /// One full step for a soil with no other parts.
    pub fn step(&mut self) {
        self.kick_drift();
        self.compute_forces();
        self.kick();
    }

    /// `n` full steps, bitwise equal to `n` calls of [`Soil::step`]: between two steps the
    /// closing kick of one and the opening kick-drift of the next use the same forces, so they
    /// run as one pass over the grains (a pass fewer: 3 % of the step at 1.5k grains, 7 % at
    /// 10⁶, BENCHMARKS.md session 10). With sleeping on, plain steps.
    pub fn steps(&mut self, n: u64) {
        if n == 0 {
            return;
        }
        if self.sleep.is_some() {
            return (0..n).for_each(|_| self.step());
        }
        self.kick_drift();
        self.compute_forces();
        for _ in 1..n {
            // What `kick` does besides its kick, without sleeping.
            self.time += self.dt;
            self.step += 1;
            self.kick_drift_fused::<true>();
            self.compute_forces();
        }
        self.kick();
    }

    /// The crew's (passes run, shares run by helpers) so far, if the soil has a crew.
    pub fn crew_counts(&self) -> Option<(u64, u64)> {
        self.crew.crew.as_ref().map(|c| c.counts())
    }

    /// Checks the state against `bounds`; returns an error naming the cause if it is out.
    pub fn check(&self, bounds: &Bounds) -> Result<()> {
        let g = &self.grains;
        let unstable = |cause: String| Error::Unstable {
            time_s: self.time,
            step: self.step,
            cause,
        };
        for i in 0..g.len() {
            let p = g.pos[i];
            let v = g.vel[i];
            if !(p[0].is_finite()
                && p[1].is_finite()
                && v[0].is_finite()
                && v[1].is_finite()
                && g.omega[i].is_finite())
            {
                return Err(unstable(format!(
                    "grain {i} has a non-finite position or velocity; the time step dt = {:.3e} s is too large for the stiffest spring",
                    self.dt
                )));
            }
            let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
            if speed > bounds.max_speed_m_s {
                return Err(unstable(format!(
                    "grain {i} speed {speed:.3e} m/s exceeds monitor.max_speed_m_s = {} m/s (dt = {:.3e} s)",
                    bounds.max_speed_m_s, self.dt
                )));
            }
        }
        match self.overlap_beyond(bounds.max_overlap_fraction) {
            Some(what) => Err(unstable(format!(
                "{what}, above monitor.max_overlap_fraction = {} of it (k_n = {:.3e} N/m too soft for the load, or dt = {:.3e} s too large)",
                bounds.max_overlap_fraction, self.law.kn_n_per_m, self.dt
            ))),
            None => Ok(()),
        }
    }

    /// The worst contact overlapping by more than `max_fraction` of the pair's smaller radius
    /// (a grain's own radius at a wall), described, or None: the rule saved packings are loaded
    /// with (`scenes::overlaps`), so a packing that loads does not stop at the first check. The
    /// force pass keeps only the largest overlap in metres; no pair can exceed its bound unless
    /// that exceeds the fraction of the smallest radius, and only then are the pairs looked at.
    fn overlap_beyond(&self, max_fraction: f64) -> Option<String> {
        let g = &self.grains;
        if g.is_empty() {
            return None;
        }
        let smallest = max_fraction * g.min_radius();
        if self.last_max_overlap > smallest
            && let Some((f, i, j, overlap)) = self.worst_pair_overlap()
            && f > max_fraction
        {
            let r = g.radius[i].min(g.radius[j]);
            return Some(format!(
                "grains {i} and {j} overlap by {overlap:.3e} m = {f:.3} of the smaller radius {r:.3e} m"
            ));
        }
        let (f, i, wall) = self.walls?.worst_relative_overlap(g)?;
        (f > max_fraction).then(|| {
            format!(
                "grain {i} overlaps the {wall} wall by {:.3e} m = {f:.3} of its radius {:.3e} m",
                f * g.radius[i],
                g.radius[i]
            )
        })
    }

    /// (list index k, i, j, overlap in m, negative = a gap) of every neighbour-list pair at the
    /// current positions (across the period).
    fn pair_overlaps(&self) -> impl Iterator<Item = (usize, usize, usize, f64)> + '_ {
        let g = &self.grains;
        (0..self.neighbors.len()).map(move |k| {
            let (i, j) = (
                self.neighbors.first[k] as usize,
                self.neighbors.second[k] as usize,
            );
            let [dx, dy] = displacement(self.period(), g.pos[i], g.pos[j]);
            (
                k,
                i,
                j,
                g.radius[i] + g.radius[j] - (dx * dx + dy * dy).sqrt(),
            )
        })
    }

    /// The neighbour pair of largest overlap relative to its smaller radius: (fraction, i, j,
    /// overlap in m), at the positions of the last force evaluation.
    fn worst_pair_overlap(&self) -> Option<(f64, usize, usize, f64)> {
        let g = &self.grains;
        let mut worst: Option<(f64, usize, usize, f64)> = None;
        for (_, i, j, overlap) in self.pair_overlaps() {
            let f = overlap / g.radius[i].min(g.radius[j]);
            if overlap > 0.0 && worst.is_none_or(|w| f > w.0) {
                worst = Some((f, i, j, overlap));
            }
        }
        worst
    }

    /// Total kinetic energy of the grains, translation + rotation, J.
    pub fn kinetic_energy(&self) -> f64 {
        self.grains.kinetic_energy()
    }

    /// Elastic energy stored in grain-grain and grain-wall springs, J.
    pub fn elastic_energy(&self) -> f64 {
        let g = &self.grains;
        let (kn, kt) = (self.coeffs.kn, self.coeffs.kt);
        let mut e = 0.0;
        for (k, _, _, overlap) in self.pair_overlaps() {
            if overlap > 0.0 {
                let s = self.neighbors.shear[k];
                e += 0.5 * kn * overlap * overlap + 0.5 * kt * s * s;
            }
        }
        if let Some(w) = &self.walls {
            for (k, plane) in w.planes().iter().enumerate() {
                let Some(plane) = *plane else { continue };
                for i in 0..g.len() {
                    let overlap = g.radius[i] - Walls::gap(k, plane, g.pos[i]);
                    if overlap > 0.0 {
                        let s = self.wall_shear[i][k];
                        e += 0.5 * kn * overlap * overlap + 0.5 * kt * s * s;
                    }
                }
            }
        }
        e
    }

    /// Per grain, Σ |f_c| over its grain-grain and grain-wall contacts, N, with f_c the spring
    /// part of the contact force (k_n δ normal, k_t s tangential; the dashpots, which vanish at
    /// rest, are left out). A picture of the force chains, for output only.
    pub fn contact_force_sums(&self) -> Vec<f64> {
        let g = &self.grains;
        let (kn, kt) = (self.coeffs.kn, self.coeffs.kt);
        let mut sum = vec![0.0; g.len()];
        for k in 0..self.neighbors.len() {
            let (i, j) = (
                self.neighbors.first[k] as usize,
                self.neighbors.second[k] as usize,
            );
            let dx = g.pos[j][0] - g.pos[i][0];
            let dy = g.pos[j][1] - g.pos[i][1];
            let overlap = g.radius[i] + g.radius[j] - (dx * dx + dy * dy).sqrt();
            if overlap > 0.0 {
                let f = (kn * overlap).hypot(kt * self.neighbors.shear[k]);
                sum[i] += f;
                sum[j] += f;
            }
        }
        if let Some(w) = &self.walls {
            for (k, plane) in w.planes().iter().enumerate() {
                let Some(plane) = *plane else { continue };
                for (i, s) in sum.iter_mut().enumerate() {
                    let overlap = g.radius[i] - Walls::gap(k, plane, g.pos[i]);
                    if overlap > 0.0 {
                        *s += (kn * overlap).hypot(kt * self.wall_shear[i][k]);
                    }
                }
            }
        }
        sum
    }

    /// Gravitational potential energy relative to y = 0, J.
    pub fn potential_energy(&self) -> f64 {
        match self.gravity {
            Some([gx, gy]) => (0..self.grains.len())
                .map(|i| {
                    -self.grains.mass[i] * (gx * self.grains.pos[i][0] + gy * self.grains.pos[i][1])
                })
                .sum(),
            None => 0.0,
        }
    }

    /// Bytes held by the soil's arrays (grains, lists, histories, per-pair tables), for
    /// memory reports.
    pub fn state_bytes(&self) -> usize {
        let walls: usize = self.wall_near.grains.iter().map(|v| 4 * v.capacity()).sum();
        self.grains.bytes()
            + 32 * self.wall_shear.capacity()
            + self.neighbors.bytes()
            + self.pairs.bytes()
            + walls
    }

    /// Number of grain-grain pairs currently touching.
    pub fn contact_count(&self) -> usize {
        let g = &self.grains;
        (0..self.neighbors.len())
            .filter(|&k| {
                let (i, j) = (
                    self.neighbors.first[k] as usize,
                    self.neighbors.second[k] as usize,
                );
                let [dx, dy] = displacement(self.period(), g.pos[i], g.pos[j]);
                let r = g.radius[i] + g.radius[j];
                dx * dx + dy * dy < r * r
            })
            .count()
    }
}

/// Grain-grain forces in one loop: each block's forces are added to the grains as soon as
/// computed. Returns the largest overlap, m, and the pairs' dissipated energy, J (0 without
/// accounting).
fn one_loop_contacts<P>(
    (force, torque): (&mut [Vec2], &mut [f64]),
    nl: &mut NeighborList,
    table: &mut PairTable,
    inp: &PairInputs,
    pass: P,
) -> (f64, f64)
where
    P: Fn(&PairInputs, PairSlice, Option<&mut Scatter>) -> f64,
{
    let mut scatter = Scatter::new(force, torque);
    let all = table.slices(nl, usize::MAX).next();
    let max_overlap = all.map_or(0.0, |s| pass(inp, s, Some(&mut scatter)));
    (max_overlap, scatter.dissipated_j)
}

/// The stiffest modes (normal and rolling-tangential) of `count` grains whose lightest weighs
/// `m_min` kg, under `law`: what the time step must resolve. Needs no grain, so a cost can be
/// estimated from counts before a soil is built.
pub fn grain_modes(law: &ContactLaw, material: &Material, m_min: f64, count: usize) -> Vec<Mode> {
    let m_eff = if count > 1 { 0.5 * m_min } else { m_min };
    let xi = law.xi();
    let f = material.inertia_factor();
    let kt_eff = law.kt_n_per_m * (1.0 + 1.0 / f);
    let mut modes = vec![
        Mode::new(
            format!(
                "grain normal contact k_n = {:.3e} N/m on m_eff = {:.3e} kg",
                law.kn_n_per_m, m_eff
            ),
            law.kn_n_per_m,
            m_eff,
            xi,
        )
        .set_by("contact.kn_n_per_m", law.kn_n_per_m),
    ];
    if kt_eff > 0.0 {
        modes.push(Mode::new(
        format!(
            "grain tangential contact k_t (1 + m r²/I) = {kt_eff:.3e} N/m on m_eff = {m_eff:.3e} kg"
        ),
        kt_eff,
        m_eff,
        xi * law.tangential_damping_ratio,
        )
        .set_by("contact.kt_n_per_m", law.kt_n_per_m));
    }
    modes
}

/// Interleaves the bits of two cell indices (x in the even bits): the Z-order key.
fn morton(x: u64, y: u64) -> u64 {
    let spread = |mut v: u64| {
        v &= 0xffff_ffff;
        v = (v | (v << 16)) & 0x0000_ffff_0000_ffff;
        v = (v | (v << 8)) & 0x00ff_00ff_00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333_3333_3333;
        (v | (v << 1)) & 0x5555_5555_5555_5555
    };
    spread(x) | (spread(y) << 1)
}
