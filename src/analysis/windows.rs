//! Which θ windows count, and S estimated independently of where the windows start.
//!
//! - **Bulk only.** A window of the centre line counts only when every point of it lies at least
//!   a margin inside the soil: above the floor, below the free surface and away from any side
//!   wall (periodic sides have none). The growth scenes use margin = d_max + R_r, so the root's
//!   surface, not just its axis, stays d_max (one layer of the largest grains) from every
//!   boundary: closer, the wall-ordered layering and the free surface's low pressure change the
//!   root's path. A window that fails is counted as excluded with the first boundary it
//!   violates, in the order floor, surface, wall.
//! - **Phases.** The paper's grid of disjoint ⟨d⟩ windows from the root's start (phase 0) makes
//!   S depend on where a joint falls relative to a window edge. The headline estimator averages
//!   S over [`PHASES`] grids shifted by k·w/[`PHASES`], k = 0…[`PHASES`]−1: each θ still spans one
//!   ⟨d⟩ (the paper's definition), but no grid position is singled out. Phase 0 is kept as the
//!   literal S.

use super::shape::{
    Tangent, cumulative_arc_length, phased_redirection_angles, points_between, shape_parameter,
};

/// Number of window phases of the phase-averaged S.
pub const PHASES: usize = 8;

/// The bulk of a soil box: where a counted window must lie. Heights and positions in m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bulk {
    pub floor_y_m: f64,
    pub surface_y_m: f64,
    /// x of the left and right side walls; None with periodic sides.
    pub walls_x_m: Option<[f64; 2]>,
    /// Smallest distance of a counted window's centre line from every boundary, m.
    pub margin_m: f64,
}

/// Why a window does not count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exclusion {
    Floor,
    Surface,
    Wall,
}

impl Bulk {
    /// The first boundary (floor, surface, wall) that point `p` is closer to than the margin.
    pub fn exclusion(&self, p: [f64; 2]) -> Option<Exclusion> {
        let m = self.margin_m;
        if p[1] < self.floor_y_m + m {
            Some(Exclusion::Floor)
        } else if p[1] > self.surface_y_m - m {
            Some(Exclusion::Surface)
        } else if self
            .walls_x_m
            .is_some_and(|[l, r]| p[0] < l + m || p[0] > r - m)
        {
            Some(Exclusion::Wall)
        } else {
            None
        }
    }

    /// The first boundary any of `points` violates, in the order floor, surface, wall.
    pub fn exclusion_of(&self, points: &[[f64; 2]]) -> Option<Exclusion> {
        let found: Vec<Exclusion> = points.iter().filter_map(|&p| self.exclusion(p)).collect();
        [Exclusion::Floor, Exclusion::Surface, Exclusion::Wall]
            .into_iter()
            .find(|e| found.contains(e))
    }
}

/// Windows counted and excluded (with the reason).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WindowCounts {
    pub counted: usize,
    pub floor: usize,
    pub surface: usize,
    pub wall: usize,
}

impl WindowCounts {
    pub fn excluded(&self) -> usize {
        self.floor + self.surface + self.wall
    }

    pub fn total(&self) -> usize {
        self.counted + self.excluded()
    }

    /// Excluded / total; NaN with no window.
    pub fn excluded_share(&self) -> f64 {
        self.excluded() as f64 / self.total() as f64
    }

    pub fn add(&mut self, o: &WindowCounts) {
        self.counted += o.counted;
        self.floor += o.floor;
        self.surface += o.surface;
        self.wall += o.wall;
    }

    fn note(&mut self, e: Option<Exclusion>) {
        match e {
            None => self.counted += 1,
            Some(Exclusion::Floor) => self.floor += 1,
            Some(Exclusion::Surface) => self.surface += 1,
            Some(Exclusion::Wall) => self.wall += 1,
        }
    }
}

/// The θ of the counted windows of one grid and the counts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Windowed {
    pub theta_rad: Vec<f64>,
    pub counts: WindowCounts,
    /// Lowest and highest y of the counted windows' centre line, m (None with none counted):
    /// the depth band the θ come from.
    pub counted_y_m: Option<[f64; 2]>,
}

