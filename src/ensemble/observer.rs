//! What the scheduler tells whoever watches an ensemble run: the CLI's progress display
//! implements [`Observer`]; the library itself prints nothing ([`Silent`]) or plain lines
//! ([`Lines`]).

use std::collections::{HashMap, HashSet};
use std::time::{Duration, Instant};

/// A run the scheduler is about to do, with its estimated cost (particle-steps, the plan's cost
/// model) and the share of it done in earlier sessions, so a display can weight progress and
/// ETA by what is left.
#[derive(Clone, Debug)]
pub struct PlannedRun {
    pub index: usize,
    pub id: String,
    pub cost: f64,
    /// Fraction done before this session, in [0, 1]: an interrupted run's last recorded
    /// progress (it resumes from its checkpoint), else 0.
    pub done: f64,
}

/// How a run left the session, as far as its cost goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// Computed to its end in this session.
    Completed,
    /// Failed, interrupted, or found done by another runner: the rest of its cost is no
    /// longer this session's (neither done by it nor left for it).
    Dropped,
}

/// Receives the scheduler's events, on the coordinating thread, in order.
pub trait Observer {
    /// The runs to do in this session (not those already done).
    fn begin(&mut self, _runs: &[PlannedRun]) {}
    /// A line for the user (start, finish, redo notes; the closing table).
    fn line(&mut self, _text: &str) {}
    /// A warning while a run goes on (e.g. a refused checkpoint): shown even when lines are not.
    fn warning(&mut self, _text: &str) {}
    /// Run `index` started.
    fn started(&mut self, _index: usize, _id: &str) {}
    /// Run `index` is `fraction` (in [0, 1]) done; `msg` is its short status.
    fn progress(&mut self, _index: usize, _id: &str, _fraction: f64, _msg: &str) {}
    /// Run `index` ended (done, failed or interrupted), or another runner was found to have
    /// done it.
    fn finished(&mut self, _index: usize, _id: &str, _how: Ended) {}
    /// No run is active any more; lines after this come after every bar.
    fn end(&mut self) {}
}

/// Shows nothing (tests, `--quiet`).
pub struct Silent;

impl Observer for Silent {}

/// Plain lines on stderr: every line, and a run's progress at most every 10 s.
#[derive(Default)]
pub struct Lines {
    last_line: HashMap<usize, Instant>,
}

impl Observer for Lines {
    fn line(&mut self, text: &str) {
        eprintln!("{text}");
    }
    fn warning(&mut self, text: &str) {
        eprintln!("rootdem: warning: {text}");
    }
    fn progress(&mut self, index: usize, id: &str, fraction: f64, msg: &str) {
        let due = self
            .last_line
            .get(&index)
            .is_none_or(|t| t.elapsed() >= Duration::from_secs(10));
        if due {
            eprintln!("  {id}: {:5.1}% {msg}", 100.0 * fraction.clamp(0.0, 1.0));
            self.last_line.insert(index, Instant::now());
        }
    }
}

/// A session's progress weighted by the runs' estimated costs: the share of this session's
/// cost done and an ETA from this session's rate. The session's cost counts only what is left
/// of each run (a resumed run's earlier share is neither this session's cost nor its work), and
/// a run that stops early gives up the rest of its cost.
#[derive(Clone, Debug, Default)]
pub struct CostProgress {
    cost: HashMap<usize, f64>,
    /// The plan's fraction done before the session, until the run reports its own first one
    /// (where it really resumed: an older checkpoint if the last was refused).
    start: HashMap<usize, f64>,
    reported: HashSet<usize>,
    /// Latest fraction of each run.
    now: HashMap<usize, f64>,
    /// Runs whose rest is no longer this session's ([`Ended::Dropped`]).
    dropped: HashSet<usize>,
    finished: usize,
}

impl CostProgress {
    pub fn new(runs: &[PlannedRun]) -> Self {
        let cost = runs.iter().map(|r| (r.index, r.cost.max(0.0))).collect();
        let start: HashMap<usize, f64> = runs
            .iter()
            .map(|r| (r.index, r.done.clamp(0.0, 1.0)))
            .collect();
        CostProgress {
            cost,
            now: start.clone(),
            start,
            ..Default::default()
        }
    }

