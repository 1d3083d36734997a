fn main() {
    // Die quietly on a closed pipe (`rootdem check JOB | head`) instead of panicking in println!.
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    std::process::exit(rootdem::cli::main());
}
