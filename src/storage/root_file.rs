//! Growth and penetration files: the soil's final state plus the root (or rod) and its records.
//! A growth file holds everything a growth run reads, so it doubles as the run's checkpoint.
//! Layout in data_schema.md.

use super::h5util::*;
use super::soil_file::{Attrs, Value, read_soil, write_attrs, write_header, write_soil};
use crate::error::{Error, Result};
use crate::root::params::InertiaScaling;
use crate::root::{Root, RootConfig};
use crate::scenes::grow::{
    EnergyLog, GrainFrames, GrowConfig, Growth, RootFrame, TipForces, account,
};
use crate::scenes::penetrate::{Penetration, PenetrationRecord};
use hdf5::{File, Group};
use std::path::Path;

/// Root parameters as attributes.
pub fn root_attrs(cfg: &RootConfig, root: &Root) -> Attrs {
    vec![
        ("radius_m".into(), Value::F64(cfg.radius_m)),
        ("element_length_m".into(), Value::F64(cfg.element_length_m)),
        ("growth_rate_m_s".into(), Value::F64(cfg.growth_rate_m_s)),
        ("density_kg_m3".into(), Value::F64(cfg.density_kg_m3)),
        ("kb_n_m".into(), Value::F64(cfg.kb_n_m)),
        (
            "stiffening_factor".into(),
            Value::F64(cfg.stiffening_factor),
        ),
        (
            "joint_stiffness_n_per_m".into(),
            Value::F64(cfg.joint_stiffness_n_per_m),
        ),
        (
            "joint_damping_ratio".into(),
            Value::F64(cfg.joint_damping_ratio),
        ),
        (
            "bending_damping_ratio".into(),
            Value::F64(cfg.bending_damping_ratio),
        ),
        ("friction".into(), Value::F64(cfg.friction)),
        ("beta".into(), Value::F64(cfg.beta)),
        ("gap_m".into(), Value::F64(cfg.gap_m())),
        ("inertia_scale".into(), Value::F64(root.inertia_scale)),
        ("element_mass_kg".into(), Value::F64(root.mass)),
        ("element_inertia_kg_m2".into(), Value::F64(root.inertia)),
    ]
}

fn write_root_state(g: &Group, root: &Root) -> Result<()> {
    let n = root.len();
    attr_u64(g, "count", n as u64)?;
    let base: Vec<[f64; 2]> = (0..n).map(|k| root.base(k)).collect();
    let end: Vec<[f64; 2]> = (0..n).map(|k| root.end(k)).collect();
    dataset_vec2(
        g,
        "base",
        &base,
        "m",
        "start point of each element's axis (element 0 is fixed)",
    )?;
    dataset_vec2(
        g,
        "end",
        &end,
        "m",
        "end point of each element's axis; the last is the tip",
    )?;
    dataset_vec2(
        g,
        "center",
        &root.center,
        "m",
        "centre of mass of each element",
    )?;
    dataset_f64(
        g,
        "length",
        &root.length,
        "m",
        "axis length of each element",
    )?;
    dataset_f64(
        g,
        "angle",
        &root.angle,
        "rad",
        "orientation φ of each element's axis, counter-clockwise from +x, not wrapped",
    )?;
    dataset_vec2(
        g,
        "velocity",
        &root.vel,
        "m/s",
        "centre velocity (growth excluded)",
    )?;
    dataset_f64(
        g,
        "angular_velocity",
        &root.omega,
        "rad/s",
        "angular velocity",
    )?;
    dataset_vec2(
        g,
        "force",
        &root.force,
        "N",
        "total force of the last step (restart state)",
    )?;
    dataset_f64(
        g,
        "torque",
        &root.torque,
        "N m",
        "total torque of the last step (restart state)",
    )?;
    dataset_vec2(
        g,
        "contact_force",
        &root.contact_force,
        "N",
        "force of grains and walls on each element at the last step",
    )?;
    dataset_f64(
        g,
        "joint_stiffness",
        &root.joint_kb,
        "N m/rad",
        "bending stiffness of joint k (elements k, k+1): K_b growing, f_s K_b mature",
    )?;
    dataset_f64(
        g,
        "joint_alpha0",
        &root.joint_alpha0,
        "rad",
        "rest angle α0 of joint k (π = straight)",
    )?;
    let alpha: Vec<f64> = (0..n - 1).map(|k| root.joint_alpha(k)).collect();
    dataset_f64(
        g,
        "joint_alpha",
        &alpha,
        "rad",
        "current angle α = π + φ_(k+1) − φ_k of joint k",
    )?;
    let c = &root.contacts;
    let pairs: Vec<u32> = c
        .seg
        .iter()
        .zip(&c.grain)
        .flat_map(|(s, g)| [*s, *g])
        .collect();
    let touching: Vec<usize> = (0..c.seg.len()).filter(|&k| c.shear[k] != 0.0).collect();
    let tp: Vec<u32> = touching
        .iter()
        .flat_map(|&k| [pairs[2 * k], pairs[2 * k + 1]])
        .collect();
    let ts: Vec<f64> = touching.iter().map(|&k| c.shear[k]).collect();
    dataset(
        g,
        "contact_pairs",
        &[ts.len(), 2],
        &tp,
        "1",
        "(element, grain) pairs with a tangential history",
    )?;
    dataset_f64(
        g,
        "contact_tangential_displacement",
        &ts,
        "m",
        "tangential displacement of each pair",
    )?;
    let ws: Vec<f64> = root
        .wall_shear
        .iter()
        .flat_map(|w| w.iter().copied())
        .collect();
    dataset(
        g,
        "wall_tangential_displacement",
        &[n, 4],
        &ws,
        "m",
        "per element on the walls left, right, bottom, top",
    )?;
    Ok(())
}

