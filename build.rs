//! Records the git commit the binary is built from (ROOTDEM_GIT_HASH: 12 hex digits, `-dirty`
//! when tracked files differ from it; `unknown` without git or outside a checkout, e.g. a
//! source tarball), for `--version` and the `git_hash` attribute of every file.
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let hash = git(&["rev-parse", "--short=12", "HEAD"]).filter(|h| !h.is_empty());
    let value = match &hash {
        Some(h) => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            format!("{h}{}", if dirty { "-dirty" } else { "" })
        }
        None => "unknown".to_string(),
    };
    println!("cargo:rustc-env=ROOTDEM_GIT_HASH={value}");
    // Rebuild when HEAD moves or the index changes (a worktree's .git is a file: ask git).
    for p in ["HEAD", "index"] {
        if let Some(path) = git(&["rev-parse", "--git-path", p]) {
            println!("cargo:rerun-if-changed={path}");
        }
    }
    if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"])
        && let Some(path) = git(&["rev-parse", "--git-path", &r])
    {
        println!("cargo:rerun-if-changed={path}");
    }
    // And when the sources change: an edit that is not staged moves neither HEAD nor the index,
    // and the binary built from it must say `-dirty` (a stale clean hash was seen in session 12).
    for p in ["src", "Cargo.toml", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={p}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
