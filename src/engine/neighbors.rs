//! Verlet neighbour list built from a cell grid, with the per-pair tangential history.
//!
//! The list holds every pair (i < j) whose surfaces are closer than `skin` at build time, sorted
//! by (i, j). It is rebuilt when some grain has moved more than skin/2 since the last build, so
//! no pair can come into contact unseen. Histories move from the old list to the new one by a
//! merge of the two sorted lists (O(pairs)), so a rebuild never loses a contact's memory.
//! Cells have side 2 R_max + skin: a pair within range lies in the same or adjacent cells.
//! Under a period along x, separations and displacements use the minimum image; a pair is
//! listed once, through its nearest image.

use super::Vec2;
use super::cells::CellGrid;
use super::periodic::{PeriodicX, displacement};

/// The neighbour list and the contact histories it carries.
#[derive(Clone, Debug, Default)]
pub struct NeighborList {
    /// Verlet skin, m.
    pub skin_m: f64,
    /// Period along x, if the sides are periodic (positions then lie in [0, W)).
    pub period: Option<PeriodicX>,
    /// First grain of each pair.
    pub first: Vec<u32>,
    /// Second grain of each pair (first < second).
    pub second: Vec<u32>,
    /// Tangential elastic displacement of each pair, m (0 when not touching).
    pub shear: Vec<f64>,
    /// Positions at the last build, m.
    ref_pos: Vec<Vec2>,
    /// Number of builds so far (statistics only).
    pub builds: u64,
    /// Cell grid used for building (kept to reuse its buffers).
    grid: CellGrid,
    /// Identifies this build among all lists of the process, so that tables derived from the
    /// pairs (see [`super::contacts::PairTable`]) know when to rebuild.
    generation: u64,
}

/// A built list as another list over the same grains (the root's candidates) follows it: until
/// the list is rebuilt (its generation changes), every grain stays within skin/2 of `ref_pos`,
/// so candidates found around these positions with a skin at least this one stay valid.
#[derive(Clone, Copy, Debug)]
pub struct ListView<'a> {
    /// The build ([`NeighborList::generation`]).
    pub generation: u64,
    /// The list's skin, m.
    pub skin_m: f64,
    /// The grains' positions at the build, m.
    pub ref_pos: &'a [Vec2],
}

/// Source of list generations (unique per build in the process; no effect on results).
static GENERATIONS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

impl NeighborList {
    /// An empty list with the given skin (m).
    pub fn new(skin_m: f64) -> Self {
        NeighborList {
            skin_m,
            ..Default::default()
        }
    }

    /// The build this list holds (0: never built); changes with every build.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Bytes held by the list, its histories and its grid.
    pub fn bytes(&self) -> usize {
        4 * (self.first.capacity() + self.second.capacity())
            + 8 * self.shear.capacity()
            + 16 * self.ref_pos.capacity()
            + self.grid.bytes()
    }

    /// Number of pairs in the list.
    pub fn len(&self) -> usize {
        self.first.len()
    }

    /// True when the list holds no pair.
    pub fn is_empty(&self) -> bool {
        self.first.is_empty()
    }

    /// True when a grain moved more than skin/2 since the last build (or never built).
    pub fn needs_rebuild(&self, pos: &[Vec2]) -> bool {
        let period = self.period;
        if self.ref_pos.len() != pos.len() {
            return true;
        }
        self.moved_too_far(largest_move_d2(period, &self.ref_pos, pos))
    }

    /// Whether a largest squared displacement `worst_d2` (m²) since the build exceeds (skin/2)².
    fn moved_too_far(&self, worst_d2: f64) -> bool {
        worst_d2 > 0.25 * self.skin_m * self.skin_m
    }

    /// Positions at the last build, m (empty before the first).
    pub fn ref_positions(&self) -> &[Vec2] {
        &self.ref_pos
    }

