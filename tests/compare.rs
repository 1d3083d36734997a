//! `rootdem compare`: two folders that differ in one setting, paired run by run. Checked against
//! an independent join of the two aggregate.h5 files and against the swap invariance
//! compare(B, A) = −compare(A, B).

mod common;

use common::{opts, tmpdir};
use rootdem::aggregate::compare::compare;
use rootdem::ensemble::exec::run;
use rootdem::ensemble::{Job, Runners};
use std::collections::BTreeMap;
use std::path::Path;

const JOB: &str = "[ensemble]\nseeds = [1, 2, 3]\nprotocols = ['dense']\nbeta = [1.54]\nkb_n_m = [1e-6]\n[deposit]\ngrains = 200\n[growth]\nmax_length_m = 0.02\ndt_safety = 0.1\n[penetration]\nspeed_m_s = SPEED\n[root]\ngrowth_rate_m_s = RATE\n";

fn ensemble(name: &str, rate: f64, speed: f64) -> common::TestDir {
    let text = JOB
        .replace("RATE", &rate.to_string())
        .replace("SPEED", &speed.to_string());
    let job = Job::parse(&text).unwrap();
    let out = tmpdir(name);
    let summary = run(&job, &text, &Runners::builtin(), &opts(&out, 2)).unwrap();
    assert_eq!(summary.failed, 0);
    rootdem::aggregate::aggregate(&out).unwrap();
    out
}

/// seed -> headline S of the aggregate's /runs table.
fn s_by_seed(dir: &Path) -> BTreeMap<u64, f64> {
    let f = hdf5::File::open(dir.join("aggregate.h5")).unwrap();
    let g = f.group("runs").unwrap();
    let seeds: Vec<u64> = g.dataset("seed").unwrap().read_raw().unwrap();
    let s: Vec<f64> = g
        .dataset("shape_parameter_rad")
        .unwrap()
        .read_raw()
        .unwrap();
    seeds.into_iter().zip(s).collect()
}

#[test]
fn paired_differences_equal_an_independent_join_and_flip_sign_on_swap() {
    let a = ensemble("compare-a", 0.05, 0.1);
    let b = ensemble("compare-b", 0.08, 0.15);
    let (sa, sb) = (s_by_seed(&a), s_by_seed(&b));
    // Runs without a bulk window have no S (NaN); compare leaves those pairs out.
    let diffs: Vec<f64> = sa
        .iter()
        .map(|(k, v)| sb[k] - v)
        .filter(|d| d.is_finite())
        .collect();
    assert!(diffs.len() >= 2, "{sa:?} {sb:?}");
    let expected = diffs.iter().sum::<f64>() / diffs.len() as f64;

    let ab = compare(&a, &b).unwrap();
    let ba = compare(&b, &a).unwrap();
    assert_eq!(ab.cells.len(), 1);
    let (x, y) = (&ab.cells[0].s, &ba.cells[0].s);
    assert_eq!(x.pairs, diffs.len());
    assert!(
        (x.diff_mean - expected).abs() < 1e-12,
        "{x:?} vs {expected}"
    );
    assert!(
        diffs.iter().any(|d| *d != 0.0),
        "the settings must change S"
    );
    assert_eq!(x.diff_mean, -y.diff_mean);
    assert_eq!(x.p_value, y.p_value);
    assert_eq!(x.diff_half_width, y.diff_half_width);
    assert_eq!((x.a_mean, x.b_mean), (y.b_mean, y.a_mean));
    // The penetration tests (other push speed) are paired too.
    assert_eq!(ab.h.len(), 1);
    assert_eq!(ab.h[0].h.pairs, 3);
    assert_eq!(ab.h[0].h.diff_mean, -ba.h[0].h.diff_mean);
    // A folder against itself: no difference, p = 1.
    let aa = compare(&a, &a).unwrap();
    assert_eq!(aa.cells[0].s.diff_mean, 0.0);
    assert_eq!(aa.cells[0].s.p_value, 1.0);
    let share = aa.cells[0].ke_root_share_a;
    assert!(share > 0.0 && share < 1.0, "{share}");
    // One cell: the standardized pool is that cell's mean difference over its sd of A, computed
    // here from the join.
    let a_paired: Vec<f64> = sa
        .iter()
        .filter(|(k, v)| (sb[*k] - *v).is_finite())
        .map(|(_, v)| *v)
        .collect();
    let m = a_paired.iter().sum::<f64>() / a_paired.len() as f64;
    let sd = (a_paired.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (a_paired.len() - 1) as f64)
        .sqrt();
    let z = ab.standardized.as_ref().expect("a cell with spread");
    assert!((z.diff_mean - expected / sd).abs() < 1e-9, "{z:?}");
    assert_eq!(z.pairs, diffs.len());
    let csv = rootdem::aggregate::compare::csv_text(&ab).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 + 2, "{csv}");
    assert!(csv.lines().any(|l| l.starts_with("S_std,sd,")), "{csv}");
    same_from_the_aggregate_alone(&a, &b);
}

