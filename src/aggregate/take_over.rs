//! `rootdem aggregate DIR --from FILE`: the runs DIR's plan lists but DIR has not done, taken
//! from another aggregate of the same physics (an aggregate.h5, a results folder holding one,
//! or an output folder). What it is for: a shard aggregated at another site, or run files lost
//! (a scratch purge, a machine gone) after their aggregate.h5 was kept. The taken runs are the
//! file's own records (θ at every window phase, H, centre line), so the summary is the one an
//! aggregation of all the run files in one folder gives, bit for bit (tests/take_over.rs).
//!
//! Decisions:
//! - A run id fixes seed, protocol, β and K_b only, so the source's physics must equal DIR's
//!   (`job-physics.toml`, kept in aggregate.h5's `/plan` `physics_toml` since session 24). A
//!   file written before that keeps only its job file; its physics is then that job read with
//!   this program's defaults, and the console says so.
//! - A run both hold must be the same in both, to the last bit (θ at every phase for a
//!   growth, Φ and ⟨d⟩ for a packing, H for a test); anything else is refused, since it means
//!   the two were not made by the same model.
//! - DIR's own run wins; sources are tried in the order given.
//! - A growth taken over keeps the H its own aggregation gave it (from its test's cap-force
//!   profile); a growth of DIR whose test is taken over gets its band H from the taken profile
//!   (`/penetration_profiles`; a file older than session 24 has none, and the window H is
//!   used, as `h_definition` says).
//! - Taken runs have no files in DIR: no XDMF sidecar, no movie thumbnail; `/taken_over` lists
//!   them with their source.

use super::{Collected, GrowthRun, PackingRun, PenetrationRun, TakenOver, read_back};
use crate::ensemble::Job;
use crate::ensemble::physics::{PHYSICS_FILE, Physics};
use crate::ensemble::plan::{Task, TaskKind};
use crate::error::{Error, Result};
use std::path::Path;

/// Another aggregate to take runs from, read and checked before any is taken.
pub struct Source {
    /// The path as given.
    pub label: String,
    runs: Collected,
    /// The source predates the stored physics: it was judged from its job file.
    pub physics_from_job_file: bool,
    /// Runs taken from it.
    pub taken: usize,
    /// Runs DIR and it both hold, found equal.
    pub checked_equal: usize,
}

/// The physics a folder was begun with: its job-physics.toml, or the job's own without one.
pub fn folder_physics(dir: &Path, job: &Job) -> Result<Physics> {
    let path = dir.join(PHYSICS_FILE);
    if !path.exists() {
        return Ok(job.physics());
    }
    let text = std::fs::read_to_string(&path)
        .map_err(|e| Error::bad_file(path.display(), format!("cannot read: {e}")))?;
    Ok(Physics::parse(&text)?.without_defaults())
}

/// The sources `from` names, each read and checked against DIR's physics (nothing is read
/// without one).
pub fn open_sources(dir: &Path, from: &[std::path::PathBuf]) -> Result<Vec<Source>> {
    if from.is_empty() {
        return Ok(Vec::new());
    }
    let job_path = dir.join(crate::ensemble::exec::JOB_COPY);
    if !job_path.exists() {
        return Err(Error::input(
            "DIR",
            dir.display(),
            "must be an output folder of rootdem run (no job.toml in it)",
        ));
    }
    let physics = folder_physics(dir, &Job::load(&job_path)?)?;
    from.iter().map(|p| Source::open(p, &physics)).collect()
}

impl Source {
    /// Reads `path` and checks its physics against `physics` (DIR's); errors name `--from`.
    pub fn open(path: &Path, physics: &Physics) -> Result<Source> {
        let runs = read_back::load("--from", path)?;
        Source::new(path.display().to_string(), runs, physics)
    }

    /// `runs`, read from `label`, as a source for a folder of `physics`.
    pub fn new(label: String, runs: Collected, physics: &Physics) -> Result<Source> {
        let bad = |why: String| Error::input("--from", &label, why);
        let (theirs, from_job) = if !runs.physics_toml.is_empty() {
            (
                Physics::parse(&runs.physics_toml)?.without_defaults(),
                false,
            )
        } else if !runs.job_toml.is_empty() {
            (Job::parse(&runs.job_toml)?.physics(), true)
        } else {
            return Err(bad(
                "keeps neither its physics nor its job file (written before session 20): aggregate its run folder again".into(),
            ));
        };
        let diff = physics.diff(&theirs);
        if !diff.is_empty() {
            return Err(bad(format!(
                "must have the folder's physics to give it runs; {} differences (folder -> source):\n  {}",
                diff.len(),
                diff.join("\n  ")
            )));
        }
        Ok(Source {
            label,
            runs,
            physics_from_job_file: from_job,
            taken: 0,
            checked_equal: 0,
        })
    }

