//! Fits: ordinary least squares with Student-t intervals, the power law S ∝ K_b^−γ (paper eq. 3),
//! a continuous two-regime (break-point K_b*) fit in log-log, and a data-collapse quality measure
//! (paper §5, Fig. 6b).
//!
//! Fits return `None` when there are too few usable points; logarithms are natural logarithms.
//! Input pairs that cannot be used (non-finite, or non-positive where a logarithm is taken) are
//! skipped, and `n` in the result counts the pairs actually used. Slices of different lengths
//! give `None` (fits) or are truncated to the shorter one (collapse quality).

// ---------------------------------------------------------------------------------------------
// Special functions
// ---------------------------------------------------------------------------------------------

/// ln Γ(x) for x > 0 (Lanczos approximation, g = 7, 9 terms; relative error ~1e-15).
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 − x) = π / sin(πx).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).abs().ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Smallest magnitude the modified Lentz algorithm lets C and D take (instead of 0).
const LENTZ_TINY: f64 = 1e-300;

/// Continued fraction for the incomplete beta function (modified Lentz).
fn beta_cf(x: f64, a: f64, b: f64) -> f64 {
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < LENTZ_TINY {
        d = LENTZ_TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=10_000 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        h *= lentz_term(aa, &mut c, &mut d);
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        let del = lentz_term(aa, &mut c, &mut d);
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h
}

/// One term `aa` of the modified Lentz algorithm: updates C and D and returns the factor C D
/// that multiplies the fraction's value.
fn lentz_term(aa: f64, c: &mut f64, d: &mut f64) -> f64 {
    *d = 1.0 + aa * *d;
    if d.abs() < LENTZ_TINY {
        *d = LENTZ_TINY;
    }
    *c = 1.0 + aa / *c;
    if c.abs() < LENTZ_TINY {
        *c = LENTZ_TINY;
    }
    *d = 1.0 / *d;
    *d * *c
}

/// Regularized incomplete beta function I_x(a, b) for 0 ≤ x ≤ 1, a, b > 0. NaN otherwise.
pub fn reg_inc_beta(x: f64, a: f64, b: f64) -> f64 {
    if !(a > 0.0 && b > 0.0 && (0.0..=1.0).contains(&x)) {
        return f64::NAN;
    }
    if x == 0.0 || x == 1.0 {
        return x;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(x, a, b) / a
    } else {
        1.0 - front * beta_cf(1.0 - x, b, a) / b
    }
}

/// Upper tail P(T > t) of Student's t with `dof` degrees of freedom, for t ≥ 0.
fn t_upper_tail(t: f64, dof: f64) -> f64 {
    0.5 * reg_inc_beta(dof / (dof + t * t), 0.5 * dof, 0.5)
}

/// Cumulative distribution P(T ≤ t) of Student's t with `dof` > 0 degrees of freedom
/// (`dof` may be fractional). NaN for dof ≤ 0 or NaN input.
pub fn student_t_cdf(t: f64, dof: f64) -> f64 {
    if dof.is_nan() || dof <= 0.0 || t.is_nan() {
        return f64::NAN;
    }
    if t.is_infinite() {
        return if t > 0.0 { 1.0 } else { 0.0 };
    }
    let upper = t_upper_tail(t.abs(), dof);
    if t >= 0.0 { 1.0 - upper } else { upper }
}

/// Quantile t_{p, dof} of Student's t: the t with P(T ≤ t) = p, for 0 < p < 1 and dof > 0.
/// Computed by bracketing and bisection on the tail probability (via the regularized incomplete
/// beta function) to full double precision. NaN outside the domain.
pub fn student_t_quantile(p: f64, dof: f64) -> f64 {
    if !(p > 0.0 && p < 1.0 && dof > 0.0) {
        return f64::NAN;
    }
    if p == 0.5 {
        return 0.0;
    }
    // Solve P(T > t) = q for t > 0, with q the smaller tail.
    let q = if p > 0.5 { 1.0 - p } else { p };
    let mut lo = 0.0;
    let mut hi = 1.0;
    while t_upper_tail(hi, dof) > q {
        lo = hi;
        hi *= 2.0;
        if hi > 1e300 {
            return if p > 0.5 {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            };
        }
    }
    for _ in 0..2000 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if t_upper_tail(mid, dof) > q {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t = 0.5 * (lo + hi);
    if p > 0.5 { t } else { -t }
}

// ---------------------------------------------------------------------------------------------
// Linear least squares
// ---------------------------------------------------------------------------------------------

/// Result of an ordinary-least-squares line y = intercept + slope · x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearFit {
    /// Slope (unit of y per unit of x).
    pub slope: f64,
    /// Intercept (unit of y): the fitted y at x = 0.
    pub intercept: f64,
    /// Standard error of the slope, s / √Sxx; NaN when n = 2.
    pub slope_stderr: f64,
    /// Standard error of the intercept, s √(1/n + x̄²/Sxx); NaN when n = 2.
    pub intercept_stderr: f64,
    /// Coefficient of determination 1 − SSE/SST; NaN when all y are equal (SST = 0).
    pub r2: f64,
    /// Residual standard deviation s = √(SSE / (n − 2)); NaN when n = 2.
    pub residual_sd: f64,
    /// Number of (x, y) pairs used.
    pub n: usize,
}

impl LinearFit {
    /// Two-sided Student-t confidence interval (lo, hi) of the slope at confidence `level`
    /// (e.g. 0.95): slope ∓ t_{(1+level)/2, n−2} · slope_stderr. NaN when n = 2 or level ∉ (0, 1).
    pub fn slope_ci(&self, level: f64) -> (f64, f64) {
        let h = self.t_factor(level) * self.slope_stderr;
        (self.slope - h, self.slope + h)
    }

    /// Two-sided Student-t confidence interval (lo, hi) of the intercept at `level`.
    pub fn intercept_ci(&self, level: f64) -> (f64, f64) {
        let h = self.t_factor(level) * self.intercept_stderr;
        (self.intercept - h, self.intercept + h)
    }

    /// Fitted value intercept + slope · x.
    pub fn predict(&self, x: f64) -> f64 {
        self.intercept + self.slope * x
    }

    fn t_factor(&self, level: f64) -> f64 {
        if self.n < 3 {
            return f64::NAN;
        }
        student_t_quantile(0.5 * (1.0 + level), (self.n - 2) as f64)
    }
}

/// Ordinary least-squares line through the pairs (x_i, y_i), skipping pairs with a non-finite
/// member. `None` when the lengths differ, fewer than 2 pairs remain, or all used x are equal.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Option<LinearFit> {
    if x.len() != y.len() {
        return None;
    }
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect();
    fit_pairs(&pts)
}

