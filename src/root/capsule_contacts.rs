//! Contacts between capsules (segments of radius R_r: root elements, the penetrometer rod) and
//! grains, using the grains' *inner* radii R'_p.
//!
//! Geometry: for a segment from base b along unit u of length ℓ and a grain at p, the closest
//! point is q = b + clamp((p − b)·u, 0, ℓ) u; overlap δ = R_r + R'_p − |p − q|, normal n from q
//! to p. The law is the grain-grain law ([`crate::engine::contact_law`]) with its own friction
//! μ_pr and m_eff = m_g m_e / (m_g + m_e) (m_g for a kinematic body).
//!
//! Candidate (segment, grain) pairs within R_r + R'_p + skin are found on a cell grid of the
//! grains and kept until a grain or a segment end has moved more than skin/2; they are sorted by
//! (segment, grain), and the tangential history of each pair moves across rebuilds by a merge, so
//! it survives the creation of new elements (indices of existing elements never change).
//! Given the soil's neighbour list ([`ListView`]), the list follows it instead of checking
//! the grains itself: candidates are found around the soil list's reference positions, within
//! which every grain stays by skin/2 until that list rebuilds, and found again when it does (or
//! a segment end moves skin/2). With a skin at least the soil's, a grain and a segment together
//! close at most one skin on a pair not listed, as above; no step passes over every grain. The
//! rebuilds then come at other steps, which adds or drops only pairs that do not touch and
//! changes no force (a touching pair is listed either way, in the same order).
//!
//! A chain of capsules ([`CapsuleContacts::as_chain`], the root with `joint_contacts =
//! "union"`) is treated as their union: a pair whose closest point is clamped to an end that
//! the segment shares with a neighbour (segment k's tip is k + 1's base) is left out when the
//! neighbour's axis is as close to the grain (the parent's tip end yields to a child at least as
//! close; the child's base end to a parent strictly closer, so of two equal contacts at one
//! joint the child's stays). A grain beside a joint then meets the root's surface once;
//! counted per capsule, both rounded ends overlap it and it is pushed up to twice as hard. A
//! left-out pair is handled as an open one (its tangential spring energy is dissipated, its
//! history cleared), so a grain sliding past a joint starts a new tangential history on the
//! next element (at most μ F_n / k_t of spring, as after any re-contact). Only the outer ends
//! of the chain keep their caps unconditionally.
//!
//! With the history carried ([`CapsuleContacts::carrying_history`], `joint_contacts =
//! "union_sliding"`) the hand-over keeps the spring instead: a pair left out because a
//! neighbour makes its contact gives its tangential displacement to that neighbour's pair, when
//! that pair starts from none. At the hand-over both closest points sit at the shared end
//! (the distances are equal there), so both pairs have the same normal and the scalar history
//! means the same spring: a grain sliding along a straight chain then feels at every step what
//! it feels sliding along one capsule of the same axis (tested), as on the union's continuous
//! surface. The hand-overs are decided for all pairs before any force is computed, so the
//! pair order does not matter. It also decides a tie at the joint once: with `union` a grain
//! whose projection lies a rounding error short of the joint has both distances equal in
//! floating point and keeps both contacts for that step (kept as it was, to reproduce its runs).
//!
//! Periodic sides: the capsules are not wrapped (the root's centre line is stored as grown); each
//! pair uses the image of the grain nearest to the segment's midpoint, which is the only image
//! within reach while R_r + R'_max + skin + ℓ/2 < W/2.

use crate::engine::cells::CellGrid;
use crate::engine::contact_law::LawCoefficients;
use crate::engine::neighbors::{ListView, largest_move_d2};
use crate::engine::periodic::PeriodicX;
use crate::engine::{Grains, Vec2};

/// The kinematic state of one capsule, as the contact routine needs it.
#[derive(Clone, Copy, Debug, Default)]
pub struct Segment {
    /// Start point of the axis, m.
    pub base: Vec2,
    /// Unit axis direction.
    pub dir: Vec2,
    /// Axis length, m.
    pub length: f64,
    /// Centre of mass, m (torques are taken about it).
    pub center: Vec2,
    /// Velocity of the centre of mass, m/s.
    pub vel: Vec2,
    /// Angular velocity, rad/s.
    pub omega: f64,
    /// Elongation rate of the axis, m/s. The base stays put while the axis grows, so material at
    /// arc length s from the base moves with an extra (s/ℓ) v_g along `dir`.
    pub growth_rate: f64,
    /// sqrt(mass), kg^½; infinite for a kinematic body.
    pub sqrt_mass: f64,
}

impl Segment {
    /// Velocity of the capsule's material at point `x` whose projection on the axis lies `along`
    /// from the base: rigid motion v + ω ẑ × (x − c) plus the growth (along/ℓ) v_g along the axis.
    #[inline]
    pub fn material_velocity(&self, x: Vec2, along: f64) -> Vec2 {
        let arm = [x[0] - self.center[0], x[1] - self.center[1]];
        let grow = self.growth_speed(along);
        [
            self.vel[0] - self.omega * arm[1] + grow * self.dir[0],
            self.vel[1] + self.omega * arm[0] + grow * self.dir[1],
        ]
    }

