//! The plan: the job's runs, their ids, their dependencies, shards and estimated cost.
//!
//! Order (deterministic, documented): for each seed (job order), for each protocol (job order):
//! the packing `Packing{seed, protocol}`; then for each β (job order) the penetration
//! `Penetration{packing, β}`, followed by the growth runs `Growth{packing, β, K_b}` for each K_b
//! (job order). Dependencies: penetration → its packing; growth → its packing and its
//! penetration (H is measured there).
//!
//! Ids come from a run's own parameters only: `pack-s1-dense-<h>`, `pen-s1-dense-b8.600e-1-<h>`,
//! `grow-s1-dense-b8.600e-1-kb1.000e-5-<h>`, with `<h>` the first 6 hex digits of the FNV-1a hash
//! of the canonical parameter string (values with 17 significant digits). Adding a K_b value adds
//! ids and renames none.

use super::job::{Job, format_value};
use crate::error::{Error, Result};
use crate::scenes::deposit::DepositEstimate;
use crate::storage::checksum::fnv1a;

/// What a run does.
#[derive(Clone, Debug, PartialEq)]
pub enum TaskKind {
    Packing {
        seed: u64,
        protocol: String,
    },
    Penetration {
        seed: u64,
        protocol: String,
        beta: f64,
    },
    Growth {
        seed: u64,
        protocol: String,
        beta: f64,
        kb_n_m: f64,
    },
}

impl TaskKind {
    /// (seed, protocol, β, K_b) of the run; β and K_b where they apply.
    pub fn key(&self) -> (u64, &String, Option<f64>, Option<f64>) {
        match self {
            TaskKind::Packing { seed, protocol } => (*seed, protocol, None, None),
            TaskKind::Penetration {
                seed,
                protocol,
                beta,
            } => (*seed, protocol, Some(*beta), None),
            TaskKind::Growth {
                seed,
                protocol,
                beta,
                kb_n_m,
            } => (*seed, protocol, Some(*beta), Some(*kb_n_m)),
        }
    }
}

/// One run of the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    /// Stable id (also the run's folder name under `runs/`).
    pub id: String,
    pub kind: TaskKind,
    /// Indices (into `Plan::tasks`) of the runs this one needs.
    pub deps: Vec<usize>,
    /// Id of the packing this run belongs to (itself for a packing); decides the shard.
    pub packing_id: String,
    /// Estimated cost, particle-steps.
    pub cost: f64,
}

impl Task {
    /// Whether this run grows a root (the kind priced at the root's cost).
    pub fn is_growth(&self) -> bool {
        matches!(self.kind, TaskKind::Growth { .. })
    }

    /// `packing`, `penetration` or `growth`.
    pub fn kind_name(&self) -> &'static str {
        match self.kind {
            TaskKind::Packing { .. } => "packing",
            TaskKind::Penetration { .. } => "penetration",
            TaskKind::Growth { .. } => "growth",
        }
    }

    /// Which run this is, for its files: `run_id`, `packing_id`, `seed`, `protocol`, and `beta`,
    /// `kb_n_m` where they apply.
    pub fn provenance(&self) -> crate::storage::Attrs {
        use crate::storage::Value;
        let (seed, protocol, beta, kb) = self.kind.key();
        let mut a = vec![
            ("run_id".into(), Value::Str(self.id.clone())),
            ("packing_id".into(), Value::Str(self.packing_id.clone())),
            ("seed".into(), Value::U64(seed)),
            ("protocol".into(), Value::Str(protocol.clone())),
        ];
        a.extend(beta.map(|b| ("beta".into(), Value::F64(b))));
        a.extend(kb.map(|k| ("kb_n_m".into(), Value::F64(k))));
        a
    }

    /// Shard (0-based) of this run among `n`: the FNV-1a hash of its packing id, put through
    /// the splitmix64 finaliser (FNV's low bits mix poorly), modulo `n`.
    pub fn shard(&self, n: u32) -> u32 {
        let mut z = fnv1a(self.packing_id.as_bytes());
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        z ^= z >> 31;
        (z % n as u64) as u32
    }
}

fn id_of(prefix: &str, canonical: &str) -> String {
    format!("{prefix}-{:06x}", fnv1a(canonical.as_bytes()) & 0xff_ffff)
}

