//! XDMF sidecars `growth.xmf` (XDMF 2) and `growth.xdmf` (XDMF 3) beside a run's `growth.h5`, for
//! ParaView (the classic "Xdmf Reader" and the Xdmf3 readers).
//!
//! One temporal collection `growth`; each time step is a spatial collection of two grids that
//! share that time:
//! - `grains`: polyvertex on a hyperslab of /grain_frames/position (XY), with the frame's
//!   velocity (2-component vector) and contact_force, and the constant radius and inner_radius
//!   of /grains, all read from the HDF5 file (no copy);
//! - `root`: the root frame of the same time, each element a 2-node polyline from its base to
//!   its end point, cell attribute `element`. Root frames are ragged (the root grows), so their
//!   coordinates are inline XML (a few kB per frame).
//!
//! Two files with the same content: `growth.xmf` in XDMF 2 for the classic reader and
//! `growth.xdmf` in XDMF 3 for the Xdmf3 readers (they differ only in how a frame of a T×N
//! dataset is addressed; each dialect crashes or fails in the other reader).
//!
//! The steps are the grain frames. A file without grain frames (`grain_frame_every = 0`, or
//! written before they existed) gets one step per root frame with the root only, and the final
//! /grains state in the last step. Times increase strictly: the classic reader drops the time
//! series otherwise.

use crate::error::Result;
use crate::storage::h5util::{read_attr_u64, read_flat, read_vec2};
use std::fmt::Write as _;
use std::path::Path;

/// What a growth file holds for the sidecar.
struct Frames {
    /// Per root frame: time, and the rows of its elements in base/end.
    root_time: Vec<f64>,
    offset: Vec<u64>,
    base: Vec<[f64; 2]>,
    end: Vec<[f64; 2]>,
    /// Per grain frame: the root frame it goes with.
    grain_root_frame: Vec<u64>,
    grain_count: usize,
}

impl Frames {
    fn read(f: &hdf5::File) -> Result<Frames> {
        let grains = f.group("grains")?;
        let grain_count = read_attr_u64(&grains, "count")? as usize;
        let fr = f.group("root/frames")?;
        let root_time: Vec<f64> = read_flat(&fr, "time", &[usize::MAX])?;
        let offset: Vec<u64> = read_flat(&fr, "offset", &[root_time.len() + 1])?;
        let total = *offset.last().unwrap_or(&0) as usize;
        let grain_root_frame = match f.group("grain_frames") {
            Ok(g) => read_flat(&g, "root_frame", &[usize::MAX])?,
            Err(_) => Vec::new(),
        };
        Ok(Frames {
            base: read_vec2(&fr, "base", total)?,
            end: read_vec2(&fr, "end", total)?,
            root_time,
            offset,
            grain_root_frame,
            grain_count,
        })
    }

    /// The time steps: (root frame, grain frame if any), times strictly increasing.
    fn steps(&self) -> Vec<(usize, Option<usize>)> {
        let all: Vec<(usize, Option<usize>)> = if self.grain_root_frame.is_empty() {
            (0..self.root_time.len()).map(|k| (k, None)).collect()
        } else {
            (self.grain_root_frame.iter().enumerate())
                .map(|(g, &k)| (k as usize, Some(g)))
                .collect()
        };
        let mut steps: Vec<(usize, Option<usize>)> = Vec::new();
        for s in all {
            let t = self.root_time[s.0];
            if steps.last().is_none_or(|l| self.root_time[l.0] < t) {
                steps.push(s);
            }
        }
        steps
    }
}