/// θ (rad, [`Tangent::Joint`]) of the windows of width `window_m` shifted by `phase_m` that lie in
/// the bulk, and the counts.
pub fn bulk_windows(line: &[[f64; 2]], window_m: f64, phase_m: f64, bulk: &Bulk) -> Windowed {
    let theta = phased_redirection_angles(line, window_m, phase_m, Tangent::Joint);
    let cum = cumulative_arc_length(line);
    let mut out = Windowed::default();
    for (i, t) in theta.into_iter().enumerate() {
        let s0 = phase_m + i as f64 * window_m;
        let pts = points_between(line, &cum, s0, s0 + window_m);
        let e = bulk.exclusion_of(&pts);
        out.counts.note(e);
        if e.is_none() {
            out.theta_rad.push(t);
            for p in &pts {
                let [lo, hi] = out.counted_y_m.get_or_insert([p[1], p[1]]);
                *lo = lo.min(p[1]);
                *hi = hi.max(p[1]);
            }
        }
    }
    out
}

/// [`bulk_windows`] for each of the `phases` grids k·w/phases, k = 0…phases−1 (phase 0 first).
pub fn phased_bulk_windows(
    line: &[[f64; 2]],
    window_m: f64,
    bulk: &Bulk,
    phases: usize,
) -> Vec<Windowed> {
    (0..phases)
        .map(|k| bulk_windows(line, window_m, k as f64 * window_m / phases as f64, bulk))
        .collect()
}

/// The phase-averaged S: the mean over phases of S (population s.d.) of each phase's θ, where
/// `phase_thetas[k]` holds phase k's θ (of one run, or pooled over runs). Phases without a
/// counted window are skipped; NaN when none has one.
pub fn phase_averaged_s(phase_thetas: &[Vec<f64>]) -> f64 {
    let s: Vec<f64> = phase_thetas
        .iter()
        .filter(|t| !t.is_empty())
        .map(|t| shape_parameter(t))
        .collect();
    super::shape::mean(&s)
}

/// Fewest runs (seeds) a cell needs for a bootstrap interval. With n runs the bootstrap has
/// only C(2n−1, n) distinct resamples (3 for n = 2, 10 for 3, 35 for 4) and the percentile
/// interval of a spread statistic collapses towards the estimate; below this a cell reports
/// "too few seeds" instead of an interval.
pub const MIN_RUNS_FOR_INTERVAL: usize = 5;

/// The phase-averaged S of runs pooled: for each phase the θ of all runs are pooled, then
/// [`phase_averaged_s`]. `runs[r][k]` holds run r's θ at phase k.
pub fn pooled_phase_s(runs: &[&[Vec<f64>]]) -> f64 {
    let phases = runs.iter().map(|r| r.len()).max().unwrap_or(0);
    let pooled: Vec<Vec<f64>> = (0..phases)
        .map(|k| {
            runs.iter()
                .filter_map(|r| r.get(k))
                .flat_map(|t| t.iter().copied())
                .collect()
        })
        .collect();
    phase_averaged_s(&pooled)
}

