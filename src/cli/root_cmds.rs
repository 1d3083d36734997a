//! `rootdem grow` and `rootdem penetrate`.

use super::progress::drive_with_progress;
use crate::error::Result;
use crate::scenes::driver::Scene;
use crate::scenes::grow::file::write_growth;
use crate::scenes::grow::{GrowConfig, Growth};
use crate::scenes::penetrate::file::write_penetration;
use crate::scenes::penetrate::{PenetrateConfig, Penetration};
use crate::scenes::results::run_attrs;
use crate::scenes::results::{growth_results, resistance_results};
use crate::scenes::scene_file::parse_toml;
use crate::storage::outputs::{check_output_file, output_file};
use clap::Args;
use serde::de::DeserializeOwned;
use std::path::PathBuf;
use std::time::Instant;

/// What `grow` and `penetrate` share: the packing they run on, their settings, their output.
#[derive(Args, Debug)]
pub struct PackingRunArgs {
    /// Packing file.
    pub packing: PathBuf,
    /// β = 2 R_r / d_g.
    #[arg(long)]
    pub beta: Option<f64>,
    /// Settings (TOML: the fields of the command's config, GrowConfig with root parameters
    /// under [root], or PenetrateConfig).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output file (growth file, or penetration file with H in its /results) [default:
    /// out/COMMAND-PACKING.h5].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
}

impl PackingRunArgs {
    /// The `--config` file's settings, or the defaults.
    fn settings<C: DeserializeOwned + Default>(&self) -> Result<C> {
        match &self.config {
            Some(p) => parse_toml(p),
            None => Ok(C::default()),
        }
    }

    /// The output file of `command`, refused before any work if it would overwrite unasked.
    fn output(&self, command: &str) -> Result<PathBuf> {
        let mut inputs = vec![self.packing.as_path()];
        inputs.extend(self.config.as_deref());
        let out = self.out.as_deref();
        output_file(out, command, Some(&self.packing), &inputs, self.force)
    }
}

#[derive(Args, Debug)]
pub struct GrowArgs {
    #[command(flatten)]
    pub run: PackingRunArgs,
    /// Bending stiffness K_b of the growing joint, N m/rad (`--kb` is the old spelling).
    #[arg(long = "kb-n-m", alias = "kb")]
    pub kb: Option<f64>,
}

#[derive(Args, Debug)]
pub struct PenetrateArgs {
    #[command(flatten)]
    pub run: PackingRunArgs,
}

pub fn grow(a: GrowArgs) -> Result<()> {
    let mut cfg: GrowConfig = a.run.settings()?;
    if let Some(kb) = a.kb {
        cfg.root.kb_n_m = kb;
    }
    if let Some(b) = a.run.beta {
        cfg.root.beta = b;
    }
    let out = a.run.output("grow")?;
    let start = Instant::now();
    let mut g = Growth::new(&a.run.packing, cfg)?;
    let grains = g.soil.grains.len();
    drive_with_progress(&mut g, "grow", grains, |g: &Growth| {
        format!("{}, {} elements", g.status(), g.root.len())
    })?;
    let wall = start.elapsed().as_secs_f64();
    let results = growth_results(&g);
    write_growth(
        &out,
        &g,
        &run_attrs(g.soil.dt, g.soil.step, g.soil.time, wall),
        &results,
    )?;
    let xmf = crate::aggregate::xdmf::write_sidecar(&out)?;
    let s = results
        .iter()
        .find(|(k, _)| k == "shape_parameter_rad")
        .map(|(_, v)| v.clone());
    println!("ParaView sidecar {}", xmf.display());
    println!(
        "growth {}: K_b = {:.3e} N m, β = {}, length {:.1} mm, tip depth {:.1} mm, S = {:?}, λ = {:.3e}, dt = {:.3e} s ({}), {} steps, {:.1} s wall",
        out.display(),
        g.config.root.kb_n_m,
        g.config.root.beta,
        1e3 * g.root.grown_length(),
        1e3 * g.tip_depth(),
        s,
        g.root.inertia_scale,
        g.soil.dt,
        g.stiffest_mode,
        g.soil.step,
        wall
    );
    match g.energy_warning() {
        Some(w) => println!("WARNING: {w}"),
        None => println!(
            "energy balance: W_growth = {:.3e} J, D = {:.3e} J, error {:.3e} J ({:.2}% at worst)",
            g.energy_account.growth_work_j,
            g.energy_account.dissipated_j,
            g.balance_error(),
            100.0 * g.max_relative_balance_error()
        ),
    }
    Ok(())
}

