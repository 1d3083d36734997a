//! Packing fraction Φ in a rectangular window: the solid area of the disks inside the window
//! divided by the window area. Disks wholly inside count π r²; disks cut by the window edge are
//! integrated exactly in y and numerically in x (midpoint rule, `STRIPS` strips per disk,
//! relative error < 1e-5 of a disk area).

use crate::engine::{PeriodicX, Vec2};

const STRIPS: usize = 400;

/// A rectangle [x0, x1] × [y0, y1], m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
}

impl Window {
    /// Area, m².
    pub fn area(&self) -> f64 {
        (self.x1 - self.x0).max(0.0) * (self.y1 - self.y0).max(0.0)
    }
}

/// Area of the disk (centre c, radius r) inside the window, m².
pub fn disk_area_in(c: Vec2, r: f64, w: &Window) -> f64 {
    if c[0] - r >= w.x0 && c[0] + r <= w.x1 && c[1] - r >= w.y0 && c[1] + r <= w.y1 {
        return std::f64::consts::PI * r * r;
    }
    let xa = (c[0] - r).max(w.x0);
    let xb = (c[0] + r).min(w.x1);
    if xb <= xa || c[1] - r >= w.y1 || c[1] + r <= w.y0 {
        return 0.0;
    }
    let h = (xb - xa) / STRIPS as f64;
    let mut area = 0.0;
    for k in 0..STRIPS {
        let x = xa + (k as f64 + 0.5) * h;
        let half = (r * r - (x - c[0]) * (x - c[0])).max(0.0).sqrt();
        let lo = (c[1] - half).max(w.y0);
        let hi = (c[1] + half).min(w.y1);
        if hi > lo {
            area += (hi - lo) * h;
        }
    }
    area
}

/// Φ of the disks in the window.
pub fn packing_fraction(pos: &[Vec2], radius: &[f64], w: &Window) -> f64 {
    let solid: f64 = pos
        .iter()
        .zip(radius)
        .map(|(&c, &r)| disk_area_in(c, r, w))
        .sum();
    solid / w.area()
}

/// Φ of the disks in a window [0, W] across a period W along x: every disk counts with its
/// images at x ± W, so a disk cut by the seam adds its parts on both sides.
pub fn periodic_packing_fraction(pos: &[Vec2], radius: &[f64], w: &Window, p: PeriodicX) -> f64 {
    let solid: f64 = pos
        .iter()
        .zip(radius)
        .map(|(&c, &r)| {
            [-p.width_m, 0.0, p.width_m]
                .iter()
                .map(|s| disk_area_in([c[0] + s, c[1]], r, w))
                .sum::<f64>()
        })
        .sum();
    solid / w.area()
}

/// The measuring window of a deposit: `margin_m` away from the side walls and the floor, and
/// from the free surface, taken as the mean top (y + r) of the grains in the highest
/// `margin_m`-wide band... simply: the surface height is the `surface_quantile` of y + r.
pub fn bulk_window(
    pos: &[Vec2],
    radius: &[f64],
    x_min: f64,
    x_max: f64,
    y_floor: f64,
    margin_m: f64,
) -> Window {
    let mut tops: Vec<f64> = pos.iter().zip(radius).map(|(p, r)| p[1] + r).collect();
    tops.sort_by(f64::total_cmp);
    // Free surface: the 98th percentile of grain tops, robust against a few rattlers on top.
    let surface = if tops.is_empty() {
        y_floor
    } else {
        tops[((tops.len() - 1) as f64 * 0.98) as usize]
    };
    Window {
        x0: x_min + margin_m,
        x1: x_max - margin_m,
        y0: y_floor + margin_m,
        y1: surface - margin_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disk cut in half by the window edge has half its area inside; a quarter at a corner.
    #[test]
    fn cut_disks_have_geometric_areas() {
        let w = Window {
            x0: 0.0,
            x1: 1.0,
            y0: 0.0,
            y1: 1.0,
        };
        let r = 0.1;
        let full = std::f64::consts::PI * r * r;
        assert!((disk_area_in([0.5, 0.5], r, &w) - full).abs() < 1e-15);
        assert!((disk_area_in([0.0, 0.5], r, &w) / full - 0.5).abs() < 1e-5);
        assert!((disk_area_in([0.0, 0.0], r, &w) / full - 0.25).abs() < 1e-5);
        assert_eq!(disk_area_in([2.0, 0.5], r, &w), 0.0);
        // Circular segment: centre at distance a = r/2 outside the edge x = 0 ... inside part is
        // the segment of height r/2: area = r² acos(1/2) − (r/2) sqrt(r² − r²/4).
        let seg = r * r * (0.5f64).acos() - 0.5 * r * (r * r - 0.25 * r * r).sqrt();
        assert!((disk_area_in([-0.5 * r, 0.5], r, &w) - seg).abs() / seg < 1e-4);
    }

    /// Across a period, a lattice cut by the seam still gives π/4: the cut disks count on both
    /// sides; a walled window at the same place would miss them.
    #[test]
    fn periodic_window_counts_disks_cut_by_the_seam() {
        let r = 0.5;
        let mut pos = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                // Shifted by 0.3 and wrapped into [0, 10): the column at 9.8 straddles the seam.
                pos.push([(i as f64 + 0.8) % 10.0, j as f64 + 0.5]);
            }
        }
        let radius = vec![r; pos.len()];
        let w = Window {
            x0: 0.0,
            x1: 10.0,
            y0: 0.0,
            y1: 10.0,
        };
        let p = PeriodicX { width_m: 10.0 };
        let phi = periodic_packing_fraction(&pos, &radius, &w, p);
        assert!((phi - std::f64::consts::FRAC_PI_4).abs() < 1e-5, "{phi}");
        assert!(packing_fraction(&pos, &radius, &w) < std::f64::consts::FRAC_PI_4 - 0.01);
    }

    /// A square lattice of touching disks has Φ = π/4 in any window of whole cells.
    #[test]
    fn square_lattice_gives_pi_over_four() {
        let r = 0.5;
        let mut pos = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                pos.push([i as f64 + 0.5, j as f64 + 0.5]);
            }
        }
        let radius = vec![r; pos.len()];
        let w = Window {
            x0: 3.0,
            x1: 13.0,
            y0: 2.0,
            y1: 9.0,
        };
        let phi = packing_fraction(&pos, &radius, &w);
        assert!((phi - std::f64::consts::FRAC_PI_4).abs() < 1e-5, "{phi}");
        // A window cutting through cells still gives π/4 on average over a whole number of periods.
        let w = Window {
            x0: 3.3,
            x1: 13.3,
            y0: 2.7,
            y1: 9.7,
        };
        assert!((packing_fraction(&pos, &radius, &w) - std::f64::consts::FRAC_PI_4).abs() < 1e-5);
    }
}
