//! Scenes: each composes only the parts it needs (a deposit has no root; a scene file without
//! walls has no wall arrays; a penetration test has no growth).

pub mod deposit;
pub mod grow;
pub mod imported;
pub mod packing_fraction;
pub mod penetrate;
pub mod results;
pub mod scene_file;
pub mod size_distribution;
pub mod soil_setup;
pub mod study;
