//! Grain material: density and the 2D mass convention.

use crate::error::{Result, require_positive};
use serde::{Deserialize, Serialize};

/// How a 2D disk of radius r gets a mass and a moment of inertia.
///
/// - `Sphere`: m = ρ (4/3) π r³, I = (2/5) m r² (LAMMPS's 2D `atom_style sphere` convention).
/// - `Disk`: a cylinder of thickness `thickness_m`, m = ρ π r² t, I = (1/2) m r².
///
/// The choice rescales every mass, hence every contact time and the stable time step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum MassModel {
    Sphere,
    Disk { thickness_m: f64 },
}

/// Grain material properties.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Material {
    /// Solid density ρ, kg/m³.
    pub density_kg_m3: f64,
    /// Mass convention, see [`MassModel`].
    pub mass_model: MassModel,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            density_kg_m3: 2600.0,
            mass_model: MassModel::Sphere,
        }
    }
}

impl Material {
    /// Rejects non-physical values.
    pub fn validate(&self) -> Result<()> {
        require_positive("material.density_kg_m3", self.density_kg_m3)?;
        if let MassModel::Disk { thickness_m } = self.mass_model {
            require_positive("material.mass_model.thickness_m", thickness_m)?;
        }
        Ok(())
    }

    /// Mass of a grain of radius `r` (m), kg.
    pub fn mass(&self, r: f64) -> f64 {
        match self.mass_model {
            MassModel::Sphere => self.density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r,
            MassModel::Disk { thickness_m } => {
                self.density_kg_m3 * std::f64::consts::PI * r * r * thickness_m
            }
        }
    }

    /// I / (m r²): 2/5 for spheres, 1/2 for disks.
    pub fn inertia_factor(&self) -> f64 {
        match self.mass_model {
            MassModel::Sphere => 0.4,
            MassModel::Disk { .. } => 0.5,
        }
    }

    /// Moment of inertia about the disk axis, kg m².
    pub fn inertia(&self, r: f64) -> f64 {
        self.inertia_factor() * self.mass(r) * r * r
    }

    /// Name stored in files.
    pub fn mass_model_name(&self) -> &'static str {
        match self.mass_model {
            MassModel::Sphere => "sphere",
            MassModel::Disk { .. } => "disk",
        }
    }
}
