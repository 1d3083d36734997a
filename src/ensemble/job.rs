//! Job files: which runs to make (`[ensemble]`), the shared physics (`[deposit]`, `[root]`,
//! `[penetration]`) and how to run them (`[run]`). Parsed with `deny_unknown_fields` and validated
//! before any work.
//!
//! The *physics* of a job (deposit, root and penetration tables) is written canonically (TOML,
//! keys sorted) into the output folder; a later job on the same folder must have the same
//! physics. The ensemble lists (seeds, protocols, β, K_b) are not physics: adding a value adds
//! runs and leaves the others alone. The `[run]` table (threads, checkpoint interval) never
//! changes a result.

pub use super::physics::Physics;
use crate::error::{Error, Result, prefix_field};
use crate::root::RootConfig;
use crate::scenes::deposit::{DepositConfig, Protocol};
use crate::scenes::grow::GrowConfig;
use crate::scenes::penetrate::PenetrateConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A whole job file.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    pub ensemble: EnsembleSpec,
    /// Shared deposit settings; `seed` and `protocol` are set per run.
    #[serde(default)]
    pub deposit: DepositConfig,
    /// Root settings: the fields of [`RootConfig`]; `kb_n_m` and `beta` are set per run.
    #[serde(default)]
    pub root: toml::Table,
    /// Growth-run settings: the fields of [`GrowConfig`] other than `root`.
    #[serde(default)]
    pub growth: toml::Table,
    /// Penetration-test settings: the fields of [`PenetrateConfig`]; the rod takes the root's
    /// radius and friction, and by default its growth rate as speed; `beta` is set per run.
    #[serde(default)]
    pub penetration: toml::Table,
    #[serde(default)]
    pub run: RunSettings,
}

/// The lists whose Cartesian product is the ensemble.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EnsembleSpec {
    pub seeds: Seeds,
    pub protocols: Vec<String>,
    /// Root bending stiffness values K_b, N m. Empty: no growth runs.
    #[serde(default = "empty_values")]
    pub kb_n_m: Values,
    /// Root-to-grain size ratios β. Empty: no penetration or growth runs.
    #[serde(default = "empty_values")]
    pub beta: Values,
}

fn empty_values() -> Values {
    Values::List(Vec::new())
}

impl EnsembleSpec {
    /// Refuses more than [`MAX_RUNS`] runs: seeds × protocols × (1 + β (1 + K_b)) (a packing
    /// per seed and protocol, a penetration per β, a growth per β and K_b), counted without
    /// expanding anything.
    fn check_run_count(&self) -> Result<()> {
        let (s, p) = (self.seeds.count(), self.protocols.len() as u64);
        let (b, k) = (self.beta.count(), self.kb_n_m.count());
        let runs = s as f64 * p as f64 * (1.0 + b as f64 * (1.0 + k as f64));
        if runs <= MAX_RUNS as f64 {
            return Ok(());
        }
        Err(Error::input(
            "ensemble",
            format!("{runs:.3e} runs ({s} seeds × {p} protocols × (1 + {b} β × (1 + {k} K_b)))"),
            format!("must plan at most {MAX_RUNS} runs"),
        ))
    }
}

/// Seeds: a list, or `{ start, count }`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(untagged)]
pub enum Seeds {
    List(Vec<u64>),
    Range { start: u64, count: u64 },
}

/// Real values: a list, `{ log_from, log_to, count }` (log-spaced, both ends included) or
/// `{ from, to, count }` (linear, both ends included).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum Values {
    List(Vec<f64>),
    Log {
        log_from: f64,
        log_to: f64,
        count: usize,
    },
    Linear {
        from: f64,
        to: f64,
        count: usize,
    },
}

/// How to run (never changes a result).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct RunSettings {
    /// Wall-clock seconds between two checkpoints of a run.
    pub checkpoint_interval_s: f64,
    /// Worker threads; 0 = all cores.
    pub threads: usize,
    /// Whether workers without a run of their own split the running runs' force loops (the
    /// tail of an ensemble). Bitwise the same results either way; off, to time its effect.
    pub tail_help: bool,
}

