//! Aggregation of a partial, synthetic output folder: the demo job's plan, a manifest where some
//! runs are done, one failed, one done but without its file, the rest never started, and tiny
//! hand-made result files (known centre lines). Checks that the missing runs are reported and
//! that the per-run and per-cell numbers equal an independent recomputation; then runs the
//! collaborator script scripts/plot_run.py (h5py + matplotlib) on a growth file and parses the
//! XDMF sidecar.

mod common;

use common::tmpdir;
use rootdem::analysis::shape::{Tangent, phased_redirection_angles, resample, shape_parameter};
use rootdem::ensemble::manifest::{Entry, Manifest, Status};
use rootdem::ensemble::{Job, Plan, TaskKind};
use rootdem::storage::h5util::{attr_f64, attr_str, attr_u64, dataset_f64, dataset_vec2};
use rootdem::storage::soil_file::write_header;
use std::collections::BTreeMap;
use std::path::Path;

const D: f64 = 2.5e-3;
const DEMO_JOB: &str = include_str!("../jobs/demo.toml");
const SURFACE: f64 = 0.05;
const FLOOR: f64 = SURFACE - 0.035;
const D_MAX: f64 = 2e-3;
const R_ROOT: f64 = 0.5e-3;
/// Side walls of the odd seeds' boxes (the even seeds' have none, as with periodic sides).
const WALLS: [f64; 2] = [0.0, 0.04];
/// Cap force / window H of the synthetic dense penetration tests.
const CAP_SHARE: f64 = 0.3;
/// The demo plan with 5 seeds, so that some cells have enough seeds for an interval and some not.
fn job_text() -> String {
    DEMO_JOB
        .lines()
        .map(|l| {
            if l.starts_with("seeds =") {
                "seeds = { start = 1, count = 5 }"
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// θ of phase `phase` of the bulk windows, by brute force: a window counts when every point of
/// the line sampled every ⟨d⟩/400 inside it lies d_max + R_r inside the floor, the surface and
/// (with `walls`) the side walls.
fn bulk_theta(line: &[[f64; 2]], phase: f64, walls: bool) -> Vec<f64> {
    let ds = D / 400.0;
    let pts = resample(line, ds);
    let m = D_MAX + R_ROOT;
    let inside = |p: &[f64; 2]| {
        p[1] >= FLOOR + m
            && p[1] <= SURFACE - m
            && (!walls || (p[0] >= WALLS[0] + m && p[0] <= WALLS[1] - m))
    };
    phased_redirection_angles(line, D, phase, Tangent::Joint)
        .into_iter()
        .enumerate()
        .filter(|(i, _)| {
            let s0 = phase + *i as f64 * D;
            let (a, b) = ((s0 / ds).ceil() as usize, ((s0 + D) / ds).floor() as usize);
            pts[a..=b.min(pts.len() - 1)].iter().all(inside)
        })
        .map(|(_, t)| t)
        .collect()
}

/// Root of `n` elements of 1 mm from (0.02, surface + 1 mm) downwards, curving with radius `r`;
/// `emerge` bends it back up through the surface.
fn root_line(n: usize, r: f64, emerge: bool) -> Vec<[f64; 2]> {
    let mut p = vec![[0.02, SURFACE + 1e-3]];
    let mut phi = -std::f64::consts::FRAC_PI_2;
    for k in 0..n {
        if k > 0 {
            phi += if emerge { 0.35 } else { 1e-3 / r };
        }
        let a = *p.last().unwrap();
        p.push([a[0] + 1e-3 * phi.cos(), a[1] + 1e-3 * phi.sin()]);
    }
    p
}

fn write_growth(path: &Path, line: &[[f64; 2]], beta: f64, kb: f64, stop: &str, walls: bool) {
    let f = hdf5::File::create(path).unwrap();
    write_header(&f, "growth").unwrap();
    if walls {
        let b = f.create_group("box").unwrap();
        attr_f64(&b, "left_x_m", WALLS[0]).unwrap();
        attr_f64(&b, "right_x_m", WALLS[1]).unwrap();
        attr_f64(&b, "bottom_y_m", FLOOR).unwrap();
    }
    let n = line.len() - 1;
    let g = f.create_group("grains").unwrap();
    attr_u64(&g, "count", 3).unwrap();
    let pos = [[0.01, 0.01], [0.03, 0.01], [0.02, 0.03]];
    dataset_vec2(&g, "position", &pos, "m", "").unwrap();
    dataset_vec2(&g, "velocity", &[[0.0; 2]; 3], "m/s", "").unwrap();
    for name in ["radius", "inner_radius"] {
        dataset_f64(&g, name, &[1e-3; 3], "m", "").unwrap();
    }
    dataset_f64(&g, "angular_velocity", &[0.0; 3], "rad/s", "").unwrap();
    let s = f.create_group("state").unwrap();
    attr_f64(&s, "time_s", 1.0).unwrap();
    let root = f.create_group("root").unwrap();
    attr_f64(&root, "beta", beta).unwrap();
    attr_f64(&root, "kb_n_m", kb).unwrap();
    attr_f64(&root, "radius_m", R_ROOT).unwrap();
    let el = root.create_group("elements").unwrap();
    attr_u64(&el, "count", n as u64).unwrap();
    dataset_vec2(&el, "base", &line[..n], "m", "").unwrap();
    dataset_vec2(&el, "end", &line[1..], "m", "").unwrap();
    let fr = root.create_group("frames").unwrap();
    dataset_f64(&fr, "time", &[0.5], "s", "").unwrap();
    rootdem::storage::h5util::dataset(&fr, "offset", &[2], &[0u64, 2], "1", "").unwrap();
    dataset_vec2(&fr, "base", &line[..2], "m", "").unwrap();
    dataset_vec2(&fr, "end", &line[1..3], "m", "").unwrap();
    let run = f.create_group("run").unwrap();
    attr_f64(&run, "surface_y_m", SURFACE).unwrap();
    attr_f64(&run, "floor_y_m", FLOOR).unwrap();
    attr_f64(&run, "d_max_m", D_MAX).unwrap();
    attr_f64(&run, "mean_diameter_m", D).unwrap();
    attr_str(&run, "stop_reason", stop).unwrap();
    attr_f64(&run, "wall_time_s", 1.0).unwrap();
    let res = f.create_group("results").unwrap();
    attr_f64(&res, "shape_parameter_rad", 0.0).unwrap();
    attr_f64(&res, "penetration_resistance_n", 0.0).unwrap();
    let t = f.create_group("tip_force").unwrap();
    dataset_f64(&t, "axial", &[1.0, 3.0], "N", "").unwrap();
    dataset_f64(&t, "lateral", &[3.0, 4.0], "N", "").unwrap();
}

fn write_results(path: &Path, kind: &str, attrs: &[(&str, f64)]) {
    let f = hdf5::File::create(path).unwrap();
    write_header(&f, kind).unwrap();
    let r = f.create_group("results").unwrap();
    for (k, v) in attrs {
        attr_f64(&r, k, *v).unwrap();
    }
}

fn strings(f: &hdf5::File, name: &str) -> Vec<String> {
    let v: Vec<hdf5::types::VarLenUnicode> = f.dataset(name).unwrap().read_raw().unwrap();
    v.iter().map(|s| s.as_str().to_string()).collect()
}

fn f64s(f: &hdf5::File, name: &str) -> Vec<f64> {
    f.dataset(name).unwrap().read_raw().unwrap()
}

#[test]
fn partial_folder_aggregates_and_reports_missing() {
    let dir = tmpdir("agg");
    let job = job_text();
    std::fs::write(dir.join("job.toml"), &job).unwrap();
    let plan = Plan::new(&Job::parse(&job).unwrap()).unwrap();
    let mut m = Manifest::new("test");
    let mut expect_missing = Vec::new();
    let mut lines: BTreeMap<String, (Vec<[f64; 2]>, bool, bool)> = BTreeMap::new();
    let h = |seed: u64, protocol: &str| if protocol == "dense" { 0.04 } else { 0.03 } + 0.001 * seed as f64;
    for t in &plan.tasks {
        let (status, file): (Status, Option<String>) = match &t.kind {
            TaskKind::Packing { seed, protocol } => {
                let rel = format!("runs/{}/packing.h5", t.id);
                std::fs::create_dir_all(dir.join("runs").join(&t.id)).unwrap();
                let phi = if protocol == "dense" { 0.84 } else { 0.80 } + 0.001 * *seed as f64;
                write_results(
                    &dir.join(&rel),
                    "packing",
                    &[("packing_fraction", phi), ("mean_diameter_m", D)],
                );
                (Status::Done, Some(rel))
            }
            TaskKind::Penetration { seed, protocol, .. } => {
                if *seed == 2 && protocol == "loose" {
                    (Status::Failed, None)
                } else {
                    let rel = format!("runs/{}/penetration.h5", t.id);
                    std::fs::create_dir_all(dir.join("runs").join(&t.id)).unwrap();
                    write_results(
                        &dir.join(&rel),
                        "penetration",
                        &[
                            ("penetration_resistance_n", h(*seed, protocol)),
                            ("penetration_resistance_stderr_n", 0.001),
                            ("mean_diameter_m", D),
                        ],
                    );
                    if protocol == "dense" {
                        // A cap-force profile, constant with depth: the dense runs' K_b is then
                        // normalised by it over any band; the loose tests have none (window H).
                        let f = hdf5::File::open_rw(dir.join(&rel)).unwrap();
                        let rod = f.create_group("rod").unwrap();
                        let depth: Vec<f64> = (0..200).map(|k| 0.25e-3 * k as f64).collect();
                        dataset_f64(&rod, "depth", &depth, "m", "").unwrap();
                        let cap = vec![CAP_SHARE * h(*seed, protocol); depth.len()];
                        dataset_f64(&rod, "cap_axial_force", &cap, "N", "").unwrap();
                    }
                    (Status::Done, Some(rel))
                }
            }
            TaskKind::Growth {
                seed,
                protocol,
                beta,
                kb_n_m,
            } => {
                if *seed == 2 && protocol == "loose" {
                    (Status::Pending, None)
                } else if *seed == 2 && *kb_n_m < 2e-6 {
                    // done in the manifest, but the file is gone
                    (Status::Done, Some(format!("runs/{}/growth.h5", t.id)))
                } else {
                    let emerge = *seed == 1 && protocol == "dense" && *kb_n_m < 2e-6;
                    let r = 0.01
                        * (*kb_n_m / 1e-7).powf(0.2)
                        * if protocol == "dense" { 1.0 } else { 1.3 }
                        * (1.0 + 0.1 * *seed as f64);
                    let line = root_line(40, r, emerge);
                    let rel = format!("runs/{}/growth.h5", t.id);
                    std::fs::create_dir_all(dir.join("runs").join(&t.id)).unwrap();
                    let walls = seed % 2 == 1;
                    write_growth(
                        &dir.join(&rel),
                        &line,
                        *beta,
                        *kb_n_m,
                        if emerge { "emerged" } else { "target_depth" },
                        walls,
                    );
                    lines.insert(t.id.clone(), (line, emerge, walls));
                    (Status::Done, Some(rel))
                }
            }
        };
        let unreadable = matches!(t.kind, TaskKind::Growth { seed: 2, kb_n_m, .. } if kb_n_m < 2e-6)
            && matches!(&t.kind, TaskKind::Growth { protocol, .. } if protocol == "dense");
        if status != Status::Done || unreadable {
            expect_missing.push(t.id.clone());
        }
        if status == Status::Pending {
            continue;
        }
        m.entries.insert(
            t.id.clone(),
            Entry {
                id: t.id.clone(),
                kind: t.kind_name().into(),
                status,
                reason: if status == Status::Failed {
                    "synthetic failure".into()
                } else {
                    String::new()
                },
                wall_time_s: 2.0,
                attempts: 1,
                outputs: file.into_iter().collect(),
                updated_unix_s: 0.0,
                ..Default::default()
            },
        );
    }
    m.write(&dir.join("manifest.json")).unwrap();

    rootdem::aggregate::aggregate(&dir).unwrap();

    let f = hdf5::File::open(dir.join("aggregate.h5")).unwrap();
    // The job as it ran travels with the file, and the settings read back from it are the
    // folder's.
    let kept: hdf5::types::VarLenUnicode = f
        .group("plan")
        .unwrap()
        .attr("job_toml")
        .unwrap()
        .read_scalar()
        .unwrap();
    assert_eq!(kept.as_str(), job);
    let back =
        rootdem::aggregate::read_back::from_aggregate("A", &dir.join("aggregate.h5")).unwrap();
    let here = rootdem::aggregate::collect(&dir).unwrap();
    assert!(!here.settings().unwrap().is_empty());
    assert_eq!(back.settings().unwrap(), here.settings().unwrap());
    let mut missing = strings(&f, "missing/id");
    missing.sort();
    expect_missing.sort();
    assert_eq!(missing, expect_missing);
    let status = strings(&f, "missing/status");
    assert!(
        status.contains(&"failed".to_string())
            && status.contains(&"unreadable".to_string())
            && status.contains(&"pending".to_string())
    );

    // Per run: bulk θ (phase 0) and phase-averaged S of the in-soil line, recomputed
    // independently; the window counts.
    let ids = strings(&f, "runs/id");
    assert_eq!(ids.len(), lines.len());
    let theta_run: Vec<u64> = f.dataset("theta/run").unwrap().read_raw().unwrap();
    let theta_all = f64s(&f, "theta/theta_rad");
    assert_eq!(strings(&f, "theta/id").len(), theta_all.len());
    let s_run = f64s(&f, "runs/shape_parameter_rad");
    let s_lit = f64s(&f, "runs/shape_parameter_literal_rad");
    let counted: Vec<u64> = f
        .dataset("runs/windows_counted")
        .unwrap()
        .read_raw()
        .unwrap();
    let excluded: Vec<u64> = ["floor", "surface", "wall"]
        .iter()
        .map(|r| -> Vec<u64> {
            f.dataset(&format!("runs/windows_excluded_{r}"))
                .unwrap()
                .read_raw()
                .unwrap()
        })
        .fold(vec![0; ids.len()], |a, b| {
            a.iter().zip(&b).map(|(x, y)| x + y).collect()
        });
    let wall_excl: Vec<u64> = f
        .dataset("runs/windows_excluded_wall")
        .unwrap()
        .read_raw()
        .unwrap();
    let emerged: Vec<u64> = f.dataset("runs/emerged").unwrap().read_raw().unwrap();
    let mut expected_theta: BTreeMap<String, Vec<Vec<f64>>> = BTreeMap::new();
    let mut reasons_seen = [false; 3];
    for (k, id) in ids.iter().enumerate() {
        let (line, emerge, walls) = &lines[id];
        let mut grown = line[1..].to_vec();
        if *emerge {
            // cut at the first upward crossing of the surface, by hand
            let i = (1..grown.len())
                .find(|&i| grown[i][1] > SURFACE && grown[..i].iter().any(|p| p[1] < SURFACE))
                .unwrap();
            let (a, b) = (grown[i - 1], grown[i]);
            let t = (SURFACE - a[1]) / (b[1] - a[1]);
            grown.truncate(i);
            grown.push([a[0] + t * (b[0] - a[0]), SURFACE]);
        }
        let phases: Vec<Vec<f64>> = (0..8)
            .map(|p| bulk_theta(&grown, p as f64 * D / 8.0, *walls))
            .collect();
        let th = &phases[0];
        let got: Vec<f64> = (theta_run.iter().zip(&theta_all))
            .filter(|(r, _)| **r == k as u64)
            .map(|(_, t)| *t)
            .collect();
        assert_eq!(got.len(), th.len(), "{id}");
        assert_eq!(counted[k] as usize, th.len(), "{id}");
        let all = phased_redirection_angles(&grown, D, 0.0, Tangent::Joint).len();
        assert_eq!((counted[k] + excluded[k]) as usize, all, "{id}");
        if !*walls {
            assert_eq!(wall_excl[k], 0, "{id}: no walls, no wall exclusions");
        }
        for (a, b) in got.iter().zip(th) {
            assert!((a - b).abs() < 1e-12, "{id}");
        }
        let ph: Vec<f64> = phases
            .iter()
            .filter(|t| !t.is_empty())
            .map(|t| shape_parameter(t))
            .collect();
        if !ph.is_empty() {
            let e = ph.iter().sum::<f64>() / ph.len() as f64;
            assert!((s_run[k] - e).abs() < 1e-12, "{id}");
        }
        if !th.is_empty() {
            assert!((s_lit[k] - shape_parameter(th)).abs() < 1e-12, "{id}");
        }
        assert_eq!(emerged[k] == 1, *emerge, "{id}");
        for (r, seen) in ["floor", "surface", "wall"]
            .iter()
            .zip(reasons_seen.iter_mut())
        {
            let v: Vec<u64> = f
                .dataset(&format!("runs/windows_excluded_{r}"))
                .unwrap()
                .read_raw()
                .unwrap();
            *seen |= v[k] > 0;
        }
        expected_theta.insert(id.clone(), phases);
    }
    assert_eq!(
        reasons_seen, [true; 3],
        "the synthetic runs exercise every exclusion"
    );

    // Per cell: pooled S, seeds, H<d> and K_b/(H<d>).
    let kb = f64s(&f, "cells/kb_n_m");
    let prot = strings(&f, "cells/protocol");
    let s_cell = f64s(&f, "cells/shape_parameter_rad");
    let lo = f64s(&f, "cells/shape_parameter_lo_rad");
    let hi = f64s(&f, "cells/shape_parameter_hi_rad");
    let seeds: Vec<u64> = f.dataset("cells/seeds").unwrap().read_raw().unwrap();
    let hd = f64s(&f, "cells/h_times_mean_diameter_n_m");
    let ratio = f64s(&f, "cells/kb_over_h_d");
    let cells: std::collections::BTreeSet<(String, u64)> = plan
        .tasks
        .iter()
        .filter_map(|t| match &t.kind {
            TaskKind::Growth {
                protocol, kb_n_m, ..
            } => Some((protocol.clone(), kb_n_m.to_bits())),
            _ => None,
        })
        .collect();
    assert_eq!(kb.len(), cells.len());
    for c in 0..kb.len() {
        let members: Vec<&Task> = plan
            .tasks
            .iter()
            .filter(|t| matches!(&t.kind, TaskKind::Growth { protocol, kb_n_m, .. } if *protocol == prot[c] && *kb_n_m == kb[c]))
            .filter(|t| lines.contains_key(&t.id))
            .collect();
        assert_eq!(seeds[c] as usize, members.len());
        if members.is_empty() {
            assert!(s_cell[c].is_nan());
            continue;
        }
        let phase_s: Vec<f64> = (0..8)
            .map(|p| {
                let pooled: Vec<f64> = members
                    .iter()
                    .flat_map(|t| expected_theta[&t.id][p].clone())
                    .collect();
                shape_parameter(&pooled)
            })
            .filter(|s| s.is_finite())
            .collect();
        let e = phase_s.iter().sum::<f64>() / phase_s.len() as f64;
        assert!((s_cell[c] - e).abs() < 1e-12);
        if members.len() >= 5 {
            assert!(lo[c] <= s_cell[c] + 1e-12 && s_cell[c] <= hi[c] + 1e-12);
            assert!(hi[c] > lo[c]);
        } else {
            assert!(
                lo[c].is_nan() && hi[c].is_nan(),
                "{} seeds give no interval",
                members.len()
            );
        }
        let hs: Vec<f64> = members
            .iter()
            .map(|t| match &t.kind {
                TaskKind::Growth { seed, protocol, .. } => {
                    let band = protocol == "dense" && !expected_theta[&t.id][0].is_empty();
                    h(*seed, protocol) * D * if band { CAP_SHARE } else { 1.0 }
                }
                _ => unreachable!(),
            })
            .collect();
        let e = hs.iter().sum::<f64>() / hs.len() as f64;
        assert!((hd[c] - e).abs() < 1e-15 && (ratio[c] - kb[c] / e).abs() < 1e-9 * ratio[c]);
    }
    let gamma = f64s(&f, "curves/gamma");
    assert!(gamma.iter().any(|g| g.is_finite()));
    for stem in [
        "fig5_s_vs_kb",
        "fig2_trajectories_b1.54",
        "fig2_paper_b1.54",
        "fig2_seeds_b1.54",
        "fig6b_s_vs_kb_over_hd_b1.54",
    ] {
        assert!(dir.join("figures").join(format!("{stem}.png")).exists());
        assert!(dir.join("figures").join(format!("{stem}.svg")).exists());
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for id in &expect_missing {
        assert!(report.contains(id.as_str()), "report does not list {id}");
    }
    // No study.h5: the report says how to get the discretisation error; aggregate.h5 says absent.
    assert!(report.contains("No study.h5 in this folder"), "{report}");
    assert!(report.contains("rootdem study --out DIR/study.h5"));
    assert!(report.contains("## Penetration resistance H"));
    // The model the runs used, from the demo job (v_g 0.04 m/s, growth dt_safety 0.1) and the
    // code defaults it leaves alone (λ auto, union contacts, no lid).
    for row in [
        "| growth rate v_g (m/s) | 0.04 |",
        "| growth time step | 0.1 × the critical step |",
        "| root inertia scaling | auto (",
        "| grain-root contacts | union |",
        "| surface lid | off |",
    ] {
        assert!(report.contains(row), "{row}: {report}");
    }
    {
        let d = f.group("discretisation").unwrap();
        let st: hdf5::types::VarLenUnicode = d.attr("status").unwrap().read_scalar().unwrap();
        assert_eq!(st.as_str(), "absent");
        let e: f64 = d
            .attr("s_discretisation_error_rad")
            .unwrap()
            .read_scalar()
            .unwrap();
        assert!(e.is_nan());
    }
    drop(f);

    // A (synthetic) study.h5, written by the study's own writer: the report quotes its errors
    // beside the statistical intervals and says which dominates; aggregate.h5 has the numbers.
    write_synthetic_study(&dir.join("study.h5"));
    rootdem::aggregate::aggregate(&dir).unwrap();
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(!report.contains("No study.h5"), "{report}");
    assert!(report.contains("|ΔS| = 0.300 rad"), "{report}");
    assert!(
        report.contains("|ΔH| = 2.000e-3 N = 0.100 H_ref"),
        "{report}"
    );
    assert!(report.contains("- S: the discretisation error at the default settings (0.300 rad)"));
    assert!(report.contains(
        "- H (relative to H): the discretisation error at the default settings (0.100 × H)"
    ));
    assert!(report.contains("dominates."));
    // The cells table: ± disc. column filled with |ΔS| and a dominance verdict on usable cells.
    let cell_rows: Vec<&str> = report
        .lines()
        .skip_while(|l| !l.starts_with("## Cells"))
        .filter(|l| l.starts_with("| 1.54 |"))
        .collect();
    assert!(!cell_rows.is_empty());
    assert!(
        cell_rows.iter().all(|l| l.contains("| 0.300 |")),
        "{cell_rows:?}"
    );
    assert!(
        cell_rows
            .iter()
            .any(|l| l.contains("| statistical |") || l.contains("| discretisation |"))
    );
    // Cells with fewer than 5 seeds say so instead of printing an interval.
    assert!(
        cell_rows
            .iter()
            .any(|l| l.contains("too few seeds for an interval: 4 < 5")),
        "{cell_rows:?}"
    );
    assert!(report.contains("windows were excluded of"), "{report}");
    // The H table: mean over seeds with interval, and the relative error × H beside it.
    let h_rows: Vec<&str> = report
        .lines()
        .skip_while(|l| !l.starts_with("## Penetration resistance H"))
        .take_while(|l| !l.starts_with("Do the protocols"))
        .filter(|l| l.starts_with("| 1.54 |"))
        .collect();
    assert_eq!(h_rows.len(), 2, "{h_rows:?}");
    // dense: seeds 0..? with H = 0.04 + 0.001 seed; disc = 0.1 × mean H.
    let f = hdf5::File::open(dir.join("aggregate.h5")).unwrap();
    let d = f.group("discretisation").unwrap();
    let st: hdf5::types::VarLenUnicode = d.attr("status").unwrap().read_scalar().unwrap();
    assert_eq!(st.as_str(), "present");
    let a = |n: &str| -> f64 { d.attr(n).unwrap().read_scalar().unwrap() };
    assert_eq!(a("s_discretisation_error_rad"), 0.3);
    assert_eq!(a("h_discretisation_error_n"), 2e-3);
    assert!((a("h_relative_discretisation_error") - 0.1).abs() < 1e-12);
    let hm = f64s(&f, "discretisation/h_mean_n");
    let hdisc = f64s(&f, "discretisation/h_discretisation_n");
    assert_eq!(hm.len(), 2);
    for (m, e) in hm.iter().zip(&hdisc) {
        assert!((e - 0.1 * m).abs() < 1e-12);
    }
    // Every group is a table: 1-D columns of one length (pandas.DataFrame({k: g[k][:] for k in g})),
    // each with one unit.
    for name in f.member_names().unwrap() {
        let g = f.group(&name).unwrap();
        let mut lens = std::collections::BTreeSet::new();
        for col in g.member_names().unwrap() {
            let ds = g.dataset(&col).unwrap();
            assert_eq!(ds.ndim(), 1, "/{name}/{col} is not 1-D");
            lens.insert(ds.shape()[0]);
            let units: hdf5::types::VarLenUnicode =
                ds.attr("units").unwrap().read_scalar().unwrap();
            assert!(
                !units.as_str().contains(',') && units.as_str() != "x",
                "/{name}/{col} units {units}"
            );
        }
        assert!(lens.len() <= 1, "/{name} has columns of lengths {lens:?}");
    }
    drop(f);

    // Collaborator access: the Python example and the XDMF sidecar.
    let any = ids.iter().find(|id| !lines[*id].1).unwrap();
    let run = dir.join("runs").join(any);
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/plot_run.py");
    let png = dir.join("traj.png");
    let out = common::command("python3")
        .arg(script)
        .arg(run.join("growth.h5"))
        .arg(&png)
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "plot_run.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("40 centre-line points"));
    assert!(png.exists());
    let out = common::command("python3")
        .arg("-c")
        .arg("import sys, xml.etree.ElementTree as E; r = E.parse(sys.argv[1]).getroot(); print(len(r.iter('Grid').__next__()) , sum(1 for g in r.iter('Grid')))")
        .arg(run.join("growth.xmf"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "growth.xmf is not well-formed XML: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

use rootdem::ensemble::Task;

/// A study file with known numbers: S_ref = 0.2, |ΔS| = 0.3 rad at the defaults; H_ref = 0.02 ±
/// 0.004 N, |ΔH| = 0.002 N.
fn write_synthetic_study(path: &Path) {
    use rootdem::aggregate::study::{HRun, Study, StudyConfig, StudyRun};
    let h = |h_n: f64, d: f64| HRun {
        h_n,
        h_stderr_n: 0.004,
        abs_delta_h_n: d,
        wall_time_s: 1.0,
        steps: 10,
        dt_s: 1e-6,
    };
    let run = |setting: &str, s: f64, ds: f64, hr: Option<HRun>| StudyRun {
        setting: setting.into(),
        wall_time_s: 1.0,
        shape_parameter_rad: s,
        abs_delta_s_rad: ds,
        h: hr,
        ..Default::default()
    };
    let study = Study {
        config: StudyConfig::default(),
        mean_diameter_m: D,
        automatic_inertia_scale: 30.0,
        depth_over_dmax: 9.0,
        runs: vec![
            run("reference", 0.2, 0.0, Some(h(0.02, 0.0))),
            run("defaults", 0.5, 0.3, Some(h(0.022, 0.002))),
            run("inertia_factor", 0.25, 0.05, None),
        ],
        unstable: Vec::new(),
    };
    rootdem::aggregate::study::write_study(path, &study).unwrap();
}

/// A study small enough for a test (60 grains, 3 mm of growth, one value per setting, a short
/// penetration window): every run has finite errors, the H rows are finite where a penetration
/// test applies, and the figure is written beside the HDF5 file.
#[test]
fn tiny_study_has_finite_h_errors() {
    use rootdem::aggregate::study::{StudyConfig, run_study};
    let cfg: StudyConfig = toml::from_str(
        r#"
grow_length_m = 0.003
reference_growth_rate_m_s = 0.03
dt_safety = [0.2]
growth_rate_m_s = [0.06]
kn_factor = [0.3]
inertia_factor = [10.0]
[deposit]
grains = 60
seed = 1
d_min_m = 0.002
d_max_m = 0.003
box_width_m = 0.02
[penetration]
surface_exclusion_dmax = 1.0
bottom_exclusion_dmax = 1.5
batches = 5
"#,
    )
    .unwrap();
    let study = run_study(cfg, |_| {}).unwrap();
    let dir = tmpdir("study");
    let out = dir.join("study.h5");
    rootdem::aggregate::study::write_study(&out, &study).unwrap();
    rootdem::aggregate::study::write_csv(&dir.join("study.csv"), &study).unwrap();
    rootdem::aggregate::study::write_figure(&out, &study).unwrap();
    let f = hdf5::File::open(&out).unwrap();
    let settings: hdf5::types::VarLenUnicode = f
        .group("runs")
        .unwrap()
        .attr("setting")
        .unwrap()
        .read_scalar()
        .unwrap();
    let settings: Vec<String> = settings.as_str().split(',').map(String::from).collect();
    assert_eq!(
        settings,
        [
            "reference",
            "defaults",
            "dt_safety",
            "growth_rate_m_s",
            "kn_factor",
            "inertia_factor"
        ]
    );
    let h = f64s(&f, "runs/penetration_resistance");
    let se = f64s(&f, "runs/penetration_resistance_stderr");
    let dh = f64s(&f, "runs/abs_delta_h");
    let hw = f64s(&f, "runs/h_wall_time");
    for (k, name) in settings.iter().enumerate() {
        if name == "inertia_factor" {
            assert!(h[k].is_nan() && dh[k].is_nan(), "no penetration test for λ");
        } else {
            assert!(h[k].is_finite() && h[k] > 0.0, "{name}: H = {}", h[k]);
            assert!(
                se[k].is_finite() && dh[k].is_finite() && hw[k] > 0.0,
                "{name}"
            );
            assert!((dh[k] - (h[k] - h[0]).abs()).abs() <= 1e-15 * h[0].abs().max(1.0));
        }
    }
    assert_eq!(dh[0], 0.0);
    let res = f.group("results").unwrap();
    let a = |n: &str| -> f64 { res.attr(n).unwrap().read_scalar().unwrap() };
    assert!(a("h_discretisation_error_n").is_finite());
    assert_eq!(a("h_discretisation_error_n"), dh[1]);
    assert_eq!(a("h_reference_n"), h[0]);
    assert!(a("h_reference_stderr_n").is_finite());
    for col in ["tip_deviation", "abs_delta_s", "wall_time"] {
        assert!(
            f64s(&f, &format!("runs/{col}"))
                .iter()
                .all(|v| v.is_finite()),
            "{col}"
        );
    }
    for ext in ["png", "svg"] {
        assert!(dir.join(format!("study_work_precision.{ext}")).exists());
    }
    // The same file read by the aggregation's reader.
    let e = rootdem::aggregate::study::read_study(&dir)
        .unwrap()
        .unwrap();
    assert_eq!(e.h_error_n, dh[1]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A job of penetration tests alone (no K_b) still gets its H table, and the protocols'
/// separation is judged on differences paired by seed: synthetic H with a shared per-seed
/// draw (which pairing cancels) and known offsets: dense − loose = 0.010 N exactly on every
/// seed (separated), medium − loose = ±0.002 N alternating (mean 0: not separated).
#[test]
fn h_only_job_reports_h_groups_and_paired_protocol_separation() {
    let dir = tmpdir("agg-h");
    let job = "[ensemble]\nseeds = { start = 1, count = 4 }\nprotocols = [\"dense\", \"medium\", \"loose\"]\nbeta = [1.54]\n[deposit]\ngrains = 300\n";
    std::fs::write(dir.join("job.toml"), job).unwrap();
    let plan = Plan::new(&Job::parse(job).unwrap()).unwrap();
    let draw = [0.0, 0.03, -0.02, 0.05];
    let h = |seed: u64, protocol: &str| {
        let s = seed as usize - 1;
        let offset = match protocol {
            "dense" => 0.010,
            "medium" => {
                if s.is_multiple_of(2) {
                    0.002
                } else {
                    -0.002
                }
            }
            _ => 0.0,
        };
        0.1 + draw[s] + offset
    };
    let mut m = Manifest::new("test");
    for t in &plan.tasks {
        let (name, kind, attrs) = match &t.kind {
            TaskKind::Packing { seed, .. } => (
                "packing.h5",
                "packing",
                vec![
                    ("packing_fraction", 0.82 + 0.001 * *seed as f64),
                    ("mean_diameter_m", D),
                ],
            ),
            TaskKind::Penetration { seed, protocol, .. } => (
                "penetration.h5",
                "penetration",
                vec![
                    ("penetration_resistance_n", h(*seed, protocol)),
                    ("penetration_resistance_stderr_n", 0.001),
                    ("penetration_resistance_cap_n", 0.5 * h(*seed, protocol)),
                    ("mean_diameter_m", D),
                ],
            ),
            TaskKind::Growth { .. } => panic!("the job has no K_b"),
        };
        let rel = format!("runs/{}/{name}", t.id);
        std::fs::create_dir_all(dir.join("runs").join(&t.id)).unwrap();
        write_results(&dir.join(&rel), kind, &attrs);
        m.entries.insert(
            t.id.clone(),
            Entry {
                id: t.id.clone(),
                kind: t.kind_name().into(),
                status: Status::Done,
                wall_time_s: 1.0,
                attempts: 1,
                outputs: vec![rel],
                ..Default::default()
            },
        );
    }
    m.write(&dir.join("manifest.json")).unwrap();
    rootdem::aggregate::aggregate(&dir).unwrap();

    let f = hdf5::File::open(dir.join("aggregate.h5")).unwrap();
    assert_eq!(
        strings(&f, "discretisation/h_protocol"),
        ["dense", "medium", "loose"]
    );
    let means = f64s(&f, "discretisation/h_mean_n");
    let caps = f64s(&f, "discretisation/h_cap_mean_n");
    for (k, protocol) in ["dense", "medium", "loose"].iter().enumerate() {
        let expect = (1..=4).map(|s| h(s, protocol)).sum::<f64>() / 4.0;
        assert!(
            (means[k] - expect).abs() < 1e-12,
            "{protocol}: {} vs {expect}",
            means[k]
        );
        assert!((caps[k] - 0.5 * expect).abs() < 1e-12, "{protocol} cap");
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    // The plan names the job's β though no growth has one, and says there is no K_b.
    assert!(
        report.contains("β [1.54], no K_b (no growth runs"),
        "{report}"
    );
    assert!(!report.contains("K_b []"), "{report}");
    // Nothing said of roots that do not exist, and no empty kind's time printed as −0.
    for absent in ["0 of 0 growth runs", "-0.0"] {
        assert!(!report.contains(absent), "{absent}: {report}");
    }
    assert!(report.contains("| growth | 0 | 0.0 | 0.0 |"), "{report}");
    let row = |pair: &str| -> Vec<String> {
        let line = report
            .lines()
            .find(|l| l.starts_with(&format!("| 1.54 | {pair} |")))
            .unwrap_or_else(|| panic!("no row {pair}:\n{report}"));
        line.split('|').map(|c| c.trim().to_string()).collect()
    };
    // Cells: "", β, pair, seeds, ΔH, separated, Δcap, separated.
    let dl = row("dense − loose");
    assert_eq!(
        (dl[3].as_str(), dl[5].as_str(), dl[7].as_str()),
        ("4", "yes", "yes")
    );
    let ml = row("medium − loose");
    assert_eq!((ml[5].as_str(), ml[7].as_str()), ("no", "no"), "{ml:?}");
    // Unpaired, the per-seed draw (spread 0.03 N) would hide the 0.010 N offset.
    let dm = row("dense − medium");
    assert_eq!(dm[5], "yes", "{dm:?}");
}
