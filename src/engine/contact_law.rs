//! Linear spring-dashpot contact with Coulomb friction and Cundall-Strack tangential history.
//!
//! For a contact with overlap δ > 0, unit normal n and tangent t = ẑ × n:
//!
//! - normal force  F_n = k_n δ − c_n v_n,  c_n = 2 ξ sqrt(k_n m_eff),  ξ = −ln e / sqrt(π² + ln² e),
//!   so that every pair, whatever its masses, rebounds with restitution e (m_eff = m_i m_j/(m_i+m_j);
//!   m_eff = m for a wall). F_n is not clipped at zero, as in the analytic oscillator whose
//!   restitution is e; friction uses max(F_n, 0).
//! - tangential force F_t = −k_t s − c_t v_t, c_t = `tangential_damping_ratio` · c_n, where the stored
//!   elastic displacement s grows by v_t dt each step; if |F_t| > μ max(F_n, 0) the force is set to
//!   the Coulomb limit and s rescaled to match (s = −(F_t + c_t v_t)/k_t, computed as a product with
//!   1/k_t, and 0 without a tangential spring).
//! - s is reset to zero when the contact opens.
//! - Energy dissipated in the step (returned beside the forces, for the energy balance):
//!   D = c_n v_n² dt (normal dashpot) + [−F_t v_t dt − ½ k_t (s_new² − s_old²)] (tangential: the
//!   work the bodies do on the tangential element minus what its spring stores; this is the dashpot
//!   c_t v_t² dt (+ ½ k_t (v_t dt)²) when sticking and the Coulomb slip work when sliding).
//!
//! Units: k in N/m, c in N s/m, forces in N, s in m.

use crate::error::{Result, require_in, require_non_negative, require_positive};
use serde::{Deserialize, Serialize};

/// Parameters of the contact law. Used for grain-grain, grain-wall and grain-root contacts
/// (with their own friction where a scene sets one).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactLaw {
    /// Normal stiffness k_n, N/m.
    pub kn_n_per_m: f64,
    /// Tangential stiffness k_t, N/m.
    pub kt_n_per_m: f64,
    /// Normal restitution coefficient e, in (0, 1].
    pub restitution: f64,
    /// c_t / c_n (LAMMPS's γ_t/γ_n; 0.5 in the LAMMPS benchmark).
    pub tangential_damping_ratio: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
}

/// The default law is the LAMMPS deck's with k_n, k_t doubled (k_n = 2e5 N/m). Issue 10 sets
/// the defaults where a setting's discretisation error of S is at most half the standard error of
/// a 10-seed cell (0.16 cell seed spreads). At the deck's k_n = 1e5 the first-order error of S is
/// −0.18 [−0.30, −0.06] cell seed spreads, beyond that bar; at 2e5 it is −0.09 [−0.15, −0.03],
/// within it (regression over k_n = 0.5, 1, 2 × 1e5 on 320 paired growths, BENCHMARKS.md
/// session 12). The cost is √2 in time steps. Scenes written for the deck pin
/// [`ContactLaw::lammps_deck`], and so does `rootdem bench`.
impl Default for ContactLaw {
    fn default() -> Self {
        let kn_n_per_m = 2.0e5;
        ContactLaw {
            kn_n_per_m,
            // k_t = 2/7 k_n, rounded as in studies/paper-quick-kn2 (that study is this law).
            kt_n_per_m: 2.0 * kn_n_per_m / 7.0,
            ..ContactLaw::lammps_deck()
        }
    }
}

/// Damping ratio ξ giving restitution e for a linear spring-dashpot.
pub fn damping_ratio(restitution: f64) -> f64 {
    let l = restitution.ln();
    -l / (std::f64::consts::PI * std::f64::consts::PI + l * l).sqrt()
}

impl ContactLaw {
    /// The law of the LAMMPS peer benchmark (shared/bench/lammps-2d/params2d.in): k_n = 1e5
    /// N/m, k_t = 2/7 k_n, e = 0.5, c_t/c_n = 0.5, μ = 0.4. `rootdem bench` measures with it
    /// (whatever the default), so the kernel does the same work as the peer.
    pub fn lammps_deck() -> ContactLaw {
        ContactLaw {
            kn_n_per_m: 1.0e5,
            kt_n_per_m: 2.0 / 7.0 * 1.0e5,
            restitution: 0.5,
            tangential_damping_ratio: 0.5,
            friction: 0.4,
        }
    }

