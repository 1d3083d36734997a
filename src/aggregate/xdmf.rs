//! XDMF 2 sidecar `growth.xmf` beside a run's `growth.h5`, for ParaView ("Xdmf Reader").
//!
//! - Grid `grains`: the final soil state (the growth file holds only that one), polyvertex
//!   topology on /grains/position (XY), with radius, inner_radius, velocity (2 components) and
//!   angular_velocity read from the HDF5 file (no copy).
//! - Temporal collection `root`: one grid per saved frame of /root/frames and one for the final
//!   state (/root/elements), each element a 2-node polyline from its base to its end point. The
//!   frames are ragged (the root grows), so their coordinates are written inline in the XML
//!   (a few kB per frame) rather than as hyperslabs of the ragged datasets.

use crate::error::Result;
use crate::storage::h5util::{read_attr_u64, read_flat, read_vec2};
use std::fmt::Write as _;
use std::path::Path;

fn segments_grid(name: &str, time: f64, base: &[[f64; 2]], end: &[[f64; 2]]) -> String {
    let n = base.len();
    let mut s = String::new();
    let _ = writeln!(s, "      <Grid Name=\"{name}\" GridType=\"Uniform\">");
    let _ = writeln!(s, "        <Time Value=\"{time:e}\"/>");
    let _ = writeln!(
        s,
        "        <Topology TopologyType=\"Polyline\" NodesPerElement=\"2\" NumberOfElements=\"{n}\">"
    );
    let _ = write!(
        s,
        "          <DataItem Format=\"XML\" DataType=\"Int\" Dimensions=\"{n} 2\">"
    );
    for k in 0..n {
        let _ = write!(s, "{} {} ", 2 * k, 2 * k + 1);
    }
    s.push_str("</DataItem>\n        </Topology>\n");
    let _ = writeln!(s, "        <Geometry GeometryType=\"XY\">");
    let _ = write!(
        s,
        "          <DataItem Format=\"XML\" DataType=\"Float\" Precision=\"8\" Dimensions=\"{} 2\">",
        2 * n
    );
    for k in 0..n {
        let _ = write!(
            s,
            "{:e} {:e} {:e} {:e} ",
            base[k][0], base[k][1], end[k][0], end[k][1]
        );
    }
    s.push_str("</DataItem>\n        </Geometry>\n");
    let _ = writeln!(
        s,
        "        <Attribute Name=\"element\" AttributeType=\"Scalar\" Center=\"Cell\">"
    );
    let _ = write!(
        s,
        "          <DataItem Format=\"XML\" DataType=\"Int\" Dimensions=\"{n}\">"
    );
    for k in 0..n {
        let _ = write!(s, "{k} ");
    }
    s.push_str("</DataItem>\n        </Attribute>\n      </Grid>\n");
    s
}

/// The sidecar text for the growth file `h5_name` (a name relative to the sidecar).
pub fn growth_xdmf_text(h5: &Path, h5_name: &str) -> Result<String> {
    let f = hdf5::File::open(h5)?;
    let grains = f.group("grains")?;
    let n = read_attr_u64(&grains, "count")? as usize;
    let el = f.group("root/elements")?;
    let ne = read_attr_u64(&el, "count")? as usize;
    let base = read_vec2(&el, "base", ne)?;
    let end = read_vec2(&el, "end", ne)?;
    let fr = f.group("root/frames")?;
    let t: Vec<f64> = read_flat(&fr, "time", &[usize::MAX])?;
    let off: Vec<u64> = read_flat(&fr, "offset", &[t.len() + 1])?;
    let total = *off.last().unwrap_or(&0) as usize;
    let fb = read_vec2(&fr, "base", total)?;
    let fe = read_vec2(&fr, "end", total)?;
    let t_final = f
        .group("state")
        .ok()
        .and_then(|s| crate::storage::h5util::read_attr_f64(&s, "time_s").ok())
        .unwrap_or(f64::NAN);

    let mut s = String::from(
        "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n  <Domain>\n",
    );
    let item = |path: &str, dims: &str| {
        format!(
            "<DataItem Format=\"HDF\" DataType=\"Float\" Precision=\"8\" Dimensions=\"{dims}\">{h5_name}:{path}</DataItem>"
        )
    };
    let _ = writeln!(s, "    <Grid Name=\"grains\" GridType=\"Uniform\">");
    let _ = writeln!(s, "      <Time Value=\"{t_final:e}\"/>");
    let _ = writeln!(
        s,
        "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{n}\" NodesPerElement=\"1\"/>"
    );
    let _ = writeln!(
        s,
        "      <Geometry GeometryType=\"XY\">{}</Geometry>",
        item("/grains/position", &format!("{n} 2"))
    );
    for (name, kind, dims) in [
        ("radius", "Scalar", format!("{n}")),
        ("inner_radius", "Scalar", format!("{n}")),
        ("angular_velocity", "Scalar", format!("{n}")),
        ("velocity", "Vector", format!("{n} 2")),
    ] {
        let _ = writeln!(
            s,
            "      <Attribute Name=\"{name}\" AttributeType=\"{kind}\" Center=\"Node\">{}</Attribute>",
            item(&format!("/grains/{name}"), &dims)
        );
    }
    s.push_str("    </Grid>\n");
    s.push_str("    <Grid Name=\"root\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    for (k, &time) in t.iter().enumerate() {
        let (a, b) = (off[k] as usize, off[k + 1] as usize);
        s.push_str(&segments_grid(
            &format!("root_frame_{k}"),
            time,
            &fb[a..b],
            &fe[a..b],
        ));
    }
    s.push_str(&segments_grid("root_final", t_final, &base, &end));
    s.push_str("    </Grid>\n  </Domain>\n</Xdmf>\n");
    Ok(s)
}

/// Writes `run_dir/growth.xmf` for `run_dir/growth.h5` (no-op when there is no growth file).
pub fn write_growth_xdmf(run_dir: &Path) -> Result<()> {
    let h5 = run_dir.join("growth.h5");
    if !h5.exists() {
        return Ok(());
    }
    let text = growth_xdmf_text(&h5, "growth.h5")?;
    crate::storage::atomic::write_text(&run_dir.join("growth.xmf"), &text)
}
