//! The grain-grain contact kernel: one pass over plain arrays in neighbour-list order.
//!
//! [`pair_pass`] computes each pair's force (normal + tangential, lab frame) and advances its
//! tangential history, a block of pairs at a time; the hot loop has no data-dependent branch
//! (contact or not, sticking or sliding are selects). Right after a block is computed its forces
//! go to its two grains ([`Scatter`]), in pair order, while the block is still in cache; without
//! sleeping they never reach the table's force buffers. Each grain thus adds its pairs' forces
//! in list order; [`super::split`] keeps that order when the pass is split over threads.
//!
//! [`PairTable`] holds what the passes need beyond the list: per-pair sqrt(m_eff) (constant
//! between two list builds), the force buffers, and the grain → pair index. The radii are read
//! from the grains in the gather (beside their positions, in cache), not streamed per pair.

use super::contact_law::LawCoefficients;
use super::neighbors::NeighborList;
use super::periodic::PeriodicX;
use super::{Vec2, cut, cut_mut};
use std::cell::RefCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering::SeqCst};

/// The help that the idle workers of one thread pool (an ensemble's) offer the runs on it:
/// while some workers have no run of their own, every soil running on that pool splits its
/// contact passes over the pool. The passes give bitwise the same forces split or not, so help
/// never changes a result. A soil sees the helpers of the pool whose worker runs it (attached
/// by [`Helpers::attach`] in the pool's start handler); outside such a pool it has none.
///
/// A worker waiting inside a split force loop may pick up any job queued on its pool, including
/// a whole run: the run it waits in would stall for that run's duration. So before it queues a
/// run, the executor withdraws the help and waits for every split loop to end
/// ([`Helpers::withdraw`]), and offers it again only once the queued runs have started.
#[derive(Debug, Default)]
pub struct Helpers {
    /// Workers without a run of their own (0: no help offered).
    idle: AtomicUsize,
    /// Force evaluations now inside a split loop, or deciding whether to split.
    inside: AtomicUsize,
    /// Force evaluations split over idle workers so far (statistics).
    helped: AtomicU64,
}

thread_local! {
    /// The helpers of the pool this thread works for, if any.
    static POOL_HELPERS: RefCell<Option<Arc<Helpers>>> = const { RefCell::new(None) };
}

impl Helpers {
    /// Makes `self` the helpers of the calling thread (call it in each worker's start handler).
    pub fn attach(self: &Arc<Self>) {
        POOL_HELPERS.with(|h| *h.borrow_mut() = Some(self.clone()));
    }

    /// Offers the help of `n` idle workers (0: none).
    pub fn offer(&self, n: usize) {
        self.idle.store(n, SeqCst);
    }

    /// Withdraws the help and returns once no force evaluation is inside a split loop: from
    /// then on, until the next [`Helpers::offer`], no worker waits inside a run.
    pub fn withdraw(&self) {
        self.idle.store(0, SeqCst);
        while self.inside.load(SeqCst) > 0 {
            std::thread::yield_now();
        }
    }

    /// Force evaluations split over idle workers so far.
    pub fn helped(&self) -> u64 {
        self.helped.load(SeqCst)
    }
}

/// A force evaluation that may split its loop (left on drop).
pub(crate) struct Helped(Arc<Helpers>);

impl Helped {
    /// Counts this evaluation as split (see [`Helpers::helped`]).
    pub(crate) fn split(&self) {
        self.0.helped.fetch_add(1, SeqCst);
    }
}

impl Drop for Helped {
    fn drop(&mut self) {
        self.0.inside.fetch_sub(1, SeqCst);
    }
}

/// Enters a split loop if the calling thread's pool offers help now (see [`Helpers::enter`]).
pub(crate) fn enter_helped() -> Option<Helped> {
    POOL_HELPERS.with(|h| h.borrow().as_ref().and_then(|h| h.enter()))
}

/// The helpers of the calling thread's pool, if any.
pub(crate) fn pool_helpers() -> Option<Arc<Helpers>> {
    POOL_HELPERS.with(|h| h.borrow().clone())
}

impl Helpers {
    /// Enters a split loop, or a helper's service of one soil, if help is offered now.
    /// Entering before looking (both sequentially consistent) means that
    /// [`Helpers::withdraw`] either sees this one inside or this one sees the help withdrawn.
    pub(crate) fn enter(self: &Arc<Self>) -> Option<Helped> {
        if self.idle.load(SeqCst) == 0 {
            return None;
        }
        self.inside.fetch_add(1, SeqCst);
        if self.idle.load(SeqCst) == 0 {
            self.inside.fetch_sub(1, SeqCst);
            return None;
        }
        Some(Helped(self.clone()))
    }

    /// Whether help is offered now.
    pub(crate) fn offered(&self) -> bool {
        self.idle.load(SeqCst) > 0
    }
}

/// Fewest pairs for the contact pass to be split over threads (see [`super::split`]).
pub const PAIR_CHUNK: usize = 256;

