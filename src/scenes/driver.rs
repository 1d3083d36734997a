//! The one stepping contract: a [`Scene`] takes whole steps and is checked on absolute step
//! multiples; [`advance`] and [`drive`] are the only loops that step a scene, for the ensemble's
//! runners and the single-scene commands alike.
//!
//! **Exact resume.** Checks (monitor bounds, stop conditions, settling) fall on steps that are
//! multiples of [`Scene::check_interval`], counted from step 0 of the run, whatever the chunks a
//! caller cuts the run into. A checkpoint taken between two chunks holds everything the next
//! step reads ([`Scene::persist`]), so a resumed run takes the same steps and stops on the same
//! step as one never interrupted.

use crate::error::Result;

/// A simulation advanced step by step by [`advance`] and [`drive`].
pub trait Scene: Clone + Send + 'static {
    /// One whole time step of every part (integration and per-step bookkeeping).
    fn step(&mut self);
    /// `n` whole steps, bitwise equal to `n` calls of [`Scene::step`] (a scene may fuse the
    /// work between two steps, as [`crate::engine::Soil::steps`] does).
    fn step_n(&mut self, n: u64) {
        (0..n).for_each(|_| self.step());
    }
    /// Steps between two calls of [`Scene::check`].
    fn check_interval(&self) -> u64;
    /// Runs at every step that is a multiple of the check interval: the monitor's bounds (an
    /// error naming the cause stops the run) and the scene's stop conditions.
    fn check(&mut self) -> Result<()>;
    /// True once the scene has reached its end.
    fn done(&self) -> bool;
    /// Steps taken since the start of the run.
    fn steps(&self) -> u64;
    /// Fraction of the run done, in [0, 1].
    fn progress(&self) -> f64;
    /// A short status line for progress displays and logs.
    fn status(&self) -> String;
    /// Writes everything the next step reads into an open HDF5 file (a checkpoint).
    fn persist(&self, file: &hdf5::File) -> Result<()>;
}

/// The [`Scene`] of a scene on a loaded packing (`grow`, `penetrate`), which differ only in
/// their status line (`$status`): each steps with its own `step`, checks with `check_and_stop` every
/// `config.stepping.monitor.check_interval_steps`, ends with its `done` flag, and persists as
/// its result file, `$fill(file, scene, step attributes, no results)`.
macro_rules! packing_scene {
    ($scene:ty, $fill:path, $status:path) => {
        impl $crate::scenes::driver::Scene for $scene {
            fn step(&mut self) {
                <$scene>::step(self)
            }
            fn check_interval(&self) -> u64 {
                self.config.stepping.monitor.check_interval_steps
            }
            fn check(&mut self) -> $crate::error::Result<()> {
                self.check_and_stop()
            }
            fn done(&self) -> bool {
                self.done
            }
            fn steps(&self) -> u64 {
                self.soil.step
            }
            fn progress(&self) -> f64 {
                <$scene>::progress(self)
            }
            fn status(&self) -> String {
                $status(self)
            }
            fn persist(&self, file: &hdf5::File) -> $crate::error::Result<()> {
                let step = $crate::storage::soil_file::step_attrs(&self.soil);
                $fill(file, self, &step, &Vec::new())
            }
        }
    };
}
pub(crate) use packing_scene;

/// What the caller of [`drive`] does between chunks: progress, and for the ensemble's runners
/// checkpoints and stop requests. The defaults never checkpoint nor stop.
pub trait Control<S: Scene> {
    /// True when a checkpoint should be saved now.
    fn checkpoint_due(&self) -> bool {
        false
    }
    /// Saves a checkpoint of `scene`.
    fn save_checkpoint(&mut self, _scene: &S) -> Result<()> {
        Ok(())
    }
    /// True when the run should stop (after the checkpoint just saved).
    fn stop_requested(&self) -> bool {
        false
    }
    /// Shows progress after a chunk.
    fn progress(&mut self, _scene: &S) {}
}

/// A [`Control`] that only reports progress, through a closure.
pub struct OnProgress<F>(pub F);

impl<S: Scene, F: FnMut(&S)> Control<S> for OnProgress<F> {
    fn progress(&mut self, scene: &S) {
        (self.0)(scene)
    }
}

/// How [`drive`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Driven {
    /// The scene reached its end.
    Finished,
    /// A stop was requested; the scene's state is in the checkpoint just saved.
    Stopped,
}

/// Particle-steps in one chunk of a single command's run: about 0.3 s at the kernel's speed, so
/// progress (and a stop request) is seen within a second at any size.
pub const CHUNK_PARTICLE_STEPS: u64 = 10_000_000;

