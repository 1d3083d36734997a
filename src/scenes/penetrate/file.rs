//! Penetration files: the soil's final state plus the rod and its force record. A
//! penetration file holds everything the test reads, so it doubles as the run's checkpoint.
//! Layout in data_schema.md.

use super::{PenetrateConfig, Penetration, PenetrationRecord};
use crate::error::{Error, Result};
use crate::storage::h5util::*;
use crate::storage::soil_file::{Attrs, read_soil, write_attrs, write_header, write_soil};
use hdf5::File;
use std::path::Path;

/// Writes a penetration test atomically.
pub fn write_penetration(path: &Path, p: &Penetration, run: &Attrs, results: &Attrs) -> Result<()> {
    crate::storage::atomic::write_hdf5_atomically(path, |f| {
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
        let config: PenetrateConfig =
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
            soil.period(),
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
