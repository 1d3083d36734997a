//! What the root scenes share: a packing loaded from file, its inner radii set from the root's
//! gap, the surface height, and where the root (or rod) starts.

use super::overlaps::check_saved_soil;
use crate::engine::{Grains, Soil, Vec2};
use crate::error::{Error, Result};
use crate::storage::soil_file::{open_checked, read_result_finite, read_soil, results_finite};
use std::path::Path;

/// A packing ready for a root scene.
pub struct PreparedSoil {
    pub soil: Soil,
    /// Free-surface height, m.
    pub surface_y_m: f64,
    /// Floor height, m.
    pub floor_y_m: f64,
    /// Largest grain diameter, m.
    pub d_max_m: f64,
    /// ⟨d⟩, the number mean of outer diameters, m.
    pub mean_diameter_m: f64,
}

/// Loads a packing, refuses grains overlapping by more than `max_overlap_fraction` of a radius
/// ([`check_saved_soil`]), and sets R' = R − d_g/2 on every grain.
pub fn load_packing(path: &Path, gap_m: f64, max_overlap_fraction: f64) -> Result<PreparedSoil> {
    let file = open_checked(path, &["packing", "state"])?;
    let mut soil = read_soil(&file, path)?;
    results_finite(&file, path)?;
    if soil.grains.is_empty() {
        return Err(Error::bad_file(path.display(), "the packing has no grains"));
    }
    check_saved_soil(&soil, path, max_overlap_fraction)?;
    let r_min = soil.grains.min_radius();
    if !(gap_m >= 0.0 && 0.5 * gap_m < r_min) {
        return Err(Error::input(
            "gap d_g",
            gap_m,
            format!(
                "must be in [0, 2 R_min = {:.3e} m) for this packing",
                2.0 * r_min
            ),
        ));
    }
    for i in 0..soil.grains.len() {
        soil.grains.inner_radius[i] = soil.grains.radius[i] - 0.5 * gap_m;
    }
    let g = &soil.grains;
    let mean_d = read_result_finite(&file, path, "mean_diameter_m")?.unwrap_or(g.mean_diameter_m());
    let surface = read_result_finite(&file, path, "surface_y_m")?.unwrap_or_else(|| {
        let mut tops: Vec<f64> = g.pos.iter().zip(&g.radius).map(|(p, r)| p[1] + r).collect();
        tops.sort_by(f64::total_cmp);
        tops[((tops.len() - 1) as f64 * 0.98) as usize]
    });
    let floor = soil.walls.and_then(|w| w.bottom_y_m).unwrap_or_else(|| {
        g.pos
            .iter()
            .zip(&g.radius)
            .map(|(p, r)| p[1] - r)
            .fold(f64::INFINITY, f64::min)
    });
    Ok(PreparedSoil {
        d_max_m: 2.0 * g.max_radius(),
        mean_diameter_m: mean_d,
        surface_y_m: surface,
        floor_y_m: floor,
        soil,
    })
}

impl PreparedSoil {
    /// Refuses a periodic packing too narrow for a capsule of radius `radius_m` (named `field`):
    /// W must exceed 2 d_max + 2 R_r, so that a grain never meets the capsule through two images
    /// (nor a grain its own image across the capsule).
    pub fn check_width_for(&self, field: &str, radius_m: f64) -> Result<()> {
        let Some(p) = self.soil.period() else {
            return Ok(());
        };
        let least = 2.0 * self.d_max_m + 2.0 * radius_m;
        if p.width_m <= least {
            return Err(Error::input(
                field,
                radius_m,
                format!(
                    "is too large for this periodic packing of width W = {:.4e} m: need W > 2 d_max + 2 R_r = {least:.4e} m",
                    p.width_m
                ),
            ));
        }
        Ok(())
    }

    /// Horizontal centre of the box (W/2 with periodic sides; the grains' mean x without side
    /// walls), m.
    pub fn centre_x(&self) -> f64 {
        let g = &self.soil.grains;
        if let Some(p) = self.soil.period() {
            return 0.5 * p.width_m;
        }
        match self
            .soil
            .walls
            .and_then(|w| Some((w.left_x_m?, w.right_x_m?)))
        {
            Some((l, r)) => 0.5 * (l + r),
            None => g.pos.iter().map(|p| p[0]).sum::<f64>() / g.len() as f64,
        }
    }

