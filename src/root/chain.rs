//! The root: a chain of rigid capsule elements (the paper's "spherolines") joined by normal and
//! angular springs, growing at its tip.
//!
//! - Element k has centre c_k, orientation φ_k (axis u_k = (cos φ_k, sin φ_k), pointing from its
//!   base towards the tip), length ℓ_k, velocity, angular velocity. Element 0 is fixed (clamped),
//!   pointing down. Mass m = λ ρ_r π R_r² ℓ_r and inertia I = λ m (ℓ_r²/12 + R_r²/4) are those of a
//!   full element (so the dynamics does not change as an element grows); λ is the inertia scaling.
//!   The root feels no gravity (its weight is negligible against the contact forces and must not
//!   be scaled with λ).
//! - Joint k links the end of element k to the base of element k+1: a normal spring
//!   F = −k_j g − c_j ġ on the gap g between the two points (ends kept together), and an angular
//!   spring M = K_k (α − α0) + c_b (ω_{k+1} − ω_k) with α = π + φ_{k+1} − φ_k, so α0 = π is straight.
//!   Angles are not wrapped: all α are allowed. Damping c = 2ζ sqrt(k m_eff) with m_eff = m/2
//!   (normal) and I/2 (bending), ζ the configured ratios.
//! - Growth: the tip element elongates at v_g with its base fixed (its centre moves at v_g/2 along
//!   u). When it reaches ℓ_r it stops: the joint to its parent becomes f_s K_b with α0 set to its
//!   current angle, and a new element starts at its end, along it, with K_b and α0 = π.

use super::capsule_contacts::{CapsuleContacts, ContactSums, Segment};
use super::params::{InertiaScaling, JointContacts, RootConfig};
use crate::engine::contact_law::LawCoefficients;
use crate::engine::neighbors::ListView;
use crate::engine::timestep::Mode;
use crate::engine::{ContactLaw, Grains, PeriodicX, Vec2, Walls};
use crate::error::{Error, Result};
use std::f64::consts::PI;

/// The root's state. Arrays are per element; joint arrays have one entry fewer.
#[derive(Clone, Debug)]
pub struct Root {
    pub cfg: RootConfig,
    law_cfg: ContactLaw,
    law: LawCoefficients,
    /// Inertia scaling λ actually used.
    pub inertia_scale: f64,
    /// Element mass (scaled), kg.
    pub mass: f64,
    /// Element moment of inertia (scaled), kg m².
    pub inertia: f64,
    pub center: Vec<Vec2>,
    pub angle: Vec<f64>,
    pub length: Vec<f64>,
    pub vel: Vec<Vec2>,
    pub omega: Vec<f64>,
    pub force: Vec<Vec2>,
    pub torque: Vec<f64>,
    /// Bending stiffness of joint k (between elements k and k+1), N m/rad.
    pub joint_kb: Vec<f64>,
    /// Rest angle α0 of joint k, rad (π = straight).
    pub joint_alpha0: Vec<f64>,
    /// Grain contacts with their histories.
    pub contacts: CapsuleContacts,
    /// Tangential history of each element on each wall (left, right, bottom, top).
    pub wall_shear: Vec<[f64; 4]>,
    /// Contact force on each element from the last evaluation (grains + walls), N.
    pub contact_force: Vec<Vec2>,
    /// Largest grain-root overlap of the last evaluation, m.
    pub last_max_overlap: f64,
    /// Largest joint gap of the last evaluation, m.
    pub last_max_joint_gap: f64,
    /// Grain-root pairs touching at the last evaluation.
    pub last_touching: usize,
    /// An external force applied at the tip point, N (zero unless a test or scene sets it).
    pub tip_load: Vec2,
    /// Scratch: velocities predicted at the force evaluation time (derived, not state).
    vel_pred: Vec<Vec2>,
    omega_pred: Vec<f64>,
    /// Energy dissipated in the last force evaluation by grain and wall contacts and by the
    /// joints' dashpots, J.
    pub last_dissipated_j: f64,
    /// Elastic energy in the root's grain and wall contacts at the last evaluation, J.
    pub last_contact_elastic_j: f64,
    /// Power of the kinematic growth on what the tip element touches (grains, walls), W.
    pub last_growth_power_w: f64,
    /// Net energy put in by the last step's discrete growth events, J: the kinetic energy a new
    /// element is born with, minus the bending energy ½ K_b (α − α0)² a maturing joint gives up
    /// when its rest angle is reset to its current angle.
    pub last_event_energy_j: f64,
}

