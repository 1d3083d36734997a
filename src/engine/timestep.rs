//! The stable time step.
//!
//! Velocity-Verlet on an oscillator of angular frequency ω with damping ratio ξ is stable for
//! dt < dt_crit = (2/ω)(sqrt(1+ξ²) − ξ). The stiffest grain modes are:
//! - normal:     ω_n = sqrt(k_n / m_eff),                     m_eff = m_min/2 (two lightest grains);
//! - tangential: ω_t = sqrt(k_t (1 + m r²/I) / m_eff)         (rolling couples rotation in);
//!
//! A grain pressed by several contacts at once sees a stiffer combined spring, so the *stable
//! bound* that user time steps are checked against is `STABLE_FRACTION` · dt_crit, and the default
//! step is `safety` · dt_crit (default 0.1, i.e. about t_c/16, close to the usual t_c/20).
//! Other parts (the root) report their own stiffest mode the same way; the smallest wins.

use super::monitor::Bounds;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Fraction of the single-oscillator limit a user time step may reach.
pub const STABLE_FRACTION: f64 = 0.5;
/// Default fraction of the single-oscillator limit.
pub const DEFAULT_SAFETY: f64 = 0.1;

/// One oscillator mode: what it is and its critical step.
#[derive(Clone, Debug)]
pub struct Mode {
    /// Human-readable name of the spring, its stiffness and its mass, for messages.
    pub what: String,
    /// Single-oscillator critical step (2/ω)(sqrt(1+ξ²) − ξ), s.
    pub dt_crit_s: f64,
    /// The config field that sets the spring and its value, where one does (for messages).
    pub field: Option<(&'static str, f64)>,
}

impl Mode {
    /// A mode of stiffness `k` (N/m or N m/rad) on inertia `m` (kg or kg m²) with damping ratio ξ.
    pub fn new(what: impl Into<String>, k: f64, m: f64, xi: f64) -> Self {
        let omega = (k / m).sqrt();
        let xi = xi.clamp(0.0, 1.0);
        Mode {
            what: what.into(),
            dt_crit_s: 2.0 / omega * ((1.0 + xi * xi).sqrt() - xi),
            field: None,
        }
    }

    /// The same mode, naming the config field that sets its spring.
    pub fn set_by(self, field: &'static str, value: f64) -> Self {
        Mode {
            field: Some((field, value)),
            ..self
        }
    }
}

/// Most time steps one run may take. 1e9 steps are about an hour per 100 grains on one core
/// (at 3e7 particle-steps/s), 100 times the steps of a default deposit; a run asking for more
/// is a unit slip (`kn_n_per_m = 1e300`, `dt_s = 1e-300`) that would run for years at 0.0 %.
pub const MAX_STEPS: f64 = 1e9;

/// The stiffest of a set of modes (smallest critical step).
pub fn stiffest(modes: &[Mode]) -> Option<&Mode> {
    modes
        .iter()
        .min_by(|a, b| a.dt_crit_s.total_cmp(&b.dt_crit_s))
}

/// Chooses the time step: the user's if given (refused above the stable bound), else
/// `safety` × the stiffest mode's critical step.
pub fn choose_dt(modes: &[Mode], user_dt_s: Option<f64>, safety: f64) -> Result<f64> {
    let Some(mode) = stiffest(modes) else {
        return Ok(user_dt_s.unwrap_or(1e-5));
    };
    let bound = STABLE_FRACTION * mode.dt_crit_s;
    match user_dt_s {
        Some(dt) => {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(Error::input("dt_s", dt, "must be a finite number > 0 (s)"));
            }
            if dt > bound {
                return Err(Error::input(
                    "dt_s",
                    dt,
                    format!(
                        "exceeds the stable bound {bound:.3e} s = {STABLE_FRACTION} × (2/ω)(√(1+ξ²)−ξ) of the stiffest spring, {}",
                        mode.what
                    ),
                ));
            }
            Ok(dt)
        }
        None => {
            if !(safety > 0.0 && safety <= STABLE_FRACTION) {
                return Err(Error::input(
                    "dt_safety",
                    safety,
                    format!("must be in (0, {STABLE_FRACTION}]"),
                ));
            }
            Ok(safety * mode.dt_crit_s)
        }
    }
}