/// The packing id of (seed, protocol).
pub fn packing_id(seed: u64, protocol: &str) -> String {
    id_of(
        &format!("pack-s{seed}-{protocol}"),
        &format!("packing seed={seed} protocol={protocol}"),
    )
}

/// The penetration id of (seed, protocol, β).
pub fn penetration_id(seed: u64, protocol: &str, beta: f64) -> String {
    id_of(
        &format!("pen-s{seed}-{protocol}-b{}", format_value(beta)),
        &format!("penetration seed={seed} protocol={protocol} beta={beta:.16e}"),
    )
}

/// The growth id of (seed, protocol, β, K_b).
pub fn growth_id(seed: u64, protocol: &str, beta: f64, kb: f64) -> String {
    id_of(
        &format!(
            "grow-s{seed}-{protocol}-b{}-kb{}",
            format_value(beta),
            format_value(kb)
        ),
        &format!("growth seed={seed} protocol={protocol} beta={beta:.16e} kb_n_m={kb:.16e}"),
    )
}

/// A shard selector `I/N` (0 <= I < N).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl std::str::FromStr for Shard {
    type Err = Error;
    fn from_str(s: &str) -> Result<Shard> {
        let bad = || Error::input("--shard", s, "must be I/N with integers 0 <= I < N, N >= 1");
        let (a, b) = s.split_once('/').ok_or_else(bad)?;
        let index: u32 = a.trim().parse().map_err(|_| bad())?;
        let count: u32 = b.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// Suffix of this shard's manifest and lock files.
    pub fn tag(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }
}

/// All runs of a job.
#[derive(Clone, Debug)]
pub struct Plan {
    pub tasks: Vec<Task>,
}

/// Cost model of a packing, particle-steps: N × T / dt with the simulated time
/// T ≈ t_fall + 2 min_phase_time + 0.25 s (the fall, then the two settling phases; 0.25 s is
/// what 300-1500-grain deposits took beyond t_fall) and dt the deposit's time step, both from
/// the settings and counts alone ([`DepositEstimate`]: no grain is made). Returns the cost and T.
pub fn packing_cost(job: &Job, seed: u64, protocol: &str) -> Result<(f64, f64)> {
    let e = DepositEstimate::new(&job.deposit_config(seed, protocol))
        .map_err(|e| crate::error::prefix_field(e, "deposit."))?;
    Ok((job.deposit.grains as f64 * e.time_s / e.dt_s, e.time_s))
}

/// Settled height of a packing of the job, m: h ≈ N π⟨d²⟩ / (4 Φ W) with Φ ≈ 0.82.
fn settled_height(job: &Job) -> f64 {
    let d = &job.deposit;
    d.grains as f64 * std::f64::consts::PI * d.sizes().mean_square_diameter()
        / (4.0 * 0.82 * d.width())
}

/// Depth a rod or root travels in a packing of the job, m: the settled height less the
/// 3 d_max bottom layer.
fn travel_depth(job: &Job) -> f64 {
    let d = &job.deposit;
    (settled_height(job) - 3.0 * d.d_max_m).max(d.d_max_m)
}

/// A scene's cost priced at the packing's step (`at_packing_step`, particle-steps) moved to the
/// scene's own step: the packing's dt stands for the default fraction
/// [`crate::engine::timestep::DEFAULT_SAFETY`] of the critical step, steps go as 1/dt (measured:
/// `dt_safety = 0.2` halves a growth's steps, BENCHMARKS.md), and a user `dt_s` gives
/// `grain_seconds` (N × simulated time) / dt_s.
fn at_own_step(
    at_packing_step: f64,
    s: &crate::engine::timestep::Stepping,
    grain_seconds: f64,
) -> f64 {
    match s.dt_s {
        Some(dt_s) => grain_seconds / dt_s,
        None => at_packing_step * crate::engine::timestep::DEFAULT_SAFETY / s.dt_safety,
    }
}