fn read_root_state(
    g: &Group,
    cfg: RootConfig,
    soil: &crate::engine::Soil,
    inertia_scale: f64,
) -> Result<Root> {
    let n = read_attr_u64(g, "count")? as usize;
    let mut cfg = cfg;
    cfg.inertia_scaling = InertiaScaling::Factor(inertia_scale);
    let mut root = Root::new(cfg, &soil.law, [0.0, 0.0], soil.neighbors.skin_m, 1.0, 1.0);
    root.center = read_vec2(g, "center", n)?;
    root.angle = read_f64(g, "angle", n)?;
    root.length = read_f64(g, "length", n)?;
    root.vel = read_vec2(g, "velocity", n)?;
    root.omega = read_f64(g, "angular_velocity", n)?;
    root.force = read_vec2(g, "force", n)?;
    root.torque = read_f64(g, "torque", n)?;
    root.contact_force = read_vec2(g, "contact_force", n)?;
    root.joint_kb = read_f64(g, "joint_stiffness", n - 1)?;
    root.joint_alpha0 = read_f64(g, "joint_alpha0", n - 1)?;
    let ws: Vec<f64> = read_flat(g, "wall_tangential_displacement", &[n, 4])?;
    root.wall_shear = ws
        .chunks_exact(4)
        .map(|w| [w[0], w[1], w[2], w[3]])
        .collect();
    let pairs: Vec<u32> = read_flat(g, "contact_pairs", &[usize::MAX, 2])?;
    let shear: Vec<f64> = read_flat(g, "contact_tangential_displacement", &[pairs.len() / 2])?;
    let segs = root.segments();
    root.contacts.update(&segs, &soil.grains);
    for k in 0..shear.len() {
        if !root
            .contacts
            .set_shear(pairs[2 * k], pairs[2 * k + 1], shear[k])
        {
            return Err(Error::Other(format!(
                "root contact ({}, {}) is not a candidate pair",
                pairs[2 * k],
                pairs[2 * k + 1]
            )));
        }
    }
    Ok(root)
}

/// Writes a growth run (final or in progress) atomically.
pub fn write_growth(path: &Path, g: &Growth, run: &Attrs, results: &Attrs) -> Result<()> {
    super::atomic::write_hdf5_atomically(path, |f| {
        write_header(f, "growth")?;
        attr_str(f, "source", "rootdem grow")?;
        fill_growth(f, g, run, results)
    })
}

