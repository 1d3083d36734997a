//! Growth files: the soil's final state plus the root and its records (frames, tip forces,
//! energy). A growth file holds everything a growth run reads, so it doubles as the run's
//! checkpoint. Layout in data_schema.md.

use super::{
    EnergyAccount, EnergyLog, GrainFrames, GrowConfig, Growth, RootFrame, StopReason, TipForces,
};
use crate::error::{Error, Result};
use crate::scenes::baseline::{baseline, fill_missing};
use crate::storage::h5util::*;
use crate::storage::root_file::{read_root_state, root_attrs, write_root_state};
use crate::storage::soil_file::{
    Attrs, open_checked, read_soil, write_attrs, write_header, write_soil,
};
use hdf5::{File, Group};
use std::path::Path;

/// Writes a growth run (final or in progress) atomically.
pub fn write_growth(path: &Path, g: &Growth, run: &Attrs, results: &Attrs) -> Result<()> {
    crate::storage::atomic::write_hdf5_atomically(path, |f| {
        write_header(f, "growth")?;
        attr_str(f, "source", "rootdem grow")?;
        fill_growth(f, g, run, results)
    })
}

/// Writes a growth run's groups into an open file (a result file or a checkpoint).
pub fn fill_growth(f: &File, g: &Growth, run: &Attrs, results: &Attrs) -> Result<()> {
    {
        attr_str(
            f,
            "grow_config_toml",
            &toml::to_string(&g.config).map_err(|e| Error::Other(e.to_string()))?,
        )?;
        write_soil(f, &g.soil)?;
        crate::storage::soil_file::write_sleep(f, &g.soil)?;
        let root = f.create_group("root")?;
        write_attrs(&root, &root_attrs(&g.config.root, &g.root))?;
        let el = root.create_group("elements")?;
        write_root_state(&el, &g.root)?;
        write_frames(&root.create_group("frames")?, &g.frames)?;
        let grain_count = g.soil.grains.len();
        write_grain_frames(f, &g.grain_frames, &g.frames, grain_count)?;
        let t = f.create_group("tip_force")?;
        let tf = &g.tip_forces;
        dataset_f64(&t, "time", &tf.time_s, "s", "end of each sample")?;
        dataset_f64(
            &t,
            "grown_length",
            &tf.grown_length_m,
            "m",
            "grown root length at the end of each sample",
        )?;
        dataset_vec2(
            &t,
            "tip",
            &tf.tip,
            "m",
            "tip position at the end of each sample",
        )?;
        dataset_f64(
            &t,
            "axial",
            &tf.axial_n,
            "N",
            "−F·u, the soil's push against growth on the tip element, averaged over the sample",
        )?;
        dataset_f64(
            &t,
            "lateral",
            &tf.lateral_n,
            "N",
            "F·(z × u) on the tip element, averaged over the sample",
        )?;
        dataset_f64(
            &t,
            "accumulator",
            &g.accumulator,
            "N, N, 1",
            "running sums of the open sample (restart state)",
        )?;
        write_energy(&f.create_group("energy")?, &g.energy, &g.energy_account)?;
        let r = f.create_group("run")?;
        write_attrs(&r, run)?;
        attr_f64(&r, "surface_y_m", g.surface_y_m)?;
        attr_f64(&r, "floor_y_m", g.floor_y_m)?;
        attr_f64(&r, "mean_diameter_m", g.mean_diameter_m)?;
        attr_f64(&r, "target_depth_m", g.target_depth_m)?;
        attr_f64(&r, "max_length_m", g.max_length_m)?;
        attr_f64(&r, "start_depth_m", g.surface_y_m - g.root.end(0)[1])?;
        attr_str(&r, "stiffest_mode", &g.stiffest_mode)?;
        attr_u64(&r, "done", g.done as u64)?;
        attr_str(&r, "stop_reason", g.stop_reason.name())?;
        if let Some(y) = g.lid_y_m {
            attr_f64(&r, "lid_y_m", y)?;
        }
        attr_f64(&r, "d_max_m", g.d_max_m)?;
        let res = f.create_group("results")?;
        write_attrs(&res, results)?;
        Ok(())
    }
}