fn fit_pairs(pts: &[(f64, f64)]) -> Option<LinearFit> {
    let n = pts.len();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let xm = pts.iter().map(|p| p.0).sum::<f64>() / nf;
    let ym = pts.iter().map(|p| p.1).sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for &(a, b) in pts {
        sxx += (a - xm) * (a - xm);
        sxy += (a - xm) * (b - ym);
        syy += (b - ym) * (b - ym);
    }
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = ym - slope * xm;
    let sse: f64 = pts
        .iter()
        .map(|&(a, b)| {
            let r = b - intercept - slope * a;
            r * r
        })
        .sum();
    let (residual_sd, slope_stderr, intercept_stderr) = if n > 2 {
        let s = (sse / (nf - 2.0)).sqrt();
        (s, s / sxx.sqrt(), s * (1.0 / nf + xm * xm / sxx).sqrt())
    } else {
        (f64::NAN, f64::NAN, f64::NAN)
    };
    let r2 = if syy > 0.0 { 1.0 - sse / syy } else { f64::NAN };
    Some(LinearFit {
        slope,
        intercept,
        slope_stderr,
        intercept_stderr,
        r2,
        residual_sd,
        n,
    })
}

/// Usable (ln x, ln y) pairs: both finite and positive. `None` if the lengths differ.
fn log_pairs(x: &[f64], y: &[f64]) -> Option<Vec<(f64, f64)>> {
    if x.len() != y.len() {
        return None;
    }
    Some(
        x.iter()
            .zip(y)
            .filter(|(a, b)| a.is_finite() && b.is_finite() && **a > 0.0 && **b > 0.0)
            .map(|(a, b)| (a.ln(), b.ln()))
            .collect(),
    )
}

