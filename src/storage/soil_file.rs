//! Soil state files (packings, final states, checkpoints' soil part). Layout in data_schema.md.

use super::h5util::*;
use crate::engine::periodic::displacement;
use crate::engine::{ContactLaw, Grains, MassModel, Material, PeriodicX, Soil, Walls};
use crate::error::{Error, Result};
use hdf5::{File, Group};
use std::path::Path;

/// Version of the file layout; bumped on any incompatible change.
pub const SCHEMA_VERSION: u64 = 1;
/// Value of the root attribute `program` in every file the program writes.
pub const PROGRAM: &str = "rootdem";

/// A scalar attribute value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    F64(f64),
    U64(u64),
    Str(String),
}

/// Named attributes, written in order.
pub type Attrs = Vec<(String, Value)>;

/// Writes a list of attributes onto a location.
pub fn write_attrs(loc: &hdf5::Location, attrs: &Attrs) -> Result<()> {
    for (k, v) in attrs {
        match v {
            Value::F64(x) => attr_f64(loc, k, *x)?,
            Value::U64(x) => attr_u64(loc, k, *x)?,
            Value::Str(s) => attr_str(loc, k, s)?,
        }
    }
    Ok(())
}

/// Writes the root identification attributes.
pub fn write_header(file: &File, kind: &str) -> Result<()> {
    attr_str(file, "program", PROGRAM)?;
    attr_str(file, "program_version", crate::VERSION)?;
    attr_str(file, "git_hash", crate::GIT_HASH)?;
    attr_u64(file, "schema_version", SCHEMA_VERSION)?;
    attr_str(file, "file_kind", kind)?;
    attr_str(file, "units", "SI (m, s, kg, N, rad)")?;
    Ok(())
}

/// Opens a file written by this program and checks its header; `kinds` are the accepted kinds.
pub fn open_checked(path: &Path, kinds: &[&str]) -> Result<File> {
    let shown = &path.display().to_string();
    if !path.exists() {
        return Err(Error::bad_file(shown, "no such file"));
    }
    let file = File::open(path)
        .map_err(|e| Error::bad_file(shown, format!("not a readable HDF5 file ({e})")))?;
    let program = read_attr_str(&file, "program")
        .map_err(|_| Error::bad_file(shown, "not a rootdem file (no 'program' attribute)"))?;
    if program != PROGRAM {
        return Err(Error::bad_file(
            shown,
            format!("written by '{program}', not rootdem"),
        ));
    }
    let version = read_attr_u64(&file, "schema_version")
        .map_err(|_| Error::bad_file(shown, "no schema_version attribute"))?;
    if version != SCHEMA_VERSION {
        return Err(Error::bad_file(
            shown,
            format!("schema_version {version}, this program reads {SCHEMA_VERSION}"),
        ));
    }
    let kind = read_attr_str(&file, "file_kind")
        .map_err(|_| Error::bad_file(shown, "no file_kind attribute"))?;
    if !kinds.contains(&kind.as_str()) {
        return Err(Error::bad_file(
            shown,
            format!("file_kind '{kind}', expected one of {kinds:?}"),
        ));
    }
    // Every byte is verified before use; files without a checksum (hand-made, or from before
    // checksums) are read as they are.
    if super::checksum::recorded(&file).is_some() {
        super::checksum::verify(&file, path)?;
    }
    Ok(file)
}

/// Writes the soil's whole state under the file root: /grains, /contacts, /box, /parameters
/// (the physics) and /state (time, step, dt).
pub fn write_soil(file: &File, soil: &Soil) -> Result<()> {
    write_grains(file, soil)?;
    write_contacts(file, soil)?;
    write_box(file, soil)?;
    let p = file.create_group("parameters")?;
    write_attrs(&p, &physics_attrs(soil))?;

    let s = file.create_group("state")?;
    attr_f64(&s, "time_s", soil.time)?;
    attr_u64(&s, "step", soil.step)?;
    attr_f64(&s, "dt_s", soil.dt)?;
    Ok(())
}

