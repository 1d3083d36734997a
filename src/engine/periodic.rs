//! Periodic side boundaries: x wraps with period W, y does not (LAMMPS `boundary p f p` in 2D).
//!
//! Grains are stored wrapped into [0, W). A pair's separation uses the minimum image
//! dx − W round(dx/W), so a pair is seen once, through its nearest image, as long as every
//! interaction range stays below W/2 (the cell grid needs ≥ 3 cells across W, see
//! [`super::cells`]). Contact histories are keyed by the pair's indices, so wrapping a position
//! never touches them. Long bodies (the root, the rod) are not wrapped: their contacts use the
//! grain image nearest to each capsule.

use super::Vec2;
use serde::{Deserialize, Serialize};

/// A period W (m) along x; the primary cell is [0, W).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeriodicX {
    pub width_m: f64,
}

impl PeriodicX {
    /// `x` mapped into [0, W) (exact for |x| < 2W; any finite x otherwise).
    #[inline(always)]
    pub fn wrap(&self, x: f64) -> f64 {
        let w = self.width_m;
        let y = if x >= w {
            x - w
        } else if x < 0.0 {
            x + w
        } else {
            return x;
        };
        if (0.0..w).contains(&y) {
            y
        } else {
            let z = y - w * (y / w).floor();
            // floor can round z up to W for a tiny negative y.
            if z >= w { 0.0 } else { z }
        }
    }

    /// Minimum image of a separation between two wrapped coordinates (|dx| < W): branch-free
    /// selects, no division.
    #[inline(always)]
    pub fn nearest(&self, dx: f64) -> f64 {
        let w = self.width_m;
        let h = 0.5 * w;
        if dx > h {
            dx - w
        } else if dx < -h {
            dx + w
        } else {
            dx
        }
    }

    /// Minimum image of any separation (an unwrapped body against a wrapped grain).
    #[inline]
    pub fn nearest_any(&self, dx: f64) -> f64 {
        dx - self.width_m * (dx / self.width_m).round()
    }
}

/// Separation b − a along x under an optional period.
#[inline(always)]
pub fn separation_x(period: Option<PeriodicX>, a: f64, b: f64) -> f64 {
    match period {
        Some(p) => p.nearest(b - a),
        None => b - a,
    }
}

/// Displacement q − p (2D) under an optional period (both wrapped).
#[inline(always)]
pub fn displacement(period: Option<PeriodicX>, p: Vec2, q: Vec2) -> Vec2 {
    [separation_x(period, p[0], q[0]), q[1] - p[1]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wrapping lands in [0, W) and differs from the input by a whole number of periods;
    /// the minimum image is the shortest representative.
    #[test]
    fn wrap_and_nearest_image() {
        let p = PeriodicX { width_m: 0.1 };
        for &x in &[
            0.0,
            0.05,
            0.0999999,
            0.1,
            0.1 + 1e-17,
            -1e-300,
            -0.03,
            0.17,
            -0.19,
            0.35,
        ] {
            let y = p.wrap(x);
            assert!((0.0..0.1).contains(&y), "{x} -> {y}");
            let k = ((x - y) / 0.1).round();
            assert!((x - y - k * 0.1).abs() < 1e-15, "{x} -> {y}");
        }
        assert_eq!(p.nearest(0.09), 0.09 - 0.1);
        assert_eq!(p.nearest(-0.09), -0.09 + 0.1);
        assert_eq!(p.nearest(0.02), 0.02);
        assert!((p.nearest_any(0.33) - 0.03).abs() < 1e-15);
        assert!((p.nearest_any(-0.28) - 0.02).abs() < 1e-15);
    }
}