/// Longest checkpoint interval, s (about 116 days: longer than any batch allocation).
pub const MAX_CHECKPOINT_INTERVAL_S: f64 = 1e7;
/// Most worker threads a job may name, whatever the machine.
pub const MAX_THREADS: usize = 4096;
/// Workers allowed per core the process may use. Each run is one thread, so workers beyond
/// the cores only share them (every run slower, none finished sooner), and thousands of
/// threads delay the response to signals.
pub const THREADS_PER_CORE: usize = 4;

/// A checkpoint interval (`field` names its source) in [0, [`MAX_CHECKPOINT_INTERVAL_S`]].
pub fn check_checkpoint_interval(field: &str, s: f64) -> Result<()> {
    if s.is_finite() && (0.0..=MAX_CHECKPOINT_INTERVAL_S).contains(&s) {
        Ok(())
    } else {
        Err(Error::input(
            field,
            s,
            format!("must be in [0, {MAX_CHECKPOINT_INTERVAL_S:e}] s"),
        ))
    }
}

/// A worker count (`field` names its source, 0 = all cores): at most [`MAX_THREADS`], and with
/// `cores` (the cores this process may use) at most [`THREADS_PER_CORE`] per core.
pub fn check_threads(field: &str, n: usize, cores: Option<usize>) -> Result<()> {
    let (limit, why) = match cores {
        Some(c) => (
            (THREADS_PER_CORE * c).min(MAX_THREADS),
            format!(
                "; {THREADS_PER_CORE} per core of the {c} this process may use: each run is one thread, so more workers only share the cores"
            ),
        ),
        None => (MAX_THREADS, String::new()),
    };
    if n <= limit {
        Ok(())
    } else {
        Err(Error::input(
            field,
            n,
            format!("must be in [0, {limit}] (0 = all cores{why})"),
        ))
    }
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            checkpoint_interval_s: 300.0,
            threads: 0,
            tail_help: true,
        }
    }
}

/// Most seeds a job may list or span: far above any ensemble (the paper has 8), low enough that
/// the plan stays small.
pub const MAX_SEEDS: u64 = 100_000;

/// Most runs a job may plan: about 1700 times the paper's job (≈ 600 runs), low enough that
/// the plan (a few hundred bytes a run) stays small.
pub const MAX_RUNS: u64 = 1_000_000;

impl Seeds {
    /// How many seeds (without expanding a range).
    pub fn count(&self) -> u64 {
        match *self {
            Seeds::List(ref v) => v.len() as u64,
            Seeds::Range { count, .. } => count,
        }
    }

    /// The seeds; call `Seeds::validate` first (a range is expanded as given).
    pub fn expand(&self) -> Vec<u64> {
        match self {
            Seeds::List(v) => v.clone(),
            Seeds::Range { start, count } => (0..*count).map(|k| start + k).collect(),
        }
    }

    /// At least one, at most [`MAX_SEEDS`], no repeats, and a range that stays below 2⁶⁴: all
    /// checked before anything is allocated.
    fn validate(&self) -> Result<()> {
        match *self {
            Seeds::Range { start, count } => {
                if !(1..=MAX_SEEDS).contains(&count) {
                    return Err(Error::input(
                        "ensemble.seeds.count",
                        count,
                        format!("must be in [1, {MAX_SEEDS}]"),
                    ));
                }
                if start.checked_add(count - 1).is_none() {
                    return Err(Error::input(
                        "ensemble.seeds.start",
                        start,
                        format!(
                            "must be <= {} so that start + count - 1 fits in 64 bits (count = {count})",
                            u64::MAX - (count - 1)
                        ),
                    ));
                }
                Ok(())
            }
            Seeds::List(ref v) => {
                if v.is_empty() {
                    return Err(Error::input(
                        "ensemble.seeds",
                        "[]",
                        "must hold at least one seed",
                    ));
                }
                if v.len() as u64 > MAX_SEEDS {
                    return Err(Error::input(
                        "ensemble.seeds",
                        format!("{} seeds", v.len()),
                        format!("must hold at most {MAX_SEEDS} seeds"),
                    ));
                }
                match first_repeat(v) {
                    Some((k, _)) => Err(Error::input(
                        format!("ensemble.seeds[{k}]"),
                        v[k],
                        "must not repeat",
                    )),
                    None => Ok(()),
                }
            }
        }
    }
}

