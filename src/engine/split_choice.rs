//! Whether a soil takes the help its pool offers (timing only: split or not, the forces are the
//! same bits, so this choice never changes a result).
//!
//! Each cycle of helped evaluations starts with [`SplitChoice::PROBE`] run as one loop and as
//! many split, and the rest of the cycle uses the faster. What is timed is the whole step, from
//! one helped evaluation's start to the next: a split step also splits its kicks, and the
//! root's serial work between the evaluations reads grains of both shares, so a split contact
//! pass can win while the step loses (BENCHMARKS.md session 22). The probes compare medians,
//! so a step that also wrote a checkpoint or ran the monitor does not decide; a period that
//! spans an unhelped evaluation is not one step and is left out. A cycle is
//! [`SplitChoice::FIRST`] evaluations long and doubles (up to [`SplitChoice::LONGEST`]) each
//! time splitting loses, because on a loaded machine a split can wait a whole scheduler slice
//! for its helper and even the probes cost. A split pays from about a thousand grains where
//! the cores share a cache, and loses where each hand-over crosses between caches, a state
//! the host can change over minutes (BENCHMARKS.md sessions 21-22).

use std::time::Instant;

/// Probes per mode in each cycle.
const PROBE: usize = 8;

#[derive(Clone, Debug)]
pub(crate) struct SplitChoice {
    /// Index in this cycle of the next helped evaluation, and the cycle's length.
    phase: u64,
    cycle: u64,
    /// The probes' step periods this cycle, one loop then split, s (NaN: not measured).
    periods: [[f64; PROBE]; 2],
    use_split: bool,
    /// Start of the last helped evaluation and whether it was split (None after a step that
    /// was not helped: the next period would not be one step).
    last: Option<(Instant, bool)>,
}

impl Default for SplitChoice {
    fn default() -> Self {
        SplitChoice {
            phase: 0,
            cycle: Self::FIRST,
            periods: [[f64::NAN; PROBE]; 2],
            use_split: false,
            last: None,
        }
    }
}

impl SplitChoice {
    const FIRST: u64 = 1024;
    const LONGEST: u64 = 1 << 20;
    const PROBE: u64 = PROBE as u64;

    /// Whether the helped evaluation starting at `now` is split. Books the period since the
    /// last one's start (a whole step in that one's mode) if that was a probe.
    pub(crate) fn next(&mut self, now: Instant) -> bool {
        if let Some((then, was_split)) = self.last
            && (1..=2 * Self::PROBE).contains(&self.phase)
        {
            let k = ((self.phase - 1) % Self::PROBE) as usize;
            self.periods[was_split as usize][k] = now.duration_since(then).as_secs_f64();
        }
        if self.phase == 2 * Self::PROBE {
            self.decide();
        }
        if self.phase >= self.cycle {
            self.phase = 0;
            self.periods = [[f64::NAN; PROBE]; 2];
        }
        let split = match self.phase {
            p if p < Self::PROBE => false,
            p if p < 2 * Self::PROBE => true,
            _ => self.use_split,
        };
        self.last = Some((now, split));
        self.phase += 1;
        split
    }

    /// An evaluation without help: the period from the last helped one to the next is not a
    /// step and is not booked.
    pub(crate) fn interrupt(&mut self) {
        self.last = None;
    }

    /// Ends the probes: split for the rest of the cycle if its median step was shorter (the
    /// one loop, and the same cycle, if either mode has no measured step).
    fn decide(&mut self) {
        let [one_loop, split] = self.periods.map(median);
        if one_loop.is_nan() || split.is_nan() {
            self.use_split = false;
            return;
        }
        self.use_split = split < one_loop;
        self.cycle = if self.use_split {
            Self::FIRST
        } else {
            (2 * self.cycle).min(Self::LONGEST)
        };
    }
}

/// The median of the measured periods (NaN if none), s.
fn median(v: [f64; PROBE]) -> f64 {
    let mut m: Vec<f64> = v.into_iter().filter(|t| !t.is_nan()).collect();
    m.sort_unstable_by(f64::total_cmp);
    match m.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => m[n / 2],
        n => 0.5 * (m[n / 2 - 1] + m[n / 2]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// Drives `c` with helped evaluations whose steps take `step(phase, split)` µs; returns the
    /// modes chosen.
    fn drive(c: &mut SplitChoice, n: u64, step: impl Fn(u64, bool) -> u64) -> Vec<bool> {
        let mut now = Instant::now();
        (0..n)
            .map(|k| {
                let split = c.next(now);
                now += Duration::from_micros(step(k, split));
                split
            })
            .collect()
    }

    /// The faster mode by whole steps is taken for the rest of the cycle, and a lost probe
    /// doubles the cycle; one slow step (a checkpoint) among the probes does not decide.
    #[test]
    fn the_faster_whole_step_is_taken_and_an_outlier_does_not_decide() {
        let mut c = SplitChoice::default();
        let n = 2 * SplitChoice::PROBE;
        // Split steps 8 µs against 12, but a 5 ms step among the split probes.
        let modes = drive(&mut c, n + 10, |k, s| match (k, s) {
            (12, _) => 5000,
            (_, true) => 8,
            _ => 12,
        });
        assert_eq!(&modes[..8], &[false; 8]);
        assert_eq!(&modes[8..16], &[true; 8]);
        assert!(modes[16..].iter().all(|&s| s), "split is faster: {modes:?}");
        assert_eq!(c.cycle, SplitChoice::FIRST);
        // Split steps 20 µs: the one loop is kept, and each lost probe doubles the cycle.
        let mut c = SplitChoice::default();
        let second = 2 * SplitChoice::FIRST as usize;
        let modes = drive(
            &mut c,
            second as u64 + n + 10,
            |_, s| if s { 20 } else { 12 },
        );
        assert!(
            !modes[16..second].iter().any(|&s| s),
            "one loop for the rest of the cycle"
        );
        assert_eq!(
            &modes[second..second + 8],
            &[false; 8],
            "probes again after 2048"
        );
        assert_eq!(&modes[second + 8..second + 16], &[true; 8]);
        assert!(!modes[second + 16..].iter().any(|&s| s));
        assert_eq!(c.cycle, 4 * SplitChoice::FIRST, "lost twice");
    }

    /// A period across an unhelped evaluation is left out: a long gap among the split probes
    /// (the other worker busy meanwhile) does not make the one loop win, and with every split
    /// period left out the one loop is kept without doubling the cycle.
    #[test]
    fn periods_across_unhelped_evaluations_are_left_out() {
        let mut now = Instant::now();
        let mut c = SplitChoice::default();
        for k in 0..20 {
            let split = c.next(now);
            if (9..16).contains(&k) {
                c.interrupt();
                now += Duration::from_millis(50);
            }
            now += Duration::from_micros(if split { 8 } else { 12 });
        }
        assert!(c.use_split, "the one split period measured decides");
        let mut c = SplitChoice::default();
        for k in 0..20 {
            let split = c.next(now);
            if (8..16).contains(&k) {
                c.interrupt();
            }
            now += Duration::from_micros(if split { 8 } else { 12 });
        }
        assert!(!c.use_split);
        assert_eq!(c.cycle, SplitChoice::FIRST);
    }
}