/// Cost model of a penetration test, particle-steps: N × (travel depth / speed) / dt, with the
/// packing's dt (the rod adds no faster mode) scaled to the test's own `dt_safety` or `dt_s`
/// (`at_own_step`).
pub fn penetration_cost(
    job: &Job,
    beta: f64,
    packing_cost: f64,
    packing_time_s: f64,
) -> Result<f64> {
    let p = job.penetrate_config(beta)?;
    let time_s = travel_depth(job) / p.speed_m_s;
    let cost = at_own_step(
        packing_cost * time_s / packing_time_s,
        &p.stepping,
        job.deposit.grains as f64 * time_s,
    );
    let field = if job.penetration.contains_key("speed_m_s") {
        "penetration.speed_m_s"
    } else {
        "root.growth_rate_m_s (the rod's speed)"
    };
    check_steps(job, cost, field, p.speed_m_s)?;
    Ok(cost)
}

/// Refuses a run of `cost` particle-steps whose step count exceeds
/// [`crate::engine::timestep::MAX_STEPS`], naming the speed `field` that makes it long (the
/// packing's time step passed the same check).
fn check_steps(job: &Job, cost: f64, field: &str, speed_m_s: f64) -> Result<()> {
    use crate::engine::timestep::MAX_STEPS;
    let steps = cost / job.deposit.grains as f64;
    if steps <= MAX_STEPS {
        return Ok(());
    }
    Err(Error::input(
        field,
        format!("{speed_m_s:e}"),
        format!(
            "makes the run {steps:.3e} steps long (travel depth {:.3e} m at the packing's time step): must be <= {MAX_STEPS:e} steps per run",
            travel_depth(job)
        ),
    ))
}

/// Cost model of a growth run, particle-steps: N × (1.5 × travel depth / v_g) / dt (a root's
/// length runs from the depth, straight, to twice it, tortuous), at the packing's dt scaled to
/// the growth's own `dt_safety` or `dt_s` (`at_own_step`) and shortened by the root's
/// stiffest mode where it is faster than the soil's (`root_step_factor`).
pub fn growth_cost(
    job: &Job,
    beta: f64,
    kb: f64,
    packing_cost: f64,
    packing_time_s: f64,
) -> Result<f64> {
    let g = job.grow_config(kb, beta)?;
    let time_s = 1.5 * travel_depth(job) / g.root.growth_rate_m_s;
    let own_step = at_own_step(
        packing_cost * time_s / packing_time_s,
        &g.stepping,
        job.deposit.grains as f64 * time_s,
    );
    let cost = match g.stepping.dt_s {
        Some(_) => own_step,
        None => own_step * root_step_factor(job, &g.root),
    };
    check_steps(job, cost, "root.growth_rate_m_s", g.root.growth_rate_m_s)?;
    Ok(cost)
}

/// How many times shorter a growth's step is than its soil's alone, ≥ 1: the soil's stiffest
/// mode (grains as light as a d_min one) against the root's at the run's λ, as
/// [`crate::scenes::grow`] picks the step. λ auto brings the joints' modes down to the soil's,
/// so only the grain-root contact mode may stay faster (≈ 1.15× for soft roots at k_n = 2e5
/// N/m); a fixed λ below the automatic one makes the joints set the step, √(λ_auto / λ) times
/// shorter.
fn root_step_factor(job: &Job, root: &crate::root::RootConfig) -> f64 {
    use crate::engine::timestep::stiffest;
    let d = &job.deposit;
    let m_min = d.material.mass(0.5 * d.d_min_m);
    let soil = crate::engine::world::grain_modes(&d.contact, &d.material, m_min, d.grains);
    let Some(soil_crit) = stiffest(&soil).map(|m| m.dt_crit_s) else {
        return 1.0;
    };
    let chain = crate::root::Root::new(
        root.clone(),
        &d.contact,
        [0.0, 0.0],
        0.0,
        soil_crit,
        m_min,
        None,
    );
    let modes = chain.modes(m_min);
    let root_crit = stiffest(&modes).map_or(f64::INFINITY, |m| m.dt_crit_s);
    (soil_crit / root_crit).max(1.0)
}

