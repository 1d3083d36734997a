//! Column tables: a record type lists its columns once (name, unit, description, getter), and
//! one writer turns a slice of records into a group of 1-D datasets (what h5py / pandas read
//! as a table). The aggregate's and the study's tables are written this way, and every CSV goes
//! through [`csv_text`].

use super::h5util::{dataset, dataset_f64, dataset_str};
use crate::error::{Error, Result};
use hdf5::Group;

/// How a column reads its value from a record.
pub enum Get<T> {
    F64(Box<dyn Fn(&T) -> f64>),
    U64(Box<dyn Fn(&T) -> u64>),
    Str(Box<dyn Fn(&T) -> String>),
}

/// One column of a table of `T`.
pub struct Column<T> {
    pub name: String,
    /// Unit of the values ("1" for counts, names and dimensionless numbers).
    pub unit: &'static str,
    pub description: String,
    pub get: Get<T>,
}

impl<T> Column<T> {
    /// A float column with its unit.
    pub fn f64(
        name: impl Into<String>,
        unit: &'static str,
        description: impl Into<String>,
        get: impl Fn(&T) -> f64 + 'static,
    ) -> Self {
        Column {
            name: name.into(),
            unit,
            description: description.into(),
            get: Get::F64(Box::new(get)),
        }
    }

    /// An integer column (counts, seeds, flags; unit "1").
    pub fn u64(
        name: impl Into<String>,
        description: impl Into<String>,
        get: impl Fn(&T) -> u64 + 'static,
    ) -> Self {
        Column {
            name: name.into(),
            unit: "1",
            description: description.into(),
            get: Get::U64(Box::new(get)),
        }
    }

    /// A string column (ids, protocols, reasons; unit "1").
    pub fn str(
        name: impl Into<String>,
        description: impl Into<String>,
        get: impl Fn(&T) -> String + 'static,
    ) -> Self {
        Column {
            name: name.into(),
            unit: "1",
            description: description.into(),
            get: Get::Str(Box::new(get)),
        }
    }

    /// Writes this column of `rows` as the dataset `g/name`.
    pub fn write(&self, g: &Group, rows: &[T]) -> Result<()> {
        let (name, desc) = (self.name.as_str(), self.description.as_str());
        match &self.get {
            Get::F64(f) => {
                let v: Vec<f64> = rows.iter().map(f).collect();
                dataset_f64(g, name, &v, self.unit, desc)
            }
            Get::U64(f) => {
                let v: Vec<u64> = rows.iter().map(f).collect();
                dataset(g, name, &[v.len()], &v, self.unit, desc)
            }
            Get::Str(f) => {
                let v: Vec<String> = rows.iter().map(f).collect();
                dataset_str(g, name, &v, desc)
            }
        }
    }
}

/// A record type with a column table.
pub trait Table: Sized {
    /// The columns, in file order.
    fn columns() -> Vec<Column<Self>>;
}

/// Writes `rows` into `g`, one dataset per column of `T`'s table.
pub fn write_table<T: Table>(g: &Group, rows: &[T]) -> Result<()> {
    write_columns(g, rows, &T::columns())
}

/// Writes `rows` into `g`, one dataset per column of `cols`.
pub fn write_columns<T>(g: &Group, rows: &[T], cols: &[Column<T>]) -> Result<()> {
    cols.iter().try_for_each(|c| c.write(g, rows))
}

/// CSV text through the `csv` crate (RFC 4180 quoting), after `preamble` (comment lines, or
/// empty); `what` names the table in errors.
pub fn csv_text(
    what: &str,
    preamble: &str,
    rows: impl IntoIterator<Item = Vec<String>>,
) -> Result<String> {
    let err = |e: String| Error::Other(format!("{what}: {e}"));
    let mut w = csv::Writer::from_writer(preamble.as_bytes().to_vec());
    for r in rows {
        w.write_record(&r).map_err(|e| err(e.to_string()))?;
    }
    let bytes = w.into_inner().map_err(|e| err(e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| err(e.to_string()))
}