/// Writes a growth run's groups into an open file (a result file or a checkpoint).
pub fn fill_growth(f: &File, g: &Growth, run: &Attrs, results: &Attrs) -> Result<()> {
    {
        attr_str(
            f,
            "grow_config_toml",
            &toml::to_string(&g.config).map_err(|e| Error::Other(e.to_string()))?,
        )?;
        write_soil(f, &g.soil)?;
        let root = f.create_group("root")?;
        write_attrs(&root, &root_attrs(&g.config.root, &g.root))?;
        let el = root.create_group("elements")?;
        write_root_state(&el, &g.root)?;
        write_frames(&root.create_group("frames")?, &g.frames)?;
        let grain_count = g.soil.grains.len();
        write_grain_frames(f, &g.grain_frames, &g.frames, grain_count)?;
        let t = f.create_group("tip_force")?;
        let tf = &g.tip_forces;
        dataset_f64(&t, "time", &tf.time_s, "s", "end of each sample")?;
        dataset_f64(
            &t,
            "grown_length",
            &tf.grown_length_m,
            "m",
            "grown root length at the end of each sample",
        )?;
        dataset_vec2(
            &t,
            "tip",
            &tf.tip,
            "m",
            "tip position at the end of each sample",
        )?;
        dataset_f64(
            &t,
            "axial",
            &tf.axial_n,
            "N",
            "−F·u, the soil's push against growth on the tip element, averaged over the sample",
        )?;
        dataset_f64(
            &t,
            "lateral",
            &tf.lateral_n,
            "N",
            "F·(z × u) on the tip element, averaged over the sample",
        )?;
        dataset_f64(
            &t,
            "accumulator",
            &g.accumulator,
            "N, N, 1",
            "running sums of the open sample (restart state)",
        )?;
        write_energy(&f.create_group("energy")?, &g.energy, &g.energy_account)?;
        let r = f.create_group("run")?;
        write_attrs(&r, run)?;
        attr_f64(&r, "surface_y_m", g.surface_y_m)?;
        attr_f64(&r, "floor_y_m", g.floor_y_m)?;
        attr_f64(&r, "mean_diameter_m", g.mean_diameter_m)?;
        attr_f64(&r, "target_depth_m", g.target_depth_m)?;
        attr_f64(&r, "max_length_m", g.max_length_m)?;
        attr_f64(&r, "start_depth_m", g.surface_y_m - g.root.end(0)[1])?;
        attr_str(&r, "stiffest_mode", &g.stiffest_mode)?;
        attr_u64(&r, "done", g.done as u64)?;
        attr_str(&r, "stop_reason", &g.stop_reason)?;
        if let Some(y) = g.lid_y_m {
            attr_f64(&r, "lid_y_m", y)?;
        }
        attr_f64(&r, "d_max_m", g.d_max_m)?;
        let res = f.create_group("results")?;
        write_attrs(&res, results)?;
        Ok(())
    }
}

/// The energy columns: (dataset name, description).
const ENERGY_COLUMNS: [(&str, &str); 11] = [
    ("time", "time of each sample (s)"),
    ("grown_length", "grown root length at each sample (m)"),
    (
        "kinetic_grains",
        "kinetic energy of the grains, translation + rotation",
    ),
    (
        "kinetic_root",
        "kinetic energy of the root elements (with the inertia scaling λ)",
    ),
    (
        "elastic_contacts",
        "elastic energy of grain-grain, grain-wall, grain-root and root-wall contacts, ½ k_n δ² + ½ k_t s²",
    ),
    (
        "elastic_root",
        "elastic energy of the root's joints, ½ k_j |gap|² + ½ K (α − α0)²",
    ),
    (
        "potential",
        "gravitational potential energy of the grains relative to y = 0",
    ),
    (
        "growth_work",
        "W_growth: work of the kinematic elongation on what the tip element touches, ∫ Σ F·(s/ℓ) v_g u dt (trapezoidal)",
    ),
    (
        "event_work",
        "W_events: kinetic energy of new elements minus bending energy released when maturing joints reset α0",
    ),
    (
        "dissipated",
        "D: energy dissipated by contact dashpots, Coulomb slip and joint dashpots",
    ),
    (
        "balance_error",
        "E(t) − E(0) − W_growth − W_events + D(t), E = kinetic + elastic + potential",
    ),
];

fn energy_columns(e: &EnergyLog) -> [&Vec<f64>; 11] {
    [
        &e.time_s,
        &e.grown_length_m,
        &e.kinetic_grains_j,
        &e.kinetic_root_j,
        &e.elastic_contacts_j,
        &e.elastic_root_j,
        &e.potential_j,
        &e.growth_work_j,
        &e.event_work_j,
        &e.dissipated_j,
        &e.balance_error_j,
    ]
}

