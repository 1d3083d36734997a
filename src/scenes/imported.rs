//! A soil from a LAMMPS data file, set up like the peer benchmark (../shared/bench/lammps-2d):
//! walls at x = xlo, x = xhi and y = ylo, gravity −9.81 m/s² along y, the given contact law.

use crate::engine::monitor::Bounds;
use crate::engine::{ContactLaw, Grains, Material, Soil, Walls};
use crate::error::{Error, Result};
use crate::storage::lammps::LammpsData;

/// Refuses atoms that overlap each other or a wall by more than the stability monitor allows
/// (`max_overlap_fraction` of the pair's smaller radius): coincident or duplicated atoms, named
/// by their LAMMPS ids, instead of a time-step message at the first check.
fn check_overlaps(data: &LammpsData, walls: &Walls, bounds: &Bounds) -> Result<()> {
    use super::overlaps::{outside_walls, worst_relative_overlap};
    let fraction = bounds.max_overlap_fraction;
    let id = |k: usize| data.ids.get(k).copied().unwrap_or(k as u64 + 1);
    let allowed = format!(
        "what the contact model allows (monitor.max_overlap_fraction = {fraction} of the smaller radius)"
    );
    if let Some(o) = worst_relative_overlap(&data.pos, &data.radius, None, fraction) {
        return Err(Error::input(
            format!("atoms {} and {}", id(o.first), id(o.second)),
            format!("overlap {:.3e} m", o.overlap_m),
            format!("more than {allowed}: coincident or duplicated atoms"),
        ));
    }
    if let Some((k, wall)) = outside_walls(&data.pos, &data.radius, walls, fraction) {
        return Err(Error::input(
            format!("atom {}", id(k)),
            format!("({:e}, {:e}) m", data.pos[k][0], data.pos[k][1]),
            format!("overlaps the {wall} wall of the box (xlo, xhi, ylo) by more than {allowed}"),
        ));
    }
    Ok(())
}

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
    check_overlaps(data, &walls, &Bounds::default())?;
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
