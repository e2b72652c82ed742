//! The simulation's neighbour grid: dense over the domain box, counting-sorted, with cells
//! split finer along x.
//!
//! Cells are h × h in y and z but h / [`X_SPLIT`] along x, numbered x-fastest, so one
//! (y, z) row of cells is one contiguous range of the sorted particles. A neighbourhood
//! query walks the 3 × 3 rows around a particle, skips rows whose y–z distance is already
//! at least h, and in each remaining row takes only the x cells within
//! w = √(h² − d²) of the particle: about half the candidates of a plain 27-cell scan, for
//! X_SPLIT times the cell offsets (4 bytes each).
//! Positions outside the grid are clamped into the border cells, and border rows count
//! as unbounded, which keeps the search exact for fluid above an open top.

use glam::Vec3;
use std::ops::Range;

/// How many times finer the cells are along x than h.
const X_SPLIT: usize = 2;

/// A dense grid over the domain box with `cell_start` offsets into the sorted particles.
#[derive(Clone, Debug)]
pub(crate) struct Grid {
    origin: Vec3,
    /// Cell size along y and z (≥ h), metres.
    cell: f32,
    /// Reciprocal cell sizes along x, y, z, 1/m.
    inv_cell: Vec3,
    dims: [usize; 3],
    /// Start of each cell's particles in sorted order; one extra entry at the end.
    cell_start: Vec<u32>,
}

impl Grid {
    /// A grid covering `[min, max]` (metres) for support radius `cell` ≥ h: cells of
    /// `cell` along y and z and `cell / X_SPLIT` along x.
    pub(crate) fn new(min: Vec3, max: Vec3, cell: f32) -> Self {
        let inv_cell = Vec3::new(X_SPLIT as f32 / cell, 1.0 / cell, 1.0 / cell);
        let extent = (max - min) * inv_cell;
        let dims = [0, 1, 2].map(|a| (extent[a].ceil() as usize).max(1));
        Self {
            origin: min,
            cell,
            inv_cell,
            dims,
            cell_start: vec![0; dims[0] * dims[1] * dims[2] + 1],
        }
    }

