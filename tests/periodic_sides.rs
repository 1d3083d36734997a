#![allow(clippy::needless_range_loop)]
//! Periodic side boundaries (issue 10, item 1) against independent expectations: translation
//! invariance across the seam, the non-periodic engine as the reference for a configuration the
//! seam cuts, an analytic tangential history carried across the seam, a root growing across it,
//! the bulk Φ of a walled box twice as wide, exact reload, and refused narrow boxes.

mod common;

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::{Rng, SeedableRng};
use rootdem::Error;
use rootdem::engine::neighbors::brute_force_contacts_in;
use rootdem::engine::timestep::choose_dt;
use rootdem::engine::{ContactLaw, Grains, Material, PeriodicX, Soil, Vec2, Walls};
use rootdem::root::RootConfig;
use rootdem::root::rod::Rod;
use rootdem::scenes::deposit::{Deposit, DepositConfig, Sides};
use rootdem::scenes::grow::{GrowConfig, Growth};
use rootdem::scenes::soil_setup::PreparedSoil;
use rootdem::storage::soil_file::{open_checked, read_soil, write_header, write_soil};

fn uni(rng: &mut Xoshiro256PlusPlus) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A square lattice (pitch 3.4 mm) of grains of radius 1.705 ± 0.0025 mm jittered by ± 5 µm, so
/// neighbours overlap by up to ~20 µm, with random velocities and spins: normal, tangential and
/// damping terms are all active, gently.
fn lattice(seed: u64, x0: f64, x1: f64, rows: usize) -> (Vec<Vec2>, Vec<f64>, Vec<Vec2>, Vec<f64>) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let pitch = 3.4e-3;
    let cols = ((x1 - x0) / pitch).round() as usize;
    let (mut pos, mut rad, mut vel, mut om) = (vec![], vec![], vec![], vec![]);
    for r in 0..rows {
        for c in 0..cols {
            pos.push([
                x0 + (c as f64 + 0.5) * pitch + 1e-5 * (uni(&mut rng) - 0.5),
                (r as f64 + 0.5) * pitch + 1e-5 * (uni(&mut rng) - 0.5),
            ]);
            rad.push(1.705e-3 + 5e-6 * (uni(&mut rng) - 0.5));
            vel.push([0.2 * (uni(&mut rng) - 0.5), 0.2 * (uni(&mut rng) - 0.5)]);
            om.push(50.0 * (uni(&mut rng) - 0.5));
        }
    }
    (pos, rad, vel, om)
}

fn soil_of(
    (pos, rad, vel, om): (Vec<Vec2>, Vec<f64>, Vec<Vec2>, Vec<f64>),
    period: Option<PeriodicX>,
) -> Soil {
    let m = Material::default();
    // Gap 0.99 mm: inner radii ≈ 1.21 mm, so a rod (R_r = 0.5 mm) midway between two columns
    // (1.7 mm from each) touches both by ~10 µm.
    let g = Grains::new(pos, rad, vel, om, 0.99e-3, &m).unwrap();
    let walls = Walls {
        left_x_m: None,
        right_x_m: None,
        bottom_y_m: Some(0.0),
        top_y_m: None,
    };
    let mut s = Soil::new(
        g,
        m,
        ContactLaw::default(),
        Some(walls),
        Some([0.0, -9.81]),
        0.3e-3,
    );
    s.set_period(period);
    s.dt = choose_dt(&s.modes(), None, 0.1).unwrap();
    s.prime();
    s
}

/// The same configuration translated by `dx` along x (positions wrapped into [0, W)).
fn shifted(
    c: &(Vec<Vec2>, Vec<f64>, Vec<Vec2>, Vec<f64>),
    dx: f64,
    p: PeriodicX,
) -> (Vec<Vec2>, Vec<f64>, Vec<Vec2>, Vec<f64>) {
    let pos = c.0.iter().map(|q| [p.wrap(q[0] + dx), q[1]]).collect();
    (pos, c.1.clone(), c.2.clone(), c.3.clone())
}

fn rod_at(x: f64, s: &Soil) -> Rod {
    let law = ContactLaw::default().coefficients();
    Rod::new(
        [x, 12.0e-3],
        30.0e-3,
        0.5e-3,
        0.05,
        law,
        s.neighbors.skin_m,
        s.period(),
    )
}