/// The first entry (in list order) equal to an earlier one, as (its index, the earlier index):
/// O(n log n) (a stable sort of the indices by key), so long lists check at once.
fn first_repeat<K: Ord>(keys: &[K]) -> Option<(usize, usize)> {
    let mut order: Vec<usize> = (0..keys.len()).collect();
    order.sort_by(|&a, &b| keys[a].cmp(&keys[b]));
    order
        .windows(2)
        .filter(|w| keys[w[0]] == keys[w[1]])
        // Within a run of equal keys the indices ascend, so the least later index is the
        // second of its run and its partner the first.
        .map(|w| (w[1], w[0]))
        .min()
}

impl Values {
    /// How many values (without expanding a range).
    pub fn count(&self) -> u64 {
        match *self {
            Values::List(ref v) => v.len() as u64,
            Values::Log { count, .. } | Values::Linear { count, .. } => count as u64,
        }
    }

    /// The values, in the given order (ranges ascend from `from` to `to`).
    pub fn expand(&self) -> Vec<f64> {
        match *self {
            Values::List(ref v) => v.clone(),
            Values::Log {
                log_from,
                log_to,
                count,
            } => {
                // Interior values exp(ln a + k (ln b − ln a)/(n − 1)); the ends exactly as given.
                let mut v: Vec<f64> = spaced(log_from.ln(), log_to.ln(), count)
                    .into_iter()
                    .map(f64::exp)
                    .collect();
                if let Some(f) = v.first_mut() {
                    *f = log_from;
                }
                if count > 1
                    && let Some(l) = v.last_mut()
                {
                    *l = log_to;
                }
                v
            }
            Values::Linear { from, to, count } => spaced(from, to, count),
        }
    }

    fn validate(&self, field: &str, lo: f64, hi: f64) -> Result<()> {
        let check = |name: String, x: f64| -> Result<()> {
            if x.is_finite() && x > lo && x <= hi {
                Ok(())
            } else {
                Err(Error::input(name, x, format!("must be in ({lo}, {hi}]")))
            }
        };
        match *self {
            Values::List(ref v) => {
                for (k, &x) in v.iter().enumerate() {
                    check(format!("ensemble.{field}[{k}]"), x)?;
                }
            }
            Values::Log {
                log_from,
                log_to,
                count,
            } => {
                check(format!("ensemble.{field}.log_from"), log_from)?;
                check(format!("ensemble.{field}.log_to"), log_to)?;
                check_count(field, count)?;
            }
            Values::Linear { from, to, count } => {
                check(format!("ensemble.{field}.from"), from)?;
                check(format!("ensemble.{field}.to"), to)?;
                check_count(field, count)?;
            }
        }
        let v = self.expand();
        let keys: Vec<String> = v.iter().map(|&x| format_value(x)).collect();
        if let Some((a, b)) = first_repeat(&keys) {
            return Err(Error::input(
                format!("ensemble.{field}[{a}]"),
                v[a],
                format!(
                    "must differ from entry {b} (values are compared to 4 significant digits, as in run ids)"
                ),
            ));
        }
        Ok(())
    }
}

fn check_count(field: &str, count: usize) -> Result<()> {
    if (1..=10_000).contains(&count) {
        Ok(())
    } else {
        Err(Error::input(
            format!("ensemble.{field}.count"),
            count,
            "must be in [1, 10000]",
        ))
    }
}

fn spaced(a: f64, b: f64, count: usize) -> Vec<f64> {
    match count {
        0 => Vec::new(),
        1 => vec![a],
        n => (0..n)
            .map(|k| {
                if k == n - 1 {
                    b
                } else {
                    a + (b - a) * k as f64 / (n - 1) as f64
                }
            })
            .collect(),
    }
}

/// How a parameter value is written in run ids: 4 significant digits, exponent form (`1.000e-5`).
pub fn format_value(x: f64) -> String {
    format!("{x:.3e}")
}