fn dir(phi: f64) -> Vec2 {
    [phi.cos(), phi.sin()]
}

impl Root {
    /// A root whose fixed first element ends at `start` (pointing down) and whose first growing
    /// element starts there with zero length. `soil_dt_crit_s` and `grain_mass_min_kg` set the
    /// automatic inertia scaling; `period` is the soil's (periodic sides: the root itself is
    /// never wrapped) or None.
    pub fn new(
        cfg: RootConfig,
        soil_law: &ContactLaw,
        start: Vec2,
        skin_m: f64,
        soil_dt_crit_s: f64,
        grain_mass_min_kg: f64,
        period: Option<PeriodicX>,
    ) -> Self {
        let law_cfg = cfg.contact_law(soil_law);
        let down = -PI / 2.0;
        let l = cfg.element_length_m;
        let mut root = Root {
            law: law_cfg.coefficients(),
            law_cfg,
            inertia_scale: 1.0,
            mass: cfg.element_mass(),
            inertia: cfg.element_inertia(),
            center: vec![[start[0], start[1] + 0.5 * l], start],
            angle: vec![down, down],
            length: vec![l, 0.0],
            vel: vec![[0.0; 2]; 2],
            omega: vec![0.0; 2],
            force: vec![[0.0; 2]; 2],
            torque: vec![0.0; 2],
            joint_kb: vec![cfg.kb_n_m],
            joint_alpha0: vec![PI],
            contacts: CapsuleContacts::new(cfg.radius_m, skin_m, period)
                .as_chain(cfg.joint_contacts != JointContacts::EachElement)
                .carrying_history(cfg.joint_contacts == JointContacts::UnionSliding),
            wall_shear: vec![[0.0; 4]; 2],
            contact_force: vec![[0.0; 2]; 2],
            last_max_overlap: 0.0,
            last_max_joint_gap: 0.0,
            last_touching: 0,
            tip_load: [0.0; 2],
            vel_pred: vec![[0.0; 2]; 2],
            omega_pred: vec![0.0; 2],
            last_dissipated_j: 0.0,
            last_contact_elastic_j: 0.0,
            last_growth_power_w: 0.0,
            last_event_energy_j: 0.0,
            cfg,
        };
        let lambda = match root.cfg.inertia_scaling {
            InertiaScaling::Factor(f) => f,
            scaling => scaling.resolve(root.auto_scale(soil_dt_crit_s, grain_mass_min_kg)),
        };
        root.set_inertia_scale(lambda);
        root
    }

    /// Sets λ: mass and inertia become λ times the element's own.
    pub fn set_inertia_scale(&mut self, lambda: f64) {
        self.inertia_scale = lambda;
        self.mass = lambda * self.cfg.element_mass();
        self.inertia = lambda * self.cfg.element_inertia();
    }

    /// The smallest λ ≥ 1 for which no internal root mode (joint springs) is faster than the
    /// soil's stiffest mode. The grain-root contact mode enters the same formula, but its
    /// effective mass saturates at the grain's as λ grows, so it may stay faster: the step is
    /// then set by it (at k_n = 2e5 N/m, 13 % below the soil's in the stability lattice).
    fn auto_scale(&self, soil_dt_crit_s: f64, grain_mass_min_kg: f64) -> f64 {
        let unscaled = Self::modes_for(
            &self.cfg,
            self.law_cfg.kn_n_per_m,
            self.cfg.element_mass(),
            self.cfg.element_inertia(),
            grain_mass_min_kg,
        );
        let mut lambda: f64 = 1.0;
        for m in &unscaled {
            // Internal modes scale as dt ∝ sqrt(λ); the contact mode more weakly (see above).
            lambda = lambda.max((soil_dt_crit_s / m.dt_crit_s).powi(2));
        }
        lambda
    }

