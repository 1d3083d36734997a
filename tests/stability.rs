//! Stability suite (issue 6, item 3): every extreme case either runs inside stated bounds or is
//! refused before it starts with an `Error::Input` naming the parameter and its limit. None
//! panics, none produces NaN or infinity.
//!
//! The soil is hand-built and small so the whole file runs in well under a minute: a square
//! lattice of `COLS` × `ROWS` disks (pitch d_max, so the largest touch) in an open box with a
//! floor, under gravity unless a case turns it off. The root starts just above the top row in the
//! middle of the box and grows `GROW` m (2 ⟨d⟩-ish) into it at v_g = 0.05 m/s.
//!
//! Bounds every running case must stay inside (stricter than the monitor's defaults):
//! - contact overlaps ≤ `OVERLAP` = 0.1 of the smallest grain radius (grain-grain, grain-wall) and
//!   0.1 R_r (grain-root): the monitor is set to this and would stop the run;
//! - speeds ≤ `SPEED` = 2 m/s for grains and root elements (monitor), unless a case states its
//!   own bound and why;
//! - energy: balance error |E − E0 − W_growth − W_events + D| ≤ `ENERGY` = 10% of the energy
//!   exchanged (max of W_growth + |W_events|, D, |E − E0|) at every sample;
//! - every recorded number (energy series, results, root state) finite.

use rootdem::Error;
use rootdem::engine::monitor::Bounds;
use rootdem::engine::timestep::Stepping;
use rootdem::engine::timestep::choose_dt;
use rootdem::engine::{ContactLaw, Grains, Material, Soil, Walls};
use rootdem::root::params::InertiaScaling;
use rootdem::root::{JointContacts, RootConfig};
use rootdem::scenes::grow::{GrowConfig, Growth};
use rootdem::scenes::results::growth_results;
use rootdem::scenes::soil_setup::PreparedSoil;
use rootdem::storage::Value;

const COLS: usize = 7;
const ROWS: usize = 4;
const GROW: f64 = 4.0e-3;
const OVERLAP: f64 = 0.1;
const SPEED: f64 = 2.0;
const ENERGY: f64 = 0.1;

/// What a case changes.
#[derive(Clone)]
struct Case {
    name: &'static str,
    d_min: f64,
    d_max: f64,
    law: ContactLaw,
    gravity: bool,
    grains: usize,
    root: RootConfig,
    grow: f64,
    /// Bound on the relative energy balance error (`ENERGY` unless a case states otherwise).
    energy: f64,
    /// Bound on grain and root speeds, m/s (`SPEED` unless a case states otherwise).
    speed: f64,
}

impl Case {
    fn new(name: &'static str) -> Self {
        Case {
            name,
            d_min: 2.0e-3,
            d_max: 3.0e-3,
            law: ContactLaw::default(),
            gravity: true,
            grains: COLS * ROWS,
            root: RootConfig {
                growth_rate_m_s: 0.05,
                ..Default::default()
            },
            grow: GROW,
            energy: ENERGY,
            speed: SPEED,
        }
    }
}

/// Diameters spread evenly over [d_min, d_max] in a scrambled order (deterministic).
fn diameters(n: usize, d_min: f64, d_max: f64) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let u = ((k * 7 + 3) % n) as f64 / (n.max(2) - 1) as f64;
            d_min + u * (d_max - d_min)
        })
        .collect()
}

