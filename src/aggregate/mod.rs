//! Aggregation of an ensemble output folder (`rootdem aggregate DIR`, also run at the end of
//! `rootdem run`): per-run re-direction angles from each growth file's final centre line,
//! per-cell (β, protocol, K_b) statistics over seeds, per-curve (β, protocol) fits of S against
//! K_b, the H⟨d⟩ collapse, and the outputs DIR/aggregate.h5, DIR/figures/*.{png,svg},
//! DIR/report.md and one XDMF sidecar per growth run. Layout in data_schema.md.
//!
//! Decisions (also in data_schema.md and the report):
//! - θ_i are recomputed here from /root/elements of the growth file (the run files are not
//!   changed): the centre line without the fixed first element, windows of ⟨d⟩ = the number
//!   mean of the outer grain diameters (/run/mean_diameter_m).
//! - Runs whose stop_reason is `emerged` (the root grew back out through the soil surface; only
//!   possible without the lid, the default) are kept: their centre line is cut where it first
//!   crosses the surface from below (linear interpolation), and θ comes from the in-soil part
//!   only. Runs with the lid (`surface_lid = true`) are never cut. The emerged fraction is reported
//!   per cell; the whole-line S of the growth file is kept beside it for comparison.
//! - A run counts only when its manifest entry is `done` and its file reads; everything else
//!   of the plan is listed as missing with its status and reason.

pub mod compare;
pub mod figures;
pub mod headline;
pub mod movie;
pub mod read_back;
pub mod report;
pub mod settings;
pub mod study;
pub mod summary;
pub mod tables;
pub mod take_over;
pub mod write;
pub mod xdmf;

use crate::analysis::fit::{PowerLawFit, TwoRegimeFit, collapse_quality, power_law_fit};
use crate::analysis::shape::{mean, shape_parameter, tortuosity};
use crate::analysis::stats::{bootstrap_ci, density, histogram, mean_std_err};
use crate::analysis::windows::{
    Bulk, MIN_RUNS_FOR_INTERVAL, PHASES, WindowCounts, phase_averaged_s, phased_bulk_windows,
    pooled_phase_s, pooled_phase_s_ci,
};
use crate::ensemble::manifest::{Entry, Status, merged};
use crate::ensemble::plan::{Plan, TaskKind};
use crate::ensemble::{Job, exec};
use crate::error::{Error, Result};
use crate::scenes::grow::StopReason;
use crate::scenes::grow::file::read_stop_reason;
use crate::scenes::penetrate::band_mean;
use crate::storage::checksum::fnv1a;
use crate::storage::h5util::{read_attr_f64, read_flat, read_vec2};
use std::collections::BTreeMap;
use std::path::Path;

/// Confidence level of every interval in the aggregate (bootstrap over seeds, Student-t on fits,
/// profile interval of the break).
pub const LEVEL: f64 = 0.95;
/// Bootstrap resamples of the seeds of a cell.
pub const RESAMPLES: usize = 2000;
/// Bins of the P(θ) histograms over [−π, π].
pub const THETA_BINS: usize = 36;
/// Name of the pooled, K_b/(H⟨d⟩)-normalised curve of a β in the curve table.
pub const COLLAPSED: &str = "collapsed";

/// One finished growth run, as read and re-analysed.
#[derive(Clone, Debug)]
pub struct GrowthRun {
    pub id: String,
    pub seed: u64,
    pub protocol: String,
    pub beta: f64,
    pub kb_n_m: f64,
    pub stop_reason: StopReason,
    /// The line was cut at the soil surface (stop_reason `emerged`, or any crossing).
    pub emerged: bool,
    /// Places where the whole grown line crosses itself
    /// ([`crate::analysis::shape::self_crossings`]; the model has no root-root contact).
    pub self_crossings: usize,
    /// The run used the root-only surface lid.
    pub lid: bool,
    /// Grown centre line (without the fixed element), in-soil part, m.
    pub line: Vec<[f64; 2]>,
    pub surface_y_m: f64,
    /// Window ⟨d⟩ (number mean of outer diameters), m.
    pub mean_diameter_m: f64,
    /// θ of the bulk windows of the paper's grid (phase 0), rad.
    pub theta_rad: Vec<f64>,
    /// θ of the bulk windows at each of the [`PHASES`] window phases (phase 0 first), rad.
    pub phase_theta_rad: Vec<Vec<f64>>,
    /// Phase-0 windows counted and excluded (with the reason).
    pub windows: WindowCounts,
    pub theta_mean_rad: f64,
    /// The headline S: averaged over window phases, bulk windows only.
    pub shape_parameter_rad: f64,
    /// The paper's literal S: phase 0, bulk windows only.
    pub shape_parameter_literal_rad: f64,
    /// S of the whole grown line, as stored in the growth file's /results.
    pub shape_parameter_file_rad: f64,
    pub tortuosity: f64,
    pub tip_axial_mean_n: f64,
    pub tip_axial_max_n: f64,
    pub tip_lateral_rms_n: f64,
    /// The H that normalises K_b, N: the cap force of the run's penetration test (same packing
    /// and β) over the depth band of the run's counted θ windows; the window H when the test
    /// has no cap profile or no sample in the band (`h_definition` says which).
    pub h_n: f64,
    pub h_definition: String,
    /// The penetration test's window H (total force, whole steady window), N.
    pub h_window_n: f64,
    /// Depth band of the counted θ windows below the surface, m (NaN without one).
    pub band_depth_m: [f64; 2],
    /// Σ_t KE_root / Σ_t (KE_root + KE_grains) over the growth file's `/energy` samples (a
    /// ratio of time sums, so quiet instants do not dominate); NaN without energy samples.
    pub ke_root_share: f64,
    pub wall_time_s: f64,
}

#[derive(Clone, Debug)]
pub struct PackingRun {
    pub id: String,
    pub seed: u64,
    pub protocol: String,
    pub packing_fraction: f64,
    pub mean_diameter_m: f64,
    pub wall_time_s: f64,
}