/// [`pooled_phase_s`] with a percentile-bootstrap interval at `level` that resamples whole runs
/// (a run's windows are correlated along its line, so they are not independent samples). The
/// interval is (NaN, NaN) with fewer than [`MIN_RUNS_FOR_INTERVAL`] runs.
pub fn pooled_phase_s_ci(
    runs: &[&[Vec<f64>]],
    level: f64,
    resamples: usize,
    seed: u64,
) -> (f64, f64, f64) {
    let estimate = pooled_phase_s(runs);
    if runs.len() < MIN_RUNS_FOR_INTERVAL {
        return (estimate, f64::NAN, f64::NAN);
    }
    let idx: Vec<f64> = (0..runs.len()).map(|i| i as f64).collect();
    let stat = |sel: &[f64]| {
        let picked: Vec<&[Vec<f64>]> = sel.iter().map(|&i| runs[i as usize]).collect();
        pooled_phase_s(&picked)
    };
    super::stats::bootstrap_ci(&idx, stat, level, resamples, seed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn open_box() -> Bulk {
        Bulk {
            floor_y_m: -100.0,
            surface_y_m: 100.0,
            walls_x_m: None,
            margin_m: 1.0,
        }
    }

    /// Straight down along x = 0 from y = 0, `n` unit elements, then `m` unit elements along +x.
    fn l_line(n: usize, m: usize) -> Vec<[f64; 2]> {
        let mut line: Vec<[f64; 2]> = (0..=n).map(|k| [0.0, -(k as f64)]).collect();
        line.extend((1..=m).map(|k| [k as f64, -(n as f64)]));
        line
    }

    #[test]
    fn windows_near_each_boundary_are_excluded_with_their_reason() {
        // 10 m down from y = 0, windows of 1 m; surface at 0, floor at −10, margin 1.5:
        // windows (0,1] and (1,2] touch the surface band y > −1.5, (8,9] and (9,10] the floor band.
        let line = l_line(10, 0);
        let bulk = Bulk {
            floor_y_m: -10.0,
            surface_y_m: 0.0,
            walls_x_m: None,
            margin_m: 1.5,
        };
        let w = bulk_windows(&line, 1.0, 0.0, &bulk);
        assert_eq!(
            w.counts,
            WindowCounts {
                counted: 6,
                floor: 2,
                surface: 2,
                wall: 0
            }
        );
        assert_eq!(w.theta_rad.len(), 6);
        // The counted windows (2,8] span y from −8 to −2.
        assert_eq!(w.counted_y_m, Some([-8.0, -2.0]));
        // A wall 1.2 m to the right excludes everything; walls far away exclude nothing more.
        let walled = Bulk {
            walls_x_m: Some([-50.0, 1.2]),
            ..bulk
        };
        let w = bulk_windows(&line, 1.0, 0.0, &walled);
        assert_eq!(w.counts.wall, 6);
        assert_eq!(w.counts.counted, 0);
        let far = Bulk {
            walls_x_m: Some([-50.0, 50.0]),
            ..bulk
        };
        assert_eq!(bulk_windows(&line, 1.0, 0.0, &far).counts.counted, 6);
        assert!((w.counts.excluded_share() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_vertex_inside_the_band_excludes_its_window() {
        // A V with its end points at y = 0 and its vertex at y = −1; the floor band is y < −0.5.
        let line = vec![[0.0, 0.0], [1.0, -1.0], [2.0, 0.0]];
        let bulk = Bulk {
            floor_y_m: -1.5,
            surface_y_m: 10.0,
            walls_x_m: None,
            margin_m: 1.0,
        };
        let w = bulk_windows(&line, 2.0 * 2f64.sqrt(), 0.0, &bulk);
        assert_eq!(w.counts.floor, 1);
        assert_eq!(w.counts.counted, 0);
        // The end points alone would have passed.
        assert_eq!(bulk.exclusion([0.0, 0.0]), None);
        assert_eq!(bulk.exclusion([2.0, 0.0]), None);
    }

    #[test]
    fn phases_shift_the_grid() {
        // One right-angle corner at arc length 10 in 1 m elements; windows of 3 m.
        let line = l_line(10, 10);
        let p = phased_bulk_windows(&line, 3.0, &open_box(), 3);
        // Phase 0: windows (0,3],…,(15,18]: 6 windows, corner in (9,12].
        // Phase 1 m: (1,4],…,(16,19]: 6 windows, corner in (7,10]... (10 is the end of (7,10]).
        // Phase 2 m: (2,5],…,(17,20]: 6 windows, corner in (8,11].
        for w in &p {
            assert_eq!(w.theta_rad.len(), 6);
            let turns: Vec<f64> = w
                .theta_rad
                .iter()
                .copied()
                .filter(|t| t.abs() > 0.0)
                .collect();
            assert_eq!(turns.len(), 1);
            assert!((turns[0] - FRAC_PI_2).abs() < 1e-12);
        }
        // S of one π/2 among six windows: sqrt(1/6 − 1/36)·π/2 for every phase.
        let s = (1.0f64 / 6.0 - 1.0 / 36.0).sqrt() * FRAC_PI_2;
        let th: Vec<Vec<f64>> = p.into_iter().map(|w| w.theta_rad).collect();
        assert!((phase_averaged_s(&th) - s).abs() < 1e-12);
    }

    #[test]
    fn phase_average_is_a_mean_of_phase_s_and_skips_empty_phases() {
        let a = vec![0.1, -0.1]; // S = 0.1
        let b = vec![0.3, -0.3, 0.3, -0.3]; // S = 0.3
        assert!((phase_averaged_s(&[a.clone(), b.clone()]) - 0.2).abs() < 1e-15);
        assert!((phase_averaged_s(&[a, Vec::new(), b]) - 0.2).abs() < 1e-15);
        assert!(phase_averaged_s(&[Vec::new()]).is_nan());
    }

    #[test]
    fn pooled_interval_needs_enough_runs_and_resamples_runs() {
        let run = |a: f64| vec![vec![a, -a], vec![a, -a, a, -a]]; // S = a at both phases
        let runs: Vec<Vec<Vec<f64>>> = (1..=6).map(|k| run(0.1 * k as f64)).collect();
        let refs: Vec<&[Vec<f64>]> = runs.iter().map(|r| r.as_slice()).collect();
        // Too few runs: an estimate, no interval.
        let (s, lo, hi) = pooled_phase_s_ci(&refs[..MIN_RUNS_FOR_INTERVAL - 1], 0.95, 500, 1);
        assert!(s.is_finite() && lo.is_nan() && hi.is_nan());
        // Enough: the interval lies within the range of the runs' own S (a resample of whole
        // runs pools θ of magnitude 0.1..0.6 only) and contains the estimate.
        let (s, lo, hi) = pooled_phase_s_ci(&refs, 0.95, 500, 1);
        assert!(
            lo <= s && s <= hi && lo >= 0.1 - 1e-12 && hi <= 0.6 + 1e-12,
            "{lo} {s} {hi}"
        );
        assert!(hi - lo > 0.05);
        // Identical runs: a degenerate interval at their common S.
        let same: Vec<&[Vec<f64>]> = vec![runs[2].as_slice(); 6];
        let (s, lo, hi) = pooled_phase_s_ci(&same, 0.95, 200, 3);
        assert!((s - 0.3).abs() < 1e-12 && (lo - s).abs() < 1e-12 && (hi - s).abs() < 1e-12);
    }

    #[test]
    fn phase_average_removes_the_grid_dependence_of_a_periodic_zigzag() {
        // A zigzag of turns ±74° every 1 m, windows of 1.5 m: with phase 0 the windows alternate
        // between holding one and two joints, and which joints share a window depends on where
        // the line starts. Starting the same shape 0.75 m earlier changes S at phase 0; the
        // average over many phases hardly moves (it is the average over grid positions).
        let zig = |offset: f64| -> Vec<[f64; 2]> {
            let mut pts: Vec<[f64; 2]> = (0..40)
                .map(|k| [k as f64 * 0.8, if k % 2 == 0 { 0.0 } else { 0.6 }])
                .collect();
            pts[0] = [-0.8 * offset, -0.6 * offset]; // the same shape, started `offset` earlier
            pts
        };
        let w = 1.5;
        let bulk = open_box();
        let sets = |offset: f64| -> Vec<Vec<f64>> {
            phased_bulk_windows(&zig(offset), w, &bulk, 60)
                .into_iter()
                .map(|x| x.theta_rad)
                .collect()
        };
        let (a, b) = (sets(0.0), sets(0.75));
        let lit = |s: &Vec<Vec<f64>>| shape_parameter(&s[0]);
        assert!((lit(&a) - lit(&b)).abs() > 0.05);
        assert!(
            (phase_averaged_s(&a) - phase_averaged_s(&b)).abs() < 0.05 * phase_averaged_s(&a),
            "{} vs {}",
            phase_averaged_s(&a),
            phase_averaged_s(&b)
        );
    }
}