    fn modes_for(cfg: &RootConfig, kn: f64, m: f64, i: f64, grain_mass_min_kg: f64) -> Vec<Mode> {
        let l = cfg.element_length_m;
        let r = cfg.radius_m;
        let half = 0.5 * l;
        // Joint gap: two elements, each with translation and rotation about its centre at lever ℓ/2.
        let m_joint = 1.0 / (2.0 * (1.0 / m + half * half / i));
        let kb_max = cfg.kb_n_m * cfg.stiffening_factor;
        let arm = half + r;
        let m_contact = 1.0 / (1.0 / grain_mass_min_kg + 1.0 / m + arm * arm / i);
        vec![
            Mode::new(
                format!(
                    "root joint normal spring k_j = {:.3e} N/m on m_eff = {m_joint:.3e} kg",
                    cfg.joint_stiffness_n_per_m
                ),
                cfg.joint_stiffness_n_per_m,
                m_joint,
                cfg.joint_damping_ratio,
            ),
            Mode::new(
                format!(
                    "root bending spring f_s K_b = {kb_max:.3e} N m/rad (mature joints) on I/4 = {:.3e} kg m²",
                    i / 4.0
                ),
                kb_max,
                i / 4.0,
                cfg.bending_damping_ratio,
            ),
            Mode::new(
                format!(
                    "root bending spring K_b = {:.3e} N m/rad (growing joint) on I/4 = {:.3e} kg m²",
                    cfg.kb_n_m,
                    i / 4.0
                ),
                cfg.kb_n_m,
                i / 4.0,
                cfg.bending_damping_ratio,
            ),
            Mode::new(
                format!("grain-root contact k_n = {kn:.3e} N/m on m_eff = {m_contact:.3e} kg"),
                kn,
                m_contact,
                0.0,
            ),
        ]
    }

    /// The root's modes at the current inertia scaling.
    pub fn modes(&self, grain_mass_min_kg: f64) -> Vec<Mode> {
        Self::modes_for(
            &self.cfg,
            self.law_cfg.kn_n_per_m,
            self.mass,
            self.inertia,
            grain_mass_min_kg,
        )
    }

    /// Number of elements, the fixed one included.
    pub fn len(&self) -> usize {
        self.center.len()
    }

    /// Always false: a root has at least its fixed element.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Axis direction of element k.
    pub fn axis(&self, k: usize) -> Vec2 {
        dir(self.angle[k])
    }

    /// Base point of element k, m.
    pub fn base(&self, k: usize) -> Vec2 {
        let u = self.axis(k);
        let h = 0.5 * self.length[k];
        [self.center[k][0] - h * u[0], self.center[k][1] - h * u[1]]
    }

    /// End point of element k, m.
    pub fn end(&self, k: usize) -> Vec2 {
        let u = self.axis(k);
        let h = 0.5 * self.length[k];
        [self.center[k][0] + h * u[0], self.center[k][1] + h * u[1]]
    }

    /// Tip position (end of the growing element), m.
    pub fn tip(&self) -> Vec2 {
        self.end(self.len() - 1)
    }

    /// Grown length: all elements but the fixed one, m.
    pub fn grown_length(&self) -> f64 {
        self.length[1..].iter().sum()
    }

    /// Centre line from the fixed element's base to the tip: base of each element, then the tip.
    pub fn centre_line(&self) -> Vec<Vec2> {
        let mut line: Vec<Vec2> = (0..self.len()).map(|k| self.base(k)).collect();
        line.push(self.tip());
        line
    }

    /// α of joint k, rad.
    pub fn joint_alpha(&self, k: usize) -> f64 {
        PI + self.angle[k + 1] - self.angle[k]
    }

    /// Capsule segments for the contact routine (the fixed element has infinite mass), with the
    /// velocities predicted at the last force evaluation (the current ones for an element born
    /// since).
    pub fn segments(&self) -> Vec<Segment> {
        let tip = self.len() - 1;
        (0..self.len())
            .map(|k| Segment {
                base: self.base(k),
                dir: self.axis(k),
                length: self.length[k],
                center: self.center[k],
                vel: self.vel_pred.get(k).copied().unwrap_or(self.vel[k]),
                omega: self.omega_pred.get(k).copied().unwrap_or(self.omega[k]),
                growth_rate: if k == tip {
                    self.cfg.growth_rate_m_s
                } else {
                    0.0
                },
                sqrt_mass: if k == 0 {
                    f64::INFINITY
                } else {
                    self.mass.sqrt()
                },
            })
            .collect()
    }

    /// Half kick, drift, then growth (and element creation when the tip is full).
    pub fn kick_drift(&mut self, dt: f64) {
        let h = 0.5 * dt;
        for k in 1..self.len() {
            self.vel[k][0] += h * self.force[k][0] / self.mass;
            self.vel[k][1] += h * self.force[k][1] / self.mass;
            self.omega[k] += h * self.torque[k] / self.inertia;
            self.center[k][0] += dt * self.vel[k][0];
            self.center[k][1] += dt * self.vel[k][1];
            self.angle[k] += dt * self.omega[k];
        }
        self.grow(dt);
    }

