//! Checks of a grain configuration given by the user (a scene file's `[[grain]]` list, a LAMMPS
//! data file) before it is simulated: two grains that overlap by more than the contact model
//! allows (coincident or duplicated entries) would trip the stability monitor at the first check
//! with a message about the time step, which blames the wrong thing. Here the grains are named.

use crate::engine::{Soil, Vec2, Walls};
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::path::Path;

/// A pair of grains (indices, lower first) overlapping by more than allowed, and the overlap, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Overlap {
    pub first: usize,
    pub second: usize,
    pub overlap_m: f64,
}

/// The pair of grains whose overlap is the largest fraction of the pair's smaller radius,
/// (r_i + r_j − |x_i − x_j|) / min(r_i, r_j), above `max_fraction` (on a tie, the first in index
/// order); with `period_m`, pairs meet through their nearest image along x: O(N).
pub fn worst_relative_overlap(
    pos: &[Vec2],
    radius: &[f64],
    period_m: Option<f64>,
    max_fraction: f64,
) -> Option<Overlap> {
    let relative = |i: usize, j: usize, o: f64| o / radius[i].min(radius[j]);
    worst_by(pos, radius, period_m, relative, max_fraction)
}

/// The overlapping pair of largest `measure(i, j, overlap_m)` above `bound`.
fn worst_by(
    pos: &[Vec2],
    radius: &[f64],
    period_m: Option<f64>,
    measure: impl Fn(usize, usize, f64) -> f64,
    bound: f64,
) -> Option<Overlap> {
    let mut worst: Option<(f64, Overlap)> = None;
    for_each_overlap(pos, radius, period_m, |i, j, overlap_m| {
        let m = measure(i, j, overlap_m);
        let better = worst.is_none_or(|(w, o)| m > w || (m == w && (i, j) < (o.first, o.second)));
        if m > bound && better {
            worst = Some((
                m,
                Overlap {
                    first: i,
                    second: j,
                    overlap_m,
                },
            ));
        }
    });
    worst.map(|(_, o)| o)
}

/// Calls `visit(i, j, overlap_m)` for every pair i < j of disks that overlap
/// (r_i + r_j − |x_i − x_j| > 0), at least once each, found on a cell grid of side 2 r_max:
/// O(N). With `period_m`, x wraps with that period and pairs meet through their nearest image.
fn for_each_overlap(
    pos: &[Vec2],
    radius: &[f64],
    period_m: Option<f64>,
    mut visit: impl FnMut(usize, usize, f64),
) {
    let r_max = radius.iter().copied().fold(0.0, f64::max);
    if pos.len() < 2 || r_max <= 0.0 || r_max.is_nan() {
        return;
    }
    let side = 2.0 * r_max;
    // With a period, columns [0, n): the last one takes the remainder, so each is >= side wide.
    let columns = period_m.map(|w| ((w / side).floor() as i64).max(1));
    let cell = |p: Vec2| {
        let cy = (p[1] / side).floor() as i64;
        match (period_m, columns) {
            (Some(w), Some(n)) => (((p[0].rem_euclid(w) / side).floor() as i64).min(n - 1), cy),
            _ => ((p[0] / side).floor() as i64, cy),
        }
    };
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, &p) in pos.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i);
    }
    for (i, &p) in pos.iter().enumerate() {
        let (cx, cy) = cell(p);
        let mut xs: Vec<i64> = (cx - 1..=cx + 1)
            .map(|x| columns.map_or(x, |n| x.rem_euclid(n)))
            .collect();
        xs.sort_unstable();
        xs.dedup();
        for &x in &xs {
            for y in cy - 1..=cy + 1 {
                for &j in grid.get(&(x, y)).into_iter().flatten() {
                    if j <= i {
                        continue;
                    }
                    let mut dx = pos[j][0] - p[0];
                    if let Some(w) = period_m {
                        dx -= w * (dx / w).round();
                    }
                    let d = (dx.powi(2) + (pos[j][1] - p[1]).powi(2)).sqrt();
                    let overlap_m = radius[i] + radius[j] - d;
                    if overlap_m > 0.0 {
                        visit(i, j, overlap_m);
                    }
                }
            }
        }
    }
}

/// The first grain (index order) that lies outside the walls or overlaps one of them by more
/// than `max_fraction` of its own radius, with the wall's name.
pub fn outside_walls(
    pos: &[Vec2],
    radius: &[f64],
    walls: &Walls,
    max_fraction: f64,
) -> Option<(usize, &'static str)> {
    (0..pos.len()).find_map(|i| {
        let (p, r) = (pos[i], radius[i]);
        let beyond = |limit: Option<f64>, reach: f64, name: &'static str| {
            limit
                .filter(|&l| reach - l > max_fraction * r)
                .map(|_| name)
        };
        beyond(walls.left_x_m.map(|l| -l), r - p[0], "left")
            .or_else(|| beyond(walls.right_x_m, p[0] + r, "right"))
            .or_else(|| beyond(walls.bottom_y_m.map(|b| -b), r - p[1], "bottom"))
            .or_else(|| beyond(walls.top_y_m, p[1] + r, "top"))
            .map(|w| (i, w))
    })
}

