//! Root centre-line geometry: arc length, resampling, re-direction angles θ_i, the shape
//! parameter S (Fakih et al. 2017, §3, eq. 2) and tortuosity.
//!
//! A centre line is a polyline `&[[f64; 2]]` in metres, ordered from the root base to the tip;
//! its points are the joints between straight root elements.
//!
//! # Tangent direction along the line
//! The direction of segment `j` is φ_j = atan2(Δy, Δx). It is *unwrapped*: φ_0 is the atan2 of
//! the first segment and φ_{j+1} = φ_j + τ_j, where τ_j ∈ (−π, π] is the signed turning angle at
//! the joint between segments j and j+1 (positive = counter-clockwise). So a line that curls
//! once around counter-clockwise has gained exactly 2π of direction, not 0.
//! Zero-length segments (repeated points, |Δ| ≤ 1e-12 × total length) are dropped first; a
//! reversal (τ = ±π) counts as +π.
//!
//! Two tangent models φ(s) of arc length s are offered:
//! - [`Tangent::Joint`] (default, used by [`redirection_angles`]): the tangent is the direction of
//!   the element containing s, i.e. a step function that jumps by τ_j exactly at the joint
//!   (right-continuous: at a joint it already has the outgoing element's direction). This is the
//!   paper's "total change of direction of root elements" and it is exact for a chain of straight
//!   elements — no resampling is involved.
//! - [`Tangent::Smooth`]: φ equals φ_j at the midpoint of segment j and is linearly interpolated
//!   in s between midpoints (constant before the first and after the last midpoint); each
//!   joint's turn is spread over the half-segments on either side of it. This removes the
//!   quantisation (a window holding 2 or 3 joints) when the elements are not much shorter than
//!   the window, and on a uniformly discretised circle it has exactly constant curvature.

/// Which tangent-direction model φ(s) the re-direction angles are computed from; see the
/// [module documentation](self).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Tangent {
    /// Direction of the element containing s; each joint's turn is counted where the joint is.
    #[default]
    Joint,
    /// Piecewise-linear interpolation of the element directions between element midpoints.
    Smooth,
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

/// Total arc length of the polyline (sum of segment lengths), m. 0 for fewer than 2 points.
pub fn arc_length(line: &[[f64; 2]]) -> f64 {
    line.windows(2).map(|w| norm(sub(w[1], w[0]))).sum()
}

/// Wraps an angle (rad) into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut r = a.rem_euclid(two_pi); // [0, 2π)
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