// ---------------------------------------------------------------------------------------------
// Power law
// ---------------------------------------------------------------------------------------------

/// Result of a power-law fit y = A · x^−γ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerLawFit {
    /// Exponent γ (dimensionless) = −(slope of ln y against ln x).
    pub gamma: f64,
    /// Standard error of γ (that of the log-log slope); NaN when n = 2.
    pub gamma_stderr: f64,
    /// Prefactor A = exp(intercept), in units of y (for x in its own units).
    pub prefactor: f64,
    /// The underlying least-squares fit of ln y against ln x.
    pub log_fit: LinearFit,
}

impl PowerLawFit {
    /// Two-sided Student-t confidence interval (lo, hi) of γ at `level` (n − 2 degrees of
    /// freedom), exact for multiplicative log-normal noise of constant variance.
    pub fn gamma_ci(&self, level: f64) -> (f64, f64) {
        let (lo, hi) = self.log_fit.slope_ci(level);
        (-hi, -lo)
    }

    /// Fitted value A · x^−γ.
    pub fn predict(&self, x: f64) -> f64 {
        self.prefactor * x.powf(-self.gamma)
    }
}

/// Fits y = A x^−γ by least squares on ln y = ln A − γ ln x, using only pairs with x > 0 and
/// y > 0 (both finite). `None` when the lengths differ, fewer than 2 pairs remain, or all x are
/// equal.
pub fn power_law_fit(x: &[f64], y: &[f64]) -> Option<PowerLawFit> {
    let pts = log_pairs(x, y)?;
    let f = fit_pairs(&pts)?;
    Some(PowerLawFit {
        gamma: -f.slope,
        gamma_stderr: f.slope_stderr,
        prefactor: f.intercept.exp(),
        log_fit: f,
    })
}

// ---------------------------------------------------------------------------------------------
// Two-regime fit
// ---------------------------------------------------------------------------------------------

/// Result of a continuous piecewise-linear fit in log-log with one break:
/// ln y = ln y_b + slope_low · (ln x − ln x_b) for x ≤ x_b, and slope_high · (ln x − ln x_b) above.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoRegimeFit {
    /// Break position x_b (e.g. K_b*), in units of x.
    pub x_break: f64,
    /// Fitted y at the break, in units of y.
    pub y_break: f64,
    /// Log-log slope d ln y / d ln x below the break (= −γ for a decreasing power law).
    pub slope_low: f64,
    /// Log-log slope above the break.
    pub slope_high: f64,
    /// Standard errors of the two slopes *conditional on the break* (from the 3-parameter
    /// linear least squares at fixed x_b; they ignore the break's own uncertainty).
    pub slope_low_stderr: f64,
    /// See `slope_low_stderr`.
    pub slope_high_stderr: f64,
    /// Lower end of the confidence interval of x_b (profile-SSE interval, see [`two_regime_fit`]).
    pub x_break_lo: f64,
    /// Upper end of the confidence interval of x_b.
    pub x_break_hi: f64,
    /// Confidence level of [x_break_lo, x_break_hi].
    pub level: f64,
    /// Residual sum of squares in ln y at the best break.
    pub sse: f64,
    /// Number of (x, y) pairs used.
    pub n: usize,
}

/// Sub-intervals per gap between consecutive data x in the break-point grid search.
const BREAK_GRID: usize = 64;

/// Least squares of v on [1, min(u − ub, 0), max(u − ub, 0)]: (coefficients, SSE, covariance
/// diagonal factor (XᵀX)⁻¹ for the two slopes). `None` if singular.
fn hinge_lsq(pts: &[(f64, f64)], ub: f64) -> Option<([f64; 3], f64, [f64; 2])> {
    let mut a = [[0.0; 3]; 3];
    let mut r = [0.0; 3];
    for &(u, v) in pts {
        let f = [1.0, (u - ub).min(0.0), (u - ub).max(0.0)];
        for i in 0..3 {
            r[i] += f[i] * v;
            for j in 0..3 {
                a[i][j] += f[i] * f[j];
            }
        }
    }
    let inv = inv3(&a)?;
    let mut c = [0.0; 3];
    for i in 0..3 {
        c[i] = (0..3).map(|j| inv[i][j] * r[j]).sum();
    }
    let sse = pts
        .iter()
        .map(|&(u, v)| {
            let e = v - c[0] - c[1] * (u - ub).min(0.0) - c[2] * (u - ub).max(0.0);
            e * e
        })
        .sum();
    Some((c, sse, [inv[1][1], inv[2][2]]))
}

