//! The study figure OUT_work_precision.{png,svg}: each error against wall time, log-log, one
//! curve per loosened setting from the reference, the defaults as a triangle (plotters with the
//! aggregate's embedded font).

use super::{Study, StudyRun};
use crate::aggregate::figures::{DrawResult, Figure, color, log_range, save_png_svg};
use crate::error::Result;
use std::path::{Path, PathBuf};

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
