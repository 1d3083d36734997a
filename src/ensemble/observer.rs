//! What the scheduler tells whoever watches an ensemble run: the CLI's progress display
//! implements [`Observer`]; the library itself prints nothing ([`Silent`]) or plain lines
//! ([`Lines`]).

use std::collections::HashMap;
use std::time::{Duration, Instant};

/// A run the scheduler is about to do, with its estimated cost (particle-steps, the plan's cost
/// model), so a display can weight progress and ETA by it.
#[derive(Clone, Debug)]
pub struct PlannedRun {
    pub index: usize,
    pub id: String,
    pub cost: f64,
}

/// Receives the scheduler's events, on the coordinating thread, in order.
pub trait Observer {
    /// The runs to do in this session (not those already done).
    fn begin(&mut self, _runs: &[PlannedRun]) {}
    /// A line for the user (start, finish, redo notes; the closing table).
    fn line(&mut self, _text: &str) {}
    /// Run `index` started.
    fn started(&mut self, _index: usize, _id: &str) {}
    /// Run `index` is `fraction` (in [0, 1]) done; `msg` is its short status.
    fn progress(&mut self, _index: usize, _id: &str, _fraction: f64, _msg: &str) {}
    /// Run `index` ended (done, failed or interrupted), or another runner was found to have
    /// done it.
    fn finished(&mut self, _index: usize, _id: &str) {}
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

/// A session's progress weighted by the runs' estimated costs: the share of the cost done and
/// an ETA from this session's rate (a resumed run's earlier share is not this session's work).
#[derive(Clone, Debug, Default)]
pub struct CostProgress {
    cost: HashMap<usize, f64>,
    /// Latest fraction of each run, and the fraction it had when this session first saw it.
    now: HashMap<usize, f64>,
    first: HashMap<usize, f64>,
    total: f64,
    finished: usize,
}

impl CostProgress {
    pub fn new(runs: &[PlannedRun]) -> Self {
        let cost: HashMap<usize, f64> = runs.iter().map(|r| (r.index, r.cost.max(0.0))).collect();
        let total = cost.values().sum();
        CostProgress {
            cost,
            total,
            ..Default::default()
        }
    }

    /// Run `index` is `fraction` done.
    pub fn progress(&mut self, index: usize, fraction: f64) {
        let f = fraction.clamp(0.0, 1.0);
        self.first.entry(index).or_insert(f);
        self.now.insert(index, f);
    }

    /// Run `index` ended: its cost counts as spent (done, failed or interrupted, nothing of it
    /// is left for this session).
    pub fn finished(&mut self, index: usize) {
        self.first.entry(index).or_insert(0.0);
        self.now.insert(index, 1.0);
        self.finished += 1;
    }

    /// Runs ended and runs of the session.
    pub fn counts(&self) -> (usize, usize) {
        (self.finished, self.cost.len())
    }

    /// Share of the session's cost done, in [0, 1] (1 with nothing to do).
    pub fn fraction(&self) -> f64 {
        if self.total <= 0.0 {
            return 1.0;
        }
        self.weighted(|_, f| f) / self.total
    }

    /// Seconds left at the rate of this session so far (`elapsed_s` since it began); None
    /// before any work is measured.
    pub fn eta_s(&self, elapsed_s: f64) -> Option<f64> {
        let worked = self.weighted(|first, f| f - first);
        let left = self.total - self.weighted(|_, f| f);
        (worked > 0.0 && elapsed_s > 0.0).then(|| left.max(0.0) * elapsed_s / worked)
    }

    /// Σ cost_i g(first_i, now_i) over the runs seen.
    fn weighted(&self, g: impl Fn(f64, f64) -> f64) -> f64 {
        self.now
            .iter()
            .map(|(i, &f)| self.cost.get(i).copied().unwrap_or(0.0) * g(self.first[i], f))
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

    fn runs(costs: &[f64]) -> Vec<PlannedRun> {
        costs
            .iter()
            .enumerate()
            .map(|(i, &c)| PlannedRun {
                index: i,
                id: format!("r{i}"),
                cost: c,
            })
            .collect()
    }

    /// One run of cost 3 done and one of cost 1 untouched: 3/4 of the cost is done, whatever
    /// the run count says (1/2).
    #[test]
    fn progress_is_weighted_by_cost() {
        let mut p = CostProgress::new(&runs(&[3.0, 1.0]));
        p.progress(0, 0.0);
        p.finished(0);
        assert_eq!(p.counts(), (1, 2));
        assert!((p.fraction() - 0.75).abs() < 1e-12);
        // 3 units in 30 s: the last unit takes 10 s more.
        assert!((p.eta_s(30.0).unwrap() - 10.0).abs() < 1e-9);
    }

    /// A resumed run that starts at 60 % counts only its new 40 % as this session's work.
    #[test]
    fn resumed_share_is_not_session_work() {
        let mut p = CostProgress::new(&runs(&[10.0]));
        assert_eq!(p.eta_s(5.0), None);
        p.progress(0, 0.6);
        assert_eq!(p.eta_s(5.0), None);
        p.progress(0, 0.8);
        // 2 units in 10 s, 2 units left: 10 s.
        assert!((p.eta_s(10.0).unwrap() - 10.0).abs() < 1e-9);
        assert!((p.fraction() - 0.8).abs() < 1e-12);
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