#[derive(Clone, Debug)]
pub struct PenetrationRun {
    pub id: String,
    pub seed: u64,
    pub protocol: String,
    pub beta: f64,
    /// Window H: total force over the steady window, N.
    pub h_n: f64,
    pub h_stderr_n: f64,
    /// Cap force over the same window, N (NaN in files without a cap profile).
    pub h_cap_n: f64,
    /// Slope of the total force against depth over the window, N/m.
    pub slope_n_per_m: f64,
    /// The force profile: sample depths (m) and cap forces (N); empty without a cap profile.
    pub depth_m: Vec<f64>,
    pub cap_axial_n: Vec<f64>,
    pub mean_diameter_m: f64,
    pub wall_time_s: f64,
}

/// A planned run that is not (usable and) done.
#[derive(Clone, Debug, PartialEq)]
pub struct MissingRun {
    pub id: String,
    pub kind: String,
    pub status: String,
    pub reason: String,
}

/// A run of the plan the folder has not done, taken from another aggregate
/// ([`take_over`]): a row of `/taken_over`.
#[derive(Clone, Debug, PartialEq)]
pub struct TakenOver {
    pub id: String,
    /// packing, penetration or growth.
    pub kind: String,
    /// The `--from` argument it came from.
    pub source: String,
}

/// Everything read from a folder.
#[derive(Clone, Debug, Default)]
pub struct Collected {
    pub planned: usize,
    pub seeds: Vec<u64>,
    pub protocols: Vec<String>,
    /// β of the growth cells (empty for a job without K_b).
    pub betas: Vec<f64>,
    /// β of every planned run that has one: the job's β list, also without growths.
    pub plan_betas: Vec<f64>,
    pub kbs: Vec<f64>,
    pub growth: Vec<GrowthRun>,
    pub packings: Vec<PackingRun>,
    pub penetrations: Vec<PenetrationRun>,
    pub missing: Vec<MissingRun>,
    /// The folder's job file as it ran (kept in aggregate.h5's `/plan`); empty when read
    /// from an aggregate.h5 written before session 20.
    pub job_toml: String,
    /// The folder's canonical physics (its job-physics.toml, kept in `/plan`); empty when read
    /// from an aggregate.h5 written before session 24.
    pub physics_toml: String,
    /// Runs of the plan this folder has not done, taken from another aggregate
    /// (`rootdem aggregate DIR --from FILE`): their run files are not in the folder.
    pub taken_over: Vec<TakenOver>,
}

impl Collected {
    /// Whether run `id` was taken over from another aggregate ([`take_over`]).
    pub fn is_taken_over(&self, id: &str) -> bool {
        is_taken(&self.taken_over, id)
    }

    /// The growth runs whose files are in the folder (not taken over from another aggregate).
    pub fn local_growth(&self) -> impl Iterator<Item = &GrowthRun> {
        self.growth.iter().filter(|g| !self.is_taken_over(&g.id))
    }

    /// The model settings of the job's runs, defaults filled in (none without a job file).
    pub fn settings(&self) -> Result<Vec<settings::SettingRow>> {
        if self.job_toml.is_empty() {
            return Ok(Vec::new());
        }
        settings::model_settings(&Job::parse(&self.job_toml)?)
    }
}

/// Statistics of one (β, protocol, K_b) cell over its seeds.
#[derive(Clone, Debug)]
pub struct Cell {
    pub beta: f64,
    pub protocol: String,
    pub kb_n_m: f64,
    /// Indices into `Collected::growth`.
    pub runs: Vec<usize>,
    pub seeds_planned: usize,
    pub emerged: usize,
    pub theta_count: usize,
    /// Phase-0 windows of the cell's runs, counted and excluded.
    pub windows: WindowCounts,
    pub theta_mean_rad: f64,
    /// Phase-averaged S of the seeds' pooled θ, with its bootstrap interval over seeds (NaN
    /// with fewer than [`MIN_RUNS_FOR_INTERVAL`] seeds).
    pub s_rad: f64,
    /// The paper's literal S of the pooled θ (phase 0), no interval.
    pub s_literal_rad: f64,
    pub s_lo_rad: f64,
    pub s_hi_rad: f64,
    /// Mean and standard error over seeds of the per-run S.
    pub s_seed_mean_rad: f64,
    pub s_seed_stderr_rad: f64,
    pub hist_counts: Vec<u64>,
    pub hist_density: Vec<f64>,
    /// θ outside [−π, π] (not in the histogram).
    pub hist_outside: u64,
    pub h_mean_n: f64,
    pub mean_diameter_m: f64,
    /// Mean over the cell's packings of H⟨d⟩, N m.
    pub h_d_n_m: f64,
    pub packing_fraction_mean: f64,
    pub kb_over_h_d: f64,
    pub tortuosity_mean: f64,
    pub tip_axial_mean_n: f64,
}

/// Fits of one S curve: (β, protocol) against K_b, or (β, collapsed) against K_b/(H⟨d⟩).
#[derive(Clone, Debug)]
pub struct Curve {
    pub beta: f64,
    pub protocol: String,
    /// K_b (N m) or K_b/(H⟨d⟩) (1) for the collapsed curve.
    pub x: Vec<f64>,
    pub s: Vec<f64>,
    pub s_lo: Vec<f64>,
    pub s_hi: Vec<f64>,
    /// H⟨d⟩ of the curve (mean over its cells), N m; 1 for the collapsed curve.
    pub h_d: f64,
    pub two_regime: Option<TwoRegimeFit>,
    pub gamma_fit: Option<PowerLawFit>,
    /// x of the points used by the γ fit: all x ≤ this.
    pub gamma_x_max: f64,
    pub gamma_points: usize,
    pub gamma_regime: String,
    /// γ over the fixed range x ≤ H⟨d⟩ (K_b ≤ H⟨d⟩; x ≤ 1 on the collapsed curve): the paper's
    /// regime below K_b* ≈ H⟨d⟩, the same range for every curve whatever its fitted break, so
    /// that curves (β = 0.86 against 1.54) are compared over like ranges.
    pub gamma_below_h_d_fit: Option<PowerLawFit>,
}

