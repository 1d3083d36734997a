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
