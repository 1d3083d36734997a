//! Generic storage: it knows no scene (scenes persist themselves through these helpers).
//! Layout of every file in data_schema.md.
//!
//! - [`h5util`]: typed attribute and dataset helpers.
//! - [`soil_file`]: the file header, soil state (grains, contacts, walls, physics), checked open.
//! - [`packing_file`]: a settled soil with its provenance and results.
//! - [`root_file`]: the root chain's parameters and exact state.
//! - [`atomic`]: the one crash-safe writer; [`checksum`]: file checksums; [`outputs`]: output
//!   paths that never replace an input.
//! - [`lammps`]: LAMMPS data import; [`child`]: child processes without HDF5's open files.
//! - [`table`]: column tables (name, unit, description, getter) and their one writer.
//! - [`toml_text`]: TOML input into typed configurations, errors naming the failing key.

pub mod atomic;
pub mod checksum;
pub mod child;
pub mod h5util;
pub mod lammps;
pub mod outputs;
pub mod packing_file;
pub mod root_file;
pub mod soil_file;
pub mod table;
pub mod toml_text;

pub use soil_file::{Attrs, SCHEMA_VERSION, Value};