/// Collapse measure of one β's protocol curves ([`collapse_quality`]; smaller = better).
#[derive(Clone, Debug)]
pub struct Collapse {
    pub beta: f64,
    pub curves: usize,
    pub normalized: f64,
    pub raw: f64,
}

#[derive(Clone, Debug, Default)]
pub struct Summary {
    pub cells: Vec<Cell>,
    pub curves: Vec<Curve>,
    pub collapses: Vec<Collapse>,
    pub hist_edges_rad: Vec<f64>,
    /// The discretisation error from DIR/study.h5, when there is one.
    pub discretisation: study::Discretisation,
    /// The paper's headline numbers with seed-bootstrap intervals.
    pub headline: headline::Headline,
}

/// The grown centre line of a growth file's final root (element bases 1..n and the tip), m.
pub fn grown_centre_line(base: &[[f64; 2]], end: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut line: Vec<[f64; 2]> = base.iter().skip(1).copied().collect();
    if let Some(t) = end.last()
        && !base.is_empty()
    {
        line.push(*t);
    }
    line
}

/// The part of `line` before it first crosses `surface_y` upwards after having been below it
/// (cut at the crossing by linear interpolation), and whether it was cut.
pub fn in_soil_part(line: &[[f64; 2]], surface_y: f64) -> (Vec<[f64; 2]>, bool) {
    let mut below = false;
    for (i, p) in line.iter().enumerate() {
        if p[1] < surface_y {
            below = true;
        } else if below && p[1] > surface_y && i > 0 {
            let a = line[i - 1];
            let t = (surface_y - a[1]) / (p[1] - a[1]);
            let mut out = line[..i].to_vec();
            out.push([a[0] + t * (p[0] - a[0]), surface_y]);
            return (out, true);
        }
    }
    (line.to_vec(), false)
}

fn read_growth_run(dir: &Path, rel: &str) -> Result<GrowthRun> {
    let path = dir.join(rel);
    let f = crate::storage::soil_file::open_checked(&path, &["growth"])?;
    let el = f.group("root/elements")?;
    let n = crate::storage::h5util::read_attr_u64(&el, "count")? as usize;
    let base = read_vec2(&el, "base", n)?;
    let end = read_vec2(&el, "end", n)?;
    let run = f.group("run")?;
    let res = f.group("results")?;
    let root = f.group("root")?;
    let surface = read_attr_f64(&run, "surface_y_m")?;
    let d = read_attr_f64(&run, "mean_diameter_m")?;
    let stop = read_stop_reason(&run)?;
    let full = grown_centre_line(&base, &end);
    let self_crossings = crate::analysis::shape::self_crossings(&full);
    // With the root-only surface lid (`surface_lid = true`) the root cannot leave the soil: a root running
    // along the lid is in the surface layer, not out of it, so nothing is cut.
    let lid = crate::storage::h5util::has_attr(&run, "lid_y_m");
    let (line, cut) = if lid {
        (full, false)
    } else {
        in_soil_part(&full, surface)
    };
    let phases = phased_bulk_windows(&line, d, &bulk_of(&f)?, PHASES);
    let phase_theta: Vec<Vec<f64>> = phases.iter().map(|p| p.theta_rad.clone()).collect();
    let theta = phase_theta[0].clone();
    let tf = f.group("tip_force")?;
    let lateral: Vec<f64> = read_flat(&tf, "lateral", &[usize::MAX])?;
    let axial: Vec<f64> = read_flat(&tf, "axial", &[usize::MAX])?;
    let rms = if lateral.is_empty() {
        f64::NAN
    } else {
        (lateral.iter().map(|v| v * v).sum::<f64>() / lateral.len() as f64).sqrt()
    };
    Ok(GrowthRun {
        id: String::new(),
        seed: 0,
        protocol: String::new(),
        beta: read_attr_f64(&root, "beta")?,
        kb_n_m: read_attr_f64(&root, "kb_n_m")?,
        emerged: cut || stop == StopReason::Emerged,
        self_crossings,
        lid,
        stop_reason: stop,
        surface_y_m: surface,
        mean_diameter_m: d,
        theta_mean_rad: mean(&theta),
        shape_parameter_rad: phase_averaged_s(&phase_theta),
        shape_parameter_literal_rad: shape_parameter(&theta),
        windows: phases[0].counts,
        phase_theta_rad: phase_theta,
        shape_parameter_file_rad: read_attr_f64(&res, "shape_parameter_rad").unwrap_or(f64::NAN),
        tortuosity: if line.len() > 1 {
            tortuosity(&line)
        } else {
            f64::NAN
        },
        tip_axial_mean_n: mean(&axial),
        tip_axial_max_n: axial.iter().cloned().fold(f64::NAN, f64::max),
        tip_lateral_rms_n: rms,
        h_n: read_attr_f64(&res, "penetration_resistance_n").unwrap_or(f64::NAN),
        h_definition: H_WINDOW.into(),
        h_window_n: read_attr_f64(&res, "penetration_resistance_n").unwrap_or(f64::NAN),
        band_depth_m: phases[0]
            .counted_y_m
            .map(|[lo, hi]| [surface - hi, surface - lo])
            .unwrap_or([f64::NAN; 2]),
        ke_root_share: root_kinetic_share(&f)?,
        wall_time_s: read_attr_f64(&run, "wall_time_s").unwrap_or(f64::NAN),
        theta_rad: theta,
        line,
    })
}

/// [`GrowthRun::ke_root_share`] of an open growth file.
fn root_kinetic_share(f: &hdf5::File) -> Result<f64> {
    let Ok(e) = f.group("energy") else {
        return Ok(f64::NAN);
    };
    let root: Vec<f64> = read_flat(&e, "kinetic_root", &[usize::MAX])?;
    let grains: Vec<f64> = read_flat(&e, "kinetic_grains", &[usize::MAX])?;
    let r: f64 = root.iter().sum();
    let total = r + grains.iter().sum::<f64>();
    Ok(if total > 0.0 { r / total } else { f64::NAN })
}

