#![allow(clippy::needless_range_loop)]
//! The root model against independently derived values (issue 3, item 7).

use rootdem::engine::{ContactLaw, Grains, Material, Soil};
use rootdem::root::RootConfig;
use rootdem::root::params::InertiaScaling;
use rootdem::scenes::grow::{GrowConfig, Growth};
use rootdem::scenes::penetrate::{PenetrateConfig, Penetration};
use rootdem::scenes::soil_setup::PreparedSoil;
use std::f64::consts::PI;

/// A soil of listed grains (outer radius r, inner radius r_in), no walls, no gravity.
fn soil(pos: Vec<[f64; 2]>, r: f64, r_in: f64) -> Soil {
    let n = pos.len();
    let g = Grains::with_inner(
        pos,
        vec![r; n],
        vec![r_in; n],
        vec![[0.0; 2]; n],
        vec![0.0; n],
        &Material::default(),
    )
    .unwrap();
    let mut s = Soil::new(
        g,
        Material::default(),
        ContactLaw::default(),
        None,
        None,
        0.2 * r,
    );
    s.prime();
    s
}

fn prepared(s: Soil, surface: f64, floor: f64) -> PreparedSoil {
    let d_max = 2.0 * s.grains.max_radius();
    PreparedSoil {
        soil: s,
        surface_y_m: surface,
        floor_y_m: floor,
        d_max_m: d_max,
        mean_diameter_m: d_max,
    }
}

/// A grain far away, so a scene has a soil but nothing touches the root.
fn empty_space() -> PreparedSoil {
    prepared(soil(vec![[1.0, 1.0]], 1.0e-3, 0.7e-3), 0.0, -1.0)
}

fn root_cfg(kb: f64) -> RootConfig {
    RootConfig {
        kb_n_m: kb,
        growth_rate_m_s: 0.05,
        beta: 1.0,
        ..Default::default()
    }
}

fn grow_cfg(root: RootConfig, length: f64) -> GrowConfig {
    GrowConfig {
        root,
        target_depth_m: Some(10.0),
        max_length_m: Some(length),
        start_x_m: Some(0.0),
        ..Default::default()
    }
}

#[test]
fn root_in_empty_space_stays_straight_and_grows_at_vg() {
    let cfg = root_cfg(1e-5);
    let mut g = Growth::from_prepared(empty_space(), grow_cfg(cfg.clone(), 5.5e-3)).unwrap();
    while !g.advance(10_000).unwrap() {}
    // Length is kinematic: v_g t exactly (up to the sum of v_g dt roundings).
    let expect = cfg.growth_rate_m_s * g.soil.time;
    assert!(
        (g.root.grown_length() - expect).abs() < 1e-9 * expect,
        "{} vs {expect}",
        g.root.grown_length()
    );
    // ℓ_r = 1 mm elements: 5 full and one growing.
    assert_eq!(g.root.len(), 1 + 6);
    for k in 0..g.root.len() {
        assert!(
            (g.root.angle[k] + PI / 2.0).abs() < 1e-12,
            "element {k} angle {}",
            g.root.angle[k]
        );
    }
    let x0 = g.root.base(0)[0];
    assert!((g.root.tip()[0] - x0).abs() < 1e-12);
    // Matured joints have f_s K_b and α0 = π; the growing joint keeps K_b.
    let n = g.root.len();
    for k in 0..n - 2 {
        assert_eq!(g.root.joint_kb[k], cfg.stiffening_factor * cfg.kb_n_m);
        assert!((g.root.joint_alpha0[k] - PI).abs() < 1e-12);
    }
    assert_eq!(g.root.joint_kb[n - 2], cfg.kb_n_m);
}