pub fn penetrate(a: PenetrateArgs) -> Result<()> {
    let mut cfg: PenetrateConfig = a.run.settings()?;
    if let Some(b) = a.run.beta {
        cfg.beta = b;
    }
    let out = a.run.output("penetrate")?;
    let start = Instant::now();
    let mut p = Penetration::new(&a.run.packing, cfg)?;
    let grains = p.soil.grains.len();
    drive_with_progress(&mut p, "penetrate", grains, |p: &Penetration| p.status())?;
    let wall = start.elapsed().as_secs_f64();
    let r = p.resistance();
    let results = resistance_results(&r, p.mean_diameter_m);
    write_penetration(
        &out,
        &p,
        &run_attrs(p.soil.dt, p.soil.step, p.soil.time, wall),
        &results,
    )?;
    println!(
        "penetration {}: H = {:.4e} ± {:.1e} N over depths {:.1}-{:.1} mm ({} samples), H<d> = {:.3e} N m, {} steps, {:.1} s wall",
        out.display(),
        r.h_n,
        r.h_stderr_n,
        1e3 * r.window_top_depth_m,
        1e3 * r.window_bottom_depth_m,
        r.samples,
        r.h_n * p.mean_diameter_m,
        p.soil.step,
        wall
    );
    Ok(())
}

#[derive(Args, Debug)]
pub struct MovieArgs {
    /// A growth run's folder (runs/<id>, holding growth.h5) or a growth file.
    pub run: PathBuf,
    /// Output GIF; default movie.gif in the run's folder (NAME.gif beside a growth file NAME.h5).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Width of the pictures, pixels.
    #[arg(long, default_value_t = 480)]
    pub width_px: u32,
    /// Time each frame is shown, ms.
    #[arg(long, default_value_t = 200)]
    pub frame_ms: u32,
    /// Replace an existing output file (and its .mp4).
    #[arg(long)]
    pub force: bool,
}

/// `rootdem movie`: an animated GIF of the grain frames and root frames of a growth run, and an
/// MP4 beside it when ffmpeg is on PATH.
pub fn movie(a: MovieArgs) -> Result<()> {
    let h5 = if a.run.is_dir() {
        a.run.join("growth.h5")
    } else {
        a.run.clone()
    };
    let out = a.out.clone().unwrap_or_else(|| {
        if a.run.is_dir() {
            a.run.join("movie.gif")
        } else {
            h5.with_extension("gif")
        }
    });
    for (name, v) in [("--width-px", a.width_px), ("--frame-ms", a.frame_ms)] {
        if v == 0 || v > 10_000 {
            return Err(crate::Error::input(name, v, "must be in 1..=10000"));
        }
    }
    check_output_file("--out", &out, &[h5.as_path()], a.force)?;
    let mp4 = out.with_extension("mp4");
    if mp4.exists() && !a.force {
        check_output_file("--out (its .mp4)", &mp4, &[], false)?;
    }
    let n = crate::aggregate::movie::write_gif(&h5, &out, a.width_px, a.frame_ms)?;
    println!("movie {}: {n} frames", out.display());
    if let Some(m) = crate::aggregate::movie::gif_to_mp4(&out)? {
        println!("movie {}", m.display());
    }
    Ok(())
}
