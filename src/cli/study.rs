//! `rootdem study [JOB.toml]`: the work-precision study (see [`crate::scenes::study`]). Writes
//! OUT.h5 (layout in data_schema.md) and OUT.csv beside it; `scripts/plot_study.py OUT.csv`
//! draws error against wall time, log-log, one curve per setting.

use super::commands::check_out_path;
use crate::error::Result;
use crate::scenes::scene_file::parse_toml;
use crate::scenes::study::{Study, StudyConfig, run_study};
use crate::storage::h5util::{attr_f64, attr_str, dataset, dataset_f64};
use crate::storage::soil_file::write_header;
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct StudyArgs {
    /// Study settings (TOML: the fields of StudyConfig); default: the built-in small study.
    pub job: Option<PathBuf>,
    /// Output HDF5 file (a CSV with the same stem is written beside it).
    #[arg(long, default_value = "study.h5")]
    pub out: PathBuf,
}

pub fn run(a: StudyArgs) -> Result<()> {
    let cfg: StudyConfig = match &a.job {
        Some(p) => parse_toml(p)?,
        None => StudyConfig::default(),
    };
    check_out_path(&a.out)?;
    let study = run_study(cfg, |line| println!("{line}"))?;
    write_study(&a.out, &study)?;
    let csv = a.out.with_extension("csv");
    write_csv(&csv, &study)?;
    if let Some(d) = study.runs.iter().find(|r| r.setting == "defaults") {
        println!(
            "defaults vs reference: |ΔS| = {:.3e} rad (S_ref = {:.4} rad), tip deviation {:.3e} ⟨d⟩",
            d.abs_delta_s_rad, study.runs[0].shape_parameter_rad, d.tip_deviation_d
        );
    }
    println!(
        "study {} and {} written; plot: python3 scripts/plot_study.py {}",
        a.out.display(),
        csv.display(),
        csv.display()
    );
    Ok(())
}

const HEADER: &str = "setting,value,wall_time_s,steps,dt_s,inertia_scale,shape_parameter_rad,tip_deviation_d,abs_delta_s_rad,max_root_overlap_r,max_grain_overlap_r,energy_relative_error";

fn write_csv(path: &Path, s: &Study) -> Result<()> {
    let mut f = std::fs::File::create(path)?;
    writeln!(f, "{HEADER}")?;
    for r in &s.runs {
        writeln!(
            f,
            "{},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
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
            r.energy_relative_error
        )?;
    }
    Ok(())
}

fn write_study(path: &Path, s: &Study) -> Result<()> {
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
        attr_str(
            &res,
            "h_discretisation_error_n",
            "not measured (the study has no penetration part yet)",
        )?;
        Ok(())
    })
}
