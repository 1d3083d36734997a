//! The column tables of the aggregate's records (aggregate.h5's groups, data_schema.md
//! "Aggregate file"): each record type lists its columns once, with unit and description.

use super::headline::{BetaContrast, CollapseHeadline, CurveHeadline, Estimate, PhiTrend};
use super::study::{HGroup, t_half_width};
use super::*;
use crate::analysis::fit::TwoRegimeFit;
use crate::storage::table::{Column, Table};

/// The run id, seed and protocol columns every run table starts with.
fn run_key<T: 'static>(
    id: fn(&T) -> &String,
    seed: fn(&T) -> u64,
    protocol: fn(&T) -> &String,
) -> Vec<Column<T>> {
    vec![
        Column::str("id", "run id", move |x| id(x).clone()),
        Column::u64("seed", "seed", seed),
        Column::str("protocol", "packing protocol", move |x| protocol(x).clone()),
    ]
}

/// Phase-0 windows counted and excluded with the reason, and the excluded share.
fn window_columns<T: 'static>(w: fn(&T) -> WindowCounts) -> Vec<Column<T>> {
    vec![
        Column::u64(
            "windows_counted",
            "θ windows in the bulk (phase 0)",
            move |x| w(x).counted as u64,
        ),
        Column::u64(
            "windows_excluded_floor",
            "windows within d_max + R_r of the floor",
            move |x| w(x).floor as u64,
        ),
        Column::u64(
            "windows_excluded_surface",
            "windows within d_max + R_r of the free surface",
            move |x| w(x).surface as u64,
        ),
        Column::u64(
            "windows_excluded_wall",
            "windows within d_max + R_r of a side wall",
            move |x| w(x).wall as u64,
        ),
        Column::f64(
            "windows_excluded_share",
            "1",
            "excluded / all phase-0 windows",
            move |x| w(x).excluded_share(),
        ),
    ]
}

const WALL_TIME: &str = "run time (manifest)";

impl Table for MissingRun {
    fn columns() -> Vec<Column<Self>> {
        vec![
            Column::str("id", "run id", |x: &Self| x.id.clone()),
            Column::str("kind", "packing, penetration or growth", |x: &Self| {
                x.kind.clone()
            }),
            Column::str(
                "status",
                "pending, running, interrupted, failed, unreadable",
                |x: &Self| x.status.clone(),
            ),
            Column::str("reason", "manifest reason or read error", |x: &Self| {
                x.reason.clone()
            }),
        ]
    }
}

impl Table for PackingRun {
    fn columns() -> Vec<Column<Self>> {
        let mut c = run_key(|x: &Self| &x.id, |x| x.seed, |x| &x.protocol);
        c.extend([
            Column::f64("packing_fraction", "1", "Φ", |x: &Self| x.packing_fraction),
            Column::f64("mean_diameter_m", "m", "⟨d⟩", |x: &Self| {
                x.mean_diameter_m
            }),
            Column::f64("wall_time_s", "s", WALL_TIME, |x: &Self| x.wall_time_s),
        ]);
        c
    }
}

impl Table for PenetrationRun {
    fn columns() -> Vec<Column<Self>> {
        let mut c = run_key(|x: &Self| &x.id, |x| x.seed, |x| &x.protocol);
        c.extend([
            Column::f64("beta", "1", "β", |x: &Self| x.beta),
            Column::f64(
                "penetration_resistance_n",
                "N",
                "window H: total rod force over the steady window",
                |x: &Self| x.h_n,
            ),
            Column::f64(
                "penetration_resistance_cap_n",
                "N",
                "cap force over the steady window (NaN without a cap profile)",
                |x: &Self| x.h_cap_n,
            ),
            Column::f64(
                "force_depth_slope_n_per_m",
                "N/m",
                "least-squares slope of the total force against depth over the window",
                |x: &Self| x.slope_n_per_m,
            ),
            Column::f64(
                "penetration_resistance_stderr_n",
                "N",
                "standard error of H",
                |x: &Self| x.h_stderr_n,
            ),
            Column::f64("mean_diameter_m", "m", "⟨d⟩", |x: &Self| {
                x.mean_diameter_m
            }),
            Column::f64(
                "h_times_mean_diameter_n_m",
                "N m",
                "H⟨d⟩",
                |x: &Self| x.h_n * x.mean_diameter_m,
            ),
            Column::f64("wall_time_s", "s", WALL_TIME, |x: &Self| x.wall_time_s),
        ]);
        c
    }
}