/// Per-pair constants and force buffers in neighbour-list order, plus the grain → pair index.
/// Rebuilt whenever the list is (see [`PairTable::sync`]).
#[derive(Clone, Debug, Default)]
pub struct PairTable {
    /// Generation of the neighbour list these entries describe.
    generation: Option<u64>,
    /// sqrt(m_i m_j / (m_i + m_j)) per pair, kg^½.
    pub(crate) sqrt_meff: Vec<f64>,
    /// Force on the second grain of each pair (the first gets its opposite), N.
    pub(crate) fx: Vec<f64>,
    pub(crate) fy: Vec<f64>,
    /// Tangential force F_t along t = ẑ × n (torque −r F_t on both grains), N.
    pub(crate) ft: Vec<f64>,
    /// Energy dissipated by each pair in the last evaluation, J (only with accounting).
    pub(crate) de: Vec<f64>,
    /// 1 for a pair of two sleeping grains (see [`super::sleep`]), else 0; set by the soil.
    pub(crate) frozen: Vec<u8>,
    /// Pairs whose first grain is i: `first_start[i]..first_start[i + 1]`.
    pub(crate) first_start: Vec<u32>,
    /// Pairs whose second grain is i: `second_pairs[second_start[i]..second_start[i + 1]]`,
    /// increasing.
    pub(crate) second_start: Vec<u32>,
    pub(crate) second_pairs: Vec<u32>,
}

impl PairTable {
    /// Rebuilds the table if the list was rebuilt since (or never seen). `mass` in kg, `radius`
    /// in m, one entry per grain.
    pub fn sync(&mut self, nl: &NeighborList, radius: &[f64], mass: &[f64]) {
        if self.generation == Some(nl.generation())
            && self.sqrt_meff.len() == nl.len()
            && self.first_start.len() == radius.len() + 1
        {
            return;
        }
        let (first, second) = (&nl.first, &nl.second);
        let m = first.len();
        let n = radius.len();
        self.sqrt_meff.clear();
        for k in 0..m {
            let (i, j) = (first[k] as usize, second[k] as usize);
            let (mi, mj) = (mass[i], mass[j]);
            self.sqrt_meff.push((mi * mj / (mi + mj)).sqrt());
        }
        for buf in [&mut self.fx, &mut self.fy, &mut self.ft, &mut self.de] {
            buf.clear();
            buf.resize(m, 0.0);
        }
        self.frozen.clear();
        self.frozen.resize(m, 0);
        // Counting sorts: pairs by first grain (already sorted) and by second grain.
        self.first_start.clear();
        self.first_start.resize(n + 1, 0);
        self.second_start.clear();
        self.second_start.resize(n + 1, 0);
        for k in 0..m {
            self.first_start[first[k] as usize + 1] += 1;
            self.second_start[second[k] as usize + 1] += 1;
        }
        for i in 0..n {
            self.first_start[i + 1] += self.first_start[i];
            self.second_start[i + 1] += self.second_start[i];
        }
        self.second_pairs.clear();
        self.second_pairs.resize(m, 0);
        let mut fill = self.second_start.clone();
        for (k, &j) in second.iter().enumerate() {
            self.second_pairs[fill[j as usize] as usize] = k as u32;
            fill[j as usize] += 1;
        }
        self.generation = Some(nl.generation());
    }

    /// The pairs in consecutive slices of `chunk` pairs (the last may be shorter), with the
    /// list's indices and histories beside the table's entries.
    pub fn slices<'a>(
        &'a mut self,
        nl: &'a mut NeighborList,
        chunk: usize,
    ) -> impl Iterator<Item = PairSlice<'a>> {
        let c = chunk.max(1);
        let consts = nl
            .first
            .chunks(c)
            .zip(nl.second.chunks(c))
            .zip(self.sqrt_meff.chunks(c))
            .zip(self.frozen.chunks(c));
        let outs = nl
            .shear
            .chunks_mut(c)
            .zip(self.fx.chunks_mut(c))
            .zip(self.fy.chunks_mut(c))
            .zip(self.ft.chunks_mut(c))
            .zip(self.de.chunks_mut(c));
        consts.zip(outs).map(
            |((((first, second), sqrt_meff), frozen), ((((shear, fx), fy), ft), de))| PairSlice {
                first,
                second,
                sqrt_meff,
                frozen,
                shear,
                fx,
                fy,
                ft,
                de,
            },
        )
    }

    /// The pairs cut at `cuts` (increasing pair indices from 0 to the number of pairs): slice s
    /// holds pairs `cuts[s]..cuts[s + 1]`.
    pub(crate) fn slices_at<'a>(
        &'a mut self,
        nl: &'a mut NeighborList,
        cuts: &[usize],
    ) -> Vec<PairSlice<'a>> {
        let mut first = cut(&nl.first[..], cuts);
        let mut second = cut(&nl.second[..], cuts);
        let mut sqrt_meff = cut(&self.sqrt_meff[..], cuts);
        let mut frozen = cut(&self.frozen[..], cuts);
        let mut shear = cut_mut(&mut nl.shear[..], cuts);
        let mut fx = cut_mut(&mut self.fx[..], cuts);
        let mut fy = cut_mut(&mut self.fy[..], cuts);
        let mut ft = cut_mut(&mut self.ft[..], cuts);
        let mut de = cut_mut(&mut self.de[..], cuts);
        (1..cuts.len())
            .filter_map(|_| {
                Some(PairSlice {
                    first: first.next()?,
                    second: second.next()?,
                    sqrt_meff: sqrt_meff.next()?,
                    frozen: frozen.next()?,
                    shear: shear.next()?,
                    fx: fx.next()?,
                    fy: fy.next()?,
                    ft: ft.next()?,
                    de: de.next()?,
                })
            })
            .collect()
    }

    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.sqrt_meff.len()
    }

    /// The pairs of grain `i` in increasing pair order (the order in which the scatter adds them), each as
    /// (pair index, whether `i` is the pair's first grain).
    pub(crate) fn pairs_of(&self, i: usize) -> impl Iterator<Item = (usize, bool)> + '_ {
        let seconds = self.second_start[i] as usize..self.second_start[i + 1] as usize;
        let firsts = self.first_start[i] as usize..self.first_start[i + 1] as usize;
        (self.second_pairs[seconds]
            .iter()
            .map(|&k| (k as usize, false)))
        .chain(firsts.map(|k| (k, true)))
    }

    /// True when there is no pair.
    pub fn is_empty(&self) -> bool {
        self.sqrt_meff.is_empty()
    }

    /// Bytes held, for memory reports.
    pub fn bytes(&self) -> usize {
        8 * (self.sqrt_meff.capacity()
            + self.fx.capacity()
            + self.fy.capacity()
            + self.ft.capacity()
            + self.de.capacity())
            + self.frozen.capacity()
            + 4 * (self.first_start.capacity()
                + self.second_start.capacity()
                + self.second_pairs.capacity())
    }
}

