//! Sleeping grains (`engine::sleep`, off by default): a quiescent pile falls asleep and stays
//! within the creep bound of the exact run; a woken grain carries its whole force (against a
//! fresh evaluation of every pair); a hit grain wakes and the wake front spreads; a growth run
//! with sleeping resumes bit for bit and does not depend on the thread count.

use rootdem::engine::sleep::SleepConfig;
use rootdem::engine::timestep::{Stepping, choose_dt};
use rootdem::engine::{ContactLaw, Grains, Material, Soil, Walls};
use rootdem::root::RootConfig;
use rootdem::scenes::grow::file::{read_growth, write_growth};
use rootdem::scenes::grow::{GrowConfig, Growth};
use rootdem::scenes::soil_setup::PreparedSoil;

const R: f64 = 1e-3;

/// A hexagonal pile of disks of radius 1 mm, `nx` per even row and `ny` rows, resting on the
/// floor of a box that fits it, with gravity, after `settle` steps of the exact model.
fn pile(nx: usize, ny: usize, settle: usize) -> Soil {
    let (mut pos, mut radius) = (vec![], vec![]);
    for iy in 0..ny {
        let odd = iy % 2 == 1;
        for ix in 0..nx - odd as usize {
            let x = R + 2.0 * R * ix as f64 + if odd { R } else { 0.0 };
            pos.push([x, R + iy as f64 * 3f64.sqrt() * R]);
            radius.push(R);
        }
    }
    let n = pos.len();
    let m = Material::default();
    let g = Grains::new(pos, radius, vec![[0.0; 2]; n], vec![0.0; n], 0.0, &m).unwrap();
    let walls = Walls::open_box(2.0 * R * nx as f64);
    // The deck's law: the scenes' step counts (settling, sleeping, waking) were sized for its step.
    let law = ContactLaw::lammps_deck();
    let mut soil = Soil::new(g, m, law, Some(walls), Some([0.0, -9.81]), 0.2 * R);
    soil.dt = choose_dt(&soil.modes(), None, 0.1).unwrap();
    soil.prime();
    for _ in 0..settle {
        soil.step();
    }
    soil
}

fn sleep_on() -> SleepConfig {
    SleepConfig {
        enabled: true,
        ..Default::default()
    }
}

fn bits2(v: &[[f64; 2]]) -> Vec<[u64; 2]> {
    v.iter().map(|q| [q[0].to_bits(), q[1].to_bits()]).collect()
}

fn asleep(s: &Soil) -> Vec<bool> {
    s.sleep.as_ref().unwrap().asleep.clone()
}

fn touching(s: &Soil, i: usize, j: usize) -> bool {
    let (p, q) = (s.grains.pos[i], s.grains.pos[j]);
    let r = s.grains.radius[i] + s.grains.radius[j];
    (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) < r * r
}

/// A settled pile, quiet in the exact model (every grain slower than v_q over the window: the
/// premise, checked), falls asleep whole, and no grain strays from the exact run by more than
/// both runs may creep at v_q over the window, 2 v_q T.
#[test]
fn a_quiescent_pile_sleeps_and_stays_within_the_creep_bound() {
    let mut exact = pile(12, 10, 20_000);
    let mut sleepy = exact.clone();
    sleepy.set_sleep(sleep_on());
    let cfg = sleep_on();
    let steps = 2_000;
    let mut fastest: f64 = 0.0;
    for _ in 0..steps {
        exact.step();
        sleepy.step();
        fastest = fastest.max(exact.grains.max_speed());
    }
    assert!(
        fastest < cfg.quiet_speed_m_s,
        "premise: the pile must be quiet, fastest {fastest} m/s"
    );
    let n = sleepy.grains.len();
    assert_eq!(sleepy.sleep.as_ref().unwrap().sleeping, n, "all asleep");
    let bound = 2.0 * cfg.quiet_speed_m_s * steps as f64 * exact.dt;
    for i in 0..n {
        let (a, b) = (exact.grains.pos[i], sleepy.grains.pos[i]);
        let d = (a[0] - b[0]).hypot(a[1] - b[1]);
        assert!(
            d <= bound,
            "grain {i}: {d} m from the exact run, bound {bound} m"
        );
    }
}