/// The lattice soil of a case, with the root's start point just above the middle column.
fn prepared(c: &Case) -> PreparedSoil {
    let pitch = c.d_max;
    let width = COLS as f64 * pitch;
    let mut pos = Vec::new();
    let d = diameters(c.grains, c.d_min, c.d_max);
    for k in 0..c.grains {
        let (col, row) = (k % COLS, k / COLS);
        // Odd rows shifted by a quarter pitch so the root does not meet a column head on.
        let shift = if row % 2 == 1 { 0.25 * pitch } else { 0.0 };
        pos.push([
            (col as f64 + 0.5) * pitch + shift,
            (row as f64 + 0.5) * pitch,
        ]);
    }
    let n = pos.len();
    let radius: Vec<f64> = d.iter().map(|d| 0.5 * d).collect();
    let g = Grains::with_inner(
        pos,
        radius.clone(),
        radius,
        vec![[0.0; 2]; n],
        vec![0.0; n],
        &Material::default(),
    )
    .unwrap();
    let walls = Walls {
        left_x_m: Some(0.0),
        right_x_m: Some(width + 0.25 * pitch),
        bottom_y_m: Some(0.0),
        top_y_m: None,
    };
    let mut s = Soil::new(
        g,
        Material::default(),
        c.law,
        Some(walls),
        c.gravity.then_some([0.0, -9.81]),
        0.1 * c.d_min,
    );
    // Settle the lattice alone (0.1 s at the soil's own step), then start from rest.
    s.dt = choose_dt(&s.modes(), None, 0.1).unwrap();
    s.prime();
    let steps = (0.1 / s.dt) as u64;
    for _ in 0..steps {
        s.step();
    }
    s.grains.vel.iter_mut().for_each(|v| *v = [0.0; 2]);
    s.grains.omega.iter_mut().for_each(|w| *w = 0.0);
    s.time = 0.0;
    s.step = 0;
    s.prime();
    let top = (0..n)
        .map(|i| s.grains.pos[i][1] + s.grains.radius[i])
        .fold(0.0, f64::max);
    PreparedSoil {
        d_max_m: 2.0 * s.grains.max_radius(),
        mean_diameter_m: 0.5 * (c.d_min + c.d_max),
        soil: s,
        surface_y_m: top,
        floor_y_m: 0.0,
    }
}

fn config(c: &Case) -> GrowConfig {
    GrowConfig {
        root: c.root.clone(),
        target_depth_m: Some(1.0),
        max_length_m: Some(c.grow),
        start_x_m: Some(0.5 * COLS as f64 * c.d_max + 0.1e-3),
        // The paper's surface start: the lattice is not a settled packing (grains fall and
        // rearrange), so a buried root would start among moving grains.
        start_depth_m: Some(0.0),
        stepping: Stepping {
            monitor: Bounds {
                max_overlap_fraction: OVERLAP,
                max_speed_m_s: c.speed,
                check_interval_steps: 200,
            },
            ..Default::default()
        },
        ..Default::default()
    }
}

fn all_finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// Runs a case to its end and checks the bounds; returns the finished run.
fn runs_within_bounds(c: &Case) -> Growth {
    let mut g = Growth::from_prepared(prepared(c), config(c))
        .unwrap_or_else(|e| panic!("{}: refused: {e}", c.name));
    loop {
        match g.advance(20_000) {
            Ok(true) => break,
            Ok(false) => {}
            Err(e) => panic!("{}: left its bounds: {e}", c.name),
        }
    }
    check_finite(c.name, &g);
    let a = &g.energy_account;
    let r_min = g.soil.grains.min_radius();
    assert!(
        a.max_grain_overlap_m <= OVERLAP * r_min,
        "{}: grain overlap {}",
        c.name,
        a.max_grain_overlap_m
    );
    assert!(
        a.max_root_overlap_m <= OVERLAP * g.root.cfg.radius_m,
        "{}: root overlap {}",
        c.name,
        a.max_root_overlap_m
    );
    let rel = g.max_relative_balance_error();
    assert!(
        rel <= c.energy,
        "{}: energy balance off by {:.1}% (W = {:e}, D = {:e}, err = {:e})",
        c.name,
        100.0 * rel,
        a.growth_work_j,
        a.dissipated_j,
        g.balance_error()
    );
    eprintln!(
        "{}: ok, {} steps, dt = {:.3e} s, λ = {:.3e}, max overlap grain {:.2e} r_min root {:.2e} R_r, energy error {:.2e} of exchange (W_growth {:.2e} J, D {:.2e} J), stop {}",
        c.name,
        g.soil.step,
        g.soil.dt,
        g.root.inertia_scale,
        a.max_grain_overlap_m / r_min,
        a.max_root_overlap_m / g.root.cfg.radius_m,
        rel,
        a.growth_work_j,
        a.dissipated_j,
        g.stop_reason
    );
    g
}

