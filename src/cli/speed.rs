//! The speed of this machine for cost estimates: the last `rootdem bench` result stored in a
//! small cache file, or a stated default.
//!
//! `rootdem bench --store` stores its dense-deck figures (soil only: one thread alone, and per
//! core with every core running a copy at once) with the host name; `rootdem check` and the
//! cost guard read them back for the same host and price at the all-cores figure, since an
//! ensemble keeps every core busy and cores sharing caches and memory run slower than one alone
//! (≈ 1.2× on the 2-core VM of BENCHMARKS.md session 19). Packings and penetration tests are
//! priced at that soil figure, growths at it over the cost of a root (a growth step costs
//! [`ROOT_STEP_COST`] soil steps, BENCHMARKS.md "Cost of a root").
//! The file is `$ROOTDEM_SPEED_FILE`, else `$XDG_CACHE_HOME/rootdem/speed.json`, else
//! `~/.cache/rootdem/speed.json`.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Particle-steps per second of one thread assumed when this machine has no stored benchmark:
/// the growth-run rate measured on the project's VM with the earlier, slower force kernel (3.7e7
/// soil-only particle-steps/s over 1.2): an underestimate on newer builds, so costs err high.
pub const DEFAULT_RATE: f64 = 3.0e7;

/// Cost of a growth step (soil + root, energy accounting) in soil-only steps (`rootdem bench
/// --root`: 55.4 / 42.8 µs).
pub const ROOT_STEP_COST: f64 = 1.29;

/// What `rootdem bench` stores.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Stored {
    /// Soil-only particle-steps/s of one thread on the dense 1500-grain deck.
    dense_particle_steps_per_s: f64,
    /// The same per core with all `cores` cores running a copy at once (absent in files
    /// written before session 19: the one-thread figure is used then).
    #[serde(default)]
    loaded_per_core_particle_steps_per_s: Option<f64>,
    #[serde(default)]
    cores: Option<usize>,
    host: String,
    measured_unix_s: u64,
    version: String,
}

/// The rate cost estimates use and where it comes from.
#[derive(Clone, Debug)]
pub struct Speed {
    /// Soil-only (packing, penetration test) particle-steps per second of one core: the rod of
    /// a penetration test is one body more among the grains, not a chain of elements.
    pub soil_rate: f64,
    /// "measured by `rootdem bench` …" or "default …", for messages.
    pub source: String,
}

fn path() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("ROOTDEM_SPEED_FILE") {
        return Some(PathBuf::from(p));
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
    Some(cache.join("rootdem").join("speed.json"))
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

fn now_unix_s() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// This machine's speed: the stored benchmark of this host, else [`DEFAULT_RATE`].
pub fn machine_speed() -> Speed {
    let stored = path()
        .and_then(|p| std::fs::read_to_string(p).ok())
        .and_then(|t| serde_json::from_str::<Stored>(&t).ok())
        .filter(|s| s.host == host() && s.dense_particle_steps_per_s > 0.0);
    match stored {
        Some(s) => {
            let age_days = now_unix_s().saturating_sub(s.measured_unix_s) as f64 / 86400.0;
            let (soil, how) = match (s.loaded_per_core_particle_steps_per_s, s.cores) {
                (Some(r), Some(n)) if r > 0.0 => (r, format!("per core with {n} cores busy")),
                _ => (s.dense_particle_steps_per_s, "one thread alone".to_string()),
            };
            Speed {
                soil_rate: soil,
                source: format!(
                    "measured: `rootdem bench` {soil:.2e} soil-only {how} / {ROOT_STEP_COST} for a root, {age_days:.1} days ago"
                ),
            }
        }
        None => Speed {
            soil_rate: DEFAULT_RATE * ROOT_STEP_COST,
            source: "default: no `rootdem bench` result stored for this machine".into(),
        },
    }
}

impl Speed {
    /// Growth-run particle-steps per second of one core: the soil's over the cost of a root.
    pub fn growth_rate(&self) -> f64 {
        self.soil_rate / ROOT_STEP_COST
    }

    /// Core seconds of `particle_steps` of a run, a growth or not.
    pub fn core_s(&self, growth: bool, particle_steps: f64) -> f64 {
        let rate = if growth {
            self.growth_rate()
        } else {
            self.soil_rate
        };
        particle_steps / rate
    }
}

/// Stores the dense-deck figures for this host (one thread alone; per core with `cores` busy);
/// returns the file written.
pub fn store(dense_particle_steps_per_s: f64, loaded: Option<(f64, usize)>) -> Result<PathBuf> {
    let p = path().ok_or_else(|| Error::Other("no HOME for the speed cache".into()))?;
    if let Some(dir) = p.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let s = Stored {
        dense_particle_steps_per_s,
        loaded_per_core_particle_steps_per_s: loaded.map(|l| l.0),
        cores: loaded.map(|l| l.1),
        host: host(),
        measured_unix_s: now_unix_s(),
        version: env!("CARGO_PKG_VERSION").into(),
    };
    let text = serde_json::to_string_pretty(&s).map_err(|e| Error::Other(e.to_string()))?;
    crate::storage::atomic::write_text(&p, &text)?;
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn growths_price_at_the_root_cost_the_rest_at_the_soil_rate() {
        let s = Speed {
            soil_rate: 1e7,
            source: String::new(),
        };
        // 1e9 particle-steps: 100 s of soil, 100 s × 1.29 of growth.
        assert!((s.core_s(false, 1e9) - 100.0).abs() < 1e-9);
        assert!((s.core_s(true, 1e9) - 129.0).abs() < 1e-9);
    }
}