/// `/grains`: every grain's state and size.
fn write_grains(file: &File, soil: &Soil) -> Result<()> {
    let g = &soil.grains;
    let n = g.len();
    let grains = file.create_group("grains")?;
    attr_u64(&grains, "count", n as u64)?;
    dataset_vec2(&grains, "position", &g.pos, "m", "grain centre (x, y)")?;
    dataset_vec2(&grains, "velocity", &g.vel, "m/s", "grain centre velocity")?;
    dataset_f64(
        &grains,
        "angular_velocity",
        &g.omega,
        "rad/s",
        "counter-clockwise angular velocity",
    )?;
    dataset_f64(
        &grains,
        "radius",
        &g.radius,
        "m",
        "outer radius R_p (grain-grain and grain-wall contacts)",
    )?;
    dataset_f64(
        &grains,
        "inner_radius",
        &g.inner_radius,
        "m",
        "inner radius R'_p = R_p - d_g/2 (grain-root contacts)",
    )?;
    dataset_f64(
        &grains,
        "mass",
        &g.mass,
        "kg",
        "mass from density and mass model",
    )?;
    dataset_vec2(
        &grains,
        "force",
        &g.force,
        "N",
        "total force at the last step (restart state)",
    )?;
    dataset_f64(
        &grains,
        "torque",
        &g.torque,
        "N m",
        "total torque at the last step (restart state)",
    )?;
    Ok(())
}

/// `/contacts`: the tangential history of touching pairs and of grains on walls.
fn write_contacts(file: &File, soil: &Soil) -> Result<()> {
    let (g, n) = (&soil.grains, soil.grains.len());
    let contacts = file.create_group("contacts")?;
    let mut pairs = Vec::new();
    let mut shear = Vec::new();
    let nl = &soil.neighbors;
    for k in 0..nl.len() {
        let (i, j) = (nl.first[k] as usize, nl.second[k] as usize);
        let [dx, dy] = displacement(soil.period(), g.pos[i], g.pos[j]);
        let r = g.radius[i] + g.radius[j];
        if dx * dx + dy * dy < r * r {
            pairs.extend_from_slice(&[i as u32, j as u32]);
            shear.push(nl.shear[k]);
        }
    }
    attr_u64(&contacts, "count", shear.len() as u64)?;
    dataset(
        &contacts,
        "pairs",
        &[shear.len(), 2],
        &pairs,
        "1",
        "grain indices (i < j) of touching pairs",
    )?;
    dataset_f64(
        &contacts,
        "tangential_displacement",
        &shear,
        "m",
        "Cundall-Strack elastic tangential displacement s of each pair, along t = z x n, n from i to j",
    )?;
    if soil.walls.is_some() {
        let flat: Vec<f64> = soil
            .wall_shear
            .iter()
            .flat_map(|w| w.iter().copied())
            .collect();
        dataset(
            &contacts,
            "wall_tangential_displacement",
            &[n, 4],
            &flat,
            "m",
            "tangential displacement of each grain on the walls left, right, bottom, top",
        )?;
    }
    Ok(())
}

/// `/box` (walls and period), when the soil has either.
fn write_box(file: &File, soil: &Soil) -> Result<()> {
    if soil.walls.is_some() || soil.period().is_some() {
        let bx = file.create_group("box")?;
        let w = soil.walls.unwrap_or(Walls {
            left_x_m: None,
            right_x_m: None,
            bottom_y_m: None,
            top_y_m: None,
        });
        for (name, v) in [
            ("left_x_m", w.left_x_m),
            ("right_x_m", w.right_x_m),
            ("bottom_y_m", w.bottom_y_m),
            ("top_y_m", w.top_y_m),
            ("periodic_width_m", soil.period().map(|p| p.width_m)),
        ] {
            if let Some(v) = v {
                attr_f64(&bx, name, v)?;
            }
        }
        attr_str(&bx, "sides", sides_name(soil))?;
    }
    Ok(())
}