impl Table for GrowthRun {
    fn columns() -> Vec<Column<Self>> {
        let mut c = run_key(|x: &Self| &x.id, |x| x.seed, |x| &x.protocol);
        c.extend([
            Column::f64("beta", "1", "β", |x: &Self| x.beta),
            Column::f64("kb_n_m", "N m/rad", "K_b", |x: &Self| x.kb_n_m),
            Column::str("stop_reason", "why the growth stopped", |x: &Self| {
                x.stop_reason.name().to_string()
            }),
            Column::u64("emerged", "1 = line cut at the soil surface", |x: &Self| {
                x.emerged as u64
            }),
            Column::u64(
                "self_crossings",
                "places where the grown line crosses itself (no root-root contact in the model)",
                |x: &Self| x.self_crossings as u64,
            ),
            Column::u64(
                "surface_lid",
                "1 = grown under the root-only surface lid (surface_lid = true)",
                |x: &Self| x.lid as u64,
            ),
            Column::u64("theta_count", "number of θ_i", |x: &Self| {
                x.theta_rad.len() as u64
            }),
            Column::f64("theta_mean_rad", "rad", "⟨θ⟩", |x: &Self| {
                x.theta_mean_rad
            }),
            Column::f64(
                "shape_parameter_rad",
                "rad",
                "phase-averaged S of the in-soil bulk θ_i (the headline)",
                |x: &Self| x.shape_parameter_rad,
            ),
            Column::f64(
                "shape_parameter_literal_rad",
                "rad",
                "S of the bulk θ_i of the paper's grid (phase 0)",
                |x: &Self| x.shape_parameter_literal_rad,
            ),
        ]);
        c.extend(window_columns(|x: &Self| x.windows));
        c.extend([
            Column::f64(
                "shape_parameter_file_rad",
                "rad",
                "S of the whole grown line (growth file /results)",
                |x: &Self| x.shape_parameter_file_rad,
            ),
            Column::f64(
                "tortuosity",
                "1",
                "arc length / end-to-end distance of the in-soil line",
                |x: &Self| x.tortuosity,
            ),
            Column::f64(
                "tip_axial_force_mean_n",
                "N",
                "mean of /tip_force/axial",
                |x: &Self| x.tip_axial_mean_n,
            ),
            Column::f64(
                "tip_axial_force_max_n",
                "N",
                "max of /tip_force/axial",
                |x: &Self| x.tip_axial_max_n,
            ),
            Column::f64(
                "tip_lateral_force_rms_n",
                "N",
                "rms of /tip_force/lateral",
                |x: &Self| x.tip_lateral_rms_n,
            ),
            Column::f64(
                "penetration_resistance_n",
                "N",
                "the H that normalises K_b (h_definition): cap force of the run's packing and β over the depth band of its counted θ windows",
                |x: &Self| x.h_n,
            ),
            Column::str(
                "h_definition",
                "cap_band (cap force over the θ band) or window (fallback: the window H)",
                |x: &Self| x.h_definition.clone(),
            ),
            Column::f64(
                "penetration_resistance_window_n",
                "N",
                "window H of the same penetration test, for comparison",
                |x: &Self| x.h_window_n,
            ),
            Column::f64(
                "h_band_top_depth_m",
                "m",
                "top of the depth band of the counted θ windows (below the surface)",
                |x: &Self| x.band_depth_m[0],
            ),
            Column::f64(
                "h_band_bottom_depth_m",
                "m",
                "bottom of that band",
                |x: &Self| x.band_depth_m[1],
            ),
            Column::f64("mean_diameter_m", "m", "⟨d⟩ = θ window", |x: &Self| {
                x.mean_diameter_m
            }),
            Column::f64(
                "surface_y_m",
                "m",
                "free-surface height of the run's packing (growth file /run): the depth origin of /lines",
                |x: &Self| x.surface_y_m,
            ),
            Column::f64("kb_over_h_d", "1", "K_b/(H⟨d⟩)", |x: &Self| {
                x.kb_n_m / (x.h_n * x.mean_diameter_m)
            }),
            Column::f64(
                "kinetic_energy_root_share",
                "1",
                "Σ_t KE_root / Σ_t (KE_root + KE_grains) over the growth file's /energy samples",
                |x: &Self| x.ke_root_share,
            ),
            Column::f64("wall_time_s", "s", WALL_TIME, |x: &Self| x.wall_time_s),
        ]);
        c
    }
}

