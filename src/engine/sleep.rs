//! Sleeping grains: an approximation (off by default) that freezes quiescent grains so that a
//! growth run pays only for the soil the root disturbs.
//!
//! Model (all decisions at the end of a step, after the second half kick, in grain order, so
//! the result is the same for every thread count and across a resume):
//!
//! - **Quiet.** An awake grain is quiet in a step when |v| < v_q, |ω| R < v_q and its net force
//!   |F| < ρ m |g| (it is in equilibrium and at rest); `quiet[i]` counts consecutive quiet steps.
//! - **Falling asleep.** Every `quiet_steps` steps (step ≡ 0 mod K), each awake grain that was
//!   quiet for the last K steps and is not pinned (the scene pins grains near the root) falls
//!   asleep: v = ω = 0. Its kinetic energy (< ½ m v_q² + ½ I (v_q/R)²) is counted as dissipated
//!   so that the energy balance stays closed.
//! - **Asleep.** A sleeping grain is not integrated (x, v = 0 fixed). A pair of two sleepers is
//!   frozen: its force is its rest value (springs at the frozen overlap and history, dashpots at
//!   zero relative velocity), its history does not change, and it is neither computed nor added
//!   to the grains. The rest value is recomputed (same inputs, same bits) on the first force
//!   evaluation after a list build, a resume or a change of the sleeping set.
//! - **Waking** (checked every step): a sleeper wakes when its net force (the computed part plus
//!   its frozen pairs) exceeds ρ m |g|, when an awake grain faster than v_q touches it (the wake
//!   front: it moves one contact per step, faster than an elastic wave crosses a grain, which
//!   takes several steps at dt = t_c/20), or when the scene pins it. The frozen pairs' forces are
//!   then added to its force accumulator, so its next half kick uses its whole force.
//!
//! What it neglects: creep slower than v_q of grains far from the root, and forces below ρ m |g|
//! that an awake grain slower than v_q builds on a sleeper (bounded by k_n v_q K dt per quiet
//! period of the pusher, which falls asleep itself unless pinned). The error this causes on S
//! and H is a study over seeds, not an assumption.

use super::contacts::PairTable;
use super::neighbors::NeighborList;
use super::periodic::displacement;
use super::{Grains, Vec2};
use crate::error::{Result, require_in};
use serde::{Deserialize, Serialize};

/// Settings of sleeping (`[growth.sleep]` in a job or growth configuration).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SleepConfig {
    /// Sleeping on (false: the exact model).
    pub enabled: bool,
    /// v_q: speed (|v| and |ω| R) below which a grain is at rest, m/s.
    pub quiet_speed_m_s: f64,
    /// ρ: net force over weight, |F| / (m |g|), below which a grain is in equilibrium.
    pub quiet_force_ratio: f64,
    /// K: steps a grain must stay quiet; grains fall asleep every K steps.
    pub quiet_steps: u32,
    /// Grains closer than this to the root's surface, in mean diameters ⟨d⟩, never sleep.
    pub root_margin_d: f64,
}

impl Default for SleepConfig {
    fn default() -> Self {
        SleepConfig {
            enabled: false,
            quiet_speed_m_s: 1e-4,
            quiet_force_ratio: 0.05,
            quiet_steps: 20,
            root_margin_d: 3.0,
        }
    }
}

impl SleepConfig {
    /// True when sleeping is off (then the other settings do not matter).
    pub fn is_off(&self) -> bool {
        !self.enabled
    }

    /// Rejects values outside their range, naming the field.
    pub fn validate(&self) -> Result<()> {
        require_in("sleep.quiet_speed_m_s", self.quiet_speed_m_s, 1e-12, 1e3)?;
        require_in("sleep.quiet_force_ratio", self.quiet_force_ratio, 1e-9, 1e3)?;
        require_in("sleep.quiet_steps", self.quiet_steps as f64, 1.0, 1e6)?;
        require_in("sleep.root_margin_d", self.root_margin_d, 0.0, 1e3)
    }
}

/// Per-grain sleep state. `asleep`, `quiet` and `pinned` are restart state (checkpointed);
/// the rest is derived and rebuilt after a load.
#[derive(Clone, Debug, Default)]
pub struct SleepState {
    pub config: SleepConfig,
    /// Sleeping grains.
    pub asleep: Vec<bool>,
    /// Consecutive quiet steps of each awake grain.
    pub quiet: Vec<u32>,
    /// Grains the scene keeps awake (set every K steps, e.g. near the root).
    pub pinned: Vec<bool>,
    /// Sum of each sleeper's frozen pair forces (N) and torques (N m), valid after a
    /// force evaluation.
    pub(crate) frozen_force: Vec<Vec2>,
    pub(crate) frozen_torque: Vec<f64>,
    /// The next force evaluation recomputes the frozen pairs' rest values.
    pub(crate) recompute: bool,
    /// Pair-list generation the per-pair frozen mask was made for.
    pub(crate) mask_for: Option<u64>,
    /// Sleepers with a listed awake partner (a superset of those a fast grain can touch),
    /// increasing; may hold grains woken since.
    frontier: Vec<u32>,
    /// Scratch: awake grains faster than v_q in the current step.
    fast: Vec<bool>,
    /// Grains woken (statistics) and grains asleep after the last step.
    pub wakes: u64,
    pub sleeping: usize,
}

