//! DIR/aggregate.h5: flat tables (one 1-D dataset per column) so that h5py / pandas read them
//! directly. Layout in data_schema.md ("Aggregate file").

use super::*;
use crate::storage::h5util::{attr_f64, attr_str, attr_u64, dataset, dataset_f64};
use crate::storage::soil_file::write_header;
use hdf5::Group;
use hdf5::types::VarLenUnicode;

fn strings(g: &Group, name: &str, v: &[String], desc: &str) -> Result<()> {
    let data: Vec<VarLenUnicode> = v
        .iter()
        .map(|s| s.parse().map_err(|e| Error::Other(format!("{name}: {e}"))))
        .collect::<Result<_>>()?;
    dataset(g, name, &[data.len()], &data, "1", desc)
}

fn col(g: &Group, name: &str, v: Vec<f64>, units: &str, desc: &str) -> Result<()> {
    dataset_f64(g, name, &v, units, desc)
}

fn ucol(g: &Group, name: &str, v: Vec<u64>, desc: &str) -> Result<()> {
    dataset(g, name, &[v.len()], &v, "1", desc)
}

/// Columns of phase-0 windows counted and excluded with the reason, and the excluded share.
fn window_columns(g: &Group, w: &[WindowCounts]) -> Result<()> {
    let u = |f: fn(&WindowCounts) -> usize| w.iter().map(|x| f(x) as u64).collect();
    ucol(
        g,
        "windows_counted",
        u(|x| x.counted),
        "θ windows in the bulk (phase 0)",
    )?;
    ucol(
        g,
        "windows_excluded_floor",
        u(|x| x.floor),
        "windows within d_max + R_r of the floor",
    )?;
    ucol(
        g,
        "windows_excluded_surface",
        u(|x| x.surface),
        "windows within d_max + R_r of the free surface",
    )?;
    ucol(
        g,
        "windows_excluded_wall",
        u(|x| x.wall),
        "windows within d_max + R_r of a side wall",
    )?;
    col(
        g,
        "windows_excluded_share",
        w.iter().map(|x| x.excluded_share()).collect(),
        "1",
        "excluded / all phase-0 windows",
    )
}