fn write_energy(g: &Group, e: &EnergyLog, acc: &EnergyAccount) -> Result<()> {
    for c in &EnergyLog::COLUMNS {
        dataset_f64(g, c.name, (c.get)(e), c.unit, c.description)?;
    }
    let fields = EnergyAccount::FIELDS;
    let units = fields.map(|f| f.1).join(", ");
    let what = format!(
        "running sums (restart state): {} seen at the monitor checks",
        fields.map(|f| f.0).join(", ")
    );
    dataset_f64(g, "account", &acc.to_array(), &units, &what)?;
    Ok(())
}

/// Reads `/energy`: the first column sets the row count the others must have.
fn read_energy(g: &Group) -> Result<(EnergyLog, EnergyAccount)> {
    let mut log = EnergyLog::default();
    let [first, rest @ ..] = &EnergyLog::COLUMNS;
    *(first.get_mut)(&mut log) = read_flat(g, first.name, &[usize::MAX])?;
    let n = (first.get)(&log).len();
    for c in rest {
        *(c.get_mut)(&mut log) = read_f64(g, c.name, n)?;
    }
    let a = read_f64(g, "account", EnergyAccount::LEN)?;
    let mut acc = [0.0; EnergyAccount::LEN];
    acc.copy_from_slice(&a);
    Ok((log, EnergyAccount::from_array(acc)))
}

fn write_frames(g: &Group, frames: &[RootFrame]) -> Result<()> {
    let mut offsets = vec![0u64];
    let mut center: Vec<[f64; 2]> = Vec::new();
    let (mut angle, mut length, mut kb, mut a0): (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) =
        Default::default();
    for fr in frames {
        center.extend(fr.center.iter().cloned());
        angle.extend(&fr.angle);
        length.extend(&fr.length);
        kb.push(0.0);
        kb.extend(&fr.joint_kb);
        a0.push(std::f64::consts::PI);
        a0.extend(&fr.joint_alpha0);
        offsets.push(offsets.last().unwrap() + fr.angle.len() as u64);
    }
    let base: Vec<[f64; 2]> = center
        .iter()
        .zip(angle.iter().zip(&length))
        .map(|(c, (a, l))| [c[0] - 0.5 * l * a.cos(), c[1] - 0.5 * l * a.sin()])
        .collect();
    let end: Vec<[f64; 2]> = center
        .iter()
        .zip(angle.iter().zip(&length))
        .map(|(c, (a, l))| [c[0] + 0.5 * l * a.cos(), c[1] + 0.5 * l * a.sin()])
        .collect();
    let t: Vec<f64> = frames.iter().map(|f| f.time_s).collect();
    let gl: Vec<f64> = frames.iter().map(|f| f.grown_length_m).collect();
    dataset_f64(g, "time", &t, "s", "time of each frame")?;
    dataset_f64(g, "grown_length", &gl, "m", "grown length at each frame")?;
    dataset(
        g,
        "offset",
        &[offsets.len()],
        &offsets,
        "1",
        "frame f holds rows offset[f]..offset[f+1] of the per-element datasets",
    )?;
    dataset_vec2(g, "center", &center, "m", "element centres")?;
    dataset_vec2(g, "base", &base, "m", "element base points")?;
    dataset_vec2(g, "end", &end, "m", "element end points")?;
    dataset_f64(g, "angle", &angle, "rad", "element orientations")?;
    dataset_f64(g, "length", &length, "m", "element lengths")?;
    dataset_f64(
        g,
        "parent_joint_stiffness",
        &kb,
        "N m/rad",
        "stiffness of the joint to the parent element (0 for the fixed element)",
    )?;
    dataset_f64(
        g,
        "parent_joint_alpha0",
        &a0,
        "rad",
        "rest angle of the joint to the parent (π for the fixed element)",
    )?;
    Ok(())
}

