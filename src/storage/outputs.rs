//! Output-path guards, checked before any work starts: an output is a file in an existing folder,
//! never one of the command's inputs (same inode, whatever the path spelling, link or alias), and
//! never replaces an existing file unless the user said `--force`. An ensemble output folder is
//! new, empty, or a rootdem output folder. Without `--out`, outputs go under [`DEFAULT_DIR`].

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// The folder of default outputs, relative to the current one: `rootdem run` writes out/NAME,
/// the single-scene commands out/COMMAND-STEM.h5.
pub const DEFAULT_DIR: &str = "out";

/// The default output file of `command` ([`DEFAULT_DIR`]/COMMAND-STEM.h5, STEM the file stem of
/// `input`; [`DEFAULT_DIR`]/COMMAND.h5 without an input).
pub fn default_output_file(command: &str, input: Option<&Path>) -> PathBuf {
    let name = match input.and_then(|p| p.file_stem()) {
        Some(stem) => format!("{command}-{}.h5", stem.to_string_lossy()),
        None => format!("{command}.h5"),
    };
    Path::new(DEFAULT_DIR).join(name)
}

/// The output file of `command`: `given` (`--out`), else its default name
/// ([`default_output_file`], its folder created); checked either way with
/// [`check_output_file`], so an existing file is refused unless `force`.
pub fn output_file(
    given: Option<&Path>,
    command: &str,
    input: Option<&Path>,
    inputs: &[&Path],
    force: bool,
) -> Result<PathBuf> {
    let out = match given {
        Some(p) => p.to_path_buf(),
        None => {
            let out = default_output_file(command, input);
            std::fs::create_dir_all(DEFAULT_DIR).map_err(|e| {
                Error::input(
                    "--out",
                    DEFAULT_DIR,
                    format!("(the default folder) cannot be created: {e}"),
                )
            })?;
            out
        }
    };
    check_output_file("--out", &out, inputs, force)?;
    Ok(out)
}

/// True if `a` and `b` name the same existing file (same device and inode).
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// Refuses `out` (the value of the option `field`) as an output file when it is a folder, its
/// folder does not exist, it is one of `inputs`, or it exists and `force` is false.
pub fn check_output_file(field: &str, out: &Path, inputs: &[&Path], force: bool) -> Result<()> {
    if out.is_dir() {
        return Err(Error::input(
            field,
            out.display(),
            "is a folder: give a file name in it, e.g. DIR/packing.h5",
        ));
    }
    let dir = out
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(Error::input(field, out.display(), "its folder must exist"));
    }
    if let Some(input) = inputs.iter().find(|i| same_file(out, i)) {
        return Err(Error::input(
            field,
            out.display(),
            format!(
                "is the input file {}: an output never replaces an input; write it to another file",
                input.display()
            ),
        ));
    }
    if !force && std::fs::symlink_metadata(out).is_ok() {
        return Err(Error::input(
            field,
            out.display(),
            "exists: pass --force to replace it (it is kept intact until the new file is complete), or choose another name",
        ));
    }
    Ok(())
}

/// Names rootdem itself keeps in an ensemble output folder (besides temporaries), and the logs
/// that `scripts/slurm/submit.sh` asks Slurm to write there before rootdem starts.
fn rootdem_name(name: &str) -> bool {
    let slurm_log =
        (name.starts_with("slurm-") || name.starts_with("aggregate-")) && name.ends_with(".out");
    slurm_log
        || name == ".lock"
        || name.starts_with(".lock-")
        || name == "runs"
        || name == "job.toml"
        || name == "job-physics.toml"
        || (name.starts_with("manifest") && name.ends_with(".json"))
        || super::atomic::is_temporary(name)
}

/// True if `dir` holds the marks of a rootdem output folder (its physics file or a manifest).
pub fn is_output_folder(dir: &Path) -> bool {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .any(|e| {
            let n = e.file_name().to_string_lossy().to_string();
            n == "job-physics.toml" || (n.starts_with("manifest") && n.ends_with(".json"))
        })
}

/// Refuses `dir` as an ensemble output folder (option `field`) when it is a file, or a non-empty
/// folder that is not a rootdem output folder (its files would be replaced by the report,
/// figures and tables); `job` is the job file, which must not be where rootdem keeps its copy.
pub fn check_output_folder(field: &str, dir: &Path, job: Option<&Path>) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::input(
            field,
            dir.display(),
            "is a file: the output of rootdem run is a folder",
        ));
    }
    if let Some(job) = job
        && same_file(job, &dir.join("job.toml"))
    {
        return Err(Error::input(
            field,
            dir.display(),
            format!(
                "holds the job file {} as job.toml, where rootdem keeps its copy of the job: move the job file out of the folder",
                job.display()
            ),
        ));
    }
    if !dir.is_dir() || is_output_folder(dir) {
        return Ok(());
    }
    let foreign: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| Error::input(field, dir.display(), format!("cannot be read: {e}")))?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| !rootdem_name(n))
        .collect();
    if let Some(first) = foreign.iter().min() {
        return Err(Error::input(
            field,
            dir.display(),
            format!(
                "is a non-empty folder that is not a rootdem output folder ({} entries such as {first}, no job-physics.toml or manifest.json): use a new or empty folder",
                foreign.len()
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_aliasing_an_input_or_an_existing_file_is_refused() {
        let d = std::env::temp_dir().join(format!("rootdem-outputs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("sub")).unwrap();
        let input = d.join("in.h5");
        std::fs::write(&input, "x").unwrap();
        let alias = d.join("sub/../in.h5");
        let link = d.join("link.h5");
        std::fs::hard_link(&input, &link).unwrap();
        for out in [&input, &alias, &link] {
            let e = check_output_file("--out", out, &[&input], true).unwrap_err();
            assert!(e.to_string().contains("is the input file"), "{e}");
        }
        let e = check_output_file("--out", &d.join("sub"), &[], true).unwrap_err();
        assert!(e.to_string().contains("is a folder"), "{e}");
        let other = d.join("other.h5");
        check_output_file("--out", &other, &[&input], false).unwrap();
        std::fs::write(&other, "y").unwrap();
        assert!(check_output_file("--out", &other, &[&input], false).is_err());
        check_output_file("--out", &other, &[&input], true).unwrap();
        assert!(check_output_file("--out", &d.join("no/x.h5"), &[], true).is_err());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn default_outputs_are_named_after_the_command_and_the_input() {
        let d = Path::new(DEFAULT_DIR);
        assert_eq!(
            default_output_file("grow", Some(Path::new("a/pk.h5"))),
            d.join("grow-pk.h5")
        );
        assert_eq!(
            default_output_file("import-lammps", Some(Path::new("settled.data"))),
            d.join("import-lammps-settled.h5")
        );
        assert_eq!(default_output_file("deposit", None), d.join("deposit.h5"));
    }
}