fn check_finite(name: &str, g: &Growth) {
    let e = &g.energy;
    for col in [
        &e.time_s,
        &e.kinetic_grains_j,
        &e.kinetic_root_j,
        &e.elastic_contacts_j,
        &e.elastic_root_j,
        &e.potential_j,
        &e.growth_work_j,
        &e.event_work_j,
        &e.dissipated_j,
        &e.balance_error_j,
    ] {
        assert!(all_finite(col), "{name}: non-finite energy sample");
    }
    assert!(e.time_s.len() >= 2, "{name}: no energy samples");
    assert!(all_finite(&g.energy_account.to_array()), "{name}: account");
    let results = growth_results(g);
    // S and ⟨θ⟩ of a grid are NaN by definition when none of its windows lies in the bulk
    // (these roots are short and start at the surface), and S of every window when the root is
    // shorter than one window; everything else must be finite.
    let counted = results
        .iter()
        .any(|(k, v)| k == "windows_counted" && !matches!(v, Value::U64(0)));
    for (k, v) in results {
        let undefined = (!counted
            && [
                "shape_parameter_rad",
                "shape_parameter_literal_rad",
                "redirection_mean_rad",
            ]
            .contains(&k.as_str()))
            || (k == "shape_parameter_all_windows_rad"
                && g.root.grown_length() < g.mean_diameter_m);
        if let Value::F64(x) = v
            && !undefined
        {
            assert!(x.is_finite(), "{name}: result {k} = {x}");
        }
    }
    assert!(all_finite(&g.root.angle) && all_finite(&g.root.length));
    assert!(g.root.center.iter().flatten().all(|x| x.is_finite()));
    assert!(all_finite(&g.tip_forces.axial_n));
}

/// Expects the case to be refused before it starts, naming `field` and stating a limit.
fn refused(c: &Case, field: &str) -> String {
    match Growth::from_prepared(prepared(c), config(c)) {
        Ok(_) => panic!("{}: accepted, expected a refusal naming {field}", c.name),
        Err(Error::Input {
            field: f, allowed, ..
        }) => {
            assert_eq!(f, field, "{}: refusal names {f}: {allowed}", c.name);
            let msg = format!("{f}: {allowed}");
            eprintln!("{}: refused: {msg}", c.name);
            msg
        }
        Err(e) => panic!("{}: refused with a non-input error: {e}", c.name),
    }
}

#[test]
fn bending_stiffness_from_1e_minus_6_to_1e4() {
    for kb in [1e-6, 1e-3, 1.0, 1e4] {
        let mut c = Case::new("K_b");
        c.root.kb_n_m = kb;
        eprint!("K_b = {kb:e}: ");
        runs_within_bounds(&c);
    }
}

#[test]
fn stiffening_factor_1e3_and_1e6_get_a_sane_step() {
    let mut dts = Vec::new();
    for fs in [1e3, 1e6] {
        let mut c = Case::new("f_s");
        c.root.stiffening_factor = fs;
        eprint!("f_s = {fs:e}: ");
        let g = runs_within_bounds(&c);
        if fs == 1e6 {
            // λ ≈ 2e4: the root is heavy enough that the soil's own contact sets the step.
            assert!(g.stiffest_mode.starts_with("grain"), "{}", g.stiffest_mode);
        }
        dts.push((g.soil.dt, g.root.inertia_scale));
    }
    // λ absorbs the 1000× stiffer mature joints: they do not shrink dt (at f_s = 1e6 it is the
    // soil's; at 1e3 the lighter root's contact with the smallest grain may set a shorter one,
    // as it does at k_n = 2e5 N/m: that mode's λ-dependence is weaker than auto λ's formula
    // assumes), and λ grows by about the stiffness ratio 1e3 (dt ∝ sqrt(λ / K)).
    assert!(dts[1].0 >= dts[0].0 * (1.0 - 1e-9), "dt shrank: {dts:?}");
    let ratio = dts[1].1 / dts[0].1;
    assert!(ratio > 1e2 && ratio <= 1.001e3, "λ ratio {ratio}: {dts:?}");
}