/// A chain clamped at its base with rotational springs K_j at each joint, under a small transverse
/// tip force F: joint j at arc distance L_j from the tip carries M_j = F L_j and turns by
/// θ_j = M_j / K_j, so the tip deflects by δ = Σ_j θ_j L_j = F Σ_j L_j² / K_j (small angles;
/// the joints' normal springs add F/k_j per joint along the load, negligible here).
#[test]
fn cantilever_chain_deflects_as_discrete_beam_theory() {
    let kb = 1e-4;
    let mut cfg = root_cfg(kb);
    cfg.stiffening_factor = 1.0;
    cfg.inertia_scaling = InertiaScaling::Factor(1.0);
    let mut g = Growth::from_prepared(empty_space(), grow_cfg(cfg, 6.0e-3)).unwrap();
    while !g.advance(10_000).unwrap() {}
    // Stop growth: from here the chain is a fixed set of rigid elements.
    g.root.cfg.growth_rate_m_s = 0.0;
    let f = 1e-5; // N, along +x
    let n = g.root.len();
    // Arc distance from joint j (end of element j) to the tip.
    let lengths = g.root.length.clone();
    let l_to_tip = |j: usize| -> f64 { lengths[j + 1..].iter().sum() };
    let expect: f64 = (0..n - 1)
        .map(|j| f * l_to_tip(j).powi(2) / g.root.joint_kb[j])
        .sum();
    assert!(
        expect / l_to_tip(0) < 0.01,
        "load too large for small-angle theory"
    );
    let x0 = g.root.tip()[0];
    // Ramp the load up slowly (quasi-static), hold it, and average the tip position over the hold:
    // the lightly damped chain oscillates about its static equilibrium.
    let ramp = 150_000;
    for k in 0..ramp {
        g.root.tip_load = [f * k as f64 / ramp as f64, 0.0];
        g.step();
    }
    g.root.tip_load = [f, 0.0];
    let hold = 150_000;
    let mut mean = 0.0;
    for _ in 0..hold {
        g.step();
        mean += (g.root.tip()[0] - x0) / hold as f64;
    }
    assert!(
        (mean - expect).abs() < 0.02 * expect,
        "tip deflection {mean} vs beam theory {expect}"
    );
}

/// A root bent by a lateral tip load while it grows freezes its shape: after the load is removed
/// the matured joints stay at their memorised α0 (under no load a joint rests at α0) and the root
/// keeps its bend.
#[test]
fn stiffened_joints_keep_their_frozen_rest_angle() {
    let mut cfg = root_cfg(1e-6);
    cfg.inertia_scaling = InertiaScaling::Factor(1.0);
    let mut g = Growth::from_prepared(empty_space(), grow_cfg(cfg, 6.0e-3)).unwrap();
    g.root.tip_load = [2e-5, 0.0];
    while !g.advance(10_000).unwrap() {}
    g.root.cfg.growth_rate_m_s = 0.0;
    g.root.tip_load = [0.0, 0.0];
    for _ in 0..100_000 {
        g.step();
    }
    // Time-average each matured joint's α − α0 over a long hold: the lightly damped chain
    // oscillates about its rest state, which must be α0 exactly.
    let n = g.root.len();
    let hold = 200_000;
    let mut mean = vec![0.0; n - 2];
    for _ in 0..hold {
        g.step();
        for j in 0..n - 2 {
            mean[j] += (g.root.joint_alpha(j) - g.root.joint_alpha0[j]) / hold as f64;
        }
    }
    let mut bent = 0.0f64;
    for j in 0..n - 2 {
        let a0 = g.root.joint_alpha0[j];
        bent = bent.max((a0 - PI).abs());
        assert!(mean[j].abs() < 2e-6, "joint {j}: mean α − α0 = {}", mean[j]);
    }
    assert!(
        bent > 0.01,
        "the load did not bend the root (max |α0 − π| = {bent})"
    );
    // The tip stays off the straight line through the base.
    assert!((g.root.tip()[0] - g.root.base(0)[0]).abs() > 1e-4);
}

/// A grain of outer radius 1.5 mm (inner 1.2 mm) in the root's path, its centre `offset` to the
/// side of the root's axis: the root meets it face on (offset < R_r + R' = 1.7 mm).
fn one_grain(fixed: bool, kb: f64, offset: f64, friction: f64, start_above: f64) -> Growth {
    let r = 1.5e-3;
    let r_in = 1.2e-3;
    let mut s = soil(vec![[offset, -4.0e-3]], r, r_in);
    // The deck's law (k_n = 1e5 N/m): at twice it the wedged tip's joint (k_j = 1e5 N/m) opens
    // before the grain-root overlap reaches the monitor's bound.
    s.set_law(ContactLaw::lammps_deck());
    s.prime();
    if fixed {
        s.grains.inv_mass[0] = 0.0;
        s.grains.inv_inertia[0] = 0.0;
    }
    let p = prepared(s, 0.0, -1.0);
    let mut cfg = root_cfg(kb);
    cfg.growth_rate_m_s = 0.005;
    cfg.friction = friction;
    let mut gc = grow_cfg(cfg, 12.0e-3);
    gc.target_depth_m = Some(12.0e-3);
    // Start `start_above` above the height of first contact (1.5 ℓ_r: the tip element is half
    // grown when it meets the grain).
    let contact_y = -4.0e-3 + (1.7e-3f64.powi(2) - offset * offset).sqrt();
    gc.start_y_m = Some(contact_y + start_above);
    let g = Growth::from_prepared(p, gc).unwrap();
    assert_eq!(g.root.tip()[0], 0.0);
    g
}

