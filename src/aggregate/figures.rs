//! Figures of the aggregate (PNG and SVG, plotters): analogues of the paper's figures 2, 4, 5
//! and 6 (labels write ⟨d⟩ as `<d>`: the font has no ⟨⟩ glyphs). PNG text uses the DejaVu Sans font embedded from assets/fonts (Bitstream Vera
//! licence, redistribution allowed; see assets/fonts/LICENSE-DejaVu.txt), so no system font is
//! needed.

use super::*;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Result of drawing on a plotters backend.
pub type DrawResult = std::result::Result<(), Box<dyn std::error::Error>>;

const W: u32 = 800;
const H: u32 = 600;
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the embedded font as "sans-serif" (once); call before drawing text.
pub fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// The i-th of `n` colours of a sequential ramp (viridis, stopped before its pale yellow), for
/// curves in an order, such as one per K_b: the categorical [`color`] repeats after 8, which
/// gave the softest and the stiffest of 10 K_b the same colour.
pub fn ordered_color(i: usize, n: usize) -> RGBColor {
    const RAMP: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (190.0, 215.0, 40.0),
    ];
    let t = if n > 1 {
        i as f64 / (n - 1) as f64
    } else {
        0.0
    };
    let x = t.clamp(0.0, 1.0) * (RAMP.len() - 1) as f64;
    let k = (x.floor() as usize).min(RAMP.len() - 2);
    let f = x - k as f64;
    let (a, b) = (RAMP[k], RAMP[k + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The i-th colour of the figures' palette.
pub fn color(i: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(23, 190, 207),
    ];
    C[i % C.len()]
}

/// Ticks of a log axis over (lo, hi): labelled at 1, 2 and 5 × 10^k, light lines at every
/// integer multiple of 10^k. The plotting library's own log ticks labelled 0.1 … 1 at every
/// tenth (crowded, overlapping at the top) and nothing below 0.1, where the stiff roots' S are.
pub fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let (mut labelled, mut light) = (Vec::new(), Vec::new());
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return (labelled, light);
    }
    for k in lo.log10().floor() as i32..=hi.log10().ceil() as i32 {
        for m in 1..10 {
            let v = m as f64 * 10f64.powi(k);
            if (lo..=hi).contains(&v) {
                light.push(v);
                if [1, 2, 5].contains(&m) {
                    labelled.push(v);
                }
            }
        }
    }
    (labelled, light)
}

/// A 1-2-5 tick value with as many decimals as its leading digit needs (0.005, 0.05, 2).
fn tick_label(v: f64) -> String {
    let decimals = (-v.log10().floor()).max(0.0) as usize;
    format!("{v:.decimals$}")
}

/// A padded range of the finite positive values, for a log axis.
pub fn log_range(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = v
        .filter(|x| x.is_finite() && *x > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(x), b.max(x)));
    if !(lo.is_finite() && hi > 0.0) {
        return None;
    }
    let (lo, hi) = if hi / lo < 1.5 {
        (lo / 2.0, hi * 2.0)
    } else {
        (lo, hi)
    };
    Some((lo / 1.5, hi * 1.5))
}

fn lin_range(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return None;
    }
    let pad = ((hi - lo) * 0.08).max(1e-3 * hi.abs().max(1.0));
    Some((lo - pad, hi + pad))
}