/// Grain state the pair pass reads (velocities predicted at t + dt).
#[derive(Clone, Copy)]
pub struct PairInputs<'a> {
    pub pos: &'a [Vec2],
    pub vel: &'a [Vec2],
    pub omega: &'a [f64],
    /// Outer radii, m.
    pub radius: &'a [f64],
    pub law: &'a LawCoefficients,
    /// Period along x, m (used only when `PERIODIC`).
    pub width: f64,
    /// Step by which histories advance, s (0: evaluate without advancing).
    pub dt: f64,
    /// With sleeping: also recompute the frozen pairs' rest forces (they are still not added
    /// to the grains, and their histories stay).
    pub recompute_frozen: bool,
    /// Prefetch the second grains' state (see `prefetch_second_grains`): worth it from
    /// [`PREFETCH_FROM_GRAINS`] grains on.
    pub prefetch: bool,
    /// Write each pair's forces and dissipated energy to the table even while scattering them
    /// (the split loop sums the energies in pair order after its shares, see [`super::split`]).
    pub keep_pair_forces: bool,
}

/// Fewest grains for which `prefetch_second_grains` pays: below, the state stays in the
/// last-level cache and the hints cost a tenth of the kernel (measured at 1 500 grains, no gain
/// at 10⁴); at 10⁵ and 10⁶ grains they saved an eighth to a fifth of the step. 2¹⁵ grains hold
/// about 15 MB of state, half the 32 MB last-level cache of the machine measured.
pub const PREFETCH_FROM_GRAINS: usize = 1 << 15;

/// One slice of the per-pair arrays (consecutive pairs of the list).
pub struct PairSlice<'a> {
    pub first: &'a [u32],
    pub second: &'a [u32],
    pub sqrt_meff: &'a [f64],
    pub frozen: &'a [u8],
    pub shear: &'a mut [f64],
    pub fx: &'a mut [f64],
    pub fy: &'a mut [f64],
    pub ft: &'a mut [f64],
    pub de: &'a mut [f64],
}

/// Pairs per block of pass 1: the block's gathered relative state stays in L1.
const BLOCK: usize = 128;

/// Pass 1 over one slice of pairs: forces into the slice's buffers, histories advanced (when
/// `dt` > 0), and, if `ACCOUNT`, each pair's dissipated energy (an opening contact gives up its
/// tangential spring energy ½ k_t s²). Returns the largest overlap in the slice, m (0 if none).
/// Without `PERIODIC` the minimum-image select compiles away.
///
/// Each block of pairs is first gathered (relative position and velocity, random access by
/// grain) and then computed in a loop over contiguous arrays with selects only, which the
/// compiler vectorizes; with AVX2 present at run time that loop uses 4 lanes. The lanes do the
/// scalar operations (no fused multiply-add), so the result is the same bit for bit.
pub fn pair_pass<const ACCOUNT: bool, const PERIODIC: bool, const SLEEP: bool>(
    inp: &PairInputs,
    s: PairSlice,
    scatter: Option<&mut Scatter>,
) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512F (checked just above).
        return unsafe { pair_pass_avx512::<ACCOUNT, PERIODIC, SLEEP>(inp, s, scatter) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { pair_pass_avx2::<ACCOUNT, PERIODIC, SLEEP>(inp, s, scatter) };
    }
    pair_pass_blocks::<ACCOUNT, PERIODIC, SLEEP>(inp, s, scatter)
}