    /// Where a capsule of radius `radius_m` coming straight down at x first touches an inner
    /// disk, plus a clearance of 0.05 R_r: the start of the root or rod, m.
    pub fn start_point(&self, x: f64, radius_m: f64) -> Vec2 {
        let g = &self.soil.grains;
        let mut y = f64::NEG_INFINITY;
        for i in 0..g.len() {
            let reach = radius_m + g.inner_radius[i];
            let dx = match self.soil.period() {
                Some(p) => p.nearest_any(g.pos[i][0] - x),
                None => g.pos[i][0] - x,
            };
            if dx.abs() < reach {
                y = y.max(g.pos[i][1] + (reach * reach - dx * dx).sqrt());
            }
        }
        if !y.is_finite() {
            y = self.surface_y_m + radius_m;
        }
        [x, y + 0.05 * radius_m]
    }
}

/// Which grains' inner disks overlap the capsule of radius `radius_m` around the segment
/// `axis` (m): the grains a root element placed there would sit inside.
pub fn grains_overlapping(g: &Grains, axis: [Vec2; 2], radius_m: f64) -> Vec<bool> {
    let [a, b] = axis;
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    (0..g.len())
        .map(|i| {
            let p = g.pos[i];
            let t = if len2 > 0.0 {
                (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = [a[0] + t * d[0] - p[0], a[1] + t * d[1] - p[1]];
            q[0].hypot(q[1]) < radius_m + g.inner_radius[i]
        })
        .collect()
}

/// Removes the grains with `drop[i]` set, keeping every other grain's state, its wall
/// histories and the tangential histories of the grain pairs that remain (the rest of the
/// packing is not disturbed). Nothing changes when no grain is dropped.
pub fn remove_grains(soil: &mut Soil, drop: &[bool]) {
    if !drop.iter().any(|&d| d) {
        return;
    }
    let keep: Vec<usize> = (0..drop.len()).filter(|&i| !drop[i]).collect();
    let mut new_index = vec![u32::MAX; drop.len()];
    for (k, &i) in keep.iter().enumerate() {
        new_index[i] = k as u32;
    }
    fn pick<T: Copy>(v: &mut Vec<T>, keep: &[usize]) {
        *v = keep.iter().map(|&i| v[i]).collect();
    }
    let g = &mut soil.grains;
    pick(&mut g.pos, &keep);
    pick(&mut g.vel, &keep);
    pick(&mut g.omega, &keep);
    pick(&mut g.radius, &keep);
    pick(&mut g.inner_radius, &keep);
    pick(&mut g.mass, &keep);
    pick(&mut g.inv_mass, &keep);
    pick(&mut g.inv_inertia, &keep);
    pick(&mut g.sqrt_mass, &keep);
    pick(&mut g.vel_pred, &keep);
    pick(&mut g.omega_pred, &keep);
    pick(&mut g.force, &keep);
    pick(&mut g.torque, &keep);
    if !soil.wall_shear.is_empty() {
        pick(&mut soil.wall_shear, &keep);
    }
    let nb = &soil.neighbors;
    let history: Vec<(u32, u32, f64)> = (0..nb.len())
        .filter(|&k| nb.shear[k] != 0.0)
        .map(|k| {
            let (i, j) = (nb.first[k] as usize, nb.second[k] as usize);
            (new_index[i], new_index[j], nb.shear[k])
        })
        .filter(|&(i, j, _)| i != u32::MAX && j != u32::MAX)
        .collect();
    // A fresh build (the old pairs' indices are stale), then the histories put back.
    soil.neighbors.first.clear();
    soil.neighbors.second.clear();
    soil.neighbors.shear.clear();
    soil.neighbors.build(&soil.grains.pos, &soil.grains.radius);
    for (i, j, s) in history {
        soil.neighbors.set_shear(i, j, s);
    }
}