/// One θ_i of a run at one window phase: a row of `/theta_phases` (long format), from which
/// a reader recomputes the phase-averaged S of any set of runs exactly.
pub struct PhaseThetaRow {
    /// Row of /runs.
    pub run: usize,
    /// Window phase k (the grid shifted by k⟨d⟩/PHASES; 0 is the paper's grid, /theta).
    pub phase: usize,
    /// i along the run's centre line at that phase.
    pub index: usize,
    pub theta_rad: f64,
}

impl PhaseThetaRow {
    /// Every θ_i of every phase of every run: runs in order, then phases, then i.
    pub fn all(runs: &[GrowthRun]) -> Vec<PhaseThetaRow> {
        let mut rows = Vec::new();
        for (run, x) in runs.iter().enumerate() {
            for (phase, theta) in x.phase_theta_rad.iter().enumerate() {
                rows.extend(
                    theta
                        .iter()
                        .enumerate()
                        .map(|(index, &theta_rad)| PhaseThetaRow {
                            run,
                            phase,
                            index,
                            theta_rad,
                        }),
                );
            }
        }
        rows
    }
}

impl Table for PhaseThetaRow {
    fn columns() -> Vec<Column<Self>> {
        vec![
            Column::u64("run", "row of /runs", |x: &Self| x.run as u64),
            Column::u64(
                "phase",
                "window phase k: grid shifted by k⟨d⟩/8 (0 = the paper's grid, as /theta)",
                |x: &Self| x.phase as u64,
            ),
            Column::u64(
                "index",
                "i of θ_i at that phase (from the top)",
                |x: &Self| x.index as u64,
            ),
            Column::f64("theta_rad", "rad", "re-direction angle θ_i", |x: &Self| {
                x.theta_rad
            }),
        ]
    }
}

/// One point of a run's in-soil centre line: a row of `/lines` (long format), so that the
/// trajectory figures can be drawn from aggregate.h5 alone.
pub struct LineRow {
    /// Row of /runs.
    pub run: usize,
    pub x_m: f64,
    pub y_m: f64,
}

impl LineRow {
    /// Every point of every run's line, runs in order, then from the top.
    pub fn all(runs: &[GrowthRun]) -> Vec<LineRow> {
        let rows = runs.iter().enumerate().flat_map(|(run, g)| {
            g.line.iter().map(move |p| LineRow {
                run,
                x_m: p[0],
                y_m: p[1],
            })
        });
        rows.collect()
    }
}

impl Table for LineRow {
    fn columns() -> Vec<Column<Self>> {
        vec![
            Column::u64("run", "row of /runs", |x: &Self| x.run as u64),
            Column::f64("x_m", "m", "centre-line point, x", |x: &Self| x.x_m),
            Column::f64("y_m", "m", "centre-line point, y (up)", |x: &Self| x.y_m),
        ]
    }
}

/// One sample of a penetration test's cap-force profile: a row of `/penetration_profiles`,
/// from which each growth's H over its own θ band is taken.
pub struct ProfileRow {
    /// Row of /penetrations.
    pub test: usize,
    pub depth_m: f64,
    pub cap_axial_n: f64,
}