/// The bulk of a growth file's box ([`crate::scenes::grow::Growth::bulk`]): floor, surface and
/// d_max from /run, R_r from /root, side walls from /box when it has both.
fn bulk_of(f: &hdf5::File) -> Result<Bulk> {
    let run = f.group("run")?;
    let root = f.group("root")?;
    let walls_x_m = match f.group("box") {
        Ok(b) => match (
            read_attr_f64(&b, "left_x_m"),
            read_attr_f64(&b, "right_x_m"),
        ) {
            (Ok(l), Ok(r)) => Some([l, r]),
            _ => None,
        },
        Err(_) => None,
    };
    Ok(Bulk {
        floor_y_m: read_attr_f64(&run, "floor_y_m")?,
        surface_y_m: read_attr_f64(&run, "surface_y_m")?,
        walls_x_m,
        margin_m: read_attr_f64(&run, "d_max_m")? + read_attr_f64(&root, "radius_m")?,
    })
}

/// `h_definition` of a run normalised by the cap force over its θ band (the headline).
pub const H_BAND: &str = "cap_band";
/// `h_definition` of a run normalised by the window H (no cap profile or no sample in the band).
pub const H_WINDOW: &str = "window";

/// The penetration file's (depth, cap force) samples; empty when it has no cap profile.
fn cap_profile(f: &hdf5::File) -> (Vec<f64>, Vec<f64>) {
    let Ok(rod) = f.group("rod") else {
        return (Vec::new(), Vec::new());
    };
    let d: Vec<f64> = read_flat(&rod, "depth", &[usize::MAX]).unwrap_or_default();
    let c: Vec<f64> = read_flat(&rod, "cap_axial_force", &[usize::MAX]).unwrap_or_default();
    if d.len() == c.len() {
        (d, c)
    } else {
        (Vec::new(), Vec::new())
    }
}

fn result_f64(f: &hdf5::File, name: &str) -> Result<f64> {
    crate::storage::soil_file::read_result_f64(f, name)
        .ok_or_else(|| Error::Other(format!("no /results/{name}")))
}

fn push_unique<T: PartialEq + Clone>(v: &mut Vec<T>, x: &T) {
    if !v.contains(x) {
        v.push(x.clone());
    }
}

/// Reads every planned run of the folder (its job.toml and merged manifests).
pub fn collect(dir: &Path) -> Result<Collected> {
    collect_with(dir, &mut [])
}

/// [`collect`], with the runs the folder has not done taken from `sources` where one has them,
/// and every run both hold checked to be the same ([`take_over`]).
pub fn collect_with(dir: &Path, sources: &mut [take_over::Source]) -> Result<Collected> {
    let job_path = dir.join(exec::JOB_COPY);
    if !job_path.exists() {
        return Err(Error::input(
            "DIR",
            dir.display(),
            "must be an output folder of rootdem run (no job.toml in it)",
        ));
    }
    let job_toml = std::fs::read_to_string(&job_path)?;
    let job = Job::parse(&job_toml)?;
    let plan = Plan::new(&job)?;
    let entries: BTreeMap<String, Entry> = merged(dir)?;
    let mut c = Collected {
        planned: plan.tasks.len(),
        job_toml,
        physics_toml: take_over::folder_physics(dir, &job)?.canonical(),
        ..Default::default()
    };
    for t in &plan.tasks {
        let e = entries.get(&t.id);
        let (seed, protocol, beta, kb) = t.kind.key();
        let protocol = protocol.clone();
        push_unique(&mut c.seeds, &seed);
        push_unique(&mut c.protocols, &protocol);
        if let Some(beta) = beta {
            push_unique(&mut c.plan_betas, &beta);
        }
        // The cells' β and K_b: those of the growths (only a growth has a K_b).
        if let (Some(beta), Some(kb)) = (beta, kb) {
            push_unique(&mut c.betas, &beta);
            push_unique(&mut c.kbs, &kb);
        }
        let missing = |status: &str, reason: String| MissingRun {
            id: t.id.clone(),
            kind: t.kind_name().into(),
            status: status.into(),
            reason,
        };
        let Some(e) = e.filter(|e| e.status == Status::Done) else {
            if take_over::take(&mut c, sources, t) {
                continue;
            }
            let (s, r) = e
                .map(|e| (e.status.name(), e.reason.clone()))
                .unwrap_or(("pending", "not started".into()));
            c.missing.push(missing(s, r));
            continue;
        };
        let Some(rel) = e.outputs.first() else {
            c.missing.push(missing(
                "unreadable",
                "done but lists no output file".into(),
            ));
            continue;
        };
        let wall = e.wall_time_s;
        let read: Result<()> = (|| {
            match &t.kind {
                TaskKind::Packing { .. } => {
                    let run = read_packing_run(&dir.join(rel), &t.id, seed, &protocol, wall)?;
                    c.packings.push(run);
                }
                TaskKind::Penetration { beta, .. } => {
                    let key = (t.id.as_str(), seed, protocol.as_str(), *beta);
                    c.penetrations
                        .push(read_penetration_run(&dir.join(rel), key, wall)?);
                }
                TaskKind::Growth { beta, kb_n_m, .. } => {
                    let mut g = read_growth_run(dir, rel)?;
                    g.id = t.id.clone();
                    g.seed = seed;
                    g.protocol = protocol.clone();
                    g.beta = *beta;
                    g.kb_n_m = *kb_n_m;
                    g.wall_time_s = wall;
                    c.growth.push(g);
                }
            }
            Ok(())
        })();
        match read {
            Ok(()) => take_over::check_same(&c, sources, &t.id)?,
            Err(err) => c.missing.push(missing("unreadable", err.to_string())),
        }
    }
    attach_h(&mut c);
    Ok(c)
}

/// A done packing run's record, from its result file.
fn read_packing_run(
    path: &Path,
    id: &str,
    seed: u64,
    protocol: &str,
    wall_time_s: f64,
) -> Result<PackingRun> {
    let f = crate::storage::soil_file::open_checked(path, &["packing"])?;
    Ok(PackingRun {
        id: id.into(),
        seed,
        protocol: protocol.into(),
        packing_fraction: result_f64(&f, "packing_fraction")?,
        mean_diameter_m: result_f64(&f, "mean_diameter_m").unwrap_or(f64::NAN),
        wall_time_s,
    })
}