fn fmt_g(x: f64) -> String {
    if x == 0.0 || (1e-2..1e3).contains(&x.abs()) {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

/// Data of a figure, drawn identically on both backends.
enum Fig<'a> {
    Trajectories(&'a Collected, f64),
    TrajectoriesSideBySide(&'a Collected, f64),
    TrajectoriesBySeed(&'a Collected, f64),
    PTheta(&'a Collected, &'a Summary, f64, &'a str),
    SvsKb(&'a Summary),
    SvsKbLinear(&'a Collected, &'a Summary, f64),
    Collapsed(&'a Summary, f64),
}

/// A figure that draws identically on any backend (see [`save_png_svg`]).
pub trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

impl Figure for Fig<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw(root, self)
    }
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Fig) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    match *fig {
        Fig::Trajectories(c, beta) => trajectories(root, c, beta, false)?,
        Fig::TrajectoriesSideBySide(c, beta) => trajectories_side_by_side(root, c, beta)?,
        Fig::TrajectoriesBySeed(c, beta) => trajectories(root, c, beta, true)?,
        Fig::PTheta(_c, s, beta, protocol) => p_theta(root, s, beta, protocol)?,
        Fig::SvsKb(s) => s_vs_kb(root, s)?,
        Fig::SvsKbLinear(c, s, beta) => s_vs_kb_linear(root, c, s, beta)?,
        Fig::Collapsed(s, beta) => collapsed(root, s, beta)?,
    }
    root.present()?;
    Ok(())
}

/// How a panel of root trajectories is framed: the single-seed figure is one large panel with
/// axis titles and a legend, the per-seed figure a grid of small bare ones.
struct PanelStyle {
    caption_px: u32,
    margin_px: u32,
    x_label_px: u32,
    y_label_px: u32,
    tick_px: u32,
    light_lines: usize,
    /// Axis titles and a legend of the K_b values.
    annotated: bool,
}

impl PanelStyle {
    /// Width over height, in pixels, of the plotting area of a panel `dim` pixels large.
    fn plot_aspect(&self, dim: (u32, u32)) -> f64 {
        let (w, h) = self.plot_px(dim);
        w as f64 / h as f64
    }

    /// Width and height, in pixels, of the plotting area of a panel `dim` pixels large (less
    /// the margins, the tick labels and about two caption heights).
    fn plot_px(&self, (w, h): (u32, u32)) -> (u32, u32) {
        let w = w.saturating_sub(2 * self.margin_px + self.y_label_px);
        let h = h.saturating_sub(2 * self.margin_px + self.x_label_px + 2 * self.caption_px);
        (w.max(1), h.max(1))
    }
}

const SINGLE_PANEL: PanelStyle = PanelStyle {
    caption_px: 22,
    margin_px: 15,
    x_label_px: 45,
    y_label_px: 60,
    tick_px: 14,
    light_lines: 10,
    annotated: true,
};

const SEED_PANEL: PanelStyle = PanelStyle {
    caption_px: 13,
    margin_px: 6,
    x_label_px: 22,
    y_label_px: 30,
    tick_px: 10,
    light_lines: 0,
    annotated: false,
};

/// Root trajectories of the first protocol with runs at β, one line per K_b, on equal axes
/// shared by all panels: the lowest seed alone (Fig. 2), or with `per_seed` one panel per seed
/// (up to 12, lowest seeds first) in the colours of the single-seed figure.
fn trajectories<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &Collected,
    beta: f64,
    per_seed: bool,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let Some(protocol) = first_protocol(c, beta) else {
        return Ok(());
    };
    let seeds: Vec<u64> = if per_seed {
        c.seeds
            .iter()
            .copied()
            .filter(|&s| !runs_of(c, beta, protocol, s).is_empty())
            .take(12)
            .collect()
    } else {
        vec![drawn_seed(c, beta, protocol)]
    };
    let runs: Vec<Vec<&GrowthRun>> = seeds
        .iter()
        .map(|&s| runs_of(c, beta, protocol, s))
        .collect();
    let lines: Vec<Vec<Vec<(f64, f64)>>> = runs
        .iter()
        .map(|r| r.iter().map(|g| normalized(g)).collect())
        .collect();
    let points = || lines.iter().flatten().flatten();
    if !per_seed {
        let title = format!(
            "Root trajectories, β = {beta}, {protocol}, seed {}",
            seeds[0]
        );
        let window = equal_scale_window(points(), SINGLE_PANEL.plot_aspect(root.dim_in_pixel()));
        return trajectory_panel(root, &title, &SINGLE_PANEL, &runs[0], &lines[0], window);
    }
    let (top, body) = root.split_vertically(30);
    let (cols, rows) = grid_shape(seeds.len(), body.dim_in_pixel(), points());
    let title = format!(
        "Root trajectories, β = {beta}, {protocol}: one panel per seed, colours = K_b as in fig2_trajectories; axes x / <d> from the start, (y − y_surface) / <d>"
    );
    top.titled(&title, ("sans-serif", 16))?;
    let panels = body.split_evenly((rows, cols));
    let aspect = SEED_PANEL.plot_aspect(panels[0].dim_in_pixel());
    let window = equal_scale_window(points(), aspect);
    for (panel, (seed, (r, l))) in panels.iter().zip(seeds.iter().zip(runs.iter().zip(&lines))) {
        let title = seed_title(c, beta, protocol, *seed, r.len());
        trajectory_panel(panel, &title, &SEED_PANEL, r, l, window.clone())?;
    }
    Ok(())
}

/// A seed panel's title: the seed, and how many of its runs' lines are drawn when some were
/// not kept (runs taken over from an aggregate older than session 24).
fn seed_title(c: &Collected, beta: f64, protocol: &str, seed: u64, drawn: usize) -> String {
    let runs = (c.growth.iter())
        .filter(|g| g.beta == beta && g.protocol == protocol && g.seed == seed)
        .count();
    if drawn < runs {
        format!("seed {seed}: {drawn} of {runs} lines kept")
    } else {
        format!("seed {seed}")
    }
}

/// Columns and rows for `n` panels in an area `dim` pixels large: the shape that draws the
/// points' extent (in ⟨d⟩, at equal scales) largest.
fn grid_shape<'a>(
    n: usize,
    (w, h): (u32, u32),
    points: impl Iterator<Item = &'a (f64, f64)> + Clone,
) -> (usize, usize) {
    // Pixels per ⟨d⟩ of the window `equal_scale_window` picks for a panel of the shape.
    let scale = |cols: usize| {
        let panel = (w / cols as u32, h / n.div_ceil(cols) as u32);
        let (xs, _) = equal_scale_window(points.clone(), SEED_PANEL.plot_aspect(panel));
        SEED_PANEL.plot_px(panel).0 as f64 / (xs.end - xs.start)
    };
    let cols = (1..=n.max(1))
        .max_by(|&a, &b| scale(a).total_cmp(&scale(b)))
        .unwrap_or(1);
    (cols, n.max(1).div_ceil(cols))
}

/// A window around all points whose x and y spans are in the ratio `aspect` of the plotting
/// area's pixels, so that a ⟨d⟩ is as long across as down (a root's bends keep their angles);
/// top-aligned, centred across: x and y ranges in ⟨d⟩.
fn equal_scale_window<'a>(
    points: impl Iterator<Item = &'a (f64, f64)> + Clone,
    aspect: f64,
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (x0, x1) = lin_range(points.clone().map(|p| p.0)).unwrap_or((-1.0, 1.0));
    let (y0, y1) = lin_range(points.map(|p| p.1)).unwrap_or((-1.0, 0.0));
    let (dx, dy) = ((x1 - x0).max(1.0), (y1 - y0).max(1.0));
    let (w, h) = if dx > dy * aspect {
        (dx, dx / aspect)
    } else {
        (dy * aspect, dy)
    };
    let xm = 0.5 * (x0 + x1);
    (xm - 0.5 * w..xm + 0.5 * w, y1 - h..y1)
}

/// One panel: the lines of one seed's runs (by increasing K_b) in the window.
fn trajectory_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    style: &PanelStyle,
    runs: &[&GrowthRun],
    lines: &[Vec<(f64, f64)>],
    (xs, ys): (std::ops::Range<f64>, std::ops::Range<f64>),
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let corner = emptiest_corner(lines.iter().flatten().copied(), &xs, &ys);
    let mut ch = ChartBuilder::on(area)
        .caption(title, ("sans-serif", style.caption_px))
        .margin(style.margin_px)
        .x_label_area_size(style.x_label_px)
        .y_label_area_size(style.y_label_px)
        .build_cartesian_2d(xs, ys)?;
    let mut mesh = ch.configure_mesh();
    if style.annotated {
        mesh.x_desc("x / <d> (from the root's start)")
            .y_desc("(y − y_surface) / <d>");
    }
    mesh.label_style(("sans-serif", style.tick_px))
        .max_light_lines(style.light_lines)
        .draw()?;
    for (i, (g, l)) in runs.iter().zip(lines).enumerate() {
        let col = ordered_color(i, runs.len());
        let series = ch.draw_series(LineSeries::new(l.clone(), col.stroke_width(2)))?;
        if style.annotated {
            let emerged = if g.emerged { " (emerged)" } else { "" };
            series
                .label(format!("K_b = {} N m{emerged}", fmt_g(g.kb_n_m)))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col));
        }
    }
    if style.annotated {
        legend_at(&mut ch, 14, corner)?;
    }
    Ok(())
}

