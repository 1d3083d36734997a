//! `rootdem study [JOB.toml]`: runs the work-precision study ([`crate::scenes::study`]) and
//! writes its files with [`crate::aggregate::study`]:
//! OUT.h5 (layout in data_schema.md), OUT.csv and the figure OUT_work_precision.{png,svg}
//! (error against wall time, log-log, one curve per setting; plotters with the aggregate's
//! embedded font) beside it; `scripts/plot_study.py OUT.csv` draws the same from the CSV.

use crate::aggregate::study::{figure_stem, write_csv, write_figure, write_study};
use crate::error::Result;
use crate::scenes::scene_file::parse_toml;
use crate::scenes::study::{StudyConfig, run_study};
use clap::Args;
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
    let study = run_study(cfg, |line| println!("{line}"))?;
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