/// A done penetration run's record (`key`: id, seed, protocol, β), from its result file.
fn read_penetration_run(
    path: &Path,
    (id, seed, protocol, beta): (&str, u64, &str, f64),
    wall_time_s: f64,
) -> Result<PenetrationRun> {
    let f = crate::storage::soil_file::open_checked(path, &["penetration"])?;
    let (depth_m, cap_axial_n) = cap_profile(&f);
    Ok(PenetrationRun {
        h_cap_n: result_f64(&f, "penetration_resistance_cap_n").unwrap_or(f64::NAN),
        slope_n_per_m: result_f64(&f, "force_depth_slope_n_per_m").unwrap_or(f64::NAN),
        depth_m,
        cap_axial_n,
        id: id.into(),
        seed,
        protocol: protocol.into(),
        beta,
        h_n: result_f64(&f, "penetration_resistance_n")?,
        h_stderr_n: result_f64(&f, "penetration_resistance_stderr_n").unwrap_or(f64::NAN),
        mean_diameter_m: result_f64(&f, "mean_diameter_m")?,
        wall_time_s,
    })
}

fn is_taken(taken_over: &[TakenOver], id: &str) -> bool {
    taken_over.iter().any(|t| t.id == id)
}

/// Each growth's H from the penetration test of the same (seed, protocol, β) when it is there:
/// the cap force over the run's θ band, else the window H. A run taken over keeps the H its
/// own aggregation gave it.
fn attach_h(c: &mut Collected) {
    for g in c.growth.iter_mut() {
        if is_taken(&c.taken_over, &g.id) {
            continue;
        }
        if let Some(p) = c
            .penetrations
            .iter()
            .find(|p| p.seed == g.seed && p.protocol == g.protocol && p.beta == g.beta)
        {
            g.h_window_n = p.h_n;
            let [top, bottom] = g.band_depth_m;
            let (band, n) = band_mean(&p.depth_m, &p.cap_axial_n, top, bottom);
            if n > 0 && band.is_finite() {
                g.h_n = band;
                g.h_definition = H_BAND.into();
            } else {
                g.h_n = p.h_n;
                g.h_definition = H_WINDOW.into();
            }
        }
    }
}

fn nan_mean(v: impl Iterator<Item = f64>) -> f64 {
    let x: Vec<f64> = v.filter(|x| x.is_finite()).collect();
    mean(&x)
}

/// S of the pooled θ of `runs`, with a percentile-bootstrap interval over runs (seeds).
pub fn pooled_s_ci(thetas: &[&[f64]], level: f64, resamples: usize, seed: u64) -> (f64, f64, f64) {
    let idx: Vec<f64> = (0..thetas.len()).map(|i| i as f64).collect();
    let stat = |sel: &[f64]| {
        let pooled: Vec<f64> = sel
            .iter()
            .flat_map(|&i| thetas[i as usize].iter().copied())
            .collect();
        shape_parameter(&pooled)
    };
    bootstrap_ci(&idx, stat, level, resamples, seed)
}

/// The (x, S) points with x ≤ `x_max` (to a relative 1e-9, so a cell at the limit counts).
fn points_up_to(x: &[f64], s: &[f64], x_max: f64) -> (Vec<f64>, Vec<f64>) {
    (x.iter().zip(s))
        .filter(|(xi, _)| **xi <= x_max * (1.0 + 1e-9))
        .map(|(xi, si)| (*xi, *si))
        .unzip()
}

fn fit_curve(
    beta: f64,
    protocol: &str,
    pts: Vec<(f64, f64, f64, f64)>,
    h_d: f64,
    hd_name: &str,
) -> Curve {
    let mut pts: Vec<_> = pts
        .into_iter()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.1.is_finite())
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let x: Vec<f64> = pts.iter().map(|p| p.0).collect();
    let s: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let two = crate::analysis::fit::two_regime_fit_with_level(&x, &s, LEVEL);
    let (x_max, regime) = match &two {
        Some(t) => (
            t.x_break,
            "x <= break of the two-regime fit (K_b*)".to_string(),
        ),
        None => (
            h_d,
            format!("x <= {hd_name} (two-regime fit needs >= 5 points with >= 4 distinct x)"),
        ),
    };
    let (fx, fy) = points_up_to(&x, &s, x_max);
    let (bx, by) = points_up_to(&x, &s, h_d);
    Curve {
        beta,
        protocol: protocol.into(),
        s_lo: pts.iter().map(|p| p.2).collect(),
        s_hi: pts.iter().map(|p| p.3).collect(),
        x,
        s,
        h_d,
        two_regime: two,
        gamma_fit: power_law_fit(&fx, &fy),
        gamma_x_max: x_max,
        gamma_points: fx.len(),
        gamma_regime: regime,
        gamma_below_h_d_fit: (bx.len() >= 3).then(|| power_law_fit(&bx, &by)).flatten(),
    }
}

/// Cell statistics, curve fits and collapse measures, with the seed-bootstrap intervals of
/// each cell ([`RESAMPLES`]) and of the headline numbers ([`headline::headline`]).
pub fn summarize(c: &Collected) -> Summary {
    let mut s = summarize_with(c, RESAMPLES);
    s.headline = headline::headline(c, &s);
    s
}

/// [`summarize`] with `resamples` bootstrap draws per cell; 0 gives point estimates only (the
/// cells' intervals NaN, no headline), as each draw of the headline bootstrap needs.
pub fn summarize_with(c: &Collected, resamples: usize) -> Summary {
    summarize_view(&c.view(), resamples)
}

/// What a summary reads of a [`Collected`], borrowed: a bootstrap draw lists its runs by
/// reference instead of copying them.
pub struct RunsView<'a> {
    /// Seeds of the plan (a cell's `seeds_planned`).
    pub seeds_planned: usize,
    pub protocols: &'a [String],
    pub betas: &'a [f64],
    pub kbs: &'a [f64],
    pub packings: &'a [PackingRun],
    /// The growth runs; [`Cell::runs`] index this list.
    pub growth: Vec<&'a GrowthRun>,
}