/// The corner of the frame (`xs` × `ys`) whose box of 45 % of each span holds the fewest of
/// `points`: roots go anywhere, so a fixed legend corner hid one (a root curling up to the
/// right under the upper-right legend). Ties go to upper right, then upper left.
fn emptiest_corner(
    points: impl Iterator<Item = (f64, f64)>,
    xs: &std::ops::Range<f64>,
    ys: &std::ops::Range<f64>,
) -> SeriesLabelPosition {
    let (fx, fy) = (0.45 * (xs.end - xs.start), 0.45 * (ys.end - ys.start));
    // Upper right, upper left, lower left, lower right.
    let mut count = [0usize; 4];
    for (x, y) in points {
        let (right, left) = (x > xs.end - fx, x < xs.start + fx);
        let (upper, lower) = (y > ys.end - fy, y < ys.start + fy);
        count[0] += (upper && right) as usize;
        count[1] += (upper && left) as usize;
        count[2] += (lower && left) as usize;
        count[3] += (lower && right) as usize;
    }
    match (0..4).min_by_key(|&k| (count[k], k)) {
        Some(1) => SeriesLabelPosition::UpperLeft,
        Some(2) => SeriesLabelPosition::LowerLeft,
        Some(3) => SeriesLabelPosition::LowerRight,
        _ => SeriesLabelPosition::UpperRight,
    }
}

/// The legend box every figure draws (white, framed, upper right).
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    ch: &mut ChartContext<'a, DB, CT>,
    font_px: u32,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    legend_at(ch, font_px, SeriesLabelPosition::UpperRight)
}

/// The legend box at `at`: the log-log S curves fall from upper left to lower right, so their
/// legend goes lower left, where no point can be.
fn legend_at<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    ch: &mut ChartContext<'a, DB, CT>,
    font_px: u32,
    at: SeriesLabelPosition,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    ch.configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", font_px))
        .draw()?;
    Ok(())
}

/// The first protocol of the job with a drawable run ([`runs_of`]) at `beta`.
fn first_protocol(c: &Collected, beta: f64) -> Option<&String> {
    let drawable = |p: &String| {
        (c.growth.iter()).any(|g| g.beta == beta && &g.protocol == p && !g.line.is_empty())
    };
    c.protocols.iter().find(|p| drawable(p))
}

/// The seed both Fig. 2 variants draw at (β, protocol): of the seeds with the most drawable
/// runs ([`runs_of`]), the lowest (0 when none has one). In a complete ensemble that is the
/// lowest seed; in a partial one, a seed with its whole K_b series rather than a seed with a few.
fn drawn_seed(c: &Collected, beta: f64, protocol: &str) -> u64 {
    let mut seeds: Vec<u64> = c.growth.iter().map(|g| g.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let drawable = |s: &u64| runs_of(c, beta, protocol, *s).len();
    // max_by_key keeps the last of equal maxima: going down the seeds, that is the lowest.
    (seeds.iter().rev())
        .filter(|s| drawable(s) > 0)
        .max_by_key(|s| drawable(s))
        .copied()
        .unwrap_or(0)
}

/// The runs of (β, protocol, seed) that have a centre line, by increasing K_b (a run taken over
/// from an aggregate older than session 24 has none: [`super::take_over`]).
fn runs_of<'a>(c: &'a Collected, beta: f64, protocol: &str, seed: u64) -> Vec<&'a GrowthRun> {
    let mut runs: Vec<&GrowthRun> = c
        .growth
        .iter()
        .filter(|g| g.beta == beta && g.protocol == protocol && g.seed == seed)
        .filter(|g| !g.line.is_empty())
        .collect();
    runs.sort_by(|a, b| a.kb_n_m.total_cmp(&b.kb_n_m));
    runs
}

/// A run's in-soil line in units of ⟨d⟩: x from the root's start, y below the surface.
fn normalized(g: &GrowthRun) -> Vec<(f64, f64)> {
    let x0 = g.line.first().map(|p| p[0]).unwrap_or(0.0);
    g.line
        .iter()
        .map(|p| {
            (
                (p[0] - x0) / g.mean_diameter_m,
                (p[1] - g.surface_y_m) / g.mean_diameter_m,
            )
        })
        .collect()
}

/// Fig. 2's layout: one seed's trajectories in increasing K_b, each shifted right by the widest
/// excursion so far plus 2 ⟨d⟩, and the x and y ranges (⟨d⟩) that frame them all at equal scales.
struct SideBySide<'a> {
    protocol: &'a str,
    seed: u64,
    runs: Vec<&'a GrowthRun>,
    /// (shift, shifted line) of each run.
    shifted: Vec<(f64, Vec<(f64, f64)>)>,
    xs: std::ops::Range<f64>,
    ys: std::ops::Range<f64>,
}

