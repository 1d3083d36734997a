//! A folder's physics: the canonical text of a job's physical settings, and its hash.
//!
//! A folder is bound to the physics it was begun with (`job-physics.toml`, the manifest's hash):
//! a job whose physics differs is refused, naming each differing key. Keys that restate a
//! default are left out of the canonical text, so an explicit default is the same physics as
//! none. "Default" there means the **baseline** ([`crate::scenes::baseline`]): the defaults when
//! the rule was set, not the program's current ones. A stored text keeps its meaning when a default
//! changes: a job at the changed default spells the new value (filled in by [`Physics::of_job`])
//! and differs from a folder begun before, and a job that pins the old value keeps that folder's
//! hash. The deposit table is always written whole.

use crate::error::{Error, Result};
use crate::root::RootConfig;
use crate::scenes::baseline::{baseline, fill_missing};
use crate::scenes::grow::GrowConfig;
use crate::scenes::penetrate::PenetrateConfig;
use crate::storage::checksum::fnv1a;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The folder's canonical physics file.
pub const PHYSICS_FILE: &str = "job-physics.toml";

/// The keys whose program default differs from the baseline, as `table.key`: each was a
/// deliberate change of a default, recorded in BENCHMARKS.md.
pub const CHANGED_SINCE_BASELINE: [&str; 2] = ["root.joint_contacts", "growth.dt_safety"];

/// `penetration.speed_m_s` is kept even at its default: without it the rod takes the root's
/// growth rate.
const KEEP_PENETRATION: [&str; 1] = ["speed_m_s"];

/// The physics part of a job, the thing a folder is bound to.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Physics {
    pub deposit: toml::Table,
    pub root: toml::Table,
    #[serde(default)]
    pub growth: toml::Table,
    pub penetration: toml::Table,
}

/// `table` as the typed config reads it, written back whole; `None` if it does not parse.
fn typed_full<T>(table: &toml::Table) -> Option<toml::Table>
where
    T: Serialize + serde::de::DeserializeOwned,
{
    let typed: T = crate::storage::toml_text::from_table(table, "").ok()?;
    toml::Table::try_from(&typed).ok()
}

/// The keys of T's current default that differ from `base`, with their current value: what a
/// job that leaves them unset means, which a canonical text must spell.
fn changed_defaults<T>(base: &toml::Table) -> toml::Table
where
    T: Serialize + serde::de::DeserializeOwned + Default,
{
    let current = toml::Table::try_from(T::default()).expect("default serialises");
    let base = typed_full::<T>(base).expect("the baseline reads as its config");
    current
        .into_iter()
        .filter(|(k, v)| base.get(k) != Some(v))
        .collect()
}

/// A job's `table` with the changed defaults it leaves unset spelled out.
fn with_changed_defaults<T>(table: &toml::Table, base: &toml::Table) -> toml::Table
where
    T: Serialize + serde::de::DeserializeOwned + Default,
{
    let mut out = table.clone();
    fill_missing(&mut out, changed_defaults::<T>(base));
    out
}

/// `table` without the keys whose value (as the typed config reads it) equals `base`'s; `keep`
/// are keys whose mere presence changes the physics. A table that does not parse is kept whole,
/// so the difference still shows.
fn without_baseline<T>(table: &toml::Table, base: &toml::Table, keep: &[&str]) -> toml::Table
where
    T: Serialize + serde::de::DeserializeOwned,
{
    let (Some(full), Some(base)) = (typed_full::<T>(table), typed_full::<T>(base)) else {
        return table.clone();
    };
    let mut out = table.clone();
    for k in table.keys() {
        if !keep.contains(&k.as_str()) && full.get(k).is_some() && full.get(k) == base.get(k) {
            out.remove(k);
        }
    }
    out
}

impl Physics {
    /// The canonical physics of a job's tables (`deposit` without seed and protocol).
    pub fn of_job(
        deposit: toml::Table,
        root: &toml::Table,
        growth: &toml::Table,
        penetration: &toml::Table,
    ) -> Physics {
        Physics {
            deposit,
            root: with_changed_defaults::<RootConfig>(root, &baseline("root")),
            growth: with_changed_defaults::<GrowConfig>(growth, &baseline("growth")),
            penetration: with_changed_defaults::<PenetrateConfig>(
                penetration,
                &baseline("penetration"),
            ),
        }
        .without_defaults()
    }

    /// The same physics with keys that restate the baseline left out (of the root, growth and
    /// penetration tables; the deposit table is always complete). A stored text goes through
    /// this alone: its silence means the baseline.
    pub fn without_defaults(self) -> Physics {
        Physics {
            root: without_baseline::<RootConfig>(&self.root, &baseline("root"), &[]),
            growth: without_baseline::<GrowConfig>(&self.growth, &baseline("growth"), &[]),
            penetration: without_baseline::<PenetrateConfig>(
                &self.penetration,
                &baseline("penetration"),
                &KEEP_PENETRATION,
            ),
            deposit: self.deposit,
        }
    }

    /// Canonical text: TOML with sorted keys.
    pub fn canonical(&self) -> String {
        toml::to_string(self).expect("physics serialises")
    }

    /// 64-bit FNV-1a hash of the canonical text, as 16 hex digits.
    pub fn hash(&self) -> String {
        format!("{:016x}", fnv1a(self.canonical().as_bytes()))
    }

