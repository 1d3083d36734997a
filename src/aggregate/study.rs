//! The discretisation error from a work-precision study (`rootdem study --out DIR/study.h5`),
//! shown in the aggregate beside the statistical intervals when DIR/study.h5 exists.

use super::*;
use crate::storage::h5util::{read_attr_f64, read_attr_str};

/// File name the aggregation looks for in the output folder.
pub const STUDY_FILE: &str = "study.h5";

/// How to get a study, for the report and aggregate.h5 when there is none.
pub const HOW_TO_GET: &str = "run `rootdem study --out DIR/study.h5` (optionally `rootdem study JOB.toml` with the growth case of the ensemble; a few minutes on one core), then `rootdem aggregate DIR` again";

/// The errors at the default settings against the study's tight reference (one packing).
#[derive(Clone, Debug, PartialEq)]
pub struct StudyErrors {
    /// The file they come from.
    pub path: String,
    pub s_reference_rad: f64,
    /// |S_defaults − S_ref|, rad.
    pub s_error_rad: f64,
    pub tip_error_d: f64,
    /// H_ref and its batch-means standard error, N (NaN when the study did not measure H).
    pub h_reference_n: f64,
    pub h_reference_stderr_n: f64,
    /// |H_defaults − H_ref|, N.
    pub h_error_n: f64,
    /// |H_defaults − H_ref| / H_ref.
    pub h_relative_error: f64,
}

fn attr_or_nan(g: &hdf5::Group, name: &str) -> f64 {
    read_attr_f64(g, name).unwrap_or(f64::NAN)
}

/// Reads DIR/study.h5: Ok(None) when there is none, an error when it is there but unreadable.
pub fn read_study(dir: &Path) -> Result<Option<StudyErrors>> {
    let path = dir.join(STUDY_FILE);
    if !path.exists() {
        return Ok(None);
    }
    let f = crate::storage::soil_file::open_checked(&path, &["study"])?;
    let res = f.group("results")?;
    // Files from before the penetration part stored a string here.
    let h_err = if read_attr_str(&res, "h_discretisation_error_n").is_ok() {
        f64::NAN
    } else {
        attr_or_nan(&res, "h_discretisation_error_n")
    };
    let h_ref = attr_or_nan(&res, "h_reference_n");
    let rel = match read_attr_f64(&res, "h_relative_discretisation_error") {
        Ok(v) => v,
        Err(_) => h_err / h_ref.abs(),
    };
    Ok(Some(StudyErrors {
        path: path.display().to_string(),
        s_reference_rad: attr_or_nan(&res, "s_reference_rad"),
        s_error_rad: read_attr_f64(&res, "s_discretisation_error_rad")?,
        tip_error_d: attr_or_nan(&res, "tip_discretisation_error_d"),
        h_reference_n: h_ref,
        h_reference_stderr_n: attr_or_nan(&res, "h_reference_stderr_n"),
        h_error_n: h_err,
        h_relative_error: rel,
    }))
}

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
/// standard error of the single tests, and the number of tests.
#[derive(Clone, Debug, PartialEq)]
pub struct HGroup {
    pub beta: f64,
    pub protocol: String,
    pub n: usize,
    pub h_mean_n: f64,
    pub h_seed_stderr_n: f64,
    pub h_batch_stderr_n: f64,
}

/// The penetration tests grouped by (β, protocol).
pub fn h_groups(c: &Collected) -> Vec<HGroup> {
    let mut out = Vec::new();
    for &beta in &c.betas {
        for protocol in &c.protocols {
            let hs: Vec<f64> = c
                .penetrations
                .iter()
                .filter(|p| p.beta == beta && &p.protocol == protocol && p.h_n.is_finite())
                .map(|p| p.h_n)
                .collect();
            if hs.is_empty() {
                continue;
            }
            let (m, se) = mean_std_err(&hs);
            out.push(HGroup {
                beta,
                protocol: protocol.clone(),
                n: hs.len(),
                h_mean_n: m,
                h_seed_stderr_n: se,
                h_batch_stderr_n: nan_mean(
                    c.penetrations
                        .iter()
                        .filter(|p| p.beta == beta && &p.protocol == protocol)
                        .map(|p| p.h_stderr_n),
                ),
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
