//! `rootdem study [JOB.toml]`: the work-precision study ([`crate::aggregate::study`]) and its
//! files OUT.h5, OUT.csv, OUT_work_precision.{png,svg} (and OUT.seeds.csv over seeds).

use crate::aggregate::study::{StudyConfig, StudyDone, StudyOutputs, run_to_files};
use crate::error::Result;
use crate::scenes::scene_file::parse_toml;
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct StudyArgs {
    /// Study settings (TOML: the fields of StudyConfig); default: the built-in small study.
    pub job: Option<PathBuf>,
    /// Output HDF5 file (a CSV with the same stem is written beside it); default
    /// out/study-JOB.h5, or out/study.h5 for the built-in study.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace existing output files.
    #[arg(long)]
    pub force: bool,
}

pub fn run(a: StudyArgs) -> Result<()> {
    let cfg: StudyConfig = match &a.job {
        Some(p) => parse_toml(p)?,
        None => StudyConfig::default(),
    };
    let inputs: Vec<&Path> = a.job.iter().map(|p| p.as_path()).collect();
    let h5 = crate::storage::outputs::output_file(
        a.out.as_deref(),
        "study",
        a.job.as_deref(),
        &inputs,
        a.force,
    )?;
    let out = StudyOutputs::beside(&h5)?;
    let done = run_to_files(cfg, &out, &inputs, a.force, |line| println!("{line}"))?;
    print_summary(&out, &done);
    Ok(())
}

fn print_summary(out: &StudyOutputs, done: &StudyDone) {
    if let Some(text) = &done.seeds_table {
        print!("{text}");
        println!(
            "{} written (per setting over seeds); {} and the figure are the first seed's study",
            out.seeds_csv.display(),
            out.h5.display()
        );
    }
    let study = &done.study;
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
        out.h5.display(),
        out.csv.display(),
        out.figure_stem.display(),
        out.csv.display()
    );
}