/// Checks of the whole job that need the cost model's estimated geometry: every growth's root
/// can start above the depth where it stops (`check_start_depth`; it depends on β through the
/// root's radius, not on K_b). `check` and `run` make them before any work; [`Plan::new`] does
/// not, so `status` and `aggregate` still read a folder whose job an older rootdem accepted.
pub fn check_geometry(job: &Job) -> Result<()> {
    let e = &job.ensemble;
    let Some(&kb) = e.kb_n_m.expand().first() else {
        return Ok(());
    };
    for beta in e.beta.expand() {
        check_start_depth(job, &job.grow_config(kb, beta)?)?;
    }
    Ok(())
}

/// Refuses, before any packing is made, a growth whose root cannot start above the depth where
/// it stops (the run refuses it on the real packing, see `Growth::from_prepared`): the start
/// depth (`growth.start_depth_m`, default 4 ⟨d⟩) must lie above `growth.target_depth_m`
/// (default the travel depth h − 3 d_max) and R_r above the floor. The settled height h is the
/// estimate of [`settled_height`] (4.8 % above a 60-grain dense deposit measured by hand); only
/// a start that would not fit even in a box 5 % deeper (a loose packing's Φ is a few % below the
/// assumed 0.82) is refused here, the rest by the run.
fn check_start_depth(job: &Job, g: &crate::scenes::grow::GrowConfig) -> Result<()> {
    use crate::scenes::grow::DEFAULT_START_DEPTH_D;
    if g.start_y_m.is_some() {
        return Ok(());
    }
    let d = &job.deposit;
    let depth = g
        .start_depth_m
        .unwrap_or(DEFAULT_START_DEPTH_D * d.sizes().mean_diameter());
    let h = 1.05 * settled_height(job);
    let stop = g.target_depth_m.unwrap_or(h - 3.0 * d.d_max_m);
    let deepest = stop.min(h - g.root.radius_m);
    if depth < deepest {
        return Ok(());
    }
    let field = if g.start_depth_m.is_some() {
        "growth.start_depth_m"
    } else {
        "deposit.grains"
    };
    let value = if g.start_depth_m.is_some() {
        format!("{depth:e}")
    } else {
        d.grains.to_string()
    };
    Err(Error::input(
        field,
        value,
        format!(
            "the root starts {depth:.3e} m below the surface (start_depth_m, default 4 <d>), not above the {deepest:.3e} m where it must stop (target_depth_m, default the settled height less 3 d_max; R_r above the floor) in a packing of {} grains about {:.3e} m high: use more grains or a shallower start",
            d.grains,
            h / 1.05
        ),
    ))
}

/// The cost of each kind of run, particle-steps. The model depends on neither the seed nor the
/// protocol (dt and T do not involve the deposit friction), so it is priced once per β and K_b
/// (a plan of 1e6 runs evaluates it 1 + n_β (1 + n_K) times, not 1e6 times).
struct Costs {
    packing: f64,
    /// Per β.
    penetration: Vec<f64>,
    /// Per β, per K_b.
    growth: Vec<Vec<f64>>,
}

impl Costs {
    fn new(job: &Job, betas: &[f64], kbs: &[f64]) -> Result<Costs> {
        let e = &job.ensemble;
        let seed = e.seeds.expand().first().copied().unwrap_or(0);
        let protocol = e.protocols.first().map_or("dense", String::as_str);
        let (packing, t) = packing_cost(job, seed, protocol)?;
        let penetration = betas
            .iter()
            .map(|&b| penetration_cost(job, b, packing, t))
            .collect::<Result<_>>()?;
        let growth = betas
            .iter()
            .map(|&b| {
                kbs.iter()
                    .map(|&k| growth_cost(job, b, k, packing, t))
                    .collect()
            })
            .collect::<Result<_>>()?;
        Ok(Costs {
            packing,
            penetration,
            growth,
        })
    }
}