/// A soft root slides round a fixed grain it meets face on, provided the contact normal lies
/// outside the friction cone: the normal at first contact makes an angle asin(offset/(R_r + R'))
/// with the axis, and a rigid tip inside the cone (angle < atan μ) is wedged by friction (the
/// monitor then stops the run: see `wedged_tip_is_stopped_by_the_monitor`).
#[test]
fn soft_root_slides_round_a_fixed_grain() {
    // Frictionless and nearly head-on (6°), and frictional (μ = 0.4, cone 21.8°) at 30°.
    for (offset, mu) in [(0.18e-3, 0.0), (0.85e-3, 0.4)] {
        slides_round(one_grain(true, 1e-7, offset, mu, 1.5e-3));
    }
}

#[test]
fn wedged_tip_is_stopped_by_the_monitor() {
    // Contact at the birth of an element (no lever arm yet) at 10° < 21.8°: the tip is wedged by
    // friction, and the kinematic growth drives the overlap up until the monitor stops the run.
    let mut g = one_grain(true, 1e-7, 0.3e-3, 0.4, 0.02e-3);
    let err = loop {
        match g.advance(10_000) {
            Ok(true) => panic!("a wedged tip cannot grow past the grain"),
            Ok(false) => {}
            Err(e) => break e,
        }
    };
    let msg = err.to_string();
    assert!(msg.contains("grain-root overlap"), "{msg}");
}

fn slides_round(mut g: Growth) {
    let grain = g.soil.grains.pos[0];
    let mut worst: f64 = 0.0;
    while !g.advance(1000).unwrap() {
        worst = worst.max(g.root.last_max_overlap);
    }
    // It grew its whole length past the fixed grain (which did not move) ...
    assert_eq!(g.soil.grains.pos[0], grain);
    assert_eq!(g.stop_reason, "max_length");
    // ... without ever pressing into it: overlaps stayed a small fraction of R_r ...
    assert!(worst < 0.05 * 0.5e-3, "overlap reached {worst}");
    // ... and it was turned aside: the tip direction left the vertical by more than 20°.
    let turned = (g.root.angle[g.root.len() - 1] + PI / 2.0).abs();
    assert!(
        turned > 20f64.to_radians(),
        "tip turned by {turned} rad only"
    );
}

#[test]
fn stiff_root_pushes_a_free_grain_ahead() {
    let mut g = one_grain(false, 1e-1, 0.3e-3, 0.4, 1.5e-3);
    let y0 = g.soil.grains.pos[0][1];
    while !g.advance(10_000).unwrap() {}
    // The grain is pushed down by about the growth after first contact: the tip starts at
    // y = y0 + R' + R_r (+ clearance), so the grain moves by ≈ L − (start − contact gap) ≈ L − 0.
    let moved = y0 - g.soil.grains.pos[0][1];
    assert!(
        moved > 0.5 * g.root.grown_length(),
        "grain moved {moved}, root grew {}",
        g.root.grown_length()
    );
    // And the root stayed straight (its tip within a small fraction of R_r of the axis).
    assert!(
        (g.root.tip()[0] - g.root.base(0)[0]).abs() < 0.2 * 0.5e-3,
        "tip {:?}",
        g.root.tip()
    );
}

#[test]
fn rod_in_empty_box_feels_no_force() {
    let s = soil(vec![[0.05, 0.001]], 1.0e-3, 0.8e-3);
    let p = prepared(s, 0.05, 0.0);
    let cfg = PenetrateConfig {
        speed_m_s: 0.2,
        ..Default::default()
    };
    let cfg = PenetrateConfig {
        start_x_m: Some(0.02), // far from the lone grain
        ..cfg
    };
    let mut pen = Penetration::from_prepared(p, cfg).unwrap();
    while !pen.advance(10_000).unwrap() {}
    assert!(!pen.record.axial_n.is_empty());
    assert!(pen.record.axial_n.iter().all(|&f| f == 0.0));
    assert!(pen.record.lateral_n.iter().all(|&f| f == 0.0));
}

/// Two touching grains (outer radii 1.5 mm) side by side under the root: their inner surfaces
/// leave a gap d_g. With β = 2R_r/d_g < 1 the root passes without touching; with β > 1 it cannot.
fn gap_scene(beta: f64, fixed: bool) -> (Growth, f64) {
    let r = 1.5e-3;
    let root = RootConfig {
        beta,
        kb_n_m: 1e-1,
        growth_rate_m_s: 0.05,
        ..Default::default()
    };
    let gap = root.gap_m();
    let r_in = r - 0.5 * gap;
    let mut s = soil(vec![[-r, -3.0e-3], [r, -3.0e-3]], r, r_in);
    for i in 0..2 {
        if fixed {
            s.grains.inv_mass[i] = 0.0;
            s.grains.inv_inertia[i] = 0.0;
        }
    }
    let p = prepared(s, 0.0, -1.0);
    let mut gc = grow_cfg(root, 8.0e-3);
    gc.target_depth_m = Some(8.0e-3);
    gc.start_depth_m = Some(0.0); // the paper's start, just above the grains
    (Growth::from_prepared(p, gc).unwrap(), gap)
}