/// Where a pass 1 adds each block's forces right away (in pair order, so exactly as one loop
/// over the whole list would): the grains' force and torque accumulators, and (with
/// accounting) the sum of the pairs' dissipated energies, J, in pair order from 0 — the sum over
/// the whole table the soil would otherwise make after the pass (a frozen pair's entry is 0, and
/// adding 0 changes no sum that starts at +0), made here where its chain of additions overlaps
/// the scatter's memory traffic instead of running alone.
///
/// A scatter adds only to the grains it owns (`own`, all of them for [`Scatter::new`]): the
/// split loop ([`super::split`]) runs one scatter per share of the grains at once, over the same
/// arrays, so they are held as pointers, not as one `&mut` each.
pub struct Scatter<'a> {
    force: *mut Vec2,
    torque: *mut f64,
    /// Grains in both arrays.
    len: usize,
    /// Owned grains: `own.0..own.1`.
    own: (usize, usize),
    pub dissipated_j: f64,
    _arrays: std::marker::PhantomData<&'a mut [Vec2]>,
}

impl<'a> Scatter<'a> {
    /// A scatter owning every grain of `force` and `torque`.
    pub fn new(force: &'a mut [Vec2], torque: &'a mut [f64]) -> Self {
        Scatter {
            len: force.len().min(torque.len()),
            force: force.as_mut_ptr(),
            torque: torque.as_mut_ptr(),
            own: (0, usize::MAX),
            dissipated_j: 0.0,
            _arrays: std::marker::PhantomData,
        }
    }

    /// A scatter over `acc` adding only to grains `own.0..own.1`.
    ///
    /// # Safety
    /// While it lives, the accumulators of its grains are touched by nothing else: scatters
    /// made at once from the same `acc` own disjoint ranges.
    pub(crate) unsafe fn owning(acc: &SharedAccumulators, own: (usize, usize)) -> Self {
        Scatter {
            force: acc.force,
            torque: acc.torque,
            len: acc.len,
            own,
            dissipated_j: 0.0,
            _arrays: std::marker::PhantomData,
        }
    }

    /// Whether this scatter owns every grain (then it adds with no per-grain test).
    fn owns_all(&self) -> bool {
        self.own.0 == 0 && self.own.1 >= self.len
    }

    /// Adds the forces of the pairs of `s` to both grains of each pair (if `SLEEP`, of the
    /// pairs not frozen; if `OWNED`, to those of its grains it owns), and if `ACCOUNT` their
    /// dissipated energy to the sum.
    ///
    /// # Safety
    /// Every grain index of `s.first` and `s.second` is below `self.len` ([`pair_pass_blocks`]
    /// checks it once per block): the grains are indexed without a bounds check each, which
    /// cost 10 % of the kernel (the checks sit between the loads and stores of the
    /// accumulation chain).
    #[inline(always)]
    unsafe fn add<const ACCOUNT: bool, const SLEEP: bool, const OWNED: bool>(
        &mut self,
        s: &PairSlice,
        g: &Gathered,
    ) {
        let (lo, hi) = self.own;
        for k in 0..s.first.len() {
            if SLEEP && s.frozen[k] != 0 {
                continue;
            }
            if ACCOUNT {
                self.dissipated_j += s.de[k];
            }
            let (i, j) = (s.first[k] as usize, s.second[k] as usize);
            let (fx, fy, ft) = (s.fx[k], s.fy[k], s.ft[k]);
            let (r1, r2) = (g.r1[k], g.r2[k]);
            // SAFETY: i, j < len (this function's contract); an owned grain is touched by no
            // other scatter (`owning`'s contract).
            unsafe {
                if !OWNED || (lo..hi).contains(&j) {
                    let fj = &mut *self.force.add(j);
                    fj[0] += fx;
                    fj[1] += fy;
                    *self.torque.add(j) -= r2 * ft;
                }
                if !OWNED || (lo..hi).contains(&i) {
                    let fi = &mut *self.force.add(i);
                    fi[0] -= fx;
                    fi[1] -= fy;
                    *self.torque.add(i) -= r1 * ft;
                }
            }
        }
    }
}

/// The grains' force and torque accumulators as pointers, for scatters that each own a share of
/// the grains ([`Scatter::owning`]). Made from `&mut` slices, which it borrows for its life.
pub(crate) struct SharedAccumulators<'a> {
    force: *mut Vec2,
    torque: *mut f64,
    len: usize,
    _arrays: std::marker::PhantomData<&'a mut [Vec2]>,
}

impl<'a> SharedAccumulators<'a> {
    pub(crate) fn new(force: &'a mut [Vec2], torque: &'a mut [f64]) -> Self {
        SharedAccumulators {
            len: force.len().min(torque.len()),
            force: force.as_mut_ptr(),
            torque: torque.as_mut_ptr(),
            _arrays: std::marker::PhantomData,
        }
    }
}

// SAFETY: shared only to make scatters over disjoint grains (`Scatter::owning`'s contract).
unsafe impl Sync for SharedAccumulators<'_> {}