    /// Growth speed (along/ℓ) v_g of the material `along` from the base, m/s.
    #[inline]
    pub fn growth_speed(&self, along: f64) -> f64 {
        if self.length > 0.0 {
            self.growth_rate * along / self.length
        } else {
            0.0
        }
    }

    fn end(&self) -> Vec2 {
        [
            self.base[0] + self.length * self.dir[0],
            self.base[1] + self.length * self.dir[1],
        ]
    }

    /// The image of grain position `p` (wrapped) nearest to the segment's midpoint.
    #[inline]
    fn image_of(&self, p: Vec2, period: Option<PeriodicX>) -> Vec2 {
        match period {
            Some(w) => {
                let mid = self.base[0] + 0.5 * self.length * self.dir[0];
                [mid + w.nearest_any(p[0] - mid), p[1]]
            }
            None => p,
        }
    }
}

/// Candidate pairs with their tangential histories.
#[derive(Clone, Debug, Default)]
pub struct CapsuleContacts {
    /// Capsule radius R_r, m.
    pub radius_m: f64,
    /// Search skin, m.
    pub skin_m: f64,
    /// Period of the soil along x, if its sides are periodic.
    pub period: Option<PeriodicX>,
    /// Segment index of each candidate pair.
    pub seg: Vec<u32>,
    /// Grain index of each candidate pair.
    pub grain: Vec<u32>,
    /// Tangential elastic displacement of each pair, m (0 when not touching).
    pub shear: Vec<f64>,
    ref_grain: Vec<Vec2>,
    ref_seg: Vec<[Vec2; 2]>,
    /// Candidate rebuilds so far.
    pub builds: u64,
    /// The segments are a chain counted as one body (see the module docs).
    pub chain: bool,
    /// In a chain, a pair handing its contact to a neighbour hands its tangential history too.
    pub carry_history: bool,
    grid: CellGrid,
    /// Scratch: each pair's geometry of the last evaluation (derived, not state).
    geometry: Vec<PairGeometry>,
    /// The build of the soil list whose reference positions the candidates were found around,
    /// if they were (derived, not state: without it a step checks every grain).
    following: Option<u64>,
}

/// One candidate pair in one evaluation: the closest point q on the axis (m) and its arc length
/// from the base (m), the grain's offset d = p − q (m) and |d|² (m²), whether the grain's inner
/// disk overlaps the capsule, and, in a chain, the neighbour segment that makes the contact.
#[derive(Clone, Copy, Debug, Default)]
struct PairGeometry {
    q: Vec2,
    d: Vec2,
    along: f64,
    d2: f64,
    touching: bool,
    handed_to: Option<u32>,
}

/// Result of one force evaluation.
#[derive(Clone, Debug, Default)]
pub struct ContactSums {
    /// Force on each segment from the grains, N.
    pub force: Vec<Vec2>,
    /// Torque on each segment about its centre, N m.
    pub torque: Vec<f64>,
    /// Largest overlap, m.
    pub max_overlap: f64,
    /// Touching pairs.
    pub touching: usize,
    /// Energy dissipated by the contacts in this step (dashpots, Coulomb slip), J.
    pub dissipated_j: f64,
    /// Elastic energy stored in the touching pairs after this step, ½ k_n δ² + ½ k_t s², J.
    pub elastic_j: f64,
    /// Power of the kinematic growth on the grains, Σ F_grain · (s/ℓ) v_g u, W.
    pub growth_power_w: f64,
}

fn dist2(a: Vec2, b: Vec2) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

impl CapsuleContacts {
    pub fn new(radius_m: f64, skin_m: f64, period: Option<PeriodicX>) -> Self {
        CapsuleContacts {
            radius_m,
            skin_m,
            period,
            ..Default::default()
        }
    }

    /// Treats the segments as one chain, the union of its capsules (module docs), if `chain`.
    pub fn as_chain(mut self, chain: bool) -> Self {
        self.chain = chain;
        self
    }

    /// With a chain, hands the tangential history over at the joints too (module docs).
    pub fn carrying_history(mut self, carry: bool) -> Self {
        self.carry_history = carry;
        self
    }

    /// For a chain: the neighbour of segment `s` that makes its contact with the grain at `pos`
    /// instead (closest point at arc length `along`, squared distance `d2`), if any.
    fn made_by_neighbour(
        &self,
        segs: &[Segment],
        s: usize,
        pos: Vec2,
        along: f64,
        d2: f64,
    ) -> Option<usize> {
        let neighbour = |k: usize| {
            let n = &segs[k];
            let p = n.image_of(pos, self.period);
            let (q, along) = closest_point(n, p);
            (dist2(p, q), along)
        };
        let seg = &segs[s];
        if along >= seg.length && s + 1 < segs.len() && neighbour(s + 1).0 <= d2 {
            return Some(s + 1);
        }
        if along > 0.0 || s == 0 {
            return None;
        }
        // The child's base yields to a parent strictly closer; with the history carried, also
        // to one as close whose own closest point is not its (shared) tip: a grain whose
        // projection falls a rounding error short of the joint has two distances equal in
        // floating point, and the union above then keeps both contacts for that step.
        let (pd2, p_along) = neighbour(s - 1);
        let tie = self.carry_history && pd2 <= d2 && p_along < segs[s - 1].length;
        (pd2 < d2 || tie).then_some(s - 1)
    }

