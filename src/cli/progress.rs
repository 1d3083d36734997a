//! The one progress display: indicatif bars on a terminal (an overall bar weighted by the runs'
//! estimated costs left for this session, [`CostProgress`], and one bar per active run), plain
//! lines otherwise (logs, Slurm): one line
//! per started and finished run, each finished one followed by the overall `[k/N runs, P% of
//! the estimated cost, …, about T left]`. It is the ensemble's [`Observer`]; a single-scene
//! command is an ensemble of one run ([`Progress::single`]). `-q` shows nothing, `-v` also
//! lists the runs with their cost weights and shows each run's progress more often.

use crate::ensemble::observer::{CostProgress, Ended, human_duration};
use crate::ensemble::{Observer, PlannedRun};
use crate::error::Result;
use crate::scenes::driver::{OnProgress, Scene, chunk_steps, drive};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// How much the commands say on stderr (global `-q` / `-v`; errors are always shown).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verbosity {
    Quiet,
    Normal,
    Verbose,
}

static VERBOSITY: OnceLock<Verbosity> = OnceLock::new();

/// Sets the verbosity once, from the command line.
pub fn set_verbosity(v: Verbosity) {
    let _ = VERBOSITY.set(v);
}

/// The verbosity the command line asked for (normal if it said nothing).
pub fn verbosity() -> Verbosity {
    VERBOSITY.get().copied().unwrap_or(Verbosity::Normal)
}

/// Progress of one or more runs.
pub struct Progress {
    verbosity: Verbosity,
    multi: Option<MultiProgress>,
    overall: Option<ProgressBar>,
    bars: HashMap<usize, ProgressBar>,
    labels: HashMap<usize, String>,
    last_line: HashMap<usize, Instant>,
    /// Least time between two plain progress lines of a run.
    every: Duration,
    /// Indentation of plain progress lines (ensembles indent theirs under the run lines).
    indent: &'static str,
    cost: CostProgress,
    began: Instant,
}

impl Progress {
    /// The display of an ensemble run: bars on a terminal.
    pub fn ensemble() -> Self {
        let verbosity = verbosity();
        let shown = verbosity > Verbosity::Quiet;
        Progress {
            verbosity,
            multi: (shown && std::io::stderr().is_terminal()).then(MultiProgress::new),
            overall: None,
            bars: HashMap::new(),
            labels: HashMap::new(),
            last_line: HashMap::new(),
            every: Duration::from_secs(if verbosity == Verbosity::Verbose {
                10
            } else {
                60
            }),
            indent: "  ",
            cost: CostProgress::default(),
            began: Instant::now(),
        }
    }

    /// The display of one scene named `label` (deposit, grow, penetrate).
    pub fn single(label: &str) -> Self {
        let mut p = Progress {
            indent: "",
            every: Duration::from_secs(10),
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
            None if self.shown() => eprintln!("{}: done {msg}", self.label(0)),
            None => {}
        }
    }

    fn shown(&self) -> bool {
        self.verbosity > Verbosity::Quiet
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

    /// The overall bar follows the cost-weighted share and says k/N and the time left.
    fn update_overall(&self) {
        if let Some(o) = &self.overall {
            let (k, n) = self.cost.counts();
            let left = match self.cost.eta_s(self.began.elapsed().as_secs_f64()) {
                Some(s) => format!("about {} left", human_duration(s)),
                None => "time left not known yet".into(),
            };
            o.set_position((1000.0 * self.cost.fraction()) as u64);
            o.set_message(format!("{k}/{n} runs, {left}"));
        }
    }
}

impl Observer for Progress {
    fn begin(&mut self, runs: &[PlannedRun]) {
        self.cost = CostProgress::new(runs);
        self.began = Instant::now();
        if self.verbosity == Verbosity::Verbose {
            let total: f64 = runs.iter().map(|r| r.cost).sum();
            for r in runs {
                self.line(&format!(
                    "plan {} : {:.2e} particle-steps ({:.1}% of the cost)",
                    r.id,
                    r.cost,
                    100.0 * r.cost / total.max(f64::MIN_POSITIVE)
                ));
            }
        }
        if let Some(m) = &self.multi {
            let b = m.add(ProgressBar::new(1000));
            b.set_style(
                ProgressStyle::with_template("runs [{bar:40}] {percent:>3}% of the cost, {msg}")
                    .expect("template")
                    .progress_chars("=> "),
            );
            self.overall = Some(b);
            self.update_overall();
        }
    }

    /// Warnings are shown at every verbosity (`-q` keeps errors and warnings).
    fn warning(&mut self, text: &str) {
        let text = format!("rootdem: warning: {text}");
        match &self.multi {
            Some(m) => {
                let _ = m.println(&text);
            }
            None => eprintln!("{text}"),
        }
    }
    fn line(&mut self, text: &str) {
        match &self.multi {
            Some(m) => {
                let _ = m.println(text);
            }
            None if self.shown() => eprintln!("{text}"),
            None => {}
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
        self.cost.progress(index, f);
        if let Some(b) = self.bars.get(&index) {
            b.set_position((f * 1000.0) as u64);
            b.set_message(msg.to_string());
            self.update_overall();
            return;
        }
        let due = self
            .last_line
            .get(&index)
            .is_none_or(|t| t.elapsed() >= self.every);
        if due && self.shown() {
            eprintln!("{}{id}: {:5.1}% {msg}", self.indent, 100.0 * f);
            self.last_line.insert(index, Instant::now());
        }
    }

    fn finished(&mut self, index: usize, _id: &str, how: Ended) {
        self.cost.finished(index, how);
        if let Some(b) = self.bars.remove(&index) {
            b.finish_and_clear();
            if let Some(m) = &self.multi {
                m.remove(&b);
            }
        }
        if self.overall.is_some() {
            self.update_overall();
        } else if self.shown() {
            eprintln!("{}", self.cost.summary(self.began.elapsed().as_secs_f64()));
        }
    }

    fn end(&mut self) {
        if let Some(o) = self.overall.take() {
            o.finish_and_clear();
        }
        self.multi = None;
    }
}

/// Drives `scene` (of `grains` grains) to its end under the one-line progress display.
pub fn drive_with_progress<S: Scene>(
    scene: &mut S,
    label: &str,
    grains: usize,
    status: impl Fn(&S) -> String,
) -> Result<()> {
    let mut bar = Progress::single(label);
    let chunk = chunk_steps(grains, 20_000);
    let mut on_progress = OnProgress(|s: &S| bar.update(s.progress(), &status(s)));
    drive(scene, chunk, &mut on_progress)?;
    bar.finish("");
    Ok(())
}