/// The largest grain index of `idx` (0 if empty), in one pass that vectorizes (a few hundredths
/// of a cycle per pair): with it in range, the gather and scatter index grains unchecked.
#[inline(always)]
fn max_index(idx: &[u32]) -> usize {
    idx.iter().fold(0u32, |m, &i| m.max(i)) as usize
}

/// [`pair_pass_blocks`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pair_pass_avx2<const ACCOUNT: bool, const PERIODIC: bool, const SLEEP: bool>(
    inp: &PairInputs,
    s: PairSlice,
    scatter: Option<&mut Scatter>,
) -> f64 {
    pair_pass_blocks::<ACCOUNT, PERIODIC, SLEEP>(inp, s, scatter)
}

/// [`pair_pass_blocks`] compiled for AVX-512.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn pair_pass_avx512<const ACCOUNT: bool, const PERIODIC: bool, const SLEEP: bool>(
    inp: &PairInputs,
    s: PairSlice,
    scatter: Option<&mut Scatter>,
) -> f64 {
    pair_pass_blocks::<ACCOUNT, PERIODIC, SLEEP>(inp, s, scatter)
}

/// One block's pair forces when they go to the grains at once (see [`pair_pass_blocks`]).
struct BlockForces {
    fx: [f64; BLOCK],
    fy: [f64; BLOCK],
    ft: [f64; BLOCK],
    de: [f64; BLOCK],
}

/// Relative state of a block of pairs, gathered from the grains.
struct Gathered {
    dx: [f64; BLOCK],
    dy: [f64; BLOCK],
    dvx: [f64; BLOCK],
    dvy: [f64; BLOCK],
    /// ω_i r_i + ω_j r_j, m/s.
    spin: [f64; BLOCK],
    /// Radii of the first and second grains, m.
    r1: [f64; BLOCK],
    r2: [f64; BLOCK],
    overlap: [f64; BLOCK],
}

#[inline(always)]
fn pair_pass_blocks<const ACCOUNT: bool, const PERIODIC: bool, const SLEEP: bool>(
    inp: &PairInputs,
    s: PairSlice,
    mut scatter: Option<&mut Scatter>,
) -> f64 {
    let mut g = Gathered {
        dx: [0.0; BLOCK],
        dy: [0.0; BLOCK],
        dvx: [0.0; BLOCK],
        dvy: [0.0; BLOCK],
        spin: [0.0; BLOCK],
        r1: [0.0; BLOCK],
        r2: [0.0; BLOCK],
        overlap: [0.0; BLOCK],
    };
    let mut max_overlap: f64 = 0.0;
    let n = s.first.len();
    // Grain indices are checked once per block against this instead of at every grain access
    // of the gather and scatter (per block rather than per pass: the block's indices are then
    // in cache for the gather, where a pass of its own streamed them from memory).
    let grains = (inp.pos.len().min(inp.vel.len())).min(inp.omega.len().min(inp.radius.len()));
    let limit = scatter.as_ref().map_or(grains, |out| grains.min(out.len));
    let owns_all = scatter.as_ref().is_none_or(|out| out.owns_all());
    assert_eq!(s.second.len(), n, "pair slice: second indices");
    // Forces added right away and read by nobody later (no sleeping: no frozen pair keeps its
    // force) stay in a block buffer in L1, so the table's force columns are neither written nor
    // read back (48 B per pair less to move; no change measured beyond noise on its own).
    // The split loop with accounting keeps them: it sums the energies after the shares.
    let local = scatter.is_some() && !SLEEP && !inp.keep_pair_forces;
    let mut buf = BlockForces {
        fx: [0.0; BLOCK],
        fy: [0.0; BLOCK],
        ft: [0.0; BLOCK],
        de: [0.0; BLOCK],
    };
    let mut lo = 0;
    while lo < n {
        let hi = (lo + BLOCK).min(n);
        if SLEEP && !inp.recompute_frozen && s.frozen[lo..hi].iter().all(|&f| f != 0) {
            // A block of frozen pairs: nothing to compute, nothing to add.
            lo = hi;
            continue;
        }
        let top = max_index(&s.first[lo..hi]).max(max_index(&s.second[lo..hi]));
        assert!(
            top < limit,
            "pair of grain {top}, {limit} grains and accumulators"
        );
        // SAFETY: every index of the block is below `grains` (checked just above).
        unsafe { gather::<PERIODIC>(inp, &s, lo, hi, &mut g) };
        if inp.prefetch {
            let ahead = ((hi + BLOCK).min(n), (hi + 2 * BLOCK).min(n));
            prefetch_second_grains(inp, &s, ahead, scatter.as_deref());
        }
        let len = hi - lo;
        let (fx, fy, ft, de) = if local {
            (
                &mut buf.fx[..len],
                &mut buf.fy[..len],
                &mut buf.ft[..len],
                &mut buf.de[..len],
            )
        } else {
            (
                &mut s.fx[lo..hi],
                &mut s.fy[lo..hi],
                &mut s.ft[lo..hi],
                &mut s.de[lo..hi],
            )
        };
        let mut block = PairSlice {
            first: &s.first[lo..hi],
            second: &s.second[lo..hi],
            sqrt_meff: &s.sqrt_meff[lo..hi],
            frozen: &s.frozen[lo..hi],
            shear: &mut s.shear[lo..hi],
            fx,
            fy,
            ft,
            de,
        };
        compute::<ACCOUNT, SLEEP>(inp, &mut block, &mut g);
        max_overlap = max_of(max_overlap, &g.overlap[..len]);
        if let Some(out) = scatter.as_mut() {
            // SAFETY: every index of the block is below the accumulators' lengths (checked).
            unsafe {
                if owns_all {
                    out.add::<ACCOUNT, SLEEP, false>(&block, &g)
                } else {
                    out.add::<ACCOUNT, SLEEP, true>(&block, &g)
                }
            };
        }
        lo = hi;
    }
    max_overlap
}