/// Fig. 2's frame in pixels: the plot is `SBS_PLOT_W` wide and as high as equal scales make the
/// data's depth, within [`SBS_PLOT_H`] (the least is room for four depth ticks: a taller floor
/// padded shallow roots with empty depth, at 1500 grains down to −57 ⟨d⟩ for roots ending at
/// −33); the K_b key takes one line per `SBS_KEY_PER_LINE` roots.
const SBS_PLOT_W: f64 = 900.0;
const SBS_PLOT_H: (f64, f64) = (120.0, 1200.0);
const SBS_KEY_PER_LINE: usize = 5;
/// Caption, margins and label areas around the plot (pixels), as `trajectories_side_by_side`
/// builds the chart.
const SBS_MARGIN: u32 = 15;
const SBS_X_LABEL: u32 = 45;
const SBS_Y_LABEL: u32 = 60;
const SBS_CAPTION: u32 = 34;
const SBS_KEY_LINE: u32 = 20;

fn side_by_side_layout(c: &Collected, beta: f64) -> Option<SideBySide<'_>> {
    let protocol = first_protocol(c, beta)?;
    let seed = drawn_seed(c, beta, protocol);
    let runs = runs_of(c, beta, protocol, seed);
    let lines: Vec<Vec<(f64, f64)>> = runs.iter().map(|g| normalized(g)).collect();
    // The gap between roots is at least a number's width at the frame's final scale, so the
    // numbers of neighbouring roots never overlap (a wide excursion shrinks the scale).
    let mut gap_d = 2.0;
    let (mut shifted, mut xs, mut ys) = frame_side_by_side(&lines, gap_d);
    for _ in 0..20 {
        let need = SBS_LABEL_PX * (xs.end - xs.start) / SBS_PLOT_W;
        if need <= gap_d * (1.0 + 1e-9) {
            break;
        }
        gap_d = need;
        (shifted, xs, ys) = frame_side_by_side(&lines, gap_d);
    }
    Some(SideBySide {
        protocol,
        seed,
        runs,
        shifted,
        xs,
        ys,
    })
}

/// Width of a root's number in pixels (two digits of the 16 px font and a margin).
const SBS_LABEL_PX: f64 = 24.0;

type Frame = (
    Vec<(f64, Vec<(f64, f64)>)>,
    std::ops::Range<f64>,
    std::ops::Range<f64>,
);

/// The lines shifted right one after another, `gap_d` ⟨d⟩ apart, and the x and y ranges that
/// frame them at equal scales within [`SBS_PLOT_H`].
fn frame_side_by_side(lines: &[Vec<(f64, f64)>], gap_d: f64) -> Frame {
    let mut shifted: Vec<(f64, Vec<(f64, f64)>)> = Vec::new();
    let mut offset = 0.0;
    for l in lines {
        let (lo, hi) = lin_range(l.iter().map(|p| p.0)).unwrap_or((0.0, 0.0));
        offset += -lo.min(0.0);
        shifted.push((offset, l.iter().map(|&(x, y)| (x + offset, y)).collect()));
        offset += hi.max(0.0) + gap_d;
    }
    let (y0, y1) =
        lin_range(shifted.iter().flat_map(|(_, l)| l.iter().map(|p| p.1))).unwrap_or((-1.0, 0.0));
    // Room above the surface for the numbers; equal scales: the shorter span grows.
    let (top, mut bottom, mut right) = (y1 + 2.0, y0, offset.max(1.0));
    let ratio = (top - bottom) / (right + 1.0) * SBS_PLOT_W;
    let plot_h = ratio.clamp(SBS_PLOT_H.0, SBS_PLOT_H.1);
    if ratio < plot_h {
        bottom = top - (right + 1.0) * plot_h / SBS_PLOT_W;
    } else if ratio > plot_h {
        right = (top - bottom) * SBS_PLOT_W / plot_h - 1.0;
    }
    (shifted, -1.0..right, bottom..top)
}

impl SideBySide<'_> {
    fn key_lines(&self) -> Vec<String> {
        let items: Vec<String> = self
            .runs
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let emerged = if g.emerged { " (emerged)" } else { "" };
                format!("{} = {}{emerged}", i + 1, fmt_g(g.kb_n_m))
            })
            .collect();
        items
            .chunks(SBS_KEY_PER_LINE)
            .map(|c| c.join(",   "))
            .collect()
    }

    /// Image size (pixels) giving the plot equal scales.
    fn size(&self) -> (u32, u32) {
        let plot_h = (self.ys.end - self.ys.start) / (self.xs.end - self.xs.start) * SBS_PLOT_W;
        let w = SBS_PLOT_W as u32 + 2 * SBS_MARGIN + SBS_Y_LABEL;
        let key = SBS_KEY_LINE * (self.key_lines().len() as u32 + 1);
        let h = plot_h.round() as u32 + 2 * SBS_MARGIN + SBS_X_LABEL + SBS_CAPTION + key;
        (w, h)
    }
}

/// Fig. 2 as the paper draws it ([`SideBySide`]): numbered 1, 2, … at each start, the K_b of
/// each number in the key below, equal scales on both axes (⟨d⟩), framed to the data.
fn trajectories_side_by_side<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &Collected,
    beta: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let Some(f) = side_by_side_layout(c, beta) else {
        return Ok(());
    };
    let key = f.key_lines();
    let key_px = SBS_KEY_LINE * (key.len() as u32 + 1);
    let h_px = root.dim_in_pixel().1;
    let (plot, bottom) = root.split_vertically(h_px.saturating_sub(key_px));
    let mut ch = ChartBuilder::on(&plot)
        .caption(
            format!(
                "Root trajectories, β = {beta}, {}, seed {}",
                f.protocol, f.seed
            ),
            ("sans-serif", 20),
        )
        .margin(SBS_MARGIN)
        .x_label_area_size(SBS_X_LABEL)
        .y_label_area_size(SBS_Y_LABEL)
        .build_cartesian_2d(f.xs.clone(), f.ys.clone())?;
    ch.configure_mesh()
        .x_desc("x / <d>, each root shifted right")
        .y_desc("(y − y_surface) / <d>")
        .label_style(("sans-serif", 13))
        .draw()?;
    for (i, (x0, l)) in f.shifted.iter().enumerate() {
        ch.draw_series(LineSeries::new(l.clone(), BLACK.stroke_width(2)))?;
        let top = l.first().map(|p| p.1).unwrap_or(0.0);
        ch.draw_series(std::iter::once(Text::new(
            format!("{}", i + 1),
            (*x0 - 0.3, top + 1.2),
            ("sans-serif", 16),
        )))?;
    }
    let font = ("sans-serif", 14).into_font();
    bottom.draw(&Text::new(
        "K_b (N m):",
        (SBS_Y_LABEL as i32, 2),
        font.clone(),
    ))?;
    for (i, line) in key.iter().enumerate() {
        let y = (SBS_KEY_LINE * (i as u32 + 1)) as i32;
        bottom.draw(&Text::new(
            line.clone(),
            (SBS_Y_LABEL as i32, y),
            font.clone(),
        ))?;
    }
    Ok(())
}

