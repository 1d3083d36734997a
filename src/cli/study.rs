//! `rootdem study [JOB.toml]`: the work-precision study (see [`crate::scenes::study`]). Writes
//! OUT.h5 (layout in data_schema.md), OUT.csv and the figure OUT_work_precision.{png,svg}
//! (error against wall time, log-log, one curve per setting; plotters with the aggregate's
//! embedded font) beside it; `scripts/plot_study.py OUT.csv` draws the same from the CSV.

use crate::aggregate::figures::{DrawResult, Figure, color, log_range, save_png_svg};
use crate::error::Result;
use crate::scenes::scene_file::parse_toml;
use crate::scenes::study::{
    CELL_SEEDS, SeedStudy, Study, StudyConfig, StudyRun, run_study, run_study_over_seeds,
};
use crate::storage::h5util::{attr_f64, attr_str, dataset, dataset_f64};
use crate::storage::soil_file::write_header;
use clap::Args;
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct StudyArgs {
    /// Study settings (TOML: the fields of StudyConfig); default: the built-in small study.
    pub job: Option<PathBuf>,
    /// Output HDF5 file (a CSV with the same stem is written beside it).
    #[arg(long, default_value = "study.h5")]
    pub out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
}

pub fn run(a: StudyArgs) -> Result<()> {
    let cfg: StudyConfig = match &a.job {
        Some(p) => parse_toml(p)?,
        None => StudyConfig::default(),
    };
    let csv = a.out.with_extension("csv");
    let fig = figure_stem(&a.out);
    let inputs: Vec<&Path> = a.job.iter().map(|p| p.as_path()).collect();
    if csv == a.out {
        return Err(crate::Error::input(
            "--out",
            a.out.display(),
            "must not end in .csv (the CSV table is written beside it with that extension)",
        ));
    }
    for out in [
        a.out.clone(),
        csv.clone(),
        PathBuf::from(format!("{}.png", fig.display())),
        PathBuf::from(format!("{}.svg", fig.display())),
    ] {
        crate::storage::outputs::check_output_file("--out", &out, &inputs, a.force)?;
    }
    let seeds_csv = a.out.with_extension("seeds.csv");
    if !cfg.seeds.is_empty() {
        crate::storage::outputs::check_output_file("--out", &seeds_csv, &inputs, a.force)?;
    }
    let study = if cfg.seeds.is_empty() {
        run_study(cfg, |line| println!("{line}"))?
    } else {
        let over = run_study_over_seeds(cfg, |line| println!("{line}"))?;
        let text = seeds_table(&over);
        print!("{text}");
        crate::storage::atomic::write_text(&seeds_csv, &text)?;
        println!(
            "{} written (per setting over seeds); {} and the figure are the first seed's study",
            seeds_csv.display(),
            a.out.display()
        );
        over.studies.into_iter().next().expect("≥ 2 seeds")
    };
    write_study(&a.out, &study)?;
    write_csv(&csv, &study)?;
    let fig = write_figure(&a.out, &study)?;
    if let Some(d) = study.defaults() {
        println!(
            "defaults vs reference: |ΔS| = {:.3e} rad (S_ref = {:.4} rad), tip deviation {:.3e} ⟨d⟩",
            d.abs_delta_s_rad, study.runs[0].shape_parameter_rad, d.tip_deviation_d
        );
        if let (Some(h), Some(r)) = (d.h, study.reference().h) {
            println!(
                "defaults vs reference: |ΔH| = {:.3e} N (H_ref = {:.4e} ± {:.1e} N batch-means standard error)",
                h.abs_delta_h_n, r.h_n, r.h_stderr_n
            );
        }
    }
    println!(
        "study {}, {} and {}.{{png,svg}} written; also: python3 scripts/plot_study.py {}",
        a.out.display(),
        csv.display(),
        fig.display(),
        csv.display()
    );
    Ok(())
}

/// The per-setting table over seeds (CSV): mean |ΔS| ± standard error against the 10-seed
/// cell's statistical error, mean |ΔH|, mean wall time, and whether the setting passes
/// (|ΔS| ≤ half the cell's standard error).
pub fn seeds_table(s: &SeedStudy) -> String {
    let mut t = format!(
        "# seeds {:?}; statistical error of a {CELL_SEEDS}-seed cell (sd over seeds of the reference / sqrt({CELL_SEEDS})): S {:.4e} rad, H {:.4e} N\n\
         setting,value,seeds,abs_delta_s_mean_rad,abs_delta_s_stderr_rad,abs_delta_h_mean_n,wall_time_mean_s,passes_half_cell_stderr\n",
        s.seeds, s.s_cell_stderr_rad, s.h_cell_stderr_n
    );
    for r in &s.settings {
        let _ = writeln!(
            t,
            "{},{},{},{:.6e},{:.6e},{:.6e},{:.3},{}",
            r.setting,
            r.value,
            r.seeds,
            r.abs_delta_s_mean_rad,
            r.abs_delta_s_stderr_rad,
            r.abs_delta_h_mean_n,
            r.wall_time_mean_s,
            r.acceptable(s.s_cell_stderr_rad)
        );
    }
    t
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
