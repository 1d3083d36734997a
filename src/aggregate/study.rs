//! The work-precision study's files: written by `rootdem study` (HDF5, CSV, the work-precision
//! figure; the runs themselves are [`crate::scenes::study`]) and read back by the aggregate,
//! which shows the discretisation error beside the statistical intervals when DIR/study.h5
//! exists.

use super::figures::{DrawResult, Figure, color, log_range, save_png_svg};
use super::*;
use crate::scenes::study::{Study, StudyRun};
use crate::storage::h5util::{attr_f64, attr_str, dataset, dataset_f64};
use crate::storage::h5util::{read_attr_f64, read_attr_str};
use crate::storage::soil_file::write_header;
use std::fmt::Write;
use std::path::PathBuf;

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

/// Stem (without extension) of the study figure beside `out`: OUT_work_precision.
pub fn figure_stem(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "study".into());
    out.with_file_name(format!("{stem}_work_precision"))
}

/// One panel of the study figure: an error of each run against its wall time.
struct Panel {
    title: &'static str,
    error: fn(&StudyRun) -> Option<f64>,
    wall: fn(&StudyRun) -> Option<f64>,
    /// A horizontal reference line (value, label).
    line: Option<(f64, String)>,
}

struct StudyFigure<'a> {
    study: &'a Study,
    panels: Vec<Panel>,
}

impl Figure for StudyFigure<'_> {
    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        use plotters::prelude::*;
        root.fill(&WHITE)?;
        let (top, body) = root.split_vertically(40);
        top.draw(&Text::new(
            "Work-precision study: error against wall time (one curve per loosened setting; error 0 drawn at the floor)",
            (10, 12),
            ("sans-serif", 16),
        ))?;
        let areas = body.split_evenly((2, 2));
        let runs = &self.study.runs;
        let mut settings: Vec<&str> = Vec::new();
        for r in runs.iter().skip(1) {
            if r.setting != "defaults" && !settings.contains(&r.setting.as_str()) {
                settings.push(&r.setting);
            }
        }
        for (area, p) in areas.iter().zip(&self.panels) {
            let pts: Vec<(f64, f64, &StudyRun)> = runs
                .iter()
                .filter_map(|r| Some(((p.wall)(r)?, (p.error)(r)?, r)))
                .filter(|(w, e, _)| w.is_finite() && e.is_finite())
                .collect();
            let Some((x0, x1)) = log_range(pts.iter().map(|q| q.0)) else {
                continue;
            };
            let positive = pts.iter().map(|q| q.1).chain(p.line.as_ref().map(|l| l.0));
            let Some((y0, y1)) = log_range(positive) else {
                area.draw(&Text::new(
                    format!("{}: every error is 0 (or not finite)", p.title),
                    (20, 40),
                    ("sans-serif", 14),
                ))?;
                continue;
            };
            let floor = y0 * 1.2;
            let mut ch = ChartBuilder::on(area)
                .caption(p.title, ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(65)
                .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
            ch.configure_mesh()
                .x_desc("wall time (s)")
                .x_labels(6)
                .y_labels(6)
                .x_label_formatter(&|x| format!("{x:.3}"))
                .y_label_formatter(&|y| format!("{y:.0e}"))
                .light_line_style(RGBColor(238, 238, 238))
                .label_style(("sans-serif", 12))
                .draw()?;
            let reference = pts.iter().find(|q| q.2.setting == "reference");
            for (i, name) in settings.iter().enumerate() {
                let col = color(i);
                let mut curve: Vec<(f64, f64)> =
                    reference.iter().map(|q| (q.0, q.1.max(floor))).collect();
                let mut rows: Vec<&(f64, f64, &StudyRun)> =
                    pts.iter().filter(|q| q.2.setting == *name).collect();
                if rows.is_empty() {
                    continue;
                }
                curve.extend(rows.iter().map(|q| (q.0, q.1.max(floor))));
                // From the slowest (the reference) to the fastest run.
                curve.sort_by(|a, b| b.0.total_cmp(&a.0));
                rows.sort_by(|a, b| b.0.total_cmp(&a.0));
                ch.draw_series(LineSeries::new(curve.clone(), col.stroke_width(2)))?
                    .label(*name)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col));
                ch.draw_series(curve.iter().map(|&q| Circle::new(q, 4, col.filled())))?;
                ch.draw_series(rows.iter().map(|q| {
                    Text::new(
                        format!("{}", q.2.value),
                        (q.0, q.1.max(floor)),
                        ("sans-serif", 11),
                    )
                }))?;
            }
            if let Some(d) = pts.iter().find(|q| q.2.setting == "defaults") {
                ch.draw_series(std::iter::once(TriangleMarker::new(
                    (d.0, d.1.max(floor)),
                    9,
                    BLACK.filled(),
                )))?
                .label("defaults")
                .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, BLACK.filled()));
            }
            if let Some((v, label)) = &p.line {
                ch.draw_series(LineSeries::new(
                    vec![(x0, *v), (x1, *v)],
                    RGBColor(120, 120, 120).stroke_width(1),
                ))?
                .label(label.clone())
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(120, 120, 120))
                });
            }
            ch.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()?;
        }
        root.present()?;
        Ok(())
    }
}

