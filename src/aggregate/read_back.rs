//! An aggregate.h5 read back into the [`Collected`] it was written from, so that `rootdem
//! compare` (and the summary, the headline and its bootstrap) works from the shared files alone:
//! collaborators get aggregate.h5, not the gigabytes of run folders, and run folders get
//! deleted. The file keeps every run's θ at every window phase (`/theta_phases`) and the plan's
//! lists in plan order (`/plan`'s attributes), which is all the summary reads of a run; the same
//! folder read either way gives the same summary, bit for bit (tests/compare.rs).
//!
//! Since session 24 the file also keeps each run's centre line (`/lines`, for the figures), each
//! penetration test's cap-force profile (`/penetration_profiles`, from which a growth's band H
//! is taken) and the folder's canonical physics (`/plan` `physics_toml`), so that another
//! folder's aggregation can take its runs over ([`super::take_over`]). In older files these are
//! absent and come back empty (lines, profiles, physics) or NaN (`surface_y_m`).

use super::{Collected, GrowthRun, MissingRun, PackingRun, PenetrationRun, TakenOver, collect};
use crate::analysis::windows::WindowCounts;
use crate::ensemble::exec;
use crate::error::{Error, Result};
use crate::scenes::grow::StopReason;
use crate::storage::h5util::{
    has_attr, read_attr_array, read_attr_str, read_attr_strings, read_attr_u64, read_flat,
    read_strings,
};
use hdf5::Group;
use std::path::Path;

/// The aggregate file of an output or results folder.
pub const AGGREGATE_FILE: &str = "aggregate.h5";

/// What `path` holds, read as a [`Collected`]: an output folder of `rootdem run` (its run
/// files, as `rootdem aggregate` reads them), a folder with an aggregate.h5 but no job.toml (a
/// results folder), or an aggregate.h5 itself. `field` names `path` in errors.
pub fn load(field: &str, path: &Path) -> Result<Collected> {
    if path.is_dir() {
        if path.join(exec::JOB_COPY).exists() {
            return collect(path);
        }
        let agg = path.join(AGGREGATE_FILE);
        if agg.is_file() {
            return from_aggregate(field, &agg);
        }
        return Err(Error::input(
            field,
            path.display(),
            "must be an output folder of rootdem run (with job.toml), a folder with an aggregate.h5, or an aggregate.h5",
        ));
    }
    if path.is_file() {
        return from_aggregate(field, path);
    }
    Err(Error::input(field, path.display(), "does not exist"))
}

/// Reads an aggregate.h5 (see the module docs).
pub fn from_aggregate(field: &str, path: &Path) -> Result<Collected> {
    let f = crate::storage::soil_file::open_checked(path, &["aggregate"])?;
    let older = |what: &str| {
        Error::input(
            field,
            path.display(),
            format!(
                "has no {what}: written by an older rootdem; run `rootdem aggregate` on its run folder again"
            ),
        )
    };
    let plan = f.group("plan").map_err(|_| older("/plan"))?;
    let phases = f
        .group("theta_phases")
        .map_err(|_| older("/theta_phases"))?;
    // The job file (files written before session 20 have none).
    let text_attr = |name: &str| -> Result<String> {
        if has_attr(&plan, name) {
            read_attr_str(&plan, name)
        } else {
            Ok(String::new())
        }
    };
    let mut growth = growth_runs(&f.group("runs")?)?;
    add_phase_theta(&phases, &mut growth)?;
    let mut tests = penetrations(&f.group("penetrations")?)?;
    if let Ok(g) = f.group("lines") {
        add_lines(&g, &mut growth)?;
    }
    if let Ok(g) = f.group("penetration_profiles") {
        add_profiles(&g, &mut tests)?;
    }
    Ok(Collected {
        planned: read_attr_u64(&f, "runs_planned")? as usize,
        seeds: read_attr_array(&plan, "seeds")?,
        protocols: read_attr_strings(&plan, "protocols")?,
        betas: read_attr_array(&plan, "beta")?,
        // /plan stores the growth cells' β only, so an H-only aggregate's plan line has none.
        plan_betas: read_attr_array(&plan, "beta")?,
        kbs: read_attr_array(&plan, "kb_n_m")?,
        growth,
        packings: packings(&f.group("packings")?)?,
        penetrations: tests,
        missing: missing(&f.group("missing")?)?,
        job_toml: text_attr("job_toml")?,
        physics_toml: text_attr("physics_toml")?,
        taken_over: match f.group("taken_over") {
            Ok(g) => taken_over(&g)?,
            Err(_) => Vec::new(),
        },
    })
}

/// The columns of one table group, each checked to have the table's length.
struct Columns<'a> {
    g: &'a Group,
    rows: Option<usize>,
}

impl<'a> Columns<'a> {
    fn new(g: &'a Group) -> Self {
        Columns { g, rows: None }
    }