/// P(θ) of each cell of (β, protocol), one line per K_b.
fn p_theta<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Summary,
    beta: f64,
    protocol: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let cells: Vec<&Cell> = s
        .cells
        .iter()
        .filter(|k| k.beta == beta && k.protocol == protocol && k.theta_count > 0)
        .collect();
    let e = &s.hist_edges_rad;
    let centres: Vec<f64> = e.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    let ymax = cells
        .iter()
        .flat_map(|k| k.hist_density.iter().copied())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        .max(0.1)
        * 1.1;
    let mut ch = ChartBuilder::on(root)
        .caption(
            format!("P(θ), β = {beta}, {protocol} (pooled over seeds)"),
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(e[0]..e[e.len() - 1], 0.0..ymax)?;
    ch.configure_mesh()
        .x_desc("θ (rad)")
        .y_desc("P(θ) (1/rad)")
        .label_style(("sans-serif", 14))
        .draw()?;
    for (i, k) in cells.iter().enumerate() {
        let col = ordered_color(i, cells.len());
        let pts: Vec<(f64, f64)> = centres
            .iter()
            .copied()
            .zip(k.hist_density.iter().copied())
            .collect();
        ch.draw_series(LineSeries::new(pts, col.stroke_width(2)))?
            .label(format!(
                "K_b = {} N m ({} θ)",
                fmt_g(k.kb_n_m),
                k.theta_count
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col));
    }
    legend(&mut ch, 14)
}

/// What the error bars of S figures are, or that there are none: a cell needs
/// [`MIN_RUNS_FOR_INTERVAL`] seeds for its bootstrap interval, and a title promising bars that
/// are not drawn misleads.
fn bars_note(curves: &[&Curve]) -> String {
    let any = (curves.iter()).any(|k| k.s_lo.iter().any(|v| v.is_finite()));
    if any {
        "bars: 95 % seed bootstrap".into()
    } else {
        format!("no bars: < {MIN_RUNS_FOR_INTERVAL} seeds per cell")
    }
}

/// S against K_b, every (β, protocol) curve with its fits.
fn s_vs_kb<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, s: &Summary) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let curves: Vec<&Curve> = s
        .curves
        .iter()
        .filter(|c| c.protocol != COLLAPSED && !c.x.is_empty())
        .collect();
    let title = format!(
        "S against K_b ({}; lines: power-law fits below K_b*)",
        bars_note(&curves)
    );
    log_log(
        root,
        &title,
        "K_b (N m/rad)",
        &curves,
        |c| format!("β = {}, {}", c.beta, c.protocol),
        None,
    )?;
    Ok(())
}

/// The paper's Fig. 6a: S against K_b (log x, linear S) for each Φ at β.
fn s_vs_kb_linear<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &Collected,
    s: &Summary,
    beta: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let curves: Vec<&Curve> = s
        .curves
        .iter()
        .filter(|k| k.beta == beta && k.protocol != COLLAPSED && !k.x.is_empty())
        .collect();
    let Some((x0, x1)) = log_range(curves.iter().flat_map(|k| k.x.iter().copied())) else {
        return Ok(());
    };
    let ymax = curves
        .iter()
        .flat_map(|k| k.s_hi.iter().chain(&k.s))
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        * 1.1;
    let mut ch = ChartBuilder::on(root)
        .caption(
            format!(
                "(a) S against K_b for each Φ, β = {beta} ({})",
                bars_note(&curves)
            ),
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d((x0..x1).log_scale(), 0.0..ymax.max(0.1))?;
    ch.configure_mesh()
        .x_desc("K_b (N m/rad)")
        .y_desc("S (rad)")
        .x_label_formatter(&|x| format!("{x:.0e}"))
        .label_style(("sans-serif", 14))
        .draw()?;
    for (i, k) in curves.iter().enumerate() {
        let col = color(i);
        let phi = nan_mean(
            c.packings
                .iter()
                .filter(|p| p.protocol == k.protocol)
                .map(|p| p.packing_fraction),
        );
        let pts: Vec<(f64, f64)> = k.x.iter().copied().zip(k.s.iter().copied()).collect();
        ch.draw_series(LineSeries::new(pts.clone(), col.stroke_width(2)))?
            .label(format!("{} (Φ = {:.3})", k.protocol, phi))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col));
        ch.draw_series(pts.iter().map(|&p| Circle::new(p, 4, col.filled())))?;
        ch.draw_series((0..k.x.len()).filter(|&j| k.s_lo[j].is_finite()).map(|j| {
            ErrorBar::new_vertical(k.x[j], k.s_lo[j], k.s[j], k.s_hi[j], col.filled(), 8)
        }))?;
    }
    legend(&mut ch, 14)
}

