//! Progress display: an indicatif bar on a terminal, plain lines otherwise (logs, Slurm).

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// A progress reporter over a fraction in [0, 1].
pub struct Progress {
    bar: Option<ProgressBar>,
    label: String,
    last_line: Instant,
}

impl Progress {
    pub fn new(label: &str) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(1000);
            b.set_style(
                ProgressStyle::with_template(
                    "{prefix} [{bar:40}] {percent:>3}% {msg} ({elapsed} < {eta})",
                )
                .expect("template")
                .progress_chars("=> "),
            );
            b.set_prefix(label.to_string());
            b
        });
        Progress {
            bar,
            label: label.into(),
            last_line: Instant::now() - Duration::from_secs(3600),
        }
    }

    /// Updates the display; plain output prints at most one line every 10 s.
    pub fn update(&mut self, fraction: f64, msg: &str) {
        let f = fraction.clamp(0.0, 1.0);
        match &self.bar {
            Some(b) => {
                b.set_position((f * 1000.0) as u64);
                b.set_message(msg.to_string());
            }
            None => {
                if self.last_line.elapsed() >= Duration::from_secs(10) {
                    eprintln!("{}: {:5.1}% {msg}", self.label, 100.0 * f);
                    self.last_line = Instant::now();
                }
            }
        }
    }

    pub fn finish(&mut self, msg: &str) {
        match &self.bar {
            Some(b) => b.finish_with_message(msg.to_string()),
            None => eprintln!("{}: done {msg}", self.label),
        }
    }
}