    fn checked<T>(&mut self, name: &str, v: Vec<T>) -> Result<Vec<T>> {
        match self.rows {
            Some(n) if n != v.len() => Err(Error::Other(format!(
                "{}/{name} has {} rows, the table {n}",
                self.g.name(),
                v.len()
            ))),
            _ => {
                self.rows = Some(v.len());
                Ok(v)
            }
        }
    }

    fn f64(&mut self, name: &str) -> Result<Vec<f64>> {
        let v = read_flat(self.g, name, &[usize::MAX])?;
        self.checked(name, v)
    }

    /// A column added after the table's first layout: NaN in files without it.
    fn f64_or_nan(&mut self, name: &str) -> Result<Vec<f64>> {
        if self.g.link_exists(name) {
            return self.f64(name);
        }
        let rows = self.rows.ok_or_else(|| {
            Error::Other(format!("{}: {name} read before any column", self.g.name()))
        })?;
        Ok(vec![f64::NAN; rows])
    }

    fn u64(&mut self, name: &str) -> Result<Vec<u64>> {
        let v = read_flat(self.g, name, &[usize::MAX])?;
        self.checked(name, v)
    }

    fn str(&mut self, name: &str) -> Result<Vec<String>> {
        let v = read_strings(self.g, name)?;
        self.checked(name, v)
    }
}

/// `/runs`, without the θ (added by [`add_phase_theta`]) and the centre lines ([`add_lines`]).
fn growth_runs(g: &Group) -> Result<Vec<GrowthRun>> {
    let mut c = Columns::new(g);
    let (id, seed, protocol) = (c.str("id")?, c.u64("seed")?, c.str("protocol")?);
    let (beta, kb) = (c.f64("beta")?, c.f64("kb_n_m")?);
    let stop = c.str("stop_reason")?;
    let (emerged, crossings, lid) = (
        c.u64("emerged")?,
        c.u64("self_crossings")?,
        c.u64("surface_lid")?,
    );
    let theta_mean = c.f64("theta_mean_rad")?;
    let (s, s_literal, s_file) = (
        c.f64("shape_parameter_rad")?,
        c.f64("shape_parameter_literal_rad")?,
        c.f64("shape_parameter_file_rad")?,
    );
    let windows = [
        c.u64("windows_counted")?,
        c.u64("windows_excluded_floor")?,
        c.u64("windows_excluded_surface")?,
        c.u64("windows_excluded_wall")?,
    ];
    let tortuosity = c.f64("tortuosity")?;
    let tip = [
        c.f64("tip_axial_force_mean_n")?,
        c.f64("tip_axial_force_max_n")?,
        c.f64("tip_lateral_force_rms_n")?,
    ];
    let (h, h_def, h_window) = (
        c.f64("penetration_resistance_n")?,
        c.str("h_definition")?,
        c.f64("penetration_resistance_window_n")?,
    );
    let band = [
        c.f64("h_band_top_depth_m")?,
        c.f64("h_band_bottom_depth_m")?,
    ];
    let (d, ke, wall) = (
        c.f64("mean_diameter_m")?,
        c.f64("kinetic_energy_root_share")?,
        c.f64("wall_time_s")?,
    );
    let surface = c.f64_or_nan("surface_y_m")?;
    (0..id.len())
        .map(|k| {
            let stop_reason = StopReason::from_name(&stop[k]).ok_or_else(|| {
                Error::Other(format!("{}/stop_reason: unknown {:?}", g.name(), stop[k]))
            })?;
            Ok(GrowthRun {
                id: id[k].clone(),
                seed: seed[k],
                protocol: protocol[k].clone(),
                beta: beta[k],
                kb_n_m: kb[k],
                stop_reason,
                emerged: emerged[k] != 0,
                self_crossings: crossings[k] as usize,
                lid: lid[k] != 0,
                line: Vec::new(),
                surface_y_m: surface[k],
                mean_diameter_m: d[k],
                theta_rad: Vec::new(),
                phase_theta_rad: Vec::new(),
                windows: WindowCounts {
                    counted: windows[0][k] as usize,
                    floor: windows[1][k] as usize,
                    surface: windows[2][k] as usize,
                    wall: windows[3][k] as usize,
                },
                theta_mean_rad: theta_mean[k],
                shape_parameter_rad: s[k],
                shape_parameter_literal_rad: s_literal[k],
                shape_parameter_file_rad: s_file[k],
                tortuosity: tortuosity[k],
                tip_axial_mean_n: tip[0][k],
                tip_axial_max_n: tip[1][k],
                tip_lateral_rms_n: tip[2][k],
                h_n: h[k],
                h_definition: h_def[k].clone(),
                h_window_n: h_window[k],
                band_depth_m: [band[0][k], band[1][k]],
                ke_root_share: ke[k],
                wall_time_s: wall[k],
            })
        })
        .collect()
}