/// The paper's Fig. 6b: S against K_b/(H⟨d⟩) at β, with the fit of all Φ.
fn collapsed<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Summary,
    beta: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let mut curves: Vec<Curve> = s
        .curves
        .iter()
        .filter(|k| k.beta == beta && k.protocol != COLLAPSED && !k.x.is_empty())
        .cloned()
        .collect();
    for k in curves.iter_mut() {
        let hd = k.h_d;
        k.x.iter_mut().for_each(|x| *x /= hd);
        k.gamma_fit = None;
    }
    let collapsed = s
        .curves
        .iter()
        .find(|k| k.beta == beta && k.protocol == COLLAPSED);
    let refs: Vec<&Curve> = curves.iter().collect();
    log_log(
        root,
        &format!(
            "(b) S against K_b/(H<d>), β = {beta} ({}; line: fit of all Φ)",
            bars_note(&refs)
        ),
        "K_b / (H<d>)",
        &refs,
        |c| c.protocol.clone(),
        collapsed,
    )?;
    Ok(())
}

/// Log-log S curves with error bars and the fits of each curve (and optionally a pooled fit).
fn log_log<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    xdesc: &str,
    curves: &[&Curve],
    label: impl Fn(&Curve) -> String,
    pooled: Option<&Curve>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let one = pooled.map(|_| 1.0);
    let Some((x0, x1)) = log_range(curves.iter().flat_map(|k| k.x.iter().copied()).chain(one))
    else {
        return Ok(());
    };
    let Some((y0, y1)) = log_range(
        curves
            .iter()
            .flat_map(|k| k.s.iter().chain(&k.s_lo).chain(&k.s_hi))
            .copied(),
    ) else {
        return Ok(());
    };
    let (labelled, light) = log_ticks(y0, y1);
    let ys = (y0..y1)
        .log_scale()
        .with_key_points(labelled)
        .with_light_points(light);
    let mut ch = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d((x0..x1).log_scale(), ys)?;
    ch.configure_mesh()
        .x_desc(xdesc)
        .y_desc("S (rad)")
        .x_label_formatter(&|x| format!("{x:.0e}"))
        .y_label_formatter(&|y| tick_label(*y))
        .label_style(("sans-serif", 14))
        .draw()?;
    let fit_line = |k: &Curve| -> Option<Vec<(f64, f64)>> {
        let f = k.gamma_fit?;
        let lo = k.x.first().copied()?;
        let hi =
            k.x.iter()
                .copied()
                .filter(|&x| x <= k.gamma_x_max * (1.0 + 1e-9))
                .fold(lo, f64::max);
        Some(
            (0..=20)
                .map(|i| {
                    let x = lo * (hi / lo).powf(i as f64 / 20.0);
                    (x, f.predict(x))
                })
                .collect(),
        )
    };
    for (i, k) in curves.iter().enumerate() {
        let col = color(i);
        let pts: Vec<(f64, f64)> = k.x.iter().copied().zip(k.s.iter().copied()).collect();
        let g = k
            .gamma_fit
            .map(|g| {
                let (lo, hi) = g.gamma_ci(LEVEL);
                format!(": γ = {:.3}, fit 95 % t [{:.2}, {:.2}]", g.gamma, lo, hi)
            })
            .unwrap_or_default();
        ch.draw_series(pts.iter().map(|&p| Circle::new(p, 4, col.filled())))?
            .label(format!("{}{g}", label(k)))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, col.filled()));
        ch.draw_series(
            (0..k.x.len())
                .filter(|&j| k.s_lo[j] > 0.0 && k.s_hi[j].is_finite())
                .map(|j| {
                    ErrorBar::new_vertical(k.x[j], k.s_lo[j], k.s[j], k.s_hi[j], col.filled(), 8)
                }),
        )?;
        if let Some(l) = fit_line(k) {
            ch.draw_series(LineSeries::new(l, col.stroke_width(2)))?;
        }
    }
    if let Some(p) = pooled
        && let Some(l) = fit_line(p)
    {
        let g = p.gamma_fit.unwrap();
        let (lo, hi) = g.gamma_ci(LEVEL);
        ch.draw_series(LineSeries::new(l, BLACK.stroke_width(2)))?
            .label(format!(
                "all Φ: γ = {:.3}, fit 95 % t [{:.2}, {:.2}]",
                g.gamma, lo, hi
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        ch.draw_series(LineSeries::new(
            vec![(1.0, y0), (1.0, y1)],
            RGBColor(150, 150, 150).stroke_width(1),
        ))?;
    }
    legend_at(&mut ch, 13, SeriesLabelPosition::LowerLeft)
}

/// Draws `fig` into DIR/STEM.png and DIR/STEM.svg (size w × h pixels), with the embedded font.
/// Each is rendered to a temporary file and renamed ([`crate::storage::atomic`]), so a full disk
/// never leaves a truncated figure under its final name.
pub fn save_png_svg(dir: &Path, stem: &str, size: (u32, u32), fig: &impl Figure) -> Result<String> {
    register_font();
    let e = |e: Box<dyn std::error::Error>| Error::Other(format!("figure {stem}: {e}"));
    crate::storage::atomic::write_with(&dir.join(format!("{stem}.png")), None, |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        fig.draw(&root).map_err(e)?;
        // Saving happens here (a drop would swallow the error).
        root.present().map_err(|x| e(Box::new(x)))
    })?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        fig.draw(&root).map_err(e)?;
        root.present().map_err(|x| e(Box::new(x)))?;
    }
    crate::storage::atomic::write_text(&dir.join(format!("{stem}.svg")), &svg)?;
    Ok(stem.to_string())
}

fn both(dir: &Path, stem: &str, fig: &Fig) -> Result<String> {
    save_png_svg(dir, stem, (W, H), fig)
}

/// The file-name tag of a β: `b1.54`.
fn beta_tag(beta: f64) -> String {
    format!("b{beta}")
}

/// Fig. 2's three variants at `beta` (file names returned).
fn trajectory_figures(dir: &Path, c: &Collected, beta: f64) -> Result<Vec<String>> {
    let tag = beta_tag(beta);
    let size = side_by_side_layout(c, beta).map_or((W, H), |f| f.size());
    Ok(vec![
        both(
            dir,
            &format!("fig2_trajectories_{tag}"),
            &Fig::Trajectories(c, beta),
        )?,
        save_png_svg(
            dir,
            &format!("fig2_paper_{tag}"),
            size,
            &Fig::TrajectoriesSideBySide(c, beta),
        )?,
        save_png_svg(
            dir,
            &format!("fig2_seeds_{tag}"),
            (1200, 1000),
            &Fig::TrajectoriesBySeed(c, beta),
        )?,
    ])
}

