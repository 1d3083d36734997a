//! The penetrometer: a rigid rod of the root's radius with the same rounded (capsule) tip,
//! pushed straight down at constant speed. It is kinematic (infinite mass): its axial force is
//! the soil's penetration resistance. It has no growth, joints or bending.

use super::capsule_contacts::{CapsuleContacts, Segment};
use crate::engine::contact_law::LawCoefficients;
use crate::engine::neighbors::ListView;
use crate::engine::{Grains, PeriodicX, Vec2};

/// The rod's state.
#[derive(Clone, Debug)]
pub struct Rod {
    /// Tip position (centre of the tip cap), m.
    pub tip: Vec2,
    /// Axis length above the tip, m (long enough to stay above the surface).
    pub length_m: f64,
    /// Pushing speed, m/s (downwards).
    pub speed_m_s: f64,
    pub contacts: CapsuleContacts,
    law: LawCoefficients,
    /// Force of the grains on the rod at the last evaluation, N.
    pub force: Vec2,
    pub last_max_overlap: f64,
}

impl Rod {
    /// A rod with its tip at `tip`; `period` is the soil's (periodic sides) or None.
    pub fn new(
        tip: Vec2,
        length_m: f64,
        radius_m: f64,
        speed_m_s: f64,
        law: LawCoefficients,
        skin_m: f64,
        period: Option<PeriodicX>,
    ) -> Self {
        Rod {
            tip,
            length_m,
            speed_m_s,
            contacts: CapsuleContacts::new(radius_m, skin_m, period),
            law,
            force: [0.0; 2],
            last_max_overlap: 0.0,
        }
    }

    fn segment(&self) -> Segment {
        Segment {
            base: [self.tip[0], self.tip[1] + self.length_m],
            dir: [0.0, -1.0],
            length: self.length_m,
            center: [self.tip[0], self.tip[1] + 0.5 * self.length_m],
            vel: [0.0, -self.speed_m_s],
            omega: 0.0,
            growth_rate: 0.0,
            sqrt_mass: f64::INFINITY,
        }
    }

    /// Builds the contact candidates for the current position (before restoring histories).
    pub fn prepare_contacts(&mut self, grains: &Grains) {
        let segs = [self.segment()];
        self.contacts.update(&segs, grains, None);
    }

    /// Moves the rod by one step.
    pub fn drift(&mut self, dt: f64) {
        self.tip[1] -= self.speed_m_s * dt;
    }

    /// Contact forces on the grains; the rod's own force is kept in `force`. `soil_list`: as
    /// for [`super::chain::Root::compute_forces`].
    pub fn compute_forces(&mut self, grains: &mut Grains, dt: f64, soil_list: Option<ListView>) {
        let segs = [self.segment()];
        let sums = self
            .contacts
            .compute(&segs, grains, &self.law, dt, soil_list);
        self.force = sums.force[0];
        self.last_max_overlap = sums.max_overlap;
    }

    /// Axial resistance: the upward force of the grains on the rod, N.
    pub fn axial_force(&self) -> f64 {
        self.force[1]
    }
}
