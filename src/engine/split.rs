//! The contact pass split over threads by shares of the grains, bitwise the one loop.
//!
//! Share s owns grains `b_s..b_{s+1}` and the pairs whose first grain is one of them (a
//! contiguous run of the (i, j)-sorted list); it adds each of its pairs' forces, in pair
//! order, to those of the pair's grains it owns, as the one loop adds them to both. In the one
//! loop a grain receives its pairs in list order; the pairs of earlier shares that reach a grain
//! of share s (its *cross pairs*, whose first grain is lower than `b_s`) all come before s's own
//! pairs. So share s first computes its cross pairs again, from a copy of their histories taken
//! before the shares start (their own share advances the real ones meanwhile), and adds them to
//! its grains only; then its own pairs. Every grain thus receives the same terms in the same
//! order as in the one loop, for any partition and whichever thread runs a share: split, the
//! forces, torques and histories are the one loop's bits. The cross pairs cost a second
//! computation (a few per cent of the pairs for shares of hundreds of grains in Morton order).
//!
//! One fork-join per force evaluation, and each share's grains stay in its thread's cache from
//! one evaluation to the next: the pass split into pairs-then-grains over rayon's work stealing
//! (two fork-joins, the grains touched by whichever thread stole them) ran slower on 2 threads
//! than the one loop (BENCHMARKS.md, sessions 7 and 21).
//!
//! With accounting, each later share writes its pairs' dissipated energies to the table; the
//! first sums its own as it goes (the one loop's sum over the list's first pairs, from 0) and
//! keeps them in its block buffers, and the sum continues over the later shares' pairs in pair
//! order after them: a serial chain of about half the pairs on 2 shares (a dependent addition
//! per pair, ≈ a third of a pair's work), which the one loop hides in its scatter.

use super::contacts::{PairInputs, PairSlice, PairTable, Scatter, SharedAccumulators};
use super::crew::Crew;
use super::neighbors::NeighborList;
use super::{Vec2, larger};

/// Fewest grains per share: below, the fork-join costs more than a share's work.
pub const MIN_SHARE_GRAINS: usize = 128;

/// The partition of the grains into shares, and each share's cross pairs. Derived from the
/// neighbour list (rebuilt with it), not part of the state.
#[derive(Clone, Debug, Default)]
pub struct Shares {
    /// List generation and share count this partition was made for.
    made_for: Option<(u64, usize)>,
    /// Share s owns grains `bounds[s]..bounds[s + 1]`.
    bounds: Vec<usize>,
    /// Share s's own pairs: `cuts[s]..cuts[s + 1]`.
    cuts: Vec<usize>,
    /// Share s's cross pairs (none for share 0).
    cross: Vec<CrossPairs>,
}

/// Copies of the list's and table's entries for one share's cross pairs, in pair order.
#[derive(Clone, Debug, Default)]
struct CrossPairs {
    /// Index of each in the list.
    pair: Vec<u32>,
    first: Vec<u32>,
    second: Vec<u32>,
    sqrt_meff: Vec<f64>,
    frozen: Vec<u8>,
    shear: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    ft: Vec<f64>,
    de: Vec<f64>,
}

impl CrossPairs {
    /// The pairs of earlier shares whose second grain is in `a..b`, in pair order.
    fn of(nl: &NeighborList, table: &PairTable, (a, b): (usize, usize)) -> Self {
        let mut pair: Vec<u32> = (a..b)
            .flat_map(|j| table.pairs_of(j))
            .filter(|&(k, is_first)| !is_first && (nl.first[k] as usize) < a)
            .map(|(k, _)| k as u32)
            .collect();
        pair.sort_unstable();
        let at = |k: &u32| *k as usize;
        let m = pair.len();
        CrossPairs {
            first: pair.iter().map(|k| nl.first[at(k)]).collect(),
            second: pair.iter().map(|k| nl.second[at(k)]).collect(),
            sqrt_meff: pair.iter().map(|k| table.sqrt_meff[at(k)]).collect(),
            frozen: vec![0; m],
            shear: vec![0.0; m],
            fx: vec![0.0; m],
            fy: vec![0.0; m],
            ft: vec![0.0; m],
            de: vec![0.0; m],
            pair,
        }
    }

