//! Files open with h5dump and h5py, no help from the program (both are installed by
//! scripts/setup-debian.sh, which CI runs first).

mod common;

use common::tmpdir;
use rootdem::scenes::deposit::{Deposit, DepositConfig};

#[test]
fn packing_opens_in_h5dump_and_h5py() {
    let dir = tmpdir("collab");
    let path = dir.join("p.h5");
    let mut d = Deposit::new(DepositConfig {
        grains: 60,
        ..Default::default()
    })
    .unwrap();
    d.run(|_| {}).unwrap();
    let stats = d.stats();
    rootdem::storage::packing_file::write_packing(
        &path,
        &d.soil,
        &rootdem::scenes::deposit::deposit_provenance(&d.config).unwrap(),
        &vec![(
            "packing_fraction".into(),
            rootdem::storage::Value::F64(stats.packing_fraction),
        )],
        "test",
    )
    .unwrap();

    let out = common::command("h5dump")
        .arg("-A")
        .arg(&path)
        .output()
        .expect("h5dump (hdf5-tools) must be installed");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for name in [
        "position",
        "velocity",
        "angular_velocity",
        "radius",
        "inner_radius",
        "tangential_displacement",
        "schema_version",
    ] {
        assert!(text.contains(name), "h5dump does not show {name}");
    }

    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/read_packing.py");
    let png = dir.join("p.png");
    let out = common::command("python3")
        .arg(script)
        .arg(&path)
        .arg(&png)
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "h5py script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = String::from_utf8_lossy(&out.stdout);
    assert!(line.contains("60 grains"), "{line}");
    assert!(png.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