impl ProfileRow {
    /// Every sample of every test, tests in order, then by depth as recorded.
    pub fn all(tests: &[PenetrationRun]) -> Vec<ProfileRow> {
        let rows = tests.iter().enumerate().flat_map(|(test, p)| {
            p.depth_m
                .iter()
                .zip(&p.cap_axial_n)
                .map(move |(&depth_m, &cap_axial_n)| ProfileRow {
                    test,
                    depth_m,
                    cap_axial_n,
                })
        });
        rows.collect()
    }
}

impl Table for ProfileRow {
    fn columns() -> Vec<Column<Self>> {
        vec![
            Column::u64("test", "row of /penetrations", |x: &Self| x.test as u64),
            Column::f64("depth_m", "m", "cap depth below the surface", |x: &Self| {
                x.depth_m
            }),
            Column::f64(
                "cap_axial_force_n",
                "N",
                "axial force on the rod's cap at that depth",
                |x: &Self| x.cap_axial_n,
            ),
        ]
    }
}

impl Table for TakenOver {
    fn columns() -> Vec<Column<Self>> {
        vec![
            Column::str("id", "run id", |x: &Self| x.id.clone()),
            Column::str("kind", "packing, penetration or growth", |x: &Self| {
                x.kind.clone()
            }),
            Column::str(
                "source",
                "the aggregate file (or folder) it was taken from, as given to --from",
                |x: &Self| x.source.clone(),
            ),
        ]
    }
}

/// One θ_i of a run: a row of `/theta` (long format).
pub struct ThetaRow {
    /// Row of /runs.
    pub run: usize,
    pub id: String,
    /// i along the run's centre line.
    pub index: usize,
    pub theta_rad: f64,
}

impl ThetaRow {
    /// Every θ_i of every run, runs in order.
    pub fn all(runs: &[GrowthRun]) -> Vec<ThetaRow> {
        runs.iter()
            .enumerate()
            .flat_map(|(k, x)| {
                x.theta_rad
                    .iter()
                    .enumerate()
                    .map(move |(i, &th)| ThetaRow {
                        run: k,
                        id: x.id.clone(),
                        index: i,
                        theta_rad: th,
                    })
            })
            .collect()
    }
}

impl Table for ThetaRow {
    fn columns() -> Vec<Column<Self>> {
        vec![
            Column::u64("run", "row of /runs", |x: &Self| x.run as u64),
            Column::str("id", "run id", |x: &Self| x.id.clone()),
            Column::u64(
                "index",
                "i of θ_i along the run's centre line (from the top)",
                |x: &Self| x.index as u64,
            ),
            Column::f64("theta_rad", "rad", "re-direction angle θ_i", |x: &Self| {
                x.theta_rad
            }),
        ]
    }
}