    /// Bytes held by the grid.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.cell_start.capacity() * 4
    }

    /// Integer cell coordinates of `p`, clamped into the grid.
    #[inline]
    fn coords(&self, p: Vec3) -> [usize; 3] {
        let q = (p - self.origin) * self.inv_cell;
        [
            axis(q.x, self.dims[0]),
            axis(q.y, self.dims[1]),
            axis(q.z, self.dims[2]),
        ]
    }

    #[inline]
    fn linear(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// Counting-sorts particles by cell: writes each particle's cell into `keys` and a
    /// stable permutation into `perm` (`sorted[k] = old[perm[k]]`), and fills the cell
    /// offsets for the sorted order. Stable, so ties keep their order: deterministic.
    /// `keys` must have one slot per particle.
    pub(crate) fn sort(&mut self, positions: &[Vec3], keys: &mut [u32], perm: &mut Vec<u32>) {
        use rayon::prelude::*;
        let n = positions.len();
        keys.par_iter_mut()
            .zip(positions.par_iter())
            .for_each(|(k, &p)| *k = self.linear(self.coords(p)) as u32);
        self.cell_start.fill(0);
        for &k in keys.iter() {
            self.cell_start[k as usize + 1] += 1;
        }
        for c in 1..self.cell_start.len() {
            self.cell_start[c] += self.cell_start[c - 1];
        }
        // Scatter with a running cursor per cell; `cell_start[c]` is restored afterwards by
        // reading it back from the shifted copy in `cursor`.
        perm.resize(n, 0);
        let mut cursor = std::mem::take(&mut self.cell_start);
        for (i, &k) in keys.iter().enumerate() {
            let slot = &mut cursor[k as usize];
            perm[*slot as usize] = i as u32;
            *slot += 1;
        }
        // Each cursor now sits at its cell's end, which is the next cell's start.
        cursor.rotate_right(1);
        cursor[0] = 0;
        self.cell_start = cursor;
    }

    /// Number of cells.
    pub(crate) fn cells(&self) -> usize {
        self.cell_start.len() - 1
    }

    /// The occupied cells of the last sort, ascending: (cell, particles in it).
    pub(crate) fn occupied(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.cell_start
            .windows(2)
            .enumerate()
            .filter(|(_, w)| w[1] > w[0])
            .map(|(c, w)| (c as u32, w[1] - w[0]))
    }

    /// Restores the cell offsets from [`Grid::occupied`]'s list, as if the last sort had
    /// put that many particles in each cell. `None` (and the grid unchanged) unless the
    /// cells ascend strictly, lie in the grid and hold at least one and at most
    /// `particles` particles in all.
    pub(crate) fn restore_occupied(
        &mut self,
        occupied: &[(u32, u32)],
        particles: usize,
    ) -> Option<()> {
        let mut counts = vec![0u32; self.cell_start.len()];
        let (mut last, mut total) = (None, 0u64);
        for &(cell, count) in occupied {
            let c = cell as usize;
            if c >= self.cells() || count == 0 || last.is_some_and(|l| l >= cell) {
                return None;
            }
            total += count as u64;
            if total > particles as u64 {
                return None;
            }
            counts[c + 1] = count;
            last = Some(cell);
        }
        for c in 1..counts.len() {
            counts[c] += counts[c - 1];
        }
        self.cell_start = counts;
        Some(())
    }

    /// Calls `visit` with particle ranges that together hold every particle within `h` of
    /// `p` (and some beyond it): for each of the 3 × 3 (y, z) rows around `p` that can
    /// reach within h, the run of x cells within reach. `h` must not exceed the cell size.
    #[inline]
    pub(crate) fn for_each_neighbour_row(
        &self,
        p: Vec3,
        h: f32,
        mut visit: impl FnMut(Range<usize>),
    ) {
        let q = p - self.origin;
        let h2 = h * h;
        let (nx, ny, nz) = (self.dims[0], self.dims[1], self.dims[2]);
        let cy = axis(q.y * self.inv_cell.y, ny);
        let cz = axis(q.z * self.inv_cell.z, nz);
        let (y0, y1) = (cy.saturating_sub(1), (cy + 1).min(ny - 1));
        // Squared y gaps of the (at most 3) rows, computed once rather than per z.
        let mut gy2 = [0.0f32; 3];
        for (k, y) in (y0..=y1).enumerate() {
            let g = self.gap(q.y, y, ny);
            gy2[k] = g * g;
        }
        for z in cz.saturating_sub(1)..=(cz + 1).min(nz - 1) {
            let dz = self.gap(q.z, z, nz);
            let dz2 = dz * dz;
            if dz2 >= h2 {
                continue;
            }
            for (k, y) in (y0..=y1).enumerate() {
                let d2 = dz2 + gy2[k];
                if d2 >= h2 {
                    continue;
                }
                let w = (h2 - d2).sqrt();
                let x0 = axis((q.x - w) * self.inv_cell.x, nx);
                let x1 = axis((q.x + w) * self.inv_cell.x, nx);
                let row = nx * (y + ny * z);
                let a = self.cell_start[row + x0] as usize;
                let b = self.cell_start[row + x1 + 1] as usize;
                visit(a..b);
            }
        }
    }

    /// Calls `visit` with particle ranges that together hold every particle within
    /// horizontal distance `h` of the vertical line through `(x, y)` (and some beyond it):
    /// in every z layer of cells, the (at most 3) y rows within reach and in each the run
    /// of x cells within reach. `h` must not exceed the cell size.
    pub(crate) fn for_each_column_row(
        &self,
        x: f32,
        y: f32,
        h: f32,
        mut visit: impl FnMut(Range<usize>),
    ) {
        let (qx, qy) = (x - self.origin.x, y - self.origin.y);
        let h2 = h * h;
        let (nx, ny, nz) = (self.dims[0], self.dims[1], self.dims[2]);
        let cy = axis(qy * self.inv_cell.y, ny);
        for yr in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
            let g = self.gap(qy, yr, ny);
            if g * g >= h2 {
                continue;
            }
            let w = (h2 - g * g).sqrt();
            let x0 = axis((qx - w) * self.inv_cell.x, nx);
            let x1 = axis((qx + w) * self.inv_cell.x, nx);
            for z in 0..nz {
                let row = nx * (yr + ny * z);
                let a = self.cell_start[row + x0] as usize;
                let b = self.cell_start[row + x1 + 1] as usize;
                visit(a..b);
            }
        }
    }

    /// The same ranges as [`Grid::for_each_neighbour_row`], collected: at most 9, as
    /// `(start, end)` pairs in the first `count` entries.
    #[inline]
    pub(crate) fn neighbour_rows(&self, p: Vec3, h: f32) -> ([(u32, u32); 9], usize) {
        let mut rows = [(0u32, 0u32); 9];
        let mut count = 0;
        self.for_each_neighbour_row(p, h, |r| {
            rows[count] = (r.start as u32, r.end as u32);
            count += 1;
        });
        (rows, count)
    }

    /// The cell `p` falls in (clamped into the grid), as an index for
    /// [`Grid::cell_neighbour_rows`].
    #[inline]
    pub(crate) fn cell_of(&self, p: Vec3) -> usize {
        self.linear(self.coords(p))
    }

    /// Ranges that together hold every particle within `h` of any point of `cell` (and
    /// more): the 3 × 3 (y, z) rows around it, in [`Grid::for_each_neighbour_row`]'s order,
    /// each with the x cells within h of the cell's x extent. A superset of every point's
    /// own ranges, row by row, so a scan over it finds the same neighbours in the same
    /// order; it is computed once for all the particles of a cell. At most 9, as
    /// `(start, end)` pairs in the first `count` entries. `h` must not exceed the cell size.
    #[inline]
    pub(crate) fn cell_neighbour_rows(&self, cell: usize, h: f32) -> ([(u32, u32); 9], usize) {
        let (nx, ny, nz) = (self.dims[0], self.dims[1], self.dims[2]);
        let (cx, cy, cz) = (cell % nx, cell / nx % ny, cell / (nx * ny));
        // Cell cx spans [cx, cx + 1) in scaled x; h in scaled x units.
        let hx = h * self.inv_cell.x;
        let x0 = axis(cx as f32 - hx, nx);
        let x1 = axis(cx as f32 + 1.0 + hx, nx);
        let mut rows = [(0u32, 0u32); 9];
        let mut count = 0;
        for z in cz.saturating_sub(1)..=(cz + 1).min(nz - 1) {
            for y in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                let row = nx * (y + ny * z);
                rows[count] = (self.cell_start[row + x0], self.cell_start[row + x1 + 1]);
                count += 1;
            }
        }
        (rows, count)
    }

    /// Distance along y or z from offset `q` (metres from the origin) to cell `c` of `n`;
    /// border cells extend to infinity because clamped particles live in them.
    #[inline]
    fn gap(&self, q: f32, c: usize, n: usize) -> f32 {
        let lo = c as f32 * self.cell;
        let below = if c == 0 { 0.0 } else { lo - q };
        let above = if c + 1 == n {
            0.0
        } else {
            q - (lo + self.cell)
        };
        below.max(above).max(0.0)
    }
}