impl Collected {
    /// All of the collection, as a summary reads it.
    pub fn view(&self) -> RunsView<'_> {
        RunsView {
            seeds_planned: self.seeds.len(),
            protocols: &self.protocols,
            betas: &self.betas,
            kbs: &self.kbs,
            packings: &self.packings,
            growth: self.growth.iter().collect(),
        }
    }
}

/// [`summarize_with`] of a view.
pub fn summarize_view(c: &RunsView, resamples: usize) -> Summary {
    let (edges, _) = histogram(&[], -std::f64::consts::PI, std::f64::consts::PI, THETA_BINS);
    let mut sum = Summary {
        hist_edges_rad: edges.clone(),
        ..Default::default()
    };
    for &beta in c.betas {
        for protocol in c.protocols {
            for &kb in c.kbs {
                let cell = cell_stats(c, (beta, protocol, kb), &edges, resamples);
                sum.cells.push(cell);
            }
        }
    }
    for &beta in c.betas {
        curves_at(&mut sum, c, beta);
    }
    sum
}

/// The statistics of the (β, protocol, K_b) cell over the seeds of `c`; `edges` are the θ
/// histogram's bin edges.
fn cell_stats(
    c: &RunsView,
    (beta, protocol, kb): (f64, &String, f64),
    edges: &[f64],
    resamples: usize,
) -> Cell {
    let runs: Vec<usize> = (0..c.growth.len())
        .filter(|&i| {
            let g = &c.growth[i];
            g.beta == beta && &g.protocol == protocol && g.kb_n_m == kb
        })
        .collect();
    let thetas: Vec<&[f64]> = runs
        .iter()
        .map(|&i| c.growth[i].theta_rad.as_slice())
        .collect();
    let pooled: Vec<f64> = thetas.iter().flat_map(|t| t.iter().copied()).collect();
    let key = format!("cell beta={beta:.16e} protocol={protocol} kb={kb:.16e}");
    let phased: Vec<&[Vec<f64>]> = runs
        .iter()
        .map(|&i| c.growth[i].phase_theta_rad.as_slice())
        .collect();
    let (s, lo, hi) = if runs.is_empty() {
        (f64::NAN, f64::NAN, f64::NAN)
    } else if resamples == 0 {
        (pooled_phase_s(&phased), f64::NAN, f64::NAN)
    } else {
        pooled_phase_s_ci(&phased, LEVEL, resamples, fnv1a(key.as_bytes()))
    };
    let mut windows = WindowCounts::default();
    for &i in &runs {
        windows.add(&c.growth[i].windows);
    }
    let per_run_s: Vec<f64> = runs
        .iter()
        .map(|&i| c.growth[i].shape_parameter_rad)
        .filter(|s| s.is_finite())
        .collect();
    let (sm, se) = mean_std_err(&per_run_s);
    let (_, counts) = histogram(&pooled, edges[0], edges[THETA_BINS], THETA_BINS);
    let inside: usize = counts.iter().sum();
    let g = |f: &dyn Fn(&GrowthRun) -> f64| nan_mean(runs.iter().map(|&i| f(c.growth[i])));
    let h_d = g(&|r| r.h_n * r.mean_diameter_m);
    let phi = nan_mean(
        c.packings
            .iter()
            .filter(|p| &p.protocol == protocol && runs.iter().any(|&i| c.growth[i].seed == p.seed))
            .map(|p| p.packing_fraction),
    );
    Cell {
        beta,
        protocol: protocol.clone(),
        kb_n_m: kb,
        seeds_planned: c.seeds_planned,
        emerged: runs.iter().filter(|&&i| c.growth[i].emerged).count(),
        theta_count: pooled.len(),
        windows,
        theta_mean_rad: mean(&pooled),
        s_rad: s,
        s_literal_rad: shape_parameter(&pooled),
        s_lo_rad: lo,
        s_hi_rad: hi,
        s_seed_mean_rad: sm,
        s_seed_stderr_rad: se,
        hist_density: density(edges, &counts),
        hist_counts: counts.iter().map(|&k| k as u64).collect(),
        hist_outside: (pooled.len() - inside) as u64,
        h_mean_n: g(&|r| r.h_n),
        mean_diameter_m: g(&|r| r.mean_diameter_m),
        h_d_n_m: h_d,
        packing_fraction_mean: phi,
        kb_over_h_d: kb / h_d,
        tortuosity_mean: g(&|r| r.tortuosity),
        tip_axial_mean_n: g(&|r| r.tip_axial_mean_n),
        runs,
    }
}

/// The S curves of every protocol at β (and the collapsed one pooling them), with the
/// collapse measures, from the cells already in `sum`.
fn curves_at(sum: &mut Summary, c: &RunsView, beta: f64) {
    let mut norm_curves = Vec::new();
    let mut raw_curves = Vec::new();
    let mut pooled = Vec::new();
    for protocol in c.protocols {
        let cells: Vec<&Cell> = sum
            .cells
            .iter()
            .filter(|k| k.beta == beta && &k.protocol == protocol && !k.runs.is_empty())
            .collect();
        if cells.is_empty() {
            continue;
        }
        let h_d = nan_mean(cells.iter().map(|k| k.h_d_n_m));
        let pts: Vec<_> = cells
            .iter()
            .map(|k| (k.kb_n_m, k.s_rad, k.s_lo_rad, k.s_hi_rad))
            .collect();
        raw_curves.push((
            cells.iter().map(|k| k.kb_n_m).collect::<Vec<_>>(),
            cells.iter().map(|k| k.s_rad).collect::<Vec<_>>(),
        ));
        norm_curves.push((
            cells.iter().map(|k| k.kb_n_m / h_d).collect::<Vec<_>>(),
            cells.iter().map(|k| k.s_rad).collect::<Vec<_>>(),
        ));
        pooled.extend(
            cells
                .iter()
                .map(|k| (k.kb_n_m / h_d, k.s_rad, k.s_lo_rad, k.s_hi_rad)),
        );
        sum.curves
            .push(fit_curve(beta, protocol, pts, h_d, "H<d> of the curve"));
    }
    if !pooled.is_empty() {
        sum.curves
            .push(fit_curve(beta, COLLAPSED, pooled, 1.0, "1 (K_b = H<d>)"));
    }
    sum.collapses.push(Collapse {
        beta,
        curves: norm_curves.len(),
        normalized: collapse_quality(&norm_curves),
        raw: collapse_quality(&raw_curves),
    });
}

