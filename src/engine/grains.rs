//! Grain state as plain contiguous arrays (structure of arrays), indexed by grain id.

use super::{Material, Vec2};
use crate::error::{Error, Result};

/// All grains of a scene. Every array has one entry per grain.
#[derive(Clone, Debug, Default)]
pub struct Grains {
    /// Centre positions, m.
    pub pos: Vec<Vec2>,
    /// Velocities, m/s.
    pub vel: Vec<Vec2>,
    /// Angular velocities (counter-clockwise), rad/s.
    pub omega: Vec<f64>,
    /// Outer radius R_p, used for grain-grain and grain-wall contacts, m.
    pub radius: Vec<f64>,
    /// Inner radius R'_p, used for grain-root contacts, m.
    pub inner_radius: Vec<f64>,
    /// Masses, kg.
    pub mass: Vec<f64>,
    /// 1/m, 1/kg.
    pub inv_mass: Vec<f64>,
    /// 1/I, 1/(kg m²).
    pub inv_inertia: Vec<f64>,
    /// sqrt(m), kg^½ (contact damping uses sqrt(m_eff)).
    pub sqrt_mass: Vec<f64>,
    /// Velocities predicted at the force evaluation time t + dt, v + ½ dt F(t)/m (m/s): the
    /// contact dashpots and tangential springs read these rather than the half-step velocities,
    /// which lag by dt/2 and would make the restitution depend on dt at first order.
    pub vel_pred: Vec<Vec2>,
    /// Angular velocities predicted the same way, rad/s.
    pub omega_pred: Vec<f64>,
    /// Force accumulator, N.
    pub force: Vec<Vec2>,
    /// Torque accumulator, N m.
    pub torque: Vec<f64>,
}

impl Grains {
    /// Builds grains from positions, outer radii and velocities; inner radius R' = R − d_g/2.
    pub fn new(
        pos: Vec<Vec2>,
        radius: Vec<f64>,
        vel: Vec<Vec2>,
        omega: Vec<f64>,
        gap_m: f64,
        material: &Material,
    ) -> Result<Self> {
        let n = pos.len();
        if radius.len() != n || vel.len() != n || omega.len() != n {
            return Err(Error::Other(format!(
                "grain arrays differ in length: pos {}, radius {}, vel {}, omega {}",
                n,
                radius.len(),
                vel.len(),
                omega.len()
            )));
        }
        let inner = radius.iter().map(|r| r - 0.5 * gap_m).collect();
        Self::with_inner(pos, radius, inner, vel, omega, material)
    }

    /// Builds grains with explicit inner radii.
    pub fn with_inner(
        pos: Vec<Vec2>,
        radius: Vec<f64>,
        inner_radius: Vec<f64>,
        vel: Vec<Vec2>,
        omega: Vec<f64>,
        material: &Material,
    ) -> Result<Self> {
        let n = pos.len();
        for i in 0..n {
            let r = radius[i];
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::input(
                    format!("grain[{i}].radius"),
                    r,
                    "must be a finite number > 0 (m)",
                ));
            }
            let ri = inner_radius[i];
            if !(ri.is_finite() && ri > 0.0 && ri <= r) {
                return Err(Error::input(
                    format!("grain[{i}].inner_radius"),
                    ri,
                    format!("must be in (0, radius = {r}] m; lower the gap d_g"),
                ));
            }
            if !pos[i].iter().chain(vel[i].iter()).all(|v| v.is_finite()) || !omega[i].is_finite() {
                return Err(Error::input(
                    format!("grain[{i}]"),
                    "non-finite",
                    "position and velocity must be finite",
                ));
            }
        }
        let mass: Vec<f64> = radius.iter().map(|&r| material.mass(r)).collect();
        let inv_mass = mass.iter().map(|m| 1.0 / m).collect();
        let inv_inertia = radius.iter().map(|&r| 1.0 / material.inertia(r)).collect();
        let sqrt_mass = mass.iter().map(|m| m.sqrt()).collect();
        Ok(Grains {
            pos,
            vel_pred: vel.clone(),
            omega_pred: omega.clone(),
            vel,
            omega,
            radius,
            inner_radius,
            mass,
            inv_mass,
            inv_inertia,
            sqrt_mass,
            force: vec![[0.0; 2]; n],
            torque: vec![0.0; n],
        })
    }

    /// The grains in the order `order` (new grain k is old grain `order[k]`; a permutation).
    pub fn permuted(&self, order: &[usize]) -> Grains {
        fn pick<T: Copy>(v: &[T], order: &[usize]) -> Vec<T> {
            order.iter().map(|&i| v[i]).collect()
        }
        Grains {
            pos: pick(&self.pos, order),
            vel: pick(&self.vel, order),
            omega: pick(&self.omega, order),
            radius: pick(&self.radius, order),
            inner_radius: pick(&self.inner_radius, order),
            mass: pick(&self.mass, order),
            inv_mass: pick(&self.inv_mass, order),
            inv_inertia: pick(&self.inv_inertia, order),
            sqrt_mass: pick(&self.sqrt_mass, order),
            vel_pred: pick(&self.vel_pred, order),
            omega_pred: pick(&self.omega_pred, order),
            force: pick(&self.force, order),
            torque: pick(&self.torque, order),
        }
    }

    /// Bytes held by the arrays.
    pub fn bytes(&self) -> usize {
        let v2 = self.pos.capacity()
            + self.vel.capacity()
            + self.vel_pred.capacity()
            + self.force.capacity();
        let v1 = self.omega.capacity()
            + self.radius.capacity()
            + self.inner_radius.capacity()
            + self.mass.capacity()
            + self.inv_mass.capacity()
            + self.inv_inertia.capacity()
            + self.sqrt_mass.capacity()
            + self.omega_pred.capacity()
            + self.torque.capacity();
        16 * v2 + 8 * v1
    }

    /// Number of grains.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no grains.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Largest outer radius, m (0 if empty).
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }

    /// Smallest outer radius, m (inf if empty).
    pub fn min_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(f64::INFINITY, f64::min)
    }

    /// Mean diameter 2 Σr/N over the outer radii, m (NaN if empty).
    pub fn mean_diameter_m(&self) -> f64 {
        2.0 * self.radius.iter().sum::<f64>() / self.len() as f64
    }

    /// Smallest mass, kg (inf if empty).
    pub fn min_mass(&self) -> f64 {
        self.mass.iter().cloned().fold(f64::INFINITY, f64::min)
    }

    /// Translational plus rotational kinetic energy, J.
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            let [vx, vy] = self.vel[i];
            e += 0.5 * self.mass[i] * (vx * vx + vy * vy)
                + 0.5 * self.omega[i] * self.omega[i] / self.inv_inertia[i];
        }
        e
    }

    /// Largest speed, m/s.
    pub fn max_speed(&self) -> f64 {
        self.vel
            .iter()
            .map(|v| (v[0] * v[0] + v[1] * v[1]).sqrt())
            .fold(0.0, f64::max)
    }
}