fn write_energy(g: &Group, e: &EnergyLog, acc: &[f64; account::LEN]) -> Result<()> {
    for (k, ((name, what), col)) in ENERGY_COLUMNS.iter().zip(energy_columns(e)).enumerate() {
        let unit = match k {
            0 => "s",
            1 => "m",
            _ => "J",
        };
        dataset_f64(g, name, col, unit, what)?;
    }
    dataset_f64(
        g,
        "account",
        acc,
        "J, J, J, J, W, m, m",
        "running sums (restart state): E(0), W_growth, W_events, D, growth power of the last step, largest grain-root overlap, largest grain-grain/grain-wall overlap seen at the monitor checks",
    )?;
    Ok(())
}

fn read_energy(g: &Group) -> Result<(EnergyLog, [f64; account::LEN])> {
    let time_s: Vec<f64> = read_flat(g, "time", &[usize::MAX])?;
    let n = time_s.len();
    let mut cols: Vec<Vec<f64>> = vec![time_s];
    for (name, _) in &ENERGY_COLUMNS[1..] {
        cols.push(read_f64(g, name, n)?);
    }
    let mut it = cols.into_iter();
    let mut next = || it.next().unwrap_or_default();
    let log = EnergyLog {
        time_s: next(),
        grown_length_m: next(),
        kinetic_grains_j: next(),
        kinetic_root_j: next(),
        elastic_contacts_j: next(),
        elastic_root_j: next(),
        potential_j: next(),
        growth_work_j: next(),
        event_work_j: next(),
        dissipated_j: next(),
        balance_error_j: next(),
    };
    let a = read_f64(g, "account", account::LEN)?;
    let mut acc = [0.0; account::LEN];
    acc.copy_from_slice(&a);
    Ok((log, acc))
}

fn write_frames(g: &Group, frames: &[RootFrame]) -> Result<()> {
    let mut offsets = vec![0u64];
    let mut center: Vec<[f64; 2]> = Vec::new();
    let (mut angle, mut length, mut kb, mut a0): (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) =
        Default::default();
    for fr in frames {
        center.extend(fr.center.iter().cloned());
        angle.extend(&fr.angle);
        length.extend(&fr.length);
        kb.push(0.0);
        kb.extend(&fr.joint_kb);
        a0.push(std::f64::consts::PI);
        a0.extend(&fr.joint_alpha0);
        offsets.push(offsets.last().unwrap() + fr.angle.len() as u64);
    }
    let base: Vec<[f64; 2]> = center
        .iter()
        .zip(angle.iter().zip(&length))
        .map(|(c, (a, l))| [c[0] - 0.5 * l * a.cos(), c[1] - 0.5 * l * a.sin()])
        .collect();
    let end: Vec<[f64; 2]> = center
        .iter()
        .zip(angle.iter().zip(&length))
        .map(|(c, (a, l))| [c[0] + 0.5 * l * a.cos(), c[1] + 0.5 * l * a.sin()])
        .collect();
    let t: Vec<f64> = frames.iter().map(|f| f.time_s).collect();
    let gl: Vec<f64> = frames.iter().map(|f| f.grown_length_m).collect();
    dataset_f64(g, "time", &t, "s", "time of each frame")?;
    dataset_f64(g, "grown_length", &gl, "m", "grown length at each frame")?;
    dataset(
        g,
        "offset",
        &[offsets.len()],
        &offsets,
        "1",
        "frame f holds rows offset[f]..offset[f+1] of the per-element datasets",
    )?;
    dataset_vec2(g, "center", &center, "m", "element centres")?;
    dataset_vec2(g, "base", &base, "m", "element base points")?;
    dataset_vec2(g, "end", &end, "m", "element end points")?;
    dataset_f64(g, "angle", &angle, "rad", "element orientations")?;
    dataset_f64(g, "length", &length, "m", "element lengths")?;
    dataset_f64(
        g,
        "parent_joint_stiffness",
        &kb,
        "N m/rad",
        "stiffness of the joint to the parent element (0 for the fixed element)",
    )?;
    dataset_f64(
        g,
        "parent_joint_alpha0",
        &a0,
        "rad",
        "rest angle of the joint to the parent (π for the fixed element)",
    )?;
    Ok(())
}