impl Table for Cell {
    fn columns() -> Vec<Column<Self>> {
        let mut c = vec![
            Column::f64("beta", "1", "β", |x: &Self| x.beta),
            Column::str("protocol", "packing protocol", |x: &Self| {
                x.protocol.clone()
            }),
            Column::f64("kb_n_m", "N m/rad", "K_b", |x: &Self| x.kb_n_m),
            Column::u64("seeds", "finished seeds (runs) in the cell", |x: &Self| {
                x.runs.len() as u64
            }),
            Column::u64("seeds_planned", "planned seeds", |x: &Self| {
                x.seeds_planned as u64
            }),
            Column::u64(
                "emerged_count",
                "runs that emerged from the surface",
                |x: &Self| x.emerged as u64,
            ),
            Column::u64("theta_count", "pooled θ_i", |x: &Self| {
                x.theta_count as u64
            }),
            Column::f64(
                "theta_mean_rad",
                "rad",
                "mean of the pooled θ",
                |x: &Self| x.theta_mean_rad,
            ),
            Column::f64(
                "shape_parameter_rad",
                "rad",
                "phase-averaged S of the pooled bulk θ (the headline)",
                |x: &Self| x.s_rad,
            ),
            Column::f64(
                "shape_parameter_literal_rad",
                "rad",
                "S of the pooled bulk θ of the paper's grid (phase 0)",
                |x: &Self| x.s_literal_rad,
            ),
        ];
        c.extend(window_columns(|x: &Self| x.windows));
        c.extend([
            Column::f64(
                "shape_parameter_lo_rad",
                "rad",
                "bootstrap lower bound (confidence_level); NaN below 5 seeds",
                |x: &Self| x.s_lo_rad,
            ),
            Column::f64(
                "shape_parameter_hi_rad",
                "rad",
                "bootstrap upper bound",
                |x: &Self| x.s_hi_rad,
            ),
            Column::f64(
                "shape_parameter_seed_mean_rad",
                "rad",
                "mean over seeds of the per-run S",
                |x: &Self| x.s_seed_mean_rad,
            ),
            Column::f64(
                "shape_parameter_seed_stderr_rad",
                "rad",
                "its standard error",
                |x: &Self| x.s_seed_stderr_rad,
            ),
            Column::f64(
                "penetration_resistance_mean_n",
                "N",
                "mean H of the cell's packings",
                |x: &Self| x.h_mean_n,
            ),
            Column::f64("mean_diameter_m", "m", "mean ⟨d⟩", |x: &Self| {
                x.mean_diameter_m
            }),
            Column::f64(
                "h_times_mean_diameter_n_m",
                "N m",
                "mean over packings of H⟨d⟩",
                |x: &Self| x.h_d_n_m,
            ),
            Column::f64("kb_over_h_d", "1", "K_b / H⟨d⟩", |x: &Self| x.kb_over_h_d),
            Column::f64(
                "packing_fraction_mean",
                "1",
                "mean Φ of the cell's packings",
                |x: &Self| x.packing_fraction_mean,
            ),
            Column::f64("tortuosity_mean", "1", "mean tortuosity", |x: &Self| {
                x.tortuosity_mean
            }),
            Column::f64(
                "tip_axial_force_mean_n",
                "N",
                "mean over runs of the mean tip axial force",
                |x: &Self| x.tip_axial_mean_n,
            ),
            Column::f64(
                "shape_parameter_statistical_half_width_rad",
                "rad",
                "half-width of the bootstrap interval of S (to compare with /discretisation s_discretisation_error_rad)",
                |k: &Self| 0.5 * (k.s_hi_rad - k.s_lo_rad),
            ),
            Column::u64(
                "hist_outside",
                "θ outside [−π, π], not in the histogram",
                |x: &Self| x.hist_outside,
            ),
        ]);
        c
    }
}

/// One histogram bin of a cell: a row of `/p_theta` (long format).
pub struct PThetaRow {
    /// Row of /cells.
    pub cell: usize,
    pub beta: f64,
    pub protocol: String,
    pub kb_n_m: f64,
    pub bin: usize,
    pub lo_rad: f64,
    pub hi_rad: f64,
    pub count: u64,
    pub density: f64,
}

impl PThetaRow {
    /// Every bin of every cell, cells in order.
    pub fn all(s: &Summary) -> Vec<PThetaRow> {
        let e = &s.hist_edges_rad;
        s.cells
            .iter()
            .enumerate()
            .flat_map(|(k, c)| {
                (0..THETA_BINS).map(move |b| PThetaRow {
                    cell: k,
                    beta: c.beta,
                    protocol: c.protocol.clone(),
                    kb_n_m: c.kb_n_m,
                    bin: b,
                    lo_rad: e[b],
                    hi_rad: e[b + 1],
                    count: c.hist_counts[b],
                    density: c.hist_density[b],
                })
            })
            .collect()
    }
}

