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
    /// Run `index` ended (done, failed or interrupted).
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
