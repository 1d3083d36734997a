//! The grain-grain force kernel against a brute-force reference, and the parallel force loop
//! against the one-thread loop: both bit for bit.
//!
//! The reference visits every pair (i < j) of the soil in lexicographic order, applies the
//! contact law and adds each touching pair's force to its two grains at once, then sweeps every
//! grain past every wall. That is the definition of the force sum (each grain's terms in
//! increasing pair order); the kernel's neighbour list, per-pair tables, blocks, SIMD lanes,
//! wall lists and thread partition must all reproduce it exactly.

mod common;

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::{Rng, SeedableRng};
use rootdem::engine::contacts::PREFETCH_FROM_GRAINS;
use rootdem::engine::timestep::choose_dt;
use rootdem::engine::{ContactLaw, Grains, Material, Soil, Walls};
use rootdem::ensemble::Job;
use rootdem::ensemble::exec::run;
use rootdem::ensemble::runners::Runners;
use std::collections::HashMap;

fn uni(rng: &mut Xoshiro256PlusPlus) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// A jittered triangular lattice of `nx` × `ny` disks (radius 0.99-1.01 mm at pitch 2 mm, so
/// some neighbours overlap), random velocities and spins, in a box open at the top, with gravity:
/// it expands, collides and rebuilds its list during the run.
fn lattice_soil(nx: usize, ny: usize, seed: u64) -> Soil {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let pitch = 2e-3;
    let (mut pos, mut radius, mut vel, mut omega) = (vec![], vec![], vec![], vec![]);
    for iy in 0..ny {
        for ix in 0..nx {
            let shift = if iy % 2 == 1 { 0.5 * pitch } else { 0.0 };
            let x = (ix as f64 + 0.75) * pitch + shift + 1e-4 * (uni(&mut rng) - 0.5);
            let y = (iy as f64 * 0.87 + 0.6) * pitch + 1e-4 * (uni(&mut rng) - 0.5);
            pos.push([x, y]);
            radius.push(0.99e-3 + 0.02e-3 * uni(&mut rng));
            vel.push([0.05 * (uni(&mut rng) - 0.5), 0.05 * (uni(&mut rng) - 0.5)]);
            omega.push(20.0 * (uni(&mut rng) - 0.5));
        }
    }
    let m = Material::default();
    let g = Grains::new(pos, radius, vel, omega, 0.0, &m).unwrap();
    let walls = Walls::open_box((nx as f64 + 1.5) * pitch);
    let mut soil = Soil::new(
        g,
        m,
        ContactLaw::default(),
        Some(walls),
        Some([0.0, -9.81]),
        2e-4,
    );
    soil.dt = choose_dt(&soil.modes(), None, 0.1).unwrap();
    soil.prime();
    soil
}

/// Forces, torques, pair and wall histories and dissipated energy of one force evaluation on
/// the state of `s` (after its drift), by brute force over all pairs and then all walls.
struct Reference {
    force: Vec<[f64; 2]>,
    torque: Vec<f64>,
    shear: HashMap<(u32, u32), f64>,
    wall_shear: Vec<[f64; 4]>,
    dissipated: f64,
}

