//! The buried start (issue 10 item 2): the root's fixed element placed `start_depth_m` below
//! the free surface in a packing, the grains it would sit inside removed, the overburden and
//! every remaining contact history kept; 0 is the paper's surface start; bad depths refused.

mod common;

use rootdem::root::RootConfig;
use rootdem::scenes::grow::{DEFAULT_START_DEPTH_D, GrowConfig, Growth};
use rootdem::scenes::soil_setup::PreparedSoil;

const R: f64 = 1.0e-3;
const COLS: usize = 9;
const ROWS: usize = 14;

/// Lattice spacing: neighbours overlap by 1 µm, so they touch and keep their histories.
const SPACING: f64 = 2.0 * R - 1e-6;

/// A square lattice of touching grains of radius R, columns centred on x = 0,
/// bottom row on y = R, no walls, no gravity; every touching pair carries a tangential
/// history equal to a function of its two positions, so it can be recognised after renumbering.
fn lattice() -> PreparedSoil {
    let mut pos = Vec::new();
    for row in 0..ROWS {
        for col in 0..COLS {
            pos.push([(col as f64 - 4.0) * SPACING, R + row as f64 * SPACING]);
        }
    }
    let mut s = common::resting_soil(pos, R, None);
    for k in 0..s.neighbors.len() {
        let (i, j) = (
            s.neighbors.first[k] as usize,
            s.neighbors.second[k] as usize,
        );
        s.neighbors.shear[k] = history(s.grains.pos[i], s.grains.pos[j]);
    }
    PreparedSoil {
        soil: s,
        surface_y_m: R + SPACING * (ROWS - 1) as f64 + R,
        floor_y_m: 0.0,
        d_max_m: 2.0 * R,
        mean_diameter_m: 2.0 * R,
    }
}

fn history(a: [f64; 2], b: [f64; 2]) -> f64 {
    1e-9 * (1.0 + a[0] + 3.0 * a[1] + 7.0 * b[0] + 11.0 * b[1])
}

fn config(start_depth_m: Option<f64>) -> GrowConfig {
    GrowConfig {
        root: RootConfig {
            radius_m: 0.5e-3,
            beta: 2.5, // gap 0.4 mm: inner radius 0.8 mm
            ..Default::default()
        },
        start_depth_m,
        start_x_m: Some(0.3e-3),
        ..Default::default()
    }
}

/// Shortest distance from p to the segment a-b, by sampling the segment finely (m).
fn distance_sampled(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (0..=20_000)
        .map(|k| {
            let t = k as f64 / 20_000.0;
            let q = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            (p[0] - q[0]).hypot(p[1] - q[1])
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_buried_start_removes_only_the_grains_inside_the_fixed_element() {
    let before = lattice();
    let surface = before.surface_y_m;
    let g = Growth::from_prepared(lattice(), config(None)).unwrap();
    // The default depth is DEFAULT_START_DEPTH_D ⟨d⟩; the fixed element ends there, pointing down.
    let y0 = surface - DEFAULT_START_DEPTH_D * 2.0 * R;
    let tip = g.root.tip();
    assert!(
        (tip[0] - 0.3e-3).abs() < 1e-15 && (tip[1] - y0).abs() < 1e-12,
        "{tip:?}"
    );
    let (a, b) = ([0.3e-3, y0], [0.3e-3, y0 + g.root.cfg.element_length_m]);
    assert!((g.root.base(0)[1] - b[1]).abs() < 1e-12);
    // Expected survivors: grains whose inner disk (0.8 mm) stays clear of the 0.5 mm capsule.
    let kept: Vec<[f64; 2]> = before
        .soil
        .grains
        .pos
        .iter()
        .copied()
        .filter(|&p| distance_sampled(p, a, b) >= 0.5e-3 + 0.8e-3 - 1e-9)
        .collect();
    assert!(
        kept.len() < before.soil.grains.len(),
        "something is removed"
    );
    assert_eq!(g.soil.grains.pos, kept, "survivors in their order, unmoved");
    // The overburden: every grain above the fixed element is still there.
    let above = |p: &&[f64; 2]| p[1] > b[1] + 1.3e-3;
    assert_eq!(
        g.soil.grains.pos.iter().filter(above).count(),
        before.soil.grains.pos.iter().filter(above).count()
    );
    assert!(g.soil.grains.pos.iter().filter(above).count() >= 2 * COLS);
    // No grain overlaps the root at the start.
    assert!(
        g.root.last_max_overlap <= 0.0,
        "{}",
        g.root.last_max_overlap
    );
    // Every pair of survivors keeps its tangential history (recognised by position).
    let nb = &g.soil.neighbors;
    let mut kept_pairs = 0;
    for k in 0..nb.len() {
        let (i, j) = (nb.first[k] as usize, nb.second[k] as usize);
        let (pi, pj) = (g.soil.grains.pos[i], g.soil.grains.pos[j]);
        if (pi[0] - pj[0]).hypot(pi[1] - pj[1]) < 2.0 * R {
            assert_eq!(nb.shear[k], history(pi, pj), "pair {i}-{j}");
            kept_pairs += 1;
        }
    }
    let touching_before = before.soil.neighbors.len();
    assert!(kept_pairs > 0 && kept_pairs < touching_before);
}

#[test]
fn start_depth_zero_is_the_paper_surface_start_and_removes_nothing() {
    let before = lattice();
    let g = Growth::from_prepared(lattice(), config(Some(0.0))).unwrap();
    assert_eq!(g.soil.grains.pos, before.soil.grains.pos);
    // Just above the top row: the first contact of a capsule coming down at x = 0.3 mm with the
    // inner disk of the grain at x = 0, plus 0.05 R_r clearance.
    let top = before.surface_y_m - R;
    let reach: f64 = 0.5e-3 + 0.8e-3;
    let y = top + (reach * reach - 0.3e-3f64.powi(2)).sqrt() + 0.05 * 0.5e-3;
    assert!(
        (g.root.tip()[1] - y).abs() < 1e-12,
        "{} vs {y}",
        g.root.tip()[1]
    );
    assert!(g.lid_y_m.is_none(), "no lid by default");
}

#[test]
fn a_start_depth_outside_the_soil_is_refused_naming_the_field() {
    for depth in [-1e-3, 30e-3, 1.0, f64::NAN] {
        let e = Growth::from_prepared(lattice(), config(Some(depth)))
            .err()
            .unwrap_or_else(|| panic!("start_depth_m = {depth} accepted"))
            .to_string();
        assert!(
            e.contains("start_depth_m") && e.contains("must be in [0"),
            "{e}"
        );
        assert!(!e.contains('\n'), "one line: {e}");
    }
}
