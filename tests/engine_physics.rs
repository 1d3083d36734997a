//! Physics checks of the DEM engine against values derived by hand.
//!
//! Every expected value below is derived in a comment from the model the engine claims to
//! implement (linear spring-dashpot, Coulomb friction, velocity Verlet), never copied from a run.

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::{Rng, SeedableRng};
use rootdem::Error;
use rootdem::engine::monitor::Bounds;
use rootdem::engine::neighbors::{NeighborList, brute_force_contacts};
use rootdem::engine::timestep::{DEFAULT_SAFETY, STABLE_FRACTION, choose_dt};
use rootdem::engine::{ContactLaw, Grains, MassModel, Material, Soil, Vec2, Walls};
use std::collections::BTreeSet;
use std::f64::consts::PI;

const G: f64 = 9.81;
const RHO: f64 = 2600.0;

/// Sphere mass ρ (4/3) π r³, derived independently of `Material::mass`.
fn sphere_mass(r: f64) -> f64 {
    RHO * 4.0 / 3.0 * PI * r * r * r
}

/// Uniform number in [0, 1) from the top 53 bits.
fn uni(rng: &mut Xoshiro256PlusPlus) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

struct Setup {
    pos: Vec<Vec2>,
    radius: Vec<f64>,
    vel: Vec<Vec2>,
    omega: Vec<f64>,
    material: Material,
    law: ContactLaw,
    walls: Option<Walls>,
    gravity: Option<Vec2>,
    skin: f64,
}

impl Setup {
    fn new(pos: Vec<Vec2>, radius: Vec<f64>, vel: Vec<Vec2>, law: ContactLaw) -> Self {
        let n = pos.len();
        Setup {
            pos,
            radius,
            vel,
            omega: vec![0.0; n],
            material: Material::default(),
            law,
            walls: None,
            gravity: None,
            skin: 1e-3,
        }
    }

