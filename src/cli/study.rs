//! `rootdem study [JOB.toml]`: runs the work-precision study ([`crate::scenes::study`]) and
//! writes its files with [`crate::aggregate::study`]:
//! OUT.h5 (layout in data_schema.md), OUT.csv and the figure OUT_work_precision.{png,svg}
//! (error against wall time, log-log, one curve per setting; plotters with the aggregate's
//! embedded font) beside it; `scripts/plot_study.py OUT.csv` draws the same from the CSV.

use crate::aggregate::study::{figure_stem, write_csv, write_figure, write_study};
use crate::error::Result;
use crate::scenes::scene_file::parse_toml;
use crate::scenes::study::{CELL_SEEDS, SeedStudy, StudyConfig, run_study, run_study_over_seeds};
use clap::Args;
use std::fmt::Write as _;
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
         setting,value,seeds,abs_delta_s_mean_rad,abs_delta_s_stderr_rad,delta_s_mean_rad,delta_s_stderr_rad,abs_delta_h_mean_n,wall_time_mean_s,passes_half_cell_stderr,resolved_half_cell_stderr\n",
        s.seeds, s.s_cell_stderr_rad, s.h_cell_stderr_n
    );
    for r in &s.settings {
        let _ = writeln!(
            t,
            "{},{},{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.3},{},{}",
            r.setting,
            r.value,
            r.seeds,
            r.abs_delta_s_mean_rad,
            r.abs_delta_s_stderr_rad,
            r.delta_s_mean_rad,
            r.delta_s_stderr_rad,
            r.abs_delta_h_mean_n,
            r.wall_time_mean_s,
            r.acceptable(s.s_cell_stderr_rad),
            r.resolved(s.s_cell_stderr_rad)
        );
    }
    t
}