/// Writes OUT_work_precision.png and .svg beside `out`; returns the stem path.
pub fn write_figure(out: &Path, s: &Study) -> Result<PathBuf> {
    let stem = figure_stem(out);
    let dir = match stem.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = stem
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let href = s.reference().h;
    let h_line = href
        .filter(|h| h.h_stderr_n.is_finite() && h.h_n != 0.0)
        .map(|h| {
            (
                (h.h_stderr_n / h.h_n).abs(),
                "SE(H_ref)/H_ref (batch means)".to_string(),
            )
        });
    let mut panels = vec![
        Panel {
            title: "tip deviation / <d> (growth)",
            error: |r| Some(r.tip_deviation_d),
            wall: |r| Some(r.wall_time_s),
            line: None,
        },
        Panel {
            title: "|ΔS| (rad) (growth)",
            error: |r| Some(r.abs_delta_s_rad),
            wall: |r| Some(r.wall_time_s),
            line: None,
        },
    ];
    if href.is_some() {
        // |ΔH| relative to H_ref (the runs' copy below is scaled).
        panels.push(Panel {
            title: "|ΔH| / H_ref (penetration test)",
            error: |r| r.h.map(|h| h.abs_delta_h_n),
            wall: |r| r.h.map(|h| h.wall_time_s),
            line: h_line,
        });
    }
    panels.push(Panel {
        title: "max grain-root overlap / R_r (growth)",
        error: |r| Some(r.max_root_overlap_r),
        wall: |r| Some(r.wall_time_s),
        line: None,
    });
    let rel = relative_h(s);
    let fig = StudyFigure {
        study: &rel,
        panels,
    };
    save_png_svg(&dir, &name, (1200, 900), &fig)?;
    Ok(stem)
}

/// A copy of the study with abs_delta_h_n divided by H_ref (for the relative-H panel).
fn relative_h(s: &Study) -> Study {
    let mut c = s.clone();
    let h0 = s.reference().h.map(|h| h.h_n.abs()).unwrap_or(1.0);
    for r in c.runs.iter_mut() {
        if let Some(h) = r.h.as_mut() {
            h.abs_delta_h_n /= h0;
        }
    }
    c
}

const HEADER: &str = "setting,value,wall_time_s,steps,dt_s,inertia_scale,shape_parameter_rad,tip_deviation_d,abs_delta_s_rad,max_root_overlap_r,max_grain_overlap_r,energy_relative_error,h_n,h_stderr_n,abs_delta_h_n,h_wall_time_s,h_steps,h_dt_s";

/// OUT.csv: one row per run (H columns `nan` where no penetration test applies).
pub fn write_csv(path: &Path, s: &Study) -> Result<()> {
    let mut f = format!("{HEADER}\n");
    for r in &s.runs {
        let h = r.h.unwrap_or(crate::scenes::study::HRun {
            h_n: f64::NAN,
            h_stderr_n: f64::NAN,
            abs_delta_h_n: f64::NAN,
            wall_time_s: f64::NAN,
            steps: 0,
            dt_s: f64::NAN,
        });
        let _ = writeln!(
            f,
            "{},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{:e}",
            r.setting,
            r.value,
            r.wall_time_s,
            r.steps,
            r.dt_s,
            r.inertia_scale,
            r.shape_parameter_rad,
            r.tip_deviation_d,
            r.abs_delta_s_rad,
            r.max_root_overlap_r,
            r.max_grain_overlap_r,
            r.energy_relative_error,
            h.h_n,
            h.h_stderr_n,
            h.abs_delta_h_n,
            h.wall_time_s,
            h.steps,
            h.dt_s
        );
    }
    crate::storage::atomic::write_text(path, &f)
}

