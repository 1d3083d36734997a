//! The soil commands: deposit, simulate, import-lammps.

use super::progress::{Progress, drive_with_progress};
use crate::engine::{ContactLaw, MassModel};
use crate::error::{Error, Result};
use crate::scenes::deposit::{Deposit, DepositConfig, Sides, deposit_provenance};
use crate::scenes::driver::Scene;
use crate::scenes::results::packing_results;
use crate::scenes::scene_file::{SceneFile, SceneRun, parse_toml, write_state};
use crate::storage::outputs::output_file;
use crate::storage::packing_file::write_packing;
use crate::storage::{Attrs, Value};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Grain count from which `deposit` announces its set-up before it starts.
const LARGE_SOIL: usize = 100_000;
/// Memory per grain of a deposit, bytes (1.9 GB measured for 1e7 grains).
const BYTES_PER_GRAIN: f64 = 190.0;

#[derive(Args, Debug)]
pub struct DepositArgs {
    /// Deposit settings (TOML, the fields of DepositConfig); flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Number of grains.
    #[arg(long)]
    pub grains: Option<usize>,
    /// Seed of the Xoshiro256++ stream.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Preparation protocol: dense, medium or loose.
    #[arg(long)]
    pub protocol: Option<String>,
    /// Side boundaries: periodic (the default) or walls.
    #[arg(long)]
    pub sides: Option<String>,
    /// Output HDF5 file [default: out/deposit-CONFIG.h5 for --config CONFIG.toml, else
    /// out/deposit.h5].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
}

pub fn deposit(a: DepositArgs) -> Result<()> {
    let mut cfg: DepositConfig = match &a.config {
        Some(p) => parse_toml(p)?,
        None => DepositConfig::default(),
    };
    if let Some(n) = a.grains {
        cfg.grains = n;
    }
    if let Some(s) = a.seed {
        cfg.seed = s;
    }
    if let Some(p) = a.protocol {
        cfg.protocol = p;
    }
    if let Some(s) = a.sides {
        cfg.sides = match s.as_str() {
            "periodic" => Sides::Periodic,
            "walls" => Sides::Walls,
            _ => return Err(Error::input("--sides", s, "must be periodic or walls")),
        };
    }
    let inputs: Vec<&Path> = a.config.iter().map(|p| p.as_path()).collect();
    let out = output_file(
        a.out.as_deref(),
        "deposit",
        a.config.as_deref(),
        &inputs,
        a.force,
    )?;
    cfg.validate()?;
    cfg.check_measurable()?;
    let start = Instant::now();
    if cfg.grains >= LARGE_SOIL {
        // Placing the grains and building the contact lists takes seconds at this size.
        eprintln!(
            "deposit: placing {} grains and building their neighbour lists (about {:.0} MB)...",
            cfg.grains,
            cfg.grains as f64 * BYTES_PER_GRAIN / 1e6
        );
    }
    let mut dep = Deposit::new(cfg)?;
    let mut bar = Progress::single("deposit");
    let max_t = dep.config.settle.max_time_s;
    dep.run(|d| {
        bar.update(
            d.soil.time / max_t,
            &format!(
                "t = {:.3} s, phase {:?}, E_k/(W<d>) = {:.2e}",
                d.soil.time,
                d.phase,
                d.kinetic_per_weight()
            ),
        )
    })?;
    let stats = dep.stats();
    stats.check(dep.soil.grains.len())?;
    let wall = start.elapsed().as_secs_f64();
    bar.finish(&format!("Φ = {:.4}", stats.packing_fraction));
    write_packing(
        &out,
        &dep.soil,
        &deposit_provenance(&dep.config)?,
        &packing_results(&stats, dep.soil.time, wall),
        "rootdem deposit",
    )?;
    println!(
        "packing {}: {} grains, protocol {}, Φ = {:.4} (window {:.1}-{:.1} mm × {:.1}-{:.1} mm), z = {:.2}, settled at t = {:.3} s, {} steps, {:.1} s wall",
        out.display(),
        dep.soil.grains.len(),
        dep.config.protocol,
        stats.packing_fraction,
        stats.window.x0 * 1e3,
        stats.window.x1 * 1e3,
        stats.window.y0 * 1e3,
        stats.window.y1 * 1e3,
        stats.contacts_per_grain,
        dep.soil.time,
        dep.soil.step,
        wall
    );
    Ok(())
}

/// `rootdem simulate SCENE [--out FILE]` (default out/simulate-SCENE.h5).
pub fn simulate(scene_path: &Path, out: Option<&Path>, force: bool) -> Result<()> {
    let scene: SceneFile = parse_toml(scene_path)?;
    let base = scene_path.parent().unwrap_or(Path::new("."));
    let packing = scene.packing.as_ref().map(|p| base.join(p));
    let mut inputs = vec![scene_path];
    inputs.extend(packing.as_deref());
    let out = &output_file(out, "simulate", Some(scene_path), &inputs, force)?;
    let soil = scene.build(base)?;
    let grains = soil.grains.len();
    let mut run = SceneRun::new(&scene, soil);
    drive_with_progress(&mut run, "simulate", grains, |r: &SceneRun| r.status())?;
    let (soil, series) = (run.soil, run.series);
    write_state(
        out,
        &soil,
        series.as_ref(),
        &format!("rootdem simulate {}", scene_path.display()),
    )?;
    println!(
        "state {}: {} grains, t = {:.6} s, {} steps of dt = {:.3e} s",
        out.display(),
        soil.grains.len(),
        soil.time,
        soil.step,
        soil.dt
    );
    Ok(())
}

/// `rootdem import-lammps DATA [--out FILE]` (default out/import-lammps-DATA.h5).
pub fn import_lammps(data: &Path, out: Option<&Path>, gap_m: f64, force: bool) -> Result<()> {
    let out = &output_file(out, "import-lammps", Some(data), &[data], force)?;
    let d = crate::storage::lammps::read_lammps_data(data)?;
    let mean_d = 2.0 * d.radius.iter().sum::<f64>() / d.radius.len().max(1) as f64;
    let r_min = d.radius.iter().cloned().fold(f64::INFINITY, f64::min);
    if !(gap_m >= 0.0 && gap_m < 2.0 * r_min) {
        return Err(Error::input(
            "--gap-m",
            gap_m,
            format!("must be in [0, d_min = {}) m", 2.0 * r_min),
        ));
    }
    let mut soil = crate::scenes::imported::soil_from_lammps(
        &d,
        ContactLaw::default(),
        MassModel::Sphere,
        gap_m,
        0.1 * mean_d,
    )?;
    // A packing file carries a valid time step (growth and penetration refuse dt = 0): the
    // default stepping's choice for this soil.
    soil.dt = crate::engine::timestep::Stepping::default().dt(&soil.modes())?;
    let provenance: Attrs = vec![
        ("grain_count".into(), Value::U64(soil.grains.len() as u64)),
        ("gap_m".into(), Value::F64(gap_m)),
        ("protocol".into(), Value::Str("imported".into())),
        (
            "imported_from".into(),
            Value::Str(data.display().to_string()),
        ),
    ];
    let results: Attrs = vec![("mean_diameter_m".into(), Value::F64(mean_d))];
    write_packing(out, &soil, &provenance, &results, "rootdem import-lammps")?;
    println!(
        "packing {}: {} grains imported from {}",
        out.display(),
        soil.grains.len(),
        data.display()
    );
    Ok(())
}