    /// Where each candidate pair stands this step (the one place its geometry is computed), into
    /// `out`: closest point, offset, squared distance and, in a chain, the neighbour that makes
    /// its contact instead.
    fn locate(&self, segs: &[Segment], grains: &Grains, out: &mut Vec<PairGeometry>) {
        out.clear();
        out.extend((0..self.seg.len()).map(|k| {
            let (s, g) = (self.seg[k] as usize, self.grain[k] as usize);
            let seg = &segs[s];
            let p = seg.image_of(grains.pos[g], self.period);
            let (q, along) = closest_point(seg, p);
            let d = [p[0] - q[0], p[1] - q[1]];
            let d2 = d[0] * d[0] + d[1] * d[1];
            let reach = self.radius_m + grains.inner_radius[g];
            let touching = d2 < reach * reach && d2 != 0.0;
            let handed_to = (self.chain && touching)
                .then(|| self.made_by_neighbour(segs, s, grains.pos[g], along, d2))
                .flatten()
                .map(|n| n as u32);
            PairGeometry {
                q,
                d,
                along,
                d2,
                touching,
                handed_to,
            }
        }));
    }

    /// Moves the tangential history of each handed-over pair to the pair that makes its
    /// contact (following the hand-overs along the chain), when that pair holds none.
    fn carry_histories(&mut self, geom: &[PairGeometry]) {
        for k in 0..geom.len() {
            if self.shear[k] == 0.0 {
                continue;
            }
            let mut at = k;
            for _ in 0..geom.len() {
                let Some(j) = geom[at]
                    .handed_to
                    .and_then(|n| self.pair_index(n, self.grain[k]))
                else {
                    break;
                };
                at = j;
            }
            if at != k && geom[at].handed_to.is_none() && self.shear[at] == 0.0 {
                self.shear[at] = self.shear[k];
                self.shear[k] = 0.0;
            }
        }
    }

    /// Index of the candidate pair (segment, grain), if listed (pairs are sorted by both).
    fn pair_index(&self, seg: u32, grain: u32) -> Option<usize> {
        let lo = self.seg.partition_point(|&s| s < seg);
        let hi = self.seg.partition_point(|&s| s <= seg);
        let at = self.grain[lo..hi].binary_search(&grain).ok()?;
        Some(lo + at)
    }

    /// Whether the list was built for other segments or grains, or a segment end moved more
    /// than skin/2.
    fn segments_moved(&self, segs: &[Segment], grains: &Grains) -> bool {
        if self.ref_seg.len() != segs.len() || self.ref_grain.len() != grains.len() {
            return true;
        }
        let lim = 0.25 * self.skin_m * self.skin_m;
        segs.iter()
            .zip(&self.ref_seg)
            .any(|(s, r)| dist2(s.base, r[0]) > lim || dist2(s.end(), r[1]) > lim)
    }

    /// Whether a grain moved more than skin/2 since the build, by a pass over the grains.
    fn grains_moved(&self, grains: &Grains) -> bool {
        let lim = 0.25 * self.skin_m * self.skin_m;
        largest_move_d2(self.period, &self.ref_grain, &grains.pos) > lim
    }

    /// Rebuilds the candidate list if needed, carrying histories over. `soil`: the soil's
    /// list after this step's check, to follow (module docs); without it, or with a wider skin
    /// than this list's, every grain is checked.
    pub fn update(&mut self, segs: &[Segment], grains: &Grains, soil: Option<ListView>) {
        let soil = soil.filter(|v| v.skin_m <= self.skin_m && v.ref_pos.len() == grains.len());
        let rebuild = self.segments_moved(segs, grains)
            || match soil {
                Some(v) => self.following != Some(v.generation),
                // The reference positions are those the candidates were found around, whoever
                // chose them.
                None => self.grains_moved(grains),
            };
        if rebuild {
            let around = soil.map_or(&grains.pos[..], |v| v.ref_pos);
            self.rebuild(segs, around, &grains.inner_radius);
            self.following = soil.map(|v| v.generation);
        }
    }

    /// Finds the candidates around grain positions `pos` (inner radii `r_in`) again, carrying
    /// the histories of the pairs that stay.
    fn rebuild(&mut self, segs: &[Segment], pos: &[Vec2], r_in: &[f64]) {
        let (new_seg, new_grain) = self.find_candidates(segs, pos, r_in);
        let key = |s: u32, g: u32| ((s as u64) << 32) | g as u64;
        let mut shear = vec![0.0; new_seg.len()];
        let mut k_old = 0;
        for k in 0..new_seg.len() {
            let kk = key(new_seg[k], new_grain[k]);
            while k_old < self.seg.len() && key(self.seg[k_old], self.grain[k_old]) < kk {
                k_old += 1;
            }
            if k_old < self.seg.len() && key(self.seg[k_old], self.grain[k_old]) == kk {
                shear[k] = self.shear[k_old];
            }
        }
        self.seg = new_seg;
        self.grain = new_grain;
        self.shear = shear;
        self.ref_seg = segs.iter().map(|s| [s.base, s.end()]).collect();
        self.ref_grain.clear();
        self.ref_grain.extend_from_slice(pos);
        self.builds += 1;
    }