/// Inverse of a symmetric 3×3 matrix by the adjugate; `None` if (nearly) singular.
fn inv3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |i: usize, j: usize| {
        let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
        let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
        m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let scale = m.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
    let tol = 1e-13 * scale.powi(3);
    if det.is_nan() || det.abs() <= tol {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = c(j, i) / det;
        }
    }
    Some(inv)
}

/// Two-regime fit at 95 % confidence for the break; see [`two_regime_fit_with_level`].
pub fn two_regime_fit(x: &[f64], y: &[f64]) -> Option<TwoRegimeFit> {
    two_regime_fit_with_level(x, y, 0.95)
}

/// Continuous two-regime (broken power-law) fit in log-log, minimising the SSE of ln y.
///
/// Uses pairs with x > 0, y > 0. The break u_b = ln x_b is searched between the second-smallest
/// and the second-largest distinct ln x (so each regime has at least two distinct x), on a grid
/// of 64 steps per gap between consecutive data points, then refined by golden-section search
/// around the best grid point; for each u_b the three remaining parameters are a linear least
/// squares.
///
/// Uncertainty of the break: profile-SSE (likelihood-ratio) interval, i.e. the range of u_b with
/// SSE(u_b) ≤ SSE_min · (1 + F_{1, n−4}(level) / (n − 4)), where F_{1,ν}(level) =
/// t²_{(1+level)/2, ν}; the range is read off the grid with linear interpolation of SSE at its
/// two edges, and is clipped to the search range (so a poorly determined break shows up as an
/// interval reaching the outermost data). `None` when the lengths differ, fewer than 5 usable
/// pairs or fewer than 4 distinct x remain, or `level` ∉ (0, 1).
pub fn two_regime_fit_with_level(x: &[f64], y: &[f64], level: f64) -> Option<TwoRegimeFit> {
    if !(level > 0.0 && level < 1.0) {
        return None;
    }
    let mut pts = log_pairs(x, y)?;
    let n = pts.len();
    if n < 5 {
        return None;
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut ud: Vec<f64> = pts.iter().map(|p| p.0).collect();
    ud.dedup();
    let m = ud.len();
    if m < 4 {
        return None;
    }
    // Grid over [ud[1], ud[m−2]].
    let mut grid: Vec<f64> = Vec::new();
    for k in 1..m - 2 {
        for j in 0..BREAK_GRID {
            grid.push(ud[k] + (ud[k + 1] - ud[k]) * j as f64 / BREAK_GRID as f64);
        }
    }
    grid.push(ud[m - 2]);
    let sse_of = |ub: f64| hinge_lsq(&pts, ub).map_or(f64::INFINITY, |r| r.1);
    let sses: Vec<f64> = grid.iter().map(|&g| sse_of(g)).collect();
    let best = (0..grid.len()).min_by(|&a, &b| sses[a].total_cmp(&sses[b]))?;
    if !sses[best].is_finite() {
        return None;
    }
    // Golden-section refinement on the neighbouring grid cells.
    let (mut a, mut b) = (
        grid[best.saturating_sub(1)],
        grid[(best + 1).min(grid.len() - 1)],
    );
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - phi * (b - a), a + phi * (b - a));
    let (mut fc, mut fd) = (sse_of(c), sse_of(d));
    for _ in 0..100 {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - phi * (b - a);
            fc = sse_of(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + phi * (b - a);
            fd = sse_of(d);
        }
    }
    let mut ub = 0.5 * (a + b);
    if sse_of(ub) > sses[best] {
        ub = grid[best];
    }
    let (coef, sse, cov) = hinge_lsq(&pts, ub)?;
    // Profile interval.
    let dof = (n - 4) as f64;
    let t = student_t_quantile(0.5 * (1.0 + level), dof);
    let thr = sse * (1.0 + t * t / dof);
    let inside: Vec<usize> = (0..grid.len()).filter(|&i| sses[i] <= thr).collect();
    let edge = |i_in: usize, i_out: usize| {
        // Linear interpolation of SSE between an inside and an outside grid point.
        let (s0, s1) = (sses[i_in], sses[i_out]);
        let f = if s1.is_finite() && s1 > s0 {
            ((thr - s0) / (s1 - s0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        grid[i_in] + f * (grid[i_out] - grid[i_in])
    };
    let (lo_u, hi_u) = match (inside.first(), inside.last()) {
        (Some(&f), Some(&l)) => (
            if f > 0 { edge(f, f - 1) } else { grid[0] },
            if l + 1 < grid.len() {
                edge(l, l + 1)
            } else {
                grid[l]
            },
        ),
        _ => (ub, ub),
    };
    let s2 = sse / dof.max(1.0);
    Some(TwoRegimeFit {
        x_break: ub.exp(),
        y_break: coef[0].exp(),
        slope_low: coef[1],
        slope_high: coef[2],
        slope_low_stderr: (s2 * cov[0]).sqrt(),
        slope_high_stderr: (s2 * cov[1]).sqrt(),
        x_break_lo: lo_u.min(ub).exp(),
        x_break_hi: hi_u.max(ub).exp(),
        level,
        sse,
        n,
    })
}

// ---------------------------------------------------------------------------------------------
// Collapse quality
// ---------------------------------------------------------------------------------------------

/// Piecewise-linear interpolation of sorted (u, v) at u; `None` outside [u_first, u_last].
fn interp_sorted(curve: &[(f64, f64)], u: f64) -> Option<f64> {
    let (first, last) = (curve.first()?, curve.last()?);
    if u < first.0 || u > last.0 {
        return None;
    }
    let k = curve.partition_point(|p| p.0 <= u);
    if k >= curve.len() {
        return Some(last.1);
    }
    let (p0, p1) = (curve[k - 1], curve[k]);
    Some(p0.1 + (u - p0.0) / (p1.0 - p0.0) * (p1.1 - p0.1))
}

/// Quality of a data collapse of several (x, y) curves onto one master curve (smaller = better;
/// 0 = perfect), dimensionless.
///
/// Every curve is taken in log-log (pairs with x, y > 0 only, sorted by x) and interpolated
/// piecewise-linearly in (ln x, ln y). For every point (x, y) of curve i and every other curve
/// j ≠ i whose ln x range contains ln x, the squared log-distance (ln y − L_j(ln x))² is taken,
/// with L_j the interpolant of curve j; the result is the mean of these over all such
/// (point, other-curve) pairs. It is symmetric in the curves and invariant under a common
/// rescaling of x or y. A curve shifted by a factor c in y relative to the others contributes
/// (ln c)². NaN when no point of any curve falls in the x range of another (e.g. fewer than
/// two curves, or no overlap). Mismatched x/y lengths are truncated to the shorter.
pub fn collapse_quality(curves: &[(Vec<f64>, Vec<f64>)]) -> f64 {
    let logs: Vec<Vec<(f64, f64)>> = curves
        .iter()
        .map(|(x, y)| {
            let k = x.len().min(y.len());
            let mut v = log_pairs(&x[..k], &y[..k]).unwrap_or_default();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v
        })
        .collect();
    let (mut sum, mut count) = (0.0, 0usize);
    for (i, ci) in logs.iter().enumerate() {
        for (j, cj) in logs.iter().enumerate() {
            if i == j {
                continue;
            }
            for &(u, v) in ci {
                if let Some(w) = interp_sorted(cj, u) {
                    sum += (v - w) * (v - w);
                    count += 1;
                }
            }
        }
    }
    if count == 0 {
        f64::NAN
    } else {
        sum / count as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::stats::{rng_from_seed, standard_normal};

    #[test]
    fn special_functions() {
        // Γ(5) = 24, Γ(1/2) = √π.
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
        assert!((ln_gamma(0.1) - 2.252_712_651_734_206).abs() < 1e-12);
        // I_x(1, 1) = x; I_x(a, b) = 1 − I_{1−x}(b, a).
        assert!((reg_inc_beta(0.3, 1.0, 1.0) - 0.3).abs() < 1e-14);
        let (a, b, x) = (2.5, 0.7, 0.42);
        assert!((reg_inc_beta(x, a, b) + reg_inc_beta(1.0 - x, b, a) - 1.0).abs() < 1e-13);
        assert!(reg_inc_beta(1.5, 1.0, 1.0).is_nan());
        // t with 1 dof is Cauchy: F(t) = 1/2 + atan(t)/π.
        for t in [-3.0, -0.5, 0.0, 0.7, 12.0] {
            let e = 0.5 + f64::atan(t) / std::f64::consts::PI;
            assert!((student_t_cdf(t, 1.0) - e).abs() < 1e-13);
        }
        // t with 2 dof: F(t) = 1/2 + t / (2 √(2 + t²)).
        for t in [-2.0f64, 0.3, 4.0] {
            let e = 0.5 + t / (2.0 * (2.0 + t * t).sqrt());
            assert!((student_t_cdf(t, 2.0) - e).abs() < 1e-13);
        }
    }

    #[test]
    fn t_quantile_table_values() {
        let cases = [
            (0.975, 5.0, 2.5706),
            (0.975, 10.0, 2.2281),
            (0.95, 3.0, 2.3534),
            (0.975, 1.0, 12.7062),
            (0.995, 20.0, 2.8453),
            (0.975, 1e7, 1.95996),
        ];
        for (p, nu, e) in cases {
            let t = student_t_quantile(p, nu);
            assert!((t - e).abs() < 1e-4, "t_{{{p},{nu}}} = {t}, want {e}");
            assert!((student_t_quantile(1.0 - p, nu) + t).abs() < 1e-12);
            assert!((student_t_cdf(t, nu) - p).abs() < 1e-12);
        }
        // Exact: dof 1, p = 0.975 → tan(0.475 π).
        let e = (0.475 * std::f64::consts::PI).tan();
        assert!((student_t_quantile(0.975, 1.0) / e - 1.0).abs() < 1e-12);
        assert_eq!(student_t_quantile(0.5, 4.0), 0.0);
        assert!(student_t_quantile(0.0, 4.0).is_nan());
        assert!(student_t_quantile(0.9, 0.0).is_nan());
    }

    #[test]
    fn linear_fit_exact_and_textbook() {
        let x: Vec<f64> = (0..10).map(|k| k as f64 * 0.5).collect();
        let y: Vec<f64> = x.iter().map(|x| 3.0 * x - 2.0).collect();
        let f = linear_fit(&x, &y).unwrap();
        assert!((f.slope - 3.0).abs() < 1e-13 && (f.intercept + 2.0).abs() < 1e-13);
        assert!(f.slope_stderr < 1e-13 && (f.r2 - 1.0).abs() < 1e-13);
        assert_eq!(f.n, 10);
        // x = 1..5, y = 2,4,5,4,5: slope 0.6, intercept 2.2, SSE 2.4, s² = 0.8, Sxx = 10.
        let f = linear_fit(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 4.0, 5.0, 4.0, 5.0]).unwrap();
        assert!((f.slope - 0.6).abs() < 1e-13);
        assert!((f.intercept - 2.2).abs() < 1e-13);
        assert!((f.slope_stderr - 0.08f64.sqrt()).abs() < 1e-13);
        assert!((f.intercept_stderr - 0.88f64.sqrt()).abs() < 1e-13);
        assert!((f.r2 - 0.6).abs() < 1e-13);
        assert!((f.residual_sd - 0.8f64.sqrt()).abs() < 1e-13);
        let (lo, hi) = f.slope_ci(0.95);
        let h = 3.182_446_305_284_263 * 0.08f64.sqrt(); // t_{0.975, 3}
        assert!((lo - (0.6 - h)).abs() < 1e-9 && (hi - (0.6 + h)).abs() < 1e-9);
        assert!((f.predict(10.0) - 8.2).abs() < 1e-12);
    }

    #[test]
    fn linear_fit_degenerate() {
        assert!(linear_fit(&[], &[]).is_none());
        assert!(linear_fit(&[1.0], &[1.0]).is_none());
        assert!(linear_fit(&[1.0, 2.0], &[1.0]).is_none());
        assert!(linear_fit(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).is_none());
        assert!(linear_fit(&[1.0, f64::NAN], &[1.0, 2.0]).is_none());
        let f = linear_fit(&[1.0, 2.0], &[1.0, 3.0]).unwrap();
        assert!((f.slope - 2.0).abs() < 1e-14);
        assert!(f.slope_stderr.is_nan() && f.slope_ci(0.95).0.is_nan());
        let f = linear_fit(&[1.0, 2.0, 3.0], &[4.0, 4.0, 4.0]).unwrap();
        assert!(f.slope.abs() < 1e-15 && f.r2.is_nan());
    }

    #[test]
    fn power_law_exact() {
        let x: Vec<f64> = (0..8).map(|k| 10f64.powf(-2.0 + 0.5 * k as f64)).collect();
        let y: Vec<f64> = x.iter().map(|x| 0.3 * x.powf(-0.21)).collect();
        let f = power_law_fit(&x, &y).unwrap();
        assert!((f.gamma - 0.21).abs() < 1e-12);
        assert!((f.prefactor - 0.3).abs() < 1e-12);
        assert!((f.predict(2.0) - 0.3 * 2f64.powf(-0.21)).abs() < 1e-12);
        // Non-positive values are skipped.
        let mut x2 = x.clone();
        let mut y2 = y.clone();
        x2.push(0.0);
        y2.push(1.0);
        x2.push(1.0);
        y2.push(0.0);
        let g = power_law_fit(&x2, &y2).unwrap();
        assert_eq!(g.log_fit.n, 8);
        assert!(power_law_fit(&[1.0, -1.0], &[1.0, 1.0]).is_none());
    }

    /// y = A x^−γ · exp(σ ε): the t interval on the log-log slope is exact, so the 95 % interval
    /// should cover the true γ in 95 % of 400 seeded data sets; accept a binomial 3σ band.
    #[test]
    fn power_law_gamma_ci_coverage() {
        let (gamma, a, sigma, trials) = (0.2, 0.3, 0.15, 400usize);
        let x: Vec<f64> = (0..12)
            .map(|k| 10f64.powf(-3.0 + 4.0 * k as f64 / 11.0))
            .collect();
        let mut covered = 0;
        for seed in 0..trials as u64 {
            let mut rng = rng_from_seed(seed);
            let y: Vec<f64> = x
                .iter()
                .map(|x| a * x.powf(-gamma) * (sigma * standard_normal(&mut rng)).exp())
                .collect();
            let f = power_law_fit(&x, &y).unwrap();
            let (lo, hi) = f.gamma_ci(0.95);
            assert!(lo < f.gamma && f.gamma < hi);
            if lo <= gamma && gamma <= hi {
                covered += 1;
            }
        }
        let rate = covered as f64 / trials as f64;
        let band = 3.0 * (0.95 * 0.05 / trials as f64).sqrt();
        assert!((rate - 0.95).abs() <= band, "coverage {rate}");
    }

    fn two_slope(x: f64, xb: f64, yb: f64, s1: f64, s2: f64) -> f64 {
        let d = (x / xb).ln();
        yb * (if d <= 0.0 { s1 * d } else { s2 * d }).exp()
    }

    #[test]
    fn two_regime_exact_break() {
        let x: Vec<f64> = (0..30)
            .map(|k| 10f64.powf(-3.0 + 5.0 * k as f64 / 29.0))
            .collect();
        let (xb, yb) = (0.37, 0.05);
        let y: Vec<f64> = x
            .iter()
            .map(|&x| two_slope(x, xb, yb, -0.2, -1.1))
            .collect();
        let f = two_regime_fit(&x, &y).unwrap();
        assert!((f.x_break / xb - 1.0).abs() < 1e-6, "{f:?}");
        assert!((f.slope_low + 0.2).abs() < 1e-6 && (f.slope_high + 1.1).abs() < 1e-6);
        assert!((f.y_break / yb - 1.0).abs() < 1e-6);
        assert!(f.sse < 1e-12);
        assert!(f.x_break_lo <= f.x_break && f.x_break <= f.x_break_hi);
        assert_eq!(f.n, 30);
    }

    #[test]
    fn two_regime_noisy_break_recovered() {
        let x: Vec<f64> = (0..40)
            .map(|k| 10f64.powf(-3.0 + 5.0 * k as f64 / 39.0))
            .collect();
        let (xb, yb, s1, s2) = (0.5, 0.05, -0.2, -1.0);
        let trials = 100;
        let mut covered = 0;
        for seed in 0..trials {
            let mut rng = rng_from_seed(100 + seed);
            let y: Vec<f64> = x
                .iter()
                .map(|&x| two_slope(x, xb, yb, s1, s2) * (0.03 * standard_normal(&mut rng)).exp())
                .collect();
            let f = two_regime_fit(&x, &y).unwrap();
            assert!((f.x_break / xb).ln().abs() < 0.15, "seed {seed}: {f:?}");
            assert!((f.slope_low - s1).abs() < 0.05 && (f.slope_high - s2).abs() < 0.1);
            assert!(f.x_break_lo <= f.x_break && f.x_break <= f.x_break_hi);
            if f.x_break_lo <= xb && xb <= f.x_break_hi {
                covered += 1;
            }
        }
        // The profile interval is asymptotic; require a plausible coverage of the nominal 95 %.
        assert!(covered >= 85, "break interval covered {covered}/{trials}");
    }

    #[test]
    fn two_regime_degenerate() {
        assert!(two_regime_fit(&[], &[]).is_none());
        assert!(two_regime_fit(&[1.0, 2.0, 3.0, 4.0], &[1.0, 2.0, 3.0, 4.0]).is_none());
        let x = [1.0, 1.0, 2.0, 2.0, 3.0, 3.0];
        assert!(two_regime_fit(&x, &[1.0; 6]).is_none()); // only 3 distinct x
        assert!(two_regime_fit_with_level(&[1.0, 2.0, 3.0, 4.0, 5.0], &[1.0; 5], 1.0).is_none());
    }

    #[test]
    fn collapse_quality_measures() {
        let x1: Vec<f64> = (0..10).map(|k| 0.1 * 1.5f64.powi(k)).collect();
        let x2: Vec<f64> = (0..13).map(|k| 0.13 * 1.3f64.powi(k)).collect();
        let pl = |x: &Vec<f64>| x.iter().map(|x| 2.0 * x.powf(-0.15)).collect::<Vec<f64>>();
        // Identical curves: 0.
        let same = vec![(x1.clone(), pl(&x1)), (x1.clone(), pl(&x1))];
        assert_eq!(collapse_quality(&same), 0.0);
        // Same power law on different x grids: exact in log-log interpolation.
        let grids = vec![(x1.clone(), pl(&x1)), (x2.clone(), pl(&x2))];
        assert!(collapse_quality(&grids) < 1e-25);
        // One curve shifted by a factor c in y: (ln c)².
        let c: f64 = 1.3;
        let shifted: Vec<f64> = pl(&x2).iter().map(|y| c * y).collect();
        let q = collapse_quality(&[(x1.clone(), pl(&x1)), (x2.clone(), shifted)]);
        assert!((q - c.ln().powi(2)).abs() < 1e-12);
        // Shifting in x (the curve is curved in log-log) gives more, and more with more shift.
        let bent = |x: &Vec<f64>, s: f64| -> Vec<f64> {
            x.iter()
                .map(|&x| two_slope(x * s, 1.0, 1.0, -0.2, -1.0))
                .collect()
        };
        let q0 = collapse_quality(&[(x1.clone(), bent(&x1, 1.0)), (x2.clone(), bent(&x2, 1.0))]);
        let q1 = collapse_quality(&[(x1.clone(), bent(&x1, 1.0)), (x2.clone(), bent(&x2, 1.5))]);
        let q2 = collapse_quality(&[(x1.clone(), bent(&x1, 1.0)), (x2.clone(), bent(&x2, 3.0))]);
        assert!(q0 < 1e-3 && q1 > q0 && q2 > q1, "{q0} {q1} {q2}");
        // No overlap or one curve: NaN.
        assert!(collapse_quality(&[(x1.clone(), pl(&x1))]).is_nan());
        assert!(collapse_quality(&[]).is_nan());
        let far: Vec<f64> = x1.iter().map(|x| x * 1e6).collect();
        assert!(collapse_quality(&[(x1.clone(), pl(&x1)), (far.clone(), pl(&far))]).is_nan());
    }
}