/// Asks the cache for the second grains' state and accumulators of pairs `lo..hi` (the block
/// after the next one). The first grains advance through memory in order and the
/// hardware prefetcher follows them; the second grains are about a row of the packing ahead, in
/// an order it does not follow, and beyond the last-level cache (from about 10⁵ grains) each of
/// their loads waited on memory: at 10⁶ grains this cut the time per step by a fifth. A hint
/// only: it never faults and changes no value.
#[inline(always)]
fn prefetch_second_grains(
    inp: &PairInputs,
    s: &PairSlice,
    (lo, hi): (usize, usize),
    out: Option<&Scatter>,
) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let at = |p: *const f64, j: usize| p.wrapping_add(j) as *const i8;
        for &j in &s.second[lo..hi] {
            let (j, j2) = (j as usize, 2 * j as usize);
            // SAFETY: a prefetch never faults and reads nothing; wrapping_add needs no bound.
            unsafe {
                _mm_prefetch(at(inp.pos.as_ptr().cast(), j2), _MM_HINT_T0);
                _mm_prefetch(at(inp.vel.as_ptr().cast(), j2), _MM_HINT_T0);
                _mm_prefetch(at(inp.omega.as_ptr(), j), _MM_HINT_T0);
                _mm_prefetch(at(inp.radius.as_ptr(), j), _MM_HINT_T0);
                if let Some(o) = out {
                    _mm_prefetch(at(o.force.cast_const().cast(), j2), _MM_HINT_T0);
                    _mm_prefetch(at(o.torque.cast_const(), j), _MM_HINT_T0);
                }
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (inp, s, lo, hi, out);
}

/// Relative positions (minimum image if `PERIODIC`) and velocities of pairs `lo..hi`.
///
/// # Safety
/// Every grain index of `s.first[lo..hi]` and `s.second[lo..hi]` is below the lengths of
/// `inp.pos`, `inp.vel`, `inp.omega` and `inp.radius` (the grains are read without bounds
/// checks).
#[inline(always)]
unsafe fn gather<const PERIODIC: bool>(
    inp: &PairInputs,
    s: &PairSlice,
    lo: usize,
    hi: usize,
    g: &mut Gathered,
) {
    let image = PeriodicX { width_m: inp.width };
    let (pos, vel, omega, radius) = (inp.pos, inp.vel, inp.omega, inp.radius);
    for (b, k) in (lo..hi).enumerate() {
        let i = s.first[k] as usize;
        let j = s.second[k] as usize;
        // SAFETY: i, j < pos.len(), vel.len(), omega.len(), radius.len() (this function's
        // contract).
        let (pi, pj, vi, vj, wi, wj, r1, r2) = unsafe {
            (
                *pos.get_unchecked(i),
                *pos.get_unchecked(j),
                *vel.get_unchecked(i),
                *vel.get_unchecked(j),
                *omega.get_unchecked(i),
                *omega.get_unchecked(j),
                *radius.get_unchecked(i),
                *radius.get_unchecked(j),
            )
        };
        (g.r1[b], g.r2[b]) = (r1, r2);
        let [dx, dy] = sub2(pj, pi);
        g.dx[b] = if PERIODIC { image.nearest(dx) } else { dx };
        g.dy[b] = dy;
        [g.dvx[b], g.dvy[b]] = sub2(vj, vi);
        g.spin[b] = wi * r1 + wj * r2;
    }
}

/// a − b for two-vectors, as one packed subtraction where the target has one (SSE2 on
/// x86_64): half the loads of the gather, the same result bit for bit.
#[inline(always)]
fn sub2(a: Vec2, b: Vec2) -> Vec2 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_loadu_pd, _mm_storeu_pd, _mm_sub_pd};
        let mut out = [0.0; 2];
        // SAFETY: SSE2 is part of x86_64; the pointers are to two f64s each.
        unsafe {
            let d = _mm_sub_pd(_mm_loadu_pd(a.as_ptr()), _mm_loadu_pd(b.as_ptr()));
            _mm_storeu_pd(out.as_mut_ptr(), d);
        }
        out
    }
    #[cfg(not(target_arch = "x86_64"))]
    [a[0] - b[0], a[1] - b[1]]
}

