//! A soil from a LAMMPS data file, set up like the peer benchmark (../shared/bench/lammps-2d):
//! walls at x = xlo, x = xhi and y = ylo, gravity −9.81 m/s² along y, the given contact law.

use crate::engine::{ContactLaw, Grains, Material, Soil, Walls};
use crate::error::{Error, Result};
use crate::storage::lammps::LammpsData;

/// Builds the soil; all grains must share one density (it becomes the material density).
pub fn soil_from_lammps(
    data: &LammpsData,
    law: ContactLaw,
    mass_model: crate::engine::MassModel,
    gap_m: f64,
    skin_m: f64,
) -> Result<Soil> {
    if data.pos.is_empty() {
        return Err(Error::input(
            "atoms",
            0,
            "the data file must hold at least one atom",
        ));
    }
    let rho = data.density.iter().sum::<f64>() / data.density.len() as f64;
    if let Some(bad) = data
        .density
        .iter()
        .find(|d| ((*d - rho) / rho).abs() > 1e-9)
    {
        return Err(Error::input(
            "density",
            bad,
            format!("all atoms must share one density (mean {rho} kg/m³)"),
        ));
    }
    let material = Material {
        density_kg_m3: rho,
        mass_model,
    };
    material.validate()?;
    law.validate("contact")?;
    let grains = Grains::new(
        data.pos.clone(),
        data.radius.clone(),
        data.vel.clone(),
        data.omega.clone(),
        gap_m,
        &material,
    )?;
    let walls = Walls {
        left_x_m: Some(data.x_bounds[0]),
        right_x_m: Some(data.x_bounds[1]),
        bottom_y_m: Some(data.y_bounds[0]),
        top_y_m: None,
    };
    let mut soil = Soil::new(
        grains,
        material,
        law,
        Some(walls),
        Some([0.0, -9.81]),
        skin_m,
    );
    soil.prime();
    Ok(soil)
}