/// Steps grains and a kinematic rod together (the penetration scene's order).
fn step(s: &mut Soil, rod: &mut Rod) {
    s.kick_drift();
    rod.drift(s.dt);
    s.compute_forces();
    rod.compute_forces(&mut s.grains, s.dt, Some(s.neighbors.view()));
    s.kick();
}

fn max_force(s: &Soil) -> f64 {
    s.grains
        .force
        .iter()
        .map(|f| f[0].hypot(f[1]))
        .fold(0.0, f64::max)
}

/// Per-grain forces and torques agree to `tol` of the largest force (torques over a 2 mm arm).
fn assert_same_forces(a: &Soil, b: &Soil, tol: f64, what: &str) {
    let scale = max_force(a);
    assert!(scale > 0.0);
    for i in 0..a.grains.len() {
        for k in 0..2 {
            let d = (a.grains.force[i][k] - b.grains.force[i][k]).abs();
            assert!(
                d <= tol * scale,
                "{what}: grain {i} force {:?} vs {:?}",
                a.grains.force[i],
                b.grains.force[i]
            );
        }
        let d = (a.grains.torque[i] - b.grains.torque[i]).abs();
        assert!(d <= tol * scale * 2e-3, "{what}: grain {i} torque");
    }
}

/// Translating a periodic configuration by any Δx (so that the seam moves through it) leaves
/// every force unchanged to round-off, step after step; a kinematic rod (an unwrapped capsule,
/// here pushed into the packing right at the seam, shifted without wrapping) included. The cell
/// search finds exactly the brute-force minimum-image contacts.
#[test]
fn shifted_configuration_gives_the_same_forces() {
    let w = 20.0 * 3.4e-3;
    let p = PeriodicX { width_m: w };
    let base = lattice(11, 0.0, w, 6);
    let mut a = soil_of(base.clone(), Some(p));
    // The rod on the seam: between the last column (W − 1.7 mm) and the first (1.7 mm).
    let mut rod_a = rod_at(w - 5e-6, &a);
    let mut crossing = 0;
    for k in 0..a.neighbors.len() {
        let (i, j) = (
            a.neighbors.first[k] as usize,
            a.neighbors.second[k] as usize,
        );
        if (a.grains.pos[i][0] - a.grains.pos[j][0]).abs() > 0.5 * w {
            crossing += 1;
        }
    }
    assert!(crossing >= 5, "the seam must cut pairs ({crossing})");
    for &dx in &[0.13 * w, 0.5 * w, 0.91 * w, 2.37 * w] {
        let mut a2 = a.clone();
        let mut rod_a2 = rod_a.clone();
        let mut b = soil_of(shifted(&base, dx, p), Some(p));
        let mut rod_b = rod_at(w - 5e-6 + dx, &b);
        assert_same_forces(&a2, &b, 1e-9, "primed");
        for n in 0..400 {
            step(&mut a2, &mut rod_a2);
            step(&mut b, &mut rod_b);
            if n % 100 == 99 {
                assert_same_forces(&a2, &b, 1e-8, &format!("dx = {dx}, step {n}"));
                let f = rod_a2.force;
                assert!((rod_b.force[0] - f[0]).abs() <= 1e-8 * max_force(&a2));
                assert!((rod_b.force[1] - f[1]).abs() <= 1e-8 * max_force(&a2));
            }
        }
        assert!(rod_a2.contacts.seg.len() > 2, "the rod must touch grains");
        assert!(b.grains.pos.iter().all(|q| (0.0..w).contains(&q[0])));
        let mut found: Vec<(u32, u32)> = Vec::new();
        for k in 0..b.neighbors.len() {
            let (i, j) = (b.neighbors.first[k], b.neighbors.second[k]);
            let [pi, pj] = [b.grains.pos[i as usize], b.grains.pos[j as usize]];
            let ddx = p.nearest(pj[0] - pi[0]);
            let r = b.grains.radius[i as usize] + b.grains.radius[j as usize];
            if ddx * ddx + (pj[1] - pi[1]).powi(2) < r * r {
                found.push((i, j));
            }
        }
        assert_eq!(
            found,
            brute_force_contacts_in(&b.grains.pos, &b.grains.radius, Some(p))
        );
    }
    step(&mut a, &mut rod_a);
}