impl SleepState {
    /// All `n` grains awake.
    pub fn new(config: SleepConfig, n: usize) -> Self {
        SleepState {
            config,
            asleep: vec![false; n],
            quiet: vec![0; n],
            pinned: vec![false; n],
            frozen_force: vec![[0.0; 2]; n],
            frozen_torque: vec![0.0; n],
            recompute: true,
            mask_for: None,
            frontier: Vec::new(),
            fast: vec![false; n],
            wakes: 0,
            sleeping: 0,
        }
    }

    /// Restores the restart state of a checkpoint (lengths checked by the caller).
    pub fn restore(&mut self, asleep: Vec<bool>, quiet: Vec<u32>, pinned: Vec<bool>) {
        self.sleeping = asleep.iter().filter(|&&a| a).count();
        self.asleep = asleep;
        self.quiet = quiet;
        self.pinned = pinned;
        self.recompute = true;
        self.mask_for = None;
        self.fast = vec![false; self.asleep.len()];
    }

    /// Whether the step that ends with step counter `step` lets grains fall asleep.
    pub fn falls_due(&self, step: u64) -> bool {
        step.is_multiple_of(self.config.quiet_steps as u64)
    }
}

impl SleepState {
    /// Makes the per-pair frozen mask match `asleep` after a list build (the table must be
    /// synced with `nl`); the next evaluation then recomputes the rest forces.
    pub(crate) fn sync_mask(&mut self, nl: &NeighborList, table: &mut PairTable) {
        if self.mask_for != Some(nl.generation()) {
            self.write_mask(nl, table);
            self.mask_for = Some(nl.generation());
        }
    }

    fn write_mask(&mut self, nl: &NeighborList, table: &mut PairTable) {
        let a = &self.asleep;
        self.frontier.clear();
        for (k, f) in table.frozen.iter_mut().enumerate() {
            let (i, j) = (nl.first[k], nl.second[k]);
            let (ai, aj) = (a[i as usize], a[j as usize]);
            *f = (ai && aj) as u8;
            if ai != aj {
                self.frontier.push(if ai { i } else { j });
            }
        }
        self.frontier.sort_unstable();
        self.frontier.dedup();
        self.recompute = true;
    }

    /// After a force evaluation that recomputed the rest forces: each sleeper's frozen sums.
    pub(crate) fn after_forces(&mut self, table: &PairTable, radius: &[f64]) {
        if !self.recompute {
            return;
        }
        for (i, (&a, &r)) in self.asleep.iter().zip(radius).enumerate() {
            let (f, t) = if a {
                frozen_sum(table, i, r)
            } else {
                ([0.0; 2], 0.0)
            };
            self.frozen_force[i] = f;
            self.frozen_torque[i] = t;
        }
        self.recompute = false;
    }

    /// The end of step `step` (after the second half kick): quiet counters, wakes, and every
    /// K steps grains falling asleep. `g_m_s2` is |g|. Returns the kinetic energy taken from
    /// the grains that fell asleep, J.
    pub(crate) fn after_kick(
        &mut self,
        g: &mut Grains,
        nl: &NeighborList,
        table: &mut PairTable,
        g_m_s2: f64,
        step: u64,
    ) -> f64 {
        let (fast, mut woken) = self.survey(g, g_m_s2);
        if self.sleeping > 0 {
            self.touched_by_fast(g, nl, table, fast, &mut woken);
        }
        if !woken.is_empty() {
            self.wake(&woken, g, nl, table);
        }
        let mut taken = 0.0;
        if self.falls_due(step) {
            let (t, fell) = self.fall_asleep(g);
            taken = t;
            if fell {
                self.write_mask(nl, table);
            }
        }
        self.sleeping = self.asleep.iter().filter(|&&a| a).count();
        taken
    }

    /// One pass over the grains: `quiet` of the awake ones, `fast` (awake and faster than v_q,
    /// returned as a count), and the sleepers out of balance (their computed force plus their
    /// frozen pairs; an awake grain's frozen sum is zero) or pinned, increasing.
    fn survey(&mut self, g: &Grains, g_m_s2: f64) -> (usize, Vec<u32>) {
        let vq = self.config.quiet_speed_m_s;
        let rho = self.config.quiet_force_ratio * g_m_s2;
        let (mut fast, mut woken) = (0, Vec::new());
        for i in 0..g.len() {
            let a = self.asleep[i];
            let [vx, vy] = g.vel[i];
            let moving = vx * vx + vy * vy >= vq * vq || (g.omega[i] * g.radius[i]).abs() >= vq;
            let fx = g.force[i][0] + self.frozen_force[i][0];
            let fy = g.force[i][1] + self.frozen_force[i][1];
            let limit = rho * g.mass[i];
            let balanced = fx * fx + fy * fy < limit * limit;
            let q = self.quiet[i];
            self.quiet[i] = match (a, moving || !balanced) {
                (true, _) => q,
                (false, true) => 0,
                (false, false) => q.saturating_add(1),
            };
            self.fast[i] = moving;
            fast += moving as usize;
            if a && (self.pinned[i] || !balanced) {
                woken.push(i as u32);
            }
        }
        (fast, woken)
    }

