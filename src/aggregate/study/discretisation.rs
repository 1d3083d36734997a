//! The study's errors beside the ensemble's statistical ones: what the aggregation knows of the
//! discretisation error (from DIR/study.h5), the H groups it is compared with, and which error
//! dominates.

use super::files::{StudyErrors, read_study};
use crate::aggregate::{Collected, PenetrationRun, nan_mean};
use crate::analysis::stats::mean_std_err;
use std::path::Path;

/// Which error dominates: "discretisation" when it exceeds the statistical one, "statistical"
/// otherwise, "—" when either is unknown.
pub fn dominant(discretisation: f64, statistical: f64) -> &'static str {
    if !(discretisation.is_finite() && statistical.is_finite()) {
        "—"
    } else if discretisation > statistical {
        "discretisation"
    } else {
        "statistical"
    }
}

/// H of one (β, protocol) over its seeds: mean, standard error over seeds, mean batch-means
/// standard error of the single tests, and the number of tests; the same of the cap force
/// over the window (NaN, 0 tests, in files without a cap profile).
#[derive(Clone, Debug, PartialEq)]
pub struct HGroup {
    pub beta: f64,
    pub protocol: String,
    pub n: usize,
    pub h_mean_n: f64,
    pub h_seed_stderr_n: f64,
    pub h_batch_stderr_n: f64,
    pub cap_n: usize,
    pub h_cap_mean_n: f64,
    pub h_cap_seed_stderr_n: f64,
}

/// The penetration tests grouped by (β, protocol), the β in the order the tests come (a job
/// of penetration tests alone has its groups too).
pub fn h_groups(c: &Collected) -> Vec<HGroup> {
    let mut betas: Vec<f64> = Vec::new();
    for p in &c.penetrations {
        if !betas.contains(&p.beta) {
            betas.push(p.beta);
        }
    }
    let mut out = Vec::new();
    for &beta in &betas {
        for protocol in &c.protocols {
            let tests: Vec<_> = (c.penetrations.iter())
                .filter(|p| p.beta == beta && &p.protocol == protocol)
                .collect();
            let finite = |get: fn(&PenetrationRun) -> f64| -> Vec<f64> {
                tests
                    .iter()
                    .map(|p| get(p))
                    .filter(|x| x.is_finite())
                    .collect()
            };
            let (hs, caps) = (finite(|p| p.h_n), finite(|p| p.h_cap_n));
            if hs.is_empty() {
                continue;
            }
            let (m, se) = mean_std_err(&hs);
            let (cap_m, cap_se) = mean_std_err(&caps);
            out.push(HGroup {
                beta,
                protocol: protocol.clone(),
                n: hs.len(),
                h_mean_n: m,
                h_seed_stderr_n: se,
                h_batch_stderr_n: nan_mean(tests.iter().map(|p| p.h_stderr_n)),
                cap_n: caps.len(),
                h_cap_mean_n: cap_m,
                h_cap_seed_stderr_n: cap_se,
            });
        }
    }
    out
}

/// What the aggregation knows of the discretisation error.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Discretisation {
    /// No DIR/study.h5.
    #[default]
    Absent,
    Present(StudyErrors),
    /// DIR/study.h5 is there but could not be read (the message).
    Unreadable(String),
}

impl Discretisation {
    /// Reads DIR/study.h5 (never fails: an unreadable file is reported, not fatal).
    pub fn load(dir: &Path) -> Self {
        match read_study(dir) {
            Ok(None) => Discretisation::Absent,
            Ok(Some(e)) => Discretisation::Present(e),
            Err(e) => Discretisation::Unreadable(e.to_string()),
        }
    }

    pub fn errors(&self) -> Option<&StudyErrors> {
        match self {
            Discretisation::Present(e) => Some(e),
            _ => None,
        }
    }

    /// The discretisation error of S at the default settings, rad (NaN without a study).
    pub fn s_error_rad(&self) -> f64 {
        self.errors().map(|e| e.s_error_rad).unwrap_or(f64::NAN)
    }

    /// The relative discretisation error of H at the default settings (NaN without one).
    pub fn h_relative_error(&self) -> f64 {
        self.errors()
            .map(|e| e.h_relative_error)
            .unwrap_or(f64::NAN)
    }
}

/// Half-width of the `level` Student-t interval of a mean from `n` values with standard error
/// `se` (NaN for n < 2).
pub fn t_half_width(se: f64, n: usize, level: f64) -> f64 {
    if n < 2 || !se.is_finite() {
        return f64::NAN;
    }
    crate::analysis::fit::student_t_quantile(0.5 * (1.0 + level), (n - 1) as f64) * se
}