    /// Second half kick.
    pub fn kick(&mut self, dt: f64) {
        let h = 0.5 * dt;
        for k in 1..self.len() {
            self.vel[k][0] += h * self.force[k][0] / self.mass;
            self.vel[k][1] += h * self.force[k][1] / self.mass;
            self.omega[k] += h * self.torque[k] / self.inertia;
        }
    }

    fn grow(&mut self, dt: f64) {
        self.last_event_energy_j = 0.0;
        let t = self.len() - 1;
        let u = self.axis(t);
        let dl = self.cfg.growth_rate_m_s * dt;
        self.length[t] += dl;
        self.center[t][0] += 0.5 * dl * u[0];
        self.center[t][1] += 0.5 * dl * u[1];
        let full = self.cfg.element_length_m;
        if self.length[t] >= full {
            let excess = self.length[t] - full;
            self.length[t] = full;
            self.center[t][0] -= 0.5 * excess * u[0];
            self.center[t][1] -= 0.5 * excess * u[1];
            // Maturation: the joint to the parent stiffens and memorises its angle (its bending
            // energy is given up).
            let da = self.joint_alpha(t - 1) - self.joint_alpha0[t - 1];
            self.last_event_energy_j -= 0.5 * self.joint_kb[t - 1] * da * da;
            self.joint_kb[t - 1] = self.cfg.stiffening_factor * self.cfg.kb_n_m;
            self.joint_alpha0[t - 1] = self.joint_alpha(t - 1);
            // A new element starts at the end, along the old tip, moving with the material there.
            let end = self.end(t);
            let arm = [end[0] - self.center[t][0], end[1] - self.center[t][1]];
            let w = self.omega[t];
            let v = [self.vel[t][0] - w * arm[1], self.vel[t][1] + w * arm[0]];
            self.last_event_energy_j +=
                0.5 * self.mass * (v[0] * v[0] + v[1] * v[1]) + 0.5 * self.inertia * w * w;
            self.center
                .push([end[0] + 0.5 * excess * u[0], end[1] + 0.5 * excess * u[1]]);
            self.angle.push(self.angle[t]);
            self.length.push(excess);
            self.vel.push(v);
            self.omega.push(w);
            self.force.push([0.0; 2]);
            self.torque.push(0.0);
            self.joint_kb.push(self.cfg.kb_n_m);
            self.joint_alpha0.push(PI);
            self.wall_shear.push([0.0; 4]);
            self.contact_force.push([0.0; 2]);
        }
    }

    /// Joint forces, grain contacts (added to `grains`) and wall contacts. `dt` advances the
    /// contact histories (0 to evaluate without advancing). `soil_list`: the soil's neighbour
    /// list after this step's check, which the contact list follows instead of checking every
    /// grain itself ([`super::capsule_contacts`]).
    pub fn compute_forces(
        &mut self,
        grains: &mut Grains,
        walls: Option<&Walls>,
        dt: f64,
        soil_list: Option<ListView>,
    ) {
        let n = self.len();
        // Velocities predicted at t + dt, v + ½ dt F(t)/m, for the dashpots and tangential
        // springs (as for the grains; see `Grains::vel_pred`). The fixed element stays at rest.
        let h = 0.5 * dt;
        self.vel_pred.clear();
        self.omega_pred.clear();
        for k in 0..n {
            let (v, w) = if k == 0 {
                ([0.0; 2], 0.0)
            } else {
                (
                    [
                        self.vel[k][0] + h * self.force[k][0] / self.mass,
                        self.vel[k][1] + h * self.force[k][1] / self.mass,
                    ],
                    self.omega[k] + h * self.torque[k] / self.inertia,
                )
            };
            self.vel_pred.push(v);
            self.omega_pred.push(w);
        }
        self.force.iter_mut().for_each(|f| *f = [0.0; 2]);
        self.torque.iter_mut().for_each(|t| *t = 0.0);
        self.joint_forces(dt);
        let segs = self.segments();
        let ContactSums {
            force,
            torque,
            max_overlap,
            touching,
            dissipated_j,
            elastic_j,
            growth_power_w,
        } = self
            .contacts
            .compute(&segs, grains, &self.law, dt, soil_list);
        self.last_dissipated_j += dissipated_j;
        self.last_contact_elastic_j = elastic_j;
        self.last_growth_power_w = growth_power_w;
        self.contact_force.clone_from(&force);
        self.last_max_overlap = max_overlap;
        self.last_touching = touching;
        for k in 0..n {
            self.force[k][0] += force[k][0];
            self.force[k][1] += force[k][1];
            self.torque[k] += torque[k];
        }
        if let Some(w) = walls {
            self.wall_forces(&segs, w, dt);
        }
        if self.tip_load != [0.0; 2] {
            let t = n - 1;
            let tip = self.tip();
            let arm = [tip[0] - self.center[t][0], tip[1] - self.center[t][1]];
            self.force[t][0] += self.tip_load[0];
            self.force[t][1] += self.tip_load[1];
            self.torque[t] += arm[0] * self.tip_load[1] - arm[1] * self.tip_load[0];
        }
    }