fn reference(s: &Soil) -> Reference {
    let g = &s.grains;
    let law = s.law.coefficients();
    let n = g.len();
    let mut shear: HashMap<(u32, u32), f64> = HashMap::new();
    for k in 0..s.neighbors.len() {
        shear.insert(
            (s.neighbors.first[k], s.neighbors.second[k]),
            s.neighbors.shear[k],
        );
    }
    let [gx, gy] = s.gravity.unwrap_or([0.0, 0.0]);
    let mut grains = g.clone();
    for i in 0..n {
        grains.force[i] = [g.mass[i] * gx, g.mass[i] * gy];
        grains.torque[i] = 0.0;
    }
    let (pos, vel, omega) = (&g.pos, &g.vel_pred, &g.omega_pred);
    // A listed pair's gap is below two skins (one at the build, half a skin of motion per
    // grain since): farther pairs cannot hold a history, and skip the lookup.
    let listed_gap = 4.0 * s.neighbors.skin_m;
    let mut dissipated = 0.0;
    for i in 0..n {
        for j in i + 1..n {
            let key = (i as u32, j as u32);
            let dx = pos[j][0] - pos[i][0];
            let dy = pos[j][1] - pos[i][1];
            let (ri, rj) = (g.radius[i], g.radius[j]);
            let rsum = ri + rj;
            let d2 = dx * dx + dy * dy;
            if d2 >= rsum * rsum {
                let far = d2 >= (rsum + listed_gap) * (rsum + listed_gap);
                if let Some(h) = shear.get_mut(&key).filter(|_| !far) {
                    dissipated += 0.5 * law.kt * *h * *h;
                    *h = 0.0;
                }
                continue;
            }
            let d = d2.sqrt();
            let inv_d = 1.0 / d;
            let (nx, ny) = (dx * inv_d, dy * inv_d);
            let dvx = vel[j][0] - vel[i][0];
            let dvy = vel[j][1] - vel[i][1];
            let vn = dvx * nx + dvy * ny;
            let vt = -dvx * ny + dvy * nx - (omega[i] * ri + omega[j] * rj);
            let (mi, mj) = (g.mass[i], g.mass[j]);
            let sqrt_meff = (mi * mj / (mi + mj)).sqrt();
            let h = shear
                .get_mut(&key)
                .expect("a touching pair missing from the neighbour list");
            let (fn_, ft, de) = law.force(rsum - d, vn, vt, sqrt_meff, h, s.dt);
            dissipated += de;
            let fx = fn_ * nx - ft * ny;
            let fy = fn_ * ny + ft * nx;
            grains.force[j][0] += fx;
            grains.force[j][1] += fy;
            grains.force[i][0] -= fx;
            grains.force[i][1] -= fy;
            grains.torque[i] -= ri * ft;
            grains.torque[j] -= rj * ft;
        }
    }
    let mut wall_shear = s.wall_shear.clone();
    if let Some(w) = &s.walls {
        dissipated += w.add_forces(&mut grains, &mut wall_shear, &law, s.dt);
    }
    Reference {
        force: grains.force,
        torque: grains.torque,
        shear,
        wall_shear,
        dissipated,
    }
}

fn bits2(v: &[[f64; 2]]) -> Vec<[u64; 2]> {
    v.iter().map(|a| [a[0].to_bits(), a[1].to_bits()]).collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|a| a.to_bits()).collect()
}

#[test]
fn kernel_equals_brute_force_bitwise() {
    for account in [false, true] {
        let mut soil = lattice_soil(24, 20, 7);
        soil.account_energy = account;
        let (mut compared, builds_before) = (0, soil.neighbors.builds);
        for step in 0..600 {
            if step % 75 == 74 {
                soil.kick_drift();
                let r = reference(&soil);
                // Enough contacts for the comparison to mean something.
                assert!(
                    soil.contact_count() > 50,
                    "{} contacts",
                    soil.contact_count()
                );
                soil.compute_forces();
                soil.kick();
                assert_eq!(bits2(&soil.grains.force), bits2(&r.force), "step {step}");
                assert_eq!(bits(&soil.grains.torque), bits(&r.torque), "step {step}");
                for k in 0..soil.neighbors.len() {
                    let key = (soil.neighbors.first[k], soil.neighbors.second[k]);
                    // A pair new to a list rebuilt in this evaluation was not touching.
                    let want = r.shear.get(&key).copied().unwrap_or(0.0);
                    assert_eq!(soil.neighbors.shear[k].to_bits(), want.to_bits());
                }
                let ws: Vec<u64> = soil
                    .wall_shear
                    .iter()
                    .flatten()
                    .map(|x| x.to_bits())
                    .collect();
                let wr: Vec<u64> = r.wall_shear.iter().flatten().map(|x| x.to_bits()).collect();
                assert_eq!(ws, wr, "wall histories at step {step}");
                if account {
                    assert_eq!(soil.last_dissipated_j.to_bits(), r.dissipated.to_bits());
                }
                compared += 1;
            } else {
                soil.step();
            }
        }
        assert_eq!(compared, 8);
        // The run must have exercised list rebuilds, contacts and wall contacts.
        assert!(soil.neighbors.builds > builds_before + 1, "no list rebuild");
        assert!(soil.wall_shear.iter().flatten().any(|&h| h != 0.0));
    }
}

