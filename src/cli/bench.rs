//! `rootdem bench`: particle-steps per second on one thread for the dense packing of the LAMMPS
//! peer benchmark (same parameters as params2d.in: k_n = 1e5 N/m, k_t = 2/7 k_n, μ = 0.4, e = 0.5,
//! sphere masses of density 2600 kg/m³, dt = t_c/20 with t_c = π sqrt(m(d_min)/k_n), skin 0.1⟨d⟩),
//! and how the time per particle-step changes with the number of grains: `--packing FILE`
//! measures a deposited packing (or `--copies K` of a periodic one side by side), in repeats
//! alternating with the dense deck's; `--scaling` tiles the LAMMPS deck (seams included).
//! Figures are medians over repeats. With `--store` the dense deck is also measured with every
//! core stepping a copy at once, and both figures are stored for `rootdem check` (see `speed`);
//! without it nothing is written, so a benchmark on a loaded machine cannot make later
//! estimates too long.

use crate::engine::{ContactLaw, MassModel, PeriodicX, Soil};
use crate::error::{Error, Result};
use crate::scenes::imported::soil_from_lammps;
use crate::storage::lammps::{LammpsData, read_lammps_data};
use crate::storage::soil_file::{open_checked, read_soil};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The peer benchmark's dense packing in the build's tree (known only at build time, so `--help`
/// names it in words rather than by this machine's path).
const DEFAULT_DATA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../shared/bench/lammps-2d/settled.data"
);

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// LAMMPS data file of the dense packing [default: shared/bench/lammps-2d/settled.data beside
    /// the source tree the binary was built from].
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Timed steps per repeat on the 1500-grain packing.
    #[arg(long, default_value_t = 20_000)]
    pub steps: u64,
    /// Repeats (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Also measure 1.5k to ~100k grains.
    #[arg(long)]
    pub scaling: bool,
    /// Also measure the cost of a root-growth step against a soil-only step on the same packing.
    #[arg(long)]
    pub root: bool,
    /// Also measure a rootdem packing file (from `rootdem deposit`): ns per particle-step at the
    /// benchmark's time step, list builds, memory per grain.
    #[arg(long)]
    pub packing: Option<PathBuf>,
    /// Copies of the packing placed side by side (a periodic packing only: its copies join
    /// without seams, being images of one another), for sizes beyond what a deposit can make.
    #[arg(long, default_value_t = 1)]
    pub copies: usize,
    /// Renumber the packing's grains in Z (Morton) order of cells of ⟨d⟩ before measuring, as
    /// growth runs number theirs (a deposit keeps the order the grains were placed in).
    #[arg(long)]
    pub morton: bool,
    /// Threads of the force loop in the packing measurement (1: the one-thread figure).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Also measure the dense deck with every core stepping a copy at once, and store both
    /// figures as this machine's speed for `rootdem check`, which prices at the all-cores one
    /// (only on a quiet machine: a figure measured under load makes every later estimate too long).
    #[arg(long)]
    pub store: bool,
}

/// Tiles the packing `k` times along x; every other copy is mirrored so that grains pressed on a
/// side wall meet their mirror image at the seam (nearly in equilibrium, so the seams barely move).
fn tile(d: &LammpsData, k: usize) -> LammpsData {
    let w = d.x_bounds[1] - d.x_bounds[0];
    let mut out = d.clone();
    out.pos.clear();
    out.radius.clear();
    out.density.clear();
    out.vel.clear();
    out.omega.clear();
    for c in 0..k {
        for i in 0..d.pos.len() {
            let x = d.pos[i][0] - d.x_bounds[0];
            let x = if c % 2 == 1 { w - x } else { x };
            out.pos
                .push([d.x_bounds[0] + x + c as f64 * w, d.pos[i][1]]);
            out.radius.push(d.radius[i]);
            out.density.push(d.density[i]);
            out.vel.push(d.vel[i]);
            out.omega.push(d.omega[i]);
        }
    }
    out.x_bounds[1] = d.x_bounds[0] + k as f64 * w;
    out
}

fn soil_for(d: &LammpsData) -> Result<Soil> {
    let mean_d = 2.0 * d.radius.iter().sum::<f64>() / d.radius.len() as f64;
    let law = ContactLaw::lammps_deck();
    let mut soil = soil_from_lammps(d, law, MassModel::Sphere, 0.0, 0.1 * mean_d)?;
    let m_min = 2600.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.001f64.powi(3);
    soil.dt = std::f64::consts::PI * (m_min / law.kn_n_per_m).sqrt() / 20.0;
    Ok(soil)
}

