//! DIR/aggregate.h5: flat tables (one 1-D dataset per column) so that h5py / pandas read them
//! directly; each group is a record type's column table ([`super::tables`]). Layout in
//! data_schema.md ("Aggregate file").

use super::tables::{LineRow, PThetaRow, PhaseThetaRow, ProfileRow, ThetaRow};
use super::*;
use crate::storage::h5util::{attr_array, attr_f64, attr_str, attr_strings, attr_u64, dataset_f64};
use crate::storage::soil_file::write_header;
use crate::storage::table::{Table, write_table};
use hdf5::{File, Group};

/// Writes the aggregate file: how it was made, then one group per table.
pub fn write_aggregate(path: &Path, c: &Collected, s: &Summary) -> Result<()> {
    crate::storage::atomic::write_hdf5_atomically(path, |f| {
        write_definitions(f, c)?;
        write_plan(&f.create_group("plan")?, c)?;
        table(f, "missing", &c.missing)?;
        table(f, "packings", &c.packings)?;
        table(f, "penetrations", &c.penetrations)?;
        table(f, "runs", &c.growth)?;
        table(f, "theta", &ThetaRow::all(&c.growth))?;
        table(f, "theta_phases", &PhaseThetaRow::all(&c.growth))?;
        table(f, "lines", &LineRow::all(&c.growth))?;
        table(f, "penetration_profiles", &ProfileRow::all(&c.penetrations))?;
        table(f, "taken_over", &c.taken_over)?;
        table(f, "cells", &s.cells)?;
        table(f, "p_theta", &PThetaRow::all(s))?;
        table(f, "curves", &s.curves)?;
        table(f, "collapse", &s.collapses)?;
        write_headline(f, &s.headline)?;
        write_discretisation(&f.create_group("discretisation")?, c, s)
    })
}

/// `/headline_curves`, `/headline_phi_trend`, `/headline_collapse`, `/headline_beta_contrast`:
/// the seed-bootstrap numbers, each group with the draws, seeds and straight bound as
/// attributes.
fn write_headline(f: &File, h: &super::headline::Headline) -> Result<()> {
    headline_group(f, h, "headline_curves", &h.curves)?;
    headline_group(f, h, "headline_phi_trend", &h.phi_trend)?;
    headline_group(f, h, "headline_collapse", &h.collapses)?;
    headline_group(f, h, "headline_beta_contrast", &h.beta_contrast)
}

/// A new group `name` holding `rows`' table and the headline's attributes.
fn headline_group<T: Table>(
    f: &File,
    h: &super::headline::Headline,
    name: &str,
    rows: &[T],
) -> Result<()> {
    let g = f.create_group(name)?;
    attr_u64(&g, "resamples", h.resamples as u64)?;
    attr_u64(&g, "seeds", h.seeds as u64)?;
    attr_f64(&g, "s_straight_rad", super::headline::S_STRAIGHT_RAD)?;
    write_table(&g, rows)
}

/// A new group `name` holding `rows`' table.
fn table<T: Table>(f: &File, name: &str, rows: &[T]) -> Result<()> {
    write_table(&f.create_group(name)?, rows)
}

/// The root attributes: the statistics' definitions and the run counts.
fn write_definitions(f: &File, c: &Collected) -> Result<()> {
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
    attr_u64(f, "runs_missing", c.missing.len() as u64)
}

/// `/plan`: the job's seeds, protocols, β and K_b in plan order (the cells' order), as array
/// attributes (the lists differ in length, and every dataset group of the file is a table), so
/// a reader of this file alone rebuilds the summary's cells ([`super::read_back`]).
fn write_plan(g: &Group, c: &Collected) -> Result<()> {
    attr_array(g, "seeds", &c.seeds)?;
    attr_strings(g, "protocols", &c.protocols)?;
    attr_array(g, "beta", &c.betas)?;
    attr_array(g, "kb_n_m", &c.kbs)?;
    attr_str(g, "job_toml", &c.job_toml)?;
    attr_str(g, "physics_toml", &c.physics_toml)
}

/// `/discretisation`: the study's errors at the default settings (attributes, NaN without a
/// study) and, per (β, protocol) H group, the statistical and discretisation error of H.
fn write_discretisation(d: &Group, c: &Collected, s: &Summary) -> Result<()> {
    use super::study::{Discretisation, HOW_TO_GET, STUDY_FILE};
    let (status, note) = match &s.discretisation {
        Discretisation::Absent => (
            "absent",
            format!("no {STUDY_FILE}; to add it, {HOW_TO_GET}"),
        ),
        Discretisation::Unreadable(m) => ("unreadable", format!("{STUDY_FILE}: {m}; {HOW_TO_GET}")),
        Discretisation::Present(e) => ("present", e.path.clone()),
    };
    attr_str(d, "status", status)?;
    attr_str(d, "source", &note)?;
    let e = s.discretisation.errors();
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
        attr_f64(d, name, v.unwrap_or(f64::NAN))?;
    }
    let hg = super::study::h_groups(c);
    write_table(d, &hg)?;
    let rel = s.discretisation.h_relative_error();
    dataset_f64(
        d,
        "h_discretisation_n",
        &hg.iter()
            .map(|h| rel * h.h_mean_n.abs())
            .collect::<Vec<_>>(),
        "N",
        "h_relative_discretisation_error × mean H (NaN without a study)",
    )
}
