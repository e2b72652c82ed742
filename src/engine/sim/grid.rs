//! The uniform neighbour grid: cells of size ≥ h, particles counting-sorted by cell.
//!
//! After [`Grid::sort`], the particles of cell `c` are the index range
//! `cell_start[c]..cell_start[c + 1]`, and because cells are numbered x-fastest the three
//! cells x−1..x+1 of one row are one contiguous range: a 3×3×3 neighbourhood is 9 ranges.
//! Positions outside the grid are clamped into the border cells, which keeps the search
//! correct (distances are still checked) for fluid above an open top.

use glam::Vec3;
use std::ops::Range;

/// A dense grid over the domain box with `cell_start` offsets into the sorted particles.
#[derive(Clone, Debug)]
pub struct Grid {
    origin: Vec3,
    inv_cell: f32,
    dims: [usize; 3],
    /// Start of each cell's particles in sorted order; one extra entry at the end.
    cell_start: Vec<u32>,
}

impl Grid {
    /// A grid covering `[min, max]` (metres) with cubic cells of side `cell` ≥ h.
    pub fn new(min: Vec3, max: Vec3, cell: f32) -> Self {
        let extent = (max - min) / cell;
        let dims = [0, 1, 2].map(|a| (extent[a].ceil() as usize).max(1));
        Self {
            origin: min,
            inv_cell: 1.0 / cell,
            dims,
            cell_start: vec![0; dims[0] * dims[1] * dims[2] + 1],
        }
    }

    /// Cells along x, y and z.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Bytes held by the grid.
    pub fn heap_bytes(&self) -> usize {
        self.cell_start.capacity() * 4
    }

    /// Integer cell coordinates of `p`, clamped into the grid.
    #[inline]
    pub fn coords(&self, p: Vec3) -> [usize; 3] {
        let q = (p - self.origin) * self.inv_cell;
        // `as` saturates (NaN → 0), so a wild position still lands in a real cell.
        let axis = |v: f32, n: usize| (v.floor() as i64).clamp(0, n as i64 - 1) as usize;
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
    pub fn sort(&mut self, positions: &[Vec3], keys: &mut Vec<u32>, perm: &mut Vec<u32>) {
        use rayon::prelude::*;
        let n = positions.len();
        keys.resize(n, 0);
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

    /// Calls `visit` with the particle ranges of the 9 rows that make up the 3×3×3 block of
    /// cells around cell `c` (clipped at the grid's faces).
    #[inline]
    pub fn for_each_neighbour_row(&self, c: [usize; 3], mut visit: impl FnMut(Range<usize>)) {
        let x0 = c[0].saturating_sub(1);
        let x1 = (c[0] + 1).min(self.dims[0] - 1);
        for z in c[2].saturating_sub(1)..=(c[2] + 1).min(self.dims[2] - 1) {
            for y in c[1].saturating_sub(1)..=(c[1] + 1).min(self.dims[1] - 1) {
                let a = self.cell_start[self.linear([x0, y, z])] as usize;
                let b = self.cell_start[self.linear([x1, y, z]) + 1] as usize;
                visit(a..b);
            }
        }
    }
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
        let (mut keys, mut perm) = (Vec::new(), Vec::new());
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
    fn positions_outside_are_clamped_into_border_cells() {
        let g = Grid::new(Vec3::ZERO, Vec3::splat(1.0), 0.25);
        assert_eq!(g.coords(Vec3::new(-5.0, 0.5, 9.0)), [0, 2, 3]);
        assert_eq!(g.coords(Vec3::splat(f32::NAN)), [0, 0, 0]);
    }
}