    /// Sets the history of a (segment, grain) pair after `update` (loading a saved state).
    pub fn set_shear(&mut self, seg: u32, grain: u32, value: f64) -> bool {
        match (0..self.seg.len()).find(|&k| self.seg[k] == seg && self.grain[k] == grain) {
            Some(k) => {
                self.shear[k] = value;
                true
            }
            None => false,
        }
    }

    /// Forgets the candidate list (forces a rebuild on the next update).
    pub fn invalidate(&mut self) {
        self.ref_seg.clear();
        self.following = None;
    }

    /// Candidate pairs via a cell grid of grain centres: each segment's bounding box, grown by
    /// R_r + R'_max + skin, selects the cells to look in.
    fn find_candidates(
        &mut self,
        segs: &[Segment],
        pos: &[Vec2],
        r_in: &[f64],
    ) -> (Vec<u32>, Vec<u32>) {
        if pos.is_empty() || segs.is_empty() {
            return (Vec::new(), Vec::new());
        }
        let r_in_max = r_in.iter().cloned().fold(0.0, f64::max);
        let reach = self.radius_m + r_in_max + self.skin_m;
        self.grid.build(pos, reach, self.period);
        let mut out_s = Vec::new();
        let mut out_g = Vec::new();
        let mut row = Vec::new();
        for (s, seg) in segs.iter().enumerate() {
            let e = seg.end();
            let lo = [seg.base[0].min(e[0]) - reach, seg.base[1].min(e[1]) - reach];
            let hi = [seg.base[0].max(e[0]) + reach, seg.base[1].max(e[1]) + reach];
            row.clear();
            self.grid.for_each_in_box(lo, hi, |g| {
                let p = seg.image_of(pos[g as usize], self.period);
                let range = self.radius_m + r_in[g as usize] + self.skin_m;
                if dist2(p, closest_point(seg, p).0) < range * range {
                    row.push(g);
                }
            });
            row.sort_unstable();
            for &g in &row {
                out_s.push(s as u32);
                out_g.push(g);
            }
        }
        (out_s, out_g)
    }

    /// Contact forces: adds to the grains' forces and torques and returns the sums on each segment.
    /// `dt` = 0 evaluates without advancing histories. `soil`: as for [`CapsuleContacts::update`].
    pub fn compute(
        &mut self,
        segs: &[Segment],
        grains: &mut Grains,
        law: &LawCoefficients,
        dt: f64,
        soil: Option<ListView>,
    ) -> ContactSums {
        self.update(segs, grains, soil);
        let mut sums = ContactSums {
            force: vec![[0.0; 2]; segs.len()],
            torque: vec![0.0; segs.len()],
            ..Default::default()
        };
        let mut geom = std::mem::take(&mut self.geometry);
        self.locate(segs, grains, &mut geom);
        if self.carry_history {
            self.carry_histories(&geom);
        }
        let rr = self.radius_m;
        for (k, pair) in geom.iter().enumerate() {
            let s = self.seg[k] as usize;
            let g = self.grain[k] as usize;
            let seg = &segs[s];
            let rg = grains.inner_radius[g];
            let PairGeometry {
                q,
                d,
                along,
                d2: dist2,
                ..
            } = *pair;
            let rsum = rr + rg;
            if !pair.touching || pair.handed_to.is_some() {
                let sh = self.shear[k];
                sums.dissipated_j += 0.5 * law.kt * sh * sh;
                self.shear[k] = 0.0;
                continue;
            }
            let dist = dist2.sqrt();
            let n = [d[0] / dist, d[1] / dist];
            let t = [-n[1], n[0]];
            let overlap = rsum - dist;
            sums.max_overlap = sums.max_overlap.max(overlap);
            sums.touching += 1;
            // Contact point on the capsule surface and its lever arm about the segment centre.
            let xc = [q[0] + rr * n[0], q[1] + rr * n[1]];
            let arm = [xc[0] - seg.center[0], xc[1] - seg.center[1]];
            let v_root = seg.material_velocity(xc, along);
            let vg = grains.vel_pred[g];
            let v_grain = [
                vg[0] - grains.omega_pred[g] * rg * t[0],
                vg[1] - grains.omega_pred[g] * rg * t[1],
            ];
            let dv = [v_grain[0] - v_root[0], v_grain[1] - v_root[1]];
            let vn = dv[0] * n[0] + dv[1] * n[1];
            let vt = dv[0] * t[0] + dv[1] * t[1];
            let mg = grains.mass[g];
            let sqrt_meff = if seg.sqrt_mass.is_finite() {
                let me = seg.sqrt_mass * seg.sqrt_mass;
                (mg * me / (mg + me)).sqrt()
            } else {
                grains.sqrt_mass[g]
            };
            let (fn_, ft, de) = law.force(overlap, vn, vt, sqrt_meff, &mut self.shear[k], dt);
            let sh = self.shear[k];
            sums.dissipated_j += de;
            sums.elastic_j += 0.5 * (law.kn * overlap * overlap + law.kt * sh * sh);
            let f = [fn_ * n[0] + ft * t[0], fn_ * n[1] + ft * t[1]];
            sums.growth_power_w +=
                seg.growth_speed(along) * (f[0] * seg.dir[0] + f[1] * seg.dir[1]);
            grains.force[g][0] += f[0];
            grains.force[g][1] += f[1];
            grains.torque[g] -= rg * ft;
            sums.force[s][0] -= f[0];
            sums.force[s][1] -= f[1];
            sums.torque[s] -= arm[0] * f[1] - arm[1] * f[0];
        }
        self.geometry = geom;
        sums
    }
}