/// `periodic` (x wraps with period `periodic_width_m`) or `walls`.
pub fn sides_name(soil: &Soil) -> &'static str {
    if soil.period().is_some() {
        "periodic"
    } else {
        "walls"
    }
}

/// `/run` attributes of a checkpoint: dt_s, steps, physical_time_s (as in a result file, without
/// the wall time, which the manifest keeps).
pub fn step_attrs(soil: &Soil) -> Attrs {
    vec![
        ("dt_s".into(), Value::F64(soil.dt)),
        ("steps".into(), Value::U64(soil.step)),
        ("physical_time_s".into(), Value::F64(soil.time)),
    ]
}

/// The soil's physics as attributes (contact law, material, gravity, skin).
pub fn physics_attrs(soil: &Soil) -> Attrs {
    let l = &soil.law;
    let m = &soil.material;
    let mut a: Attrs = vec![
        ("kn_n_per_m".into(), Value::F64(l.kn_n_per_m)),
        ("kt_n_per_m".into(), Value::F64(l.kt_n_per_m)),
        ("restitution".into(), Value::F64(l.restitution)),
        (
            "tangential_damping_ratio".into(),
            Value::F64(l.tangential_damping_ratio),
        ),
        ("friction".into(), Value::F64(l.friction)),
        ("density_kg_m3".into(), Value::F64(m.density_kg_m3)),
        ("mass_model".into(), Value::Str(m.mass_model_name().into())),
        ("skin_m".into(), Value::F64(soil.neighbors.skin_m)),
    ];
    if let MassModel::Disk { thickness_m } = m.mass_model {
        a.push(("disk_thickness_m".into(), Value::F64(thickness_m)));
    }
    if let Some([gx, gy]) = soil.gravity {
        a.push(("gravity_x_m_s2".into(), Value::F64(gx)));
        a.push(("gravity_y_m_s2".into(), Value::F64(gy)));
    }
    a
}

fn bad(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::bad_file(path.display(), e.to_string())
}

/// Reads a soil back, exactly: positions, velocities, forces, contact histories, time and step.
pub fn read_soil(file: &File, path: &Path) -> Result<Soil> {
    let inner = || -> Result<Soil> {
        let grains: Group = file.group("grains")?;
        let n = read_attr_u64(&grains, "count")? as usize;
        let pos = read_vec2(&grains, "position", n)?;
        let vel = read_vec2(&grains, "velocity", n)?;
        let omega = read_f64(&grains, "angular_velocity", n)?;
        let radius = read_f64(&grains, "radius", n)?;
        let inner_radius = read_f64(&grains, "inner_radius", n)?;
        let force = read_vec2(&grains, "force", n)?;
        let torque = read_f64(&grains, "torque", n)?;
        for (name, v) in [
            ("position", pos.as_flattened()),
            ("velocity", vel.as_flattened()),
            ("angular_velocity", &omega[..]),
            ("radius", &radius[..]),
            ("inner_radius", &inner_radius[..]),
            ("force", force.as_flattened()),
            ("torque", &torque[..]),
        ] {
            all_finite(path, &format!("/grains/{name}"), v)?;
        }

        let (law, material, gravity, skin) = read_parameters(file, path)?;
        let (walls, period) = read_box(file, path)?;

        let mut g = Grains::with_inner(pos, radius, inner_radius, vel, omega, &material)?;
        g.force = force;
        g.torque = torque;
        let mut soil = Soil::new(g, material, law, walls, gravity, skin);
        soil.set_period(period);

        let c = file.group("contacts")?;
        let m = read_attr_u64(&c, "count")? as usize;
        let pairs: Vec<u32> = read_flat(&c, "pairs", &[m, 2])?;
        let shear = read_f64(&c, "tangential_displacement", m)?;
        all_finite(path, "/contacts/tangential_displacement", &shear)?;
        soil.neighbors.build(&soil.grains.pos, &soil.grains.radius);
        for k in 0..m {
            let (i, j) = (pairs[2 * k], pairs[2 * k + 1]);
            if i as usize >= n || j as usize >= n || !soil.neighbors.set_shear(i, j, shear[k]) {
                return Err(Error::Other(format!(
                    "contact ({i}, {j}) is not a pair of nearby grains"
                )));
            }
        }
        if soil.walls.is_some() {
            let flat: Vec<f64> = read_flat(&c, "wall_tangential_displacement", &[n, 4])?;
            soil.wall_shear = flat
                .chunks_exact(4)
                .map(|w| [w[0], w[1], w[2], w[3]])
                .collect();
        }
        let s = file.group("state")?;
        soil.time = read_attr_f64(&s, "time_s")?;
        soil.step = read_attr_u64(&s, "step")?;
        soil.dt = read_attr_f64(&s, "dt_s")?;
        all_finite(path, "/state@time_s", &[soil.time])?;
        if !(soil.dt.is_finite() && soil.dt > 0.0) {
            return Err(bad(path, format!("/state@dt_s = {}: must be > 0", soil.dt)));
        }
        Ok(soil)
    };
    inner().map_err(|e| match e {
        Error::Input { .. } | Error::BadFile { .. } => e,
        other => bad(
            path,
            format!("incomplete or inconsistent soil state: {other}"),
        ),
    })
}

