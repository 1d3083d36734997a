//! The study's files, each written from one column table: OUT.h5 (layout in data_schema.md,
//! "Study files"), OUT.csv (the same runs table), OUT.seeds.csv (the settings judged over
//! seeds), and the reader the aggregation uses for DIR/study.h5.

use super::figure::{figure_stem, write_figure};
use super::over_seeds::run_study_over_seeds;
use super::run::run_study;
use super::{HRun, SeedStudy, SettingOverSeeds, Study, StudyConfig, StudyRun};
use crate::error::{Error, Result};
use crate::storage::h5util::{attr_f64, attr_str, dataset, read_attr_f64, read_attr_str};
use crate::storage::outputs::check_output_file;
use crate::storage::soil_file::write_header;
use crate::storage::table::{Column, csv_text, write_columns};
use std::path::{Path, PathBuf};

/// File name the aggregation looks for in the output folder.
pub const STUDY_FILE: &str = "study.h5";

/// How to get a study, for the report and aggregate.h5 when there is none.
pub const HOW_TO_GET: &str = "run `rootdem study --out DIR/study.h5` (optionally `rootdem study JOB.toml` with the growth case of the ensemble; a few minutes on one core), then `rootdem aggregate DIR` again";

/// Where a runs-table column reads its value.
#[derive(Clone, Copy)]
enum Get {
    /// From the growth run.
    Run(fn(&StudyRun) -> f64),
    /// From the row's penetration test (NaN without one, in OUT.h5 and OUT.csv alike).
    H(fn(&HRun) -> f64),
}

/// One column of the runs table (`/runs` of OUT.h5 and OUT.csv).
struct RunColumn {
    h5: &'static str,
    csv: &'static str,
    unit: &'static str,
    what: &'static str,
    get: Get,
    /// The CSV writes it as `1.5e-3` rather than `0.0015`.
    exp: bool,
}

const fn col(
    h5: &'static str,
    csv: &'static str,
    unit: &'static str,
    what: &'static str,
    get: Get,
    exp: bool,
) -> RunColumn {
    RunColumn {
        h5,
        csv,
        unit,
        what,
        get,
        exp,
    }
}

/// The runs table, in CSV order (the setting name comes first in the CSV and is the `setting`
/// attribute of `/runs` in OUT.h5).
#[rustfmt::skip]
const RUN_COLUMNS: [RunColumn; 17] = [
    col("value", "value", "1", "value of the varied setting (0 for reference and defaults)", Get::Run(|r| r.value), false),
    col("wall_time", "wall_time_s", "s", "wall time of the growth run (one thread)", Get::Run(|r| r.wall_time_s), false),
    col("steps", "steps", "1", "time steps taken", Get::Run(|r| r.steps as f64), false),
    col("dt", "dt_s", "s", "time step", Get::Run(|r| r.dt_s), true),
    col("inertia_scale", "inertia_scale", "1", "λ used", Get::Run(|r| r.inertia_scale), true),
    col("shape_parameter", "shape_parameter_rad", "rad", "S of the grown root", Get::Run(|r| r.shape_parameter_rad), true),
    col("tip_deviation", "tip_deviation_d", "<d>", "max |tip − tip_ref| at equal grown length, in units of <d> (number mean)", Get::Run(|r| r.tip_deviation_d), true),
    col("abs_delta_s", "abs_delta_s_rad", "rad", "|S − S_ref|", Get::Run(|r| r.abs_delta_s_rad), true),
    col("max_root_overlap", "max_root_overlap_r", "R_r", "largest grain-root overlap seen / R_r", Get::Run(|r| r.max_root_overlap_r), true),
    col("max_grain_overlap", "max_grain_overlap_r", "R_min", "largest grain-grain or grain-wall overlap seen / smallest grain radius", Get::Run(|r| r.max_grain_overlap_r), true),
    col("energy_relative_error", "energy_relative_error", "1", "largest relative energy balance error of the run", Get::Run(|r| r.energy_relative_error), true),
    col("penetration_resistance", "h_n", "N", "H of the row's penetration test on the study packing (NaN: not applicable, inertia_factor rows, or measure_h = false)", Get::H(|h| h.h_n), true),
    col("penetration_resistance_stderr", "h_stderr_n", "N", "batch-means standard error of that H", Get::H(|h| h.h_stderr_n), true),
    col("abs_delta_h", "abs_delta_h_n", "N", "|H − H_ref|", Get::H(|h| h.abs_delta_h_n), true),
    col("h_wall_time", "h_wall_time_s", "s", "wall time of the penetration test (one thread)", Get::H(|h| h.wall_time_s), false),
    col("h_steps", "h_steps", "1", "time steps of the penetration test", Get::H(|h| h.steps as f64), false),
    col("h_dt", "h_dt_s", "s", "time step of the penetration test", Get::H(|h| h.dt_s), true),
];