    /// Adds to `woken` the sleepers an awake grain faster than v_q touches, then sorts it.
    fn touched_by_fast(
        &self,
        g: &Grains,
        nl: &NeighborList,
        table: &PairTable,
        fast: usize,
        woken: &mut Vec<u32>,
    ) {
        // A sleeper touched by a fast grain: visited from the smaller side (same set).
        let touch = |i: usize, o: usize| {
            let [dx, dy] = displacement(nl.period, g.pos[i], g.pos[o]);
            let r = g.radius[i] + g.radius[o];
            dx * dx + dy * dy < r * r
        };
        let partner = |k: usize, i_first: bool| if i_first { nl.second[k] } else { nl.first[k] };
        if self.frontier.len() <= fast {
            for &i in &self.frontier {
                let i = i as usize;
                let hit = |(k, i_first)| {
                    let o = partner(k, i_first) as usize;
                    self.fast[o] && touch(i, o)
                };
                if self.asleep[i] && table.pairs_of(i).any(hit) {
                    woken.push(i as u32);
                }
            }
        } else {
            for j in (0..g.len()).filter(|&j| self.fast[j]) {
                for (k, j_first) in table.pairs_of(j) {
                    let o = partner(k, j_first) as usize;
                    if self.asleep[o] && touch(j, o) {
                        woken.push(o as u32);
                    }
                }
            }
        }
        woken.sort_unstable();
        woken.dedup();
    }

    /// Wakes `woken` (increasing): their frozen pairs' forces join their accumulators, their
    /// pairs thaw, and the sleeping neighbours' frozen sums are recomputed.
    fn wake(&mut self, woken: &[u32], g: &mut Grains, nl: &NeighborList, table: &mut PairTable) {
        for &i in woken {
            let i = i as usize;
            g.force[i][0] += self.frozen_force[i][0];
            g.force[i][1] += self.frozen_force[i][1];
            g.torque[i] += self.frozen_torque[i];
            self.frozen_force[i] = [0.0; 2];
            self.frozen_torque[i] = 0.0;
            self.asleep[i] = false;
            self.quiet[i] = 0;
        }
        let mut neighbours = Vec::new();
        for &i in woken {
            let pairs: Vec<(usize, bool)> = table.pairs_of(i as usize).collect();
            for (k, i_first) in pairs {
                table.frozen[k] = 0;
                let o = if i_first { nl.second[k] } else { nl.first[k] };
                if self.asleep[o as usize] {
                    neighbours.push(o);
                }
            }
        }
        neighbours.sort_unstable();
        neighbours.dedup();
        for &o in &neighbours {
            let o = o as usize;
            (self.frozen_force[o], self.frozen_torque[o]) = frozen_sum(table, o, g.radius[o]);
        }
        self.frontier.extend_from_slice(&neighbours);
        self.frontier.sort_unstable();
        self.frontier.dedup();
        self.wakes += woken.len() as u64;
    }

    /// Grains quiet for K steps and not pinned fall asleep (at rest); returns their kinetic
    /// energy, J, and whether any fell asleep.
    fn fall_asleep(&mut self, g: &mut Grains) -> (f64, bool) {
        let k = self.config.quiet_steps;
        let (mut taken, mut fell) = (0.0, false);
        for i in 0..g.len() {
            if self.asleep[i] || self.pinned[i] || self.quiet[i] < k {
                continue;
            }
            let [vx, vy] = g.vel[i];
            let w = g.omega[i];
            taken += 0.5 * g.mass[i] * (vx * vx + vy * vy) + 0.5 * w * w / g.inv_inertia[i];
            g.vel[i] = [0.0; 2];
            g.vel_pred[i] = [0.0; 2];
            g.omega[i] = 0.0;
            g.omega_pred[i] = 0.0;
            self.asleep[i] = true;
            fell = true;
        }
        (taken, fell)
    }
}

/// Σ over grain `i`'s frozen pairs of their forces on `i` (N) and torques (N m), in the order
/// of the list (the order in which the scatter adds forces).
fn frozen_sum(table: &PairTable, i: usize, radius_m: f64) -> (Vec2, f64) {
    let (mut fx, mut fy, mut tz) = (0.0, 0.0, 0.0);
    for (k, i_first) in table.pairs_of(i) {
        if table.frozen[k] == 0 {
            continue;
        }
        let sign = if i_first { -1.0 } else { 1.0 };
        fx += sign * table.fx[k];
        fy += sign * table.fy[k];
        tz -= radius_m * table.ft[k];
    }
    ([fx, fy], tz)
}