/// When every sleeper is woken at once, each one's force and torque (the computed part plus
/// its frozen pairs) equal those of a fresh evaluation of every pair and wall at the frozen
/// state (no sleeping, zero velocities), to round-off of the summation order.
#[test]
fn a_woken_grain_carries_its_whole_force() {
    let mut s = pile(12, 10, 20_000);
    s.set_sleep(sleep_on());
    for _ in 0..100 {
        s.step();
    }
    let n = s.grains.len();
    assert_eq!(s.sleep.as_ref().unwrap().sleeping, n);
    let mut reference = s.clone();
    reference.sleep = None;
    reference.grains.vel_pred = vec![[0.0; 2]; n];
    reference.grains.omega_pred = vec![0.0; n];
    reference.compute_forces_with(false);
    s.set_pinned(vec![true; n]);
    s.step();
    assert!(asleep(&s).iter().all(|a| !a), "pinned grains wake");
    let g = &s.grains;
    let weight = g.mass[0] * 9.81;
    for i in 0..n {
        let (f, fr) = (g.force[i], reference.grains.force[i]);
        let df = (f[0] - fr[0]).hypot(f[1] - fr[1]);
        assert!(df < 1e-9 * weight, "grain {i}: {f:?} vs {fr:?}");
        let dt = (g.torque[i] - reference.grains.torque[i]).abs();
        assert!(dt < 1e-9 * weight * R, "grain {i} torque");
    }
}

/// A sleeping pile: one top grain woken and thrown down at 5 cm/s (faster than v_q) wakes every
/// grain it touches at the end of that step and nothing beyond 4 diameters; the wake front then
/// spreads.
#[test]
fn a_hit_grain_wakes_and_the_front_spreads() {
    let mut s = pile(12, 10, 20_000);
    s.set_sleep(sleep_on());
    for _ in 0..100 {
        s.step();
    }
    let n = s.grains.len();
    let top = (0..n)
        .max_by(|&a, &b| s.grains.pos[a][1].total_cmp(&s.grains.pos[b][1]))
        .unwrap();
    let mut pins = vec![false; n];
    pins[top] = true;
    s.set_pinned(pins);
    s.step();
    s.set_pinned(vec![false; n]);
    assert!(!asleep(&s)[top]);
    s.grains.vel[top] = [0.0, -0.05];
    s.step();
    let awake = asleep(&s).iter().filter(|a| !**a).count();
    let p = s.grains.pos[top];
    for j in 0..n {
        if j != top && touching(&s, top, j) {
            assert!(
                !asleep(&s)[j],
                "grain {j} touches the hit grain and must wake"
            );
        }
        let q = s.grains.pos[j];
        if (p[0] - q[0]).hypot(p[1] - q[1]) > 8.0 * R {
            assert!(asleep(&s)[j], "grain {j} is far and must still sleep");
        }
    }
    assert!(
        awake >= 3,
        "the hit grain and its neighbours are awake: {awake}"
    );
    for _ in 0..200 {
        s.step();
    }
    let later = asleep(&s).iter().filter(|a| !**a).count();
    assert!(
        later > awake,
        "the front spreads: {awake} then {later} awake"
    );
}