/// `/grain_frames`: the soil at some root frames, T×N datasets (N constant, so XDMF readers
/// take hyperslabs of them).
fn write_grain_frames(f: &File, gf: &GrainFrames, frames: &[RootFrame], n: usize) -> Result<()> {
    let g = f.create_group("grain_frames")?;
    let t = gf.root_frame.len();
    attr_u64(&g, "count", t as u64)?;
    attr_u64(&g, "grain_count", n as u64)?;
    let time: Vec<f64> = gf
        .root_frame
        .iter()
        .map(|&k| frames[k as usize].time_s)
        .collect();
    let flat = |v: &[[f64; 2]]| -> Vec<f64> { v.iter().flatten().copied().collect() };
    dataset_f64(&g, "time", &time, "s", "time of each grain frame")?;
    dataset(
        &g,
        "root_frame",
        &[t],
        &gf.root_frame,
        "1",
        "index of the /root/frames frame taken at the same time",
    )?;
    dataset(
        &g,
        "position",
        &[t, n, 2],
        &flat(&gf.position),
        "m",
        "grain centres",
    )?;
    dataset(
        &g,
        "velocity",
        &[t, n, 2],
        &flat(&gf.velocity),
        "m/s",
        "grain centre velocities",
    )?;
    dataset(
        &g,
        "contact_force",
        &[t, n],
        &gf.contact_force_n,
        "N",
        "sum over each grain's grain-grain and grain-wall contacts of |f_c|, spring part (k_n δ, k_t s)",
    )
}

/// Reads `/grain_frames` (absent in files from before grain frames: none).
fn read_grain_frames(f: &File, n: usize, root_frames: usize) -> Result<GrainFrames> {
    let Ok(g) = f.group("grain_frames") else {
        return Ok(GrainFrames::default());
    };
    let t = read_attr_u64(&g, "count")? as usize;
    let root_frame: Vec<u64> = read_flat(&g, "root_frame", &[t])?;
    if root_frame.iter().any(|&k| k as usize >= root_frames) {
        return Err(Error::Other(
            "grain_frames/root_frame names a root frame that does not exist".into(),
        ));
    }
    let pairs =
        |v: Vec<f64>| -> Vec<[f64; 2]> { v.chunks_exact(2).map(|c| [c[0], c[1]]).collect() };
    Ok(GrainFrames {
        root_frame,
        position: pairs(read_flat(&g, "position", &[t, n, 2])?),
        velocity: pairs(read_flat(&g, "velocity", &[t, n, 2])?),
        contact_force_n: read_flat(&g, "contact_force", &[t, n])?,
    })
}

fn read_frames(g: &Group) -> Result<Vec<RootFrame>> {
    let t: Vec<f64> = read_flat(g, "time", &[usize::MAX])?;
    let gl = read_f64(g, "grown_length", t.len())?;
    let off: Vec<u64> = read_flat(g, "offset", &[t.len() + 1])?;
    let total = *off.last().unwrap_or(&0) as usize;
    let center = read_vec2(g, "center", total)?;
    let angle = read_f64(g, "angle", total)?;
    let length = read_f64(g, "length", total)?;
    let kb = read_f64(g, "parent_joint_stiffness", total)?;
    let a0 = read_f64(g, "parent_joint_alpha0", total)?;
    Ok((0..t.len())
        .map(|f| {
            let (a, b) = (off[f] as usize, off[f + 1] as usize);
            RootFrame {
                time_s: t[f],
                grown_length_m: gl[f],
                center: center[a..b].to_vec(),
                angle: angle[a..b].to_vec(),
                length: length[a..b].to_vec(),
                joint_kb: kb[a + 1..b].to_vec(),
                joint_alpha0: a0[a + 1..b].to_vec(),
            }
        })
        .collect())
}

/// Reads a growth file back into a resumable run (bitwise: the state continues exactly).
pub fn read_growth(path: &Path) -> Result<Growth> {
    let f: File = super::soil_file::open_checked(path, &["growth"])?;
    load_growth(&f, path)
}