/// Writes every figure into `dir`; Fig. 2 only at a β where some run has its centre line (none
/// has when all were taken over from an aggregate older than session 24).
pub fn write_figures(dir: &Path, c: &Collected, s: &Summary) -> Result<Vec<String>> {
    register_font();
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    if c.growth.is_empty() {
        return Ok(out);
    }
    for &beta in &c.betas {
        if !c.growth.iter().any(|g| g.beta == beta) {
            continue;
        }
        if first_protocol(c, beta).is_some() {
            out.extend(trajectory_figures(dir, c, beta)?);
        }
        for p in &c.protocols {
            if c.growth.iter().any(|g| g.beta == beta && &g.protocol == p) {
                out.push(both(
                    dir,
                    &format!("fig4_p_theta_{}_{p}", beta_tag(beta)),
                    &Fig::PTheta(c, s, beta, p),
                )?);
            }
        }
    }
    out.push(both(dir, "fig5_s_vs_kb", &Fig::SvsKb(s))?);
    for &beta in &c.betas {
        if !c.growth.iter().any(|g| g.beta == beta) {
            continue;
        }
        out.push(both(
            dir,
            &format!("fig6a_s_vs_kb_{}", beta_tag(beta)),
            &Fig::SvsKbLinear(c, s, beta),
        )?);
        out.push(both(
            dir,
            &format!("fig6b_s_vs_kb_over_hd_{}", beta_tag(beta)),
            &Fig::Collapsed(s, beta),
        )?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aggregate::testutil::run;

    /// One seed's roots as straight vertical lines of the given depths (⟨d⟩ = 1 mm, surface at
    /// y = 0, start 4 ⟨d⟩ below it), each 0.5 ⟨d⟩ wide.
    fn roots(depths_d: &[f64]) -> Collected {
        let mut c = Collected {
            protocols: vec!["dense".into()],
            betas: vec![1.54],
            seeds: vec![1],
            ..Default::default()
        };
        for (i, &depth) in depths_d.iter().enumerate() {
            let mut g = run(1, "dense", 1e-6 * 10f64.powi(i as i32), 0.1, 0.05);
            g.line = (0..=20)
                .map(|k| {
                    let f = k as f64 / 20.0;
                    [0.5e-3 * f, -4e-3 - (depth - 4.0) * 1e-3 * f]
                })
                .collect();
            c.growth.push(g);
        }
        c
    }

    /// The frame holds every point, has equal scales at the size it asks for, and (the flaw of
    /// the first version: a 4:3 frame showed roots 17 ⟨d⟩ deep down to −45 ⟨d⟩) is no taller
    /// than the padded data, unless equal scales at the least plot height force it.
    #[test]
    fn fig2_frame_fits_the_roots_at_equal_scales() {
        for depths in [
            vec![6.0, 6.0, 17.0, 17.0, 17.0, 17.0],
            vec![40.0, 60.0],
            vec![5.0],
        ] {
            let c = roots(&depths);
            let f = side_by_side_layout(&c, 1.54).unwrap();
            for (_, l) in &f.shifted {
                for &(x, y) in l {
                    assert!(f.xs.contains(&x) && f.ys.contains(&y), "({x}, {y}) outside");
                }
            }
            let (xs, ys) = (f.xs.end - f.xs.start, f.ys.end - f.ys.start);
            let (w, h) = f.size();
            let plot_w = (w - 2 * SBS_MARGIN - SBS_Y_LABEL) as f64;
            let key = SBS_KEY_LINE * (f.key_lines().len() as u32 + 1);
            let plot_h = (h - 2 * SBS_MARGIN - SBS_X_LABEL - SBS_CAPTION - key) as f64;
            assert!(
                (plot_h / plot_w - ys / xs).abs() < 1.0 / plot_w,
                "{depths:?}"
            );
            // The data span at most the deepest depth; `lin_range` pads 8 % on each side and
            // the numbers take 2 ⟨d⟩ above.
            let deepest = depths.iter().cloned().fold(0.0, f64::max);
            let least = xs * SBS_PLOT_H.0 / SBS_PLOT_W;
            let tight = 1.16 * deepest + 2.0 + 1e-9;
            assert!(ys <= least.max(tight), "{depths:?}: {ys} ⟨d⟩ tall");
        }
    }

    /// Neighbouring roots' numbers (at each root's start) are at least a number's width apart
    /// at the frame's scale, also when one root's wide excursion shrinks the scale (the flaw of
    /// the first version: at 1500 grains the straight roots' numbers 10-13 overlapped).
    #[test]
    fn fig2_numbers_do_not_overlap() {
        let mut c = roots(&[6.0; 8]);
        // Root 3 wanders 150 ⟨d⟩ sideways.
        c.growth[2].line = (0..=50)
            .map(|k| [-0.15 * k as f64 / 50.0, -4e-3 - 2e-3 * k as f64 / 50.0])
            .collect();
        let f = side_by_side_layout(&c, 1.54).unwrap();
        let px_per_d = SBS_PLOT_W / (f.xs.end - f.xs.start);
        let starts: Vec<f64> = f.shifted.iter().map(|(x0, _)| *x0).collect();
        for w in starts.windows(2) {
            assert!(
                (w[1] - w[0]) * px_per_d >= SBS_LABEL_PX - 1e-6,
                "{starts:?}"
            );
        }
    }

    /// Log ticks over (0.012, 1.5): labels at 1-2-5 × 10^k inside the range, light lines at
    /// every multiple, labels printed with the digits the value has.
    #[test]
    fn log_ticks_label_one_two_five() {
        let (labelled, light) = log_ticks(0.012, 1.5);
        let want = [0.02, 0.05, 0.1, 0.2, 0.5, 1.0];
        assert_eq!(labelled.len(), want.len(), "{labelled:?}");
        for (a, b) in labelled.iter().zip(want) {
            assert!((a / b - 1.0).abs() < 1e-12, "{labelled:?}");
        }
        // 0.02 … 0.09, 0.1 … 0.9, 1.
        assert_eq!(light.len(), 8 + 9 + 1, "{light:?}");
        let text: Vec<String> = labelled.iter().map(|&v| tick_label(v)).collect();
        assert_eq!(text, ["0.02", "0.05", "0.1", "0.2", "0.5", "1"]);
        assert_eq!(tick_label(5e-3), "0.005");
    }

    /// The legend goes to the corner the lines leave empty, upper right when none is crowded.
    #[test]
    fn legend_corner_avoids_the_lines() {
        let (xs, ys) = (0.0..10.0, -10.0..0.0);
        let pos = |p: SeriesLabelPosition| format!("{p:?}");
        // A line through the upper right and lower left corners: upper left is empty.
        let diag: Vec<(f64, f64)> = (0..=10).map(|k| (k as f64, -10.0 + k as f64)).collect();
        assert_eq!(
            pos(emptiest_corner(diag.iter().copied(), &xs, &ys)),
            pos(SeriesLabelPosition::UpperLeft)
        );
        // Only the centre: no corner is crowded, upper right.
        let centre = [(5.0, -5.0)];
        assert_eq!(
            pos(emptiest_corner(centre.iter().copied(), &xs, &ys)),
            pos(SeriesLabelPosition::UpperRight)
        );
    }

    /// The ordered ramp starts and ends at its anchors and gives 13 curves 13 colours.
    #[test]
    fn ordered_colors_are_distinct_and_span_the_ramp() {
        let c: Vec<RGBColor> = (0..13).map(|i| ordered_color(i, 13)).collect();
        assert_eq!(c[0], RGBColor(68, 1, 84));
        assert_eq!(c[12], RGBColor(190, 215, 40));
        for i in 0..13 {
            for j in 0..i {
                assert_ne!(c[i], c[j], "{i} and {j}");
            }
        }
        assert_eq!(ordered_color(0, 1), RGBColor(68, 1, 84));
    }

    /// Fig. 2 draws only runs with a centre line, and the lowest seed of those with the most:
    /// a seed whose lines were not kept (taken over from an old aggregate) gives way to one
    /// whose whole series is drawable.
    #[test]
    fn fig2_draws_the_seed_with_the_most_lines() {
        let mut c = roots(&[6.0; 4]);
        let mut second = roots(&[7.0; 4]);
        for g in second.growth.iter_mut() {
            g.seed = 2;
        }
        c.growth.extend(second.growth);
        assert_eq!(side_by_side_layout(&c, 1.54).unwrap().seed, 1);
        c.growth[1].line.clear();
        let f = side_by_side_layout(&c, 1.54).unwrap();
        assert_eq!((f.seed, f.runs.len()), (2, 4));
        for g in c.growth.iter_mut().filter(|g| g.seed == 2).take(2) {
            g.line.clear();
        }
        let f = side_by_side_layout(&c, 1.54).unwrap();
        assert_eq!((f.seed, f.runs.len()), (1, 3));
        assert!(f.runs.iter().all(|g| !g.line.is_empty()));
        // The grid's panels say when lines are missing.
        assert_eq!(
            seed_title(&c, 1.54, "dense", 1, 3),
            "seed 1: 3 of 4 lines kept"
        );
        assert_eq!(seed_title(&c, 1.54, "dense", 1, 4), "seed 1");
    }

    /// Without any centre line at a β there is no Fig. 2 there (an empty frame titled "seed 0"
    /// was drawn before), and the other figures are still written.
    #[test]
    fn no_fig2_without_lines() {
        let dir = std::env::temp_dir().join(format!("rootdem-fig2-lines-{}", std::process::id()));
        let mut c = roots(&[6.0; 3]);
        let names = |c: &Collected| {
            let files = write_figures(&dir, c, &crate::aggregate::summarize(c)).unwrap();
            files.iter().filter(|f| f.contains("fig2_")).count()
        };
        assert_eq!(names(&c), 3);
        for g in c.growth.iter_mut() {
            g.line.clear();
        }
        assert_eq!(names(&c), 0);
        assert!(side_by_side_layout(&c, 1.54).is_none());
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The S figures' titles promise bars only where a cell has its interval: one seed has none.
    #[test]
    fn titles_say_when_there_are_no_bars() {
        let mut c = roots(&[6.0; 3]);
        c.kbs = c.growth.iter().map(|g| g.kb_n_m).collect();
        let s = crate::aggregate::summarize(&c);
        let mut k = s.curves.iter().find(|k| !k.x.is_empty()).unwrap().clone();
        assert!(k.s_lo.iter().all(|v| v.is_nan()));
        let none = format!("no bars: < {MIN_RUNS_FOR_INTERVAL} seeds per cell");
        assert_eq!(bars_note(&[&k]), none);
        k.s_lo[0] = 0.5 * k.s[0];
        assert_eq!(bars_note(&[&k]), "bars: 95 % seed bootstrap");
    }

    /// Every K_b is in the key, each key line at most [`SBS_KEY_PER_LINE`] of them.
    #[test]
    fn fig2_key_lists_every_kb() {
        let c = roots(&[6.0; 12]);
        let f = side_by_side_layout(&c, 1.54).unwrap();
        let key = f.key_lines();
        assert_eq!(key.len(), 12usize.div_ceil(SBS_KEY_PER_LINE));
        for (i, g) in f.runs.iter().enumerate() {
            let item = format!("{} = {}", i + 1, fmt_g(g.kb_n_m));
            assert_eq!(
                key.iter().filter(|l| l.contains(&item)).count(),
                1,
                "{item}"
            );
        }
    }
}
