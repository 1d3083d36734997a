//! The velocity-Verlet grain updates of [`super::world::Soil`] over a range of grains, so that
//! a split step runs each share's grains on the thread that computes their contacts
//! ([`super::split`]): the grains' state then stays in that core's cache from one step to the
//! next instead of moving between cores twice a step. Every grain's update is independent of
//! the others', so any partition gives the same bits.

use super::periodic::{PeriodicX, displacement};
use super::{Grains, Vec2, cut, cut_mut, larger};

/// A range of the grains as the kick-drift and kick update them (all grains, or one share).
pub struct Motion<'a> {
    pub pos: &'a mut [Vec2],
    pub vel: &'a mut [Vec2],
    pub vel_pred: &'a mut [Vec2],
    pub force: &'a mut [Vec2],
    pub omega: &'a mut [f64],
    pub omega_pred: &'a mut [f64],
    pub torque: &'a mut [f64],
    pub mass: &'a [f64],
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
    /// Positions at the last list build, m (empty before the first).
    pub refs: &'a [Vec2],
}

/// What the kick-drift needs beyond the grains: step, s; gravity, m/s², and drag rate, 1/s;
/// the period along x, if any.
#[derive(Clone, Copy)]
pub struct Drive {
    pub dt: f64,
    pub gravity: Option<Vec2>,
    pub drag_per_s: f64,
    pub period: Option<PeriodicX>,
}

impl<'a> Motion<'a> {
    /// Every grain of `g`.
    pub fn whole(g: &'a mut Grains, refs: &'a [Vec2]) -> Self {
        Motion {
            pos: &mut g.pos,
            vel: &mut g.vel,
            vel_pred: &mut g.vel_pred,
            force: &mut g.force,
            omega: &mut g.omega,
            omega_pred: &mut g.omega_pred,
            torque: &mut g.torque,
            mass: &g.mass,
            inv_mass: &g.inv_mass,
            inv_inertia: &g.inv_inertia,
            refs,
        }
    }

    /// The ranges `bounds[s]..bounds[s + 1]` (increasing, from 0 to the grain count).
    pub fn cut(self, bounds: &[usize]) -> Vec<Motion<'a>> {
        let mut pos = cut_mut(self.pos, bounds);
        let mut vel = cut_mut(self.vel, bounds);
        let mut vel_pred = cut_mut(self.vel_pred, bounds);
        let mut force = cut_mut(self.force, bounds);
        let mut omega = cut_mut(self.omega, bounds);
        let mut omega_pred = cut_mut(self.omega_pred, bounds);
        let mut torque = cut_mut(self.torque, bounds);
        let mut mass = cut(self.mass, bounds);
        let mut inv_mass = cut(self.inv_mass, bounds);
        let mut inv_inertia = cut(self.inv_inertia, bounds);
        // Before the first list build there are no reference positions to cut.
        let mut refs = (!self.refs.is_empty()).then(|| cut(self.refs, bounds));
        (1..bounds.len())
            .filter_map(|_| {
                Some(Motion {
                    pos: pos.next()?,
                    vel: vel.next()?,
                    vel_pred: vel_pred.next()?,
                    force: force.next()?,
                    omega: omega.next()?,
                    omega_pred: omega_pred.next()?,
                    torque: torque.next()?,
                    mass: mass.next()?,
                    inv_mass: inv_mass.next()?,
                    inv_inertia: inv_inertia.next()?,
                    refs: match refs.as_mut() {
                        Some(r) => r.next()?,
                        None => &[],
                    },
                })
            })
            .collect()
    }

    /// The kick-drift of these grains without sleeping (see `Soil::kick_drift`); with `CLOSE`,
    /// the previous step's closing kick first. Returns the largest squared displacement from
    /// `refs`, m², or None before the first list build.
    pub fn kick_drift<const CLOSE: bool>(self, d: Drive) -> Option<f64> {
        let h = 0.5 * d.dt;
        let check = !self.refs.is_empty();
        let angular = (self.omega.iter_mut().zip(self.omega_pred.iter_mut()))
            .zip(self.torque.iter_mut().zip(self.inv_inertia));
        for ((w, wp), (t, &ii)) in angular {
            if CLOSE {
                *w += h * *t * ii;
            }
            *w += h * *t * ii;
            *wp = *w + h * *t * ii;
            *t = 0.0;
        }
        let linear = Linear {
            pos: self.pos,
            vel: self.vel,
            vel_pred: self.vel_pred,
            force: self.force,
            mass: self.mass,
            inv_mass: self.inv_mass,
        };
        if check {
            Some(linear.kick_drift::<true, CLOSE>(self.refs, d))
        } else {
            linear.kick_drift::<false, CLOSE>(&[], d);
            None
        }
    }

    /// The closing kick of these grains without sleeping (see `Soil::kick`): loops with no
    /// per-grain test, which the compiler vectorizes.
    pub fn kick(self, dt: f64) {
        let h = 0.5 * dt;
        let kick =
            |v: &mut Vec2, f: &Vec2, im: f64| *v = [v[0] + h * f[0] * im, v[1] + h * f[1] * im];
        let linear = self.vel.iter_mut().zip(&*self.force).zip(self.inv_mass);
        linear.for_each(|((v, f), &im)| kick(v, f, im));
        let spins = self
            .omega
            .iter_mut()
            .zip(&*self.torque)
            .zip(self.inv_inertia);
        spins.for_each(|((w, t), &ii)| *w += h * t * ii);
    }
}