/// The contact law over one gathered block: contiguous arrays, selects only. With `SLEEP`, a
/// frozen pair keeps its history and (unless `recompute_frozen`) its forces, dissipates
/// nothing, and is left out of the largest overlap (it was counted when it froze).
#[inline(always)]
fn compute<const ACCOUNT: bool, const SLEEP: bool>(
    inp: &PairInputs,
    s: &mut PairSlice,
    g: &mut Gathered,
) {
    // Copied: loop-invariant values the vectorizer can keep in registers.
    let (law, dt, recompute) = (*inp.law, inp.dt, inp.recompute_frozen);
    let n = s.sqrt_meff.len();
    let (dx, dy, dvx, dvy, spin) = (
        &g.dx[..n],
        &g.dy[..n],
        &g.dvx[..n],
        &g.dvy[..n],
        &g.spin[..n],
    );
    let (r1, r2, sqrt_meff) = (&g.r1[..n], &g.r2[..n], &s.sqrt_meff[..n]);
    let frozen = &s.frozen[..n];
    let (shear, fx, fy, ft, de) = (
        &mut s.shear[..n],
        &mut s.fx[..n],
        &mut s.fy[..n],
        &mut s.ft[..n],
        &mut s.de[..n],
    );
    let overlap_out = &mut g.overlap[..n];
    for k in 0..n {
        let rsum = r1[k] + r2[k];
        let d2 = dx[k] * dx[k] + dy[k] * dy[k];
        let touching = d2 < rsum * rsum;
        let d = d2.sqrt();
        let inv_d = 1.0 / d;
        let (nx, ny) = (dx[k] * inv_d, dy[k] * inv_d);
        // Negative for a pair not touching, so it never raises the maximum.
        let overlap = rsum - d;
        let frozen = SLEEP && frozen[k] != 0;
        let keep = frozen && !recompute;
        overlap_out[k] = if frozen { 0.0 } else { overlap };
        let vn = dvx[k] * nx + dvy[k] * ny;
        let vt = -dvx[k] * ny + dvy[k] * nx - spin[k];
        let s_old = shear[k];
        let mut s_new = s_old;
        let (fn_, f_t, d_e) = law.force_if(touching, overlap, vn, vt, sqrt_meff[k], &mut s_new, dt);
        let s_new = if touching { s_new } else { 0.0 };
        shear[k] = if frozen { s_old } else { s_new };
        let f_t = if touching { f_t } else { 0.0 };
        let fn_ = if touching { fn_ } else { 0.0 };
        let (fx_new, fy_new) = (fn_ * nx - f_t * ny, fn_ * ny + f_t * nx);
        fx[k] = if keep { fx[k] } else { fx_new };
        fy[k] = if keep { fy[k] } else { fy_new };
        ft[k] = if keep { ft[k] } else { f_t };
        if ACCOUNT {
            let d_e = if touching {
                d_e
            } else {
                0.5 * law.kt * s_old * s_old
            };
            de[k] = if frozen { 0.0 } else { d_e };
        }
    }
}

