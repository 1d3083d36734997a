//! Stability monitor: stops a run whose state leaves stated bounds, naming the cause, before any
//! of it is written.

use serde::{Deserialize, Serialize};

/// Bounds a healthy run stays inside.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Bounds {
    /// Largest allowed contact overlap as a fraction of the pair's smaller radius (a grain's
    /// own radius at a wall): the bound of the running check and of every loaded packing.
    pub max_overlap_fraction: f64,
    /// Largest allowed speed of any body, m/s.
    pub max_speed_m_s: f64,
    /// Steps between two checks.
    pub check_interval_steps: u64,
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            max_overlap_fraction: 0.2,
            max_speed_m_s: 20.0,
            check_interval_steps: 200,
        }
    }
}

impl Bounds {
    /// Rejects nonsense bounds.
    pub fn validate(&self) -> crate::Result<()> {
        crate::error::require_in(
            "monitor.max_overlap_fraction",
            self.max_overlap_fraction,
            1e-6,
            1.0,
        )?;
        crate::error::require_positive("monitor.max_speed_m_s", self.max_speed_m_s)?;
        if self.check_interval_steps == 0 {
            return Err(crate::Error::input(
                "monitor.check_interval_steps",
                0,
                "must be >= 1",
            ));
        }
        Ok(())
    }
}
