//! Root parameters (user-facing) and the numbers derived from them.

use crate::engine::ContactLaw;
use crate::error::{Error, Result, require_in, require_positive};
use serde::{Deserialize, Serialize};

/// How the root's inertia is scaled (the stiff-root remedy, see [`super`]). In TOML: a number
/// ≥ 1, the string `"auto"`, or `{ auto_times = f }`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum InertiaScaling {
    /// A fixed factor λ ≥ 1 (1 = the unremedied model).
    Factor(f64),
    /// `"auto"`: the smallest λ ≥ 1 that makes the root's stiffest internal mode no faster than
    /// the soil's stiffest contact mode.
    #[default]
    Auto,
    /// `{ auto_times = f }`: f times the automatic λ (at least 1). With λ's error first order in
    /// λ, f = 2 changes a result by about the automatic λ's own error, at the automatic λ's cost
    /// (the time step is the soil's); f < 1 is tighter and costs more steps.
    AutoTimes(f64),
}

impl InertiaScaling {
    /// λ given the automatic one.
    pub fn resolve(self, lambda_auto: f64) -> f64 {
        match self {
            InertiaScaling::Factor(f) => f,
            InertiaScaling::Auto => lambda_auto,
            InertiaScaling::AutoTimes(f) => (f * lambda_auto).max(1.0),
        }
    }
}

/// The TOML spelling of [`InertiaScaling::Auto`].
const AUTO: &str = "auto";
/// The TOML key of [`InertiaScaling::AutoTimes`].
const AUTO_TIMES: &str = "auto_times";

impl Serialize for InertiaScaling {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            InertiaScaling::Factor(f) => s.serialize_f64(*f),
            InertiaScaling::Auto => s.serialize_str(AUTO),
            InertiaScaling::AutoTimes(f) => {
                use serde::ser::SerializeMap;
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry(AUTO_TIMES, f)?;
                m.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for InertiaScaling {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(f64),
            Name(String),
            Times { auto_times: f64 },
        }
        match Raw::deserialize(d).map_err(|_| {
            serde::de::Error::custom(
                "root.inertia_scaling: must be a number >= 1, \"auto\" or { auto_times = f }",
            )
        })? {
            Raw::Number(f) => Ok(InertiaScaling::Factor(f)),
            Raw::Name(n) if n == AUTO => Ok(InertiaScaling::Auto),
            Raw::Times { auto_times } => Ok(InertiaScaling::AutoTimes(auto_times)),
            Raw::Name(n) => Err(serde::de::Error::custom(format!(
                "root.inertia_scaling = {n:?}: must be a number >= 1, \"auto\" or {{ auto_times = f }}"
            ))),
        }
    }
}

/// The root model's parameters. Lengths in m, stiffnesses in N/m or N m/rad.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RootConfig {
    /// Root radius R_r, m (capsule radius of every element).
    pub radius_m: f64,
    /// Full element length ℓ_r, m.
    pub element_length_m: f64,
    /// Growth rate v_g of the tip element, m/s.
    pub growth_rate_m_s: f64,
    /// Root tissue density, kg/m³; an element's mass is ρ_r π R_r² ℓ_r (a full element's).
    pub density_kg_m3: f64,
    /// Bending stiffness K_b of the growing joint, N m/rad.
    pub kb_n_m: f64,
    /// Stiffening factor f_s: a joint whose child stopped growing gets f_s K_b.
    pub stiffening_factor: f64,
    /// Stiffness of the joints' normal springs (ends kept together), N/m.
    pub joint_stiffness_n_per_m: f64,
    /// Damping ratio of the joints' normal springs.
    pub joint_damping_ratio: f64,
    /// Damping ratio of the bending springs (relative to each joint's own stiffness).
    pub bending_damping_ratio: f64,
    /// Grain-root friction μ_pr.
    pub friction: f64,
    /// β = 2 R_r / d_g: sets the gap d_g = 2 R_r / β and so the grains' inner radii.
    pub beta: f64,
    /// Inertia scaling of root elements (number ≥ 1, "auto", or { auto_times = f }).
    pub inertia_scaling: InertiaScaling,
    /// How a grain beside a joint touches the chain ("each_element", "union" or
    /// "union_sliding").
    pub joint_contacts: JointContacts,
}

/// How the chain's capsules meet a grain near a joint.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointContacts {
    /// Every element's capsule touches a grain on its own (the model of every run before
    /// session 12, kept to reproduce them): a grain beside a joint is pushed by both capsules'
    /// rounded ends, up to twice the force one straight capsule of the same surface gives
    /// (BENCHMARKS.md session 12).
    EachElement,
    /// The chain is the union of its capsules: a contact on an end shared with a neighbour is
    /// left out when the neighbour is at least as close to the grain, so the grain meets the
    /// root's surface once ([`crate::root::capsule_contacts`]). The default since session 12
    /// (its effect on S, +0.15 cell seed spreads over paper-quick: BENCHMARKS.md session 12).
    #[default]
    Union,
    /// The union, with a grain's tangential history handed to the next element with its
    /// contact, so that a grain sliding past a joint keeps its spring as on the union's
    /// continuous surface ([`crate::root::capsule_contacts`]); the union above clears it at
    /// each hand-over, an event whose timing a step resolves (BENCHMARKS.md session 14).
    UnionSliding,
}