fn root_grid(base: &[[f64; 2]], end: &[[f64; 2]]) -> String {
    let n = base.len();
    let mut s = String::new();
    let _ = writeln!(s, "        <Grid Name=\"root\" GridType=\"Uniform\">");
    let _ = writeln!(
        s,
        "          <Topology TopologyType=\"Polyline\" NodesPerElement=\"2\" NumberOfElements=\"{n}\">"
    );
    let _ = write!(
        s,
        "            <DataItem Format=\"XML\" DataType=\"Int\" Dimensions=\"{n} 2\">"
    );
    for k in 0..n {
        let _ = write!(s, "{} {} ", 2 * k, 2 * k + 1);
    }
    s.push_str("</DataItem>\n          </Topology>\n");
    let _ = writeln!(s, "          <Geometry GeometryType=\"XY\">");
    let _ = write!(
        s,
        "            <DataItem Format=\"XML\" DataType=\"Float\" Precision=\"8\" Dimensions=\"{} 2\">",
        2 * n
    );
    for k in 0..n {
        let _ = write!(
            s,
            "{:e} {:e} {:e} {:e} ",
            base[k][0], base[k][1], end[k][0], end[k][1]
        );
    }
    s.push_str("</DataItem>\n          </Geometry>\n");
    let _ = writeln!(
        s,
        "          <Attribute Name=\"element\" AttributeType=\"Scalar\" Center=\"Cell\">"
    );
    let _ = write!(
        s,
        "            <DataItem Format=\"XML\" DataType=\"Int\" Dimensions=\"{n}\">"
    );
    for k in 0..n {
        let _ = write!(s, "{k} ");
    }
    s.push_str("</DataItem>\n          </Attribute>\n        </Grid>\n");
    s
}

/// A reference to a whole dataset of `h5_name`.
fn whole(h5_name: &str, path: &str, dims: &str) -> String {
    format!(
        "<DataItem Format=\"HDF\" DataType=\"Float\" Precision=\"8\" Dimensions=\"{dims}\">{h5_name}:{path}</DataItem>"
    )
}

/// The two dialects: ParaView's classic "Xdmf Reader" takes XDMF 2 `HyperSlab` items, its
/// Xdmf3 readers crash on those and take `path|start:stride:count:dims` instead.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dialect {
    /// XDMF 2 (`growth.xmf`, classic reader).
    Xdmf2,
    /// XDMF 3 (`growth.xdmf`, Xdmf3ReaderS / Xdmf3ReaderT).
    Xdmf3,
}

/// Frame `frame` of a T×N(×2) dataset: a hyperslab (start, stride, count per axis).
fn slab(
    dialect: Dialect,
    h5_name: &str,
    path: &str,
    frame: usize,
    frames: usize,
    n: usize,
    vec2: bool,
) -> String {
    let (dims, full, start, stride, count) = if vec2 {
        (
            format!("{n} 2"),
            format!("{frames} {n} 2"),
            format!("{frame} 0 0"),
            "1 1 1",
            format!("1 {n} 2"),
        )
    } else {
        (
            format!("{n}"),
            format!("{frames} {n}"),
            format!("{frame} 0"),
            "1 1",
            format!("1 {n}"),
        )
    };
    if dialect == Dialect::Xdmf3 {
        return whole(
            h5_name,
            &format!("{path}|{start}:{stride}:{count}:{full}"),
            &dims,
        );
    }
    let rank = if vec2 { 3 } else { 2 };
    format!(
        "<DataItem ItemType=\"HyperSlab\" Type=\"HyperSlab\" DataType=\"Float\" Precision=\"8\" Dimensions=\"{dims}\"><DataItem Format=\"XML\" DataType=\"Int\" Dimensions=\"3 {rank}\">{start} {stride} {count}</DataItem>{}</DataItem>",
        whole(h5_name, path, &full)
    )
}