/// An element born at a jammed tip (f_s = 1e6 at k_n = 2e5 N/m, where the birth at 4 mm meets a
/// jam): counted per capsule, the newborn's rounded base doubles the tip's contact with the
/// grain it presses, elastic energy no work paid for, and the balance is off by more than
/// `ENERGY`; counted as a union the contact passes to the newborn and the balance holds to a
/// tenth of that bound (it is 1e-3 of the exchange without the jam), with the tangential
/// histories handed over at the joints (`union_sliding`) or not.
#[test]
fn an_element_born_at_a_jammed_tip_keeps_the_balance_as_a_union() {
    let case = |joints| {
        let mut c = Case::new("birth at a jam");
        c.root.stiffening_factor = 1e6;
        c.root.joint_contacts = joints;
        c.law.kn_n_per_m = 2e5;
        c.law.kt_n_per_m = 2.0 / 7.0 * 2e5;
        c
    };
    let mut each = case(JointContacts::EachElement);
    each.energy = f64::INFINITY;
    let rel = runs_within_bounds(&each).max_relative_balance_error();
    assert!(
        rel > ENERGY,
        "the scene must meet the birth at a jam (re-point it if the trajectory moved): {rel}"
    );
    let mut union = case(JointContacts::Union);
    union.energy = 0.1 * ENERGY;
    runs_within_bounds(&union);
    // Handing tangential springs over at the joints moves their energy, dissipating none and
    // creating none: the balance holds as tightly.
    let mut sliding = case(JointContacts::UnionSliding);
    sliding.energy = 0.1 * ENERGY;
    runs_within_bounds(&sliding);
}