impl Table for PThetaRow {
    fn columns() -> Vec<Column<Self>> {
        vec![
            Column::u64("cell", "row of /cells", |x: &Self| x.cell as u64),
            Column::f64("beta", "1", "β", |x: &Self| x.beta),
            Column::str("protocol", "protocol", |x: &Self| x.protocol.clone()),
            Column::f64("kb_n_m", "N m/rad", "K_b", |x: &Self| x.kb_n_m),
            Column::u64("bin", "bin index", |x: &Self| x.bin as u64),
            Column::f64(
                "theta_lo_rad",
                "rad",
                "bin lower edge (bins over [−π, π])",
                |x: &Self| x.lo_rad,
            ),
            Column::f64("theta_hi_rad", "rad", "bin upper edge", |x: &Self| x.hi_rad),
            Column::u64("count", "pooled θ count in the bin", |x: &Self| x.count),
            Column::f64(
                "density",
                "1/rad",
                "P(θ): count / (N_inside · bin width); NaN for an empty cell",
                |x: &Self| x.density,
            ),
        ]
    }
}

/// NaN for a fit that does not exist.
fn opt(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

/// x is K_b (N m/rad) on a protocol's curve and K_b/(H⟨d⟩) (1) on a collapsed one: each
/// quantity of x gets both columns, so every column has one unit (NaN where it does not apply).
fn raw(x: &Curve, v: f64) -> f64 {
    if x.protocol == COLLAPSED { f64::NAN } else { v }
}

fn norm(x: &Curve, v: f64) -> f64 {
    v / x.h_d
}

impl Table for Curve {
    fn columns() -> Vec<Column<Self>> {
        let mut c = vec![
            Column::f64("beta", "1", "β", |x: &Self| x.beta),
            Column::str(
                "protocol",
                "protocol, or 'collapsed' = all protocols against K_b/(H⟨d⟩)",
                |x: &Self| x.protocol.clone(),
            ),
            Column::u64("points", "cells with S > 0 on the curve", |x: &Self| {
                x.x.len() as u64
            }),
            Column::f64(
                "h_times_mean_diameter_n_m",
                "N m",
                "H⟨d⟩ of the curve (1 for collapsed: x is already normalised)",
                |x: &Self| x.h_d,
            ),
            Column::f64(
                "gamma",
                "1",
                "γ of S ∝ x^−γ below the break",
                |x: &Self| opt(x.gamma_fit.map(|g| g.gamma)),
            ),
            Column::f64("gamma_lo", "1", "Student-t lower bound", |x: &Self| {
                opt(x.gamma_fit.map(|g| g.gamma_ci(LEVEL).0))
            }),
            Column::f64("gamma_hi", "1", "Student-t upper bound", |x: &Self| {
                opt(x.gamma_fit.map(|g| g.gamma_ci(LEVEL).1))
            }),
            Column::u64("gamma_points", "points in the γ fit", |x: &Self| {
                x.gamma_points as u64
            }),
            Column::f64(
                "gamma_kb_max_n_m",
                "N m/rad",
                "the γ fit uses K_b <= this (NaN on collapsed rows)",
                |x: &Self| raw(x, x.gamma_x_max),
            ),
            Column::f64(
                "gamma_x_max_over_h_d",
                "1",
                "the γ fit uses K_b/(H⟨d⟩) <= this",
                |x: &Self| norm(x, x.gamma_x_max),
            ),
            Column::str(
                "gamma_regime",
                "how the fit range was chosen",
                |x: &Self| x.gamma_regime.clone(),
            ),
            Column::f64(
                "gamma_below_h_d",
                "1",
                "γ of S ∝ x^−γ over the fixed range K_b ≤ H⟨d⟩ (x ≤ 1 collapsed)",
                |x: &Self| opt(x.gamma_below_h_d_fit.map(|g| g.gamma)),
            ),
            Column::f64(
                "gamma_below_h_d_lo",
                "1",
                "Student-t lower bound",
                |x: &Self| opt(x.gamma_below_h_d_fit.map(|g| g.gamma_ci(LEVEL).0)),
            ),
            Column::f64(
                "gamma_below_h_d_hi",
                "1",
                "Student-t upper bound",
                |x: &Self| opt(x.gamma_below_h_d_fit.map(|g| g.gamma_ci(LEVEL).1)),
            ),
        ];
        type Pick = fn(&TwoRegimeFit) -> f64;
        let picks: [(&str, Pick, &str); 3] = [
            ("", |t| t.x_break, "break of the two-regime fit"),
            (
                "_lo",
                |t| t.x_break_lo,
                "profile interval lower bound of the break",
            ),
            (
                "_hi",
                |t| t.x_break_hi,
                "profile interval upper bound of the break",
            ),
        ];
        for (suffix, pick, what) in picks {
            c.push(Column::f64(
                format!("kb_star{suffix}_n_m"),
                "N m/rad",
                format!("K_b*: {what} (NaN on collapsed rows)"),
                move |x: &Self| raw(x, opt(x.two_regime.map(|t| pick(&t)))),
            ));
            c.push(Column::f64(
                format!("kb_star_over_h_d{suffix}"),
                "1",
                format!("K_b*/(H⟨d⟩): {what} (paper: ≈ 1)"),
                move |x: &Self| norm(x, opt(x.two_regime.map(|t| pick(&t)))),
            ));
        }
        c
    }
}

impl Table for Collapse {
    fn columns() -> Vec<Column<Self>> {
        vec![
            Column::f64("beta", "1", "β", |x: &Self| x.beta),
            Column::u64("curves", "protocol curves compared", |x: &Self| {
                x.curves as u64
            }),
            Column::f64(
                "quality_normalized",
                "1",
                "analysis::fit::collapse_quality of S vs K_b/(H⟨d⟩) (mean squared ln-distance; 0 = perfect)",
                |x: &Self| x.normalized,
            ),
            Column::f64(
                "quality_raw",
                "1",
                "the same for S vs raw K_b",
                |x: &Self| x.raw,
            ),
        ]
    }
}

/// The H groups of `/discretisation`; `h_discretisation_n` needs the study, so the writer
/// adds it.
impl Table for HGroup {
    fn columns() -> Vec<Column<Self>> {
        vec![
            Column::f64(
                "h_beta",
                "1",
                "β of each (β, protocol) H group",
                |h: &Self| h.beta,
            ),
            Column::str("h_protocol", "protocol of the group", |h: &Self| {
                h.protocol.clone()
            }),
            Column::u64("h_tests", "penetration tests in the group", |h: &Self| {
                h.n as u64
            }),
            Column::f64("h_mean_n", "N", "mean H over seeds", |h: &Self| h.h_mean_n),
            Column::f64(
                "h_statistical_half_width_n",
                "N",
                "half-width of the Student-t interval (confidence_level) of the mean H over seeds",
                |h: &Self| t_half_width(h.h_seed_stderr_n, h.n, LEVEL),
            ),
            Column::f64(
                "h_cap_mean_n",
                "N",
                "mean over seeds of the cap force over the window (NaN without cap profiles)",
                |h: &Self| h.h_cap_mean_n,
            ),
            Column::f64(
                "h_cap_statistical_half_width_n",
                "N",
                "half-width of the Student-t interval (confidence_level) of h_cap_mean_n",
                |h: &Self| t_half_width(h.h_cap_seed_stderr_n, h.cap_n, LEVEL),
            ),
        ]
    }
}

/// Four columns of an [`Estimate`]: `<name>`, `<name>_lo`, `<name>_hi` (95 % seed-bootstrap
/// percentile interval) and `<name>_undefined_draws`.
fn estimate_columns<T: 'static>(
    name: &str,
    unit: &'static str,
    description: &str,
    get: fn(&T) -> Estimate,
) -> Vec<Column<T>> {
    vec![
        Column::f64(name, unit, description, move |x: &T| get(x).value),
        Column::f64(
            format!("{name}_lo"),
            unit,
            "lower end of the 95 % percentile interval of the seed bootstrap",
            move |x: &T| get(x).lo,
        ),
        Column::f64(
            format!("{name}_hi"),
            unit,
            "upper end of the 95 % percentile interval of the seed bootstrap",
            move |x: &T| get(x).hi,
        ),
        Column::u64(
            format!("{name}_undefined_draws"),
            "bootstrap draws in which the number was undefined (left out of the interval)",
            move |x: &T| get(x).undefined as u64,
        ),
    ]
}