/// `/grain_frames`: the soil at some root frames, T×N datasets (N constant, so XDMF readers
/// take hyperslabs of them).
fn write_grain_frames(f: &File, gf: &GrainFrames, frames: &[RootFrame], n: usize) -> Result<()> {
    let g = f.create_group("grain_frames")?;
    let t = gf.root_frame.len();
    attr_u64(&g, "count", t as u64)?;
    attr_u64(&g, "grain_count", n as u64)?;
    let time: Vec<f64> = gf
        .root_frame
        .iter()
        .map(|&k| frames[k as usize].time_s)
        .collect();
    let flat = |v: &[[f64; 2]]| -> Vec<f64> { v.iter().flatten().copied().collect() };
    dataset_f64(&g, "time", &time, "s", "time of each grain frame")?;
    dataset(
        &g,
        "root_frame",
        &[t],
        &gf.root_frame,
        "1",
        "index of the /root/frames frame taken at the same time",
    )?;
    dataset(
        &g,
        "position",
        &[t, n, 2],
        &flat(&gf.position),
        "m",
        "grain centres",
    )?;
    dataset(
        &g,
        "velocity",
        &[t, n, 2],
        &flat(&gf.velocity),
        "m/s",
        "grain centre velocities",
    )?;
    dataset(
        &g,
        "contact_force",
        &[t, n],
        &gf.contact_force_n,
        "N",
        "sum over each grain's grain-grain and grain-wall contacts of |f_c|, spring part (k_n δ, k_t s)",
    )
}

/// Reads `/grain_frames` (absent in files from before grain frames: none).
fn read_grain_frames(f: &File, n: usize, root_frames: usize) -> Result<GrainFrames> {
    let Ok(g) = f.group("grain_frames") else {
        return Ok(GrainFrames::default());
    };
    let t = read_attr_u64(&g, "count")? as usize;
    let root_frame: Vec<u64> = read_flat(&g, "root_frame", &[t])?;
    if root_frame.iter().any(|&k| k as usize >= root_frames) {
        return Err(Error::Other(
            "grain_frames/root_frame names a root frame that does not exist".into(),
        ));
    }
    let pairs =
        |v: Vec<f64>| -> Vec<[f64; 2]> { v.chunks_exact(2).map(|c| [c[0], c[1]]).collect() };
    Ok(GrainFrames {
        root_frame,
        position: pairs(read_flat(&g, "position", &[t, n, 2])?),
        velocity: pairs(read_flat(&g, "velocity", &[t, n, 2])?),
        contact_force_n: read_flat(&g, "contact_force", &[t, n])?,
    })
}

fn read_frames(g: &Group) -> Result<Vec<RootFrame>> {
    let t: Vec<f64> = read_flat(g, "time", &[usize::MAX])?;
    let gl = read_f64(g, "grown_length", t.len())?;
    let off: Vec<u64> = read_flat(g, "offset", &[t.len() + 1])?;
    let total = *off.last().unwrap_or(&0) as usize;
    let center = read_vec2(g, "center", total)?;
    let angle = read_f64(g, "angle", total)?;
    let length = read_f64(g, "length", total)?;
    let kb = read_f64(g, "parent_joint_stiffness", total)?;
    let a0 = read_f64(g, "parent_joint_alpha0", total)?;
    Ok((0..t.len())
        .map(|f| {
            let (a, b) = (off[f] as usize, off[f + 1] as usize);
            RootFrame {
                time_s: t[f],
                grown_length_m: gl[f],
                center: center[a..b].to_vec(),
                angle: angle[a..b].to_vec(),
                length: length[a..b].to_vec(),
                joint_kb: kb[a + 1..b].to_vec(),
                joint_alpha0: a0[a + 1..b].to_vec(),
            }
        })
        .collect())
}

/// A growth file's stored settings, read as stored texts mean them: a key the file lacks (it was
/// written before the key existed) takes the baseline's value, not today's default
/// ([`crate::scenes::baseline`]); a file from before session 12 resumes as `each_element`.
fn stored_grow_config(cfg_text: &str) -> Result<GrowConfig> {
    let mut table: toml::Table =
        toml::from_str(cfg_text).map_err(|e| Error::Other(e.to_string()))?;
    fill_missing(&mut table, baseline("growth"));
    if let Some(toml::Value::Table(root)) = table.get_mut("root") {
        fill_missing(root, baseline("root"));
    }
    table
        .try_into()
        .map_err(|e: toml::de::Error| Error::Other(e.to_string()))
}

/// Reads a growth file back into a resumable run (bitwise: the state continues exactly).
pub fn read_growth(path: &Path) -> Result<Growth> {
    let f: File = open_checked(path, &["growth"])?;
    load_growth(&f, path)
}