/// Reads the folder, writes aggregate.h5, figures, report.md and the XDMF sidecars (not
/// summary.csv: [`summary::summary_csv`]).
pub fn aggregate(dir: &Path) -> Result<(Collected, Summary)> {
    aggregate_with(dir, &mut [])
}

/// [`aggregate`], with the runs the folder lacks taken from `sources` ([`take_over`]).
pub fn aggregate_with(
    dir: &Path,
    sources: &mut [take_over::Source],
) -> Result<(Collected, Summary)> {
    let c = collect_with(dir, sources)?;
    // Temporaries of killed writers: all of them if no runner holds the folder.
    use crate::storage::atomic::{Cleaning, clean_temporaries};
    let lock = exec::lock_folder(dir, None).ok();
    clean_temporaries(
        dir,
        if lock.is_some() {
            Cleaning::All
        } else {
            Cleaning::DeadWriters
        },
    );
    let mut s = summarize(&c);
    s.discretisation = study::Discretisation::load(dir);
    write::write_aggregate(&dir.join(read_back::AGGREGATE_FILE), &c, &s)?;
    let figs = figures::write_figures(&dir.join("figures"), &c, &s)?;
    for g in c.local_growth() {
        xdmf::write_growth_xdmf(&dir.join("runs").join(&g.id))?;
    }
    let thumbs = movie::cell_thumbnails(dir, &c)?;
    report::write_report(dir, &c, &s, &figs, &thumbs)?;
    Ok((c, s))
}

/// How many missing runs the console lists one by one; aggregate.h5's /missing and summary.csv
/// list them all (a partial paper job misses over a thousand), report.md all but the pending.
const MISSING_LISTED: usize = 10;

/// The missing runs counted by kind and status, then the first few one by one.
fn missing_lines(missing: &[MissingRun]) -> Vec<String> {
    if missing.is_empty() {
        return Vec::new();
    }
    let mut counts = std::collections::BTreeMap::<(&str, &str), usize>::new();
    for m in missing {
        *counts
            .entry((m.kind.as_str(), m.status.as_str()))
            .or_default() += 1;
    }
    let by: Vec<String> = counts
        .iter()
        .map(|((kind, status), n)| format!("{n} {kind} {status}"))
        .collect();
    let mut lines = vec![format!("  missing: {}", by.join(", "))];
    for m in missing.iter().take(MISSING_LISTED) {
        lines.push(format!(
            "  missing {} ({}): {} {}",
            m.id, m.kind, m.status, m.reason
        ));
    }
    if missing.len() > MISSING_LISTED {
        lines.push(format!(
            "  ... and {} more (all listed in aggregate.h5 /missing and summary.csv)",
            missing.len() - MISSING_LISTED
        ));
    }
    lines
}

/// What an aggregation tells the user: how many runs it used, what is missing, whether the
/// discretisation error is in the report.
pub fn outcome_lines(dir: &Path, c: &Collected, s: &Summary) -> Vec<String> {
    let mut lines = vec![format!(
        "{}: {} of {} planned runs usable, {} missing",
        dir.join("aggregate.h5").display(),
        c.planned - c.missing.len(),
        c.planned,
        c.missing.len()
    )];
    lines.extend(missing_lines(&c.missing));
    lines.push(match &s.discretisation {
        study::Discretisation::Present(e) => format!(
            "discretisation error at the default settings from {}: |ΔS| = {:.3e} rad, |ΔH|/H = {:.3e} (in report.md)",
            e.path, e.s_error_rad, e.h_relative_error
        ),
        study::Discretisation::Absent => format!(
            "no {} in the folder: the report has no discretisation error; to add it, {}",
            study::STUDY_FILE,
            study::HOW_TO_GET
        ),
        study::Discretisation::Unreadable(m) => {
            format!("warning: {} unreadable: {m}", study::STUDY_FILE)
        }
    });
    lines
}

/// Synthetic runs for the unit tests of the aggregate's modules.
#[cfg(test)]
pub(crate) mod testutil {
    use super::{GrowthRun, MissingRun};
    use crate::analysis::windows::{PHASES, WindowCounts};
    use crate::scenes::grow::StopReason;

    /// Missing run `r{i}`: a packing when `i` is a multiple of `every`, else a growth.
    pub(crate) fn missing(i: usize, every: usize, status: &str) -> MissingRun {
        let kind = if i.is_multiple_of(every) {
            "packing"
        } else {
            "growth"
        };
        MissingRun {
            id: format!("r{i}"),
            kind: kind.into(),
            status: status.into(),
            reason: String::new(),
        }
    }