/// Fills each run's θ per window phase from `/theta_phases` (rows by run, phase, then i, as
/// written); phase 0 is also the run's `theta_rad`.
fn add_phase_theta(g: &Group, runs: &mut [GrowthRun]) -> Result<()> {
    let mut c = Columns::new(g);
    let (run, phase, theta) = (c.u64("run")?, c.u64("phase")?, c.f64("theta_rad")?);
    let phases = crate::analysis::windows::PHASES;
    for r in runs.iter_mut() {
        r.phase_theta_rad = vec![Vec::new(); phases];
    }
    for k in 0..run.len() {
        let (i, p) = (run[k] as usize, phase[k] as usize);
        let Some(r) = runs.get_mut(i).filter(|_| p < phases) else {
            return Err(Error::Other(format!(
                "{}: row {k} names run {i} phase {p}, the file has {} runs and {phases} phases",
                g.name(),
                runs.len()
            )));
        };
        r.phase_theta_rad[p].push(theta[k]);
    }
    for r in runs.iter_mut() {
        r.theta_rad = r.phase_theta_rad[0].clone();
    }
    Ok(())
}

/// The row index of `what` in a table of `len` rows, or an error naming the long table's row.
fn row_of(g: &Group, k: usize, i: u64, len: usize, what: &str) -> Result<usize> {
    let i = i as usize;
    if i < len {
        return Ok(i);
    }
    Err(Error::Other(format!(
        "{}: row {k} names {what} {i}, the file has {len}",
        g.name()
    )))
}

/// Fills each run's centre line from `/lines` (rows by run, points from the top).
fn add_lines(g: &Group, runs: &mut [GrowthRun]) -> Result<()> {
    let mut c = Columns::new(g);
    let (run, x, y) = (c.u64("run")?, c.f64("x_m")?, c.f64("y_m")?);
    for k in 0..run.len() {
        let i = row_of(g, k, run[k], runs.len(), "run")?;
        runs[i].line.push([x[k], y[k]]);
    }
    Ok(())
}

/// Fills each test's cap-force profile from `/penetration_profiles` (rows by test).
fn add_profiles(g: &Group, tests: &mut [PenetrationRun]) -> Result<()> {
    let mut c = Columns::new(g);
    let (test, depth, cap) = (
        c.u64("test")?,
        c.f64("depth_m")?,
        c.f64("cap_axial_force_n")?,
    );
    for k in 0..test.len() {
        let i = row_of(g, k, test[k], tests.len(), "test")?;
        tests[i].depth_m.push(depth[k]);
        tests[i].cap_axial_n.push(cap[k]);
    }
    Ok(())
}

fn taken_over(g: &Group) -> Result<Vec<TakenOver>> {
    let mut c = Columns::new(g);
    let (id, kind, source) = (c.str("id")?, c.str("kind")?, c.str("source")?);
    Ok((0..id.len())
        .map(|k| TakenOver {
            id: id[k].clone(),
            kind: kind[k].clone(),
            source: source[k].clone(),
        })
        .collect())
}

fn packings(g: &Group) -> Result<Vec<PackingRun>> {
    let mut c = Columns::new(g);
    let (id, seed, protocol) = (c.str("id")?, c.u64("seed")?, c.str("protocol")?);
    let (phi, d, wall) = (
        c.f64("packing_fraction")?,
        c.f64("mean_diameter_m")?,
        c.f64("wall_time_s")?,
    );
    Ok((0..id.len())
        .map(|k| PackingRun {
            id: id[k].clone(),
            seed: seed[k],
            protocol: protocol[k].clone(),
            packing_fraction: phi[k],
            mean_diameter_m: d[k],
            wall_time_s: wall[k],
        })
        .collect())
}

fn penetrations(g: &Group) -> Result<Vec<PenetrationRun>> {
    let mut c = Columns::new(g);
    let (id, seed, protocol) = (c.str("id")?, c.u64("seed")?, c.str("protocol")?);
    let beta = c.f64("beta")?;
    let (h, se, cap, slope) = (
        c.f64("penetration_resistance_n")?,
        c.f64("penetration_resistance_stderr_n")?,
        c.f64("penetration_resistance_cap_n")?,
        c.f64("force_depth_slope_n_per_m")?,
    );
    let (d, wall) = (c.f64("mean_diameter_m")?, c.f64("wall_time_s")?);
    Ok((0..id.len())
        .map(|k| PenetrationRun {
            id: id[k].clone(),
            seed: seed[k],
            protocol: protocol[k].clone(),
            beta: beta[k],
            h_n: h[k],
            h_stderr_n: se[k],
            h_cap_n: cap[k],
            slope_n_per_m: slope[k],
            depth_m: Vec::new(),
            cap_axial_n: Vec::new(),
            mean_diameter_m: d[k],
            wall_time_s: wall[k],
        })
        .collect())
}

fn missing(g: &Group) -> Result<Vec<MissingRun>> {
    let mut c = Columns::new(g);
    let (id, kind, status, reason) = (
        c.str("id")?,
        c.str("kind")?,
        c.str("status")?,
        c.str("reason")?,
    );
    Ok((0..id.len())
        .map(|k| MissingRun {
            id: id[k].clone(),
            kind: kind[k].clone(),
            status: status[k].clone(),
            reason: reason[k].clone(),
        })
        .collect())
}