/// Cell index of a scaled coordinate along one axis of `n` cells, clamped into the grid.
/// `as` truncates toward zero and saturates (NaN → 0); after the clamp that equals floor,
/// and it avoids a libm `floorf` call in the hottest loop.
#[inline]
fn axis(v: f32, n: usize) -> usize {
    (v as i64).clamp(0, n as i64 - 1) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sort_groups_particles_by_cell_stably() {
        let mut g = Grid::new(Vec3::ZERO, Vec3::splat(1.0), 0.25);
        let pos: Vec<Vec3> = (0..200)
            .map(|i| {
                let f = i as f32;
                Vec3::new((f * 0.37).fract(), (f * 0.61).fract(), (f * 0.11).fract())
            })
            .collect();
        let (mut keys, mut perm) = (vec![0; pos.len()], Vec::new());
        g.sort(&pos, &mut keys, &mut perm);
        let mut seen = vec![false; pos.len()];
        for w in perm.windows(2) {
            let (a, b) = (w[0] as usize, w[1] as usize);
            assert!(keys[a] < keys[b] || (keys[a] == keys[b] && a < b));
        }
        for &p in &perm {
            seen[p as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
        for (k, &p) in perm.iter().enumerate() {
            let c = keys[p as usize] as usize;
            assert!((g.cell_start[c] as usize..g.cell_start[c + 1] as usize).contains(&k));
        }
    }

    #[test]
    fn column_rows_hold_every_particle_near_the_line() {
        let mut g = Grid::new(Vec3::ZERO, Vec3::new(1.0, 0.7, 0.9), 0.1);
        let mut pos: Vec<Vec3> = (0..3000)
            .map(|i| {
                let f = i as f32;
                Vec3::new(
                    (f * 0.37).fract(),
                    (f * 0.61).fract() * 0.7,
                    (f * 0.11).fract(),
                )
            })
            .collect();
        // Beyond the top and the side walls: clamped into the border cells.
        pos.push(Vec3::new(0.42, 0.33, 1.5));
        pos.push(Vec3::new(0.42, -0.1, 0.3));
        let (mut keys, mut perm) = (vec![0; pos.len()], Vec::new());
        g.sort(&pos, &mut keys, &mut perm);
        let sorted: Vec<Vec3> = perm.iter().map(|&k| pos[k as usize]).collect();
        for (x, y) in [(0.42, 0.33), (0.0, 0.0), (0.99, 0.69), (0.42, 0.0)] {
            let mut seen = vec![false; sorted.len()];
            g.for_each_column_row(x, y, 0.1, |r| r.for_each(|k| seen[k] = true));
            for (k, p) in sorted.iter().enumerate() {
                let d2 = (p.x - x).powi(2) + (p.y - y).powi(2);
                assert!(seen[k] || d2 >= 0.01, "({x}, {y}) misses {p}");
            }
        }
    }

    #[test]
    fn positions_outside_are_clamped_into_border_cells() {
        let g = Grid::new(Vec3::ZERO, Vec3::splat(1.0), 0.25);
        assert_eq!(g.coords(Vec3::new(-5.0, 0.5, 9.0)), [0, 2, 3]);
        // x cells are 0.25 / X_SPLIT wide.
        assert_eq!(
            g.coords(Vec3::new(0.3, 0.5, 9.0))[0],
            (0.3 / (0.25 / X_SPLIT as f32)) as usize
        );
        assert_eq!(g.coords(Vec3::splat(f32::NAN)), [0, 0, 0]);
    }
}