impl Job {
    /// Reads and validates a job file (read once; errors name the file).
    pub fn load(path: &Path) -> Result<Job> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::bad_file(path.display(), format!("cannot read: {e}")))?;
        Self::parse_named(&text, &path.display().to_string())
    }

    /// Parses and validates a job from text.
    pub fn parse(text: &str) -> Result<Job> {
        Self::parse_named(text, "job")
    }

    /// [`Job::parse`] with errors naming `file`.
    fn parse_named(text: &str, file: &str) -> Result<Job> {
        let job: Job = crate::storage::toml_text::from_text(text, file)?;
        if let Ok(raw) = text.parse::<toml::Table>() {
            refuse_per_run_keys(&raw)?;
        }
        job.validate()?;
        Ok(job)
    }

    /// Checks every field before any work.
    pub fn validate(&self) -> Result<()> {
        let e = &self.ensemble;
        e.seeds.validate()?;
        if e.protocols.is_empty() {
            return Err(Error::input(
                "ensemble.protocols",
                "[]",
                "must hold at least one of dense, medium, loose",
            ));
        }
        for (k, p) in e.protocols.iter().enumerate() {
            Protocol::preset(p).map_err(|_| {
                Error::input(
                    format!("ensemble.protocols[{k}]"),
                    p,
                    "must be one of dense, medium, loose",
                )
            })?;
            if e.protocols[..k].contains(p) {
                return Err(Error::input(
                    format!("ensemble.protocols[{k}]"),
                    p,
                    "must not repeat",
                ));
            }
        }
        e.kb_n_m.validate("kb_n_m", 0.0, 1e6)?;
        e.beta.validate("beta", 0.0, 1e3)?;
        if !e.kb_n_m.expand().is_empty() && e.beta.expand().is_empty() {
            return Err(Error::input(
                "ensemble.beta",
                "[]",
                "must hold at least one value when kb_n_m is given (growth runs need β)",
            ));
        }
        e.check_run_count()?;
        self.deposit
            .validate()
            .and_then(|()| self.deposit.check_measurable())
            .map_err(|err| prefix_field(err, "deposit."))?;
        self.validate_root_tables()?;
        check_checkpoint_interval("run.checkpoint_interval_s", self.run.checkpoint_interval_s)?;
        check_threads("run.threads", self.run.threads, None)
    }

    /// The deposit settings of one packing.
    pub fn deposit_config(&self, seed: u64, protocol: &str) -> DepositConfig {
        let mut c = self.deposit.clone();
        c.seed = seed;
        c.protocol = protocol.to_string();
        c
    }

    /// The job's physics (deposit without seed/protocol, root, growth, penetration): see
    /// [`Physics::of_job`].
    pub fn physics(&self) -> Physics {
        let mut dep = toml::Table::try_from(&self.deposit).expect("deposit config serialises");
        dep.remove("seed");
        dep.remove("protocol");
        Physics::of_job(dep, &self.root, &self.growth, &self.penetration)
    }

    /// The root settings with this run's K_b and β.
    pub fn root_config(&self, kb_n_m: f64, beta: f64) -> Result<RootConfig> {
        let mut r: RootConfig = table_into(&self.root, "root")?;
        r.kb_n_m = kb_n_m;
        r.beta = beta;
        Ok(r)
    }

    /// The growth settings of one growth run.
    pub fn grow_config(&self, kb_n_m: f64, beta: f64) -> Result<GrowConfig> {
        if self.growth.contains_key("root") {
            return Err(Error::input(
                "growth.root",
                "table",
                "root settings belong in [root]",
            ));
        }
        let mut g: GrowConfig = table_into(&self.growth, "growth")?;
        g.root = self.root_config(kb_n_m, beta)?;
        Ok(g)
    }

    /// The penetration settings of one penetration run: the root's radius and friction, and its
    /// growth rate as speed unless `[penetration]` sets `speed_m_s`.
    pub fn penetrate_config(&self, beta: f64) -> Result<PenetrateConfig> {
        for key in ["radius_m", "friction", "beta"] {
            if self.penetration.contains_key(key) {
                return Err(Error::input(
                    format!("penetration.{key}"),
                    "set",
                    "the rod takes the root's radius and friction ([root]) and the run's β",
                ));
            }
        }
        let mut p: PenetrateConfig = table_into(&self.penetration, "penetration")?;
        let root = self.root_config(1.0, beta)?;
        p.radius_m = root.radius_m;
        p.friction = root.friction;
        p.beta = beta;
        if !self.penetration.contains_key("speed_m_s") {
            p.speed_m_s = root.growth_rate_m_s;
        }
        Ok(p)
    }

    /// Parses the root, growth and penetration tables and validates what can be checked
    /// without a packing (so a bad value is refused before any run starts).
    fn validate_root_tables(&self) -> Result<()> {
        let betas = self.ensemble.beta.expand();
        let kbs = self.ensemble.kb_n_m.expand();
        let r_min = 0.5 * self.deposit.d_min_m;
        if let Some(p) = self.deposit.period() {
            let root: RootConfig = table_into(&self.root, "root")?;
            let least = 2.0 * self.deposit.d_max_m + 2.0 * root.radius_m;
            if p.width_m <= least {
                return Err(Error::input(
                    "deposit.box_width_m",
                    p.width_m,
                    format!(
                        "must exceed 2 d_max + 2 R_r = {least:.4e} m with periodic sides (root.radius_m = {})",
                        root.radius_m
                    ),
                ));
            }
        }
        for &beta in &betas {
            self.penetrate_config(beta)?.validate()?;
            for &kb in kbs.iter().take(1).chain(kbs.last()) {
                let g = self.grow_config(kb, beta)?;
                g.root.validate(r_min)?;
                g.validate().map_err(|e| prefix_field(e, "growth."))?;
            }
        }
        if betas.is_empty() {
            table_into::<RootConfig>(&self.root, "root")?;
            table_into::<GrowConfig>(&self.growth, "growth")?;
            table_into::<PenetrateConfig>(&self.penetration, "penetration")?;
        }
        Ok(())
    }
}