/// Closest point of the segment axis to `p`, and its arc length from the base.
#[inline]
pub fn closest_point(seg: &Segment, p: Vec2) -> (Vec2, f64) {
    let w = [p[0] - seg.base[0], p[1] - seg.base[1]];
    let s = (w[0] * seg.dir[0] + w[1] * seg.dir[1]).clamp(0.0, seg.length);
    (
        [seg.base[0] + s * seg.dir[0], seg.base[1] + s * seg.dir[1]],
        s,
    )
}

/// Per grain, whether its outer surface is within `margin_m` of a capsule's surface (capsules
/// of radius `radius_m`), found on a cell grid of the grains as the candidate search does.
pub fn grains_near(
    segs: &[Segment],
    radius_m: f64,
    grains: &Grains,
    margin_m: f64,
    period: Option<PeriodicX>,
) -> Vec<bool> {
    let mut near = vec![false; grains.len()];
    if grains.is_empty() || segs.is_empty() {
        return near;
    }
    let reach = radius_m + grains.max_radius() + margin_m;
    let mut grid = CellGrid::default();
    grid.build(&grains.pos, reach, period);
    for seg in segs {
        let e = seg.end();
        let lo = [seg.base[0].min(e[0]) - reach, seg.base[1].min(e[1]) - reach];
        let hi = [seg.base[0].max(e[0]) + reach, seg.base[1].max(e[1]) + reach];
        grid.for_each_in_box(lo, hi, |g| {
            let g = g as usize;
            let p = seg.image_of(grains.pos[g], period);
            let range = radius_m + grains.radius[g] + margin_m;
            if dist2(p, closest_point(seg, p).0) < range * range {
                near[g] = true;
            }
        });
    }
    near
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{ContactLaw, Material};

    fn grains(pos: Vec<Vec2>, r: f64, r_in: f64) -> Grains {
        let n = pos.len();
        Grains::with_inner(
            pos,
            vec![r; n],
            vec![r_in; n],
            vec![[0.0; 2]; n],
            vec![0.0; n],
            &Material::default(),
        )
        .unwrap()
    }

    /// A grain pressed against the side of a kinematic capsule feels k_n δ along the normal,
    /// with δ computed from the inner radius; the capsule feels the opposite force.
    #[test]
    fn side_contact_uses_inner_radius_and_balances() {
        let seg = Segment {
            base: [0.0, 0.0],
            dir: [0.0, 1.0],
            length: 1.0e-2,
            center: [0.0, 5.0e-3],
            sqrt_mass: f64::INFINITY,
            ..Default::default()
        };
        // Outer radius 1 mm, inner 0.7 mm; capsule radius 0.5 mm; centre 1.1 mm from the axis:
        // overlap = 0.5 + 0.7 − 1.1 = 0.1 mm.
        let mut g = grains(vec![[1.1e-3, 4.0e-3]], 1.0e-3, 0.7e-3);
        let mut c = CapsuleContacts::new(0.5e-3, 1e-4, None);
        let law = ContactLaw::default().coefficients();
        let sums = c.compute(&[seg], &mut g, &law, 0.0, None);
        let expect = law.kn * 1.0e-4;
        assert!(
            (g.force[0][0] - expect).abs() < 1e-9 * expect,
            "{:?}",
            g.force[0]
        );
        assert!(g.force[0][1].abs() < 1e-12);
        assert!((sums.force[0][0] + expect).abs() < 1e-9 * expect);
        // The force acts 1 mm below the capsule centre: torque = r × F = (0.5 mm, −1 mm) × (−F, 0) = −1e-3 F.
        let torque = -1.0e-3 * expect;
        assert!(
            (sums.torque[0] - torque).abs() < 1e-9 * torque.abs(),
            "{} vs {torque}",
            sums.torque[0]
        );
        assert_eq!(sums.touching, 1);
        // Beyond the end cap the closest point is the end: a grain straight below the base.
        let mut g2 = grains(vec![[0.0, -1.1e-3]], 1.0e-3, 0.7e-3);
        c.invalidate();
        c.compute(&[seg], &mut g2, &law, 0.0, None);
        assert!((g2.force[0][1] + expect).abs() < 1e-9 * expect);
    }

    /// A kinematic capsule from `base` along the unit `dir`, `length` long.
    fn capsule(base: Vec2, dir: Vec2, length: f64) -> Segment {
        Segment {
            base,
            dir,
            length,
            center: [
                base[0] + 0.5 * length * dir[0],
                base[1] + 0.5 * length * dir[1],
            ],
            sqrt_mass: f64::INFINITY,
            ..Default::default()
        }
    }

    /// The axis x = 0 from y = 0 to 2 mm, as one capsule and as a chain of two 1 mm capsules.
    fn straight_axis() -> ([Segment; 1], [Segment; 2]) {
        (
            [capsule([0.0, 0.0], [0.0, 1.0], 2e-3)],
            [
                capsule([0.0, 0.0], [0.0, 1.0], 1e-3),
                capsule([0.0, 1e-3], [0.0, 1.0], 1e-3),
            ],
        )
    }

    /// Net force on one grain at `p` from `segs` (R_r 0.5 mm, inner radius 0.7 mm), and the
    /// total force and torque about the origin the segments receive.
    fn push(segs: &[Segment], p: Vec2, chain: bool) -> (Vec2, Vec2, f64) {
        let mut g = grains(vec![p], 1.0e-3, 0.7e-3);
        let mut c = CapsuleContacts::new(0.5e-3, 1e-4, None).as_chain(chain);
        let sums = c.compute(
            segs,
            &mut g,
            &ContactLaw::default().coefficients(),
            0.0,
            None,
        );
        let mut total = ([0.0; 2], 0.0);
        for (k, s) in segs.iter().enumerate() {
            let f = sums.force[k];
            total.0 = [total.0[0] + f[0], total.0[1] + f[1]];
            total.1 += sums.torque[k] + s.center[0] * f[1] - s.center[1] * f[0];
        }
        (g.force[0], total.0, total.1)
    }

    /// A straight chain of two capsules counted as a union pushes every grain exactly as one
    /// capsule of the same axis does (the same surface), to round-off, on the grain and (force
    /// and torque about the origin) on the root; counted per capsule, a grain beside the joint
    /// gets both rounded ends, up to twice the force.
    #[test]
    fn a_straight_chain_as_a_union_pushes_like_one_capsule() {
        let (one, two) = straight_axis();
        let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-9 * scale;
        let mut worst_ratio: f64 = 0.0;
        for k in 0..41 {
            for side in [-1.0, 1.0] {
                // Grains from 1 mm below the base to 1 mm above the tip, 0.1 mm into the surface.
                let p = [side * 1.1e-3, -1e-3 + k as f64 * 0.1e-3];
                let (f1, t1, m1) = push(&one, p, false);
                let (f2, t2, m2) = push(&two, p, true);
                let scale = f1[0].hypot(f1[1]).max(1.0);
                for a in 0..2 {
                    assert!(
                        close(f1[a], f2[a], scale),
                        "grain at {p:?}: {f1:?} vs {f2:?}"
                    );
                    assert!(
                        close(t1[a], t2[a], scale),
                        "root at {p:?}: {t1:?} vs {t2:?}"
                    );
                }
                assert!(close(m1, m2, 1e-3 * scale), "torque at {p:?}: {m1} vs {m2}");
                let (fe, _, _) = push(&two, p, false);
                if f1[0] != 0.0 {
                    worst_ratio = worst_ratio.max(fe[0].hypot(fe[1]) / f1[0].hypot(f1[1]));
                }
            }
        }
        assert!(
            worst_ratio > 1.9,
            "per capsule, the joint doubles: {worst_ratio}"
        );
    }

    /// Forces on a grain pressed 0.1 mm into `segs` at x = 1.1 mm and sliding along them at
    /// 0.01 m/s between y = 0.3 and 1.7 mm (across y = 1 mm; up, or down if `down`), one per
    /// step of 10 µs, histories advancing; `mode`: None per capsule, Some(carry) a chain.
    fn slide(segs: &[Segment], mode: Option<bool>, down: bool) -> Vec<Vec2> {
        let law = ContactLaw::default().coefficients();
        let (v, dt) = (if down { -0.01 } else { 0.01 }, 1e-5);
        let y0 = if down { 1.7e-3 } else { 0.3e-3 };
        let mut g = grains(vec![[1.1e-3, y0]], 1.0e-3, 0.7e-3);
        g.vel_pred[0] = [0.0, v];
        let mut c = CapsuleContacts::new(0.5e-3, 1e-4, None)
            .as_chain(mode.is_some())
            .carrying_history(mode == Some(true));
        (0..14_000)
            .map(|k| {
                g.pos[0][1] = y0 + k as f64 * v * dt;
                g.force[0] = [0.0; 2];
                c.compute(segs, &mut g, &law, dt, None);
                g.force[0]
            })
            .collect()
    }

    /// A grain sliding along a straight chain of two capsules keeps its tangential spring
    /// across the joint when the chain hands the history over: it feels, step by step, what it
    /// feels sliding along one capsule of the same axis (the same surface), to round-off. The
    /// union without the hand-over clears the spring at the joint: right after it the
    /// tangential force falls from the Coulomb limit μ F_n to nearly 0 and builds up again.
    #[test]
    fn a_grain_sliding_past_a_joint_keeps_its_spring_when_the_history_is_handed_over() {
        let (one, two) = straight_axis();
        let law = ContactLaw::default().coefficients();
        let limit = law.mu * law.kn * 0.1e-3;
        for down in [false, true] {
            let reference = slide(&one, None, down);
            // The spring saturates long before the joint: the reference slides at μ F_n there.
            let at_joint = reference[7_000 - 1];
            assert!(
                (at_joint[1].abs() - limit).abs() < 1e-6 * limit,
                "{at_joint:?} vs μ F_n {limit}"
            );
            let worst = |forces: &[Vec2]| {
                forces
                    .iter()
                    .zip(&reference)
                    .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
                    .fold(0.0, f64::max)
            };
            let carried = worst(&slide(&two, Some(true), down));
            assert!(
                carried <= 1e-9 * limit,
                "handed over: {carried} N off one capsule"
            );
            let cleared = worst(&slide(&two, Some(false), down));
            assert!(
                cleared > 0.9 * limit,
                "cleared: {cleared} N off, μ F_n {limit}"
            );
        }
    }

    /// Outside a bend, a grain at the corner touches both capsules' rounded ends at the joint:
    /// as a union it feels k_n δ once, δ = R_r + R' − |p − J|, along p − J; on the inside of the
    /// bend a grain against both straight faces keeps both contacts (two faces of the union).
    #[test]
    fn a_bent_chain_as_a_union_counts_the_corner_once_and_both_inner_faces() {
        let law = ContactLaw::default().coefficients();
        let s = std::f64::consts::FRAC_1_SQRT_2;
        // Up the y axis to J = (0, 3 mm), then off at 90° along +x.
        let segs = [
            capsule([0.0, 0.0], [0.0, 1.0], 3e-3),
            capsule([0.0, 3e-3], [1.0, 0.0], 3e-3),
        ];
        // Outside: on the bisector away from both, 1.1 mm from J.
        let p = [-1.1e-3 * s, 3e-3 + 1.1e-3 * s];
        let (f, _, _) = push(&segs, p, true);
        let expect = law.kn * 0.1e-3;
        assert!((f[0] + expect * s).abs() < 1e-9 * expect, "{f:?}");
        assert!((f[1] - expect * s).abs() < 1e-9 * expect, "{f:?}");
        let (fe, _, _) = push(&segs, p, false);
        assert!(
            (fe[0] - 2.0 * f[0]).abs() < 1e-9 * expect,
            "per capsule: {fe:?}"
        );
        // Inside: 1.1 mm from each face (0.1 mm into both), away from the ends' caps.
        let q = [1.1e-3, 3e-3 - 1.1e-3];
        let (fi, _, _) = push(&segs, q, true);
        let (fie, _, _) = push(&segs, q, false);
        assert!(
            (fi[0] - expect).abs() < 1e-9 * expect && (fi[1] + expect).abs() < 1e-9 * expect,
            "{fi:?}"
        );
        assert_eq!(fi, fie, "two interior contacts are the same either way");
    }

    /// The candidate list equals a brute-force list of pairs within range on random scenes.
    #[test]
    fn candidates_match_brute_force() {
        use rand_xoshiro::Xoshiro256PlusPlus;
        use rand_xoshiro::rand_core::{Rng, SeedableRng};
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let pos: Vec<Vec2> = (0..400).map(|_| [0.05 * u(), 0.05 * u()]).collect();
        let g = grains(pos, 1e-3, 0.8e-3);
        let segs: Vec<Segment> = (0..30)
            .map(|_| {
                let a = std::f64::consts::TAU * u();
                Segment {
                    base: [0.05 * u(), 0.05 * u()],
                    dir: [a.cos(), a.sin()],
                    length: 2e-3 * u(),
                    sqrt_mass: 1.0,
                    ..Default::default()
                }
            })
            .collect();
        let mut c = CapsuleContacts::new(0.5e-3, 2e-4, None);
        c.update(&segs, &g, None);
        let mut brute = Vec::new();
        for (s, seg) in segs.iter().enumerate() {
            for (i, p) in g.pos.iter().enumerate() {
                let r = 0.5e-3 + 0.8e-3 + 2e-4;
                if dist2(*p, closest_point(seg, *p).0) < r * r {
                    brute.push((s as u32, i as u32));
                }
            }
        }
        let got: Vec<(u32, u32)> = c.seg.iter().cloned().zip(c.grain.iter().cloned()).collect();
        assert_eq!(got, brute);
        assert!(!brute.is_empty());
    }

    /// Candidates found again for a moved segment are found around the soil list's reference
    /// positions, not the grains' current ones: a grain that moved 0.4 skin, then (after the
    /// segment's rebuild) 0.7 skin back, is 0.3 skin from those (the soil list does not
    /// rebuild) but 0.7 from where it stood at the segment's rebuild.
    #[test]
    fn a_segment_rebuild_keeps_the_soil_lists_reference_positions() {
        use crate::engine::neighbors::NeighborList;
        let s = 2e-4;
        let mut g = grains(vec![[0.02, 0.02], [0.05, 0.05]], 1e-3, 0.8e-3);
        let (mut soil, mut c) = (NeighborList::new(s), CapsuleContacts::new(0.5e-3, s, None));
        let law = ContactLaw::default().coefficients();
        let mut x_seg = 0.0185;
        for (k, (grain_dx, seg_dx)) in [(0.0, 0.0), (0.4, 0.0), (0.0, 0.6), (-0.7, 0.0)]
            .into_iter()
            .enumerate()
        {
            g.pos[0][0] += grain_dx * s;
            x_seg += seg_dx * s;
            assert!(
                !soil.update(&g.pos, &g.radius, None) || k == 0,
                "soil rebuilt"
            );
            let seg = capsule([x_seg, 0.03], [0.0, -1.0], 0.02);
            c.compute(&[seg], &mut g, &law, 0.0, Some(soil.view()));
            assert!(
                !c.grains_moved(&g),
                "step {k}: a grain moved more than skin/2 unseen"
            );
        }
        assert_eq!(c.builds, 2, "built at the start and for the segment");
    }

    /// A list that follows the soil's list gives the forces of one that checks every grain,
    /// bit for bit, and keeps the Verlet invariant (no grain or segment end farther than skin/2
    /// from where its candidates were found), while grains random-walk (some jumping up to a
    /// skin at once) past a drifting chain, with and without a period, with the soil's skin, a
    /// wider one, and a narrower one (which cannot follow and checks every grain).
    #[test]
    fn following_the_soil_list_changes_no_force() {
        use crate::engine::neighbors::NeighborList;
        use rand_xoshiro::Xoshiro256PlusPlus;
        use rand_xoshiro::rand_core::{Rng, SeedableRng};
        let periodic = Some(PeriodicX { width_m: 0.03 });
        let cases = [
            (None, 1.0),
            (periodic, 1.0),
            (None, 2.5),
            (periodic, 2.5),
            (None, 0.5),
        ];
        for (period, widen) in cases {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
            let mut u = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            let (skin, dt) = (2e-4, 1e-4);
            let pos = (0..300).map(|_| [0.03 * u(), 0.03 * u()]).collect();
            let mut g = grains(pos, 1e-3, 0.8e-3);
            let law = ContactLaw::default().coefficients();
            let (mut soil, mut followed, mut touched) = (NeighborList::new(skin), 0, 0);
            soil.period = period;
            let mut follow = CapsuleContacts::new(0.5e-3, widen * skin, period).as_chain(true);
            let mut scan = follow.clone();
            for step in 0..600 {
                for (x, v) in g.pos.iter_mut().zip(g.vel_pred.iter_mut()) {
                    let reach = if u() < 0.002 { 1.5 * skin } else { 0.04 * skin };
                    *v = [reach * (u() - 0.5) / dt, reach * (u() - 0.5) / dt];
                    x[0] = period.map_or(x[0] + v[0] * dt, |p| p.wrap(x[0] + v[0] * dt));
                    x[1] += v[1] * dt;
                }
                let drift = 2e-5 / widen * step as f64;
                let segs: Vec<Segment> = (0..8)
                    .map(|k| capsule([0.01 + drift, 0.028 - 2e-3 * k as f64], [0.0, -1.0], 2e-3))
                    .collect();
                soil.update(&g.pos, &g.radius, None);
                let mut g_scan = g.clone();
                let a = follow.compute(&segs, &mut g, &law, dt, Some(soil.view()));
                let b = scan.compute(&segs, &mut g_scan, &law, dt, None);
                assert_eq!((a.force, a.torque), (b.force, b.torque), "step {step}");
                assert_eq!(g.force, g_scan.force, "step {step}");
                assert_eq!(a.dissipated_j.to_bits(), b.dissipated_j.to_bits());
                touched += (a.touching > 0) as u32;
                let unseen = follow.grains_moved(&g) || follow.segments_moved(&segs, &g);
                assert!(!unseen, "step {step}: moved more than skin/2 unseen");
                followed += follow.following.is_some() as u32;
                g.force.iter_mut().for_each(|f| *f = [0.0; 2]);
                g.torque.iter_mut().for_each(|t| *t = 0.0);
            }
            let expect = if widen >= 1.0 { 600 } else { 0 };
            assert_eq!(
                followed, expect,
                "×{widen}: followed the soil list in {followed} steps"
            );
            assert!(touched > 300, "contacts in {touched} steps of 600");
            assert!(
                scan.builds > 5,
                "the scene must rebuild the list: {}",
                scan.builds
            );
            assert!(follow.builds > 5, "×{widen}: {} rebuilds", follow.builds);
        }
    }
}
