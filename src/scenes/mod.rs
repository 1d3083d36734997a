//! Scenes: each composes only the parts it needs (a deposit has no root; a scene file without
//! walls has no wall arrays; a penetration test has no growth).
//!
//! - [`driver`]: the [`driver::Scene`] trait (step, check, done, progress, persisted state) and
//!   the one loop that advances any scene, checks on absolute step multiples and checkpoints.
//! - [`deposit`], [`penetrate`], [`grow`]: the three scenes of an ensemble; `penetrate::file` and
//!   `grow::file` write and read their result files (which double as checkpoints).
//! - [`scene_file`]: explicit scenes from TOML (`rootdem simulate`); [`imported`]: soils from
//!   LAMMPS data; [`overlaps`]: user-given grains checked before they run; [`soil_setup`]: a
//!   packing loaded for a root scene.
//! - [`size_distribution`], [`packing_fraction`]: grain sizes and Φ in a window.
//! - [`results`]: the `/results` and `/run` attributes of result files.
//! - [`warning`]: warnings a finished scene's results carry.
//! - [`baseline`]: what a stored text's silence means, whatever the current defaults.

pub mod baseline;
pub mod deposit;
pub mod driver;
pub mod grow;
pub mod imported;
pub mod overlaps;
pub mod packing_fraction;
pub mod penetrate;
pub mod results;
pub mod scene_file;
pub mod size_distribution;
pub mod soil_setup;
pub mod warning;

#[cfg(test)]
mod tests {
    use super::deposit::DepositConfig;
    use super::grow::GrowConfig;
    use super::penetrate::PenetrateConfig;
    use super::scene_file::SceneFile;

    const STEPPING: &str = "dt_s = 2e-7\ndt_safety = 0.2\n[monitor]\ncheck_interval_steps = 7\n";

    /// Every scene config reads `dt_s`, `dt_safety` and `[monitor]` from its own table into its
    /// flattened `Stepping`, and still refuses unknown keys.
    #[test]
    fn stepping_keys_sit_in_each_scene_table() {
        let steps = [
            toml::from_str::<DepositConfig>(STEPPING).unwrap().stepping,
            toml::from_str::<GrowConfig>(STEPPING).unwrap().stepping,
            toml::from_str::<PenetrateConfig>(STEPPING)
                .unwrap()
                .stepping,
            toml::from_str::<SceneFile>(&format!("duration_s = 1.0\n{STEPPING}"))
                .unwrap()
                .stepping,
        ];
        for s in steps {
            assert_eq!(s.dt_s, Some(2e-7));
            assert_eq!(s.dt_safety, 0.2);
            assert_eq!(s.monitor.check_interval_steps, 7);
            assert_eq!(s.monitor.max_speed_m_s, 20.0);
        }
        for bad in ["dt_sx = 1.0", "[monitor]\nmax_speed = 1.0"] {
            let e = toml::from_str::<GrowConfig>(bad).unwrap_err().to_string();
            assert!(e.contains("unknown field"), "{bad}: {e}");
        }
    }

    /// The struct-level defaults are what an empty table gives.
    #[test]
    fn defaults_equal_an_empty_table() {
        assert_eq!(
            toml::from_str::<DepositConfig>("").unwrap(),
            DepositConfig::default()
        );
        assert_eq!(
            toml::from_str::<GrowConfig>("").unwrap(),
            GrowConfig::default()
        );
        assert_eq!(
            toml::from_str::<PenetrateConfig>("").unwrap(),
            PenetrateConfig::default()
        );
    }
}
