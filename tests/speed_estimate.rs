//! `rootdem check` prices a job at the speed `rootdem bench` stored for this host, or says it
//! uses the default.

mod common;
use common::tmpdir;

fn estimate_line(speed_file: &std::path::Path, dir: &std::path::Path) -> String {
    let out = common::command(common::BIN)
        .args(["check", "job.toml"])
        .env("ROOTDEM_SPEED_FILE", speed_file)
        .current_dir(dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    text.lines()
        .find(|l| l.starts_with("estimated cost"))
        .unwrap()
        .to_string()
}

/// Particle-steps/s per core the estimate line prices at.
fn rate(line: &str) -> f64 {
    let at = line.find(" particle-steps/s per core").unwrap();
    line[..at].rsplit(' ').next().unwrap().parse().unwrap()
}

#[test]
fn check_uses_the_stored_speed_of_this_host() {
    let dir = tmpdir("speed");
    std::fs::write(
        dir.join("job.toml"),
        "[ensemble]\nseeds = [1]\nprotocols = ['dense']\n[deposit]\ngrains = 300\n",
    )
    .unwrap();
    let file = dir.join("speed.json");
    let default = estimate_line(&file, &dir);
    assert!(default.contains("default"), "{default}");
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    let host = host.trim();
    // Twice the default's soil-only figure (3e7 × 1.29 for a root): twice the rate.
    std::fs::write(&file, stored(2.0 * 3.0e7 * 1.29, None, host)).unwrap();
    let measured = estimate_line(&file, &dir);
    assert!(measured.contains("measured"), "{measured}");
    let ratio = rate(&measured) / rate(&default);
    assert!((ratio - 2.0).abs() < 0.02, "{default}\n{measured}");
    // With the all-cores figure stored (half the one-thread one here), that one prices.
    let loaded = stored(2.0 * 3.0e7 * 1.29, Some((3.0e7 * 1.29, 2)), host);
    std::fs::write(&file, loaded).unwrap();
    let busy = estimate_line(&file, &dir);
    assert!(busy.contains("2 cores busy"), "{busy}");
    let ratio = rate(&busy) / rate(&default);
    assert!((ratio - 1.0).abs() < 0.01, "{default}\n{busy}");
    // Another host's figure is not this machine's.
    std::fs::write(&file, stored(1e9, None, "elsewhere-0")).unwrap();
    assert!(estimate_line(&file, &dir).contains("default"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Packings and penetration tests are priced at the stored soil-only figure, growths at it over
/// the cost of a root (1.29 soil steps per growth step): the estimate's core time is the listed
/// runs' particle-steps summed that way (an H-only job was priced 1.29× long when every run
/// counted as a growth).
#[test]
fn check_prices_each_kind_of_run_at_its_own_rate() {
    let dir = tmpdir("speed-kinds");
    std::fs::write(
        dir.join("job.toml"),
        "[ensemble]\nseeds = [1]\nprotocols = ['dense']\nbeta = [1.54]\nkb_n_m = [1e-4]\n[deposit]\ngrains = 300\n",
    )
    .unwrap();
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    let file = dir.join("speed.json");
    // A slow soil figure, so the job's core-hours print with three or more digits.
    let soil = 1.0e3;
    std::fs::write(&file, stored(soil, None, host.trim())).unwrap();
    let out = common::command(common::BIN)
        .args(["check", "job.toml"])
        .env("ROOTDEM_SPEED_FILE", &file)
        .current_dir(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let (mut growth, mut other) = (0.0, 0.0);
    for l in text
        .lines()
        .filter(|l| l.contains(" particle-steps") && l.starts_with("  "))
    {
        let w: Vec<&str> = l.split_whitespace().collect();
        let cost: f64 = w[2].parse().unwrap();
        if w[1] == "growth" {
            growth += cost
        } else {
            other += cost
        }
    }
    assert!(growth > 0.0 && other > 0.0, "{text}");
    let expected_h = (growth * 1.29 / soil + other / soil) / 3600.0;
    let line = text
        .lines()
        .find(|l| l.starts_with("estimated cost"))
        .unwrap();
    let at = line.find(" core-hours)").unwrap();
    let hours: f64 = line[..at].rsplit('(').next().unwrap().parse().unwrap();
    // The listing's costs carry 3 digits: within 1 %, while all-growth pricing is off by more.
    let all_growth_h = (growth + other) * 1.29 / soil / 3600.0;
    assert!((all_growth_h / expected_h - 1.0).abs() > 0.02, "{text}");
    assert!(
        (hours / expected_h - 1.0).abs() < 0.01,
        "{hours} vs {expected_h}: {line}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A speed file as `rootdem bench --store` writes it: the one-thread figure and, if given, the
/// per-core figure with that many cores busy.
fn stored(one_thread: f64, loaded: Option<(f64, usize)>, host: &str) -> String {
    let loaded = loaded.map_or(String::new(), |(r, n)| {
        format!("\"loaded_per_core_particle_steps_per_s\": {r}, \"cores\": {n}, ")
    });
    format!(
        "{{\"dense_particle_steps_per_s\": {one_thread}, {loaded}\"host\": \"{host}\", \"measured_unix_s\": 0, \"version\": \"t\"}}"
    )
}

/// `rootdem bench` stores this machine's speed only when asked (`--store`): a figure measured
/// under load once made `check` price the demo at 32 min.
#[test]
fn bench_stores_the_speed_only_with_store() {
    let dir = tmpdir("bench-store");
    // 16 touching 2 mm disks on a square lattice in a 0.05 m box (atom_style sphere lines).
    let atoms: Vec<String> = (0..16)
        .map(|i| {
            let (x, y) = (
                0.01 + 0.002 * (i % 4) as f64,
                0.001 + 0.002 * (i / 4) as f64,
            );
            format!("{} 1 0.002 2600 {x} {y} 0", i + 1)
        })
        .collect();
    std::fs::write(
        dir.join("a.data"),
        format!(
            "LAMMPS data file\n\n16 atoms\n1 atom types\n\n0 0.05 xlo xhi\n0 0.05 ylo yhi\n-0.002 0.002 zlo zhi\n\nAtoms # sphere\n\n{}\n",
            atoms.join("\n")
        ),
    )
    .unwrap();
    let file = dir.join("speed.json");
    let bench = |extra: &[&str]| {
        let out = common::command(common::BIN)
            .args([
                "bench",
                "--data",
                "a.data",
                "--steps",
                "50",
                "--repeats",
                "1",
            ])
            .args(extra)
            .env("ROOTDEM_SPEED_FILE", &file)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{out:?}");
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    assert!(bench(&[]).contains("not stored"));
    assert!(!file.exists(), "bench without --store wrote the speed file");
    let said = bench(&["--store"]);
    assert!(said.contains("stored for `rootdem check`"), "{said}");
    assert!(said.contains("cores busy"), "{said}");
    let stored: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let cores = std::thread::available_parallelism().unwrap().get() as u64;
    assert_eq!(stored["cores"].as_u64(), Some(cores), "{stored}");
    for k in [
        "dense_particle_steps_per_s",
        "loaded_per_core_particle_steps_per_s",
    ] {
        assert!(stored[k].as_f64().is_some_and(|r| r > 0.0), "{k}: {stored}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The plan prices a growth at the step its root sets: with a fixed λ below the automatic one
/// the joints' modes shorten the step, and the estimate grows by the same factor as the steps a
/// growth actually takes (its `dt` from the scene's own choice of the stiffest mode). Equal
/// disks, so the plan's lightest grain (a d_min one) is the scene's.
#[test]
fn growth_cost_follows_the_step_the_root_sets() {
    use rootdem::ensemble::Job;
    use rootdem::ensemble::plan::{growth_cost, packing_cost};
    use rootdem::scenes::grow::Growth;
    use rootdem::scenes::soil_setup::PreparedSoil;
    let r = 1.5e-3;
    let kb = 1e-4;
    let mut priced = Vec::new();
    for lambda in ["'auto'", "1.0", "8.0", "64.0", "1e6"] {
        let job = Job::parse(&format!(
            "[ensemble]\nseeds = [1]\nprotocols = ['dense']\nbeta = [1.54]\nkb_n_m = [{kb}]\n\
             [deposit]\ngrains = 300\nd_min_m = 0.003\nd_max_m = 0.003\n\
             [root]\ninertia_scaling = {lambda}\n"
        ))
        .unwrap();
        let (pc, pt) = packing_cost(&job, 1, "dense").unwrap();
        let cost = growth_cost(&job, 1.54, kb, pc, pt).unwrap();
        let pos: Vec<[f64; 2]> = (0..9)
            .map(|i| {
                [
                    2.0 * r * (i % 3) as f64 - 2.0 * r,
                    -4.0 * r - 2.0 * r * (i / 3) as f64,
                ]
            })
            .collect();
        let prep = PreparedSoil {
            soil: common::resting_soil(pos, r, None),
            surface_y_m: 0.0,
            floor_y_m: -1.0,
            d_max_m: 2.0 * r,
            mean_diameter_m: 2.0 * r,
        };
        let mut cfg = job.grow_config(kb, 1.54).unwrap();
        cfg.start_x_m = Some(0.0);
        cfg.start_y_m = Some(-1.0e-3);
        cfg.target_depth_m = Some(10.0);
        cfg.max_length_m = Some(0.01);
        let g = Growth::from_prepared(prep, cfg).unwrap();
        priced.push((lambda, cost, g.soil.dt));
    }
    // steps ∝ 1/dt: cost × dt is the same for every λ.
    let (_, c0, dt0) = priced[0];
    for &(lambda, c, dt) in &priced {
        assert!(
            ((c * dt) / (c0 * dt0) - 1.0).abs() < 1e-9,
            "λ = {lambda}: cost {c:.4e} at dt {dt:.4e} against auto {c0:.4e} at {dt0:.4e}"
        );
    }
    // λ = 1 (the unremedied model) takes many times the steps of λ auto.
    assert!(priced[1].1 > 5.0 * c0, "{priced:?}");
}