/// Deserialises a job table into a typed config, naming the table in errors.
fn table_into<T: serde::de::DeserializeOwned>(t: &toml::Table, name: &str) -> Result<T> {
    crate::storage::toml_text::from_table(t, name)
}

/// The keys of a job set per run from `[ensemble]`: refused in the shared tables, where they
/// would be silently overridden.
const PER_RUN_KEYS: [(&str, &str, &str); 4] = [
    ("deposit", "seed", "ensemble.seeds"),
    ("deposit", "protocol", "ensemble.protocols"),
    ("root", "beta", "ensemble.beta"),
    ("root", "kb_n_m", "ensemble.kb_n_m"),
];

fn refuse_per_run_keys(raw: &toml::Table) -> Result<()> {
    for (table, key, from) in PER_RUN_KEYS {
        if let Some(v) = raw
            .get(table)
            .and_then(|t| t.as_table())
            .and_then(|t| t.get(key))
        {
            return Err(Error::input(
                format!("{table}.{key}"),
                v,
                format!("is set per run from {from}: remove it from [{table}]"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::root::JointContacts;

    /// Issue 12 case 6: a 20 000-value K_b list took 47 s to check (a quadratic duplicate test).
    /// The repeat search counts its comparisons: at most 2 n log2 n for n = 20 000 (a quadratic
    /// one needs n²/2 = 2e8), and it finds the repeat a brute-force scan finds.
    #[test]
    fn the_repeat_search_is_n_log_n_and_finds_the_first_repeat() {
        use std::cell::Cell;
        thread_local!(static COMPARISONS: Cell<u64> = const { Cell::new(0) });
        #[derive(PartialEq, Eq)]
        struct Counted(u64);
        impl PartialOrd for Counted {
            fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
                Some(self.cmp(other))
            }
        }
        impl Ord for Counted {
            fn cmp(&self, other: &Self) -> std::cmp::Ordering {
                COMPARISONS.with(|c| c.set(c.get() + 1));
                self.0.cmp(&other.0)
            }
        }
        let n = 20_000u64;
        // Distinct pseudo-random keys, then entry 17 repeated at the end.
        let mut keys: Vec<u64> = (0..n).map(|k| k.wrapping_mul(0x9e3779b97f4a7c15)).collect();
        keys.push(keys[17]);
        let counted: Vec<Counted> = keys.iter().map(|&k| Counted(k)).collect();
        let got = first_repeat(&counted);
        let comparisons = COMPARISONS.with(Cell::get);
        let bound = 2.0 * n as f64 * (n as f64).log2();
        assert!((comparisons as f64) < bound, "{comparisons} comparisons");
        let brute =
            (0..keys.len()).find_map(|j| (0..j).find(|&i| keys[i] == keys[j]).map(|i| (j, i)));
        assert_eq!(got, brute);
        assert_eq!(got, Some((n as usize, 17)));
    }

    #[test]
    fn log_range_hits_both_ends() {
        let v = Values::Log {
            log_from: 1e-7,
            log_to: 1e-2,
            count: 11,
        }
        .expand();
        assert_eq!(v.len(), 11);
        assert_eq!(v[0], 1e-7);
        assert_eq!(v[10], 1e-2);
        assert!((v[2] / 1e-6 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn physics_ignores_seed_and_protocol() {
        let a = Job::parse("[ensemble]\nseeds=[1]\nprotocols=['dense']\n").unwrap();
        let b = Job::parse(
            "[ensemble]\nseeds=[2,3]\nprotocols=['loose']\nbeta=[1.0]\n[run]\nthreads=1\n",
        )
        .unwrap();
        assert_eq!(a.physics().hash(), b.physics().hash());
        let c = Job::parse("[ensemble]\nseeds=[1]\nprotocols=['dense']\n[deposit]\ngrains=100\n")
            .unwrap();
        let d = a.physics().diff(&c.physics());
        assert_eq!(d, vec!["deposit.grains: 1500 -> 100".to_string()]);
    }

    /// A folder begun before `joint_contacts` existed stored physics without the key, meaning
    /// `each_element`: a job pinning `each_element` has its hash and no difference; a job at
    /// the default (`union`) or naming it differs from it by exactly that key.
    #[test]
    fn a_folder_begun_before_union_contacts_keeps_its_physics() {
        let head = "[ensemble]\nseeds=[1]\nprotocols=['dense']\n[root]\ngrowth_rate_m_s = 0.04\n";
        let pinned = Job::parse(&format!("{head}joint_contacts = 'each_element'\n")).unwrap();
        // What such a folder holds: the canonical text of the same job with no key at all.
        let mut old = pinned.physics();
        old.root.remove(JointContacts::KEY);
        let stored = Physics::parse(&old.canonical()).unwrap().without_defaults();
        assert_eq!(stored.hash(), pinned.physics().hash());
        assert!(stored.diff(&pinned.physics()).is_empty());
        for text in [
            head.to_string(),
            format!("{head}joint_contacts = 'union'\n"),
        ] {
            let d = stored.diff(&Job::parse(&text).unwrap().physics());
            assert_eq!(d.len(), 1, "{text}: {d:?}");
            assert!(
                d[0] == "root.joint_contacts: (absent: \"each_element\") -> \"union\"",
                "{d:?}"
            );
        }
    }

    /// A wrong key or type in any table is named by its dotted path and value, on one line.
    #[test]
    fn type_and_key_errors_name_the_dotted_key() {
        let head =
            "[ensemble]\nseeds = [1]\nprotocols = ['dense']\nkb_n_m = [1e-4]\nbeta = [1.54]\n";
        let cases = [
            (
                "[deposit]\ngrains = 'many'\n",
                "deposit.grains = \"many\"",
                "(line 7)",
            ),
            (
                "[deposit]\ngrainz = 4\n",
                "deposit.grainz = 4",
                "unknown field",
            ),
            (
                "[root]\ngrowth_rate_m_s = 'fast'\n",
                "root.growth_rate_m_s = \"fast\"",
                "f64",
            ),
            (
                "[penetration]\nspeed = 1.0\n",
                "penetration.speed = 1.0",
                "unknown field",
            ),
        ];
        for (tail, field, why) in cases {
            let e = Job::parse(&format!("{head}{tail}")).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            let e = e.to_string();
            assert!(e.contains(field) && e.contains(why), "{e}");
            assert_eq!(e.lines().count(), 1, "{e}");
        }
    }
}
