//! Content checksums of HDF5 files: every file rootdem writes carries, as the root attribute
//! [`ATTR`], a 64-bit FNV-1a checksum of all its datasets (path, shape, values) and attributes
//! (path, name, value), walked in name order, values as little-endian bytes. The crash-safe
//! writer seals each file before it is renamed into place; loading re-computes it. FNV-1a changes
//! on any single changed byte (each step is a bijection of the state), which is what a flipped
//! bit or a torn sector is; it is not a defence against deliberate forgery.

use crate::error::{Error, Result};
use hdf5::types::{FloatSize, IntSize, TypeDescriptor, VarLenAscii, VarLenUnicode};
use hdf5::{Attribute, Container, Group};
use std::path::Path;

/// Root attribute holding the checksum (u64).
pub const ATTR: &str = "checksum_fnv1a64";

/// 64-bit FNV-1a of `bytes`: a small, stable, dependency-free hash, also for run ids, the physics
/// hash and bootstrap seeds.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h = Fnv::new();
    h.bytes(bytes);
    h.0
}

/// Streaming 64-bit FNV-1a.
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf29ce484222325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x100000001b3);
        }
    }
    /// A length-prefixed field, so that concatenations cannot collide.
    fn field(&mut self, b: &[u8]) {
        self.bytes(&(b.len() as u64).to_le_bytes());
        self.bytes(b);
    }
}

/// The value bytes of a dataset or attribute, little-endian, by its stored type.
fn value_bytes(c: &Container) -> Result<Vec<u8>> {
    if c.shape().contains(&0) {
        return Ok(Vec::new());
    }
    fn le<T: hdf5::H5Type, const N: usize>(
        c: &Container,
        f: impl Fn(&T) -> [u8; N],
    ) -> Result<Vec<u8>> {
        Ok(c.read_raw::<T>()?.iter().flat_map(f).collect())
    }
    let desc = c.dtype()?.to_descriptor()?;
    Ok(match desc {
        TypeDescriptor::Float(FloatSize::U8) => le::<f64, 8>(c, |x| x.to_le_bytes())?,
        TypeDescriptor::Float(FloatSize::U4) => le::<f32, 4>(c, |x| x.to_le_bytes())?,
        TypeDescriptor::Unsigned(IntSize::U8) => le::<u64, 8>(c, |x| x.to_le_bytes())?,
        TypeDescriptor::Unsigned(IntSize::U4) => le::<u32, 4>(c, |x| x.to_le_bytes())?,
        TypeDescriptor::Unsigned(IntSize::U2) => le::<u16, 2>(c, |x| x.to_le_bytes())?,
        TypeDescriptor::Unsigned(IntSize::U1) => le::<u8, 1>(c, |x| [*x])?,
        TypeDescriptor::Integer(IntSize::U8) => le::<i64, 8>(c, |x| x.to_le_bytes())?,
        TypeDescriptor::Integer(IntSize::U4) => le::<i32, 4>(c, |x| x.to_le_bytes())?,
        TypeDescriptor::Integer(IntSize::U2) => le::<i16, 2>(c, |x| x.to_le_bytes())?,
        TypeDescriptor::Integer(IntSize::U1) => le::<i8, 1>(c, |x| [*x as u8])?,
        TypeDescriptor::Boolean => le::<bool, 1>(c, |x| [*x as u8])?,
        TypeDescriptor::VarLenUnicode => {
            let v = c.read_raw::<VarLenUnicode>()?;
            strings(v.iter().map(|s| s.as_str()))
        }
        TypeDescriptor::VarLenAscii => {
            let v = c.read_raw::<VarLenAscii>()?;
            strings(v.iter().map(|s| s.as_str()))
        }
        other => {
            return Err(Error::Other(format!(
                "checksum: unsupported HDF5 type {other:?}"
            )));
        }
    })
}

fn strings<'a>(it: impl Iterator<Item = &'a str>) -> Vec<u8> {
    let mut out = Vec::new();
    for s in it {
        out.extend((s.len() as u64).to_le_bytes());
        out.extend(s.as_bytes());
    }
    out
}

fn container(h: &mut Fnv, kind: &[u8], path: &str, c: &Container) -> Result<()> {
    h.field(kind);
    h.field(path.as_bytes());
    let shape: Vec<u8> = c
        .shape()
        .iter()
        .flat_map(|&n| (n as u64).to_le_bytes())
        .collect();
    h.field(&shape);
    h.field(&value_bytes(c)?);
    Ok(())
}

fn attributes(
    h: &mut Fnv,
    path: &str,
    names: Vec<String>,
    get: impl Fn(&str) -> hdf5::Result<Attribute>,
) -> Result<()> {
    let mut names = names;
    names.sort();
    for n in names
        .iter()
        .filter(|n| !(path == "/" && n.as_str() == ATTR))
    {
        let a = get(n)?;
        container(h, b"attribute", &format!("{path}@{n}"), &a)?;
    }
    Ok(())
}

fn walk(h: &mut Fnv, g: &Group, path: &str) -> Result<()> {
    attributes(h, path, g.attr_names()?, |n| g.attr(n))?;
    let mut members = g.member_names()?;
    members.sort();
    for name in members {
        let full = if path == "/" {
            format!("/{name}")
        } else {
            format!("{path}/{name}")
        };
        if let Ok(sub) = g.group(&name) {
            walk(h, &sub, &full)?;
        } else if let Ok(ds) = g.dataset(&name) {
            container(h, b"dataset", &full, &ds)?;
            attributes(h, &full, ds.attr_names()?, |n| ds.attr(n))?;
        }
    }
    Ok(())
}

/// The checksum of everything in `file` but the checksum attribute itself.
pub fn compute(file: &hdf5::File) -> Result<u64> {
    let mut h = Fnv::new();
    walk(&mut h, file, "/")?;
    Ok(h.0)
}

/// Writes the checksum attribute (the last thing written into a file).
pub fn seal(file: &hdf5::File) -> Result<()> {
    let sum = compute(file)?;
    if super::h5util::has_attr(file, ATTR) {
        file.delete_attr(ATTR)?;
    }
    super::h5util::attr_u64(file, ATTR, sum)
}

/// The recorded checksum, if the file has one.
pub fn recorded(file: &hdf5::File) -> Option<u64> {
    super::h5util::read_attr_u64(file, ATTR).ok()
}

/// Re-computes the checksum of `file` (at `path`) and compares it with the recorded one. A file
/// without a checksum is refused (it was not sealed: not written by this program's writer).
pub fn verify(file: &hdf5::File, path: &Path) -> Result<u64> {
    let shown = path.display().to_string();
    let Some(want) = recorded(file) else {
        return Err(Error::bad_file(
            &shown,
            format!("no {ATTR} attribute (unsealed file)"),
        ));
    };
    let got =
        compute(file).map_err(|e| Error::bad_file(&shown, format!("unreadable data: {e}")))?;
    if got != want {
        return Err(Error::bad_file(
            &shown,
            format!("corrupt: checksum of its data {got:016x}, recorded {want:016x}"),
        ));
    }
    Ok(want)
}

#[cfg(test)]
mod tests {
    /// The published FNV-1a 64 test vectors (Fowler, Noll, Vo): "", "a", "foobar".
    #[test]
    fn fnv1a_gives_the_published_vectors() {
        assert_eq!(super::fnv1a(b""), 0xcbf29ce484222325);
        assert_eq!(super::fnv1a(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(super::fnv1a(b"foobar"), 0x85944171f73967e8);
    }
}