    /// Joint springs and dashpots; sets `last_dissipated_j` to the dashpots' c |Δv|² dt.
    fn joint_forces(&mut self, dt: f64) {
        let kj = self.cfg.joint_stiffness_n_per_m;
        let cj = 2.0 * self.cfg.joint_damping_ratio * (kj * 0.5 * self.mass).sqrt();
        let mut max_gap: f64 = 0.0;
        let mut dissipated = 0.0;
        for k in 0..self.len() - 1 {
            let (a, b) = (k, k + 1);
            let ua = self.axis(a);
            let ub = self.axis(b);
            let ra = [0.5 * self.length[a] * ua[0], 0.5 * self.length[a] * ua[1]];
            let rb = [-0.5 * self.length[b] * ub[0], -0.5 * self.length[b] * ub[1]];
            let pa = [self.center[a][0] + ra[0], self.center[a][1] + ra[1]];
            let pb = [self.center[b][0] + rb[0], self.center[b][1] + rb[1]];
            let (vpa, wa) = (self.vel_pred[a], self.omega_pred[a]);
            let (vpb, wb) = (self.vel_pred[b], self.omega_pred[b]);
            let va = [vpa[0] - wa * ra[1], vpa[1] + wa * ra[0]];
            let vb = [vpb[0] - wb * rb[1], vpb[1] + wb * rb[0]];
            let gap = [pb[0] - pa[0], pb[1] - pa[1]];
            max_gap = max_gap.max((gap[0] * gap[0] + gap[1] * gap[1]).sqrt());
            let dv = [vb[0] - va[0], vb[1] - va[1]];
            let fb = [-kj * gap[0] - cj * dv[0], -kj * gap[1] - cj * dv[1]];
            self.force[b][0] += fb[0];
            self.force[b][1] += fb[1];
            self.force[a][0] -= fb[0];
            self.force[a][1] -= fb[1];
            self.torque[b] += rb[0] * fb[1] - rb[1] * fb[0];
            self.torque[a] -= ra[0] * fb[1] - ra[1] * fb[0];
            let kb = self.joint_kb[k];
            let cb = 2.0 * self.cfg.bending_damping_ratio * (kb * 0.5 * self.inertia).sqrt();
            let dw = wb - wa;
            let m = kb * (self.joint_alpha(k) - self.joint_alpha0[k]) + cb * dw;
            self.torque[b] -= m;
            self.torque[a] += m;
            dissipated += dt * (cj * (dv[0] * dv[0] + dv[1] * dv[1]) + cb * dw * dw);
        }
        self.last_max_joint_gap = max_gap;
        self.last_dissipated_j = dissipated;
    }

