//! Packing files: a settled soil plus how it was made and what was measured on it.

use super::h5util::attr_str;
use super::soil_file::{Attrs, write_attrs, write_header, write_soil};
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

/// Records a penetration result in the packing's `/results/penetration/beta_<β>` group. The
/// packing is amended crash-safe (a copy is edited, then renamed over it).
pub fn record_resistance(packing: &Path, beta: f64, results: &Attrs) -> Result<()> {
    super::atomic::amend_hdf5(packing, |f| {
        let r = match f.group("results") {
            Ok(g) => g,
            Err(_) => f.create_group("results")?,
        };
        let pen = match r.group("penetration") {
            Ok(g) => g,
            Err(_) => r.create_group("penetration")?,
        };
        let name = format!("beta_{beta}");
        if pen.link_exists(&name) {
            pen.unlink(&name)?;
        }
        let g = pen.create_group(&name)?;
        write_attrs(&g, results)
    })
}
