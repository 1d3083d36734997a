//! The one progress display: indicatif bars on a terminal (an overall bar and one per active
//! run), plain lines otherwise (logs, Slurm). It is the ensemble's [`Observer`]; a single-scene
//! command is an ensemble of one run ([`Progress::single`]).

use crate::ensemble::{Observer, PlannedRun};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Progress of one or more runs.
pub struct Progress {
    multi: Option<MultiProgress>,
    overall: Option<ProgressBar>,
    bars: HashMap<usize, ProgressBar>,
    labels: HashMap<usize, String>,
    last_line: HashMap<usize, Instant>,
    /// Indentation of plain progress lines (ensembles indent theirs under the run lines).
    indent: &'static str,
    finished: u64,
}

impl Progress {
    /// The display of an ensemble run: bars on a terminal.
    pub fn ensemble() -> Self {
        Progress {
            multi: std::io::stderr().is_terminal().then(MultiProgress::new),
            overall: None,
            bars: HashMap::new(),
            labels: HashMap::new(),
            last_line: HashMap::new(),
            indent: "  ",
            finished: 0,
        }
    }

    /// The display of one scene named `label` (deposit, grow, penetrate).
    pub fn single(label: &str) -> Self {
        let mut p = Progress {
            indent: "",
            ..Progress::ensemble()
        };
        p.started(0, label);
        p
    }

    /// Updates the single scene's display.
    pub fn update(&mut self, fraction: f64, msg: &str) {
        let label = self.label(0);
        self.progress(0, &label, fraction, msg);
    }

    /// Ends the single scene's display with `msg`.
    pub fn finish(&mut self, msg: &str) {
        match self.bars.remove(&0) {
            Some(b) => b.finish_with_message(msg.to_string()),
            None => eprintln!("{}: done {msg}", self.label(0)),
        }
    }

    fn label(&self, index: usize) -> String {
        self.labels.get(&index).cloned().unwrap_or_default()
    }

    /// A run's bar: under the overall bar in an ensemble, with its own ETA for one scene.
    fn bar_style(&self) -> ProgressStyle {
        let template = if self.indent.is_empty() {
            "{prefix} [{bar:40}] {percent:>3}% {msg} ({elapsed} < {eta})"
        } else {
            "  {prefix:40} [{bar:30}] {percent:>3}% {msg}"
        };
        ProgressStyle::with_template(template)
            .expect("template")
            .progress_chars("=> ")
    }
}

impl Observer for Progress {
    fn begin(&mut self, runs: &[PlannedRun]) {
        if let Some(m) = &self.multi {
            let b = m.add(ProgressBar::new(runs.len() as u64));
            b.set_style(
                ProgressStyle::with_template(
                    "runs [{bar:40}] {pos}/{len} ({elapsed} < {eta}) {msg}",
                )
                .expect("template")
                .progress_chars("=> "),
            );
            self.overall = Some(b);
        }
    }

    fn line(&mut self, text: &str) {
        match &self.multi {
            Some(m) => {
                let _ = m.println(text);
            }
            None => eprintln!("{text}"),
        }
    }

    fn started(&mut self, index: usize, id: &str) {
        self.labels.insert(index, id.to_string());
        if let Some(m) = &self.multi {
            let b = m.add(ProgressBar::new(1000));
            b.set_style(self.bar_style());
            b.set_prefix(id.to_string());
            self.bars.insert(index, b);
        }
    }

    fn progress(&mut self, index: usize, id: &str, fraction: f64, msg: &str) {
        let f = fraction.clamp(0.0, 1.0);
        if let Some(b) = self.bars.get(&index) {
            b.set_position((f * 1000.0) as u64);
            b.set_message(msg.to_string());
            return;
        }
        let due = self
            .last_line
            .get(&index)
            .is_none_or(|t| t.elapsed() >= Duration::from_secs(10));
        if due {
            eprintln!("{}{id}: {:5.1}% {msg}", self.indent, 100.0 * f);
            self.last_line.insert(index, Instant::now());
        }
    }

    fn finished(&mut self, index: usize, _id: &str) {
        self.finished += 1;
        if let Some(b) = self.bars.remove(&index) {
            b.finish_and_clear();
            if let Some(m) = &self.multi {
                m.remove(&b);
            }
        }
        if let Some(o) = &self.overall {
            o.set_position(self.finished);
        }
    }

    fn end(&mut self) {
        if let Some(o) = self.overall.take() {
            o.finish_and_clear();
        }
        self.multi = None;
    }
}