    /// Rejects values outside their physical range; `prefix` names the table in the message.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        require_positive(&format!("{prefix}.kn_n_per_m"), self.kn_n_per_m)?;
        require_non_negative(&format!("{prefix}.kt_n_per_m"), self.kt_n_per_m)?;
        if !(self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(crate::Error::input(
                format!("{prefix}.restitution"),
                self.restitution,
                "must be in (0, 1]",
            ));
        }
        require_in(
            &format!("{prefix}.tangential_damping_ratio"),
            self.tangential_damping_ratio,
            0.0,
            10.0,
        )?;
        require_in(&format!("{prefix}.friction"), self.friction, 0.0, 10.0)?;
        Ok(())
    }

    /// Damping ratio ξ of the normal oscillator.
    pub fn xi(&self) -> f64 {
        damping_ratio(self.restitution)
    }

    /// Precomputed coefficients for the force kernel.
    pub fn coefficients(&self) -> LawCoefficients {
        LawCoefficients {
            kn: self.kn_n_per_m,
            kt: self.kt_n_per_m,
            two_xi_sqrt_kn: 2.0 * self.xi() * self.kn_n_per_m.sqrt(),
            ct_ratio: self.tangential_damping_ratio,
            mu: self.friction,
            inv_kt: if self.kt_n_per_m > 0.0 {
                1.0 / self.kt_n_per_m
            } else {
                0.0
            },
        }
    }
}

/// The law's numbers as the inner loop uses them.
#[derive(Clone, Copy, Debug)]
pub struct LawCoefficients {
    pub kn: f64,
    pub kt: f64,
    /// 2 ξ sqrt(k_n): multiply by sqrt(m_eff) for c_n.
    pub two_xi_sqrt_kn: f64,
    pub ct_ratio: f64,
    pub mu: f64,
    /// 1/k_t (0 without a tangential spring), m/N: a multiply instead of a division in the
    /// sliding update, which the vector pair loop computes for every lane.
    pub inv_kt: f64,
}

impl LawCoefficients {
    /// Normal and tangential force of one contact, updating its tangential history `shear`.
    ///
    /// `overlap` δ > 0 (m); `vn`, `vt` the normal (positive when separating) and tangential
    /// relative velocities (m/s); `sqrt_meff` = sqrt(m_eff) (kg^½); `dt` (s).
    /// Returns (F_n, F_t, D): F_n along n pushing the bodies apart, F_t along t on the second
    /// body, D the energy dissipated over this step (J; 0 when `dt` = 0).
    #[inline(always)]
    pub fn force(
        &self,
        overlap: f64,
        vn: f64,
        vt: f64,
        sqrt_meff: f64,
        shear: &mut f64,
        dt: f64,
    ) -> (f64, f64, f64) {
        self.force_if(true, overlap, vn, vt, sqrt_meff, shear, dt)
    }

    /// [`LawCoefficients::force`] evaluated whether or not the bodies touch, for a loop without
    /// branches on `touching`: its results are those of `force` when `touching`, and are to be
    /// discarded otherwise (the Coulomb test is skipped then, so that an open pair never takes
    /// the sliding branch).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn force_if(
        &self,
        touching: bool,
        overlap: f64,
        vn: f64,
        vt: f64,
        sqrt_meff: f64,
        shear: &mut f64,
        dt: f64,
    ) -> (f64, f64, f64) {
        let cn = self.two_xi_sqrt_kn * sqrt_meff;
        let s_old = *shear;
        let fn_ = self.kn * overlap - cn * vn;
        let ct = self.ct_ratio * cn;
        let s = *shear + vt * dt;
        let ft_stick = -self.kt * s - ct * vt;
        // An open pair gets an unreachable limit (a select, not a branch on `touching`).
        let limit = if touching {
            self.mu * fn_.max(0.0)
        } else {
            f64::MAX
        };
        let sliding = ft_stick.abs() > limit;
        let ft = if sliding {
            limit.copysign(ft_stick)
        } else {
            ft_stick
        };
        // Both histories computed, one selected (a vector select in the pair loop).
        let s_slide = -(ft + ct * vt) * self.inv_kt;
        let s_new = if sliding { s_slide } else { s };
        *shear = s_new;
        let dissipated = if dt > 0.0 {
            dt * (cn * vn * vn - ft * vt) - 0.5 * self.kt * (s_new * s_new - s_old * s_old)
        } else {
            0.0
        };
        (fn_, ft, dissipated)
    }
}
