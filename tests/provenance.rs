//! Provenance (issue 13, item 5): `--version` and every file name the git commit of the build.

mod common;

/// The hash `git` itself reports for this checkout (None outside a checkout or without git).
fn git_head() -> Option<String> {
    let out = rootdem::storage::child::SafeCommand::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

#[test]
fn version_and_files_carry_the_git_hash() {
    let out = rootdem::storage::child::SafeCommand::new(env!("CARGO_BIN_EXE_rootdem"))
        .arg("--version")
        .output()
        .unwrap();
    let v = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(v.contains(env!("CARGO_PKG_VERSION")), "{v}");
    match git_head() {
        // Built from this checkout: the hash is HEAD's (possibly -dirty); HEAD may have moved
        // since the build only if the test binary is stale, which cargo prevents.
        Some(h) => assert!(v.contains(&format!("(git {h}")), "{v} vs HEAD {h}"),
        None => assert!(v.contains("(git unknown)"), "{v}"),
    }
    let dir = common::tmpdir("prov");
    let path = dir.join("p.h5");
    let f = hdf5::File::create(&path).unwrap();
    rootdem::storage::soil_file::write_header(&f, "packing").unwrap();
    drop(f);
    let f = hdf5::File::open(&path).unwrap();
    let h: hdf5::types::VarLenUnicode = f.attr("git_hash").unwrap().read_scalar().unwrap();
    assert_eq!(h.as_str(), rootdem::GIT_HASH);
    assert!(v.contains(h.as_str()));
}
