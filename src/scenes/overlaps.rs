//! Checks of a grain configuration given by the user (a scene file's `[[grain]]` list, a LAMMPS
//! data file) before it is simulated: two grains that overlap by more than the contact model
//! allows (coincident or duplicated entries) would trip the stability monitor at the first check
//! with a message about the time step, which blames the wrong thing. Here the grains are named.

use crate::engine::{Vec2, Walls};
use std::collections::HashMap;

/// A pair of grains (indices, lower first) overlapping by more than allowed, and the overlap, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Overlap {
    pub first: usize,
    pub second: usize,
    pub overlap_m: f64,
}

/// The pair of grains whose overlap r_i + r_j − |x_i − x_j| exceeds `max_overlap_m` by the most
/// (on a tie, the first in index order), found on a cell grid of side 2 r_max: O(N).
pub fn worst_overlap(pos: &[Vec2], radius: &[f64], max_overlap_m: f64) -> Option<Overlap> {
    let r_max = radius.iter().copied().fold(0.0, f64::max);
    if pos.len() < 2 || r_max <= 0.0 || r_max.is_nan() {
        return None;
    }
    let side = 2.0 * r_max;
    let cell = |p: Vec2| ((p[0] / side).floor() as i64, (p[1] / side).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, &p) in pos.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i);
    }
    let mut worst: Option<Overlap> = None;
    for (i, &p) in pos.iter().enumerate() {
        let (cx, cy) = cell(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &j in grid.get(&(cx + dx, cy + dy)).into_iter().flatten() {
                    if j <= i {
                        continue;
                    }
                    let d = ((pos[j][0] - p[0]).powi(2) + (pos[j][1] - p[1]).powi(2)).sqrt();
                    let overlap_m = radius[i] + radius[j] - d;
                    let better = worst.is_none_or(|w| {
                        overlap_m > w.overlap_m
                            || (overlap_m == w.overlap_m && (i, j) < (w.first, w.second))
                    });
                    if overlap_m > max_overlap_m && better {
                        worst = Some(Overlap {
                            first: i,
                            second: j,
                            overlap_m,
                        });
                    }
                }
            }
        }
    }
    worst
}

/// The first grain (index order) that lies outside the walls or overlaps one of them by more
/// than `max_overlap_m`, with the wall's name.
pub fn outside_walls(
    pos: &[Vec2],
    radius: &[f64],
    walls: &Walls,
    max_overlap_m: f64,
) -> Option<(usize, &'static str)> {
    (0..pos.len()).find_map(|i| {
        let (p, r) = (pos[i], radius[i]);
        let beyond = |limit: Option<f64>, reach: f64, name: &'static str| {
            limit.filter(|&l| reach - l > max_overlap_m).map(|_| name)
        };
        beyond(walls.left_x_m.map(|l| -l), r - p[0], "left")
            .or_else(|| beyond(walls.right_x_m, p[0] + r, "right"))
            .or_else(|| beyond(walls.bottom_y_m.map(|b| -b), r - p[1], "bottom"))
            .or_else(|| beyond(walls.top_y_m, p[1] + r, "top"))
            .map(|w| (i, w))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force over all pairs gives the same worst pair as the grid, for random disks.
    #[test]
    fn grid_search_matches_brute_force() {
        let mut x = 12345u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..20 {
            let n = 60;
            let pos: Vec<Vec2> = (0..n)
                .map(|_| [0.05 * next() - 0.02, 0.05 * next()])
                .collect();
            let radius: Vec<f64> = (0..n).map(|_| 0.001 + 0.002 * next()).collect();
            let mut brute: Option<Overlap> = None;
            for i in 0..n {
                for j in i + 1..n {
                    let d =
                        ((pos[j][0] - pos[i][0]).powi(2) + (pos[j][1] - pos[i][1]).powi(2)).sqrt();
                    let o = radius[i] + radius[j] - d;
                    if o > 1e-4 && brute.is_none_or(|b| o > b.overlap_m) {
                        brute = Some(Overlap {
                            first: i,
                            second: j,
                            overlap_m: o,
                        });
                    }
                }
            }
            assert_eq!(worst_overlap(&pos, &radius, 1e-4), brute);
        }
    }

    #[test]
    fn grains_beyond_a_wall_are_found() {
        let w = Walls {
            left_x_m: Some(0.0),
            right_x_m: Some(0.1),
            bottom_y_m: Some(0.0),
            top_y_m: None,
        };
        let r = [0.001; 3];
        assert_eq!(
            outside_walls(&[[0.01, 0.01], [0.05, 0.0011]], &r, &w, 1e-4),
            None
        );
        assert_eq!(
            outside_walls(&[[0.01, 0.01], [0.2, 0.01]], &r, &w, 1e-4),
            Some((1, "right"))
        );
        assert_eq!(
            outside_walls(&[[0.01, -0.5]], &r, &w, 1e-4),
            Some((0, "bottom"))
        );
    }
}