/// Beyond [`PREFETCH_FROM_GRAINS`] grains the pair pass prefetches the second grains' state: a
/// hint that must change nothing. One and two threads against brute force on 33 124 grains.
#[test]
fn prefetching_kernel_equals_brute_force_bitwise() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut soil = lattice_soil(182, 182, 5);
    assert!(soil.grains.len() >= PREFETCH_FROM_GRAINS);
    for _ in 0..20 {
        soil.step();
    }
    soil.kick_drift();
    let r = reference(&soil);
    for threads in [1, 2] {
        let mut s = soil.clone();
        s.force_threads = threads;
        pool.install(|| s.compute_forces());
        // More than one contact per grain: most grains' forces are sums of contacts.
        assert!(s.contact_count() > s.grains.len(), "{}", s.contact_count());
        assert_eq!(bits2(&s.grains.force), bits2(&r.force), "{threads} threads");
        assert_eq!(bits(&s.grains.torque), bits(&r.torque), "{threads} threads");
    }
}

/// The split force loop and grain updates (2 and 3 shares, plain steps and fused ones) give the
/// one-thread run's bits.
#[test]
fn parallel_force_loop_is_bitwise_the_serial_one() {
    let mut serial = lattice_soil(60, 50, 11);
    serial.account_energy = true;
    assert!(serial.neighbors.len() > 2 * rootdem::engine::contacts::PAIR_CHUNK);
    let start = serial.clone();
    for _ in 0..300 {
        serial.step();
    }
    for threads in [2, 3] {
        for fused in [false, true] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut parallel = start.clone();
            parallel.force_threads = threads;
            pool.install(|| match fused {
                true => parallel.steps(300),
                false => (0..300).for_each(|_| parallel.step()),
            });
            let what = format!("{threads} threads, fused {fused}");
            assert_eq!(
                bits2(&serial.grains.pos),
                bits2(&parallel.grains.pos),
                "{what}"
            );
            assert_eq!(
                bits2(&serial.grains.vel),
                bits2(&parallel.grains.vel),
                "{what}"
            );
            assert_eq!(
                bits(&serial.grains.omega),
                bits(&parallel.grains.omega),
                "{what}"
            );
            assert_eq!(
                bits(&serial.neighbors.shear),
                bits(&parallel.neighbors.shear),
                "{what}"
            );
            assert_eq!(
                serial.last_dissipated_j.to_bits(),
                parallel.last_dissipated_j.to_bits(),
                "{what}"
            );
            // Split every step (who ran each share depends on the scheduler, the bits do not;
            // that helpers do run shares is engine::crew's unit test).
            let (passes, _) = parallel.crew_counts().expect("split");
            assert!(passes >= 300, "{what}: {passes} passes");
        }
    }
    assert!(serial.neighbors.builds > 1);
}

/// At the tail of an ensemble (fewer runs active than threads) the idle worker helps the active
/// run's force loop, and every result file is bitwise the one-thread run's. Two 300-grain
/// deposits (~660 pairs, enough to split): the dense one settles first (about 60 % of the
/// loose one's steps), then the loose one runs alone with help.
#[test]
fn idle_workers_help_at_the_tail_with_bitwise_the_same_results() {
    const JOB: &str =
        "[ensemble]\nseeds = [1]\nprotocols = [\"dense\", \"loose\"]\n[deposit]\ngrains = 300\n";
    // The loose deposit's tail (~10^5 steps) was split at least in the first timing probe (8
    // evaluations; all of them where splitting is faster).
    let (one, _) = helped_on_two_threads(JOB, "tail", 2);
    // `[run] tail_help = false` (for timing the help) offers none, with the same results.
    let off_text = format!("{JOB}[run]\ntail_help = false\n");
    let off_job = Job::parse(&off_text).unwrap();
    let off = common::tmpdir("tail-off");
    let r3 = run(
        &off_job,
        &off_text,
        &Runners::builtin(),
        &common::opts(&off, 2),
    )
    .unwrap();
    assert_eq!((r3.done, r3.helped_force_evaluations), (2, 0));
    assert_eq!(
        common::folder_fingerprint(&one),
        common::folder_fingerprint(&off)
    );
}