impl Table for CurveHeadline {
    fn columns() -> Vec<Column<Self>> {
        let mut c = vec![
            Column::f64("beta", "1", "β", |x: &Self| x.beta),
            Column::str(
                "curve",
                "protocol, or 'collapsed' (x = K_b/(H⟨d⟩))",
                |x: &Self| x.curve.clone(),
            ),
        ];
        c.extend(estimate_columns(
            "gamma",
            "1",
            "γ of S ∝ x^-γ below the break (aggregate::headline)",
            |x: &Self| x.gamma,
        ));
        c.extend(estimate_columns(
            "gamma_below_h_d",
            "1",
            "γ of S ∝ x^-γ over the fixed range K_b ≤ H⟨d⟩ (x ≤ 1 collapsed), the same for every curve",
            |x: &Self| x.gamma_below_h_d,
        ));
        c.extend(estimate_columns(
            "kb_star_over_h_d",
            "1",
            "break of the two-regime fit over the curve's H⟨d⟩",
            |x: &Self| x.kb_star_over_h_d,
        ));
        c.extend(estimate_columns(
            "straight_kb_n_m",
            "N m",
            "K_b where S falls below s_straight_rad for good (NaN on collapsed rows)",
            |x: &Self| {
                if x.curve == COLLAPSED {
                    Estimate::default()
                } else {
                    x.straight_x
                }
            },
        ));
        c.extend(estimate_columns(
            "straight_over_h_d",
            "1",
            "the same in K_b/(H⟨d⟩)",
            |x: &Self| x.straight_over_h_d,
        ));
        c
    }
}