/// A packing with an empty gap wider than the interaction range at x = 0 is the same physics
/// without a period (no pair or capsule reaches across the gap): the walled-free, non-periodic
/// engine is then an independent reference for the periodic one with the seam moved into the
/// packing.
#[test]
fn seam_through_the_packing_matches_the_non_periodic_engine() {
    let w = 22.0 * 3.4e-3;
    let p = PeriodicX { width_m: w };
    // Grains over [3.4 mm, W − 3.4 mm): a 6.8 mm empty band around x = 0 ≡ W.
    let base = lattice(5, 3.4e-3, w - 3.4e-3, 6);
    let mut reference = soil_of(base.clone(), None);
    let mut rod_r = rod_at(0.5 * w, &reference);
    for &dx in &[0.5 * w, 0.77 * w] {
        let mut r = reference.clone();
        let mut rr = rod_r.clone();
        let mut b = soil_of(shifted(&base, dx, p), Some(p));
        let mut rod_b = rod_at(0.5 * w + dx, &b);
        for _ in 0..300 {
            step(&mut r, &mut rr);
            step(&mut b, &mut rod_b);
        }
        assert_same_forces(&r, &b, 1e-8, &format!("dx = {dx}"));
        assert!((rod_b.force[1] - rr.force[1]).abs() <= 1e-8 * max_force(&r));
        for i in 0..r.grains.len() {
            let moved = p.nearest_any(b.grains.pos[i][0] - dx - r.grains.pos[i][0]);
            assert!(moved.abs() < 1e-12, "grain {i} position");
        }
    }
    step(&mut reference, &mut rod_r);
}

/// Two kinematic grains (infinite mass and inertia: velocities fixed) in contact along a
/// diagonal, carried across the seam at 0.5 m/s while grain 0 spins at ω: the contact never
/// opens, and its tangential displacement is s_n = n v_t dt with v_t = −ω R_0 (no slip at μ = 10),
/// the same as far from the seam.
#[test]
fn grain_crossing_the_seam_keeps_its_contact_and_history() {
    let w = 16e-3;
    let p = PeriodicX { width_m: w };
    let (r, overlap) = (1.5e-3, 2e-5);
    let d = 2.0 * r - overlap;
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let omega = 10.0;
    let pos = vec![[w - 1.0e-3, 5e-3], [w - 1.0e-3 + d * c, 5e-3 + d * c]];
    let m = Material::default();
    let mut g = Grains::new(
        pos,
        vec![r; 2],
        vec![[0.5, 0.0]; 2],
        vec![omega, 0.0],
        0.0,
        &m,
    )
    .unwrap();
    g.inv_mass = vec![0.0; 2];
    g.inv_inertia = vec![0.0; 2];
    let law = ContactLaw {
        friction: 10.0,
        ..Default::default()
    };
    let mut s = Soil::new(g, m, law, None, None, 0.3e-3);
    s.set_period(Some(p));
    s.dt = choose_dt(&s.modes(), None, 0.1).unwrap();
    s.prime();
    let vt = -omega * r;
    let steps = (4e-3 / 0.5 / s.dt) as usize;
    let mut wrapped = [false; 2];
    for n in 1..=steps {
        s.step();
        assert_eq!(s.contact_count(), 1, "step {n}");
        let expect = n as f64 * vt * s.dt;
        let got = s.neighbors.shear[0];
        assert!(
            (got - expect).abs() <= 1e-9 * expect.abs(),
            "step {n}: {got} vs {expect}"
        );
        for i in 0..2 {
            wrapped[i] |= s.grains.pos[i][0] < 0.5 * w;
        }
    }
    assert!(wrapped[0] && wrapped[1], "both grains must cross the seam");
    assert!(
        s.neighbors.builds > 5,
        "the list must be rebuilt during the crossing"
    );
}

fn small_packing(seed: u64, grains: usize, sides: Sides, width: Option<f64>) -> Deposit {
    let cfg = DepositConfig {
        grains,
        seed,
        sides,
        box_width_m: width,
        ..Default::default()
    };
    let mut d = Deposit::new(cfg).unwrap();
    d.run(|_| {}).unwrap();
    d
}

fn prepared(d: &Deposit, dx: f64) -> PreparedSoil {
    let mut soil = d.soil.clone();
    let p = soil.period().unwrap();
    for q in &mut soil.grains.pos {
        q[0] += dx;
    }
    soil.set_period(Some(p));
    let st = d.stats();
    PreparedSoil {
        soil,
        surface_y_m: st.surface_y_m,
        floor_y_m: 0.0,
        d_max_m: d.config.d_max_m,
        mean_diameter_m: st.mean_diameter_m,
    }
}