    /// Copies the histories (and, with sleeping, the frozen flags and kept forces) the cross
    /// pairs have now, before any share advances them.
    fn refresh(&mut self, nl: &NeighborList, table: &PairTable, sleep: bool) {
        for (c, &k) in self.pair.iter().enumerate() {
            let k = k as usize;
            self.shear[c] = nl.shear[k];
            if sleep {
                self.frozen[c] = table.frozen[k];
                (self.fx[c], self.fy[c], self.ft[c]) = (table.fx[k], table.fy[k], table.ft[k]);
            }
        }
    }

    fn slice(&mut self) -> PairSlice<'_> {
        PairSlice {
            first: &self.first,
            second: &self.second,
            sqrt_meff: &self.sqrt_meff,
            frozen: &self.frozen,
            shear: &mut self.shear,
            fx: &mut self.fx,
            fy: &mut self.fy,
            ft: &mut self.ft,
            de: &mut self.de,
        }
    }
}

impl Shares {
    /// Remakes the partition into `count` shares of about equal pair counts if the list was
    /// rebuilt or the count changed. Needs the table synced with the list.
    fn sync(&mut self, nl: &NeighborList, table: &PairTable, count: usize) {
        if self.made_for == Some((nl.generation(), count)) {
            return;
        }
        let n = table.first_start.len() - 1;
        let m = nl.len();
        self.bounds = (0..=count)
            .map(|s| {
                let target = (s * m).div_ceil(count);
                table
                    .first_start
                    .partition_point(|&p| (p as usize) < target)
            })
            .map(|b| b.min(n))
            .collect();
        self.bounds[count] = n;
        self.cuts = self
            .bounds
            .iter()
            .map(|&b| table.first_start[b] as usize)
            .collect();
        self.cross = (0..count)
            .map(|s| CrossPairs::of(nl, table, (self.bounds[s], self.bounds[s + 1])))
            .collect();
        self.made_for = Some((nl.generation(), count));
    }

    /// Share s owns grains `bounds()[s]..bounds()[s + 1]` (empty before the first split).
    pub fn bounds(&self) -> &[usize] {
        &self.bounds
    }
}

/// Grain-grain forces with the pass split into `count` shares run by `crew` (bitwise the one
/// loop, see the module doc). `force`, `torque`: the grains' accumulators. Returns the largest
/// overlap, m, and (if `account`) the pairs' dissipated energy, J, summed in pair order as the
/// one loop sums it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn split_contacts<P>(
    (force, torque): (&mut [Vec2], &mut [f64]),
    nl: &mut NeighborList,
    table: &mut PairTable,
    (shares, count, crew): (&mut Shares, usize, &Crew),
    inp: &PairInputs,
    pass: P,
    (sleep, account): (bool, bool),
) -> (f64, f64)
where
    P: Fn(&PairInputs, PairSlice, Option<&mut Scatter>) -> f64 + Sync,
{
    shares.sync(nl, table, count);
    for c in &mut shares.cross {
        c.refresh(nl, table, sleep);
    }
    // Share 0's energies are summed by its own scatter; only the later shares' are read after.
    let keeping = |keep_pair_forces| PairInputs {
        keep_pair_forces,
        ..*inp
    };
    let (first, later) = (keeping(false), keeping(account));
    let acc = SharedAccumulators::new(force, torque);
    let owned = shares.bounds.windows(2).map(|w| (w[0], w[1]));
    let own_pairs = table.slices_at(nl, &shares.cuts);
    let jobs: Vec<_> = (owned.zip(own_pairs).zip(shares.cross.iter_mut())).collect();
    // Per share: the largest overlap, m, and the pairs' energy summed by its scatter, J.
    let results = crew.map(jobs, &|((range, own), cross)| {
        let inp = if range.0 == 0 { &first } else { &later };
        // SAFETY: the shares' grain ranges are disjoint, and the accumulators are touched by
        // nothing but these scatters until the crew's run returns.
        let mut scatter = unsafe { Scatter::owning(&acc, range) };
        let before = pass(inp, cross.slice(), Some(&mut scatter));
        let m = larger(before, pass(inp, own, Some(&mut scatter)));
        (m, scatter.dissipated_j)
    });
    let max_overlap = results.iter().fold(0.0, |m, r| larger(m, r.0));
    // Share 0 has no cross pairs, so its scatter summed the list's first pairs from 0 in
    // order, as the one loop does (and overlapped with its work); the rest of the sum continues
    // from there over the later shares' pairs, in order.
    let dissipated_j = match (account, results.first()) {
        (true, Some(&(_, first))) => {
            (table.de[shares.cuts[1]..].iter()).fold(first, |sum, de| sum + de)
        }
        _ => 0.0,
    };
    (max_overlap, dissipated_j)
}
