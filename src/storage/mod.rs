//! HDF5 files and foreign formats.