/// `{ auto_times = f }` scales the automatic λ: f = 2 doubles it at the soil's time step (the
/// root's modes get slower, the soil's stay the fastest); f = 1/2 halves it and, the root's
/// internal mode then setting the step, shortens dt by √2 (dt ∝ √λ at fixed stiffness).
#[test]
fn inertia_auto_times_scales_the_automatic_lambda() {
    let mut out = Vec::new();
    for scaling in [
        InertiaScaling::Auto,
        InertiaScaling::AutoTimes(2.0),
        InertiaScaling::AutoTimes(0.5),
    ] {
        let mut c = Case::new("λ × f");
        c.root.kb_n_m = 1e-3;
        c.root.inertia_scaling = scaling;
        eprint!("{scaling:?}: ");
        let g = runs_within_bounds(&c);
        out.push((g.soil.dt, g.root.inertia_scale));
    }
    let (dt, lambda) = out[0];
    assert!(
        lambda > 4.0,
        "the case must need the remedy: λ auto = {lambda}"
    );
    assert_eq!(out[1].1, 2.0 * lambda, "{out:?}");
    assert_eq!(out[2].1, 0.5 * lambda, "{out:?}");
    assert!((out[1].0 - dt).abs() <= 1e-12 * dt, "{out:?}");
    let ratio = out[2].0 / dt;
    assert!(
        (ratio - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.01,
        "dt ratio {ratio}: {out:?}"
    );
}

#[test]
fn contact_stiffness_times_0_01_and_100() {
    for f in [0.01, 100.0] {
        let mut c = Case::new("k_n");
        c.law.kn_n_per_m *= f;
        c.law.kt_n_per_m *= f;
        c.grow = 2.0e-3;
        eprint!("k_n × {f}: ");
        runs_within_bounds(&c);
    }
}

#[test]
fn beta_from_0_3_to_3() {
    // β = 2 R_r / d_g: β = 0.3 asks for a gap d_g = 3.3 mm, wider than the smallest grain (2 mm).
    let mut c = Case::new("β = 0.3");
    c.root.beta = 0.3;
    let msg = refused(&c, "root.beta");
    assert!(msg.contains("must exceed R_r / R_min"), "{msg}");
    for beta in [0.6, 1.0, 1.54, 3.0] {
        let mut c = Case::new("β");
        c.root.beta = beta;
        eprint!("β = {beta}: ");
        runs_within_bounds(&c);
    }
}

#[test]
fn size_ratio_from_1_to_10() {
    for ratio in [1.0, 2.0, 10.0] {
        let mut c = Case::new("d_max/d_min");
        c.d_max = 3.0e-3;
        c.d_min = c.d_max / ratio;
        // The smallest grain must keep an inner radius: β > R_r / R_min.
        c.root.beta = 1.2 * c.root.radius_m / (0.5 * c.d_min);
        c.root.beta = c.root.beta.max(1.0);
        if ratio == 10.0 {
            // A 0.3 mm grain (1/1000 of a 3 mm one's mass) squeezed out of a closing pore leaves
            // at about δ sqrt(k_n/m) (elastic release of an overlap δ): at k_n = 2e5 N/m that is
            // 2.3e6 δ /s, 14 m/s for the overlap of 4 % of r_min this case reaches (the bound on
            // overlaps is 10 %). Seen: 2.17 m/s at step 77200 (2e5; below 2 m/s at 1e5), with
            // the energy balance at 2e-4 of the exchange. 5 m/s keeps the bound tighter than
            // that release speed, and far below a blow-up.
            c.speed = 5.0;
        }
        eprint!("d_max/d_min = {ratio}: ");
        runs_within_bounds(&c);
    }
}

#[test]
fn friction_0_and_1() {
    for mu in [0.0, 1.0] {
        let mut c = Case::new("μ");
        c.law.friction = mu;
        c.root.friction = mu;
        eprint!("μ = {mu}: ");
        runs_within_bounds(&c);
    }
}

#[test]
fn restitution_from_0_01_to_1() {
    for e in [0.01, 0.5, 1.0] {
        let mut c = Case::new("e");
        c.law.restitution = e;
        // Undamped grains rattle and slide for the whole run: the Coulomb slip work, booked with
        // the half-step velocities, is first order in dt (measured 22% at dt_safety = 0.1).
        if e == 1.0 {
            c.energy = 0.3;
        }
        eprint!("e = {e}: ");
        runs_within_bounds(&c);
    }
}

#[test]
fn very_short_elements() {
    // ℓ_r = R_r / 5 = 0.1 mm runs (20 elements per 2 mm).
    let mut c = Case::new("ℓ_r = 0.2 R_r");
    c.root.element_length_m = 0.2 * c.root.radius_m;
    c.grow = 2.0e-3;
    let g = runs_within_bounds(&c);
    assert!(g.root.len() > 15);
    // Shorter than 0.1 R_r is refused: a capsule that short is a disk and the chain's joints
    // would carry more elements than contacts.
    let mut c = Case::new("ℓ_r = 1 µm");
    c.root.element_length_m = 1e-6;
    let msg = refused(&c, "root.element_length_m");
    assert!(msg.contains("0.1 R_r"), "{msg}");
}

#[test]
fn growth_step_longer_than_an_element_is_refused() {
    // v_g dt must stay a small part of ℓ_r, or an element would be born longer than ℓ_r.
    let mut c = Case::new("v_g dt > ℓ_r");
    c.root.growth_rate_m_s = 10.0;
    c.root.element_length_m = 0.1 * c.root.radius_m;
    let msg = refused(&c, "root.growth_rate_m_s");
    assert!(msg.contains("ℓ_r"), "{msg}");
}

#[test]
fn root_hitting_the_floor_stops_there() {
    // One grain far aside: the root grows straight down onto the floor wall.
    let mut c = Case::new("floor");
    c.grains = 1;
    c.grow = 1.0;
    let mut gc = config(&c);
    gc.start_x_m = Some(0.7 * COLS as f64 * c.d_max);
    gc.start_y_m = Some(6.0e-3);
    let mut p = prepared(&c);
    p.surface_y_m = 8.0e-3;
    let mut g = Growth::from_prepared(p, gc).unwrap();
    while !g.advance(20_000).unwrap() {}
    check_finite("floor", &g);
    assert_eq!(g.stop_reason, "floor");
    // Stopped when the tip's cap reached the floor: tip y − R_r ≤ 0 within one check of growth.
    let tip = g.root.tip()[1];
    let r = g.root.cfg.radius_m;
    assert!(tip - r <= 0.0 && tip - r > -0.05 * r, "tip at {tip}");
    assert!(g.max_relative_balance_error() <= ENERGY);
}

#[test]
fn packing_of_one_grain() {
    let mut c = Case::new("one grain");
    c.grains = 1;
    runs_within_bounds(&c);
}

#[test]
fn gravity_off() {
    let mut c = Case::new("no gravity");
    c.gravity = false;
    let g = runs_within_bounds(&c);
    assert_eq!(g.soil.potential_energy(), 0.0);
}

#[test]
fn unremedied_root_is_slower_but_sane() {
    // λ = 1 (no inertia scaling): the root's springs set dt, the run still stays inside bounds.
    let mut c = Case::new("λ = 1");
    c.root.inertia_scaling = InertiaScaling::Factor(1.0);
    c.grow = 1.5e-3;
    let g = runs_within_bounds(&c);
    let auto =
        Growth::from_prepared(prepared(&Case::new("auto")), config(&Case::new("auto"))).unwrap();
    assert!(g.soil.dt < auto.soil.dt);
}
