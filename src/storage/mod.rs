//! HDF5 files (layout in data_schema.md), crash-safe writing, and LAMMPS data import.

pub mod atomic;
pub mod checksum;
pub mod h5util;
pub mod lammps;
pub mod outputs;
pub mod packing_file;
pub mod root_file;
pub mod soil_file;

pub use soil_file::{Attrs, SCHEMA_VERSION, Value};