/// Reads a growth run from an open file (a result file or a checkpoint).
pub fn load_growth(f: &File, path: &Path) -> Result<Growth> {
    let inner = || -> Result<Growth> {
        let cfg_text = read_attr_str(f, "grow_config_toml")?;
        let config: GrowConfig =
            toml::from_str(&cfg_text).map_err(|e| Error::Other(e.to_string()))?;
        let mut soil = read_soil(f, path)?;
        soil.account_energy = true;
        let root_g = f.group("root")?;
        let lambda = read_attr_f64(&root_g, "inertia_scale")?;
        let root = read_root_state(
            &root_g.group("elements")?,
            config.root.clone(),
            &soil,
            lambda,
        )?;
        let frames = read_frames(&root_g.group("frames")?)?;
        let grain_frames = read_grain_frames(f, soil.grains.len(), frames.len())?;
        let t = f.group("tip_force")?;
        let time_s: Vec<f64> = read_flat(&t, "time", &[usize::MAX])?;
        let n = time_s.len();
        let tip_forces = TipForces {
            grown_length_m: read_f64(&t, "grown_length", n)?,
            tip: read_vec2(&t, "tip", n)?,
            axial_n: read_f64(&t, "axial", n)?,
            lateral_n: read_f64(&t, "lateral", n)?,
            time_s,
        };
        let acc = read_f64(&t, "accumulator", 3)?;
        let (energy, energy_account) = read_energy(&f.group("energy")?)?;
        let r = f.group("run")?;
        Ok(Growth {
            energy,
            energy_account,
            config,
            soil,
            root,
            surface_y_m: read_attr_f64(&r, "surface_y_m")?,
            floor_y_m: read_attr_f64(&r, "floor_y_m")?,
            mean_diameter_m: read_attr_f64(&r, "mean_diameter_m")?,
            target_depth_m: read_attr_f64(&r, "target_depth_m")?,
            max_length_m: read_attr_f64(&r, "max_length_m")?,
            frames,
            grain_frames,
            tip_forces,
            accumulator: [acc[0], acc[1], acc[2]],
            stiffest_mode: read_attr_str(&r, "stiffest_mode")?,
            done: read_attr_u64(&r, "done")? != 0,
            stop_reason: read_attr_str(&r, "stop_reason")?,
            lid_y_m: if has_attr(&r, "lid_y_m") {
                Some(read_attr_f64(&r, "lid_y_m")?)
            } else {
                None
            },
            d_max_m: read_attr_f64(&r, "d_max_m")?,
        })
    };
    inner().map_err(|e| match e {
        Error::BadFile { .. } | Error::Input { .. } => e,
        other => Error::bad_file(path.display(), format!("incomplete growth file: {other}")),
    })
}

/// Writes a penetration test atomically.
pub fn write_penetration(path: &Path, p: &Penetration, run: &Attrs, results: &Attrs) -> Result<()> {
    super::atomic::write_hdf5_atomically(path, |f| {
        write_header(f, "penetration")?;
        attr_str(f, "source", "rootdem penetrate")?;
        fill_penetration(f, p, run, results)
    })
}

/// Writes a penetration test's groups into an open file (a result file or a checkpoint).
pub fn fill_penetration(f: &File, p: &Penetration, run: &Attrs, results: &Attrs) -> Result<()> {
    {
        attr_str(
            f,
            "penetrate_config_toml",
            &toml::to_string(&p.config).map_err(|e| Error::Other(e.to_string()))?,
        )?;
        write_soil(f, &p.soil)?;
        let rod = f.create_group("rod")?;
        attr_f64(&rod, "radius_m", p.config.radius_m)?;
        attr_f64(&rod, "speed_m_s", p.config.speed_m_s)?;
        attr_f64(&rod, "friction", p.config.friction)?;
        attr_f64(&rod, "beta", p.config.beta)?;
        attr_f64(&rod, "gap_m", 2.0 * p.config.radius_m / p.config.beta)?;
        dataset_vec2(
            &rod,
            "tip",
            &[p.rod.tip],
            "m",
            "tip (centre of the tip cap) at the end",
        )?;
        let rec: &PenetrationRecord = &p.record;
        dataset_f64(
            &rod,
            "depth",
            &rec.depth_m,
            "m",
            "tip depth below the surface at the end of each sample",
        )?;
        dataset_f64(
            &rod,
            "axial_force",
            &rec.axial_n,
            "N",
            "upward force of the grains on the rod, averaged over the sample",
        )?;
        dataset_f64(
            &rod,
            "lateral_force",
            &rec.lateral_n,
            "N",
            "x force of the grains on the rod, averaged over the sample",
        )?;
        dataset_f64(
            &rod,
            "cap_axial_force",
            &rec.cap_axial_n,
            "N",
            "upward force of the grains touching the cap (centre below the cap's centre), averaged over the sample; the shaft's is axial_force − cap_axial_force",
        )?;
        dataset_f64(
            &rod,
            "accumulator",
            &p.accumulator,
            "N, N, 1, N",
            "running sums of the open sample (restart state)",
        )?;
        dataset_vec2(
            &rod,
            "force",
            &[p.rod.force],
            "N",
            "force of the grains on the rod at the last step",
        )?;
        let c = &p.rod.contacts;
        let touching: Vec<usize> = (0..c.seg.len()).filter(|&k| c.shear[k] != 0.0).collect();
        let tp: Vec<u32> = touching.iter().map(|&k| c.grain[k]).collect();
        let ts: Vec<f64> = touching.iter().map(|&k| c.shear[k]).collect();
        dataset(
            &rod,
            "contact_grains",
            &[tp.len()],
            &tp,
            "1",
            "grains with a tangential history on the rod",
        )?;
        dataset_f64(
            &rod,
            "contact_tangential_displacement",
            &ts,
            "m",
            "their tangential displacements",
        )?;
        let r = f.create_group("run")?;
        write_attrs(&r, run)?;
        attr_f64(&r, "surface_y_m", p.surface_y_m)?;
        attr_f64(&r, "floor_y_m", p.floor_y_m)?;
        attr_f64(&r, "mean_diameter_m", p.mean_diameter_m)?;
        attr_f64(&r, "d_max_m", p.d_max_m)?;
        attr_f64(&r, "start_y_m", p.start_y_m)?;
        attr_f64(&r, "rod_length_m", p.rod.length_m)?;
        attr_u64(&r, "done", p.done as u64)?;
        let res = f.create_group("results")?;
        write_attrs(&res, results)?;
        Ok(())
    }
}