fn opt(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

pub fn write_aggregate(path: &Path, c: &Collected, s: &Summary) -> Result<()> {
    crate::storage::atomic::write_hdf5_atomically(path, |f| {
        write_header(f, "aggregate")?;
        attr_str(f, "source", "rootdem aggregate")?;
        attr_f64(f, "confidence_level", LEVEL)?;
        attr_u64(f, "bootstrap_resamples", RESAMPLES as u64)?;
        attr_str(
            f,
            "bootstrap",
            "percentile bootstrap over the seeds of a cell (resampling whole runs), statistic = phase-averaged S of the pooled bulk θ (analysis::windows::pooled_phase_s); no interval (NaN) below 5 seeds; Xoshiro256++ seeded with FNV-1a of 'cell beta=<β> protocol=<p> kb=<K_b>'",
        )?;
        attr_str(
            f,
            "theta_definition",
            "θ_i = change of the root direction over consecutive arc-length windows of ⟨d⟩ (number mean outer grain diameter, /run/mean_diameter_m of the growth file) along the final centre line without the fixed first element; a window counts only when all of its centre line lies d_max + R_r inside the floor, the free surface and any side wall; S = mean over 8 window phases (grids shifted by k⟨d⟩/8) of the population s.d. of that phase's θ; literal S = phase 0 only (analysis::windows)",
        )?;
        attr_str(
            f,
            "emerged_policy",
            "runs that grew back out of the soil are kept; their centre line is cut where it first crosses the surface from below and θ comes from the in-soil part; cells report emerged_count",
        )?;
        attr_u64(f, "runs_planned", c.planned as u64)?;
        attr_u64(f, "runs_missing", c.missing.len() as u64)?;

        let m = f.create_group("missing")?;
        strings(
            &m,
            "id",
            &c.missing.iter().map(|x| x.id.clone()).collect::<Vec<_>>(),
            "run id",
        )?;
        strings(
            &m,
            "kind",
            &c.missing.iter().map(|x| x.kind.clone()).collect::<Vec<_>>(),
            "packing, penetration or growth",
        )?;
        strings(
            &m,
            "status",
            &c.missing
                .iter()
                .map(|x| x.status.clone())
                .collect::<Vec<_>>(),
            "pending, running, interrupted, failed, unreadable",
        )?;
        strings(
            &m,
            "reason",
            &c.missing
                .iter()
                .map(|x| x.reason.clone())
                .collect::<Vec<_>>(),
            "manifest reason or read error",
        )?;

        let p = f.create_group("packings")?;
        let pk = &c.packings;
        strings(
            &p,
            "id",
            &pk.iter().map(|x| x.id.clone()).collect::<Vec<_>>(),
            "run id",
        )?;
        ucol(&p, "seed", pk.iter().map(|x| x.seed).collect(), "seed")?;
        strings(
            &p,
            "protocol",
            &pk.iter().map(|x| x.protocol.clone()).collect::<Vec<_>>(),
            "packing protocol",
        )?;
        col(
            &p,
            "packing_fraction",
            pk.iter().map(|x| x.packing_fraction).collect(),
            "1",
            "Φ",
        )?;
        col(
            &p,
            "mean_diameter_m",
            pk.iter().map(|x| x.mean_diameter_m).collect(),
            "m",
            "⟨d⟩",
        )?;
        col(
            &p,
            "wall_time_s",
            pk.iter().map(|x| x.wall_time_s).collect(),
            "s",
            "run time (manifest)",
        )?;

        let q = f.create_group("penetrations")?;
        let pe = &c.penetrations;
        strings(
            &q,
            "id",
            &pe.iter().map(|x| x.id.clone()).collect::<Vec<_>>(),
            "run id",
        )?;
        ucol(&q, "seed", pe.iter().map(|x| x.seed).collect(), "seed")?;
        strings(
            &q,
            "protocol",
            &pe.iter().map(|x| x.protocol.clone()).collect::<Vec<_>>(),
            "packing protocol",
        )?;
        col(&q, "beta", pe.iter().map(|x| x.beta).collect(), "1", "β")?;
        col(
            &q,
            "penetration_resistance_n",
            pe.iter().map(|x| x.h_n).collect(),
            "N",
            "window H: total rod force over the steady window",
        )?;
        col(
            &q,
            "penetration_resistance_cap_n",
            pe.iter().map(|x| x.h_cap_n).collect(),
            "N",
            "cap force over the steady window (NaN without a cap profile)",
        )?;
        col(
            &q,
            "force_depth_slope_n_per_m",
            pe.iter().map(|x| x.slope_n_per_m).collect(),
            "N/m",
            "least-squares slope of the total force against depth over the window",
        )?;
        col(
            &q,
            "penetration_resistance_stderr_n",
            pe.iter().map(|x| x.h_stderr_n).collect(),
            "N",
            "standard error of H",
        )?;
        col(
            &q,
            "mean_diameter_m",
            pe.iter().map(|x| x.mean_diameter_m).collect(),
            "m",
            "⟨d⟩",
        )?;
        col(
            &q,
            "h_times_mean_diameter_n_m",
            pe.iter().map(|x| x.h_n * x.mean_diameter_m).collect(),
            "N m",
            "H⟨d⟩",
        )?;
        col(
            &q,
            "wall_time_s",
            pe.iter().map(|x| x.wall_time_s).collect(),
            "s",
            "run time (manifest)",
        )?;

        let r = f.create_group("runs")?;
        let g = &c.growth;
        strings(
            &r,
            "id",
            &g.iter().map(|x| x.id.clone()).collect::<Vec<_>>(),
            "run id",
        )?;
        ucol(&r, "seed", g.iter().map(|x| x.seed).collect(), "seed")?;
        strings(
            &r,
            "protocol",
            &g.iter().map(|x| x.protocol.clone()).collect::<Vec<_>>(),
            "packing protocol",
        )?;
        col(&r, "beta", g.iter().map(|x| x.beta).collect(), "1", "β")?;
        col(
            &r,
            "kb_n_m",
            g.iter().map(|x| x.kb_n_m).collect(),
            "N m/rad",
            "K_b",
        )?;
        strings(
            &r,
            "stop_reason",
            &g.iter()
                .map(|x| x.stop_reason.name().to_string())
                .collect::<Vec<_>>(),
            "why the growth stopped",
        )?;
        ucol(
            &r,
            "emerged",
            g.iter().map(|x| x.emerged as u64).collect(),
            "1 = line cut at the soil surface",
        )?;
        ucol(
            &r,
            "theta_count",
            g.iter().map(|x| x.theta_rad.len() as u64).collect(),
            "number of θ_i",
        )?;
        col(
            &r,
            "theta_mean_rad",
            g.iter().map(|x| x.theta_mean_rad).collect(),
            "rad",
            "⟨θ⟩",
        )?;
        col(
            &r,
            "shape_parameter_rad",
            g.iter().map(|x| x.shape_parameter_rad).collect(),
            "rad",
            "phase-averaged S of the in-soil bulk θ_i (the headline)",
        )?;
        col(
            &r,
            "shape_parameter_literal_rad",
            g.iter().map(|x| x.shape_parameter_literal_rad).collect(),
            "rad",
            "S of the bulk θ_i of the paper's grid (phase 0)",
        )?;
        window_columns(&r, &g.iter().map(|x| x.windows).collect::<Vec<_>>())?;
        col(
            &r,
            "shape_parameter_file_rad",
            g.iter().map(|x| x.shape_parameter_file_rad).collect(),
            "rad",
            "S of the whole grown line (growth file /results)",
        )?;
        col(
            &r,
            "tortuosity",
            g.iter().map(|x| x.tortuosity).collect(),
            "1",
            "arc length / end-to-end distance of the in-soil line",
        )?;
        col(
            &r,
            "tip_axial_force_mean_n",
            g.iter().map(|x| x.tip_axial_mean_n).collect(),
            "N",
            "mean of /tip_force/axial",
        )?;
        col(
            &r,
            "tip_axial_force_max_n",
            g.iter().map(|x| x.tip_axial_max_n).collect(),
            "N",
            "max of /tip_force/axial",
        )?;
        col(
            &r,
            "tip_lateral_force_rms_n",
            g.iter().map(|x| x.tip_lateral_rms_n).collect(),
            "N",
            "rms of /tip_force/lateral",
        )?;
        col(
            &r,
            "penetration_resistance_n",
            g.iter().map(|x| x.h_n).collect(),
            "N",
            "the H that normalises K_b (h_definition): cap force of the run's packing and β over the depth band of its counted θ windows",
        )?;
        strings(
            &r,
            "h_definition",
            &g.iter().map(|x| x.h_definition.clone()).collect::<Vec<_>>(),
            "cap_band (cap force over the θ band) or window (fallback: the window H)",
        )?;
        col(
            &r,
            "penetration_resistance_window_n",
            g.iter().map(|x| x.h_window_n).collect(),
            "N",
            "window H of the same penetration test, for comparison",
        )?;
        col(
            &r,
            "h_band_top_depth_m",
            g.iter().map(|x| x.band_depth_m[0]).collect(),
            "m",
            "top of the depth band of the counted θ windows (below the surface)",
        )?;
        col(
            &r,
            "h_band_bottom_depth_m",
            g.iter().map(|x| x.band_depth_m[1]).collect(),
            "m",
            "bottom of that band",
        )?;
        col(
            &r,
            "mean_diameter_m",
            g.iter().map(|x| x.mean_diameter_m).collect(),
            "m",
            "⟨d⟩ = θ window",
        )?;
        col(
            &r,
            "kb_over_h_d",
            g.iter()
                .map(|x| x.kb_n_m / (x.h_n * x.mean_diameter_m))
                .collect(),
            "1",
            "K_b/(H⟨d⟩)",
        )?;
        col(
            &r,
            "wall_time_s",
            g.iter().map(|x| x.wall_time_s).collect(),
            "s",
            "run time (manifest)",
        )?;
        write_theta(&f.create_group("theta")?, g)?;

        let k = f.create_group("cells")?;
        let cs = &s.cells;
        col(&k, "beta", cs.iter().map(|x| x.beta).collect(), "1", "β")?;
        strings(
            &k,
            "protocol",
            &cs.iter().map(|x| x.protocol.clone()).collect::<Vec<_>>(),
            "packing protocol",
        )?;
        col(
            &k,
            "kb_n_m",
            cs.iter().map(|x| x.kb_n_m).collect(),
            "N m/rad",
            "K_b",
        )?;
        ucol(
            &k,
            "seeds",
            cs.iter().map(|x| x.runs.len() as u64).collect(),
            "finished seeds (runs) in the cell",
        )?;
        ucol(
            &k,
            "seeds_planned",
            cs.iter().map(|x| x.seeds_planned as u64).collect(),
            "planned seeds",
        )?;
        ucol(
            &k,
            "emerged_count",
            cs.iter().map(|x| x.emerged as u64).collect(),
            "runs that emerged from the surface",
        )?;
        ucol(
            &k,
            "theta_count",
            cs.iter().map(|x| x.theta_count as u64).collect(),
            "pooled θ_i",
        )?;
        col(
            &k,
            "theta_mean_rad",
            cs.iter().map(|x| x.theta_mean_rad).collect(),
            "rad",
            "mean of the pooled θ",
        )?;
        col(
            &k,
            "shape_parameter_rad",
            cs.iter().map(|x| x.s_rad).collect(),
            "rad",
            "phase-averaged S of the pooled bulk θ (the headline)",
        )?;
        col(
            &k,
            "shape_parameter_literal_rad",
            cs.iter().map(|x| x.s_literal_rad).collect(),
            "rad",
            "S of the pooled bulk θ of the paper's grid (phase 0)",
        )?;
        window_columns(&k, &cs.iter().map(|x| x.windows).collect::<Vec<_>>())?;
        col(
            &k,
            "shape_parameter_lo_rad",
            cs.iter().map(|x| x.s_lo_rad).collect(),
            "rad",
            "bootstrap lower bound (confidence_level); NaN below 5 seeds",
        )?;
        col(
            &k,
            "shape_parameter_hi_rad",
            cs.iter().map(|x| x.s_hi_rad).collect(),
            "rad",
            "bootstrap upper bound",
        )?;
        col(
            &k,
            "shape_parameter_seed_mean_rad",
            cs.iter().map(|x| x.s_seed_mean_rad).collect(),
            "rad",
            "mean over seeds of the per-run S",
        )?;
        col(
            &k,
            "shape_parameter_seed_stderr_rad",
            cs.iter().map(|x| x.s_seed_stderr_rad).collect(),
            "rad",
            "its standard error",
        )?;
        col(
            &k,
            "penetration_resistance_mean_n",
            cs.iter().map(|x| x.h_mean_n).collect(),
            "N",
            "mean H of the cell's packings",
        )?;
        col(
            &k,
            "mean_diameter_m",
            cs.iter().map(|x| x.mean_diameter_m).collect(),
            "m",
            "mean ⟨d⟩",
        )?;
        col(
            &k,
            "h_times_mean_diameter_n_m",
            cs.iter().map(|x| x.h_d_n_m).collect(),
            "N m",
            "mean over packings of H⟨d⟩",
        )?;
        col(
            &k,
            "kb_over_h_d",
            cs.iter().map(|x| x.kb_over_h_d).collect(),
            "1",
            "K_b / H⟨d⟩",
        )?;
        col(
            &k,
            "packing_fraction_mean",
            cs.iter().map(|x| x.packing_fraction_mean).collect(),
            "1",
            "mean Φ of the cell's packings",
        )?;
        col(
            &k,
            "tortuosity_mean",
            cs.iter().map(|x| x.tortuosity_mean).collect(),
            "1",
            "mean tortuosity",
        )?;
        col(
            &k,
            "tip_axial_force_mean_n",
            cs.iter().map(|x| x.tip_axial_mean_n).collect(),
            "N",
            "mean over runs of the mean tip axial force",
        )?;
        col(
            &k,
            "shape_parameter_statistical_half_width_rad",
            cs.iter().map(|k| 0.5 * (k.s_hi_rad - k.s_lo_rad)).collect(),
            "rad",
            "half-width of the bootstrap interval of S (to compare with /discretisation s_discretisation_error_rad)",
        )?;
        write_p_theta(&f.create_group("p_theta")?, s)?;
        ucol(
            &k,
            "hist_outside",
            cs.iter().map(|x| x.hist_outside).collect(),
            "θ outside [−π, π], not in the histogram",
        )?;

        let v = f.create_group("curves")?;
        let cv = &s.curves;
        col(&v, "beta", cv.iter().map(|x| x.beta).collect(), "1", "β")?;
        strings(
            &v,
            "protocol",
            &cv.iter().map(|x| x.protocol.clone()).collect::<Vec<_>>(),
            "protocol, or 'collapsed' = all protocols against K_b/(H⟨d⟩)",
        )?;
        ucol(
            &v,
            "points",
            cv.iter().map(|x| x.x.len() as u64).collect(),
            "cells with S > 0 on the curve",
        )?;
        col(
            &v,
            "h_times_mean_diameter_n_m",
            cv.iter().map(|x| x.h_d).collect(),
            "N m",
            "H⟨d⟩ of the curve (1 for collapsed: x is already normalised)",
        )?;
        col(
            &v,
            "gamma",
            cv.iter()
                .map(|x| opt(x.gamma_fit.map(|g| g.gamma)))
                .collect(),
            "1",
            "γ of S ∝ x^−γ below the break",
        )?;
        col(
            &v,
            "gamma_lo",
            cv.iter()
                .map(|x| opt(x.gamma_fit.map(|g| g.gamma_ci(LEVEL).0)))
                .collect(),
            "1",
            "Student-t lower bound",
        )?;
        col(
            &v,
            "gamma_hi",
            cv.iter()
                .map(|x| opt(x.gamma_fit.map(|g| g.gamma_ci(LEVEL).1)))
                .collect(),
            "1",
            "Student-t upper bound",
        )?;
        ucol(
            &v,
            "gamma_points",
            cv.iter().map(|x| x.gamma_points as u64).collect(),
            "points in the γ fit",
        )?;
        // x is K_b (N m/rad) on a protocol's curve and K_b/(H⟨d⟩) (1) on a collapsed one: each
        // quantity of x gets both columns, so every column has one unit (NaN where it does not apply).
        let raw = |x: &Curve, v: f64| if x.protocol == COLLAPSED { f64::NAN } else { v };
        let norm = |x: &Curve, v: f64| v / x.h_d;
        col(
            &v,
            "gamma_kb_max_n_m",
            cv.iter().map(|x| raw(x, x.gamma_x_max)).collect(),
            "N m/rad",
            "the γ fit uses K_b <= this (NaN on collapsed rows)",
        )?;
        col(
            &v,
            "gamma_x_max_over_h_d",
            cv.iter().map(|x| norm(x, x.gamma_x_max)).collect(),
            "1",
            "the γ fit uses K_b/(H⟨d⟩) <= this",
        )?;
        strings(
            &v,
            "gamma_regime",
            &cv.iter()
                .map(|x| x.gamma_regime.clone())
                .collect::<Vec<_>>(),
            "how the fit range was chosen",
        )?;
        type Pick = fn(&crate::analysis::fit::TwoRegimeFit) -> f64;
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
            col(
                &v,
                &format!("kb_star{suffix}_n_m"),
                cv.iter()
                    .map(|x| raw(x, opt(x.two_regime.map(|t| pick(&t)))))
                    .collect(),
                "N m/rad",
                &format!("K_b*: {what} (NaN on collapsed rows)"),
            )?;
            col(
                &v,
                &format!("kb_star_over_h_d{suffix}"),
                cv.iter()
                    .map(|x| norm(x, opt(x.two_regime.map(|t| pick(&t)))))
                    .collect(),
                "1",
                &format!("K_b*/(H⟨d⟩): {what} (paper: ≈ 1)"),
            )?;
        }

        let o = f.create_group("collapse")?;
        let co = &s.collapses;
        col(&o, "beta", co.iter().map(|x| x.beta).collect(), "1", "β")?;
        ucol(
            &o,
            "curves",
            co.iter().map(|x| x.curves as u64).collect(),
            "protocol curves compared",
        )?;
        col(
            &o,
            "quality_normalized",
            co.iter().map(|x| x.normalized).collect(),
            "1",
            "analysis::fit::collapse_quality of S vs K_b/(H⟨d⟩) (mean squared ln-distance; 0 = perfect)",
        )?;
        col(
            &o,
            "quality_raw",
            co.iter().map(|x| x.raw).collect(),
            "1",
            "the same for S vs raw K_b",
        )?;

        let d = f.create_group("discretisation")?;
        use super::study::{Discretisation, HOW_TO_GET, STUDY_FILE};
        let (status, note) = match &s.discretisation {
            Discretisation::Absent => (
                "absent",
                format!("no {STUDY_FILE}; to add it, {HOW_TO_GET}"),
            ),
            Discretisation::Unreadable(m) => {
                ("unreadable", format!("{STUDY_FILE}: {m}; {HOW_TO_GET}"))
            }
            Discretisation::Present(e) => ("present", e.path.clone()),
        };
        attr_str(&d, "status", status)?;
        attr_str(&d, "source", &note)?;
        let e = s.discretisation.errors();
        let nan = f64::NAN;
        for (name, v) in [
            ("s_discretisation_error_rad", e.map(|e| e.s_error_rad)),
            ("s_reference_rad", e.map(|e| e.s_reference_rad)),
            ("tip_discretisation_error_d", e.map(|e| e.tip_error_d)),
            ("h_discretisation_error_n", e.map(|e| e.h_error_n)),
            (
                "h_relative_discretisation_error",
                e.map(|e| e.h_relative_error),
            ),
            ("h_reference_n", e.map(|e| e.h_reference_n)),
            ("h_reference_stderr_n", e.map(|e| e.h_reference_stderr_n)),
        ] {
            attr_f64(&d, name, v.unwrap_or(nan))?;
        }
        let hg = super::study::h_groups(c);
        col(
            &d,
            "h_beta",
            hg.iter().map(|h| h.beta).collect(),
            "1",
            "β of each (β, protocol) H group",
        )?;
        strings(
            &d,
            "h_protocol",
            &hg.iter().map(|h| h.protocol.clone()).collect::<Vec<_>>(),
            "protocol of the group",
        )?;
        ucol(
            &d,
            "h_tests",
            hg.iter().map(|h| h.n as u64).collect(),
            "penetration tests in the group",
        )?;
        col(
            &d,
            "h_mean_n",
            hg.iter().map(|h| h.h_mean_n).collect(),
            "N",
            "mean H over seeds",
        )?;
        col(
            &d,
            "h_statistical_half_width_n",
            hg.iter()
                .map(|h| super::study::t_half_width(h.h_seed_stderr_n, h.n, LEVEL))
                .collect(),
            "N",
            "half-width of the Student-t interval (confidence_level) of the mean H over seeds",
        )?;
        col(
            &d,
            "h_discretisation_n",
            hg.iter()
                .map(|h| s.discretisation.h_relative_error() * h.h_mean_n.abs())
                .collect(),
            "N",
            "h_relative_discretisation_error × mean H (NaN without a study)",
        )?;
        Ok(())
    })
}

