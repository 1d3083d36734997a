//! The root chain in HDF5: its parameters as attributes and its exact state (elements, joints,
//! contact histories), for growth files and checkpoints. Layout in data_schema.md (`/root`).

use super::h5util::*;
use super::soil_file::{Attrs, Value};
use crate::error::{Error, Result};
use crate::root::params::{InertiaScaling, JointContacts};
use crate::root::{Root, RootConfig};
use hdf5::Group;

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
        (
            JointContacts::KEY.into(),
            Value::Str(cfg.joint_contacts.name().into()),
        ),
    ]
}

/// One saved array of the chain: dataset name under `/root/elements`, unit, description, and
/// the field it is written from and read back into (one list for both directions).
struct StateArray {
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    /// One value per joint (n − 1) rather than per element (n).
    per_joint: bool,
    field: Field,
}

/// A field of [`Root`], read-only and mutable.
enum Field {
    F64(fn(&Root) -> &Vec<f64>, fn(&mut Root) -> &mut Vec<f64>),
    Vec2(
        fn(&Root) -> &Vec<[f64; 2]>,
        fn(&mut Root) -> &mut Vec<[f64; 2]>,
    ),
}

/// A [`StateArray`] of the field `$field` (`f64` or `vec2`, per element unless `per_joint`).
macro_rules! state {
    ($kind:ident $field:ident, $per_joint:expr, $name:literal, $unit:literal, $what:literal) => {
        StateArray {
            name: $name,
            unit: $unit,
            description: $what,
            per_joint: $per_joint,
            field: Field::$kind(|r| &r.$field, |r| &mut r.$field),
        }
    };
}

/// The chain's state arrays, in file order (the derived `base`, `end` and `joint_alpha` and the
/// contact histories are written beside them).
#[rustfmt::skip]
const STATE: [StateArray; 10] = [
    state!(Vec2 center, false, "center", "m", "centre of mass of each element"),
    state!(F64 length, false, "length", "m", "axis length of each element"),
    state!(F64 angle, false, "angle", "rad",
        "orientation φ of each element's axis, counter-clockwise from +x, not wrapped"),
    state!(Vec2 vel, false, "velocity", "m/s", "centre velocity (growth excluded)"),
    state!(F64 omega, false, "angular_velocity", "rad/s", "angular velocity"),
    state!(Vec2 force, false, "force", "N", "total force of the last step (restart state)"),
    state!(F64 torque, false, "torque", "N m", "total torque of the last step (restart state)"),
    state!(Vec2 contact_force, false, "contact_force", "N",
        "force of grains and walls on each element at the last step"),
    state!(F64 joint_kb, true, "joint_stiffness", "N m/rad",
        "bending stiffness of joint k (elements k, k+1): K_b growing, f_s K_b mature"),
    state!(F64 joint_alpha0, true, "joint_alpha0", "rad", "rest angle α0 of joint k (π = straight)"),
];

/// Writes the chain's exact state into `g` (`/root/elements`).
pub fn write_root_state(g: &Group, root: &Root) -> Result<()> {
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
    for a in &STATE {
        match a.field {
            Field::F64(get, _) => dataset_f64(g, a.name, get(root), a.unit, a.description)?,
            Field::Vec2(get, _) => dataset_vec2(g, a.name, get(root), a.unit, a.description)?,
        }
    }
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

/// Reads the chain written by [`write_root_state`] back, exactly, with inertia scale λ fixed to
/// the stored one.
pub fn read_root_state(
    g: &Group,
    cfg: RootConfig,
    soil: &crate::engine::Soil,
    inertia_scale: f64,
) -> Result<Root> {
    let n = read_attr_u64(g, "count")? as usize;
    let mut cfg = cfg;
    cfg.inertia_scaling = InertiaScaling::Factor(inertia_scale);
    let mut root = Root::new(
        cfg,
        &soil.law,
        [0.0, 0.0],
        soil.neighbors.skin_m,
        1.0,
        1.0,
        soil.period(),
    );
    for a in &STATE {
        let len = if a.per_joint { n - 1 } else { n };
        match a.field {
            Field::F64(_, get_mut) => *get_mut(&mut root) = read_f64(g, a.name, len)?,
            Field::Vec2(_, get_mut) => *get_mut(&mut root) = read_vec2(g, a.name, len)?,
        }
    }
    let ws: Vec<f64> = read_flat(g, "wall_tangential_displacement", &[n, 4])?;
    root.wall_shear = ws
        .chunks_exact(4)
        .map(|w| [w[0], w[1], w[2], w[3]])
        .collect();
    let pairs: Vec<u32> = read_flat(g, "contact_pairs", &[usize::MAX, 2])?;
    let shear: Vec<f64> = read_flat(g, "contact_tangential_displacement", &[pairs.len() / 2])?;
    let segs = root.segments();
    root.contacts.update(&segs, &soil.grains, None);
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