/// The translational state the kick-drift's linear loop reads and writes.
struct Linear<'a> {
    pos: &'a mut [Vec2],
    vel: &'a mut [Vec2],
    vel_pred: &'a mut [Vec2],
    force: &'a mut [Vec2],
    mass: &'a [f64],
    inv_mass: &'a [f64],
}

impl Linear<'_> {
    /// The translation part of the kick-drift; with `CHECK`, returns the largest squared
    /// displacement from `refs` (m², NaNs skipped), else 0; with `CLOSE`, the closing kick of
    /// the previous step first. Resets the forces to the body forces.
    #[inline(always)]
    fn kick_drift<const CHECK: bool, const CLOSE: bool>(self, refs: &[Vec2], d: Drive) -> f64 {
        let (dt, h) = (d.dt, 0.5 * d.dt);
        let n = self.pos.len();
        let (pos, vel, vel_pred) = (
            &mut self.pos[..n],
            &mut self.vel[..n],
            &mut self.vel_pred[..n],
        );
        let (force, inv_mass, mass) = (&mut self.force[..n], &self.inv_mass[..n], &self.mass[..n]);
        let refs = if CHECK { &refs[..n] } else { &[][..] };
        let mut worst_d2: f64 = 0.0;
        for i in 0..n {
            // Whole-vector loads and stores: written per component, the compiler stored each
            // half on its own and the next grain's 16-byte load stalled on them (store-forward).
            let (x, v, f, im) = (pos[i], vel[i], force[i], inv_mass[i]);
            let dv = [h * f[0] * im, h * f[1] * im];
            let v = if CLOSE {
                [v[0] + dv[0], v[1] + dv[1]]
            } else {
                v
            };
            let v1 = [v[0] + dv[0], v[1] + dv[1]];
            vel[i] = v1;
            let x1 = [x[0] + dt * v1[0], x[1] + dt * v1[1]];
            let x1 = [d.period.map_or(x1[0], |p| p.wrap(x1[0])), x1[1]];
            pos[i] = x1;
            if CHECK {
                let [dx, dy] = displacement(d.period, refs[i], x1);
                // A NaN position is skipped here and fails the soil's checks anyway.
                worst_d2 = larger(worst_d2, dx * dx + dy * dy);
            }
            let vp1 = [v1[0] + dv[0], v1[1] + dv[1]];
            vel_pred[i] = vp1;
            force[i] = body_force(d.gravity, d.drag_per_s, mass[i], vp1);
        }
        worst_d2
    }
}

/// The force on a grain of mass `m` (kg) before contacts, N: gravity m g, and with a drag rate
/// γ > 0 (a deposition fluid, 1/s) the viscous drag −m γ v_pred, so grains rain down at g/γ at
/// most.
#[inline(always)]
pub fn body_force(gravity: Option<Vec2>, drag_per_s: f64, m: f64, vel_pred: Vec2) -> Vec2 {
    let mut f = gravity.map_or([0.0; 2], |[gx, gy]| [m * gx, m * gy]);
    if drag_per_s > 0.0 {
        let c = m * drag_per_s;
        f[0] -= c * vel_pred[0];
        f[1] -= c * vel_pred[1];
    }
    f
}