    /// Run `index` is `fraction` done.
    pub fn progress(&mut self, index: usize, fraction: f64) {
        let f = fraction.clamp(0.0, 1.0);
        if self.reported.insert(index) {
            self.start.insert(index, f);
        }
        self.now.insert(index, f);
    }

    /// Run `index` ended: done to the end, or its rest dropped from the session's cost.
    pub fn finished(&mut self, index: usize, how: Ended) {
        match how {
            Ended::Completed => {
                self.now.insert(index, 1.0);
            }
            Ended::Dropped => {
                self.dropped.insert(index);
            }
        }
        self.finished += 1;
    }

    /// Runs ended and runs of the session.
    pub fn counts(&self) -> (usize, usize) {
        (self.finished, self.cost.len())
    }

    /// Share of the session's cost done, in [0, 1] (1 with nothing to do).
    pub fn fraction(&self) -> f64 {
        let total = self.total();
        if total <= 0.0 {
            return 1.0;
        }
        (self.worked() / total).clamp(0.0, 1.0)
    }

    /// Seconds left at the rate of this session so far (`elapsed_s` since it began); None
    /// before any work is measured.
    pub fn eta_s(&self, elapsed_s: f64) -> Option<f64> {
        let worked = self.worked();
        let left = self.total() - worked;
        (worked > 0.0 && elapsed_s > 0.0).then(|| left.max(0.0) * elapsed_s / worked)
    }

    /// The session's cost: Σ cost_i (end_i − start_i), end 1, or where a dropped run stopped.
    fn total(&self) -> f64 {
        self.weighted(|i, _| {
            if self.dropped.contains(&i) {
                self.now[&i]
            } else {
                1.0
            }
        })
    }

    /// The session's work so far: Σ cost_i (now_i − start_i).
    fn worked(&self) -> f64 {
        self.weighted(|_, now| now)
    }

    /// Σ cost_i (end(i, now_i) − start_i) over the session's runs.
    fn weighted(&self, end: impl Fn(usize, f64) -> f64) -> f64 {
        self.cost
            .iter()
            .map(|(&i, &c)| c * (end(i, self.now[&i]) - self.start[&i]).max(0.0))
            .sum()
    }

    /// `[k/N runs, P% of the estimated cost, T elapsed, about U left]`.
    pub fn summary(&self, elapsed_s: f64) -> String {
        let (k, n) = self.counts();
        let eta = match self.eta_s(elapsed_s) {
            Some(s) => format!("about {} left", human_duration(s)),
            None => "time left not known yet".into(),
        };
        format!(
            "[{k}/{n} runs, {:.0}% of the estimated cost, {} elapsed, {eta}]",
            100.0 * self.fraction(),
            human_duration(elapsed_s)
        )
    }
}

