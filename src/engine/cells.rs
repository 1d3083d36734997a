//! A uniform cell grid over points (grain centres), filled by counting sort: the items of cell c
//! are `items[start[c]..start[c+1]]`, in increasing index order. Used by the grain neighbour list
//! and by the root's and rod's contact search.
//!
//! With a period W along x the grid spans [0, W) in nx = ⌊W/side⌋ columns of width W/nx ≥ side,
//! and column neighbours wrap (column nx − 1 touches column 0). With nx ≥ 3 the 3 × 3 block
//! around a cell holds each cell once; with fewer columns every column is visited once.

use super::Vec2;
use super::periodic::PeriodicX;

/// The grid; rebuilt from scratch each time (reusing its buffers).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    lo: Vec2,
    /// Cell width along x and y, m.
    side: Vec2,
    nx: usize,
    ny: usize,
    period: Option<PeriodicX>,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl CellGrid {
    /// Bins `pos` into cells of side at least `min_side`; the side doubles until there are
    /// at most ~4 cells per point, so a stray far-away point cannot make the grid huge. With a
    /// period, `pos` must be wrapped into [0, W).
    pub fn build(&mut self, pos: &[Vec2], min_side: f64, period: Option<PeriodicX>) {
        let n = pos.len();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in pos {
            for a in 0..2 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        if n == 0 {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        if let Some(p) = period {
            lo[0] = 0.0;
            hi[0] = p.width_m;
        }
        let mut side = min_side.max(1e-12);
        let cap = (4 * n + 16) as f64;
        while ((hi[0] - lo[0]) / side + 1.0) * ((hi[1] - lo[1]) / side + 1.0) > cap {
            side *= 2.0;
        }
        self.lo = lo;
        self.period = period;
        (self.nx, self.side[0]) = match period {
            Some(p) => {
                let nx = ((p.width_m / side) as usize).max(1);
                (nx, p.width_m / nx as f64)
            }
            None => (((hi[0] - lo[0]) / side) as usize + 1, side),
        };
        self.side[1] = side;
        self.ny = ((hi[1] - lo[1]) / side) as usize + 1;
        self.start.clear();
        self.start.resize(self.nx * self.ny + 1, 0);
        for p in pos {
            let c = self.cell(*p);
            self.start[c + 1] += 1;
        }
        for c in 0..self.nx * self.ny {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(n, 0);
        let mut fill = self.start.clone();
        for (i, p) in pos.iter().enumerate() {
            let c = self.cell(*p);
            self.items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
    }

    /// Bytes held by the grid's buffers.
    pub fn bytes(&self) -> usize {
        4 * (self.start.capacity() + self.items.capacity())
    }

    /// Column and row of a point, clamped to the grid.
    #[inline]
    pub fn coords(&self, p: Vec2) -> (usize, usize) {
        let cx = (((p[0] - self.lo[0]) / self.side[0]).max(0.0) as usize).min(self.nx - 1);
        let cy = (((p[1] - self.lo[1]) / self.side[1]).max(0.0) as usize).min(self.ny - 1);
        (cx, cy)
    }

    #[inline]
    fn cell(&self, p: Vec2) -> usize {
        let (cx, cy) = self.coords(p);
        cy * self.nx + cx
    }

    /// Row range of [y0, y1], clamped to the grid.
    #[inline]
    fn rows(&self, y0: f64, y1: f64) -> std::ops::RangeInclusive<usize> {
        self.coords([self.lo[0], y0]).1..=self.coords([self.lo[0], y1]).1
    }

    /// Calls `f` for the columns overlapping [x0, x1]: clamped without a period; with one,
    /// unwrapped column indices taken modulo nx, each column at most once.
    #[inline]
    fn for_each_column(&self, x0: f64, x1: f64, mut f: impl FnMut(usize)) {
        match self.period {
            None => {
                let a = self.coords([x0, self.lo[1]]).0;
                let b = self.coords([x1, self.lo[1]]).0;
                (a..=b).for_each(f);
            }
            Some(_) => {
                let a = (x0 / self.side[0]).floor() as i64;
                let b = (x1 / self.side[0]).floor() as i64;
                let nx = self.nx as i64;
                if b - a + 1 >= nx {
                    (0..self.nx).for_each(f);
                } else {
                    (a..=b).for_each(|c| f(c.rem_euclid(nx) as usize));
                }
            }
        }
    }

    #[inline]
    fn for_each_in_cell(&self, cx: usize, cy: usize, f: &mut impl FnMut(u32)) {
        let c = cy * self.nx + cx;
        for &i in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
            f(i);
        }
    }

    /// Calls `f` for every item in the cells overlapping the box [lo, hi] (rows clamped to the
    /// grid; columns wrapped under a period, so the box may lie outside [0, W)).
    #[inline]
    pub fn for_each_in_box(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(u32)) {
        for cy in self.rows(lo[1], hi[1]) {
            self.for_each_column(lo[0], hi[0], |cx| self.for_each_in_cell(cx, cy, &mut f));
        }
    }

    /// Calls `f` for every item in the 3×3 block of cells around the point's cell (columns
    /// wrapped under a period).
    #[inline]
    pub fn for_each_near(&self, p: Vec2, mut f: impl FnMut(u32)) {
        let (cx, cy) = self.coords(p);
        let x = self.lo[0] + (cx as f64 + 0.5) * self.side[0];
        for gy in cy.saturating_sub(1)..=(cy + 1).min(self.ny - 1) {
            self.for_each_column(x - self.side[0], x + self.side[0], |gx| {
                self.for_each_in_cell(gx, gy, &mut f)
            });
        }
    }
}