    /// Parses a stored canonical text.
    pub fn parse(text: &str) -> Result<Physics> {
        toml::from_str(text).map_err(|e| Error::bad_file("job-physics.toml", e.to_string()))
    }

    /// Differences as `key: old -> new` lines (dotted keys); an absent key shows the value its
    /// absence means.
    pub fn diff(&self, other: &Physics) -> Vec<String> {
        let a = flatten(&toml::Table::try_from(self).expect("table"));
        let b = flatten(&toml::Table::try_from(other).expect("table"));
        let meant = baseline_flat();
        let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
        keys.sort();
        keys.dedup();
        keys.into_iter()
            .filter(|k| a.get(*k) != b.get(*k))
            .map(|k| {
                let show = |v: Option<&String>| match (v, meant.get(k)) {
                    (Some(v), _) => v.clone(),
                    (None, Some(m)) => format!("(absent: {m})"),
                    (None, None) => "(absent)".into(),
                };
                format!("{k}: {} -> {}", show(a.get(k)), show(b.get(k)))
            })
            .collect()
    }
}

/// The baseline as dotted keys, each as the typed config writes it.
fn baseline_flat() -> BTreeMap<String, String> {
    let tables = [
        ("root", typed_full::<RootConfig>(&baseline("root"))),
        ("growth", typed_full::<GrowConfig>(&baseline("growth"))),
        (
            "penetration",
            typed_full::<PenetrateConfig>(&baseline("penetration")),
        ),
    ];
    let all: toml::Table = tables
        .into_iter()
        .map(|(name, t)| (name.to_string(), toml::Value::Table(t.unwrap_or_default())))
        .collect();
    flatten(&all)
}

fn flatten(t: &toml::Table) -> BTreeMap<String, String> {
    fn go(prefix: &str, v: &toml::Value, out: &mut BTreeMap<String, String>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    go(&key, v, out);
                }
            }
            other => {
                out.insert(prefix.to_string(), other.to_string());
            }
        }
    }
    let mut out = Default::default();
    go("", &toml::Value::Table(t.clone()), &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The guard on the baseline: when a default changes, this names the key. Keep the baseline's
    /// value (stored texts mean it) and add the key to `CHANGED_SINCE_BASELINE`.
    #[test]
    fn defaults_equal_the_baseline_but_for_the_listed_changes() {
        let mut changed: Vec<String> = Vec::new();
        let tables = [
            ("root", changed_defaults::<RootConfig>(&baseline("root"))),
            (
                "growth",
                changed_defaults::<GrowConfig>(&baseline("growth")),
            ),
            (
                "penetration",
                changed_defaults::<PenetrateConfig>(&baseline("penetration")),
            ),
        ];
        for (name, t) in tables {
            changed.extend(t.keys().map(|k| format!("{name}.{k}")));
        }
        assert_eq!(changed, CHANGED_SINCE_BASELINE.to_vec());
    }

    /// A default that changes after a folder was begun: simulated with a baseline whose
    /// `batches` (10 today) is 5. The stored text (silent) means 5; a job silent on it means
    /// today's 10 and is spelled so, and differs; a job pinning 5 has the stored text's hash.
    #[test]
    fn a_changed_default_keeps_the_meaning_of_a_stored_text() {
        let mut base = baseline("penetration");
        base.insert("batches".into(), 5.into());
        let canonical = |job: &toml::Table| {
            let t = with_changed_defaults::<PenetrateConfig>(job, &base);
            without_baseline::<PenetrateConfig>(&t, &base, &KEEP_PENETRATION)
        };
        let stored = toml::Table::new();
        let silent = canonical(&toml::Table::new());
        assert_eq!(silent.get("batches"), Some(&toml::Value::from(10)));
        assert_ne!(silent, stored);
        let pinned: toml::Table = toml::from_str("batches = 5").unwrap();
        assert_eq!(canonical(&pinned), stored);
        let today: toml::Table = toml::from_str("batches = 10").unwrap();
        assert_eq!(canonical(&today), silent);
    }

    /// The growth's own `dt_safety` default (0.05, not the engine's 0.1) reaches a silent
    /// `[growth]` table through the flattened stepping, and the real baseline keeps a stored
    /// silent text at 0.1: a job silent on it spells 0.05, a job pinning 0.1 has the old hash.
    #[test]
    fn a_silent_growth_table_takes_the_growth_time_step_default() {
        use crate::scenes::grow::GROWTH_DT_SAFETY;
        let silent: GrowConfig = toml::from_str("").unwrap();
        assert_eq!(silent.stepping.dt_safety, GROWTH_DT_SAFETY);
        assert_eq!(silent, GrowConfig::default());
        let pinned: GrowConfig = toml::from_str("dt_safety = 0.1").unwrap();
        assert_eq!(pinned.stepping.dt_safety, 0.1);
        assert_ne!(GROWTH_DT_SAFETY, 0.1);
        let physics = |growth: &str| {
            let growth: toml::Table = toml::from_str(growth).unwrap();
            let none = toml::Table::new();
            Physics::of_job(none.clone(), &none, &growth, &none)
        };
        let stored = Physics {
            growth: toml::Table::new(),
            ..physics("")
        };
        assert_eq!(
            physics("").growth.get("dt_safety"),
            Some(&toml::Value::from(GROWTH_DT_SAFETY))
        );
        assert_ne!(physics("").hash(), stored.hash());
        assert_eq!(physics("dt_safety = 0.1").hash(), stored.hash());
    }
}