/// How a scene steps: its time step and stability monitor. Every scene config embeds one
/// (`#[serde(flatten)]`), so the keys `dt_s`, `dt_safety` and `[monitor]` sit in the scene's own
/// table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Stepping {
    /// User time step, s; default `dt_safety` × the stiffest mode's critical step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt_s: Option<f64>,
    /// Fraction of the stiffest mode's critical step taken when `dt_s` is not set.
    pub dt_safety: f64,
    /// Bounds the run must stay inside, and how often they are checked.
    pub monitor: Bounds,
}

impl Default for Stepping {
    fn default() -> Self {
        Stepping {
            dt_s: None,
            dt_safety: DEFAULT_SAFETY,
            monitor: Bounds::default(),
        }
    }
}

impl Stepping {
    /// A scene's `Stepping` read from its table (`#[serde(flatten, deserialize_with)]`) with
    /// `default_safety` where the table is silent on `dt_safety`: for a scene whose measured
    /// time-step error sets a default other than [`DEFAULT_SAFETY`] (the growth run's).
    pub fn deserialize_with_safety<'de, D>(
        d: D,
        default_safety: f64,
    ) -> std::result::Result<Self, D::Error>
    where
        D: serde::Deserializer<'de>,
    {
        // Stepping's keys once more, with dt_safety optional: a `#[serde(flatten)] Stepping`
        // inside this (itself flattened into a deny_unknown_fields table) is not supported by
        // serde (it rejects `dt_safety` as unknown), so a key added to Stepping is added here.
        #[derive(Deserialize)]
        struct Keys {
            #[serde(default)]
            dt_s: Option<f64>,
            #[serde(default)]
            dt_safety: Option<f64>,
            #[serde(default)]
            monitor: Bounds,
        }
        let k = Keys::deserialize(d)?;
        Ok(Stepping {
            dt_s: k.dt_s,
            dt_safety: k.dt_safety.unwrap_or(default_safety),
            monitor: k.monitor,
        })
    }

    /// The default stepping with `dt_safety` in place of [`DEFAULT_SAFETY`].
    pub fn with_safety(dt_safety: f64) -> Self {
        Stepping {
            dt_safety,
            ..Stepping::default()
        }
    }

    /// Checks what can be checked without the scene's springs: a user `dt_s` finite and > 0,
    /// `dt_safety` in (0, STABLE_FRACTION], the monitor bounds.
    pub fn validate(&self) -> Result<()> {
        if let Some(dt) = self.dt_s
            && !(dt.is_finite() && dt > 0.0)
        {
            return Err(Error::input("dt_s", dt, "must be a finite number > 0 (s)"));
        }
        if !(self.dt_safety > 0.0 && self.dt_safety <= STABLE_FRACTION) {
            return Err(Error::input(
                "dt_safety",
                self.dt_safety,
                format!("must be in (0, {STABLE_FRACTION}]"),
            ));
        }
        self.monitor.validate()
    }

    /// The time step for these modes ([`choose_dt`]).
    pub fn dt(&self, modes: &[Mode]) -> Result<f64> {
        choose_dt(modes, self.dt_s, self.dt_safety)
    }

    /// Refuses a run of `duration_s` (`duration` says what sets it) at the step `dt` chosen for
    /// `modes` when it would take more than [`MAX_STEPS`] steps, naming the field that set dt:
    /// `dt_s`, else the stiffest spring's field.
    pub fn check_steps(
        &self,
        modes: &[Mode],
        dt: f64,
        duration_s: f64,
        duration: &str,
    ) -> Result<()> {
        let steps = duration_s / dt;
        if steps <= MAX_STEPS {
            return Ok(());
        }
        let mode = stiffest(modes);
        let (field, value) = match (self.dt_s, mode.and_then(|m| m.field)) {
            (Some(dt), _) => ("dt_s", dt),
            (None, Some(f)) => f,
            (None, None) => ("dt_safety", self.dt_safety),
        };
        let spring = mode.map(|m| format!(" (stiffest spring: {})", m.what));
        Err(Error::input(
            field,
            format!("{value:e}"),
            format!(
                "gives dt = {dt:.3e} s{}, so {duration} = {duration_s:.3e} s takes {steps:.3e} steps: must be <= {MAX_STEPS:e} steps per run",
                spring.unwrap_or_default()
            ),
        ))
    }
}
