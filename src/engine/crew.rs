//! A soil's crew: helper threads that stay with one soil between its force evaluations.
//!
//! A split contact pass ([`super::split`]) at 1500 grains takes a few microseconds; a rayon
//! fork-join per pass let the idle worker fall asleep between passes and wake (a futex and a
//! scheduler slice) at every one, which cost more than the split saved (BENCHMARKS.md session
//! 21: 2 threads ran at 11-23 ns per particle-step against 13 on one). Here a helper, once
//! started on an idle pool worker, spins on the crew's job word and takes shares the moment the
//! soil posts them. Shares are claimed, not assigned: the leader (the soil's own thread) takes
//! whatever share is left, so a helper that never comes or has left costs nothing but the
//! split, and results never depend on who ran a share.
//!
//! The job word packs the epoch (one per posted pass), its share count and the next unclaimed
//! share; a helper claims by compare-and-swap on it, so it can never take a share of a pass
//! other than the one whose function it read. The leader returns only when every share of its pass is done, so the
//! function a helper calls outlives the call.

use super::contacts::Helpers;
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Helpers serving one soil (see the module doc). Shared by the soil and its helpers.
#[derive(Debug, Default)]
pub struct Crew {
    /// epoch << 32 | shares << 16 | next unclaimed share, of the current pass: one word, so
    /// a claim can never pair one pass's count with another's epoch.
    job: AtomicU64,
    /// Shares of the current pass done.
    done: AtomicUsize,
    /// The current pass's function: data pointer and its trampoline.
    data: AtomicPtr<()>,
    call: AtomicUsize,
    /// Helpers started or waiting in the pool's queue.
    helpers: AtomicUsize,
    /// Set when the soil is gone: helpers leave.
    quit: AtomicBool,
    /// Shares run by helpers, and passes run, so far (statistics).
    helped_shares: AtomicU64,
    passes: AtomicU64,
}

/// Calls the `F` at `data` on share `s`.
///
/// # Safety
/// `data` points to a live `F`.
unsafe fn trampoline<F: Fn(usize) + Sync>(data: *const (), s: usize) {
    // SAFETY: this function's contract.
    unsafe { (*(data as *const F))(s) }
}