impl Get {
    /// The value of row `r`: NaN for a penetration column of a row without a penetration test.
    fn value(self, r: &StudyRun) -> f64 {
        match self {
            Get::Run(f) => f(r),
            Get::H(f) => r.h.as_ref().map(f).unwrap_or(f64::NAN),
        }
    }
}

impl RunColumn {
    /// The HDF5 column.
    fn h5_column(&self) -> Column<StudyRun> {
        let get = self.get;
        Column::f64(self.h5, self.unit, self.what, move |r: &StudyRun| {
            get.value(r)
        })
    }

    /// The CSV cell: the HDF5 value, written as text.
    fn csv_cell(&self, r: &StudyRun) -> String {
        let v = self.get.value(r);
        if self.exp {
            format!("{v:e}")
        } else {
            format!("{v}")
        }
    }
}

/// A `/results` attribute: its value, or None where it is not written (the defaults' errors of
/// a study without a defaults run).
type ResultAttr = (&'static str, fn(&Study) -> Option<f64>);

fn href(s: &Study, f: fn(&HRun) -> f64) -> Option<f64> {
    Some(s.reference().h.as_ref().map(f).unwrap_or(f64::NAN))
}

fn hdef(s: &Study, f: fn(&HRun) -> f64) -> Option<f64> {
    Some(
        s.defaults()
            .and_then(|d| d.h)
            .as_ref()
            .map(f)
            .unwrap_or(f64::NAN),
    )
}

/// |H_defaults − H_ref| / H_ref (NaN without both tests).
fn h_relative(s: &Study) -> Option<f64> {
    Some(match (s.reference().h, s.defaults().and_then(|d| d.h)) {
        (Some(a), Some(b)) => b.abs_delta_h_n / a.h_n.abs(),
        _ => f64::NAN,
    })
}

/// `/results` of OUT.h5 (units in the names; "d" = ⟨d⟩).
#[rustfmt::skip]
const RESULT_ATTRS: [ResultAttr; 14] = [
    ("mean_diameter_m", |s| Some(s.mean_diameter_m)),
    ("automatic_inertia_scale", |s| Some(s.automatic_inertia_scale)),
    ("s_reference_rad", |s| Some(s.reference().shape_parameter_rad)),
    ("s_discretisation_error_rad", |s| s.defaults().map(|d| d.abs_delta_s_rad)),
    ("tip_discretisation_error_d", |s| s.defaults().map(|d| d.tip_deviation_d)),
    ("defaults_wall_time_s", |s| s.defaults().map(|d| d.wall_time_s)),
    ("reference_wall_time_s", |s| s.defaults().map(|_| s.reference().wall_time_s)),
    ("depth_over_dmax", |s| Some(s.depth_over_dmax)),
    ("h_reference_n", |s| href(s, |h| h.h_n)),
    ("h_reference_stderr_n", |s| href(s, |h| h.h_stderr_n)),
    ("h_discretisation_error_n", |s| hdef(s, |h| h.abs_delta_h_n)),
    ("h_relative_discretisation_error", h_relative),
    ("h_reference_wall_time_s", |s| href(s, |h| h.wall_time_s)),
    ("h_defaults_wall_time_s", |s| hdef(s, |h| h.wall_time_s)),
];

/// OUT.h5 (layout in data_schema.md, "Study files").
pub fn write_study(path: &Path, s: &Study) -> Result<()> {
    crate::storage::atomic::write_hdf5_atomically(path, |f| {
        write_header(f, "study")?;
        attr_str(f, "source", "rootdem study")?;
        let toml = toml::to_string(&s.config).map_err(|e| Error::Other(e.to_string()))?;
        attr_str(f, "study_config_toml", &toml)?;
        let g = f.create_group("runs")?;
        let names: Vec<&str> = s.runs.iter().map(|r| r.setting.as_str()).collect();
        attr_str(&g, "setting", &names.join(","))?;
        let cols: Vec<Column<StudyRun>> = RUN_COLUMNS.iter().map(RunColumn::h5_column).collect();
        write_columns(&g, &s.runs, &cols)?;
        let idx: Vec<u64> = (0..s.runs.len() as u64).collect();
        let row = "row k has setting name k of the attribute 'setting'";
        dataset(&g, "row", &[idx.len()], &idx, "1", row)?;
        let res = f.create_group("results")?;
        for (name, get) in RESULT_ATTRS {
            if let Some(v) = get(s) {
                attr_f64(&res, name, v)?;
            }
        }
        attr_str(&res, "unstable_settings", &s.unstable.join("; "))?;
        Ok(())
    })
}

/// OUT.csv: one row per run (H columns `NaN` where no penetration test applies).
pub fn write_csv(path: &Path, s: &Study) -> Result<()> {
    let header = std::iter::once("setting").chain(RUN_COLUMNS.iter().map(|c| c.csv));
    let header: Vec<String> = header.map(String::from).collect();
    let rows = s.runs.iter().map(|r| {
        let cells = RUN_COLUMNS.iter().map(|c| c.csv_cell(r));
        std::iter::once(r.setting.clone()).chain(cells).collect()
    });
    let text = csv_text("study CSV", "", std::iter::once(header).chain(rows))?;
    crate::storage::atomic::write_text(path, &text)
}

/// A column of the per-setting table over seeds: header and cell (given the 10-seed cell's
/// standard error of S, rad).
type SeedColumn = (&'static str, fn(&SettingOverSeeds, f64) -> String);

#[rustfmt::skip]
const SEED_COLUMNS: [SeedColumn; 11] = [
    ("setting", |r, _| r.setting.clone()),
    ("value", |r, _| r.value.to_string()),
    ("seeds", |r, _| r.seeds.to_string()),
    ("abs_delta_s_mean_rad", |r, _| format!("{:.6e}", r.abs_delta_s_mean_rad)),
    ("abs_delta_s_stderr_rad", |r, _| format!("{:.6e}", r.abs_delta_s_stderr_rad)),
    ("delta_s_mean_rad", |r, _| format!("{:.6e}", r.delta_s_mean_rad)),
    ("delta_s_stderr_rad", |r, _| format!("{:.6e}", r.delta_s_stderr_rad)),
    ("abs_delta_h_mean_n", |r, _| format!("{:.6e}", r.abs_delta_h_mean_n)),
    ("wall_time_mean_s", |r, _| format!("{:.3}", r.wall_time_mean_s)),
    ("passes_half_cell_stderr", |r, se| r.acceptable(se).to_string()),
    ("resolved_half_cell_stderr", |r, se| r.resolved(se).to_string()),
];

/// The per-setting table over seeds (CSV after a `#` line with the seeds and the 10-seed cell's
/// statistical errors): mean |ΔS| ± standard error, the signed bias ± standard error, mean
/// |ΔH|, mean wall time, and whether the setting passes (|bias| ≤ half the cell's standard
/// error) or is resolved to do so.
pub fn seeds_table(s: &SeedStudy) -> Result<String> {
    let preamble = format!(
        "# seeds {:?}; statistical error of a {}-seed cell (sd over seeds of the reference / sqrt({})): S {:.4e} rad, H {:.4e} N\n",
        s.seeds,
        super::CELL_SEEDS,
        super::CELL_SEEDS,
        s.s_cell_stderr_rad,
        s.h_cell_stderr_n
    );
    let header = SEED_COLUMNS.iter().map(|c| c.0.to_string()).collect();
    let se = s.s_cell_stderr_rad;
    let rows = s
        .settings
        .iter()
        .map(|r| SEED_COLUMNS.iter().map(|c| c.1(r, se)).collect());
    csv_text(
        "study seeds CSV",
        &preamble,
        std::iter::once(header).chain(rows),
    )
}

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

/// The files of one `rootdem study --out OUT.h5`: OUT.h5, OUT.csv, OUT_work_precision.{png,svg}
/// and, for a study over seeds, OUT.seeds.csv.
#[derive(Clone, Debug)]
pub struct StudyOutputs {
    pub h5: PathBuf,
    pub csv: PathBuf,
    pub seeds_csv: PathBuf,
    /// OUT_work_precision (the figure's path without extension).
    pub figure_stem: PathBuf,
}

impl StudyOutputs {
    /// The paths beside `out`; refuses an `out` ending in .csv (the table takes that name).
    pub fn beside(out: &Path) -> Result<Self> {
        let csv = out.with_extension("csv");
        if csv == out {
            return Err(Error::input(
                "--out",
                out.display(),
                "must not end in .csv (the CSV table is written beside it with that extension)",
            ));
        }
        Ok(StudyOutputs {
            h5: out.to_path_buf(),
            csv,
            seeds_csv: out.with_extension("seeds.csv"),
            figure_stem: figure_stem(out),
        })
    }

    /// Refuses, before any work, a file to be written that exists (unless `force`), is an input
    /// or has no folder; `over_seeds`: the seeds table is written too.
    pub fn check(&self, inputs: &[&Path], over_seeds: bool, force: bool) -> Result<()> {
        let fig = |ext: &str| PathBuf::from(format!("{}.{ext}", self.figure_stem.display()));
        let mut files = vec![self.h5.clone(), self.csv.clone(), fig("png"), fig("svg")];
        if over_seeds {
            files.push(self.seeds_csv.clone());
        }
        files
            .iter()
            .try_for_each(|p| check_output_file("--out", p, inputs, force))
    }

    /// Writes OUT.h5, OUT.csv and the figure of `study`.
    pub fn write(&self, study: &Study) -> Result<()> {
        write_study(&self.h5, study)?;
        write_csv(&self.csv, study)?;
        write_figure(&self.h5, study)?;
        Ok(())
    }
}

/// What [`run_to_files`] made.
#[derive(Clone, Debug)]
pub struct StudyDone {
    /// The study in OUT.h5 (over seeds: the first seed's).
    pub study: Study,
    /// Over seeds: the per-setting table written to OUT.seeds.csv.
    pub seeds_table: Option<String>,
}

/// `rootdem study`: checks every output of `out` (before any run: refused if it exists unless
/// `force`, or is one of `inputs`), runs the study (on each of `config.seeds` when it lists
/// them) and writes the files. `log` receives a line per finished run.
pub fn run_to_files(
    config: StudyConfig,
    out: &StudyOutputs,
    inputs: &[&Path],
    force: bool,
    log: impl FnMut(&str),
) -> Result<StudyDone> {
    let over_seeds = !config.seeds.is_empty();
    out.check(inputs, over_seeds, force)?;
    let (study, seeds_table) = if over_seeds {
        let over = run_study_over_seeds(config, log)?;
        let text = seeds_table(&over)?;
        crate::storage::atomic::write_text(&out.seeds_csv, &text)?;
        let first = over.studies.into_iter().next();
        (
            first.ok_or(Error::Other("no study over seeds".into()))?,
            Some(text),
        )
    } else {
        (run_study(config, log)?, None)
    };
    out.write(&study)?;
    Ok(StudyDone { study, seeds_table })
}
