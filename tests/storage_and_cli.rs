//! Packing files, exact reload, determinism, and refusal of bad input by the CLI.

mod common;

use common::{rootdem, tmpdir};
use rootdem::scenes::deposit::{Deposit, DepositConfig};
use rootdem::storage::soil_file::{open_checked, read_soil, write_header, write_soil};

fn small_deposit(seed: u64) -> Deposit {
    let cfg = DepositConfig {
        grains: 120,
        seed,
        ..Default::default()
    };
    let mut d = Deposit::new(cfg).unwrap();
    d.run(|_| {}).unwrap();
    d
}

fn bits(v: &[[f64; 2]]) -> Vec<u64> {
    v.iter()
        .flat_map(|p| [p[0].to_bits(), p[1].to_bits()])
        .collect()
}

#[test]
fn same_seed_gives_bitwise_identical_packings_and_other_seeds_differ() {
    let a = small_deposit(3);
    let b = small_deposit(3);
    let c = small_deposit(4);
    assert_eq!(bits(&a.soil.grains.pos), bits(&b.soil.grains.pos));
    assert_eq!(a.soil.step, b.soil.step);
    assert_ne!(bits(&a.soil.grains.pos), bits(&c.soil.grains.pos));
}

#[test]
fn deposit_settles_to_a_dense_packing() {
    let d = small_deposit(5);
    let s = d.stats();
    // Random packings of polydisperse disks lie between ~0.78 (loose) and ~0.86 (dense).
    assert!(
        s.packing_fraction > 0.75 && s.packing_fraction < 0.88,
        "Φ = {}",
        s.packing_fraction
    );
    assert!(d.soil.grains.max_speed() < d.config.settle.max_speed_m_s);
    // A settled packing carries its weight: floor reaction equals total weight within 1%.
    let weight: f64 = d.soil.grains.mass.iter().sum::<f64>() * 9.81;
    let net: f64 = d.soil.grains.force.iter().map(|f| f[1]).sum();
    assert!(
        net.abs() < 0.01 * weight,
        "net vertical force {net} vs weight {weight}"
    );
}

