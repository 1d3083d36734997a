//! Reader for LAMMPS data files of `atom_style sphere` (as written by `write_data`), so packings
//! made elsewhere can be simulated here. Atoms lines: `id type diameter density x y z [ix iy iz]`;
//! an optional `Velocities` section: `id vx vy vz wx wy wz` (ω_z is used). Grains are ordered by id.

use crate::error::{Error, Result};
use std::path::Path;

/// What a LAMMPS data file holds, in SI units (the file must use `units si`).
#[derive(Clone, Debug, Default)]
pub struct LammpsData {
    pub x_bounds: [f64; 2],
    pub y_bounds: [f64; 2],
    pub pos: Vec<[f64; 2]>,
    pub radius: Vec<f64>,
    pub density: Vec<f64>,
    pub vel: Vec<[f64; 2]>,
    pub omega: Vec<f64>,
    /// LAMMPS atom ids, ascending (grain k is atom `ids[k]`), for messages.
    pub ids: Vec<u64>,
}

fn parse_err(path: &Path, line: usize, what: &str) -> Error {
    Error::bad_file(path.display(), format!("line {line}: {what}"))
}

/// Parses a LAMMPS data file.
pub fn read_lammps_data(path: &Path) -> Result<LammpsData> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::bad_file(path.display(), format!("cannot read: {e}")))?;
    let mut natoms: Option<usize> = None;
    let mut out = LammpsData::default();
    let mut atoms: Vec<(u64, [f64; 2], f64, f64)> = Vec::new();
    let mut vels: Vec<(u64, [f64; 2], f64)> = Vec::new();
    // (atom id, line) of every Atoms line, for messages.
    let mut lines: Vec<(u64, usize)> = Vec::new();
    let mut section = "";
    let (mut have_x, mut have_y) = (false, false);
    for (ln, raw) in text.lines().enumerate().skip(1) {
        let ln = ln + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        let first_is_number = words[0].parse::<f64>().is_ok();
        if !first_is_number {
            section = match words[0] {
                "Atoms" => "atoms",
                "Velocities" => "velocities",
                _ => "other",
            };
            continue;
        }
        let nums: Vec<f64> = match words
            .iter()
            .map(|w| w.parse::<f64>())
            .collect::<std::result::Result<_, _>>()
        {
            Ok(v) => v,
            Err(_) if section.is_empty() => Vec::new(),
            Err(_) => return Err(parse_err(path, ln, "expected numbers")),
        };
        match section {
            "" => {
                if words.len() >= 2 && words[1] == "atoms" {
                    natoms = words[0].parse::<usize>().ok();
                } else if words.len() >= 4 && words[2] == "xlo" {
                    out.x_bounds = [
                        words[0].parse().unwrap_or(0.0),
                        words[1].parse().unwrap_or(0.0),
                    ];
                    have_x = true;
                } else if words.len() >= 4 && words[2] == "ylo" {
                    out.y_bounds = [
                        words[0].parse().unwrap_or(0.0),
                        words[1].parse().unwrap_or(0.0),
                    ];
                    have_y = true;
                }
            }
            "atoms" => {
                if nums.len() < 7 {
                    return Err(parse_err(
                        path,
                        ln,
                        "an Atoms line needs id type diameter density x y z",
                    ));
                }
                let d = nums[2];
                if !(d > 0.0 && d.is_finite()) {
                    return Err(parse_err(
                        path,
                        ln,
                        "diameter must be > 0 (point particles are not supported)",
                    ));
                }
                if nums.iter().any(|x| !x.is_finite()) {
                    return Err(parse_err(path, ln, "every number must be finite"));
                }
                if nums[0] < 1.0 || nums[0].fract() != 0.0 {
                    return Err(parse_err(path, ln, "an atom id must be an integer >= 1"));
                }
                atoms.push((nums[0] as u64, [nums[4], nums[5]], 0.5 * d, nums[3]));
                lines.push((nums[0] as u64, ln));
            }
            "velocities" => {
                if nums.len() < 7 {
                    return Err(parse_err(
                        path,
                        ln,
                        "a Velocities line needs id vx vy vz wx wy wz",
                    ));
                }
                vels.push((nums[0] as u64, [nums[1], nums[2]], nums[6]));
            }
            _ => {}
        }
    }
    let Some(n) = natoms else {
        return Err(Error::bad_file(
            path.display(),
            "no 'N atoms' header line: not a LAMMPS data file",
        ));
    };
    if !have_x || !have_y {
        return Err(Error::bad_file(
            path.display(),
            "missing 'xlo xhi' or 'ylo yhi' line",
        ));
    }
    if atoms.len() != n {
        return Err(Error::bad_file(
            path.display(),
            format!(
                "header says {n} atoms, Atoms section has {} (atom_style sphere expected)",
                atoms.len()
            ),
        ));
    }
    for (axis, [lo, hi]) in [("xlo xhi", out.x_bounds), ("ylo yhi", out.y_bounds)] {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(Error::bad_file(
                path.display(),
                format!("box '{lo} {hi} {axis}': lo must be below hi (both finite)"),
            ));
        }
    }
    lines.sort();
    if let Some(w) = lines.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(Error::bad_file(
            path.display(),
            format!(
                "atom id {} appears twice (lines {} and {}): ids must be unique",
                w[0].0, w[0].1, w[1].1
            ),
        ));
    }
    atoms.sort_by_key(|a| a.0);
    vels.sort_by_key(|v| v.0);
    let ([xlo, xhi], [ylo, yhi]) = (out.x_bounds, out.y_bounds);
    for (a, &(_, ln)) in atoms.iter().zip(&lines) {
        let [x, y] = a.1;
        if !(xlo..=xhi).contains(&x) || !(ylo..=yhi).contains(&y) {
            return Err(parse_err(
                path,
                ln,
                &format!(
                    "atom {} at ({x:e}, {y:e}) m lies outside the box [{xlo:e}, {xhi:e}] × [{ylo:e}, {yhi:e}] m",
                    a.0
                ),
            ));
        }
        out.pos.push(a.1);
        out.radius.push(a.2);
        out.density.push(a.3);
        out.ids.push(a.0);
    }
    if vels.len() == n && vels.iter().zip(&atoms).all(|(v, a)| v.0 == a.0) {
        out.vel = vels.iter().map(|v| v.1).collect();
        out.omega = vels.iter().map(|v| v.2).collect();
    } else {
        out.vel = vec![[0.0; 2]; n];
        out.omega = vec![0.0; n];
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_small_file_and_orders_by_id() {
        let dir = std::env::temp_dir().join(format!("rootdem-lmp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("a.data");
        std::fs::write(
            &f,
            "LAMMPS data file\n\n2 atoms\n1 atom types\n\n0 0.1 xlo xhi\n0 0.4 ylo yhi\n-0.001 0.001 zlo zhi\n\nAtoms # sphere\n\n2 1 0.004 2600 0.05 0.01 0 0 0 0\n1 1 0.002 2600 0.01 0.001 0 0 0 0\n\nVelocities\n\n1 0.5 0 0 0 0 3\n2 0 -1 0 0 0 0\n",
        )
        .unwrap();
        let d = read_lammps_data(&f).unwrap();
        assert_eq!(d.pos, vec![[0.01, 0.001], [0.05, 0.01]]);
        assert_eq!(d.radius, vec![0.001, 0.002]);
        assert_eq!(d.vel[0], [0.5, 0.0]);
        assert_eq!(d.omega[0], 3.0);
        assert_eq!(d.x_bounds, [0.0, 0.1]);
        std::fs::write(
            &f,
            "LAMMPS data file\n\n3 atoms\n0 1 xlo xhi\n0 1 ylo yhi\nAtoms\n\n1 1 0.1 1 0 0 0\n",
        )
        .unwrap();
        assert!(read_lammps_data(&f).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