/// A sparse staggered lattice of free grains (radius 1.5 mm, pitch 5 mm: 2 mm gaps, so the soil
/// itself is not chaotic), no gravity, under a root whose fixed element ends at x = W − 0.1 mm.
/// The first grain below, fixed like the rest of its row, sits at W − 1.2 mm: the root slides
/// round it to the right, across the seam.
/// Everything is translated by `shift` (positions wrapped); `periodic` false drops the period.
fn sparse_scene(shift: f64, periodic: bool) -> (Growth, f64) {
    let (w, pitch, r) = (40e-3, 5e-3, 1.5e-3);
    let p = PeriodicX { width_m: w };
    let mut pos = Vec::new();
    for row in 0..6 {
        for c in 0..8 {
            let x = w - 1.2e-3 + c as f64 * pitch + if row % 2 == 1 { 0.5 * pitch } else { 0.0 };
            pos.push([p.wrap(x + shift), -3.5e-3 - row as f64 * pitch]);
        }
    }
    let n = pos.len();
    let m = Material::default();
    let mut g = Grains::new(pos, vec![r; n], vec![[0.0; 2]; n], vec![0.0; n], 0.0, &m).unwrap();
    // The first row is fixed: obstacles the root must slide round.
    for i in 0..8 {
        g.inv_mass[i] = 0.0;
        g.inv_inertia[i] = 0.0;
    }
    let mut soil = Soil::new(g, m, ContactLaw::default(), None, None, 0.3e-3);
    soil.set_period(periodic.then_some(p));
    let prep = PreparedSoil {
        soil,
        surface_y_m: 0.0,
        floor_y_m: -1.0,
        d_max_m: 2.0 * r,
        mean_diameter_m: 2.0 * r,
    };
    let cfg = GrowConfig {
        root: RootConfig {
            kb_n_m: 1e-5,
            growth_rate_m_s: 0.05,
            ..Default::default()
        },
        target_depth_m: Some(1.0),
        max_length_m: Some(0.02),
        start_x_m: Some(w - 0.1e-3 + shift),
        start_y_m: Some(0.0),
        // The scene was written with the root-only lid at the surface (then the default): it
        // keeps the soft root in the lattice instead of letting it curl back out.
        surface_lid: true,
        ..Default::default()
    };
    let mut g = Growth::from_prepared(prep, cfg).unwrap();
    while !g.advance(10_000).unwrap() {}
    (g, w)
}

/// A root growing across the seam: its unwrapped centre line crosses x = W, and it equals, to
/// round-off, the same scene translated by W/2 and run without any period (the seam then lies
/// where nothing reaches across it: the non-periodic engine is the reference), and the scene
/// translated by 0.37 W with the period.
#[test]
fn root_grows_across_the_seam() {
    let (a, w) = sparse_scene(0.0, true);
    let (b, _) = sparse_scene(-0.5 * w, false);
    let (c, _) = sparse_scene(0.37 * w, true);
    assert_eq!(a.stop_reason, "max_length");
    assert_eq!(a.root.len(), b.root.len());
    assert_eq!(a.root.len(), c.root.len());
    let (mut left, mut right) = (false, false);
    for k in 0..a.root.len() {
        let ca = a.root.center[k];
        for (other, dx) in [(&b, -0.5 * w), (&c, 0.37 * w)] {
            let co = other.root.center[k];
            assert!(
                (co[0] - dx - ca[0]).abs() < 1e-9 && (co[1] - ca[1]).abs() < 1e-9,
                "element {k}: {ca:?} vs {co:?} shifted by {dx}"
            );
        }
        left |= ca[0] < w;
        right |= ca[0] > w + 1e-4;
    }
    let xs: Vec<f64> = a.root.center.iter().map(|c| c[0] - w).collect();
    assert!(
        left && right,
        "the centre line must cross the seam, unwrapped: x − W = {xs:?}"
    );
    assert!(a.soil.grains.pos.iter().all(|q| (0.0..w).contains(&q[0])));
}