#[test]
fn packing_file_reloads_exactly_and_continues_bitwise() {
    let dir = tmpdir("reload");
    let path = dir.join("p.h5");
    let mut d = small_deposit(7);
    // Disturb it so velocities, histories and forces are all non-trivial.
    for v in d.soil.grains.vel.iter_mut() {
        v[0] += 0.01;
    }
    for _ in 0..500 {
        d.soil.step();
    }
    rootdem::storage::atomic::write_hdf5_atomically(&path, |f| {
        write_header(f, "state")?;
        write_soil(f, &d.soil)
    })
    .unwrap();
    let file = open_checked(&path, &["state"]).unwrap();
    let mut loaded = read_soil(&file, &path).unwrap();
    assert_eq!(bits(&loaded.grains.pos), bits(&d.soil.grains.pos));
    assert_eq!(bits(&loaded.grains.force), bits(&d.soil.grains.force));
    assert_eq!(loaded.time.to_bits(), d.soil.time.to_bits());
    for _ in 0..3000 {
        d.soil.step();
        loaded.step();
    }
    assert_eq!(bits(&loaded.grains.pos), bits(&d.soil.grains.pos));
    assert_eq!(bits(&loaded.grains.vel), bits(&d.soil.grains.vel));
    let om = |s: &rootdem::engine::Soil| {
        s.grains
            .omega
            .iter()
            .map(|w| w.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(om(&loaded), om(&d.soil));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_refused_with_exit_code_2_and_no_output() {
    let dir = tmpdir("badinput");
    let out = dir.join("out.h5");
    let out_s = out.to_str().unwrap();
    let cases: Vec<(&str, &str, &str)> = vec![
        // (config text, expected field in message, description)
        ("grains = 0", "grains", "zero count"),
        ("d_min_m = 0.005", "d_min_m", "d_min > d_max"),
        ("d_max_m = -0.004", "d_max_m", "negative diameter"),
        (
            "[contact]\nrestitution = 1.5",
            "restitution",
            "restitution above 1",
        ),
        (
            "[contact]\nrestitution = 0.0",
            "restitution",
            "restitution zero",
        ),
        (
            "[contact]\nkn_n_per_m = -1.0",
            "kn_n_per_m",
            "negative stiffness",
        ),
        ("grian = 5", "grian", "unknown key"),
        ("gap_m = 0.003", "gap_m", "gap larger than d_min"),
        ("dt_s = 1.0", "dt_s", "dt above the stable bound"),
    ];
    for (text, field, what) in cases {
        let cfg = dir.join("c.toml");
        std::fs::write(&cfg, text).unwrap();
        let (code, err) = rootdem(
            &["deposit", "--config", cfg.to_str().unwrap(), "--out", out_s],
            &dir,
        );
        assert_eq!(code, 2, "{what}: exit code {code}, stderr {err}");
        assert!(
            err.contains(field),
            "{what}: message does not name {field}: {err}"
        );
        assert_eq!(
            err.trim().lines().count(),
            1,
            "{what}: not a one-line error: {err}"
        );
        assert!(!out.exists(), "{what}: output left behind");
    }
    let (code, err) = rootdem(&["deposit", "--grains", "0", "--out", out_s], &dir);
    assert_eq!(code, 2, "{err}");
    // A foreign HDF5 file and a non-HDF5 file as a scene's packing.
    let foreign = dir.join("foreign.h5");
    hdf5::File::create(&foreign)
        .unwrap()
        .create_group("x")
        .unwrap();
    std::fs::write(dir.join("junk.h5"), b"not hdf5 at all").unwrap();
    for (pk, msg) in [
        ("foreign.h5", "not a rootdem file"),
        ("junk.h5", "not a readable HDF5"),
        ("missing.h5", "no such file"),
    ] {
        let scene = dir.join("s.toml");
        std::fs::write(&scene, format!("duration_s = 0.001\npacking = \"{pk}\"\n")).unwrap();
        let (code, err) = rootdem(&["simulate", scene.to_str().unwrap(), "--out", out_s], &dir);
        assert_eq!(code, 2, "{pk}: {err}");
        assert!(err.contains(msg), "{pk}: {err}");
        assert!(!out.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn simulate_writes_a_time_series_readable_as_plain_hdf5() {
    let dir = tmpdir("simulate");
    let scene = dir.join("drop.toml");
    std::fs::write(
        &scene,
        "duration_s = 0.02\ngravity_m_s2 = [0.0, -9.81]\n[walls]\nbottom_y_m = 0.0\n[[grain]]\nposition_m = [0.0, 0.01]\nradius_m = 0.001\n[output]\nseries_interval_s = 0.001\n",
    )
    .unwrap();
    let out = dir.join("s.h5");
    let (code, err) = rootdem(
        &[
            "simulate",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &dir,
    );
    assert_eq!(code, 0, "{err}");
    let f = hdf5::File::open(&out).unwrap();
    let t: Vec<f64> = f.dataset("time_series/time").unwrap().read_raw().unwrap();
    let p: Vec<f64> = f
        .dataset("time_series/position")
        .unwrap()
        .read_raw()
        .unwrap();
    assert_eq!(t.len(), 21);
    // Free fall from 10 mm: the grain touches the floor (y = r = 1 mm) at t = sqrt(2·9 mm/g) ≈ 42.8 ms,
    // so at 20 ms it is still in free fall: y = 0.01 − g t²/2.
    let y_end = p[2 * 20 + 1];
    let expect = 0.01 - 0.5 * 9.81 * t[20] * t[20];
    assert!((y_end - expect).abs() < 1e-9, "y {y_end} vs {expect}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Friction during the fall controls the packing fraction: frictionless grains slide into
/// denser arrangements, very frictional ones lock into arches. Φ must fall from dense to loose.
#[test]
fn protocols_order_the_packing_fraction() {
    let phi: Vec<f64> = ["dense", "medium", "loose"]
        .iter()
        .map(|p| {
            let cfg = DepositConfig {
                grains: 400,
                seed: 11,
                protocol: p.to_string(),
                ..Default::default()
            };
            let mut d = Deposit::new(cfg).unwrap();
            d.run(|_| {}).unwrap();
            d.stats().packing_fraction
        })
        .collect();
    assert!(
        phi[0] > phi[1] && phi[1] > phi[2],
        "Φ dense/medium/loose = {phi:?}"
    );
    assert!(phi[0] - phi[2] > 0.015, "Φ span {phi:?}");
}

#[test]
fn root_commands_refuse_bad_input_naming_the_field() {
    let dir = tmpdir("rootcli");
    let pack = dir.join("p.h5");
    let d = small_deposit(9);
    rootdem::storage::packing_file::write_packing(&pack, &d.soil, &Vec::new(), &Vec::new(), "test")
        .unwrap();
    let p = pack.to_str().unwrap();
    let out = dir.join("o.h5");
    let o = out.to_str().unwrap();
    // A start below the floor (the box is a few cm deep).
    let deep = dir.join("deep.toml");
    std::fs::write(&deep, "start_depth_m = 1.0\n").unwrap();
    let deep = deep.to_str().unwrap();
    // β must exceed R_r/R_min (the gap must leave every grain an inner radius); K_b must be > 0.
    let cases: [(&[&str], &str); 5] = [
        (&["grow", p, "--config", deep, "--out", o], "start_depth_m"),
        (&["grow", p, "--beta", "0.2", "--out", o], "root.beta"),
        (&["grow", p, "--kb=-1", "--out", o], "root.kb_n_m"),
        (
            &["penetrate", p, "--beta", "0.2", "--out", o],
            "penetration.beta",
        ),
        (&["grow", "missing.h5", "--out", o], "no such file"),
    ];
    for (args, field) in cases {
        let (code, err) = rootdem(args, &dir);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(field), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}: output left behind");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
