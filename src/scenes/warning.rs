//! Warnings a finished scene's results carry: typed, so the ensemble records them without
//! reading them back out of text.

/// Something a reader of a run's results must know, though the run finished.
#[derive(Clone, Debug, PartialEq)]
pub enum Warning {
    /// The growth's energy balance |E − E0 − W + D| is off by more than `limit` (relative to
    /// the energy exchanged) at some sample.
    EnergyBalance {
        /// Largest relative balance error over the samples.
        relative_error: f64,
        /// The limit it exceeds (`grow::ENERGY_WARNING_RELATIVE`).
        limit: f64,
        /// Balance error at the end, J.
        final_error_j: f64,
        /// Work done by growth, J.
        growth_work_j: f64,
        /// Energy dissipated, J.
        dissipated_j: f64,
        /// The run's time step, s.
        dt_s: f64,
    },
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Warning::EnergyBalance {
                relative_error,
                limit,
                final_error_j,
                growth_work_j,
                dissipated_j,
                dt_s,
            } => write!(
                f,
                "energy balance off by {:.1}% of the energy exchanged (limit {:.0}%): final error {:.3e} J, W_growth = {:.3e} J, D = {:.3e} J; lower dt_safety (dt = {:.3e} s)",
                100.0 * relative_error,
                100.0 * limit,
                final_error_j,
                growth_work_j,
                dissipated_j,
                dt_s
            ),
        }
    }
}