/// Reads a growth run from an open file (a result file or a checkpoint).
pub fn load_growth(f: &File, path: &Path) -> Result<Growth> {
    let inner = || -> Result<Growth> {
        let cfg_text = read_attr_str(f, "grow_config_toml")?;
        let config = stored_grow_config(&cfg_text)?;
        let mut soil = read_soil(f, path)?;
        soil.account_energy = true;
        config.sleep.validate()?;
        soil.set_sleep(config.sleep);
        crate::storage::soil_file::read_sleep(f, &mut soil)?;
        let root_g = f.group("root")?;
        let lambda = read_attr_f64(&root_g, "inertia_scale")?;
        let root = read_root_state(
            &root_g.group("elements")?,
            config.root.clone(),
            &soil,
            lambda,
        )?;
        let frames = read_frames(&root_g.group("frames")?)?;
        let grain_frames = read_grain_frames(f, soil.grains.len(), frames.len())?;
        let t = f.group("tip_force")?;
        let time_s: Vec<f64> = read_flat(&t, "time", &[usize::MAX])?;
        let n = time_s.len();
        let tip_forces = TipForces {
            grown_length_m: read_f64(&t, "grown_length", n)?,
            tip: read_vec2(&t, "tip", n)?,
            axial_n: read_f64(&t, "axial", n)?,
            lateral_n: read_f64(&t, "lateral", n)?,
            time_s,
        };
        let acc = read_f64(&t, "accumulator", 3)?;
        let (energy, energy_account) = read_energy(&f.group("energy")?)?;
        let r = f.group("run")?;
        Ok(Growth {
            energy,
            energy_account,
            config,
            soil,
            root,
            surface_y_m: read_attr_f64(&r, "surface_y_m")?,
            floor_y_m: read_attr_f64(&r, "floor_y_m")?,
            mean_diameter_m: read_attr_f64(&r, "mean_diameter_m")?,
            target_depth_m: read_attr_f64(&r, "target_depth_m")?,
            max_length_m: read_attr_f64(&r, "max_length_m")?,
            frames,
            grain_frames,
            tip_forces,
            accumulator: [acc[0], acc[1], acc[2]],
            stiffest_mode: read_attr_str(&r, "stiffest_mode")?,
            done: read_attr_u64(&r, "done")? != 0,
            stop_reason: read_stop_reason(&r)?,
            lid_y_m: if has_attr(&r, "lid_y_m") {
                Some(read_attr_f64(&r, "lid_y_m")?)
            } else {
                None
            },
            d_max_m: read_attr_f64(&r, "d_max_m")?,
        })
    };
    inner().map_err(|e| match e {
        Error::BadFile { .. } | Error::Input { .. } => e,
        other => Error::bad_file(path.display(), format!("incomplete growth file: {other}")),
    })
}

/// `/run@stop_reason`, refused when it names no [`StopReason`].
pub fn read_stop_reason(run: &Group) -> Result<StopReason> {
    let name = read_attr_str(run, "stop_reason")?;
    StopReason::from_name(&name).ok_or_else(|| {
        Error::bad_file(
            run.filename(),
            format!("/run@stop_reason = {name:?} is no stop reason"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::root::JointContacts;

    /// A stored config written now names its model and reads back with it; the same text
    /// without the key (as written before it existed) reads back as `each_element`, whatever
    /// the default.
    #[test]
    fn stored_configs_keep_their_contact_model() {
        let mut g = GrowConfig::default();
        for model in [
            JointContacts::EachElement,
            JointContacts::Union,
            JointContacts::UnionSliding,
        ] {
            g.root.joint_contacts = model;
            let text = toml::to_string(&g).unwrap();
            assert_eq!(
                stored_grow_config(&text).unwrap().root.joint_contacts,
                model
            );
            let old: String = text
                .lines()
                .filter(|l| !l.starts_with(JointContacts::KEY))
                .map(|l| format!("{l}\n"))
                .collect();
            assert_ne!(old, text);
            let back = stored_grow_config(&old).unwrap().root.joint_contacts;
            assert_eq!(back, JointContacts::EachElement, "{old}");
        }
    }
}
