//! Packing files: a settled soil plus how it was made and what was measured on it.

use super::h5util::attr_str;
use super::soil_file::{Attrs, Value, write_attrs, write_header, write_soil};
use crate::engine::Soil;
use crate::error::Result;
use std::path::Path;

/// Writes a packing file atomically: the soil, `/parameters` extras (how it was made) and
/// `/results` (what was measured).
pub fn write_packing(
    path: &Path,
    soil: &Soil,
    provenance: &Attrs,
    results: &Attrs,
    source: &str,
) -> Result<()> {
    super::atomic::write_hdf5_atomically(path, |f| {
        write_header(f, "packing")?;
        attr_str(f, "source", source)?;
        write_soil(f, soil)?;
        let p = f.group("parameters")?;
        write_attrs(&p, provenance)?;
        let r = f.create_group("results")?;
        write_attrs(&r, results)?;
        Ok(())
    })
}

/// How a deposit was made, as attributes.
pub fn deposit_provenance(cfg: &crate::scenes::deposit::DepositConfig) -> Result<Attrs> {
    let p = cfg.protocol()?;
    let s = &cfg.settle;
    Ok(vec![
        ("seed".into(), Value::U64(cfg.seed)),
        ("grain_count".into(), Value::U64(cfg.grains as u64)),
        ("d_min_m".into(), Value::F64(cfg.d_min_m)),
        ("d_max_m".into(), Value::F64(cfg.d_max_m)),
        (
            "size_distribution".into(),
            Value::Str("uniform in area fraction: number density ∝ 1/d²".into()),
        ),
        ("gap_m".into(), Value::F64(cfg.gap_m)),
        ("box_width_m".into(), Value::F64(cfg.width())),
        ("sides".into(), Value::Str(cfg.sides.name().into())),
        ("protocol".into(), Value::Str(p.name)),
        ("deposit_friction".into(), Value::F64(p.deposit_friction)),
        (
            "deposit_drag_per_s".into(),
            Value::F64(p.deposit_drag_per_s),
        ),
        ("working_friction".into(), Value::F64(cfg.contact.friction)),
        ("gravity_m_s2".into(), Value::F64(cfg.gravity_m_s2)),
        ("dt_safety".into(), Value::F64(cfg.stepping.dt_safety)),
        ("settle_max_speed_m_s".into(), Value::F64(s.max_speed_m_s)),
        (
            "settle_kinetic_per_weight".into(),
            Value::F64(s.kinetic_per_weight),
        ),
        (
            "settle_min_phase_time_s".into(),
            Value::F64(s.min_phase_time_s),
        ),
    ])
}