/// Refuses a soil loaded from `path` (a saved packing or state) in which two grains overlap by
/// more than `max_fraction` of the pair's smaller radius, or a grain crosses a wall by more than
/// `max_fraction` of its own radius (the running monitor's rule, `Soil::check`). A settled packing overlaps by
/// about 1e-3 of a radius: such a file was damaged or made by hand, and stepping it would stop
/// at the first check with a time-step message that blames the wrong thing.
pub fn check_saved_soil(soil: &Soil, path: &Path, max_fraction: f64) -> Result<()> {
    let g = &soil.grains;
    let period = soil.period().map(|p| p.width_m);
    if let Some(o) = worst_relative_overlap(&g.pos, &g.radius, period, max_fraction) {
        let r = g.radius[o.first].min(g.radius[o.second]);
        return Err(Error::bad_file(
            path.display(),
            format!(
                "grains {} and {} (rows of /grains) overlap by {:.3e} m = {:.3} of the smaller radius {r:.3e} m: must be at most monitor.max_overlap_fraction = {max_fraction} of it (a settled packing overlaps by ~1e-3)",
                o.first,
                o.second,
                o.overlap_m,
                o.overlap_m / r
            ),
        ));
    }
    if let Some(w) = &soil.walls
        && let Some((k, wall)) = outside_walls(&g.pos, &g.radius, w, max_fraction)
    {
        return Err(Error::bad_file(
            path.display(),
            format!(
                "grain {k} (row of /grains) at [{:e}, {:e}] m crosses the {wall} wall by more than monitor.max_overlap_fraction = {max_fraction} of its radius {:.3e} m",
                g.pos[k][0], g.pos[k][1], g.radius[k]
            ),
        ));
    }
    Ok(())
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
            let mut brute: Option<(f64, Overlap)> = None;
            for i in 0..n {
                for j in i + 1..n {
                    let d =
                        ((pos[j][0] - pos[i][0]).powi(2) + (pos[j][1] - pos[i][1]).powi(2)).sqrt();
                    let o = radius[i] + radius[j] - d;
                    let f = o / radius[i].min(radius[j]);
                    if f > 0.1 && brute.is_none_or(|(b, _)| f > b) {
                        let pair = Overlap {
                            first: i,
                            second: j,
                            overlap_m: o,
                        };
                        brute = Some((f, pair));
                    }
                }
            }
            let got = worst_relative_overlap(&pos, &radius, None, 0.1);
            assert_eq!(got, brute.map(|(_, o)| o));
        }
    }

    /// Through the period: brute force over all pairs and their nearest images (x − W, x, x + W)
    /// gives the same worst relative overlap as the grid, for random disks in narrow and wide
    /// periods; a pair across the seam is found, and is none without the period.
    #[test]
    fn relative_overlap_through_the_period_matches_brute_force() {
        let mut x = 987654321u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for (k, width) in [0.009, 0.013, 0.05]
            .into_iter()
            .cycle()
            .take(15)
            .enumerate()
        {
            let n = 40;
            let pos: Vec<Vec2> = (0..n).map(|_| [width * next(), 0.03 * next()]).collect();
            let radius: Vec<f64> = (0..n).map(|_| 0.001 + 0.001 * next()).collect();
            let mut brute: Option<(f64, Overlap)> = None;
            for i in 0..n {
                for j in i + 1..n {
                    let dy = pos[j][1] - pos[i][1];
                    let d = [-width, 0.0, width]
                        .iter()
                        .map(|s| (pos[j][0] + s - pos[i][0]).hypot(dy))
                        .fold(f64::INFINITY, f64::min);
                    let o = radius[i] + radius[j] - d;
                    let f = o / radius[i].min(radius[j]);
                    if f > 0.3 && brute.is_none_or(|(b, _)| f > b) {
                        brute = Some((
                            f,
                            Overlap {
                                first: i,
                                second: j,
                                overlap_m: o,
                            },
                        ));
                    }
                }
            }
            let got = worst_relative_overlap(&pos, &radius, Some(width), 0.3);
            let want = brute.map(|(_, o)| o);
            assert_eq!(
                got.map(|o| (o.first, o.second)),
                want.map(|o| (o.first, o.second)),
                "case {k}"
            );
            if let (Some(g), Some(w)) = (got, want) {
                assert!((g.overlap_m - w.overlap_m).abs() < 1e-15, "case {k}");
            }
        }
        let (pos, radius) = ([[0.0002, 0.01], [0.0298, 0.01]], [0.001, 0.002]);
        let o = worst_relative_overlap(&pos, &radius, Some(0.03), 0.2).unwrap();
        assert_eq!((o.first, o.second), (0, 1));
        assert!((o.overlap_m - 0.0026).abs() < 1e-12, "{o:?}");
        assert_eq!(worst_relative_overlap(&pos, &radius, None, 0.2), None);
    }

    /// A grain crossing a wall is out by more than the fraction of its own radius: a big grain
    /// 0.3 mm into the floor (0.15 of its 2 mm) is in at 0.2, a small one 0.3 mm in (0.3 of
    /// its 1 mm) is out, whatever the other grains' radii.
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
        let (small, big) = (0.001, 0.002);
        let pos = [[0.01, 0.05], [0.05, big - 0.0003]];
        assert_eq!(outside_walls(&pos, &[small, big], &w, 0.2), None);
        let pos = [[0.05, small - 0.0003], [0.01, 0.05]];
        assert_eq!(
            outside_walls(&pos, &[small, big], &w, 0.2),
            Some((0, "bottom"))
        );
    }
}