impl Table for PhiTrend {
    fn columns() -> Vec<Column<Self>> {
        let mut c = vec![
            Column::f64("beta", "1", "β", |x: &Self| x.beta),
            Column::f64("kb_n_m", "N m", "K_b (NaN: mean over K_b)", |x: &Self| {
                x.kb_n_m
            }),
            Column::str("dense", "protocol with the highest mean Φ", |x: &Self| {
                x.dense.clone()
            }),
            Column::str("loose", "protocol with the lowest mean Φ", |x: &Self| {
                x.loose.clone()
            }),
            Column::f64("phi_dense", "1", "mean Φ of `dense`", |x: &Self| {
                x.phi_dense
            }),
            Column::f64("phi_loose", "1", "mean Φ of `loose`", |x: &Self| {
                x.phi_loose
            }),
        ];
        c.extend(estimate_columns(
            "delta_s_rad",
            "rad",
            "S(dense) − S(loose) (phase-averaged S of the cells)",
            |x: &Self| x.delta_s_rad,
        ));
        c
    }
}

impl Table for BetaContrast {
    fn columns() -> Vec<Column<Self>> {
        let mut c = vec![
            Column::f64("beta_low", "1", "the thinner root's β", |x: &Self| {
                x.beta_low
            }),
            Column::f64("beta_high", "1", "the thicker root's β", |x: &Self| {
                x.beta_high
            }),
        ];
        c.extend(estimate_columns(
            "gamma_delta",
            "1",
            "γ(beta_high) − γ(beta_low) of the collapsed curves, each below its own break",
            |x: &Self| x.gamma_delta,
        ));
        c.extend(estimate_columns(
            "gamma_below_h_d_delta",
            "1",
            "the same over the fixed range K_b ≤ H⟨d⟩ (like ranges)",
            |x: &Self| x.gamma_below_h_d_delta,
        ));
        c
    }
}

impl Table for CollapseHeadline {
    fn columns() -> Vec<Column<Self>> {
        let mut c = vec![Column::f64("beta", "1", "β", |x: &Self| x.beta)];
        c.extend(estimate_columns(
            "ratio",
            "1",
            "collapse measure against K_b/(H⟨d⟩) over that against K_b (< 1: the normalisation collapses)",
            |x: &Self| x.ratio,
        ));
        c
    }
}
