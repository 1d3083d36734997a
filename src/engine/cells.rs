//! A uniform cell grid over points (grain centres), filled by counting sort: the items of cell c
//! are `items[start[c]..start[c+1]]`, in increasing index order. Used by the grain neighbour list
//! and by the root's and rod's contact search.

use super::Vec2;

/// The grid; rebuilt from scratch each time (reusing its buffers).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    lo: Vec2,
    side: f64,
    nx: usize,
    ny: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl CellGrid {
    /// Bins `pos` into square cells of side at least `min_side`; the side doubles until there are
    /// at most ~4 cells per point, so a stray far-away point cannot make the grid huge.
    pub fn build(&mut self, pos: &[Vec2], min_side: f64) {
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
        let mut side = min_side.max(1e-12);
        let cap = (4 * n + 16) as f64;
        while ((hi[0] - lo[0]) / side + 1.0) * ((hi[1] - lo[1]) / side + 1.0) > cap {
            side *= 2.0;
        }
        self.lo = lo;
        self.side = side;
        self.nx = ((hi[0] - lo[0]) / side) as usize + 1;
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

    /// Column and row of a point, clamped to the grid.
    #[inline]
    pub fn coords(&self, p: Vec2) -> (usize, usize) {
        let cx = (((p[0] - self.lo[0]) / self.side).max(0.0) as usize).min(self.nx - 1);
        let cy = (((p[1] - self.lo[1]) / self.side).max(0.0) as usize).min(self.ny - 1);
        (cx, cy)
    }

    #[inline]
    fn cell(&self, p: Vec2) -> usize {
        let (cx, cy) = self.coords(p);
        cy * self.nx + cx
    }

    /// Calls `f` for every item in the cells overlapping the box [lo, hi] (clamped to the grid).
    #[inline]
    pub fn for_each_in_box(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(u32)) {
        let (x0, y0) = self.coords(lo);
        let (x1, y1) = self.coords(hi);
        for cy in y0..=y1 {
            for cx in x0..=x1 {
                let c = cy * self.nx + cx;
                for &i in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                    f(i);
                }
            }
        }
    }

    /// Calls `f` for every item in the 3×3 block of cells around the point's cell.
    #[inline]
    pub fn for_each_near(&self, p: Vec2, mut f: impl FnMut(u32)) {
        let (cx, cy) = self.coords(p);
        for gy in cy.saturating_sub(1)..=(cy + 1).min(self.ny - 1) {
            for gx in cx.saturating_sub(1)..=(cx + 1).min(self.nx - 1) {
                let c = gy * self.nx + gx;
                for &i in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                    f(i);
                }
            }
        }
    }
}