/// [`Soil::steps`] fuses each step's closing kick with the next step's kick-drift: it must give
/// bitwise the state of the same number of plain steps, in any chunking, with gravity only and
/// with a deposition drag (the body forces the fused pass writes), across list rebuilds.
#[test]
fn fused_steps_equal_plain_steps_bitwise() {
    for drag_per_s in [0.0, 5.0] {
        let mut plain = lattice_soil(30, 20, 5);
        plain.drag_per_s = drag_per_s;
        plain.account_energy = true;
        let mut fused = plain.clone();
        let chunks = [1u64, 0, 7, 150, 2, 240];
        for _ in 0..chunks.iter().sum::<u64>() {
            plain.step();
        }
        for n in chunks {
            fused.steps(n);
        }
        let (a, b) = (&plain.grains, &fused.grains);
        assert_eq!(bits2(&a.pos), bits2(&b.pos), "drag {drag_per_s}");
        assert_eq!(bits2(&a.vel), bits2(&b.vel), "drag {drag_per_s}");
        assert_eq!(bits2(&a.vel_pred), bits2(&b.vel_pred));
        assert_eq!(bits(&a.omega), bits(&b.omega));
        assert_eq!(bits(&a.omega_pred), bits(&b.omega_pred));
        assert_eq!(bits2(&a.force), bits2(&b.force));
        assert_eq!(bits(&plain.neighbors.shear), bits(&fused.neighbors.shear));
        assert_eq!(plain.time.to_bits(), fused.time.to_bits());
        assert_eq!(
            (plain.step, plain.neighbors.builds),
            (fused.step, fused.neighbors.builds)
        );
        assert_eq!(
            plain.last_dissipated_j.to_bits(),
            fused.last_dissipated_j.to_bits()
        );
        assert!(plain.neighbors.builds > 1, "the run must rebuild its list");
    }
}

/// A job with fewer runs than threads keeps its threads while the tail help is on: one
/// 300-grain deposit on 2 threads is helped from its start (at least the 8 timed split probes of
/// the first cycle), with the one-thread run's bits.
#[test]
fn a_single_run_on_two_threads_is_helped() {
    const JOB: &str = "[ensemble]\nseeds = [1]\nprotocols = [\"dense\"]\n[deposit]\ngrains = 300\n";
    helped_on_two_threads(JOB, "single", 1);
}

/// Runs `job_text` on 1 and on 2 threads: both do its `runs`, the 2-thread run is helped in at
/// least 8 force evaluations (the first cycle's timed split probes), the 1-thread one in none,
/// and every result file is the same. Returns the two folders.
fn helped_on_two_threads(
    job_text: &str,
    tag: &str,
    runs: usize,
) -> (common::TestDir, common::TestDir) {
    let job = Job::parse(job_text).unwrap();
    let one = common::tmpdir(&format!("{tag}-one"));
    let two = common::tmpdir(&format!("{tag}-two"));
    let r1 = run(&job, job_text, &Runners::builtin(), &common::opts(&one, 1)).unwrap();
    let r2 = run(&job, job_text, &Runners::builtin(), &common::opts(&two, 2)).unwrap();
    assert_eq!((r1.done, r2.done), (runs, runs));
    assert_eq!(r1.helped_force_evaluations, 0);
    assert!(
        r2.helped_force_evaluations >= 8,
        "helped {} force evaluations",
        r2.helped_force_evaluations
    );
    assert_eq!(
        common::folder_fingerprint(&one),
        common::folder_fingerprint(&two)
    );
    (one, two)
}
