//! Helpers shared by the integration tests (`mod common;` in each test file): fresh temporary
//! folders that remove themselves, bitwise fingerprints of result files and folders, quiet run
//! options, the binary, and the small fixed scenes several tests grow roots in.

#![allow(dead_code)]

use rootdem::ensemble::exec::RunOptions;
use rootdem::ensemble::manifest::{Status, merged};
use std::path::{Path, PathBuf};

/// The `rootdem` binary built for the tests.
pub const BIN: &str = env!("CARGO_BIN_EXE_rootdem");

/// (dataset or attribute, bits) of one file.
pub type FilePrint = Vec<(String, Vec<u64>)>;
/// (run id, print) of a folder.
pub type FolderPrint = Vec<(String, FilePrint)>;

/// A fresh, empty folder under the system temporary directory, unique per test binary, `name`
/// and process; removed when dropped, except while its test is failing (panicking), so a
/// failure's files stay for inspection (the path is printed).
pub fn tmpdir(name: &str) -> TestDir {
    let d = std::env::temp_dir().join(format!(
        "rootdem-{}-{name}-{}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    TestDir(d)
}

/// A test's temporary folder ([`tmpdir`]); reads as the `Path` it holds.
#[derive(Debug)]
pub struct TestDir(PathBuf);

impl std::ops::Deref for TestDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for TestDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for TestDir {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("test failed: its folder {} is kept", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Everything a run computes in one file, as bits: every dataset outside the wall-clock groups
/// (/run, /checkpoint), the /state time and step, and the /results attributes (wall time
/// excluded).
pub fn fingerprint(path: &Path) -> FilePrint {
    fn walk(g: &hdf5::Group, prefix: &str, out: &mut FilePrint) {
        for name in g.member_names().unwrap() {
            let full = format!("{prefix}/{name}");
            if full == "/run" || full == "/checkpoint" {
                continue;
            }
            if let Ok(sub) = g.group(&name) {
                walk(&sub, &full, out);
            } else if let Ok(ds) = g.dataset(&name) {
                let bits: Vec<u64> = if let Ok(v) = ds.read_raw::<f64>() {
                    v.iter().map(|x| x.to_bits()).collect()
                } else if let Ok(v) = ds.read_raw::<u64>() {
                    v
                } else {
                    ds.read_raw::<u32>()
                        .unwrap()
                        .iter()
                        .map(|&x| x as u64)
                        .collect()
                };
                out.push((full, bits));
            }
        }
    }
    let f = hdf5::File::open(path).unwrap();
    let mut out = Vec::new();
    walk(&f, "", &mut out);
    if let Ok(s) = f.group("state") {
        let time = s.attr("time_s").unwrap().read_scalar::<f64>().unwrap();
        let step = s.attr("step").unwrap().read_scalar::<u64>().unwrap();
        out.push(("state".into(), vec![time.to_bits(), step]));
    }
    if let Ok(r) = f.group("results") {
        for a in r.attr_names().unwrap() {
            if a == "wall_time_s" {
                continue;
            }
            if let Ok(x) = r.attr(&a).unwrap().read_scalar::<f64>() {
                out.push((format!("results@{a}"), vec![x.to_bits()]));
            }
        }
    }
    out
}

/// Fingerprints of the first output of every run of a folder's manifests, by id; every run
/// must be done.
pub fn folder_fingerprint(dir: &Path) -> FolderPrint {
    merged(dir)
        .unwrap()
        .values()
        .map(|e| {
            assert_eq!(
                e.status,
                Status::Done,
                "{} is {:?}: {}",
                e.id,
                e.status,
                e.reason
            );
            (e.id.clone(), fingerprint(&dir.join(&e.outputs[0])))
        })
        .collect()
}

/// Quiet run options writing into `out` on `threads` threads.
pub fn opts(out: &Path, threads: usize) -> RunOptions {
    RunOptions {
        out: out.to_path_buf(),
        threads,
        quiet: true,
        ..Default::default()
    }
}

/// A command for `program` whose child inherits none of this process's open files: tests run
/// in parallel threads, and a child holding a copy of another test's HDF5 descriptor would keep
/// its file locked ([`rootdem::storage::child`]).
/// It also points `ROOTDEM_SPEED_FILE` at a file that does not exist, so a speed stored by the
/// developer's `rootdem bench --store` never changes what a test reads of `check` (a test that
/// wants one sets its own).
pub fn command(program: impl AsRef<std::ffi::OsStr>) -> rootdem::storage::child::SafeCommand {
    let mut c = rootdem::storage::child::SafeCommand::new(program);
    c.env(
        "ROOTDEM_SPEED_FILE",
        "/nonexistent/rootdem-tests/speed.json",
    );
    c
}

/// Runs `scripts/NAME` with python3 and `args`; returns its stdout, panicking with its stderr
/// if it fails.
pub fn script<S: AsRef<std::ffi::OsStr>>(name: &str, args: &[S]) -> String {
    let (ok, stdout, stderr) = script_status(name, args);
    assert!(ok, "{name} failed: {stderr}");
    stdout
}

/// Runs `scripts/NAME` with python3 and `args`; returns (succeeded, stdout, stderr).
pub fn script_status<S: AsRef<std::ffi::OsStr>>(name: &str, args: &[S]) -> (bool, String, String) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scripts")
        .join(name);
    let out = command("python3")
        .arg(path)
        .args(args)
        .output()
        .expect("python3");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs the binary with `args` in `cwd`; returns its exit code and stderr.
pub fn rootdem(args: &[&str], cwd: &Path) -> (i32, String) {
    let out = command(BIN).args(args).current_dir(cwd).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A soil of equal disks of radius `r_m` at rest at `pos`, default material and contact law, no
/// gravity, skin 0.2 r, forces primed: the small fixed scenes of the root and frame tests.
pub fn resting_soil(
    pos: Vec<[f64; 2]>,
    r_m: f64,
    walls: Option<rootdem::engine::Walls>,
) -> rootdem::engine::Soil {
    use rootdem::engine::{ContactLaw, Grains, Material, Soil};
    let n = pos.len();
    let m = Material::default();
    let g = Grains::new(pos, vec![r_m; n], vec![[0.0; 2]; n], vec![0.0; n], 0.0, &m).unwrap();
    let mut s = Soil::new(g, m, ContactLaw::default(), walls, None, 0.2 * r_m);
    s.prime();
    s
}

/// A root growing down from (0, −1 mm) at 0.01 m/s (K_b = 1e-3 N m, β = 1) into the resting
/// disks of radius `r_m` at `pos` (surface at y = 0, no floor within reach), sampled every mm,
/// up to `max_length_m`, grains recorded every `grain_frame_every`-th root frame: the small
/// scene of the grain-frame and movie tests.
pub fn root_into_grains(
    pos: Vec<[f64; 2]>,
    r_m: f64,
    max_length_m: f64,
    grain_frame_every: u64,
) -> rootdem::scenes::grow::Growth {
    use rootdem::root::RootConfig;
    use rootdem::scenes::grow::{GrowConfig, Growth};
    use rootdem::scenes::soil_setup::PreparedSoil;
    let prep = PreparedSoil {
        soil: resting_soil(pos, r_m, None),
        surface_y_m: 0.0,
        floor_y_m: -1.0,
        d_max_m: 2.0 * r_m,
        mean_diameter_m: 2.0 * r_m,
    };
    let cfg = GrowConfig {
        root: RootConfig {
            kb_n_m: 1e-3,
            growth_rate_m_s: 0.01,
            beta: 1.0,
            ..Default::default()
        },
        target_depth_m: Some(10.0),
        max_length_m: Some(max_length_m),
        record_every_m: Some(1e-3),
        start_x_m: Some(0.0),
        start_y_m: Some(-1.0e-3),
        grain_frame_every,
        ..Default::default()
    };
    Growth::from_prepared(prep, cfg).unwrap()
}

/// Advances a growth to its end.
pub fn finish(g: &mut rootdem::scenes::grow::Growth) {
    while !g.advance(50_000).unwrap() {}
}

/// Rows of an aggregate.h5 `/penetrations` table for the script tests (the columns the
/// scripts read; data_schema.md has the whole table).
#[derive(Default)]
pub struct PenetrationRows {
    pub id: Vec<String>,
    pub seed: Vec<f64>,
    pub protocol: Vec<String>,
    pub beta: Vec<f64>,
    /// Window H, N.
    pub window_n: Vec<f64>,
    /// Cap force over the window, N.
    pub cap_n: Vec<f64>,
}

impl PenetrationRows {
    pub fn push(
        &mut self,
        id: String,
        seed: u32,
        protocol: &str,
        beta: f64,
        window_n: f64,
        cap_n: f64,
    ) {
        self.id.push(id);
        self.seed.push(seed as f64);
        self.protocol.push(protocol.to_string());
        self.beta.push(beta);
        self.window_n.push(window_n);
        self.cap_n.push(cap_n);
    }

    /// Writes the columns into group `g` with their units.
    pub fn write(&self, g: &hdf5::Group) {
        use rootdem::storage::h5util::{dataset_f64, dataset_str};
        dataset_str(g, "id", &self.id, "run id").unwrap();
        dataset_f64(g, "seed", &self.seed, "1", "seed").unwrap();
        dataset_str(g, "protocol", &self.protocol, "protocol").unwrap();
        dataset_f64(g, "beta", &self.beta, "1", "β").unwrap();
        dataset_f64(
            g,
            "penetration_resistance_n",
            &self.window_n,
            "N",
            "window H",
        )
        .unwrap();
        dataset_f64(g, "penetration_resistance_cap_n", &self.cap_n, "N", "cap H").unwrap();
    }
}