/// The aggregate files alone give what the run folders give: the same runs (θ at every window
/// phase, bit for bit), the same summary, and the same comparison and headline text, whether
/// named as files or as folders holding only them (a collaborator's copy); a file without the
/// tables it needs is refused with the field named.
fn same_from_the_aggregate_alone(a: &Path, b: &Path) {
    use rootdem::aggregate::compare::{csv_text, headline_deltas, headline_text, table_text};
    use rootdem::aggregate::read_back::load;
    let shared = tmpdir("compare-shared");
    for (name, dir) in [("a", a), ("b", b)] {
        std::fs::create_dir_all(shared.join(name)).unwrap();
        std::fs::copy(
            dir.join("aggregate.h5"),
            shared.join(name).join("aggregate.h5"),
        )
        .unwrap();
    }
    let (fa, fb) = (a.join("aggregate.h5"), b.join("aggregate.h5"));
    let (from_runs, from_file) = (load("A", a).unwrap(), load("A", &fa).unwrap());
    assert_eq!(from_runs.growth.len(), from_file.growth.len());
    assert!(from_runs.growth.iter().any(|g| !g.theta_rad.is_empty()));
    for (x, y) in from_runs.growth.iter().zip(&from_file.growth) {
        assert_eq!(x.phase_theta_rad, y.phase_theta_rad, "{}", x.id);
        assert_eq!(x.theta_rad, y.theta_rad);
        assert_eq!(
            x.shape_parameter_rad.to_bits(),
            y.shape_parameter_rad.to_bits()
        );
        assert_eq!(x.ke_root_share.to_bits(), y.ke_root_share.to_bits());
    }
    let summary = |c: &rootdem::aggregate::Collected| {
        let s = rootdem::aggregate::summarize_with(c, 0);
        format!("{:?}{:?}", s.cells, s.curves)
    };
    assert_eq!(summary(&from_runs), summary(&from_file));
    let text = |x: &Path, y: &Path| {
        let c = compare(x, y).unwrap();
        let h = headline_text(&headline_deltas(x, y).unwrap());
        format!("{}{}{h}", table_text(&c), csv_text(&c).unwrap())
    };
    let expected = text(a, b);
    assert_eq!(text(&fa, &fb), expected);
    assert_eq!(text(&shared.join("a"), &shared.join("b")), expected);
    // An aggregate without /theta_phases (as older versions wrote) cannot give the phase S.
    let old = shared.join("a").join("aggregate.h5");
    {
        let f = hdf5::File::open_rw(&old).unwrap();
        f.unlink("theta_phases").unwrap();
        rootdem::storage::checksum::seal(&f).unwrap();
    }
    let e = load("A", &old).unwrap_err().to_string();
    assert!(
        e.contains("A") && e.contains("/theta_phases") && e.contains("rootdem aggregate"),
        "{e}"
    );
}