/// Φ in the bulk of periodic packings equals Φ in the bulk (2 d_max from the walls) of walled
/// boxes twice as wide holding twice the grains, within the seeds' spread: the seam leaves no
/// trace in the packing.
#[test]
fn periodic_bulk_packing_fraction_matches_a_walled_box_twice_as_wide() {
    let n = 200;
    let w = DepositConfig {
        grains: n,
        ..Default::default()
    }
    .width();
    let (mut per, mut wal) = (vec![], vec![]);
    for seed in 1..=3 {
        per.push(
            small_packing(seed, n, Sides::Periodic, None)
                .stats()
                .packing_fraction,
        );
        wal.push(
            small_packing(seed, 2 * n, Sides::Walls, Some(2.0 * w))
                .stats()
                .packing_fraction,
        );
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let var = |v: &[f64]| {
        let m = mean(v);
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64
    };
    let (mp, mw) = (mean(&per), mean(&wal));
    // Two-sample difference against 3 standard errors of the difference (floor 0.002: seeds
    // can agree by chance).
    let se = (var(&per) / 3.0 + var(&wal) / 3.0).sqrt().max(0.002);
    assert!(
        (mp - mw).abs() < 3.0 * se,
        "periodic {per:?} vs walled {wal:?}"
    );
    assert!(per.iter().all(|&f| f > 0.80 && f < 0.87), "{per:?}");
}

/// A periodic soil written and read back continues bitwise (period, wrapped positions and
/// histories restored); a walled one too.
#[test]
fn periodic_and_walled_soils_reload_and_continue_bitwise() {
    for sides in [Sides::Periodic, Sides::Walls] {
        let mut d = small_packing(9, 80, sides, None);
        for v in d.soil.grains.vel.iter_mut() {
            v[0] += 0.05;
        }
        for _ in 0..2000 {
            d.soil.step();
        }
        let path = std::env::temp_dir().join(format!(
            "rootdem-periodic-{}-{sides:?}.h5",
            std::process::id()
        ));
        rootdem::storage::atomic::write_hdf5_atomically(&path, |f| {
            write_header(f, "state")?;
            write_soil(f, &d.soil)
        })
        .unwrap();
        let file = open_checked(&path, &["state"]).unwrap();
        let mut loaded = read_soil(&file, &path).unwrap();
        assert_eq!(loaded.period(), d.soil.period());
        assert_eq!(loaded.period().is_some(), sides == Sides::Periodic);
        for _ in 0..3000 {
            d.soil.step();
            loaded.step();
        }
        let bits = |s: &Soil| -> Vec<u64> {
            s.grains
                .pos
                .iter()
                .chain(&s.grains.vel)
                .flat_map(|q| [q[0].to_bits(), q[1].to_bits()])
                .collect()
        };
        assert_eq!(bits(&loaded), bits(&d.soil), "{sides:?}");
        std::fs::remove_file(&path).unwrap();
    }
}

/// Too narrow a periodic box is refused before any work, naming the field: the deposit's
/// box_width_m (under 3 neighbour cells) and, for a root scene, the root's radius (W must exceed
/// 2 d_max + 2 R_r).
#[test]
fn narrow_periodic_boxes_are_refused() {
    let cfg = DepositConfig {
        grains: 10,
        box_width_m: Some(10e-3),
        ..Default::default()
    };
    match Deposit::new(cfg.clone()) {
        Err(Error::Input { field, .. }) => assert_eq!(field, "box_width_m"),
        other => panic!("expected an input error, got {:?}", other.err()),
    }
    // The same width with walls is allowed.
    Deposit::new(DepositConfig {
        sides: Sides::Walls,
        ..cfg
    })
    .unwrap();
    // A 13 mm period (3 cells of d_max + skin = 12.8 mm) and a root of radius 2.8 mm:
    // 2 d_max + 2 R_r = 13.6 mm > W.
    let d = small_packing(1, 20, Sides::Periodic, Some(13e-3));
    let p = prepared(&d, 0.0);
    let gc = GrowConfig {
        root: RootConfig {
            radius_m: 2.8e-3,
            beta: 20.0,
            ..Default::default()
        },
        ..Default::default()
    };
    match Growth::from_prepared(p, gc) {
        Err(Error::Input { field, .. }) => assert_eq!(field, "root.radius_m"),
        other => panic!(
            "expected an input error, got {:?}",
            other.err().map(|e| e.to_string())
        ),
    }
}

/// The CLI refuses the narrow periodic deposit with one line naming the field, exit code 2.
#[test]
fn cli_refuses_a_narrow_periodic_deposit() {
    let dir = common::tmpdir("cli");
    let cfg = dir.join("d.toml");
    std::fs::write(
        &cfg,
        "grains = 10\nbox_width_m = 0.01\nsides = \"periodic\"\n",
    )
    .unwrap();
    let out = rootdem::storage::child::SafeCommand::new(env!("CARGO_BIN_EXE_rootdem"))
        .args(["deposit", "--config"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("p.h5"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("box_width_m"), "{err}");
    assert!(!dir.join("p.h5").exists());
}