/// max(m, max of `x`), four accumulators so the loop vectorizes (max is exact in any order).
#[inline(always)]
fn max_of(m: f64, x: &[f64]) -> f64 {
    let mut acc = [m; 4];
    let mut chunks = x.chunks_exact(4);
    for c in &mut chunks {
        for l in 0..4 {
            acc[l] = super::larger(acc[l], c[l]);
        }
    }
    let tail = chunks.remainder().iter().fold(m, |a, &b| a.max(b));
    acc.iter().fold(tail, |a, &b| a.max(b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::{Rng, SeedableRng};

    /// Random overlapping disks and every pair within 0.3 mm of contact (brute force), with
    /// random velocities, spins, m_eff and tangential histories (a third of them 0).
    struct Scene {
        pos: Vec<Vec2>,
        vel: Vec<Vec2>,
        omega: Vec<f64>,
        radius: Vec<f64>,
        first: Vec<u32>,
        second: Vec<u32>,
        sqrt_meff: Vec<f64>,
        shear: Vec<f64>,
    }

    fn scene(seed: u64) -> Scene {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let n = 600;
        let pos: Vec<Vec2> = (0..n).map(|_| [0.05 * u(), 0.05 * u()]).collect();
        let radius: Vec<f64> = (0..n).map(|_| 1e-3 + 1e-3 * u()).collect();
        let vel: Vec<Vec2> = (0..n).map(|_| [u() - 0.5, u() - 0.5]).collect();
        let omega: Vec<f64> = (0..n).map(|_| 100.0 * (u() - 0.5)).collect();
        let (mut first, mut second) = (Vec::new(), Vec::new());
        for i in 0..n {
            for j in i + 1..n {
                let d = ((pos[j][0] - pos[i][0]).powi(2) + (pos[j][1] - pos[i][1]).powi(2)).sqrt();
                if d < radius[i] + radius[j] + 3e-4 {
                    first.push(i as u32);
                    second.push(j as u32);
                }
            }
        }
        let p = first.len();
        let sqrt_meff = (0..p).map(|_| 0.05 + 0.05 * u()).collect();
        let shear = (0..p)
            .map(|k| if k % 3 == 0 { 0.0 } else { 1e-6 * (u() - 0.5) })
            .collect();
        Scene {
            pos,
            vel,
            omega,
            radius,
            first,
            second,
            sqrt_meff,
            shear,
        }
    }

    /// What one pass produced: the largest overlap, histories, per-pair forces, accumulators.
    type Out = (f64, Vec<f64>, Vec<f64>, Vec<Vec2>, Vec<f64>, f64);

    /// One pass over `sc` by `pass`, with the scatter (`scatter`) or into the table's columns.
    fn run(sc: &Scene, pass: PassFn, scatter: bool) -> Out {
        let law = LawCoefficients {
            kn: 1e5,
            kt: 2e5 / 7.0,
            two_xi_sqrt_kn: 2.0 * 0.2 * 1e5f64.sqrt(),
            ct_ratio: 0.5,
            mu: 0.4,
            inv_kt: 7.0 / 2e5,
        };
        let inp = PairInputs {
            pos: &sc.pos,
            vel: &sc.vel,
            omega: &sc.omega,
            radius: &sc.radius,
            law: &law,
            width: 0.05,
            dt: 1e-6,
            recompute_frozen: false,
            prefetch: true,
            keep_pair_forces: false,
        };
        let p = sc.first.len();
        let (mut shear, frozen) = (sc.shear.clone(), vec![0u8; p]);
        let (mut fx, mut fy, mut ft, mut de) =
            (vec![0.0; p], vec![0.0; p], vec![0.0; p], vec![0.0; p]);
        let (mut force, mut torque) = (vec![[0.0; 2]; sc.pos.len()], vec![0.0; sc.pos.len()]);
        let mut out = Scatter::new(&mut force, &mut torque);
        let s = PairSlice {
            first: &sc.first,
            second: &sc.second,
            sqrt_meff: &sc.sqrt_meff,
            frozen: &frozen,
            shear: &mut shear,
            fx: &mut fx,
            fy: &mut fy,
            ft: &mut ft,
            de: &mut de,
        };
        let max = pass(&inp, s, scatter.then_some(&mut out));
        let dissipated = out.dissipated_j;
        fx.extend(fy);
        fx.extend(ft);
        fx.extend(de);
        (max, shear, fx, force, torque, dissipated)
    }

    type PassFn = fn(&PairInputs, PairSlice, Option<&mut Scatter>) -> f64;

    fn bits(o: &Out) -> Vec<u64> {
        let mut v = vec![o.0.to_bits(), o.5.to_bits()];
        v.extend(o.1.iter().chain(&o.2).chain(&o.4).map(|x| x.to_bits()));
        v.extend(o.3.iter().flatten().map(|x| x.to_bits()));
        v
    }

    /// The vector builds (AVX2, AVX-512, where this CPU has them) give the generic build's
    /// result bit for bit, with and without energy accounting, periodic or not, scattered or
    /// into the table: results do not depend on the machine's instruction set.
    #[test]
    fn vector_builds_equal_the_generic_build_bitwise() {
        let sc = scene(7);
        assert!(sc.first.len() > 1000, "{} pairs", sc.first.len());
        let generic: [PassFn; 4] = [
            pair_pass_blocks::<false, false, false>,
            pair_pass_blocks::<true, false, false>,
            pair_pass_blocks::<false, true, false>,
            pair_pass_blocks::<true, true, false>,
        ];
        let mut checked: Vec<(&str, [PassFn; 4])> = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            // The four const-generic cases of one target-feature build, in `generic`'s order.
            // SAFETY (each call): pushed below only when the CPU has that feature.
            macro_rules! cases {
                ($f:ident) => {
                    [
                        |i, s, o| unsafe { $f::<false, false, false>(i, s, o) },
                        |i, s, o| unsafe { $f::<true, false, false>(i, s, o) },
                        |i, s, o| unsafe { $f::<false, true, false>(i, s, o) },
                        |i, s, o| unsafe { $f::<true, true, false>(i, s, o) },
                    ]
                };
            }
            if std::is_x86_feature_detected!("avx2") {
                checked.push(("avx2", cases!(pair_pass_avx2)));
            }
            if std::is_x86_feature_detected!("avx512f") {
                checked.push(("avx512f", cases!(pair_pass_avx512)));
            }
        }
        for (name, vector) in &checked {
            for (g, v) in generic.iter().zip(vector) {
                for scatter in [false, true] {
                    let (a, b) = (run(&sc, *g, scatter), run(&sc, *v, scatter));
                    let pushed = a.2.iter().any(|&f| f != 0.0) || a.3.iter().any(|f| f[0] != 0.0);
                    assert!(a.0 > 0.0 && pushed, "no contact");
                    assert!(bits(&a) == bits(&b), "{name}, scatter {scatter}");
                }
            }
        }
        eprintln!(
            "vector builds checked: {:?}",
            checked.iter().map(|c| c.0).collect::<Vec<_>>()
        );
    }
}
