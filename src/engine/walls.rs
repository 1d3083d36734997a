//! Static frictional plane walls bounding a rectangular box [x_min, x_max] × [y_min, y_max].
//! Each wall is optional; a grain touching a wall uses the grain-grain contact law with m_eff = m.

use super::{Grains, contact_law::LawCoefficients};
use serde::{Deserialize, Serialize};

/// Which walls exist and where, m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Walls {
    pub left_x_m: Option<f64>,
    pub right_x_m: Option<f64>,
    pub bottom_y_m: Option<f64>,
    pub top_y_m: Option<f64>,
}

/// Inward unit normals of the four walls, in storage order left, right, bottom, top.
const NORMALS: [[f64; 2]; 4] = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]];

impl Walls {
    /// An open-topped box of width `width_m` with its floor at y = 0.
    pub fn open_box(width_m: f64) -> Self {
        Walls {
            left_x_m: Some(0.0),
            right_x_m: Some(width_m),
            bottom_y_m: Some(0.0),
            top_y_m: None,
        }
    }

    /// Wall positions in storage order (left, right, bottom, top).
    pub fn planes(&self) -> [Option<f64>; 4] {
        [self.left_x_m, self.right_x_m, self.bottom_y_m, self.top_y_m]
    }

    /// Distance from point `p` to wall `k` along its inward normal (positive inside).
    #[inline(always)]
    pub fn gap(k: usize, plane: f64, p: [f64; 2]) -> f64 {
        match k {
            0 => p[0] - plane,
            1 => plane - p[0],
            2 => p[1] - plane,
            _ => plane - p[1],
        }
    }

    /// Adds wall forces to every grain; `history` holds one tangential displacement per grain and
    /// wall. Returns the energy dissipated in the step, J.
    pub fn add_forces(
        &self,
        grains: &mut Grains,
        history: &mut [[f64; 4]],
        law: &LawCoefficients,
        dt: f64,
    ) -> f64 {
        let everyone: Vec<u32> = (0..grains.len() as u32).collect();
        let near = [&everyone[..]; 4];
        self.add_forces_near(grains, history, law, dt, near)
    }

    /// [`Walls::add_forces`] for the grains listed per wall (increasing indices) only: the others
    /// must be out of reach with zero history, so that skipping them changes nothing.
    pub fn add_forces_near(
        &self,
        grains: &mut Grains,
        history: &mut [[f64; 4]],
        law: &LawCoefficients,
        dt: f64,
        near: [&[u32]; 4],
    ) -> f64 {
        let mut dissipated = 0.0;
        let planes = self.planes();
        for (k, plane) in planes.iter().enumerate() {
            let Some(plane) = *plane else { continue };
            let n = NORMALS[k];
            let t = [-n[1], n[0]];
            for &i in near[k] {
                let i = i as usize;
                let r = grains.radius[i];
                let overlap = r - Self::gap(k, plane, grains.pos[i]);
                let h = &mut history[i][k];
                if overlap <= 0.0 {
                    dissipated += 0.5 * law.kt * *h * *h;
                    *h = 0.0;
                    continue;
                }
                let v = grains.vel_pred[i];
                let vn = v[0] * n[0] + v[1] * n[1];
                let vt = v[0] * t[0] + v[1] * t[1] - grains.omega_pred[i] * r;
                let (fn_, ft, de) = law.force(overlap, vn, vt, grains.sqrt_mass[i], h, dt);
                dissipated += de;
                grains.force[i][0] += fn_ * n[0] + ft * t[0];
                grains.force[i][1] += fn_ * n[1] + ft * t[1];
                grains.torque[i] -= r * ft;
            }
        }
        dissipated
    }

    /// Per wall, the grains (increasing indices) closer to it than their radius plus `reach_m`.
    pub fn grains_near(&self, grains: &Grains, reach_m: f64) -> [Vec<u32>; 4] {
        let mut out: [Vec<u32>; 4] = Default::default();
        for (k, plane) in self.planes().iter().enumerate() {
            let Some(plane) = *plane else { continue };
            out[k] = (0..grains.len())
                .filter(|&i| Self::gap(k, plane, grains.pos[i]) < grains.radius[i] + reach_m)
                .map(|i| i as u32)
                .collect();
        }
        out
    }

    /// Largest overlap of any grain with any wall, m.
    pub fn max_overlap(&self, grains: &Grains) -> f64 {
        let mut worst: f64 = 0.0;
        for (k, plane) in self.planes().iter().enumerate() {
            let Some(plane) = *plane else { continue };
            for i in 0..grains.len() {
                worst = worst.max(grains.radius[i] - Self::gap(k, plane, grains.pos[i]));
            }
        }
        worst
    }

    /// The grain overlapping a wall by the largest fraction of its own radius (a wall is a disk
    /// of infinite radius, so the pair's smaller radius is the grain's): (fraction, grain,
    /// wall name), or None if no grain touches a wall.
    pub fn worst_relative_overlap(&self, grains: &Grains) -> Option<(f64, usize, &'static str)> {
        const NAMES: [&str; 4] = ["left", "right", "bottom", "top"];
        let mut worst: Option<(f64, usize, &'static str)> = None;
        for (k, plane) in self.planes().iter().enumerate() {
            let Some(plane) = *plane else { continue };
            for i in 0..grains.len() {
                let overlap = grains.radius[i] - Self::gap(k, plane, grains.pos[i]);
                let f = overlap / grains.radius[i];
                if overlap > 0.0 && worst.is_none_or(|w| f > w.0) {
                    worst = Some((f, i, NAMES[k]));
                }
            }
        }
        worst
    }
}