/// The `grains` grid of grain frame `frame` (None: the final state in /grains).
fn grains_grid(d: Dialect, h5_name: &str, n: usize, frame: Option<(usize, usize)>) -> String {
    let pick = |name: &str, vec2: bool| match frame {
        Some((k, frames)) => slab(
            d,
            h5_name,
            &format!("/grain_frames/{name}"),
            k,
            frames,
            n,
            vec2,
        ),
        None => whole(
            h5_name,
            &format!("/grains/{name}"),
            &if vec2 {
                format!("{n} 2")
            } else {
                format!("{n}")
            },
        ),
    };
    let mut s = String::new();
    let _ = writeln!(s, "        <Grid Name=\"grains\" GridType=\"Uniform\">");
    let _ = writeln!(
        s,
        "          <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{n}\" NodesPerElement=\"1\"/>"
    );
    let _ = writeln!(
        s,
        "          <Geometry GeometryType=\"XY\">{}</Geometry>",
        pick("position", true)
    );
    let mut attrs = vec![
        (
            "radius",
            "Scalar",
            whole(h5_name, "/grains/radius", &n.to_string()),
        ),
        (
            "inner_radius",
            "Scalar",
            whole(h5_name, "/grains/inner_radius", &n.to_string()),
        ),
        ("velocity", "Vector", pick("velocity", true)),
    ];
    if frame.is_some() {
        attrs.push(("contact_force", "Scalar", pick("contact_force", false)));
    }
    for (name, kind, item) in attrs {
        let _ = writeln!(
            s,
            "          <Attribute Name=\"{name}\" AttributeType=\"{kind}\" Center=\"Node\">{item}</Attribute>"
        );
    }
    s.push_str("        </Grid>\n");
    s
}

/// The sidecar text for the growth file `h5_name` (a name relative to the sidecar).
pub fn growth_xdmf_text(h5: &Path, h5_name: &str, d: Dialect) -> Result<String> {
    let f = hdf5::File::open(h5)?;
    let fr = Frames::read(&f)?;
    let n = fr.grain_count;
    let steps = fr.steps();
    let version = match d {
        Dialect::Xdmf2 => "2.0",
        Dialect::Xdmf3 => "3.0",
    };
    let mut s = format!(
        "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"{version}\">\n  <Domain>\n"
    );
    s.push_str("    <Grid Name=\"growth\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    for (i, &(k, g)) in steps.iter().enumerate() {
        let _ = writeln!(
            s,
            "      <Grid Name=\"step_{i}\" GridType=\"Collection\" CollectionType=\"Spatial\">"
        );
        let _ = writeln!(s, "        <Time Value=\"{:e}\"/>", fr.root_time[k]);
        let last = i + 1 == steps.len();
        match g {
            Some(g) => s.push_str(&grains_grid(
                d,
                h5_name,
                n,
                Some((g, fr.grain_root_frame.len())),
            )),
            None if last => s.push_str(&grains_grid(d, h5_name, n, None)),
            None => {}
        }
        let (a, b) = (fr.offset[k] as usize, fr.offset[k + 1] as usize);
        s.push_str(&root_grid(&fr.base[a..b], &fr.end[a..b]));
        s.push_str("      </Grid>\n");
    }
    s.push_str("    </Grid>\n  </Domain>\n</Xdmf>\n");
    Ok(s)
}

/// Writes `run_dir/growth.xmf` for `run_dir/growth.h5` (no-op when there is no growth file).
pub fn write_growth_xdmf(run_dir: &Path) -> Result<()> {
    let h5 = run_dir.join("growth.h5");
    if !h5.exists() {
        return Ok(());
    }
    write_sidecar(&h5).map(|_| ())
}

/// Writes the sidecars `NAME.xmf` (XDMF 2) and `NAME.xdmf` (XDMF 3) beside the growth file
/// `NAME.h5`; returns the first's path.
pub fn write_sidecar(h5: &Path) -> Result<std::path::PathBuf> {
    let name = h5
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    for (d, ext) in [(Dialect::Xdmf2, "xmf"), (Dialect::Xdmf3, "xdmf")] {
        let text = growth_xdmf_text(h5, &name, d)?;
        crate::storage::atomic::write_text(&h5.with_extension(ext), &text)?;
    }
    Ok(h5.with_extension("xmf"))
}