    /// Capsule-wall contacts: each element's end closest to a wall touches it like a disk of
    /// radius R_r, with the grain-root law.
    fn wall_forces(&mut self, segs: &[Segment], walls: &Walls, dt: f64) {
        const NORMALS: [[f64; 2]; 4] = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]];
        let r = self.cfg.radius_m;
        for (w, plane) in walls.planes().iter().enumerate() {
            let Some(plane) = *plane else { continue };
            let n = NORMALS[w];
            let t = [-n[1], n[0]];
            for (k, seg) in segs.iter().enumerate() {
                let ends = [
                    seg.base,
                    [
                        seg.base[0] + seg.length * seg.dir[0],
                        seg.base[1] + seg.length * seg.dir[1],
                    ],
                ];
                let gap = |p: Vec2| (p[0] - plane) * n[0] + (p[1] - plane) * n[1];
                let (p, s) = if gap(ends[0]) <= gap(ends[1]) {
                    (ends[0], 0.0)
                } else {
                    (ends[1], seg.length)
                };
                let overlap = r - gap(p);
                let h = &mut self.wall_shear[k][w];
                if overlap <= 0.0 || k == 0 {
                    self.last_dissipated_j += 0.5 * self.law.kt * *h * *h;
                    *h = 0.0;
                    continue;
                }
                let xc = [p[0] - r * n[0], p[1] - r * n[1]];
                let arm = [xc[0] - seg.center[0], xc[1] - seg.center[1]];
                let v = seg.material_velocity(xc, s);
                let vn = v[0] * n[0] + v[1] * n[1];
                let vt = v[0] * t[0] + v[1] * t[1];
                let (fn_, ft, de) = self.law.force(overlap, vn, vt, seg.sqrt_mass, h, dt);
                let sh = *h;
                self.last_dissipated_j += de;
                self.last_contact_elastic_j +=
                    0.5 * (self.law.kn * overlap * overlap + self.law.kt * sh * sh);
                let f = [fn_ * n[0] + ft * t[0], fn_ * n[1] + ft * t[1]];
                // f acts on the root; growth moves the contact point at `grow` along the axis.
                self.last_growth_power_w -=
                    seg.growth_speed(s) * (f[0] * seg.dir[0] + f[1] * seg.dir[1]);
                self.force[k][0] += f[0];
                self.force[k][1] += f[1];
                self.torque[k] += arm[0] * f[1] - arm[1] * f[0];
                self.contact_force[k][0] += f[0];
                self.contact_force[k][1] += f[1];
            }
        }
    }

    /// Elastic energy in the joints' normal and bending springs, J.
    pub fn elastic_energy(&self) -> f64 {
        let kj = self.cfg.joint_stiffness_n_per_m;
        let mut e = 0.0;
        for k in 0..self.len() - 1 {
            let pa = self.end(k);
            let pb = self.base(k + 1);
            let g2 = (pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2);
            let da = self.joint_alpha(k) - self.joint_alpha0[k];
            e += 0.5 * kj * g2 + 0.5 * self.joint_kb[k] * da * da;
        }
        e
    }

    /// Kinetic energy of the (scaled) elements, J.
    pub fn kinetic_energy(&self) -> f64 {
        (1..self.len())
            .map(|k| {
                0.5 * self.mass * (self.vel[k][0].powi(2) + self.vel[k][1].powi(2))
                    + 0.5 * self.inertia * self.omega[k].powi(2)
            })
            .sum()
    }

    /// Checks the root against its stability bounds.
    pub fn check(
        &self,
        time_s: f64,
        step: u64,
        dt: f64,
        max_overlap_fraction: f64,
        max_speed_m_s: f64,
    ) -> Result<()> {
        let unstable = |cause: String| Error::Unstable {
            time_s,
            step,
            cause,
        };
        for k in 0..self.len() {
            let ok = self.center[k]
                .iter()
                .chain(self.vel[k].iter())
                .all(|v| v.is_finite())
                && self.angle[k].is_finite()
                && self.omega[k].is_finite();
            if !ok {
                return Err(unstable(format!(
                    "root element {k} has a non-finite state; dt = {dt:.3e} s is too large for the stiffest root spring (f_s K_b = {:.3e} N m/rad, k_j = {:.3e} N/m, λ = {:.3e})",
                    self.cfg.stiffening_factor * self.cfg.kb_n_m,
                    self.cfg.joint_stiffness_n_per_m,
                    self.inertia_scale
                )));
            }
            let speed = (self.vel[k][0].powi(2) + self.vel[k][1].powi(2)).sqrt();
            if speed > max_speed_m_s {
                return Err(unstable(format!(
                    "root element {k} speed {speed:.3e} m/s exceeds {max_speed_m_s} m/s (dt = {dt:.3e} s, f_s K_b = {:.3e} N m/rad)",
                    self.cfg.stiffening_factor * self.cfg.kb_n_m
                )));
            }
        }
        if self.last_max_joint_gap > 0.2 * self.cfg.element_length_m {
            return Err(unstable(format!(
                "a root joint opened by {:.3e} m (> 0.2 ℓ_r): joint stiffness k_j = {:.3e} N/m too soft for the load, or dt = {dt:.3e} s too large",
                self.last_max_joint_gap, self.cfg.joint_stiffness_n_per_m
            )));
        }
        if self.last_max_overlap > max_overlap_fraction * self.cfg.radius_m {
            return Err(unstable(format!(
                "grain-root overlap {:.3e} m exceeds {max_overlap_fraction} R_r (k_n too soft for the root's push, or dt = {dt:.3e} s too large)",
                self.last_max_overlap
            )));
        }
        Ok(())
    }
}