/// `/parameters`: the contact law, the material, gravity and the Verlet skin, validated.
fn read_parameters(
    file: &File,
    path: &Path,
) -> Result<(ContactLaw, Material, Option<[f64; 2]>, f64)> {
    let p = file.group("parameters")?;
    let law = ContactLaw {
        kn_n_per_m: read_attr_f64(&p, "kn_n_per_m")?,
        kt_n_per_m: read_attr_f64(&p, "kt_n_per_m")?,
        restitution: read_attr_f64(&p, "restitution")?,
        tangential_damping_ratio: read_attr_f64(&p, "tangential_damping_ratio")?,
        friction: read_attr_f64(&p, "friction")?,
    };
    law.validate("parameters")?;
    let mass_model = match read_attr_str(&p, "mass_model")?.as_str() {
        "sphere" => MassModel::Sphere,
        "disk" => MassModel::Disk {
            thickness_m: read_attr_f64(&p, "disk_thickness_m")?,
        },
        other => return Err(Error::Other(format!("unknown mass_model '{other}'"))),
    };
    let material = Material {
        density_kg_m3: read_attr_f64(&p, "density_kg_m3")?,
        mass_model,
    };
    material.validate()?;
    let gravity = if has_attr(&p, "gravity_y_m_s2") {
        Some([
            read_attr_f64(&p, "gravity_x_m_s2")?,
            read_attr_f64(&p, "gravity_y_m_s2")?,
        ])
    } else {
        None
    };
    let skin = read_attr_f64(&p, "skin_m")?;
    let gx = gravity.unwrap_or_default();
    all_finite(path, "/parameters@gravity_x_m_s2, gravity_y_m_s2", &gx)?;
    all_finite(path, "/parameters@skin_m", &[skin])?;
    Ok((law, material, gravity, skin))
}

/// `/box`: the walls and the period (none without the group).
fn read_box(file: &File, path: &Path) -> Result<(Option<Walls>, Option<PeriodicX>)> {
    if !file.link_exists("box") {
        return Ok((None, None));
    }
    let b = file.group("box")?;
    let get = |name: &str| -> Result<Option<f64>> {
        Ok(if has_attr(&b, name) {
            Some(read_attr_f64(&b, name)?)
        } else {
            None
        })
    };
    let w = Walls {
        left_x_m: get("left_x_m")?,
        right_x_m: get("right_x_m")?,
        bottom_y_m: get("bottom_y_m")?,
        top_y_m: get("top_y_m")?,
    };
    let planes: Vec<f64> = w.planes().iter().flatten().copied().collect();
    all_finite(path, "/box (wall positions)", &planes)?;
    let period = get("periodic_width_m")?.map(|width_m| PeriodicX { width_m });
    if let Some(p) = period
        && !(p.width_m.is_finite() && p.width_m > 0.0)
    {
        return Err(Error::Other(format!(
            "box.periodic_width_m = {} is not a width",
            p.width_m
        )));
    }
    // A box group without planes is a wall-less periodic soil (or an empty Walls).
    let any = w.planes().iter().any(Option::is_some);
    Ok(((any || period.is_none()).then_some(w), period))
}