/// A duration for people: "0.4 s", "42 s", "3 min 20 s", "2 h 5 min", "27 h", "12 days".
pub fn human_duration(seconds: f64) -> String {
    if !seconds.is_finite() || seconds < 0.0 {
        return "unknown".into();
    }
    let s = seconds.round() as u64;
    match seconds {
        x if x < 9.95 => format!("{x:.1} s"),
        x if x < 59.5 => format!("{s} s"),
        x if x < 3599.5 => match (s / 60, s % 60) {
            (m, 0) => format!("{m} min"),
            (m, r) => format!("{m} min {r} s"),
        },
        x if x < 10.0 * 3600.0 => {
            let m = (x / 60.0).round() as u64;
            match (m / 60, m % 60) {
                (h, 0) => format!("{h} h"),
                (h, r) => format!("{h} h {r} min"),
            }
        }
        x if x < 72.0 * 3600.0 => format!("{} h", (x / 3600.0).round()),
        x => format!("{} days", (x / 86_400.0).round()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs of these costs and shares done before the session.
    fn runs(costs: &[f64], done: &[f64]) -> Vec<PlannedRun> {
        costs
            .iter()
            .zip(done)
            .enumerate()
            .map(|(i, (&c, &d))| PlannedRun {
                index: i,
                id: format!("r{i}"),
                cost: c,
                done: d,
            })
            .collect()
    }

    /// One run of cost 3 done and one of cost 1 untouched: 3/4 of the cost is done, whatever
    /// the run count says (1/2).
    #[test]
    fn progress_is_weighted_by_cost() {
        let mut p = CostProgress::new(&runs(&[3.0, 1.0], &[0.0, 0.0]));
        p.progress(0, 0.0);
        p.finished(0, Ended::Completed);
        assert_eq!(p.counts(), (1, 2));
        assert!((p.fraction() - 0.75).abs() < 1e-12);
        // 3 units in 30 s: the last unit takes 10 s more.
        assert!((p.eta_s(30.0).unwrap() - 10.0).abs() < 1e-9);
    }

    /// A run interrupted at 60 % in an earlier session brings only its 40 % to this one: of
    /// cost 10 beside a fresh run of cost 4, the session's cost is 4 + 4 = 8. Finishing the
    /// resumed run is half of it (it was 10/14 counting the whole run as this session's), and
    /// 4 units in 20 s leave 20 s.
    #[test]
    fn a_resumed_run_brings_only_its_remaining_cost() {
        let mut p = CostProgress::new(&runs(&[10.0, 4.0], &[0.6, 0.0]));
        assert_eq!(p.fraction(), 0.0);
        assert_eq!(p.eta_s(5.0), None);
        p.progress(0, 0.6);
        assert_eq!(p.eta_s(5.0), None);
        p.progress(0, 0.8);
        assert!((p.fraction() - 0.25).abs() < 1e-12);
        // 2 units in 10 s, 6 units left: 30 s.
        assert!((p.eta_s(10.0).unwrap() - 30.0).abs() < 1e-9);
        p.finished(0, Ended::Completed);
        assert!((p.fraction() - 0.5).abs() < 1e-12);
        assert!((p.eta_s(20.0).unwrap() - 20.0).abs() < 1e-9);
        assert!(
            p.summary(20.0)
                .starts_with("[1/2 runs, 50% of the estimated cost")
        );
    }

    /// A run that resumes from an older checkpoint than the plan knew (its last one refused)
    /// starts where it reports first: the work it redoes is this session's.
    #[test]
    fn a_run_starts_where_it_first_reports() {
        let mut p = CostProgress::new(&runs(&[10.0], &[0.6]));
        p.progress(0, 0.2);
        p.progress(0, 0.6);
        assert!((p.fraction() - 0.5).abs() < 1e-12);
    }

    /// A run that fails (or is interrupted) at 30 % of cost 6 gives up the rest: the session's
    /// cost is 1.8 + 2, its work 1.8, and the rate counts only the work done.
    #[test]
    fn a_stopped_run_gives_up_the_rest_of_its_cost() {
        let mut p = CostProgress::new(&runs(&[6.0, 2.0], &[0.0, 0.0]));
        p.progress(0, 0.0);
        p.progress(0, 0.3);
        p.finished(0, Ended::Dropped);
        assert!((p.fraction() - 1.8 / 3.8).abs() < 1e-12);
        // 1.8 units in 9 s, 2 units left: 10 s.
        assert!((p.eta_s(9.0).unwrap() - 10.0).abs() < 1e-9);
        p.finished(1, Ended::Dropped);
        assert_eq!(p.fraction(), 1.0);
    }

    #[test]
    fn durations_read_like_a_person_writes_them() {
        assert_eq!(human_duration(0.42), "0.4 s");
        assert_eq!(human_duration(42.0), "42 s");
        assert_eq!(human_duration(200.0), "3 min 20 s");
        assert_eq!(human_duration(180.0), "3 min");
        assert_eq!(human_duration(7500.0), "2 h 5 min");
        assert_eq!(human_duration(27.0 * 3600.0 + 100.0), "27 h");
        assert_eq!(human_duration(12.0 * 86_400.0), "12 days");
        assert_eq!(human_duration(f64::NAN), "unknown");
    }
}