#[test]
fn thin_root_passes_the_gap_thick_root_does_not() {
    let (mut g, gap) = gap_scene(0.86, true);
    assert!((2.0 * g.root.cfg.radius_m / gap - 0.86).abs() < 1e-12);
    let mut touched = 0;
    while !g.done {
        g.advance(1).unwrap();
        touched += g.root.last_touching;
    }
    assert_eq!(touched, 0, "β < 1 root touched the grains");
    assert!(
        g.root.tip()[1] < -3.0e-3 - 1.5e-3,
        "β < 1 root did not get through"
    );

    // β > 1 with free grains: the root gets through only by touching and pushing them apart.
    let (mut g, _) = gap_scene(1.54, false);
    let mut touched = 0;
    while !g.done {
        g.advance(1).unwrap();
        touched += g.root.last_touching;
    }
    assert!(touched > 0, "β > 1 root went through without touching");
    let sep = g.soil.grains.pos[1][0] - g.soil.grains.pos[0][0];
    assert!(
        sep > 2.0 * 1.5e-3 + 0.5 * (1.54 - 1.0) * g.root.cfg.gap_m(),
        "grains not pushed apart: {sep}"
    );
}

/// A fixed grain (outer 1 mm, inner 0.8 mm) at `grain`, the rod (R_r = 0.5 mm) coming down at
/// x = 0 from just above the first contact with it.
fn rod_on_fixed_grain(grain: [f64; 2]) -> Penetration {
    let mut s = soil(vec![grain], 1.0e-3, 0.8e-3);
    s.grains.inv_mass[0] = 0.0;
    s.grains.inv_inertia[0] = 0.0;
    let cfg = PenetrateConfig {
        speed_m_s: 0.05,
        start_x_m: Some(0.0),
        beta: 5.0, // gap 0.2 mm: the inner radius stays 0.8 mm
        ..Default::default()
    };
    Penetration::from_prepared(prepared(s, 0.05, 0.0), cfg).unwrap()
}

/// Steps until the rod's tip (cap centre) is at or below `y`.
fn push_to(p: &mut Penetration, y: f64) {
    while p.rod.tip[1] > y {
        p.step();
    }
}

#[test]
fn a_grain_under_the_tip_loads_the_cap_only() {
    // Grain on the axis below the tip: every contact is on the rounded cap.
    let mut p = rod_on_fixed_grain([0.0, 0.02]);
    let touch = 0.02 + 1.3e-3; // cap centre height at first contact (R_r + R' above the grain)
    push_to(&mut p, touch + 1e-6);
    p.accumulator = [0.0; 4];
    push_to(&mut p, touch - 0.02 * 0.5e-3); // 2 % of R_r into the grain
    let [axial, _, steps, cap] = p.accumulator;
    assert!(
        steps > 10.0 && axial > 0.0,
        "pushed into the grain: {axial} N over {steps} steps"
    );
    assert!(
        (cap - axial).abs() <= 1e-9 * axial,
        "cap {cap} vs total {axial}"
    );
}

#[test]
fn a_grain_beside_the_shaft_loads_the_shaft_only_by_friction() {
    // Grain beside the axis, overlapping the cylinder by 1 % of R_r: once the tip is below the
    // grain's centre the contact is on the shaft, its normal horizontal, and the only upward
    // force is Coulomb friction, at most μ times the normal force.
    let d = 0.5e-3 + 0.8e-3 - 0.01 * 0.5e-3;
    let mut p = rod_on_fixed_grain([d, 0.02]);
    push_to(&mut p, 0.02 - 0.2e-3);
    p.accumulator = [0.0; 4];
    push_to(&mut p, 0.02 - 1.0e-3);
    let [axial, lateral, steps, cap] = p.accumulator;
    assert_eq!(cap, 0.0, "no cap contact");
    assert!(axial > 0.0, "friction resists the push: {axial}");
    // The grain is to the right (+x): the rod is pushed left, |F_x| = normal force.
    assert!(
        lateral < 0.0 && axial <= 0.4 * lateral.abs() * (1.0 + 1e-9),
        "{axial} vs {lateral} over {steps}"
    );
    // Fully sliding (steady shaft contact): the friction force is μ F_n.
    assert!(axial >= 0.3 * lateral.abs(), "{axial} vs {lateral}");
}
