//! The command line: a thin layer that parses arguments, calls the library, and maps errors to
//! exit codes (2 for anything the user can fix: bad arguments, bad input files).

mod bench;
mod commands;
mod ensemble;
pub mod progress;
mod root_cmds;
mod speed;
mod study;

use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "rootdem",
    version = concat!(env!("CARGO_PKG_VERSION"), " (git ", env!("ROOTDEM_GIT_HASH"), ")"),
    about = "2D DEM of a root growing in a granular soil, with an ensemble runner"
)]
pub struct Cli {
    /// Say nothing on stderr but errors and warnings (no progress, no per-run lines).
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Say more: the runs to do with their cost weights, each run's progress more often.
    #[arg(short, long, global = true)]
    pub verbose: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Make a packing by gravitational deposit and write it to HDF5.
    Deposit(commands::DepositArgs),
    /// Run a scene file (listed grains or a saved packing) and write the final state.
    Simulate {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output HDF5 file [default: out/simulate-SCENE.h5].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace an existing output file.
        #[arg(long)]
        force: bool,
    },
    /// Convert a LAMMPS data file (atom_style sphere, units si) into a packing file.
    ImportLammps {
        /// LAMMPS data file.
        data: PathBuf,
        /// Output HDF5 file [default: out/import-lammps-DATA.h5].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Gap d_g between inner radii, m.
        #[arg(long, default_value_t = 0.0006)]
        gap_m: f64,
        /// Replace an existing output file.
        #[arg(long)]
        force: bool,
    },
    /// Grow a root in a packing.
    Grow(root_cmds::GrowArgs),
    /// Animated GIF (and MP4 with ffmpeg) of a growth run's grains and root over the growth.
    Movie(root_cmds::MovieArgs),
    /// Push a rigid rod into a packing and measure the penetration resistance H.
    Penetrate(root_cmds::PenetrateArgs),
    /// Measure particle-steps per second on one thread.
    Bench(bench::BenchArgs),
    /// Run an ensemble job (without JOB: the built-in demo) into --out; resumable.
    Run(ensemble::RunArgs),
    /// Validate a job file and print its plan and estimated cost.
    Check {
        /// Job file (TOML).
        job: PathBuf,
    },
    /// Show the runs of an output folder: done, running, failed, pending, with reasons.
    Status(ensemble::StatusArgs),
    /// Work-precision study: a reference growth at tight settings and the same case with each
    /// accuracy-for-speed setting loosened; writes error and wall time (HDF5 + CSV).
    Study(study::StudyArgs),
    /// Collect the runs of an output folder (after all shards): summary.csv, aggregate.h5,
    /// figures/, report.md, runs/<id>/growth.xmf and growth.xdmf.
    Aggregate {
        /// Output folder of `rootdem run`.
        dir: PathBuf,
        /// Take the runs DIR's plan lists but DIR has not done from this aggregate (an
        /// aggregate.h5, a folder holding one, or an output folder) of the same physics: a shard
        /// aggregated elsewhere, or run files lost after their aggregate was kept. A run both
        /// hold must be equal to the last bit. Repeatable; the first that has a run gives it.
        #[arg(long = "from", value_name = "AGGREGATE")]
        from: Vec<PathBuf>,
    },
    /// Compare two ensembles (folders or aggregate.h5 files) that differ in one setting, run
    /// against run on the same packings: mean paired ΔS per cell with its 95 % interval and
    /// sign-flip p-value, the root's kinetic-energy share, wall time.
    Compare {
        /// A, the baseline: an output folder, a folder holding an aggregate.h5, or an
        /// aggregate.h5 (the file alone gives the same table).
        a: PathBuf,
        /// B, the changed setting (the same kinds as A).
        b: PathBuf,
        /// Also write the table as CSV here (`--csv` is the old spelling).
        #[arg(long = "out", alias = "csv")]
        csv: Option<PathBuf>,
        /// Replace an existing CSV.
        #[arg(long)]
        force: bool,
        /// Also the headline numbers (γ, K_b*/(H⟨d⟩), straight threshold, Φ trend, collapse)
        /// of both over their common runs, with paired seed-bootstrap intervals of B − A.
        #[arg(long)]
        headline: bool,
    },
}

/// Entry point used by the binary: parses, runs the command, prints an error; returns the
/// process exit code (the binary exits with it; no function below exits the process).
pub fn main() -> i32 {
    let cli = Cli::parse();
    progress::set_verbosity(match (cli.quiet, cli.verbose) {
        (true, _) => progress::Verbosity::Quiet,
        (_, true) => progress::Verbosity::Verbose,
        _ => progress::Verbosity::Normal,
    });
    let result = match cli.command {
        Command::Deposit(a) => commands::deposit(a).map(|()| 0),
        Command::Simulate { scene, out, force } => {
            commands::simulate(&scene, out.as_deref(), force).map(|()| 0)
        }
        Command::ImportLammps {
            data,
            out,
            gap_m,
            force,
        } => commands::import_lammps(&data, out.as_deref(), gap_m, force).map(|()| 0),
        Command::Bench(a) => bench::run(a).map(|()| 0),
        Command::Grow(a) => root_cmds::grow(a).map(|()| 0),
        Command::Penetrate(a) => root_cmds::penetrate(a).map(|()| 0),
        Command::Movie(a) => root_cmds::movie(a).map(|()| 0),
        Command::Run(a) => ensemble::run(a),
        Command::Check { job } => ensemble::check(&job).map(|()| 0),
        Command::Status(a) => ensemble::status(a).map(|()| 0),
        Command::Aggregate { dir, from } => ensemble::aggregate(&dir, &from).map(|()| 0),
        Command::Study(a) => study::run(a).map(|()| 0),
        Command::Compare {
            a,
            b,
            csv,
            force,
            headline,
        } => ensemble::compare(&a, &b, csv.as_deref(), force, headline).map(|()| 0),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("rootdem: error: {e}");
            e.exit_code()
        }
    }
}