/// Reads /results attributes as f64 (missing ones are skipped).
pub fn read_result_f64(file: &File, name: &str) -> Option<f64> {
    let r = file.group("results").ok()?;
    read_attr_f64(&r, name).ok()
}

/// A /results attribute the caller computes with: absent is `None`; present, it must be
/// finite, else the file is refused naming it (a NaN surface would make a root scene hang).
pub fn read_result_finite(file: &File, path: &Path, name: &str) -> Result<Option<f64>> {
    match read_result_f64(file, name) {
        Some(x) if !x.is_finite() => Err(bad(
            path,
            format!("/results@{name} = {x}: a stored result must be finite"),
        )),
        other => Ok(other),
    }
}

/// Refuses a file whose /results hold a non-finite number (every f64 attribute), naming it:
/// a packing is an input, and every result it carries must be usable.
pub fn results_finite(file: &File, path: &Path) -> Result<()> {
    let Ok(r) = file.group("results") else {
        return Ok(());
    };
    for name in r.attr_names()? {
        if let Ok(x) = read_attr_f64(&r, &name) {
            all_finite(path, &format!("/results@{name}"), &[x])?;
        }
    }
    Ok(())
}

/// Refuses a non-finite value in `v` (the values of `what` in the file at `path`), naming
/// `what`, the first bad index and its value.
fn all_finite(path: &Path, what: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(k) => Err(bad(
            path,
            format!("{what}[{k}] = {}: stored values must be finite", v[k]),
        )),
    }
}

/// Writes the sleep state (restart state of sleeping, see [`crate::engine::sleep`]) as
/// `/sleep/{asleep, quiet_steps, pinned}`, if the soil sleeps.
pub fn write_sleep(file: &File, soil: &Soil) -> Result<()> {
    let Some(s) = &soil.sleep else {
        return Ok(());
    };
    let g = file.create_group("sleep")?;
    let n = s.asleep.len();
    let flag = |v: &[bool]| v.iter().map(|&b| b as u8).collect::<Vec<u8>>();
    dataset(
        &g,
        "asleep",
        &[n],
        &flag(&s.asleep),
        "1",
        "1: the grain sleeps (frozen)",
    )?;
    dataset(
        &g,
        "quiet_steps",
        &[n],
        &s.quiet,
        "1",
        "consecutive quiet steps of each awake grain",
    )?;
    dataset(
        &g,
        "pinned",
        &[n],
        &flag(&s.pinned),
        "1",
        "1: kept awake by the scene (near the root)",
    )?;
    attr_u64(&g, "wakes", s.wakes)?;
    Ok(())
}

/// Restores the sleep state written by [`write_sleep`] into a soil whose sleeping is on.
pub fn read_sleep(file: &File, soil: &mut Soil) -> Result<()> {
    let n = soil.grains.len();
    let Some(s) = soil.sleep.as_mut() else {
        return Ok(());
    };
    let g = file
        .group("sleep")
        .map_err(|_| Error::Other("sleeping is on but the file has no /sleep group".to_string()))?;
    let flag = |v: Vec<u8>| v.into_iter().map(|b| b != 0).collect::<Vec<bool>>();
    let asleep = flag(read_flat(&g, "asleep", &[n])?);
    let quiet: Vec<u32> = read_flat(&g, "quiet_steps", &[n])?;
    let pinned = flag(read_flat(&g, "pinned", &[n])?);
    s.restore(asleep, quiet, pinned);
    s.wakes = read_attr_u64(&g, "wakes")?;
    Ok(())
}