impl JointContacts {
    /// The key under `[root]`.
    pub const KEY: &'static str = "joint_contacts";

    /// The name a job file and the growth files use.
    pub fn name(self) -> &'static str {
        match self {
            JointContacts::EachElement => "each_element",
            JointContacts::Union => "union",
            JointContacts::UnionSliding => "union_sliding",
        }
    }
}

impl Default for RootConfig {
    fn default() -> Self {
        RootConfig {
            radius_m: 0.5e-3,
            element_length_m: 1.0e-3,
            growth_rate_m_s: 0.02,
            density_kg_m3: 1000.0,
            kb_n_m: 1.0e-5,
            stiffening_factor: 1000.0,
            joint_stiffness_n_per_m: 1.0e5,
            joint_damping_ratio: 0.5,
            bending_damping_ratio: 0.5,
            friction: 0.4,
            beta: 1.54,
            inertia_scaling: InertiaScaling::default(),
            joint_contacts: JointContacts::default(),
        }
    }
}

impl RootConfig {
    /// Checks every field; `r_min_m` is the smallest outer grain radius (the gap must leave the
    /// inner radii positive).
    pub fn validate(&self, r_min_m: f64) -> Result<()> {
        require_in("root.radius_m", self.radius_m, 1e-6, 1.0)?;
        require_in("root.element_length_m", self.element_length_m, 1e-6, 1.0)?;
        if self.element_length_m < 0.1 * self.radius_m {
            return Err(Error::input(
                "root.element_length_m",
                self.element_length_m,
                format!(
                    "must be >= 0.1 R_r = {:.3e} m: shorter capsules are disks, and the chain would need thousands of elements per grain",
                    0.1 * self.radius_m
                ),
            ));
        }
        require_in("root.growth_rate_m_s", self.growth_rate_m_s, 1e-9, 10.0)?;
        require_positive("root.density_kg_m3", self.density_kg_m3)?;
        require_in("root.kb_n_m", self.kb_n_m, 1e-12, 1e6)?;
        require_in("root.stiffening_factor", self.stiffening_factor, 1.0, 1e9)?;
        require_in(
            "root.joint_stiffness_n_per_m",
            self.joint_stiffness_n_per_m,
            1e-3,
            1e12,
        )?;
        require_in(
            "root.joint_damping_ratio",
            self.joint_damping_ratio,
            0.0,
            1.0,
        )?;
        require_in(
            "root.bending_damping_ratio",
            self.bending_damping_ratio,
            0.0,
            1.0,
        )?;
        require_in("root.friction", self.friction, 0.0, 10.0)?;
        require_in("root.beta", self.beta, 1e-3, 1e3)?;
        let half_gap = self.radius_m / self.beta;
        if half_gap >= r_min_m {
            return Err(Error::input(
                "root.beta",
                self.beta,
                format!(
                    "must exceed R_r / R_min = {:.4}: the gap d_g = 2 R_r/β = {:.3e} m would leave the smallest grain (R = {:.3e} m) no inner radius",
                    self.radius_m / r_min_m,
                    2.0 * half_gap,
                    r_min_m
                ),
            ));
        }
        match &self.inertia_scaling {
            InertiaScaling::Factor(f) => require_in("root.inertia_scaling", *f, 1.0, 1e12)?,
            InertiaScaling::AutoTimes(f) => {
                require_in("root.inertia_scaling.auto_times", *f, 1e-6, 1e6)?
            }
            InertiaScaling::Auto => {}
        }
        Ok(())
    }

    /// Gap d_g = 2 R_r / β, m.
    pub fn gap_m(&self) -> f64 {
        2.0 * self.radius_m / self.beta
    }

    /// Unscaled mass of an element, kg.
    pub fn element_mass(&self) -> f64 {
        self.density_kg_m3
            * std::f64::consts::PI
            * self.radius_m
            * self.radius_m
            * self.element_length_m
    }

    /// Unscaled moment of inertia of an element about its centre, kg m²: a cylinder of length
    /// ℓ_r and radius R_r rotating about a transverse axis, m (ℓ_r²/12 + R_r²/4).
    pub fn element_inertia(&self) -> f64 {
        let l = self.element_length_m;
        let r = self.radius_m;
        self.element_mass() * (l * l / 12.0 + r * r / 4.0)
    }

    /// The grain-root contact law: the soil's law with the root's friction.
    pub fn contact_law(&self, soil_law: &ContactLaw) -> ContactLaw {
        ContactLaw {
            friction: self.friction,
            ..*soil_law
        }
    }
}
