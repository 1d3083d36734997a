//! Result attributes of root scenes: shape statistics of a grown root, H of a penetration test.

use super::grow::Growth;
use super::penetrate::Resistance;
use crate::analysis::shape::{mean, redirection_angles, shape_parameter, tortuosity};
use crate::analysis::windows::{PHASES, phase_averaged_s, phased_bulk_windows};
use crate::storage::{Attrs, Value};

/// Shape statistics of the root's centre line without the fixed first element: re-direction
/// angles over windows of ⟨d⟩ (number mean of outer diameters) that lie in the bulk
/// ([`Growth::bulk`]), S averaged over [`PHASES`] window phases (the headline), S of the paper's
/// grid from the start (phase 0), S of every phase-0 window regardless of boundaries, the
/// window counts, tortuosity, and tip forces.
pub fn growth_results(g: &Growth) -> Attrs {
    let line = g.root.centre_line();
    let grown = &line[1..];
    let w = g.mean_diameter_m;
    let phases = phased_bulk_windows(grown, w, &g.bulk(), PHASES);
    let literal = &phases[0];
    let thetas: Vec<Vec<f64>> = phases.iter().map(|p| p.theta_rad.clone()).collect();
    let c = literal.counts;
    let all = redirection_angles(grown, w);
    let tf = &g.tip_forces;
    let mean_axial = if tf.axial_n.is_empty() {
        0.0
    } else {
        tf.axial_n.iter().sum::<f64>() / tf.axial_n.len() as f64
    };
    let max_axial = tf.axial_n.iter().cloned().fold(0.0, f64::max);
    let a = &g.energy_account;
    vec![
        ("grown_length_m".into(), Value::F64(g.root.grown_length())),
        ("tip_depth_m".into(), Value::F64(g.tip_depth())),
        ("elements".into(), Value::U64(g.root.len() as u64)),
        ("redirection_window_m".into(), Value::F64(w)),
        ("redirection_count".into(), Value::U64(c.counted as u64)),
        (
            "redirection_mean_rad".into(),
            Value::F64(mean(&literal.theta_rad)),
        ),
        (
            "shape_parameter_rad".into(),
            Value::F64(phase_averaged_s(&thetas)),
        ),
        ("window_phases".into(), Value::U64(PHASES as u64)),
        (
            "shape_parameter_literal_rad".into(),
            Value::F64(shape_parameter(&literal.theta_rad)),
        ),
        (
            "shape_parameter_all_windows_rad".into(),
            Value::F64(shape_parameter(&all)),
        ),
        ("windows_counted".into(), Value::U64(c.counted as u64)),
        ("windows_excluded_floor".into(), Value::U64(c.floor as u64)),
        (
            "windows_excluded_surface".into(),
            Value::U64(c.surface as u64),
        ),
        ("windows_excluded_wall".into(), Value::U64(c.wall as u64)),
        ("bulk_margin_m".into(), Value::F64(g.bulk().margin_m)),
        (
            "tortuosity".into(),
            Value::F64(if grown.len() > 1 {
                tortuosity(grown)
            } else {
                1.0
            }),
        ),
        ("tip_axial_force_mean_n".into(), Value::F64(mean_axial)),
        ("tip_axial_force_max_n".into(), Value::F64(max_axial)),
        ("growth_work_j".into(), Value::F64(a.growth_work_j)),
        ("growth_event_work_j".into(), Value::F64(a.event_work_j)),
        ("dissipated_j".into(), Value::F64(a.dissipated_j)),
        (
            "energy_balance_error_j".into(),
            Value::F64(g.balance_error()),
        ),
        (
            "energy_balance_relative_error".into(),
            Value::F64(g.max_relative_balance_error()),
        ),
        (
            "energy_balance_warning".into(),
            Value::Str(
                g.energy_warning()
                    .map(|w| w.to_string())
                    .unwrap_or_default(),
            ),
        ),
        (
            "max_root_overlap_m".into(),
            Value::F64(a.max_root_overlap_m),
        ),
        (
            "max_grain_overlap_m".into(),
            Value::F64(a.max_grain_overlap_m),
        ),
    ]
}

/// H and its window as attributes.
pub fn resistance_results(r: &Resistance, mean_diameter_m: f64) -> Attrs {
    vec![
        ("penetration_resistance_n".into(), Value::F64(r.h_n)),
        (
            "penetration_resistance_stderr_n".into(),
            Value::F64(r.h_stderr_n),
        ),
        (
            "window_top_depth_m".into(),
            Value::F64(r.window_top_depth_m),
        ),
        (
            "window_bottom_depth_m".into(),
            Value::F64(r.window_bottom_depth_m),
        ),
        ("samples".into(), Value::U64(r.samples as u64)),
        ("penetration_resistance_cap_n".into(), Value::F64(r.cap_h_n)),
        (
            "penetration_resistance_cap_stderr_n".into(),
            Value::F64(r.cap_h_stderr_n),
        ),
        (
            "penetration_resistance_shaft_n".into(),
            Value::F64(r.h_n - r.cap_h_n),
        ),
        (
            "force_depth_slope_n_per_m".into(),
            Value::F64(r.slope_n_per_m),
        ),
        (
            "force_depth_slope_stderr_n_per_m".into(),
            Value::F64(r.slope_stderr_n_per_m),
        ),
        (
            "cap_force_depth_slope_n_per_m".into(),
            Value::F64(r.cap_slope_n_per_m),
        ),
        (
            "cap_force_depth_slope_stderr_n_per_m".into(),
            Value::F64(r.cap_slope_stderr_n_per_m),
        ),
        ("mean_diameter_m".into(), Value::F64(mean_diameter_m)),
        (
            "h_times_mean_diameter_n_m".into(),
            Value::F64(r.h_n * mean_diameter_m),
        ),
    ]
}

/// Packing measurements as attributes.
pub fn packing_results(
    stats: &super::deposit::PackingStats,
    settle_time_s: f64,
    wall_s: f64,
) -> Attrs {
    vec![
        (
            "packing_fraction".into(),
            Value::F64(stats.packing_fraction),
        ),
        ("window_x0_m".into(), Value::F64(stats.window.x0)),
        ("window_x1_m".into(), Value::F64(stats.window.x1)),
        ("window_y0_m".into(), Value::F64(stats.window.y0)),
        ("window_y1_m".into(), Value::F64(stats.window.y1)),
        ("surface_y_m".into(), Value::F64(stats.surface_y_m)),
        (
            "contacts_per_grain".into(),
            Value::F64(stats.contacts_per_grain),
        ),
        ("mean_diameter_m".into(), Value::F64(stats.mean_diameter_m)),
        ("settled_time_s".into(), Value::F64(settle_time_s)),
        ("wall_time_s".into(), Value::F64(wall_s)),
    ]
}

/// Run metadata common to root scenes.
pub fn run_attrs(dt: f64, steps: u64, time: f64, wall: f64) -> Attrs {
    vec![
        ("dt_s".into(), Value::F64(dt)),
        ("steps".into(), Value::U64(steps)),
        ("physical_time_s".into(), Value::F64(time)),
        ("wall_time_s".into(), Value::F64(wall)),
    ]
}
