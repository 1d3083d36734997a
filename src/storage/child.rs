//! Child processes that inherit none of the parent's open files.
//!
//! HDF5 opens files without `O_CLOEXEC` and locks them with flock(2), a lock that belongs to the
//! open file description. A child started while any thread has an HDF5 file open for writing
//! inherits the descriptor and keeps the write lock after the parent has closed the file, so
//! the parent's next open of it (renamed into place as a checkpoint or result) fails with
//! "unable to lock file, errno = 11" for as long as the child lives. Every child rootdem or its
//! tests start goes through [`without_open_files`].

use std::process::Command;

/// Marks every descriptor above stderr close-on-exec in the child, so the program it runs
/// holds only its stdin, stdout and stderr (and std's own close-on-exec pipe works as before).
pub fn without_open_files(cmd: &mut Command) -> &mut Command {
    use std::os::unix::process::CommandExt;
    // SAFETY: the closure runs in the forked child before exec and makes only the
    // async-signal-safe calls close_range(2) or fcntl(2).
    unsafe {
        cmd.pre_exec(|| {
            cloexec_from(3);
            Ok(())
        })
    }
}

/// Sets FD_CLOEXEC on descriptors `lowest..`: close_range(2) with CLOSE_RANGE_CLOEXEC (Linux
/// 5.11), else fcntl on each descriptor below the open-files limit.
fn cloexec_from(lowest: u32) {
    const CLOSE_RANGE_CLOEXEC: u32 = 1 << 2;
    // SAFETY: plain system calls on descriptor numbers; a closed number only returns EBADF.
    unsafe {
        if libc::syscall(libc::SYS_close_range, lowest, u32::MAX, CLOSE_RANGE_CLOEXEC) == 0 {
            return;
        }
        let max = libc::sysconf(libc::_SC_OPEN_MAX).clamp(256, 1 << 16) as i32;
        for fd in lowest as i32..max {
            libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file open for writing in the parent is not open in the child.
    #[test]
    fn a_child_inherits_no_open_file() {
        use std::os::fd::AsRawFd;
        let path = std::env::temp_dir().join(format!("rootdem-child-{}", std::process::id()));
        let f = std::fs::File::create(&path).unwrap();
        let fd = f.as_raw_fd();
        // std opens files close-on-exec; clear it, as HDF5's open(2) leaves it clear.
        unsafe { libc::fcntl(fd, libc::F_SETFD, 0) };
        let probe = format!("test -e /proc/self/fd/{fd}");
        let inherited = |cmd: &mut Command| cmd.args(["-c", &probe]).status().unwrap().success();
        assert!(
            inherited(&mut Command::new("sh")),
            "the probe sees inherited files"
        );
        assert!(!inherited(without_open_files(&mut Command::new("sh"))));
        drop(f);
        let _ = std::fs::remove_file(&path);
    }
}
