//! Small helpers over the hdf5 crate: datasets and attributes that always carry units.

use crate::error::{Error, Result};
use hdf5::types::VarLenUnicode;
use hdf5::{Group, Location};

/// Writes a string attribute.
pub fn attr_str(loc: &Location, name: &str, value: &str) -> Result<()> {
    let v: VarLenUnicode = value
        .parse()
        .map_err(|e| Error::Other(format!("attribute {name}: {e}")))?;
    loc.new_attr::<VarLenUnicode>()
        .shape(())
        .create(name)?
        .write_scalar(&v)?;
    Ok(())
}

/// Writes an f64 attribute and, beside it, `<name>_units`... no: units live in the name
/// (`_m`, `_s`, `_n_per_m`) for attributes, so one call writes one attribute.
pub fn attr_f64(loc: &Location, name: &str, value: f64) -> Result<()> {
    loc.new_attr::<f64>()
        .shape(())
        .create(name)?
        .write_scalar(&value)?;
    Ok(())
}

/// Writes a u64 attribute.
pub fn attr_u64(loc: &Location, name: &str, value: u64) -> Result<()> {
    loc.new_attr::<u64>()
        .shape(())
        .create(name)?
        .write_scalar(&value)?;
    Ok(())
}

/// Reads a string attribute.
pub fn read_attr_str(loc: &Location, name: &str) -> Result<String> {
    let v: VarLenUnicode = loc.attr(name)?.read_scalar()?;
    Ok(v.as_str().to_string())
}

/// Reads an f64 attribute.
pub fn read_attr_f64(loc: &Location, name: &str) -> Result<f64> {
    Ok(loc.attr(name)?.read_scalar::<f64>()?)
}

/// Reads a u64 attribute.
pub fn read_attr_u64(loc: &Location, name: &str) -> Result<u64> {
    Ok(loc.attr(name)?.read_scalar::<u64>()?)
}

/// True if the attribute exists.
pub fn has_attr(loc: &Location, name: &str) -> bool {
    loc.attr_names()
        .map(|n| n.iter().any(|a| a == name))
        .unwrap_or(false)
}

/// Writes a dataset of shape `shape` from flat row-major `data`, with `units` and `description`.
pub fn dataset<T: hdf5::H5Type>(
    group: &Group,
    name: &str,
    shape: &[usize],
    data: &[T],
    units: &str,
    description: &str,
) -> Result<()> {
    let ds = group
        .new_dataset::<T>()
        .shape(shape.to_vec())
        .create(name)?;
    if !data.is_empty() {
        ds.write_raw(data)?;
    }
    attr_str(&ds, "units", units)?;
    attr_str(&ds, "description", description)?;
    Ok(())
}

/// Writes a 1-D dataset of strings (unit "1"), as pandas and h5py read them.
pub fn dataset_str(group: &Group, name: &str, data: &[String], description: &str) -> Result<()> {
    let v = unicode(name, data)?;
    dataset(group, name, &[v.len()], &v, "1", description)
}

/// Writes a 1-D array attribute (a list that is no table column).
pub fn attr_array<T: hdf5::H5Type>(loc: &Location, name: &str, data: &[T]) -> Result<()> {
    let a = loc.new_attr::<T>().shape([data.len()]).create(name)?;
    if !data.is_empty() {
        a.write_raw(data)?;
    }
    Ok(())
}

/// Writes a 1-D array attribute of strings.
pub fn attr_strings(loc: &Location, name: &str, data: &[String]) -> Result<()> {
    attr_array(loc, name, &unicode(name, data)?)
}

/// Reads a 1-D array attribute.
pub fn read_attr_array<T: hdf5::H5Type>(loc: &Location, name: &str) -> Result<Vec<T>> {
    let a = loc
        .attr(name)
        .map_err(|_| Error::Other(format!("missing attribute {}@{name}", loc.name())))?;
    if a.size() == 0 {
        return Ok(Vec::new());
    }
    Ok(a.read_raw::<T>()?)
}

/// Reads a 1-D array attribute of strings.
pub fn read_attr_strings(loc: &Location, name: &str) -> Result<Vec<String>> {
    let v: Vec<VarLenUnicode> = read_attr_array(loc, name)?;
    Ok(v.iter().map(|x| x.as_str().to_string()).collect())
}

/// Reads a 1-D dataset of strings.
pub fn read_strings(group: &Group, name: &str) -> Result<Vec<String>> {
    let v: Vec<VarLenUnicode> = read_flat(group, name, &[usize::MAX])?;
    Ok(v.iter().map(|x| x.as_str().to_string()).collect())
}

fn unicode(name: &str, data: &[String]) -> Result<Vec<VarLenUnicode>> {
    data.iter()
        .map(|x| x.parse().map_err(|e| Error::Other(format!("{name}: {e}"))))
        .collect()
}

/// Writes an N×2 dataset of vectors.
pub fn dataset_vec2(
    group: &Group,
    name: &str,
    data: &[[f64; 2]],
    units: &str,
    description: &str,
) -> Result<()> {
    let flat: Vec<f64> = data.iter().flat_map(|v| v.iter().copied()).collect();
    dataset(group, name, &[data.len(), 2], &flat, units, description)
}

/// Writes an N dataset of f64.
pub fn dataset_f64(
    group: &Group,
    name: &str,
    data: &[f64],
    units: &str,
    description: &str,
) -> Result<()> {
    dataset(group, name, &[data.len()], data, units, description)
}

/// Reads a dataset as a flat vector, checking its shape against `expect` (usize::MAX = any).
pub fn read_flat<T: hdf5::H5Type>(group: &Group, name: &str, expect: &[usize]) -> Result<Vec<T>> {
    let ds = group
        .dataset(name)
        .map_err(|_| Error::Other(format!("missing dataset {}/{name}", group.name())))?;
    let shape = ds.shape();
    let ok = shape.len() == expect.len()
        && shape
            .iter()
            .zip(expect)
            .all(|(&s, &e)| e == usize::MAX || s == e);
    if !ok {
        return Err(Error::Other(format!(
            "dataset {}/{name} has shape {shape:?}, expected {expect:?}",
            group.name()
        )));
    }
    if shape.contains(&0) {
        return Ok(Vec::new());
    }
    Ok(ds.read_raw::<T>()?)
}

/// Reads an N×2 dataset of vectors with N = `n`.
pub fn read_vec2(group: &Group, name: &str, n: usize) -> Result<Vec<[f64; 2]>> {
    let flat: Vec<f64> = read_flat(group, name, &[n, 2])?;
    Ok(flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
}

/// Reads an N dataset of f64 with N = `n`.
pub fn read_f64(group: &Group, name: &str, n: usize) -> Result<Vec<f64>> {
    read_flat(group, name, &[n])
}
