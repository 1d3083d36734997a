//! Child processes that inherit none of the parent's open files.
//!
//! HDF5 opens files without `O_CLOEXEC` and locks them with flock(2), a lock that belongs to the
//! open file description. A child holds a copy of every descriptor of the parent from its fork
//! until its exec closes the close-on-exec ones. Two races follow, both seen as "unable to lock
//! file, errno = 11" when a file is opened again after it was written and renamed into place
//! (a checkpoint, a result file re-read for verification):
//!
//! - a child that execs with the descriptor still open keeps the write lock for its whole life:
//!   [`without_open_files`] marks every descriptor close-on-exec in the child;
//! - between fork and exec even such a child holds the lock, and on a loaded machine that
//!   window lasts long enough for another thread to close and re-open the file: a
//!   [`SafeCommand`] forks and execs under HDF5's library lock, so no HDF5 file is closed or
//!   opened in that window (std's spawn returns only after the exec).
//!
//! Every child rootdem or its tests start is a [`SafeCommand`].

use std::ffi::OsStr;
use std::io;
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Output, Stdio};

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

/// A [`Command`] started [`without_open_files`] and under HDF5's library lock (module doc),
/// with the builder methods rootdem uses.
pub struct SafeCommand {
    cmd: Command,
    /// Whether stdout / stderr were set (else [`SafeCommand::output`] captures them, as std's).
    stdout_set: bool,
    stderr_set: bool,
}

impl SafeCommand {
    pub fn new(program: impl AsRef<OsStr>) -> Self {
        let mut cmd = Command::new(program);
        without_open_files(&mut cmd);
        SafeCommand {
            cmd,
            stdout_set: false,
            stderr_set: false,
        }
    }

    pub fn arg(&mut self, a: impl AsRef<OsStr>) -> &mut Self {
        self.cmd.arg(a);
        self
    }

    pub fn args<I: IntoIterator<Item = S>, S: AsRef<OsStr>>(&mut self, args: I) -> &mut Self {
        self.cmd.args(args);
        self
    }

    pub fn env(&mut self, key: impl AsRef<OsStr>, value: impl AsRef<OsStr>) -> &mut Self {
        self.cmd.env(key, value);
        self
    }

    pub fn current_dir(&mut self, dir: impl AsRef<Path>) -> &mut Self {
        self.cmd.current_dir(dir);
        self
    }

    pub fn stdin(&mut self, s: impl Into<Stdio>) -> &mut Self {
        self.cmd.stdin(s);
        self
    }

    pub fn stdout(&mut self, s: impl Into<Stdio>) -> &mut Self {
        self.stdout_set = true;
        self.cmd.stdout(s);
        self
    }

    pub fn stderr(&mut self, s: impl Into<Stdio>) -> &mut Self {
        self.stderr_set = true;
        self.cmd.stderr(s);
        self
    }

    /// The wrapped command, for settings not listed here (tests add a pre-exec hook); start
    /// it only through this wrapper.
    pub fn inner(&mut self) -> &mut Command {
        &mut self.cmd
    }

    /// Starts the child: fork and exec while no other thread is inside HDF5.
    pub fn spawn(&mut self) -> io::Result<Child> {
        hdf5::sync::sync(|| self.cmd.spawn())
    }

    /// Runs the child to its end and returns its exit status.
    pub fn status(&mut self) -> io::Result<ExitStatus> {
        self.spawn()?.wait()
    }

    /// Runs the child to its end with its output captured (stdout and stderr unless set
    /// otherwise, stdin empty), as [`Command::output`].
    pub fn output(&mut self) -> io::Result<Output> {
        if !self.stdout_set {
            self.cmd.stdout(Stdio::piped());
        }
        if !self.stderr_set {
            self.cmd.stderr(Stdio::piped());
        }
        self.cmd.stdin(Stdio::null());
        self.spawn()?.wait_with_output()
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