    /// What another list over the same grains needs to follow this one's checks (see
    /// [`ListView`]); valid after this step's [`NeighborList::update`], until the grains move.
    pub fn view(&self) -> ListView<'_> {
        ListView {
            generation: self.generation,
            skin_m: self.skin_m,
            ref_pos: &self.ref_pos,
        }
    }

    /// Rebuilds the list if needed. Returns true if it did. `worst_d2`: the largest squared
    /// displacement from [`NeighborList::ref_positions`] (m², NaNs skipped, every grain of
    /// `pos` counted) if the caller already has it, as [`NeighborList::needs_rebuild`] would
    /// find it; otherwise it is computed here.
    pub fn update(&mut self, pos: &[Vec2], radius: &[f64], worst_d2: Option<f64>) -> bool {
        let rebuild = match worst_d2 {
            Some(d2) if self.ref_pos.len() == pos.len() => self.moved_too_far(d2),
            _ => self.needs_rebuild(pos),
        };
        if rebuild {
            self.build(pos, radius);
            true
        } else {
            false
        }
    }

    /// Builds the list from scratch, carrying over the histories of pairs that remain.
    pub fn build(&mut self, pos: &[Vec2], radius: &[f64]) {
        let n = pos.len();
        let (first, second) = self.find_pairs(pos, radius);
        // Merge old histories into the new sorted list.
        let mut shear = vec![0.0; first.len()];
        let mut k_old = 0;
        for k in 0..first.len() {
            let key = ((first[k] as u64) << 32) | second[k] as u64;
            while k_old < self.first.len()
                && (((self.first[k_old] as u64) << 32) | self.second[k_old] as u64) < key
            {
                k_old += 1;
            }
            if k_old < self.first.len()
                && (((self.first[k_old] as u64) << 32) | self.second[k_old] as u64) == key
            {
                shear[k] = self.shear[k_old];
            }
        }
        self.first = first;
        self.second = second;
        self.shear = shear;
        self.ref_pos.clear();
        self.ref_pos.extend_from_slice(&pos[..n]);
        self.builds += 1;
        self.generation = GENERATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }

    /// Sets the history of pair (i, j) if it is in the list (used when loading a saved state).
    /// Returns false if the pair is not in the list. O(log pairs): the list is sorted by (i, j).
    pub fn set_shear(&mut self, i: u32, j: u32, value: f64) -> bool {
        let (a, b) = if i < j { (i, j) } else { (j, i) };
        let lo = self.first.partition_point(|&f| f < a);
        let hi = lo + self.first[lo..].partition_point(|&f| f == a);
        let k = lo + self.second[lo..hi].partition_point(|&s| s < b);
        if k < hi && self.second[k] == b {
            self.shear[k] = value;
            true
        } else {
            false
        }
    }

    /// All pairs (i < j) with |x_i − x_j| < r_i + r_j + skin, sorted by (i, j), via a cell grid
    /// of side 2 R_max + skin (a pair in range lies in the same or adjacent cells).
    fn find_pairs(&mut self, pos: &[Vec2], radius: &[f64]) -> (Vec<u32>, Vec<u32>) {
        let period = self.period;
        let n = pos.len();
        if n < 2 {
            return (Vec::new(), Vec::new());
        }
        let r_max = radius.iter().cloned().fold(0.0, f64::max);
        self.grid.build(pos, 2.0 * r_max + self.skin_m, period);
        let mut first = Vec::with_capacity(3 * n);
        let mut second = Vec::with_capacity(3 * n);
        let mut row: Vec<u32> = Vec::with_capacity(32);
        for i in 0..n {
            row.clear();
            self.grid.for_each_near(pos[i], |j| {
                let ju = j as usize;
                if ju > i {
                    let [dx, dy] = displacement(period, pos[i], pos[ju]);
                    let range = radius[i] + radius[ju] + self.skin_m;
                    if dx * dx + dy * dy < range * range {
                        row.push(j);
                    }
                }
            });
            row.sort_unstable();
            for &j in &row {
                first.push(i as u32);
                second.push(j);
            }
        }
        (first, second)
    }
}

/// All pairs (i < j) whose surfaces overlap (|x_i − x_j| < r_i + r_j), by brute force, O(N²).
/// The reference that tests compare the cell search with.
pub fn brute_force_contacts(pos: &[Vec2], radius: &[f64]) -> Vec<(u32, u32)> {
    brute_force_contacts_in(pos, radius, None)
}

/// [`brute_force_contacts`] under an optional period along x (every image considered: the
/// pair touches if any image of j touches i).
pub fn brute_force_contacts_in(
    pos: &[Vec2],
    radius: &[f64],
    period: Option<PeriodicX>,
) -> Vec<(u32, u32)> {
    let shifts: &[f64] = match period {
        Some(p) => &[-p.width_m, 0.0, p.width_m],
        None => &[0.0],
    };
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let r = radius[i] + radius[j];
            let touches = shifts.iter().any(|s| {
                let dx = pos[j][0] + s - pos[i][0];
                let dy = pos[j][1] - pos[i][1];
                dx * dx + dy * dy < r * r
            });
            if touches {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

/// The largest squared displacement from `refs` to `pos` (m², the same grains in the same
/// order; periodic along x if `period`), NaNs skipped (a NaN position fails the soil's checks
/// anyway). Without an early exit: a loop that vectorizes, for lists that almost never need
/// rebuilding.
pub fn largest_move_d2(period: Option<PeriodicX>, refs: &[Vec2], pos: &[Vec2]) -> f64 {
    let d2 = |(p, q): (&Vec2, &Vec2)| {
        let [dx, dy] = displacement(period, *q, *p);
        dx * dx + dy * dy
    };
    let mut worst = [0.0f64; 4];
    let mut chunks = pos.chunks_exact(4).zip(refs.chunks_exact(4));
    for (p, q) in &mut chunks {
        for l in 0..4 {
            worst[l] = super::larger(worst[l], d2((&p[l], &q[l])));
        }
    }
    let n4 = pos.len().min(refs.len()) / 4 * 4;
    let tail = pos[n4..].iter().zip(&refs[n4..]).map(d2);
    tail.chain(worst).fold(0.0, f64::max)
}