/// Reads a penetration test from an open file (a result file or a checkpoint), exactly.
pub fn load_penetration(f: &File, path: &Path) -> Result<Penetration> {
    let inner = || -> Result<Penetration> {
        let text = read_attr_str(f, "penetrate_config_toml")?;
        let config: crate::scenes::penetrate::PenetrateConfig =
            toml::from_str(&text).map_err(|e| Error::Other(e.to_string()))?;
        let soil = read_soil(f, path)?;
        let rod_g = f.group("rod")?;
        let r = f.group("run")?;
        let tip = read_vec2(&rod_g, "tip", 1)?[0];
        let depth_m: Vec<f64> = read_flat(&rod_g, "depth", &[usize::MAX])?;
        let n = depth_m.len();
        let record = PenetrationRecord {
            axial_n: read_f64(&rod_g, "axial_force", n)?,
            lateral_n: read_f64(&rod_g, "lateral_force", n)?,
            cap_axial_n: read_f64(&rod_g, "cap_axial_force", n)?,
            depth_m,
        };
        let acc = read_f64(&rod_g, "accumulator", 4)?;
        let law = crate::engine::ContactLaw {
            friction: config.friction,
            ..soil.law
        };
        let mut rod = crate::root::rod::Rod::new(
            tip,
            read_attr_f64(&r, "rod_length_m")?,
            config.radius_m,
            config.speed_m_s,
            law.coefficients(),
            soil.neighbors.skin_m,
        );
        rod.force = read_vec2(&rod_g, "force", 1)?[0];
        let grains: Vec<u32> = read_flat(&rod_g, "contact_grains", &[usize::MAX])?;
        let shear = read_f64(&rod_g, "contact_tangential_displacement", grains.len())?;
        rod.prepare_contacts(&soil.grains);
        for (g, s) in grains.iter().zip(&shear) {
            if !rod.contacts.set_shear(0, *g, *s) {
                return Err(Error::Other(format!(
                    "rod contact with grain {g} is not a candidate pair"
                )));
            }
        }
        Ok(Penetration {
            config,
            soil,
            rod,
            surface_y_m: read_attr_f64(&r, "surface_y_m")?,
            floor_y_m: read_attr_f64(&r, "floor_y_m")?,
            d_max_m: read_attr_f64(&r, "d_max_m")?,
            mean_diameter_m: read_attr_f64(&r, "mean_diameter_m")?,
            start_y_m: read_attr_f64(&r, "start_y_m")?,
            record,
            accumulator: [acc[0], acc[1], acc[2], acc[3]],
            done: read_attr_u64(&r, "done")? != 0,
            force_before: Vec::new(),
        })
    };
    inner().map_err(|e| match e {
        Error::BadFile { .. } | Error::Input { .. } => e,
        other => Error::bad_file(
            path.display(),
            format!("incomplete penetration file: {other}"),
        ),
    })
}