/// OUT.h5 (layout in data_schema.md, "Study files").
pub fn write_study(path: &Path, s: &Study) -> Result<()> {
    crate::storage::atomic::write_hdf5_atomically(path, |f| {
        write_header(f, "study")?;
        attr_str(f, "source", "rootdem study")?;
        attr_str(
            f,
            "study_config_toml",
            &toml::to_string(&s.config).map_err(|e| crate::Error::Other(e.to_string()))?,
        )?;
        let g = f.create_group("runs")?;
        let names: Vec<&str> = s.runs.iter().map(|r| r.setting.as_str()).collect();
        attr_str(&g, "setting", &names.join(","))?;
        let col = |f: &dyn Fn(&crate::scenes::study::StudyRun) -> f64| -> Vec<f64> {
            s.runs.iter().map(f).collect()
        };
        let cols: [(&str, Vec<f64>, &str, &str); 11] = [
            (
                "value",
                col(&|r| r.value),
                "1",
                "value of the varied setting (0 for reference and defaults)",
            ),
            (
                "wall_time",
                col(&|r| r.wall_time_s),
                "s",
                "wall time of the growth run (one thread)",
            ),
            ("dt", col(&|r| r.dt_s), "s", "time step"),
            ("inertia_scale", col(&|r| r.inertia_scale), "1", "λ used"),
            (
                "shape_parameter",
                col(&|r| r.shape_parameter_rad),
                "rad",
                "S of the grown root",
            ),
            (
                "tip_deviation",
                col(&|r| r.tip_deviation_d),
                "<d>",
                "max |tip − tip_ref| at equal grown length, in units of <d> (number mean)",
            ),
            (
                "abs_delta_s",
                col(&|r| r.abs_delta_s_rad),
                "rad",
                "|S − S_ref|",
            ),
            (
                "max_root_overlap",
                col(&|r| r.max_root_overlap_r),
                "R_r",
                "largest grain-root overlap seen / R_r",
            ),
            (
                "max_grain_overlap",
                col(&|r| r.max_grain_overlap_r),
                "R_min",
                "largest grain-grain or grain-wall overlap seen / smallest grain radius",
            ),
            (
                "energy_relative_error",
                col(&|r| r.energy_relative_error),
                "1",
                "largest relative energy balance error of the run",
            ),
            ("steps", col(&|r| r.steps as f64), "1", "time steps taken"),
        ];
        for (name, data, units, what) in &cols {
            dataset_f64(&g, name, data, units, what)?;
        }
        let hcol = |f: &dyn Fn(&crate::scenes::study::HRun) -> f64| -> Vec<f64> {
            s.runs
                .iter()
                .map(|r| r.h.as_ref().map(f).unwrap_or(f64::NAN))
                .collect()
        };
        let hcols: [(&str, Vec<f64>, &str, &str); 6] = [
            (
                "penetration_resistance",
                hcol(&|h| h.h_n),
                "N",
                "H of the row's penetration test on the study packing (NaN: not applicable, inertia_factor rows, or measure_h = false)",
            ),
            (
                "penetration_resistance_stderr",
                hcol(&|h| h.h_stderr_n),
                "N",
                "batch-means standard error of that H",
            ),
            (
                "abs_delta_h",
                hcol(&|h| h.abs_delta_h_n),
                "N",
                "|H − H_ref|",
            ),
            (
                "h_wall_time",
                hcol(&|h| h.wall_time_s),
                "s",
                "wall time of the penetration test (one thread)",
            ),
            (
                "h_steps",
                hcol(&|h| h.steps as f64),
                "1",
                "time steps of the penetration test",
            ),
            (
                "h_dt",
                hcol(&|h| h.dt_s),
                "s",
                "time step of the penetration test",
            ),
        ];
        for (name, data, units, what) in &hcols {
            dataset_f64(&g, name, data, units, what)?;
        }
        let idx: Vec<u64> = (0..s.runs.len() as u64).collect();
        dataset(
            &g,
            "row",
            &[idx.len()],
            &idx,
            "1",
            "row k has setting name k of the attribute 'setting'",
        )?;
        let res = f.create_group("results")?;
        attr_f64(&res, "mean_diameter_m", s.mean_diameter_m)?;
        attr_f64(&res, "automatic_inertia_scale", s.automatic_inertia_scale)?;
        let r0 = &s.runs[0];
        attr_f64(&res, "s_reference_rad", r0.shape_parameter_rad)?;
        if let Some(d) = s.runs.iter().find(|r| r.setting == "defaults") {
            attr_f64(&res, "s_discretisation_error_rad", d.abs_delta_s_rad)?;
            attr_f64(&res, "tip_discretisation_error_d", d.tip_deviation_d)?;
            attr_f64(&res, "defaults_wall_time_s", d.wall_time_s)?;
            attr_f64(&res, "reference_wall_time_s", r0.wall_time_s)?;
        }
        attr_f64(&res, "depth_over_dmax", s.depth_over_dmax)?;
        let nan = f64::NAN;
        let h0 = r0.h;
        let hd = s.defaults().and_then(|d| d.h);
        attr_f64(&res, "h_reference_n", h0.map(|h| h.h_n).unwrap_or(nan))?;
        attr_str(&res, "unstable_settings", &s.unstable.join("; "))?;
        attr_f64(
            &res,
            "h_reference_stderr_n",
            h0.map(|h| h.h_stderr_n).unwrap_or(nan),
        )?;
        attr_f64(
            &res,
            "h_discretisation_error_n",
            hd.map(|h| h.abs_delta_h_n).unwrap_or(nan),
        )?;
        attr_f64(
            &res,
            "h_relative_discretisation_error",
            match (h0, hd) {
                (Some(a), Some(b)) => b.abs_delta_h_n / a.h_n.abs(),
                _ => nan,
            },
        )?;
        attr_f64(
            &res,
            "h_reference_wall_time_s",
            h0.map(|h| h.wall_time_s).unwrap_or(nan),
        )?;
        attr_f64(
            &res,
            "h_defaults_wall_time_s",
            hd.map(|h| h.wall_time_s).unwrap_or(nan),
        )?;
        Ok(())
    })
}