/// Points of the polyline at arc lengths 0, ds, 2 ds, … (m), up to and including the total
/// length L when L is a multiple of `ds` (within 1e-9 relative); the tip itself is *not*
/// appended otherwise. The first point is always `line[0]`. Positions are linearly interpolated
/// along the segments. Returns an empty vector for an empty line or a `ds` that is not a
/// positive finite number; a line of zero length gives just its first point.
pub fn resample(line: &[[f64; 2]], ds: f64) -> Vec<[f64; 2]> {
    if line.is_empty() || !(ds > 0.0 && ds.is_finite()) {
        return Vec::new();
    }
    let total = arc_length(line);
    let n = (total / ds * (1.0 + 1e-9)).floor() as usize;
    let mut out = Vec::with_capacity(n + 1);
    out.push(line[0]);
    let mut seg = 0usize; // current segment index
    let mut seg_start = 0.0; // arc length at start of segment `seg`
    for k in 1..=n {
        let s = (k as f64 * ds).min(total);
        // Advance to the segment containing s.
        loop {
            if seg + 1 >= line.len() {
                break;
            }
            let len = norm(sub(line[seg + 1], line[seg]));
            if seg_start + len >= s || seg + 2 >= line.len() {
                let t = if len > 0.0 {
                    ((s - seg_start) / len).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (a, b) = (line[seg], line[seg + 1]);
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
                break;
            }
            seg_start += len;
            seg += 1;
        }
    }
    out
}

/// Segments of a line after dropping zero-length ones: (start arc length, length, unwrapped
/// direction φ_j) for each.
fn segments(line: &[[f64; 2]]) -> Vec<(f64, f64, f64)> {
    let total = arc_length(line);
    let tol = 1e-12 * total;
    let mut out: Vec<(f64, f64, f64)> = Vec::new();
    let mut s = 0.0;
    for w in line.windows(2) {
        let d = sub(w[1], w[0]);
        let len = norm(d);
        if len <= tol || !len.is_finite() {
            s += if len.is_finite() { len } else { 0.0 };
            continue;
        }
        let dir = d[1].atan2(d[0]);
        let phi = match out.last() {
            None => dir,
            Some(&(_, _, prev)) => prev + wrap_angle(dir - prev),
        };
        out.push((s, len, phi));
        s += len;
    }
    out
}

/// Unwrapped tangent direction φ(s) (rad) under `model`, for `segs` from [`segments`].
fn phi_at(segs: &[(f64, f64, f64)], s: f64, model: Tangent) -> f64 {
    match model {
        Tangent::Joint => {
            // Last segment whose start is ≤ s (right-continuous step function).
            let idx = segs.partition_point(|&(s0, _, _)| s0 <= s);
            segs[idx.saturating_sub(1)].2
        }
        Tangent::Smooth => {
            let mid = |j: usize| segs[j].0 + 0.5 * segs[j].1;
            // First segment whose midpoint is > s.
            let k = segs.partition_point(|&(s0, l, _)| s0 + 0.5 * l <= s);
            if k == 0 {
                segs[0].2
            } else if k == segs.len() {
                segs[segs.len() - 1].2
            } else {
                let (m0, m1) = (mid(k - 1), mid(k));
                let t = (s - m0) / (m1 - m0);
                segs[k - 1].2 + t * (segs[k].2 - segs[k - 1].2)
            }
        }
    }
}

/// Re-direction angles θ_i (rad) over consecutive, non-overlapping arc-length windows of length
/// `window_m` (m; the paper uses the mean grain diameter ⟨d⟩), with the [`Tangent::Joint`] model.
///
/// Window i covers arc length (i·w, (i+1)·w] measured from the base, and
/// θ_i = φ((i+1)·w) − φ(i·w) with the unwrapped direction φ of the module documentation; this
/// equals the sum of the signed turning angles (each wrapped into (−π, π]) at the joints lying in
/// (i·w, (i+1)·w]. A joint exactly on a window boundary is therefore counted in the window that
/// ends there. The result is exact for the polyline (no resampling). Turns accumulate, so a full
/// loop inside one window gives 2π. The incomplete last window is dropped: there are
/// ⌊L/w⌋ windows (1e-9 relative tolerance). Empty result for fewer than 2 distinct points or a
/// `window_m` that is not a positive finite number.
pub fn redirection_angles(line: &[[f64; 2]], window_m: f64) -> Vec<f64> {
    redirection_angles_with(line, window_m, Tangent::Joint)
}

/// Re-direction angles θ_i (rad) as [`redirection_angles`], with a chosen tangent model
/// (see [`Tangent`]). With [`Tangent::Smooth`] the joint turns are spread between element
/// midpoints, so a turn near a window boundary is shared between the two windows.
pub fn redirection_angles_with(line: &[[f64; 2]], window_m: f64, model: Tangent) -> Vec<f64> {
    phased_redirection_angles(line, window_m, 0.0, model)
}

/// Re-direction angles over the windows (φ + i·w, φ + (i+1)·w], i = 0, 1, …, of a grid shifted by
/// the phase φ = `phase_m` (m, in [0, w)) from the base: the part (0, φ] before the first window
/// and the incomplete last window are dropped, so there are ⌊(L − φ)/w⌋ windows (1e-9 relative
/// tolerance). φ = 0 is [`redirection_angles_with`]. Empty for a degenerate line, a `window_m`
/// that is not positive and finite, or a phase outside [0, w).
pub fn phased_redirection_angles(
    line: &[[f64; 2]],
    window_m: f64,
    phase_m: f64,
    model: Tangent,
) -> Vec<f64> {
    if !(window_m > 0.0 && window_m.is_finite() && (0.0..window_m).contains(&phase_m)) {
        return Vec::new();
    }
    let segs = segments(line);
    if segs.is_empty() {
        return Vec::new();
    }
    let total = arc_length(line);
    let n = ((total - phase_m) / window_m * (1.0 + 1e-9))
        .floor()
        .max(0.0) as usize;
    let mut prev = phi_at(&segs, phase_m, model);
    (1..=n)
        .map(|i| {
            let next = phi_at(&segs, phase_m + i as f64 * window_m, model);
            let theta = next - prev;
            prev = next;
            theta
        })
        .collect()
}

/// Arc length from the base to each point of the line (first entry 0), m.
pub fn cumulative_arc_length(line: &[[f64; 2]]) -> Vec<f64> {
    let mut s = 0.0;
    let mut out = Vec::with_capacity(line.len());
    for (i, p) in line.iter().enumerate() {
        if i > 0 {
            s += norm(sub(*p, line[i - 1]));
        }
        out.push(s);
    }
    out
}

/// The points of the line between arc lengths s0 < s1 (m): the two interpolated end points and
/// every vertex strictly between them; `cum` is [`cumulative_arc_length`] of `line`. A straight
/// polyline piece lies in the convex hull of these, so a convex region holds the whole piece
/// exactly when it holds them all.
pub fn points_between(line: &[[f64; 2]], cum: &[f64], s0: f64, s1: f64) -> Vec<[f64; 2]> {
    let at = |s: f64| -> [f64; 2] {
        let j = cum.partition_point(|&c| c <= s).clamp(1, line.len() - 1);
        let (a, b) = (line[j - 1], line[j]);
        let len = cum[j] - cum[j - 1];
        let t = if len > 0.0 {
            ((s - cum[j - 1]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    };
    if line.len() < 2 {
        return line.to_vec();
    }
    let mut out = vec![at(s0)];
    out.extend(
        (0..line.len())
            .filter(|&j| cum[j] > s0 && cum[j] < s1)
            .map(|j| line[j]),
    );
    out.push(at(s1));
    out
}

/// Arithmetic mean ⟨θ⟩ of the values (same unit as the input). NaN for an empty slice.
pub fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.iter().sum::<f64>() / values.len() as f64
}

/// Shape parameter S = sqrt(⟨θ²⟩ − ⟨θ⟩²) (paper eq. 2): the *population* standard deviation of
/// the re-direction angles (rad). Computed with the two-pass formula sqrt(⟨(θ − ⟨θ⟩)²⟩), which
/// is algebraically identical and numerically stable. NaN for an empty slice.
pub fn shape_parameter(thetas: &[f64]) -> f64 {
    let m = mean(thetas);
    if m.is_nan() {
        return f64::NAN;
    }
    let var = thetas.iter().map(|t| (t - m) * (t - m)).sum::<f64>() / thetas.len() as f64;
    var.sqrt()
}

/// Tortuosity = arc length / end-to-end distance (dimensionless, ≥ 1). NaN for fewer than two
/// points or zero arc length; +∞ for a line of positive length whose ends coincide.
pub fn tortuosity(line: &[[f64; 2]]) -> f64 {
    if line.len() < 2 {
        return f64::NAN;
    }
    let l = arc_length(line);
    if l <= 0.0 {
        return f64::NAN;
    }
    let chord = norm(sub(line[line.len() - 1], line[0]));
    if chord == 0.0 {
        f64::INFINITY
    } else {
        l / chord
    }
}

/// Number of places where a centre line crosses itself: pairs of non-adjacent segments that
/// properly intersect (touching end points do not count). The model has no root-root contact,
/// so a soft root that curls round can pass through its own older part, which a real root
/// cannot; the aggregate reports this per run so the affected runs can be seen. O(n²) in the
/// segments, fine for the ≤ a few hundred elements of a root.
pub fn self_crossings(line: &[[f64; 2]]) -> usize {
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let proper = |p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]| {
        let (d1, d2) = (cross(r, s, p), cross(r, s, q));
        let (d3, d4) = (cross(p, q, r), cross(p, q, s));
        d1 * d2 < 0.0 && d3 * d4 < 0.0
    };
    let n = line.len().saturating_sub(1);
    let mut count = 0;
    for i in 0..n {
        for j in i + 2..n {
            if proper(line[i], line[i + 1], line[j], line[j + 1]) {
                count += 1;
            }
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn self_crossings_count_proper_intersections_of_non_adjacent_segments() {
        // A straight line and an L never cross themselves.
        assert_eq!(self_crossings(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), 0);
        assert_eq!(self_crossings(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]), 0);
        // A loop: (0,0)→(2,0)→(2,1)→(1,1)→(1,−1) crosses the first segment at (1,0) once.
        let loop1 = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, -1.0]];
        assert_eq!(self_crossings(&loop1), 1);
        // The same loop mirrored, shifted and traversed backwards: still one crossing.
        let moved: Vec<[f64; 2]> = loop1
            .iter()
            .rev()
            .map(|p| [5.0 - p[0], p[1] + 3.0])
            .collect();
        assert_eq!(self_crossings(&moved), 1);
        // A figure of a square spiral going round twice crosses itself more than once.
        let zigzag = [
            [0.0, 0.0],
            [3.0, 0.0],
            [3.0, 3.0],
            [1.0, 3.0],
            [1.0, -1.0],
            [2.0, -1.0],
            [2.0, 4.0],
        ];
        assert_eq!(self_crossings(&zigzag), 3);
        // Touching at an end point is not a crossing.
        assert_eq!(
            self_crossings(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 0.0]]),
            0
        );
        assert_eq!(self_crossings(&[]), 0);
    }
    use std::f64::consts::{FRAC_PI_2, PI, SQRT_2, TAU};

    fn arc(r: f64, angle: f64, n: usize) -> Vec<[f64; 2]> {
        // Counter-clockwise arc of radius r starting at (r, 0), heading +y.
        (0..=n)
            .map(|k| {
                let a = angle * k as f64 / n as f64;
                [r * a.cos(), r * a.sin()]
            })
            .collect()
    }

    #[test]
    fn wrap_angle_range() {
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI / 2.0) + FRAC_PI_2).abs() < 1e-15);
        assert!((wrap_angle(0.1 + 4.0 * TAU) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn straight_line_zero_angles() {
        let line: Vec<[f64; 2]> = (0..=100)
            .map(|k| [0.01 * k as f64, -0.02 * k as f64])
            .collect();
        for model in [Tangent::Joint, Tangent::Smooth] {
            let th = redirection_angles_with(&line, 0.003, model);
            assert_eq!(th.len(), (arc_length(&line) / 0.003).floor() as usize);
            assert!(th.iter().all(|t| t.abs() < 1e-12));
            assert!(shape_parameter(&th).abs() < 1e-12);
        }
        assert!((tortuosity(&line) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn circular_arc_gives_w_over_r() {
        let r = 0.05;
        let w = 0.003;
        let line = arc(r, 1.0, 200_000); // 50 mm of arc, ~12000 joints per window
        for model in [Tangent::Joint, Tangent::Smooth] {
            let th = redirection_angles_with(&line, w, model);
            assert_eq!(th.len(), 16); // floor(0.05 / 0.003)
            for t in &th {
                assert!(
                    (t / (w / r) - 1.0).abs() < 1e-3,
                    "{model:?}: {t} vs {}",
                    w / r
                );
            }
            assert!(shape_parameter(&th) < 1e-3 * w / r);
        }
        // The smooth model has constant curvature Δφ/chord on a uniform polygon, except over the
        // first half element (φ is held constant before the first midpoint), which only
        // affects window 0.
        let coarse = arc(r, 1.0, 200); // 0.25 mm elements, 12 per window
        let th = redirection_angles_with(&coarse, w, Tangent::Smooth);
        for t in &th[1..] {
            assert!((t / (w / r) - 1.0).abs() < 1e-4);
        }
        // Tortuosity of an arc of angle a: a / (2 sin(a/2)).
        assert!((tortuosity(&line) - 1.0 / (2.0 * (0.5f64).sin())).abs() < 1e-6);
    }

    #[test]
    fn zigzag_hand_computed() {
        // (0,0),(1,1),(2,0),(3,1)...: segments of length √2, turning −π/2 at odd joints
        // (k = 1, 3, …) and +π/2 at even joints; joint k sits at arc length k√2.
        let line: Vec<[f64; 2]> = (0..12).map(|k| [k as f64, (k % 2) as f64]).collect();
        let a = SQRT_2;
        let th = redirection_angles(&line, 1.3 * a);
        // Windows (in units of a): (0,1.3] {1}, (1.3,2.6] {2}, (2.6,3.9] {3}, (3.9,5.2] {4,5},
        // (5.2,6.5] {6}, (6.5,7.8] {7}, (7.8,9.1] {8,9}, (9.1,10.4] {10}; L = 11a → 8 windows.
        let h = FRAC_PI_2;
        let expect = [-h, h, -h, 0.0, h, -h, 0.0, h];
        assert_eq!(th.len(), expect.len());
        for (t, e) in th.iter().zip(expect) {
            assert!((t - e).abs() < 1e-12, "{th:?}");
        }
        let m = mean(&expect);
        let s = (expect.iter().map(|e| e * e).sum::<f64>() / 8.0 - m * m).sqrt();
        assert!((shape_parameter(&th) - s).abs() < 1e-12);
        // Tortuosity: 11√2 / |(11, 1)|.
        assert!((tortuosity(&line) - 11.0 * a / (122f64).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn l_shape_one_window_holds_right_angle() {
        // Down 10 mm then right 10 mm, as 1 mm elements; windows of 3 mm.
        let mut line: Vec<[f64; 2]> = (0..=10).map(|k| [0.0, -0.001 * k as f64]).collect();
        line.extend((1..=10).map(|k| [0.001 * k as f64, -0.010]));
        let th = redirection_angles(&line, 0.003);
        assert_eq!(th.len(), 6);
        let nonzero: Vec<usize> = (0..th.len()).filter(|&i| th[i].abs() > 1e-12).collect();
        assert_eq!(nonzero, vec![3]); // corner at s = 10 mm ∈ (9, 12] mm
        assert!((th[3] - FRAC_PI_2).abs() < 1e-12); // heading −y then +x: counter-clockwise
    }

    #[test]
    fn full_loop_accumulates_two_pi() {
        // Straight in along +x, one full counter-clockwise circle, straight out along +x.
        let r = 1.0;
        let mut line: Vec<[f64; 2]> = vec![[-2.0, 0.0], [-1.0, 0.0]];
        line.extend((0..=1000).map(|k| {
            let a = TAU * k as f64 / 1000.0;
            [r * a.sin(), r - r * a.cos()]
        }));
        line.extend([[1.0, 0.0], [2.0, 0.0]]);
        let l = arc_length(&line);
        let th = redirection_angles(&line, l);
        assert_eq!(th.len(), 1);
        assert!((th[0] - TAU).abs() < 1e-9, "{}", th[0]);
        // Clockwise reflection gives −2π.
        let mirrored: Vec<[f64; 2]> = line.iter().map(|p| [p[0], -p[1]]).collect();
        assert!((redirection_angles(&mirrored, l)[0] + TAU).abs() < 1e-9);
        // Summing smaller windows gives the same total.
        let th = redirection_angles(&line, l / 7.0);
        assert_eq!(th.len(), 7);
        assert!((th.iter().sum::<f64>() - TAU).abs() < 1e-9);
    }

    #[test]
    fn resample_equal_spacing() {
        let line = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        let p = resample(&line, 0.25);
        assert_eq!(p.len(), 9); // 0, 0.25, …, 2.0
        for (k, q) in p.iter().enumerate() {
            let s = 0.25 * k as f64;
            let e = if s <= 1.0 { [s, 0.0] } else { [1.0, s - 1.0] };
            assert!((q[0] - e[0]).abs() < 1e-12 && (q[1] - e[1]).abs() < 1e-12);
        }
        let p = resample(&line, 0.3);
        assert_eq!(p.len(), 7); // up to 1.8, tip not appended
        assert!((p[6][0] - 1.0).abs() < 1e-12 && (p[6][1] - 0.8).abs() < 1e-12);
        // Repeated points do not disturb the spacing.
        let dup = [[0.0, 0.0], [0.5, 0.0], [0.5, 0.0], [1.0, 0.0]];
        let p = resample(&dup, 0.1);
        assert_eq!(p.len(), 11);
        assert!((p[7][0] - 0.7).abs() < 1e-12);
        // Resampling a circle keeps its redirection angles.
        let c = arc(0.05, 1.0, 1000);
        let th = redirection_angles(&resample(&c, 1e-5), 0.003);
        assert!((th[2] / (0.003 / 0.05) - 1.0).abs() < 1e-2);
    }

    #[test]
    fn degenerate_inputs() {
        assert!(resample(&[], 0.1).is_empty());
        assert!(resample(&[[0.0, 0.0], [1.0, 0.0]], 0.0).is_empty());
        assert_eq!(resample(&[[1.0, 2.0]], 0.1), vec![[1.0, 2.0]]);
        assert!(redirection_angles(&[], 0.1).is_empty());
        assert!(redirection_angles(&[[0.0, 0.0]], 0.1).is_empty());
        assert!(redirection_angles(&[[0.0, 0.0], [0.0, 0.0]], 0.1).is_empty());
        assert!(redirection_angles(&[[0.0, 0.0], [1.0, 0.0]], f64::NAN).is_empty());
        assert!(redirection_angles(&[[0.0, 0.0], [1.0, 0.0]], 2.0).is_empty());
        assert!(mean(&[]).is_nan());
        assert!(shape_parameter(&[]).is_nan());
        assert!(tortuosity(&[]).is_nan());
        assert!(tortuosity(&[[0.0, 0.0], [0.0, 0.0]]).is_nan());
        assert_eq!(
            tortuosity(&[[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]),
            f64::INFINITY
        );
    }
}