    /// One line for the console and report.md.
    pub fn outcome(&self) -> String {
        let judged = if self.physics_from_job_file {
            " (its physics judged from its job file under this program's defaults: the file predates the stored physics)"
        } else {
            ""
        };
        format!(
            "from {}: {} runs taken over, {} runs in both found equal to the last bit{judged}",
            self.label, self.taken, self.checked_equal
        )
    }
}

/// Takes planned run `t` into `c` from the first source that holds it; false if none does.
pub(super) fn take(c: &mut Collected, sources: &mut [Source], t: &Task) -> bool {
    let id = t.id.as_str();
    for s in sources.iter_mut() {
        let r = &s.runs;
        let found = match t.kind {
            TaskKind::Packing { .. } => {
                find(&r.packings, id, |p| &p.id).map(|p| c.packings.push(p))
            }
            TaskKind::Penetration { .. } => {
                find(&r.penetrations, id, |p| &p.id).map(|p| c.penetrations.push(p))
            }
            TaskKind::Growth { .. } => find(&r.growth, id, |g| &g.id).map(|g| c.growth.push(g)),
        };
        if found.is_some() {
            s.taken += 1;
            c.taken_over.push(TakenOver {
                id: id.into(),
                kind: t.kind_name().into(),
                source: s.label.clone(),
            });
            return true;
        }
    }
    false
}

fn find<T: Clone>(v: &[T], id: &str, id_of: fn(&T) -> &String) -> Option<T> {
    v.iter().find(|x| id_of(x) == id).cloned()
}

/// Checks every source that holds run `id`, just read from the folder into `c`, against it.
pub(super) fn check_same(c: &Collected, sources: &mut [Source], id: &str) -> Result<()> {
    for s in sources.iter_mut() {
        let r = &s.runs;
        let verdict = if let Some(theirs) = r.growth.iter().find(|g| g.id == id) {
            let ours = c.growth.iter().find(|g| g.id == id);
            ours.map(|o| same_growth(o, theirs))
        } else if let Some(theirs) = r.packings.iter().find(|p| p.id == id) {
            let ours = c.packings.iter().find(|p| p.id == id);
            ours.map(|o| same_packing(o, theirs))
        } else if let Some(theirs) = r.penetrations.iter().find(|p| p.id == id) {
            let ours = c.penetrations.iter().find(|p| p.id == id);
            ours.map(|o| same_test(o, theirs))
        } else {
            continue;
        };
        match verdict {
            Some(None) => s.checked_equal += 1,
            Some(Some(what)) => {
                return Err(Error::input(
                    "--from",
                    &s.label,
                    format!(
                        "must hold the same result as the folder for every run both have: {id} differs in {what}, so the two were not made by the same model; not merged"
                    ),
                ));
            }
            None => {}
        }
    }
    Ok(())
}

/// Bitwise equality of two lists of numbers (NaN equals NaN of the same bits).
fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// None if equal, else what differs.
fn same_growth(a: &GrowthRun, b: &GrowthRun) -> Option<&'static str> {
    let phases = a.phase_theta_rad.len() == b.phase_theta_rad.len()
        && (a.phase_theta_rad.iter())
            .zip(&b.phase_theta_rad)
            .all(|(x, y)| same_bits(x, y));
    if !phases {
        return Some("θ");
    }
    let scalars = [a.mean_diameter_m, a.tortuosity, a.tip_axial_mean_n];
    let theirs = [b.mean_diameter_m, b.tortuosity, b.tip_axial_mean_n];
    (!same_bits(&scalars, &theirs)).then_some("⟨d⟩, tortuosity or tip force")
}

fn same_packing(a: &PackingRun, b: &PackingRun) -> Option<&'static str> {
    let (x, y) = (
        [a.packing_fraction, a.mean_diameter_m],
        [b.packing_fraction, b.mean_diameter_m],
    );
    (!same_bits(&x, &y)).then_some("Φ or ⟨d⟩")
}

fn same_test(a: &PenetrationRun, b: &PenetrationRun) -> Option<&'static str> {
    let (x, y) = ([a.h_n, a.h_cap_n], [b.h_n, b.h_cap_n]);
    (!same_bits(&x, &y)).then_some("H")
}

