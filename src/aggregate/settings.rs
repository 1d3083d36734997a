//! The model settings a report states: the job's configuration with the code defaults filled
//! in, so that a reader knows which model made the numbers (contact law, time steps, speeds,
//! the root's inertia scaling and contact model, start depth, lid, sleeping) without opening
//! job.toml or knowing which defaults the program had when it ran.

use crate::engine::timestep::Stepping;
use crate::ensemble::Job;
use crate::error::Result;
use crate::root::params::InertiaScaling;
use crate::scenes::deposit::Sides;
use crate::scenes::grow::DEFAULT_START_DEPTH_D;

/// One row of the report's settings table.
#[derive(Clone, Debug, PartialEq)]
pub struct SettingRow {
    /// What the setting is, with its unit.
    pub name: &'static str,
    /// Its value as the runs used it.
    pub value: String,
    /// The job file's key for it.
    pub key: &'static str,
}

fn row(name: &'static str, key: &'static str, value: impl Into<String>) -> SettingRow {
    SettingRow {
        name,
        value: value.into(),
        key,
    }
}

/// "dt_safety × dt_crit" or a fixed dt_s.
fn step(s: &Stepping) -> String {
    match s.dt_s {
        Some(dt) => format!("dt = {dt:e} s (fixed)"),
        None => format!("{} × the critical step", s.dt_safety),
    }
}

fn inertia(s: InertiaScaling) -> String {
    match s {
        InertiaScaling::Auto => {
            "auto (the smallest λ ≥ 1 that keeps the root's joints no faster than the soil)".into()
        }
        InertiaScaling::AutoTimes(f) => format!("{f} × auto"),
        InertiaScaling::Factor(l) => format!("λ = {l} (fixed)"),
    }
}

/// The settings of the job's runs: the soil always, the penetration test's with a β, the
/// root's with a K_b (settings other than β and K_b are the same in every cell).
pub fn model_settings(job: &Job) -> Result<Vec<SettingRow>> {
    let d = &job.deposit;
    let c = &d.contact;
    let sides = match d.sides {
        Sides::Periodic => "periodic",
        Sides::Walls => "walls",
    };
    let mut rows = vec![
        row("grains", "deposit.grains", d.grains.to_string()),
        row("side boundaries", "deposit.sides", sides),
        row(
            "grain diameters (m), uniform in area fraction",
            "deposit.d_min_m, d_max_m",
            format!("{} … {}", d.d_min_m, d.d_max_m),
        ),
        row(
            "contact k_n, k_t (N/m)",
            "deposit.contact.kn_n_per_m, kt_n_per_m",
            format!("{:e}, {:e}", c.kn_n_per_m, c.kt_n_per_m),
        ),
        row(
            "friction μ, restitution e, tangential damping ratio",
            "deposit.contact",
            format!(
                "{}, {}, {}",
                c.friction, c.restitution, c.tangential_damping_ratio
            ),
        ),
        row("deposit time step", "deposit.dt_safety", step(&d.stepping)),
    ];
    let (Some(&beta), kb) = (
        job.ensemble.beta.expand().first(),
        job.ensemble.kb_n_m.expand().first().copied(),
    ) else {
        return Ok(rows);
    };
    let p = job.penetrate_config(beta)?;
    rows.push(row(
        "rod push speed (m/s)",
        "penetration.speed_m_s",
        p.speed_m_s.to_string(),
    ));
    rows.push(row(
        "penetration time step",
        "penetration.dt_safety",
        step(&p.stepping),
    ));
    let Some(kb) = kb else {
        return Ok(rows);
    };
    let g = job.grow_config(kb, beta)?;
    let r = &g.root;
    rows.extend([
        row(
            "growth rate v_g (m/s)",
            "root.growth_rate_m_s",
            r.growth_rate_m_s.to_string(),
        ),
        row(
            "element length ℓ_r (m)",
            "root.element_length_m",
            r.element_length_m.to_string(),
        ),
        row(
            "mature joints' stiffening f_s",
            "root.stiffening_factor",
            r.stiffening_factor.to_string(),
        ),
        row(
            "grain-root contacts",
            "root.joint_contacts",
            r.joint_contacts.name(),
        ),
        row(
            "root inertia scaling",
            "root.inertia_scaling",
            inertia(r.inertia_scaling),
        ),
        row("growth time step", "growth.dt_safety", step(&g.stepping)),
        row(
            "start depth below the surface",
            "growth.start_depth_m",
            match g.start_depth_m {
                Some(m) => format!("{m} m"),
                None => format!("{DEFAULT_START_DEPTH_D} ⟨d⟩ (default)"),
            },
        ),
        row(
            "surface lid",
            "growth.surface_lid",
            if g.surface_lid { "on" } else { "off" },
        ),
        row(
            "sleeping grains",
            "growth.sleep.enabled",
            if g.sleep.enabled {
                "on (approximate)"
            } else {
                "off (exact)"
            },
        ),
    ]);
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(rows: &[SettingRow], key: &str) -> String {
        rows.iter()
            .find(|r| r.key == key)
            .map(|r| r.value.clone())
            .unwrap_or_else(|| panic!("no row {key}: {rows:?}"))
    }

    /// The rows say what the job set and, where it is silent, the code defaults.
    #[test]
    fn rows_state_the_job_and_fill_the_defaults() {
        let job = Job::parse(
            "[ensemble]\nseeds = [1]\nprotocols = ['dense']\nbeta = [1.54]\nkb_n_m = [1e-4]\n\
             [deposit]\ngrains = 300\nsides = 'walls'\n[root]\ninertia_scaling = 8.0\n\
             growth_rate_m_s = 0.04\n[growth]\ndt_s = 1e-7\nstart_depth_m = 0.01\n",
        )
        .unwrap();
        let rows = model_settings(&job).unwrap();
        assert_eq!(value(&rows, "deposit.sides"), "walls");
        assert_eq!(value(&rows, "root.inertia_scaling"), "λ = 8 (fixed)");
        assert_eq!(value(&rows, "growth.dt_safety"), "dt = 1e-7 s (fixed)");
        assert_eq!(value(&rows, "growth.start_depth_m"), "0.01 m");
        // The push speed defaults to the root's growth rate; the rest to the code's defaults.
        assert_eq!(value(&rows, "penetration.speed_m_s"), "0.04");
        assert_eq!(value(&rows, "growth.surface_lid"), "off");
        assert_eq!(value(&rows, "root.joint_contacts"), "union");
        assert!(value(&rows, "deposit.contact.kn_n_per_m, kt_n_per_m").starts_with("2e5, "));
        // Without K_b, no root rows; without β, no penetration rows either.
        let h = Job::parse(
            "[ensemble]\nseeds = [1]\nprotocols = ['dense']\nbeta = [1.54]\n[deposit]\ngrains = 300\n",
        )
        .unwrap();
        let rows = model_settings(&h).unwrap();
        assert!(rows.iter().any(|r| r.key == "penetration.speed_m_s"));
        assert!(!rows.iter().any(|r| r.key.starts_with("root.")));
        let p =
            Job::parse("[ensemble]\nseeds = [1]\nprotocols = ['dense']\n[deposit]\ngrains = 300\n")
                .unwrap();
        assert!(
            !model_settings(&p)
                .unwrap()
                .iter()
                .any(|r| r.key.starts_with("penetration"))
        );
    }
}