impl Crew {
    /// Runs `f` on shares `0..shares`, on this thread and whichever helpers are serving; returns
    /// when all are done.
    pub fn run<F: Fn(usize) + Sync>(&self, shares: usize, f: &F) {
        assert!(shares < 1 << 16, "{shares} shares");
        let epoch = (self.job.load(Ordering::Relaxed) >> 32) + 1;
        self.done.store(0, Ordering::Relaxed);
        self.data.store(f as *const F as *mut (), Ordering::Relaxed);
        let call: unsafe fn(*const (), usize) = trampoline::<F>;
        self.call.store(call as usize, Ordering::Relaxed);
        self.job
            .store(epoch << 32 | (shares as u64) << 16, Ordering::Release);
        self.passes.fetch_add(1, Ordering::Relaxed);
        self.take_shares(false);
        // A helper that claimed a share may have lost its core (more threads than cores).
        let mut rounds = 0u32;
        while self.done.load(Ordering::Acquire) < shares {
            rounds = rounds.wrapping_add(1);
            if rounds.is_multiple_of(4096) {
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
        }
    }

    /// `f` of each of `items`, item s run as share s; the results in the items' order.
    pub fn map<T: Send, R: Send>(&self, items: Vec<T>, f: &(impl Fn(T) -> R + Sync)) -> Vec<R> {
        let slots: Vec<Mutex<(Option<T>, Option<R>)>> = items
            .into_iter()
            .map(|t| Mutex::new((Some(t), None)))
            .collect();
        self.run(slots.len(), &|s| {
            if let Ok(mut slot) = slots[s].lock()
                && let Some(t) = slot.0.take()
            {
                slot.1 = Some(f(t));
            }
        });
        // Every share ran once (`run`), so every slot holds its result.
        (slots.into_iter())
            .filter_map(|slot| slot.into_inner().ok().and_then(|(_, r)| r))
            .collect()
    }

    /// Claims and runs shares of the posted pass until none is left (counting those a helper
    /// ran before it marks them done, so that the count is complete when `run` returns);
    /// returns how many it ran.
    fn take_shares(&self, helper: bool) -> usize {
        let mut ran = 0;
        loop {
            let job = self.job.load(Ordering::Acquire);
            let (s, shares) = ((job & 0xffff) as usize, (job >> 16 & 0xffff) as usize);
            if s >= shares {
                return ran;
            }
            let (data, call) = (
                self.data.load(Ordering::Acquire),
                self.call.load(Ordering::Acquire),
            );
            if self
                .job
                .compare_exchange(job, job + 1, Ordering::AcqRel, Ordering::Acquire)
                .is_err()
            {
                continue;
            }
            // SAFETY: the claim succeeded on the epoch `data` and `call` were read in (each
            // pass stores them before its epoch, and a later pass starts only once this share
            // is done), so they are that pass's function, alive until `done` counts this share.
            unsafe {
                let call: unsafe fn(*const (), usize) = std::mem::transmute(call);
                call(data, s);
            }
            if helper {
                self.helped_shares.fetch_add(1, Ordering::Relaxed);
            }
            self.done.fetch_add(1, Ordering::Release);
            ran += 1;
        }
    }

    /// Starts a helper on the current rayon pool if fewer than `wanted` are serving or queued.
    /// The helper serves while `help` (an ensemble pool's offer, if any) stands and the soil
    /// lives.
    pub fn recruit(self: &Arc<Self>, wanted: usize, help: Option<Arc<Helpers>>) {
        if self.helpers.load(Ordering::Acquire) >= wanted {
            return;
        }
        self.helpers.fetch_add(1, Ordering::AcqRel);
        let crew = self.clone();
        rayon::spawn(move || {
            let guard = help.as_ref().and_then(|h| h.enter());
            if help.is_none() || guard.is_some() {
                crew.serve(help.as_deref());
            }
            crew.helpers.fetch_sub(1, Ordering::AcqRel);
        });
    }

    /// A helper's loop: takes shares as they are posted, until the soil is gone or the help is
    /// withdrawn. Spins (the core would idle otherwise), yielding now and then.
    fn serve(&self, help: Option<&Helpers>) {
        let mut idle_rounds = 0u32;
        loop {
            if self.quit.load(Ordering::Acquire) || help.is_some_and(|h| !h.offered()) {
                return;
            }
            if self.take_shares(true) > 0 {
                idle_rounds = 0;
            } else {
                idle_rounds = idle_rounds.wrapping_add(1);
                if idle_rounds.is_multiple_of(4096) {
                    std::thread::yield_now();
                } else {
                    std::hint::spin_loop();
                }
            }
        }
    }

    /// (passes run, shares of them run by helpers) so far.
    pub fn counts(&self) -> (u64, u64) {
        (
            self.passes.load(Ordering::Relaxed),
            self.helped_shares.load(Ordering::Relaxed),
        )
    }

    /// Tells the helpers to leave (the soil is gone).
    pub fn dismiss(&self) {
        self.quit.store(true, Ordering::Release);
    }
}

/// A soil's handle on its crew: not part of the state (a clone starts without one), and it
/// dismisses the crew when dropped. `active`: whether the last contact pass was split, so the
/// grain updates split by the same shares (their state stays on the cores that used it).
#[derive(Debug, Default)]
pub struct CrewSlot {
    pub(crate) crew: Option<Arc<Crew>>,
    pub(crate) active: bool,
}

impl CrewSlot {
    /// The crew and the shares' grain bounds `bounds`, if the grain updates are to be split
    /// now (`grains` grains).
    pub(crate) fn split_with<'a>(
        &'a self,
        bounds: &'a [usize],
        grains: usize,
    ) -> Option<(&'a Crew, &'a [usize])> {
        let fits = bounds.len() > 2 && bounds.last() == Some(&grains);
        if !(self.active && fits) {
            return None;
        }
        Some((self.crew.as_deref()?, bounds))
    }
}

impl Clone for CrewSlot {
    fn clone(&self) -> Self {
        CrewSlot::default()
    }
}

impl Drop for CrewSlot {
    fn drop(&mut self) {
        if let Some(c) = &self.crew {
            c.dismiss();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicBool;

    /// A recruited helper takes a share while the leader's own share waits for it (so the pass
    /// can only end if a second thread ran a share), and `run` returns only after every share:
    /// each of 64 passes counts all its shares once.
    #[test]
    fn helpers_take_shares_and_run_waits_for_all() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            let crew = Arc::new(Crew::default());
            crew.recruit(1, None);
            let second_done = AtomicBool::new(false);
            crew.run(2, &|s| {
                if s == 0 {
                    while !second_done.load(Ordering::Acquire) {
                        std::thread::yield_now();
                    }
                } else {
                    second_done.store(true, Ordering::Release);
                }
            });
            assert!(crew.counts().1 >= 1, "no share ran on a helper");
            for shares in 1..=64 {
                let ran = AtomicUsize::new(0);
                crew.run(shares, &|_| {
                    ran.fetch_add(1, Ordering::Relaxed);
                });
                assert_eq!(ran.load(Ordering::Relaxed), shares);
            }
            crew.dismiss();
        });
    }
}