/// Steps per chunk for a scene of `particles` particles: [`CHUNK_PARTICLE_STEPS`] worth, at
/// least 1, at most `most`. Chunks never change results (checks fall on absolute steps).
pub fn chunk_steps(particles: usize, most: u64) -> u64 {
    (CHUNK_PARTICLE_STEPS / particles.max(1) as u64).clamp(1, most.max(1))
}

/// Advances `scene` by up to `max_steps` steps, checking it on every multiple of its check
/// interval; returns true when it is done.
pub fn advance<S: Scene>(scene: &mut S, max_steps: u64) -> Result<bool> {
    let every = scene.check_interval().max(1);
    let mut taken = 0;
    while !scene.done() && taken < max_steps {
        let chunk = (every - scene.steps() % every).min(max_steps - taken);
        scene.step_n(chunk);
        taken += chunk;
        if scene.steps().is_multiple_of(every) {
            scene.check()?;
        }
    }
    Ok(scene.done())
}

/// Advances `scene` to its end in chunks of `chunk_steps`; between chunks, saves a checkpoint
/// when `control` says one is due (and stops if asked to), and reports progress.
pub fn drive<S: Scene>(
    scene: &mut S,
    chunk_steps: u64,
    control: &mut impl Control<S>,
) -> Result<Driven> {
    while !advance(scene, chunk_steps)? {
        if control.checkpoint_due() {
            control.save_checkpoint(scene)?;
            if control.stop_requested() {
                return Ok(Driven::Stopped);
            }
        }
        control.progress(scene);
    }
    control.progress(scene);
    Ok(Driven::Finished)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A counter that records the steps at which it was checked.
    #[derive(Clone, Default)]
    struct Counter {
        steps: u64,
        checked_at: Vec<u64>,
        end: u64,
    }

    impl Scene for Counter {
        fn step(&mut self) {
            self.steps += 1;
        }
        fn check_interval(&self) -> u64 {
            7
        }
        fn check(&mut self) -> Result<()> {
            self.checked_at.push(self.steps);
            Ok(())
        }
        fn done(&self) -> bool {
            self.checked_at.last().is_some_and(|&s| s >= self.end)
        }
        fn steps(&self) -> u64 {
            self.steps
        }
        fn progress(&self) -> f64 {
            0.0
        }
        fn status(&self) -> String {
            String::new()
        }
        fn persist(&self, _file: &hdf5::File) -> Result<()> {
            Ok(())
        }
    }

    /// Checks land on multiples of the interval and the run ends on the same step however the
    /// calls cut it.
    #[test]
    fn checks_fall_on_absolute_multiples_whatever_the_chunks() {
        let mut whole = Counter {
            end: 100,
            ..Default::default()
        };
        advance(&mut whole, u64::MAX).unwrap();
        assert_eq!(
            whole.checked_at,
            (1..=15).map(|k| 7 * k).collect::<Vec<_>>()
        );
        for cut in [1, 3, 7, 10, 50] {
            let mut c = Counter {
                end: 100,
                ..Default::default()
            };
            while !advance(&mut c, cut).unwrap() {}
            assert_eq!(c.checked_at, whole.checked_at, "chunks of {cut}");
            assert_eq!(c.steps, whole.steps, "chunks of {cut}");
        }
    }

    /// `drive` checkpoints when due and stops when asked, before the scene is done.
    #[test]
    fn drive_checkpoints_and_stops_on_request() {
        struct StopAfterFirst {
            saved: Vec<u64>,
        }
        impl Control<Counter> for StopAfterFirst {
            fn checkpoint_due(&self) -> bool {
                true
            }
            fn save_checkpoint(&mut self, s: &Counter) -> Result<()> {
                self.saved.push(s.steps);
                Ok(())
            }
            fn stop_requested(&self) -> bool {
                !self.saved.is_empty()
            }
        }
        let mut c = Counter {
            end: 100,
            ..Default::default()
        };
        let mut ctl = StopAfterFirst { saved: Vec::new() };
        assert_eq!(drive(&mut c, 20, &mut ctl).unwrap(), Driven::Stopped);
        assert_eq!(ctl.saved, vec![20]);
        assert!(!c.done());
        let mut shown = 0;
        let r = drive(&mut c, 20, &mut OnProgress(|_: &Counter| shown += 1)).unwrap();
        assert_eq!(r, Driven::Finished);
        assert_eq!(c.steps, 105);
        assert!(shown >= 1);
    }
}