/// Median particle-steps/s over `repeats` runs of `steps` steps after `warmup` steps.
fn measure(soil: &mut Soil, steps: u64, repeats: usize, warmup: u64) -> (f64, f64) {
    soil.steps(warmup);
    let mut rates: Vec<f64> = (0..repeats)
        .map(|_| {
            let t = Instant::now();
            soil.steps(steps);
            soil.grains.len() as f64 * steps as f64 / t.elapsed().as_secs_f64()
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    let z = 2.0 * soil.contact_count() as f64 / soil.grains.len() as f64;
    (rates[rates.len() / 2], z)
}

pub fn run(a: BenchArgs) -> Result<()> {
    let data = read_lammps_data(a.data.as_deref().unwrap_or(Path::new(DEFAULT_DATA)))?;
    let mut soil = soil_for(&data)?;
    let (rate, z) = measure(&mut soil, a.steps, a.repeats, a.steps.min(2000));
    println!(
        "dense {} grains: {:.3e} particle-steps/s (median of {}, {} steps each, dt = {:.4e} s, z = {:.2}, {} list builds)",
        soil.grains.len(),
        rate,
        a.repeats,
        a.steps,
        soil.dt,
        z,
        soil.neighbors.builds
    );
    if a.store {
        let loaded = loaded_per_core(&soil, a.steps, a.repeats);
        println!(
            "dense {} grains, all {} cores busy: {:.3e} particle-steps/s per core ({:.2} × one thread alone)",
            soil.grains.len(),
            loaded.1,
            loaded.0,
            loaded.0 / rate
        );
        match super::speed::store(rate, Some(loaded)) {
            Ok(p) => println!(
                "stored for `rootdem check` cost estimates in {}",
                p.display()
            ),
            Err(e) => eprintln!("warning: the speed was not stored for `rootdem check`: {e}"),
        }
    } else {
        println!("not stored for `rootdem check` (`--store` stores it; run it on a quiet machine)");
    }
    if a.root {
        root_cost(&data, a.steps, a.repeats)?;
    }
    if let Some(path) = &a.packing {
        let budget = a.steps as f64 * data.pos.len() as f64;
        packing_cost(&mut soil, path, &a, budget)?;
    }
    if a.scaling {
        let budget = a.steps as f64 * data.pos.len() as f64;
        for k in [1usize, 4, 16, 64] {
            let d = tile(&data, k);
            let mut s = soil_for(&d)?;
            let steps = ((budget / d.pos.len() as f64) as u64).max(200);
            // Let the seams settle before timing (5000 steps).
            let (r, _) = measure(&mut s, steps, a.repeats, 5000);
            println!(
                "scaling {:>6} grains: {:.3e} particle-steps/s, {:.2} ns per particle-step ({} steps per repeat, {} list builds)",
                d.pos.len(),
                r,
                1e9 / r,
                steps,
                s.neighbors.builds
            );
        }
    }
    Ok(())
}

/// Median over the cores of each core's median particle-steps/s, every core stepping its own
/// copy of `soil` at once (what an ensemble's runs see of each other: shared caches, memory
/// bandwidth, clock); returns (rate, cores).
fn loaded_per_core(soil: &Soil, steps: u64, repeats: usize) -> (f64, usize) {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut rates: Vec<f64> = std::thread::scope(|scope| {
        let runs: Vec<_> = (0..cores)
            .map(|_| {
                let mut s = soil.clone();
                scope.spawn(move || measure(&mut s, steps, repeats, steps.min(2000)).0)
            })
            .collect();
        runs.into_iter()
            .map(|r| r.join().unwrap_or(f64::NAN))
            .collect()
    });
    rates.retain(|r| r.is_finite());
    rates.sort_by(f64::total_cmp);
    (
        rates.get(rates.len() / 2).copied().unwrap_or(f64::NAN),
        cores,
    )
}

/// Median time per step of `step` over `repeats` runs of `steps` steps, s.
fn time_steps(mut step: impl FnMut(), steps: u64, repeats: usize) -> f64 {
    let mut t: Vec<f64> = (0..repeats)
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..steps {
                step();
            }
            t0.elapsed().as_secs_f64() / steps as f64
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// A root grown to 20 mm in the dense packing (K_b = 1e-5 N m, β = 1.54, defaults otherwise, the
/// benchmark's dt), then soil-only and soil + root steps timed alternately on the same state.
fn root_cost(data: &LammpsData, steps: u64, repeats: usize) -> Result<()> {
    use crate::scenes::grow::{GrowConfig, Growth};
    use crate::scenes::soil_setup::PreparedSoil;
    let soil = soil_for(data)?;
    let dt = soil.dt;
    let g = &soil.grains;
    let mut tops: Vec<f64> = g.pos.iter().zip(&g.radius).map(|(p, r)| p[1] + r).collect();
    tops.sort_by(f64::total_cmp);
    let surface = tops[((tops.len() - 1) as f64 * 0.98) as usize];
    let d_max = 2.0 * g.max_radius();
    let mean_d = g.mean_diameter_m();
    let prep = PreparedSoil {
        soil,
        surface_y_m: surface,
        floor_y_m: 0.0,
        d_max_m: d_max,
        mean_diameter_m: mean_d,
    };
    let mut cfg = GrowConfig::default();
    cfg.root.kb_n_m = 1e-5;
    cfg.stepping.dt_s = Some(dt);
    let mut growth = Growth::from_prepared(prep, cfg)?;
    while growth.root.grown_length() < 0.02 && !growth.advance(10_000)? {}
    // The soil-only baseline is a plain soil step (no energy accounting, which growth runs add).
    let mut soil_only = growth.soil.clone();
    soil_only.account_energy = false;
    let t_root = time_steps(|| growth.step(), steps, repeats);
    let t_soil = time_steps(|| soil_only.step(), steps, repeats);
    println!(
        "root step cost: soil only {:.3} µs/step, soil + root ({} elements, {} touching grains, λ = {:.2e}) {:.3} µs/step: ratio {:.3}",
        1e6 * t_soil,
        growth.root.len(),
        growth.root.last_touching,
        growth.root.inertia_scale,
        1e6 * t_root,
        t_root / t_soil
    );
    Ok(())
}

/// The benchmark's time step t_c/20 for the lightest grain of `soil` under its law.
fn bench_dt(soil: &Soil) -> f64 {
    std::f64::consts::PI * (soil.grains.min_mass() / soil.law.kn_n_per_m).sqrt() / 20.0
}

/// Measures a packing file (optionally `copies` side by side) on `threads` force-loop threads,
/// after 200 steps of warm-up: repeats of about `budget` particle-steps alternate with repeats
/// of the dense deck `dense` (one thread), so that each ratio compares two figures taken within
/// seconds of each other on a noisy machine. Prints the medians of the time per particle-step and
/// of the ratio, memory per grain, and progress lines on stderr.
fn packing_cost(dense: &mut Soil, path: &Path, a: &BenchArgs, budget: f64) -> Result<()> {
    let (copies, threads, repeats) = (a.copies, a.threads, a.repeats);
    if copies == 0 || threads == 0 {
        return Err(Error::input("--copies/--threads", 0, "must be >= 1"));
    }
    let t0 = Instant::now();
    let file = open_checked(path, &["packing"])?;
    let mut soil = read_soil(&file, path)?;
    if copies > 1 {
        soil = side_by_side(&soil, copies)?;
    }
    if a.morton {
        // As growth runs number their grains (cells of ⟨d⟩).
        soil.reorder_spatially(soil.grains.mean_diameter_m());
        soil.prime();
    }
    let n = soil.grains.len();
    eprintln!(
        "bench: {n} grains loaded in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    soil.dt = bench_dt(&soil);
    soil.account_energy = false;
    soil.force_threads = threads;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Other(format!("thread pool: {e}")))?;
    let steps = ((budget / n as f64) as u64).max(20);
    let dense_steps = ((budget / dense.grains.len() as f64) as u64).max(20);
    // ns per particle-step of `steps` steps of `s`.
    let ns = |s: &mut Soil, steps: u64| {
        let t = Instant::now();
        s.steps(steps);
        1e9 * t.elapsed().as_secs_f64() / (s.grains.len() as f64 * steps as f64)
    };
    pool.install(|| ns(&mut soil, 1));
    let builds = soil.neighbors.builds;
    for k in 0..4 {
        pool.install(|| ns(&mut soil, 50));
        eprintln!("bench: warm-up step {} of 200", 50 * (k + 1));
    }
    let mut rows: Vec<(f64, f64)> = Vec::new();
    for r in 0..repeats {
        let d = ns(dense, dense_steps);
        let p = pool.install(|| ns(&mut soil, steps));
        eprintln!(
            "bench: repeat {} of {repeats}: {p:.2} ns per particle-step ({steps} steps), dense deck {d:.2}",
            r + 1
        );
        rows.push((p, p / d));
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let phases = pool.install(|| phase_costs(&mut soil, steps));
    if let Some((passes, helped)) = soil.crew_counts() {
        eprintln!("bench: split passes {passes}, shares run by helpers {helped}");
    }
    let p = median(rows.iter().map(|r| r.0).collect());
    let ratio = median(rows.iter().map(|r| r.1).collect());
    let z = 2.0 * soil.contact_count() as f64 / n as f64;
    println!(
        "packing {} ({} cop{}, {} grains, {}{}): {p:.2} ns per particle-step, {ratio:.3} × the dense deck's (medians of {repeats} alternating repeats of {steps} and {dense_steps} steps, {threads} thread{}, dt = {:.4e} s, z = {z:.2}, {} list builds while timed)",
        path.display(),
        copies,
        if copies == 1 { "y" } else { "ies" },
        n,
        crate::storage::soil_file::sides_name(&soil),
        if a.morton { ", Morton order" } else { "" },
        if threads == 1 { "" } else { "s" },
        soil.dt,
        soil.neighbors.builds - builds,
    );
    println!(
        "phases (one more run of {steps} steps): kick + drift {:.2}, forces {:.2}, kick {:.2} ns per particle-step",
        phases[0], phases[1], phases[2]
    );
    println!(
        "memory: {:.0} bytes per grain in the soil's arrays, peak resident {:.0} MiB ({:.0} bytes per grain)",
        soil.state_bytes() as f64 / n as f64,
        peak_rss_bytes() as f64 / (1 << 20) as f64,
        peak_rss_bytes() as f64 / n as f64
    );
    Ok(())
}

/// Where a step's time goes: ns per particle-step of the three phases of [`Soil::step`] (kick
/// and drift, force evaluation with the list check, closing kick) over `steps` steps.
fn phase_costs(soil: &mut Soil, steps: u64) -> [f64; 3] {
    let mut took_s = [0.0f64; 3];
    for _ in 0..steps {
        let t0 = Instant::now();
        soil.kick_drift();
        let t1 = Instant::now();
        soil.compute_forces();
        let t2 = Instant::now();
        soil.kick();
        took_s[0] += (t1 - t0).as_secs_f64();
        took_s[1] += (t2 - t1).as_secs_f64();
        took_s[2] += t2.elapsed().as_secs_f64();
    }
    took_s.map(|t| 1e9 * t / (soil.grains.len() as f64 * steps as f64))
}

/// `copies` of a periodic soil side by side, a soil of period `copies` × W: grain i of copy c
/// sits at x_i + c W, and each contact history goes to the same pair of the copy it belongs to
/// (a pair across the period joins copy c to its neighbour). The copies are images of one
/// another, so the wider soil is in the same state: no seams.
fn side_by_side(soil: &Soil, copies: usize) -> Result<Soil> {
    let Some(period) = soil.period() else {
        return Err(Error::input(
            "--copies",
            copies,
            "needs a periodic packing (deposit with sides = periodic)",
        ));
    };
    let w = period.width_m;
    let g = &soil.grains;
    let n = g.len();
    let rep = |v: &Vec<f64>| -> Vec<f64> { (0..copies).flat_map(|_| v.iter().copied()).collect() };
    let rep2 = |v: &Vec<[f64; 2]>| -> Vec<[f64; 2]> {
        (0..copies).flat_map(|_| v.iter().copied()).collect()
    };
    let pos: Vec<[f64; 2]> = (0..copies)
        .flat_map(|c| g.pos.iter().map(move |p| [p[0] + c as f64 * w, p[1]]))
        .collect();
    let mut grains = crate::engine::Grains::with_inner(
        pos,
        rep(&g.radius),
        rep(&g.inner_radius),
        rep2(&g.vel),
        rep(&g.omega),
        &soil.material,
    )?;
    grains.force = rep2(&g.force);
    grains.torque = rep(&g.torque);
    let mut out = Soil::new(
        grains,
        soil.material,
        soil.law,
        soil.walls,
        soil.gravity,
        soil.neighbors.skin_m,
    );
    out.set_period(Some(PeriodicX {
        width_m: copies as f64 * w,
    }));
    out.neighbors.build(&out.grains.pos, &out.grains.radius);
    let nb = &soil.neighbors;
    for k in 0..nb.len() {
        let (i, j) = (nb.first[k] as usize, nb.second[k] as usize);
        let dx = g.pos[j][0] - g.pos[i][0];
        // The copy of j that i meets: its own, or the one across the period.
        let shift: i64 = if dx > 0.5 * w {
            -1
        } else if dx < -0.5 * w {
            1
        } else {
            0
        };
        for c in 0..copies as i64 {
            let cj = (c + shift).rem_euclid(copies as i64);
            let (a, b) = ((c as usize * n + i) as u32, (cj as usize * n + j) as u32);
            out.neighbors.set_shear(a, b, nb.shear[k]);
        }
    }
    out.wall_shear = (0..copies)
        .flat_map(|_| soil.wall_shear.iter().copied())
        .collect();
    Ok(out)
}

/// Peak resident set size of this process, bytes (0 if unknown).
fn peak_rss_bytes() -> u64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return 0;
    }
    u.ru_maxrss as u64 * 1024
}