    /// Builds and primes the soil with `safety` × the stiffest critical step.
    fn build(self, safety: f64) -> Soil {
        let grains = Grains::new(
            self.pos,
            self.radius,
            self.vel,
            self.omega,
            0.0,
            &self.material,
        )
        .unwrap();
        let mut soil = Soil::new(
            grains,
            self.material,
            self.law,
            self.walls,
            self.gravity,
            self.skin,
        );
        soil.dt = choose_dt(&soil.modes(), None, safety).unwrap();
        soil.prime();
        soil
    }
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

// ---------------------------------------------------------------------------------------------
// 1. Restitution of a head-on collision.
// ---------------------------------------------------------------------------------------------

/// The dashpots read the velocity predicted at the force evaluation time, v_{n+1/2} + ½ dt a_n,
/// so the measured e converges to the configured one as dt shrinks (the half-step velocity of
/// LAMMPS's nve/sphere lags by dt/2 and gives a first-order error, 8 % at e = 0.2 at our default
/// step). Measured with the predictor at the default step, 0.1 dt_crit (about t_c/16): +4.6 %,
/// −1.5 %, −0.01 % for e = 0.2, 0.5, 0.9; at 0.05 dt_crit: within 0.9 % for equal disks, 1.9 %
/// for unequal ones, where the phase of the contact onset within a step still matters. The law
/// itself is checked at 0.01 dt_crit (about t_c/160); what remains there is the first-order
/// error of a contact ending within a step (relative size ~ ξ ω dt / 2).
const RESTITUTION_SAFETY: f64 = 0.01;

/// Collides disks of radii r1, r2 head-on along x (velocities +v, −v) and returns the measured
/// restitution −(v2' − v1')/(v2 − v1) once they have separated.
fn measured_restitution(e: f64, r1: f64, r2: f64, material: Material) -> f64 {
    measured_restitution_at(e, r1, r2, material, RESTITUTION_SAFETY)
}

fn measured_restitution_at(e: f64, r1: f64, r2: f64, material: Material, safety: f64) -> f64 {
    let law = ContactLaw {
        restitution: e,
        ..ContactLaw::default()
    };
    let v = 0.2;
    let gap = 1e-4;
    let mut setup = Setup::new(
        vec![[0.0, 0.0], [r1 + r2 + gap, 0.0]],
        vec![r1, r2],
        vec![[v, 0.0], [-v, 0.0]],
        law,
    );
    setup.material = material;
    let mut soil = setup.build(safety);
    let mut touched = false;
    for _ in 0..1_000_000 {
        soil.step();
        let d = soil.grains.pos[1][0] - soil.grains.pos[0][0];
        if d < r1 + r2 {
            touched = true;
        } else if touched {
            // Forces at this position are zero and the second half kick used them: the
            // velocities are the final ones.
            let (v1, v2) = (soil.grains.vel[0][0], soil.grains.vel[1][0]);
            // Head-on: no tangential motion may appear.
            assert_eq!(soil.grains.vel[0][1], 0.0);
            assert_eq!(soil.grains.omega[0], 0.0);
            return -(v2 - v1) / (-v - v);
        }
    }
    panic!("the disks never separated");
}

#[test]
fn restitution_equal_disks() {
    // The linear spring-dashpot with c_n = 2 ξ sqrt(k_n m_eff), ξ = −ln e / sqrt(π² + ln² e),
    // is an underdamped oscillator in the relative coordinate: it leaves δ = 0 after half a
    // damped period with its velocity scaled by exp(−ξ π / sqrt(1 − ξ²)) = e.
    for e in [0.2, 0.5, 0.9] {
        let m = measured_restitution(e, 0.01, 0.01, Material::default());
        eprintln!("equal disks: e = {e}, measured {m}");
        assert!(rel(m, e) < 0.01, "e = {e}: measured {m}");
    }
}

#[test]
fn restitution_unequal_disks() {
    // Same oscillator with m_eff = m1 m2 / (m1 + m2): restitution does not depend on masses if
    // the law takes the pair's m_eff. Mass ratios 8 (sphere model) and 4 (disk model).
    let disk = Material {
        mass_model: MassModel::Disk { thickness_m: 0.01 },
        ..Material::default()
    };
    for material in [Material::default(), disk] {
        for e in [0.2, 0.5, 0.9] {
            let m = measured_restitution(e, 0.01, 0.02, material);
            eprintln!(
                "unequal disks, {}: e = {e}, measured {m}",
                material.mass_model_name()
            );
            assert!(rel(m, e) < 0.01, "e = {e}, {material:?}: measured {m}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Static overlaps under gravity.
// ---------------------------------------------------------------------------------------------

fn settle(soil: &mut Soil, seconds: f64) {
    let steps = (seconds / soil.dt).ceil() as u64;
    for _ in 0..steps {
        soil.step();
    }
    soil.check(&Bounds::default()).unwrap();
}

#[test]
fn disk_resting_on_floor() {
    // At rest the floor spring carries the weight: k_n δ = m g, δ = m g / k_n
    // (m = ρ 4/3 π r³ = 1.089e-2 kg, δ ≈ 1.07 µm for k_n = 1e5 N/m).
    let r = 0.01;
    let law = ContactLaw {
        restitution: 0.2,
        ..ContactLaw::default()
    };
    let mut setup = Setup::new(vec![[0.05, r]], vec![r], vec![[0.0, 0.0]], law);
    setup.walls = Some(Walls::open_box(0.1));
    setup.gravity = Some([0.0, -G]);
    let mut soil = setup.build(DEFAULT_SAFETY);
    settle(&mut soil, 0.1);
    let overlap = r - soil.grains.pos[0][1];
    let expected = sphere_mass(r) * G / law.kn_n_per_m;
    assert!(rel(overlap, expected) < 0.01, "{overlap} vs {expected}");
    assert!(soil.grains.vel[0][1].abs() < 1e-6);
}

#[test]
fn column_of_three_disks() {
    // Each contact carries the weight of the disks above it: floor 3 m g, lower pair 2 m g,
    // upper pair m g, so overlaps 3 m g / k_n, 2 m g / k_n, m g / k_n.
    let r = 0.01;
    let law = ContactLaw {
        restitution: 0.2,
        ..ContactLaw::default()
    };
    let x = 0.05;
    let mut setup = Setup::new(
        vec![[x, r], [x, 3.0 * r], [x, 5.0 * r]],
        vec![r; 3],
        vec![[0.0, 0.0]; 3],
        law,
    );
    setup.walls = Some(Walls::open_box(0.1));
    setup.gravity = Some([0.0, -G]);
    let mut soil = setup.build(DEFAULT_SAFETY);
    settle(&mut soil, 0.3);
    let y: Vec<f64> = soil.grains.pos.iter().map(|p| p[1]).collect();
    let unit = sphere_mass(r) * G / law.kn_n_per_m;
    let floor = r - y[0];
    let low = 2.0 * r - (y[1] - y[0]);
    let high = 2.0 * r - (y[2] - y[1]);
    assert!(
        rel(floor, 3.0 * unit) < 0.01,
        "floor {floor} vs {}",
        3.0 * unit
    );
    assert!(
        rel(low, 2.0 * unit) < 0.01,
        "lower pair {low} vs {}",
        2.0 * unit
    );
    assert!(rel(high, unit) < 0.01, "upper pair {high} vs {unit}");
    for i in 0..3 {
        assert_eq!(soil.grains.pos[i][0], x, "the column must stay vertical");
    }
}

// ---------------------------------------------------------------------------------------------
// 3. Rolling and sliding on a slope.
// ---------------------------------------------------------------------------------------------

struct SlopeRun {
    /// Along-slope acceleration measured over the window, m/s².
    accel: f64,
    /// Angular acceleration × r over the window (negative = rolling down-slope), m/s².
    alpha_r: f64,
    /// Final along-slope speed, m/s.
    speed: f64,
    /// Final slip velocity of the contact point v + ω r, m/s.
    slip: f64,
}

/// A disk of radius r on the floor y = 0 with gravity tilted by θ, so that the slope frame is
/// the wall frame: along-slope is +x, g = g (sin θ, −cos θ).
fn slope_run(theta: f64, mu: f64, material: Material) -> SlopeRun {
    let r = 0.01;
    let law = ContactLaw {
        friction: mu,
        restitution: 0.3,
        ..ContactLaw::default()
    };
    let m = material.mass(r);
    // Start at the static normal overlap m g cos θ / k_n so the normal transient is small.
    let y0 = r - m * G * theta.cos() / law.kn_n_per_m;
    let mut setup = Setup::new(vec![[0.0, y0]], vec![r], vec![[0.0, 0.0]], law);
    setup.material = material;
    setup.walls = Some(Walls {
        left_x_m: None,
        right_x_m: None,
        bottom_y_m: Some(0.0),
        top_y_m: None,
    });
    setup.gravity = Some([G * theta.sin(), -G * theta.cos()]);
    let mut soil = setup.build(DEFAULT_SAFETY);
    let (t1, t2) = (0.02, 0.1);
    let n1 = (t1 / soil.dt).round() as u64;
    let n2 = (t2 / soil.dt).round() as u64;
    for _ in 0..n1 {
        soil.step();
    }
    let (v1, w1, s1) = (soil.grains.vel[0][0], soil.grains.omega[0], soil.time);
    for _ in n1..n2 {
        soil.step();
    }
    soil.check(&Bounds::default()).unwrap();
    let (v2, w2, s2) = (soil.grains.vel[0][0], soil.grains.omega[0], soil.time);
    SlopeRun {
        accel: (v2 - v1) / (s2 - s1),
        alpha_r: (w2 - w1) * r / (s2 - s1),
        speed: v2,
        slip: v2 + w2 * r,
    }
}

/// Checks both regimes for one mass model with I/(m r²) = `f`.
fn check_slope(material: Material, f: f64) {
    // Rolling without slipping: m a = m g sin θ − F, I α = F r, a = α r
    //   ⇒ a = g sin θ / (1 + f), F = m g sin θ f / (1 + f).
    // No slip while F ≤ μ m g cos θ ⇔ tan θ ≤ μ (1 + f) / f = μ (1 + m r²/I):
    //   spheres (f = 2/5): tan θ_c = 3.5 μ; disks (f = 1/2): tan θ_c = 3 μ.
    // Sliding: F = μ m g cos θ ⇒ a = g (sin θ − μ cos θ), α r = μ g cos θ / f.
    let mu = 0.2;
    let tan_c = mu * (1.0 + f) / f;
    // Below the critical angle (tan θ = 0.6 and 0.9 tan θ_c): rolling.
    for factor in [0.6, 0.9] {
        let theta = (factor * tan_c).atan();
        let run = slope_run(theta, mu, material);
        let a_roll = G * theta.sin() / (1.0 + f);
        eprintln!(
            "rolling, f = {f}, tan θ = {factor} tan θ_c: a {} (expected {a_roll}), α r {}, slip/speed {}",
            run.accel,
            run.alpha_r,
            run.slip / run.speed
        );
        assert!(
            rel(run.accel, a_roll) < 0.01,
            "rolling a {} vs {a_roll}",
            run.accel
        );
        assert!(
            rel(-run.alpha_r, a_roll) < 0.01,
            "rolling α r {} vs {a_roll}",
            -run.alpha_r
        );
        assert!(
            run.slip.abs() < 1e-3 * run.speed,
            "rolling must not slip: slip {} at speed {}",
            run.slip,
            run.speed
        );
    }
    // Above it (tan θ = 1.1 and 1.5 tan θ_c): sliding.
    for factor in [1.1, 1.5] {
        let theta = (factor * tan_c).atan();
        let run = slope_run(theta, mu, material);
        let a_slide = G * (theta.sin() - mu * theta.cos());
        let alpha_r_slide = mu * G * theta.cos() / f;
        eprintln!(
            "sliding, f = {f}, tan θ = {factor} tan θ_c: a {} (expected {a_slide}), α r {} (expected {alpha_r_slide}), slip/speed {}",
            run.accel,
            -run.alpha_r,
            run.slip / run.speed
        );
        assert!(
            rel(run.accel, a_slide) < 0.01,
            "sliding a {} vs {a_slide}",
            run.accel
        );
        assert!(
            rel(-run.alpha_r, alpha_r_slide) < 0.01,
            "sliding α r {} vs {alpha_r_slide}",
            -run.alpha_r
        );
        // Slip speed grows at a − α r > 0 while the speed grows at a: from rest their ratio
        // tends to (a − α r)/a; at least half of it after 0.1 s.
        let slip_ratio = (a_slide - alpha_r_slide) / a_slide;
        assert!(
            run.slip > 0.5 * slip_ratio * run.speed,
            "must slip: slip {} at speed {}, expected ratio {slip_ratio}",
            run.slip,
            run.speed
        );
    }
}

#[test]
fn slope_sphere_mass_model() {
    check_slope(Material::default(), 0.4);
}

#[test]
fn slope_disk_mass_model() {
    let disk = Material {
        mass_model: MassModel::Disk { thickness_m: 0.01 },
        ..Material::default()
    };
    check_slope(disk, 0.5);
}

// ---------------------------------------------------------------------------------------------
// 4. Energy conservation of an elastic, frictionless gas.
// ---------------------------------------------------------------------------------------------

/// A seeded gas of 36 disks in a closed box run for `seconds`. Returns the largest
/// |E(t) − E(0)| / E(0) and sqrt(Σ_k (E(t_k) − E(t_{k−1}))²) / E(0) over the sampling times
/// t_k = k · `sample_s` (the random-walk amplitude of the energy error).
fn gas_energy_error(seed: u64, safety: f64, seconds: f64, sample_s: f64) -> (f64, f64) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let side = 0.18;
    let mut pos = Vec::new();
    let mut radius = Vec::new();
    let mut vel = Vec::new();
    for iy in 0..6 {
        for ix in 0..6 {
            pos.push([0.015 + 0.03 * ix as f64, 0.015 + 0.03 * iy as f64]);
            radius.push(0.008 + 0.004 * uni(&mut rng));
            let a = 2.0 * PI * uni(&mut rng);
            let s = 0.2 + 0.6 * uni(&mut rng);
            vel.push([s * a.cos(), s * a.sin()]);
        }
    }
    let law = ContactLaw {
        restitution: 1.0,
        friction: 0.0,
        kt_n_per_m: 0.0,
        ..ContactLaw::default()
    };
    let mut setup = Setup::new(pos, radius, vel, law);
    setup.walls = Some(Walls {
        left_x_m: Some(0.0),
        right_x_m: Some(side),
        bottom_y_m: Some(0.0),
        top_y_m: Some(side),
    });
    let mut soil = setup.build(safety);
    let energy = |s: &Soil| s.kinetic_energy() + s.elastic_energy();
    let e0 = energy(&soil);
    let per_sample = (sample_s / soil.dt).round() as u64;
    let samples = (seconds / sample_s).round() as u64;
    let (mut worst, mut qv): (f64, f64) = (0.0, 0.0);
    let mut last = e0;
    for _ in 0..samples {
        for _ in 0..per_sample {
            soil.step();
            worst = worst.max((energy(&soil) - e0).abs() / e0);
        }
        let e = energy(&soil);
        qv += (e - last) * (e - last);
        last = e;
    }
    soil.check(&Bounds::default()).unwrap();
    (worst, qv.sqrt() / e0)
}

#[test]
fn energy_conservation_elastic_gas() {
    // Velocity Verlet conserves a shadow energy exactly for a linear spring; the true energy
    // changes only in the step where a contact opens or closes, where the force has a kink.
    // There the trapezoidal impulse of a ramp entered at fraction φ of the step is off by
    // (k/m) v dt² φ(1 − φ)/2, so each crossing changes the pair's energy by at most
    // ~ (ω dt)²/4 of it, with a sign that depends on φ: zero mean, no secular drift, and a
    // random walk whose amplitude scales as dt². At dt = 0.1 dt_crit (ω dt = 0.2, ≤ 1 % per
    // crossing), with ~10³ crossings each weighing ~1/20 of the total, |ΔE|/E stays below
    // sqrt(10³) · 1e-2 / 20 ≈ 1.6e-2: bound 2e-2. Halving dt must divide the random-walk
    // amplitude by 2² = 4 (accepting 2.5 to 6); it is sampled at the same physical times.
    let seconds = 1.0;
    let sample_s = 1e-3;
    let (mut coarse_qv, mut fine_qv) = (0.0, 0.0);
    for seed in 1..=3 {
        let (worst, coarse) = gas_energy_error(seed, DEFAULT_SAFETY, seconds, sample_s);
        let (_, fine) = gas_energy_error(seed, 0.5 * DEFAULT_SAFETY, seconds, sample_s);
        eprintln!(
            "gas seed {seed}: max |ΔE|/E {worst:.3e}, random walk {coarse:.3e} -> {fine:.3e}"
        );
        assert!(worst < 2e-2, "seed {seed}: relative energy error {worst}");
        coarse_qv += coarse * coarse;
        fine_qv += fine * fine;
    }
    let ratio = (coarse_qv / fine_qv).sqrt();
    eprintln!("gas: error ratio for dt/2 = {ratio}");
    assert!(
        (2.5..=6.0).contains(&ratio),
        "energy error ratio for dt/2: {ratio} (expected ~4 for order 2)"
    );
}

// ---------------------------------------------------------------------------------------------
// 5. Cell search against brute force.
// ---------------------------------------------------------------------------------------------

fn check_neighbors(pos: &[Vec2], radius: &[f64], skin: f64, label: &str) {
    let mut nl = NeighborList::new(skin);
    nl.build(pos, radius);
    let pairs: Vec<(u32, u32)> = nl
        .first
        .iter()
        .zip(&nl.second)
        .map(|(&a, &b)| (a, b))
        .collect();
    // Sorted, strictly increasing (no duplicates), first < second.
    assert!(pairs.windows(2).all(|w| w[0] < w[1]), "{label}: not sorted");
    assert!(
        pairs.iter().all(|&(a, b)| a < b),
        "{label}: first >= second"
    );
    let dist2 = |i: usize, j: usize| {
        let dx = pos[j][0] - pos[i][0];
        let dy = pos[j][1] - pos[i][1];
        dx * dx + dy * dy
    };
    let touching: Vec<(u32, u32)> = pairs
        .iter()
        .cloned()
        .filter(|&(a, b)| {
            let r = radius[a as usize] + radius[b as usize];
            dist2(a as usize, b as usize) < r * r
        })
        .collect();
    let brute = brute_force_contacts(pos, radius);
    assert_eq!(touching, brute, "{label}: touching pairs differ");
    // Every pair within the skin is listed.
    let listed: BTreeSet<(u32, u32)> = pairs.iter().cloned().collect();
    let mut within = 0;
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let r = radius[i] + radius[j] + skin;
            if dist2(i, j) < r * r {
                within += 1;
                assert!(
                    listed.contains(&(i as u32, j as u32)),
                    "{label}: pair ({i}, {j}) within skin is missing"
                );
            }
        }
    }
    assert_eq!(
        within,
        pairs.len(),
        "{label}: list holds pairs beyond the skin"
    );
}

fn random_config(
    rng: &mut Xoshiro256PlusPlus,
    n: usize,
    box_m: f64,
    r_lo: f64,
    r_hi: f64,
) -> (Vec<Vec2>, Vec<f64>) {
    let pos = (0..n)
        .map(|_| [box_m * uni(rng), box_m * uni(rng)])
        .collect();
    let radius = (0..n).map(|_| r_lo + (r_hi - r_lo) * uni(rng)).collect();
    (pos, radius)
}

#[test]
fn cell_search_equals_brute_force() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
    // N = 0, 1, 2.
    check_neighbors(&[], &[], 1e-3, "empty");
    check_neighbors(&[[0.3, -0.2]], &[0.01], 1e-3, "single");
    check_neighbors(
        &[[0.0, 0.0], [0.019, 0.0]],
        &[0.01, 0.01],
        1e-3,
        "two touching",
    );
    check_neighbors(
        &[[0.0, 0.0], [0.0205, 0.0]],
        &[0.01, 0.01],
        1e-3,
        "two in skin",
    );
    check_neighbors(&[[0.0, 0.0], [0.5, 0.5]], &[0.01, 0.01], 1e-3, "two apart");
    for trial in 0..5 {
        // Dense polydisperse (area fraction > 1: many overlaps), radii ratio 1:4.
        let (pos, radius) = random_config(&mut rng, 500, 0.3, 0.005, 0.02);
        check_neighbors(&pos, &radius, 2e-3, &format!("dense {trial}"));
        // Sparse.
        let (pos, radius) = random_config(&mut rng, 500, 5.0, 0.005, 0.02);
        check_neighbors(&pos, &radius, 2e-3, &format!("sparse {trial}"));
        // Dense with a few strays far away (forces the coarser grid), one of them a big grain.
        let (mut pos, mut radius) = random_config(&mut rng, 500, 0.3, 0.005, 0.02);
        pos[17] = [1.0e3, -2.0e3];
        pos[230] = [-5.0e2, 7.0e2];
        pos[499] = [1.0e3 + 0.01, -2.0e3];
        radius[499] = 0.5;
        check_neighbors(&pos, &radius, 2e-3, &format!("strays {trial}"));
        // All on one line (degenerate box height).
        let pos: Vec<Vec2> = (0..500).map(|_| [uni(&mut rng), 0.25]).collect();
        let radius = vec![0.002; 500];
        check_neighbors(&pos, &radius, 1e-4, &format!("line {trial}"));
    }
}

// ---------------------------------------------------------------------------------------------
// 6. Tangential history across forced rebuilds.
// ---------------------------------------------------------------------------------------------

fn pile(seed: u64) -> Soil {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut pos = Vec::new();
    let mut radius = Vec::new();
    let mut vel = Vec::new();
    for iy in 0..5 {
        for ix in 0..6 {
            pos.push([
                0.012 + 0.021 * ix as f64 + 0.002 * uni(&mut rng),
                0.011 + 0.0205 * iy as f64,
            ]);
            radius.push(0.008 + 0.002 * uni(&mut rng));
            vel.push([0.2 * (uni(&mut rng) - 0.5), 0.0]);
        }
    }
    let mut setup = Setup::new(pos, radius, vel, ContactLaw::default());
    setup.omega = (0..setup.pos.len())
        .map(|_| 20.0 * (uni(&mut rng) - 0.5))
        .collect();
    setup.walls = Some(Walls::open_box(0.13));
    setup.gravity = Some([0.0, -G]);
    setup.skin = 2e-3;
    setup.build(DEFAULT_SAFETY)
}

#[test]
fn tangential_history_survives_rebuilds() {
    // A rebuild only re-sorts the same touching pairs and carries their s over, so with or
    // without forced rebuilds the arithmetic is identical: bitwise equal trajectories.
    let mut plain = pile(7);
    let mut forced = pile(7);
    let mut max_shear: f64 = 0.0;
    let mut forced_builds = 0;
    for step in 0..10000 {
        plain.step();
        if step % 5 == 2 {
            let (p, r) = (&forced.grains.pos, &forced.grains.radius);
            forced.neighbors.build(p, r);
            forced_builds += 1;
        }
        forced.step();
        for i in 0..plain.grains.len() {
            let (a, b) = (&plain.grains, &forced.grains);
            assert!(
                a.pos[i][0].to_bits() == b.pos[i][0].to_bits()
                    && a.pos[i][1].to_bits() == b.pos[i][1].to_bits()
                    && a.vel[i][0].to_bits() == b.vel[i][0].to_bits()
                    && a.vel[i][1].to_bits() == b.vel[i][1].to_bits()
                    && a.omega[i].to_bits() == b.omega[i].to_bits(),
                "grain {i} diverged at step {step}"
            );
        }
        max_shear = plain
            .neighbors
            .shear
            .iter()
            .fold(max_shear, |m, s| m.max(s.abs()));
    }
    plain.check(&Bounds::default()).unwrap();
    // The test means something only if histories were loaded and rebuilds happened.
    assert!(
        max_shear > 1e-7,
        "no tangential history built up: {max_shear}"
    );
    assert!(plain.contact_count() > 20, "{}", plain.contact_count());
    assert!(forced.neighbors.builds > plain.neighbors.builds + forced_builds / 2);
}

// ---------------------------------------------------------------------------------------------
// 7. Time step bound and instability detection.
// ---------------------------------------------------------------------------------------------

/// Two stiff disks bouncing between side walls, at `dt_factor` × the single-oscillator critical
/// step of the grain-grain normal spring. Returns the first check error, if any, within `steps`.
fn stiff_pair(dt_factor: Option<f64>, steps: u64) -> (Soil, Option<Error>) {
    let r = 0.01;
    let law = ContactLaw {
        kn_n_per_m: 1.0e7,
        kt_n_per_m: 2.0 / 7.0 * 1.0e7,
        restitution: 0.5,
        ..ContactLaw::default()
    };
    let mut setup = Setup::new(
        vec![[0.03, 0.05], [0.07, 0.05]],
        vec![r, r],
        vec![[1.0, 0.0], [-1.0, 0.0]],
        law,
    );
    setup.walls = Some(Walls {
        left_x_m: Some(0.0),
        right_x_m: Some(0.1),
        bottom_y_m: None,
        top_y_m: None,
    });
    let mut soil = setup.build(DEFAULT_SAFETY);
    if let Some(f) = dt_factor {
        // dt_crit = (2/ω)(sqrt(1 + ξ²) − ξ), ω = sqrt(k_n / m_eff), m_eff = m/2.
        let xi = law.xi();
        let omega = (law.kn_n_per_m / (0.5 * sphere_mass(r))).sqrt();
        soil.dt = f * 2.0 / omega * ((1.0 + xi * xi).sqrt() - xi);
        soil.prime();
    }
    let bounds = Bounds::default();
    for _ in 0..steps {
        soil.step();
        if soil.step.is_multiple_of(bounds.check_interval_steps)
            && let Err(e) = soil.check(&bounds)
        {
            return (soil, Some(e));
        }
    }
    (soil, None)
}

#[test]
fn choose_dt_refuses_unstable_user_step() {
    let r = 0.01;
    let law = ContactLaw::default();
    let soil = Setup::new(
        vec![[0.0, 0.0], [0.05, 0.0]],
        vec![r, r],
        vec![[0.0; 2]; 2],
        law,
    )
    .build(DEFAULT_SAFETY);
    // Stiffest mode: the normal spring on m_eff = m/2 (the tangential one, k_t (1 + 5/2) =
    // k_n with ξ_t = ξ/2, is softer-damped hence has a larger critical step).
    let xi = law.xi();
    let omega = (law.kn_n_per_m / (0.5 * sphere_mass(r))).sqrt();
    let dt_crit = 2.0 / omega * ((1.0 + xi * xi).sqrt() - xi);
    let bound = STABLE_FRACTION * dt_crit;
    let modes = soil.modes();
    assert!(
        rel(
            choose_dt(&modes, None, DEFAULT_SAFETY).unwrap(),
            DEFAULT_SAFETY * dt_crit
        ) < 1e-12
    );
    assert_eq!(
        choose_dt(&modes, Some(0.99 * bound), 0.1).unwrap(),
        0.99 * bound
    );
    match choose_dt(&modes, Some(1.01 * bound), 0.1) {
        Err(e @ Error::Input { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains(&format!("{bound:.3e}")), "{msg}");
            assert!(msg.contains("dt_s"), "{msg}");
            assert_eq!(e.exit_code(), 2);
        }
        other => panic!("expected an input error, got {other:?}"),
    }
    assert!(matches!(
        choose_dt(&modes, Some(-1.0), 0.1),
        Err(Error::Input { .. })
    ));
}

#[test]
fn stiff_collision_stable_at_default_dt_unstable_beyond_critical() {
    // At the default step (0.1 dt_crit) the pair bounces between the walls for 0.2 s and
    // its energy can only decay (e = 0.5 on every contact).
    let (soil, err) = stiff_pair(None, 0);
    let e0 = soil.kinetic_energy();
    let steps = (0.2 / soil.dt) as u64;
    let (soil, err2) = stiff_pair(None, steps);
    assert!(err.is_none() && err2.is_none(), "{err2:?}");
    assert!(soil.kinetic_energy() + soil.elastic_energy() <= e0);
    soil.check(&Bounds::default()).unwrap();
    // At 3 dt_crit, Verlet on the contact spring has a growing mode (|trace| = |2 − ω²dt²| > 2):
    // each contact pumps energy in, and the monitor must stop the run with `Unstable`.
    let (_, err) = stiff_pair(Some(3.0), 200_000);
    match err {
        Some(Error::Unstable { cause, .. }) => assert!(!cause.is_empty()),
        other => panic!("expected Unstable, got {other:?}"),
    }
}