#[cfg(test)]
mod tests {
    use super::*;

    const JOB: &str = "[ensemble]\nseeds = [1]\nprotocols = ['dense']\nbeta = [1.54]\nkb_n_m = [1e-5]\n[deposit]\ngrains = 200\n[growth]\ndt_safety = 0.1\n";

    /// A run whose θ are ±theta at every phase ([`super::super::testutil::run`]), named `id`.
    fn growth(id: &str, theta: f64) -> GrowthRun {
        GrowthRun {
            id: id.into(),
            ..super::super::testutil::run(1, "dense", 1e-5, theta, 0.1)
        }
    }

    fn collected(job: &str, physics: bool, runs: Vec<GrowthRun>) -> Collected {
        let j = Job::parse(job).unwrap();
        Collected {
            job_toml: job.into(),
            physics_toml: if physics {
                j.physics().canonical()
            } else {
                String::new()
            },
            growth: runs,
            ..Default::default()
        }
    }

    #[test]
    fn physics_must_match_and_an_older_file_is_judged_by_its_job_file() {
        let ours = Job::parse(JOB).unwrap().physics();
        let same = Source::new("s".into(), collected(JOB, true, vec![]), &ours).unwrap();
        assert!(!same.physics_from_job_file);
        let old = Source::new("o".into(), collected(JOB, false, vec![]), &ours).unwrap();
        assert!(old.physics_from_job_file);
        assert!(old.outcome().contains("judged from its job file"));
        let other = JOB.replace("dt_safety = 0.1", "dt_safety = 0.2");
        for physics in [true, false] {
            let err = Source::new("x".into(), collected(&other, physics, vec![]), &ours)
                .err()
                .unwrap()
                .to_string();
            assert!(
                err.contains("--from = x") && err.contains("growth.dt_safety"),
                "{err}"
            );
        }
        let bare = Collected::default();
        assert!(Source::new("b".into(), bare, &ours).is_err());
    }

    #[test]
    fn a_run_is_taken_from_the_first_source_that_has_it_and_a_shared_one_must_be_equal() {
        let ours = Job::parse(JOB).unwrap().physics();
        let src = |label: &str, runs| Source::new(label.into(), collected(JOB, true, runs), &ours);
        let mut sources = vec![
            src("first", vec![growth("g1", 0.1)]).unwrap(),
            src("second", vec![growth("g1", 0.2), growth("g2", 0.3)]).unwrap(),
        ];
        let task = |id: &str| Task {
            id: id.into(),
            kind: TaskKind::Growth {
                seed: 1,
                protocol: "dense".into(),
                beta: 1.54,
                kb_n_m: 1e-5,
            },
            deps: Vec::new(),
            packing_id: String::new(),
            cost: 0.0,
        };
        let mut c = Collected::default();
        assert!(take(&mut c, &mut sources, &task("g1")));
        assert!(take(&mut c, &mut sources, &task("g2")));
        assert!(!take(&mut c, &mut sources, &task("g3")));
        // A packing of the same id is looked for among the packings, not the growths.
        let packing = Task {
            kind: TaskKind::Packing {
                seed: 1,
                protocol: "dense".into(),
            },
            ..task("g1")
        };
        assert!(!take(&mut c, &mut sources, &packing));
        assert_eq!(c.growth[0].shape_parameter_rad, 0.1);
        let froms: Vec<&str> = c.taken_over.iter().map(|t| t.source.as_str()).collect();
        assert_eq!(froms, ["first", "second"]);
        assert_eq!((sources[0].taken, sources[1].taken), (1, 1));

        // The folder's own g1 (θ 0.1): equal to the first source, one bit off the second.
        let mut mine = Collected {
            growth: vec![growth("g1", 0.1)],
            ..Default::default()
        };
        let err = check_same(&mine, &mut sources, "g1")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("--from = second") && err.contains("g1 differs in θ"),
            "{err}"
        );
        assert_eq!(sources[0].checked_equal, 1);
        mine.growth[0].phase_theta_rad[7][0] = f64::from_bits(0.1f64.to_bits() + 1);
        let one_bit = check_same(&mine, &mut sources[..1], "g1");
        assert!(
            one_bit.is_err(),
            "a one-ulp change in one phase must be seen"
        );
        mine.growth[0] = growth("g1", 0.1);
        mine.growth[0].tortuosity = 1.5;
        assert!(check_same(&mine, &mut sources[..1], "g1").is_err());
    }
}