impl Plan {
    /// Enumerates the job's runs in the documented order.
    pub fn new(job: &Job) -> Result<Plan> {
        let e = &job.ensemble;
        let (betas, kbs) = (e.beta.expand(), e.kb_n_m.expand());
        let costs = Costs::new(job, &betas, &kbs)?;
        let mut tasks = Vec::new();
        for seed in e.seeds.expand() {
            for protocol in &e.protocols {
                let pid = packing_id(seed, protocol);
                let p = tasks.len();
                tasks.push(Task {
                    id: pid.clone(),
                    kind: TaskKind::Packing {
                        seed,
                        protocol: protocol.clone(),
                    },
                    deps: vec![],
                    packing_id: pid.clone(),
                    cost: costs.packing,
                });
                for (b, &beta) in betas.iter().enumerate() {
                    let q = tasks.len();
                    tasks.push(Task {
                        id: penetration_id(seed, protocol, beta),
                        kind: TaskKind::Penetration {
                            seed,
                            protocol: protocol.clone(),
                            beta,
                        },
                        deps: vec![p],
                        packing_id: pid.clone(),
                        cost: costs.penetration[b],
                    });
                    for (k, &kb) in kbs.iter().enumerate() {
                        tasks.push(Task {
                            id: growth_id(seed, protocol, beta, kb),
                            kind: TaskKind::Growth {
                                seed,
                                protocol: protocol.clone(),
                                beta,
                                kb_n_m: kb,
                            },
                            deps: vec![p, q],
                            packing_id: pid.clone(),
                            cost: costs.growth[b][k],
                        });
                    }
                }
            }
        }
        Ok(Plan { tasks })
    }

    /// Index of a run by id.
    pub fn index_of(&self, id: &str) -> Option<usize> {
        self.tasks.iter().position(|t| t.id == id)
    }

    /// Indices of the runs in `shard` (all runs without one).
    pub fn select(&self, shard: Option<Shard>) -> Vec<usize> {
        (0..self.tasks.len())
            .filter(|&i| shard.is_none_or(|s| self.tasks[i].shard(s.count) == s.index))
            .collect()
    }

    /// Counts per kind: (packings, penetrations, growths).
    pub fn counts(&self, sel: &[usize]) -> (usize, usize, usize) {
        let mut c = (0, 0, 0);
        for &i in sel {
            match self.tasks[i].kind {
                TaskKind::Packing { .. } => c.0 += 1,
                TaskKind::Penetration { .. } => c.1 += 1,
                TaskKind::Growth { .. } => c.2 += 1,
            }
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_stable_and_distinct() {
        let a = growth_id(1, "dense", 0.86, 1e-5);
        assert!(a.starts_with("grow-s1-dense-b8.600e-1-kb1.000e-5-"), "{a}");
        assert_eq!(a, growth_id(1, "dense", 0.86, 1e-5));
        assert_ne!(a, growth_id(1, "dense", 0.86, 1.00001e-5));
        assert!("1/2".parse::<Shard>().is_ok());
        assert!("2/2".parse::<Shard>().is_err());
    }

    /// Steps go as 1/dt: at dt_safety 0.2 a growth costs its default's × default/0.2, a user
    /// `dt_s` prices N × T / dt_s with T the modelled growth time; the penetration follows its
    /// own table.
    #[test]
    fn growth_and_penetration_costs_follow_their_own_time_step() {
        let job = |growth: &str, pen: &str| {
            Job::parse(&format!(
                "[ensemble]\nseeds = [1]\nprotocols = ['dense']\nbeta = [1.54]\nkb_n_m = [1e-5]\n\
                 [deposit]\ngrains = 300\n[growth]\n{growth}\n[penetration]\n{pen}\n"
            ))
            .unwrap()
        };
        let costs = |j: &Job| {
            let (pc, pt) = packing_cost(j, 1, "dense").unwrap();
            (
                growth_cost(j, 1.54, 1e-5, pc, pt).unwrap(),
                penetration_cost(j, 1.54, pc, pt).unwrap(),
            )
        };
        let (g, p) = costs(&job("", ""));
        let (g2, p2) = costs(&job("dt_safety = 0.2", "dt_safety = 0.05"));
        // Silent, the growth steps at its own default and the test at the engine's 0.1.
        let growth_default = crate::scenes::grow::GROWTH_DT_SAFETY;
        assert!((g2 / g - growth_default / 0.2).abs() < 1e-12);
        assert!((p2 / p - 2.0).abs() < 1e-12);
        let j = job("dt_s = 1e-6", "");
        let time_s =
            1.5 * travel_depth(&j) / j.grow_config(1e-5, 1.54).unwrap().root.growth_rate_m_s;
        assert!((costs(&j).0 - 300.0 * time_s / 1e-6).abs() < 1e-9 * costs(&j).0);
    }
}