/// `/theta`: one row per θ_i of every run (long format), `run` = row of /runs.
fn write_theta(t: &Group, runs: &[GrowthRun]) -> Result<()> {
    let rows = || {
        runs.iter()
            .enumerate()
            .flat_map(|(k, x)| x.theta_rad.iter().map(move |th| (k, x, th)))
    };
    ucol(
        t,
        "run",
        rows().map(|(k, _, _)| k as u64).collect(),
        "row of /runs",
    )?;
    strings(
        t,
        "id",
        &rows().map(|(_, x, _)| x.id.clone()).collect::<Vec<_>>(),
        "run id",
    )?;
    ucol(
        t,
        "index",
        runs.iter()
            .flat_map(|x| 0..x.theta_rad.len() as u64)
            .collect(),
        "i of θ_i along the run's centre line (from the top)",
    )?;
    col(
        t,
        "theta_rad",
        rows().map(|(_, _, th)| *th).collect(),
        "rad",
        "re-direction angle θ_i",
    )
}

/// `/p_theta`: P(θ) of every cell, one row per (cell, bin) (long format), `cell` = row of /cells.
fn write_p_theta(p: &Group, s: &Summary) -> Result<()> {
    let e = &s.hist_edges_rad;
    let rows = || {
        s.cells
            .iter()
            .enumerate()
            .flat_map(|(k, c)| (0..THETA_BINS).map(move |b| (k, c, b)))
    };
    ucol(
        p,
        "cell",
        rows().map(|(k, _, _)| k as u64).collect(),
        "row of /cells",
    )?;
    col(
        p,
        "beta",
        rows().map(|(_, c, _)| c.beta).collect(),
        "1",
        "β",
    )?;
    strings(
        p,
        "protocol",
        &rows()
            .map(|(_, c, _)| c.protocol.clone())
            .collect::<Vec<_>>(),
        "protocol",
    )?;
    col(
        p,
        "kb_n_m",
        rows().map(|(_, c, _)| c.kb_n_m).collect(),
        "N m/rad",
        "K_b",
    )?;
    ucol(
        p,
        "bin",
        rows().map(|(_, _, b)| b as u64).collect(),
        "bin index",
    )?;
    col(
        p,
        "theta_lo_rad",
        rows().map(|(_, _, b)| e[b]).collect(),
        "rad",
        "bin lower edge (bins over [−π, π])",
    )?;
    col(
        p,
        "theta_hi_rad",
        rows().map(|(_, _, b)| e[b + 1]).collect(),
        "rad",
        "bin upper edge",
    )?;
    ucol(
        p,
        "count",
        rows().map(|(_, c, b)| c.hist_counts[b]).collect(),
        "pooled θ count in the bin",
    )?;
    col(
        p,
        "density",
        rows().map(|(_, c, b)| c.hist_density[b]).collect(),
        "1/rad",
        "P(θ): count / (N_inside · bin width); NaN for an empty cell",
    )
}