    /// A run whose bulk θ are ±a (so its S is exactly a, at every window phase).
    pub(crate) fn run(seed: u64, protocol: &str, kb: f64, a: f64, h_n: f64) -> GrowthRun {
        let theta = vec![a, -a, a, -a];
        GrowthRun {
            id: format!("g{seed}{protocol}{kb}"),
            seed,
            protocol: protocol.into(),
            beta: 1.54,
            kb_n_m: kb,
            stop_reason: StopReason::TargetDepth,
            emerged: false,
            self_crossings: 0,
            lid: false,
            line: Vec::new(),
            surface_y_m: 0.0,
            mean_diameter_m: 1e-3,
            phase_theta_rad: vec![theta.clone(); PHASES],
            theta_rad: theta,
            windows: WindowCounts::default(),
            theta_mean_rad: 0.0,
            shape_parameter_rad: a,
            shape_parameter_literal_rad: a,
            shape_parameter_file_rad: a,
            tortuosity: 1.0,
            tip_axial_mean_n: 0.0,
            tip_axial_max_n: 0.0,
            tip_lateral_rms_n: 0.0,
            h_n,
            h_definition: "cap_band".into(),
            h_window_n: h_n,
            band_depth_m: [0.0, 1.0],
            ke_root_share: f64::NAN,
            wall_time_s: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A growth of the folder takes its band H from its test's cap profile (mean of the samples
    /// in its θ band: 0.2 and 0.4 N give 0.3); a growth taken over keeps the H it came with.
    #[test]
    fn band_h_for_the_folder_s_growths_only() {
        let test = PenetrationRun {
            id: "pen".into(),
            seed: 1,
            protocol: "dense".into(),
            beta: 1.54,
            h_n: 0.9,
            h_stderr_n: 0.0,
            h_cap_n: 0.3,
            slope_n_per_m: 0.0,
            depth_m: vec![0.0, 0.4, 0.6, 2.0],
            cap_axial_n: vec![5.0, 0.2, 0.4, 5.0],
            mean_diameter_m: 1e-3,
            wall_time_s: 0.0,
        };
        let mut mine = testutil::run(1, "dense", 1e-5, 0.1, 0.05);
        let mut theirs = testutil::run(1, "dense", 1e-4, 0.1, 0.05);
        for g in [&mut mine, &mut theirs] {
            g.band_depth_m = [0.3, 1.0];
            g.h_definition = H_WINDOW.into();
        }
        let mut c = Collected {
            taken_over: vec![TakenOver {
                id: theirs.id.clone(),
                kind: "growth".into(),
                source: "elsewhere".into(),
            }],
            growth: vec![mine, theirs],
            penetrations: vec![test],
            ..Default::default()
        };
        attach_h(&mut c);
        assert!((c.growth[0].h_n - 0.3).abs() < 1e-15, "{}", c.growth[0].h_n);
        assert_eq!(c.growth[0].h_definition, H_BAND);
        assert_eq!(
            (c.growth[1].h_n, c.growth[1].h_definition.as_str()),
            (0.05, H_WINDOW)
        );
    }

    /// 25 missing runs of two kinds and statuses: one count line per (kind, status) that adds
    /// up to 25, the first MISSING_LISTED one by one, and a line for the rest.
    #[test]
    fn missing_runs_are_counted_and_only_the_first_listed() {
        let run = |i: usize| testutil::missing(i, 5, if i < 3 { "failed" } else { "pending" });
        let missing: Vec<MissingRun> = (0..25).map(run).collect();
        let lines = missing_lines(&missing);
        assert_eq!(lines.len(), 1 + MISSING_LISTED + 1, "{lines:?}");
        let counted: usize = lines[0]
            .trim_start_matches("  missing: ")
            .split(", ")
            .map(|part| part.split(' ').next().unwrap().parse::<usize>().unwrap())
            .sum();
        assert_eq!(counted, 25, "{}", lines[0]);
        assert!(lines[0].contains("1 packing failed") && lines[0].contains("4 packing pending"));
        assert!(lines[0].contains("2 growth failed") && lines[0].contains("18 growth pending"));
        assert!(lines[1].starts_with("  missing r0 (packing)"));
        assert!(
            lines
                .last()
                .unwrap()
                .contains(&format!("and {} more", 25 - MISSING_LISTED))
        );
        assert_eq!(missing_lines(&missing[..2]).len(), 1 + 2);
        assert!(missing_lines(&[]).is_empty());
    }

    #[test]
    fn in_soil_cut_at_surface() {
        let line = vec![[0.0, 1.0], [0.0, -1.0], [1.0, -1.0], [1.0, 1.0], [2.0, 2.0]];
        let (cut, was) = in_soil_part(&line, 0.0);
        assert!(was);
        assert_eq!(cut, vec![[0.0, 1.0], [0.0, -1.0], [1.0, -1.0], [1.0, 0.0]]);
        let (all, was) = in_soil_part(&line[..3], 0.0);
        assert!(!was);
        assert_eq!(all.len(), 3);
    }

    /// S = x^−0.2 up to x = 1, x^−0.6 up to 10, then steeper: over K_b ≤ H⟨d⟩ = 1 the
    /// fixed-range γ is the first slope exactly, whatever the break fit makes of the rest; the
    /// range moves with H⟨d⟩ (x and H⟨d⟩ scaled together give the same γ), and fewer than
    /// three cells in range give no fit.
    #[test]
    fn gamma_below_h_d_fits_exactly_the_cells_up_to_h_d() {
        let s_of = |x: f64| match x {
            x if x <= 1.0 => x.powf(-0.2),
            x if x <= 10.0 => x.powf(-0.6),
            x => 10f64.powf(-0.6) * (x / 10.0).powf(-3.0),
        };
        let pts = |c: f64| -> Vec<(f64, f64, f64, f64)> {
            (-6..=6)
                .map(|k| 10f64.powf(k as f64 / 3.0))
                .map(|x| (c * x, s_of(x), s_of(x), s_of(x)))
                .collect()
        };
        let k = fit_curve(1.54, "dense", pts(1.0), 1.0 + 1e-12, "H");
        let g = k.gamma_below_h_d_fit.expect("7 cells up to H<d>");
        assert!((g.gamma - 0.2).abs() < 1e-12, "{}", g.gamma);
        let scaled = fit_curve(1.54, "dense", pts(3e-5), 3e-5 * (1.0 + 1e-12), "H");
        let gs = scaled.gamma_below_h_d_fit.expect("the same cells");
        assert!((gs.gamma - 0.2).abs() < 1e-9, "{}", gs.gamma);
        let few = fit_curve(1.54, "dense", pts(1.0), 0.03, "H");
        assert!(few.gamma_below_h_d_fit.is_none());
    }

    #[test]
    fn pooled_bootstrap_of_identical_seeds_is_degenerate() {
        let a = [0.1, -0.1, 0.2];
        let (s, lo, hi) = pooled_s_ci(&[&a, &a, &a], 0.95, 200, 1);
        assert!((s - shape_parameter(&a)).abs() < 1e-15);
        assert!((lo - s).abs() < 1e-15 && (hi - s).abs() < 1e-15);
    }
}