/// A root grown into a 30-column pile with sleeping on, its left columns thrown up at the start
/// (they wake their neighbours, land and fall asleep again during the run): a run written to a file and read back continues bit for bit like the run never
/// written, and a third copy stepped with the force loop on 2 threads equals both.
#[test]
fn growth_with_sleeping_resumes_bitwise_and_ignores_threads() {
    let soil = pile(30, 20, 10_000);
    let top = soil.grains.pos.iter().map(|p| p[1]).fold(0.0, f64::max);
    let prep = PreparedSoil {
        soil,
        surface_y_m: top + R,
        floor_y_m: 0.0,
        d_max_m: 2.0 * R,
        mean_diameter_m: 2.0 * R,
    };
    let cfg = GrowConfig {
        root: RootConfig {
            kb_n_m: 1e-5,
            growth_rate_m_s: 0.04,
            ..Default::default()
        },
        sleep: SleepConfig {
            root_margin_d: 2.0,
            ..sleep_on()
        },
        // The step the run's length (steps) was chosen at: thrown columns land and sleep.
        stepping: Stepping {
            dt_safety: 0.1,
            ..Stepping::default()
        },
        ..Default::default()
    };
    let mut g = Growth::from_prepared(prep, cfg).unwrap();
    // A disturbance far from the root: the left columns thrown up, to land, settle and sleep.
    for (p, v) in g.soil.grains.pos.iter().zip(g.soil.grains.vel.iter_mut()) {
        if p[0] < 12.0 * R {
            *v = [0.0, 0.03];
        }
    }
    g.advance(6_010).unwrap();
    let path = std::env::temp_dir().join(format!("rootdem-sleep-{}.h5", std::process::id()));
    let round_trip = |g: &Growth| {
        write_growth(&path, g, &Vec::new(), &Vec::new()).unwrap();
        let back = read_growth(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        back
    };
    let mut resumed = round_trip(&g);
    let mut threaded = g.clone();
    threaded.soil.force_threads = 2;
    assert!(g.soil.neighbors.len() > 2 * rootdem::engine::contacts::PAIR_CHUNK);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut sleeping_seen = (usize::MAX, 0);
    for _ in 0..6 {
        g.advance(1_003).unwrap();
        // Written and read again at steps that are no multiple of K (quiet counts half full).
        resumed.advance(1_003).unwrap();
        resumed = round_trip(&resumed);
        pool.install(|| threaded.advance(1_003).unwrap());
        let asleep_now = g.soil.sleep.as_ref().unwrap().sleeping;
        sleeping_seen = (
            sleeping_seen.0.min(asleep_now),
            sleeping_seen.1.max(asleep_now),
        );
    }
    for (other, what) in [(&resumed, "resumed"), (&threaded, "2 threads")] {
        let same = |a: &[[f64; 2]], b: &[[f64; 2]], field: &str| {
            let first = (0..a.len()).find(|&i| bits2(&a[i..=i]) != bits2(&b[i..=i]));
            assert!(
                first.is_none(),
                "{what}: {field} differs first at {first:?}"
            );
        };
        same(&g.soil.grains.pos, &other.soil.grains.pos, "position");
        same(&g.soil.grains.vel, &other.soil.grains.vel, "velocity");
        same(&g.root.center, &other.root.center, "root centre");
        assert!(asleep(&g.soil) == asleep(&other.soil), "{what}: asleep");
        assert_eq!(
            g.energy_account.dissipated_j.to_bits(),
            other.energy_account.dissipated_j.to_bits(),
            "{what}: dissipated energy"
        );
    }
    let n = g.soil.grains.len();
    let wakes = g.soil.sleep.as_ref().unwrap().wakes;
    assert!(
        sleeping_seen.1 > 0 && sleeping_seen.0 < n && wakes > 0,
        "the run must exercise sleeping and waking: asleep {sleeping_seen:?} of {n}, {wakes} wakes"
    );
}

/// Renumbering the grains in space order (done for sleeping runs) changes no force: each grain's
/// force and torque after it equal the same grain's before it (to round-off of the summation
/// order), and every touching pair keeps its tangential history.
#[test]
fn spatial_renumbering_leaves_forces_and_histories_unchanged() {
    let mut before = pile(12, 10, 3_000);
    before.grains.vel[5] = [0.02, 0.0];
    for _ in 0..200 {
        before.step();
    }
    let mut after = before.clone();
    let order = after.reorder_spatially(2.0 * R);
    assert!(
        order.iter().enumerate().any(|(k, &i)| k != i),
        "a new order"
    );
    before.compute_forces_with(false);
    after.compute_forces_with(false);
    let weight = before.grains.mass[0] * 9.81;
    let mut sheared = 0;
    for (k, &i) in order.iter().enumerate() {
        let (f, fb) = (after.grains.force[k], before.grains.force[i]);
        assert!(
            (f[0] - fb[0]).hypot(f[1] - fb[1]) < 1e-9 * weight,
            "grain {i}"
        );
        assert!((after.grains.torque[k] - before.grains.torque[i]).abs() < 1e-9 * weight * R);
    }
    let new_of: std::collections::HashMap<usize, usize> =
        order.iter().enumerate().map(|(k, &i)| (i, k)).collect();
    let nb = &before.neighbors;
    for p in 0..nb.len() {
        let (i, j) = (nb.first[p] as usize, nb.second[p] as usize);
        if !touching(&before, i, j) {
            continue;
        }
        let (a, b) = (new_of[&i].min(new_of[&j]), new_of[&i].max(new_of[&j]));
        let na = &after.neighbors;
        let q = (0..na.len())
            .find(|&q| na.first[q] as usize == a && na.second[q] as usize == b)
            .expect("touching pair listed after the renumbering");
        assert_eq!(na.shear[q].to_bits(), nb.shear[p].to_bits());
        sheared += (nb.shear[p] != 0.0) as usize;
    }
    assert!(sheared > 0, "some histories are not zero");
}
