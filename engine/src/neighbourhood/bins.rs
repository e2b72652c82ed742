//! Sparse bins: particle indices grouped by the cells they fall in or reach, for positions
//! with no box around them (the surface's blocks, spray's cells of h).
//!
//! A cell is an integer triple of any cell size the caller chooses; its key packs 21 bits
//! per axis, z-major and x fastest, so ascending keys visit cells in (z, y, x) order and a
//! row of x-neighbours is a run of consecutive keys. Only occupied cells are stored, in key
//! order, each with its particles in ascending index order: a sum over a cell's or a row's
//! particles visits them in the same order at any thread count.

use glam::{IVec3, UVec3};
use rayon::prelude::*;
use std::ops::Range;

/// Added to each coordinate so that a key holds it in 21 unsigned bits.
const KEY_OFFSET: i32 = 1 << 20;

/// Cell `c`'s key; each coordinate must lie in [−2²⁰, 2²⁰).
pub(crate) fn cell_key(c: IVec3) -> u64 {
    let u = (c + KEY_OFFSET).as_uvec3();
    (u64::from(u.z) << 42) | (u64::from(u.y) << 21) | u64::from(u.x)
}

/// The cell of a key made by [`cell_key`].
pub(crate) fn key_cell(key: u64) -> IVec3 {
    let m = (1u64 << 21) - 1;
    IVec3::new(
        (key & m) as i32,
        ((key >> 21) & m) as i32,
        (key >> 42) as i32,
    ) - KEY_OFFSET
}

/// The occupied cells, each with the particles binned into it, in ascending key order.
pub(crate) struct CellBins {
    /// Cell keys, ascending.
    pub(crate) keys: Vec<u64>,
    /// `particles[starts[i]..starts[i + 1]]` are binned into cell `i`; one extra entry at
    /// the end.
    pub(crate) starts: Vec<usize>,
    /// Particle indices, grouped by cell, ascending within a cell.
    pub(crate) particles: Vec<u32>,
}

impl CellBins {
    /// Bins particle `i` into every cell of its box `boxes[i]` = (first, last), inclusive
    /// on each axis.
    pub(crate) fn new(boxes: &[(IVec3, IVec3)]) -> Self {
        if boxes.is_empty() {
            return Self::by_sorting(boxes);
        }
        let (lo, hi) = boxes.iter().fold((IVec3::MAX, IVec3::MIN), |(lo, hi), r| {
            (lo.min(r.0), hi.max(r.1))
        });
        let dims = (hi - lo + 1).max(IVec3::ZERO).as_u64vec3();
        let volume = dims.x.saturating_mul(dims.y).saturating_mul(dims.z);
        // A counter per cell of the bounding box is cheaper than sorting, unless the
        // particles are a few far-apart pieces in a mostly empty box.
        if volume <= (4 * boxes.len() as u64).max(1 << 12) {
            Self::by_counting(boxes, lo, dims.as_uvec3())
        } else {
            Self::by_sorting(boxes)
        }
    }

    /// The particles binned into cell `i`.
    pub(crate) fn particles_of(&self, i: usize) -> &[u32] {
        &self.particles[self.starts[i]..self.starts[i + 1]]
    }

    /// The entries of `particles` binned into the cells `first` to `last` of one row (the
    /// two differ in x only): one run, the cells in x order.
    pub(crate) fn row(&self, first: IVec3, last: IVec3) -> Range<usize> {
        let (lo, hi) = (cell_key(first), cell_key(last));
        let a = self.keys.partition_point(|&k| k < lo);
        let b = self.keys.partition_point(|&k| k <= hi);
        self.starts[a]..self.starts[b]
    }

    /// [`CellBins::new`] by counting: one counter per cell of the box from `lo`, `dims`
    /// cells on a side, whose z-major index order is the key order.
    fn by_counting(boxes: &[(IVec3, IVec3)], lo: IVec3, dims: UVec3) -> Self {
        let index = |c: IVec3| {
            let l = (c - lo).as_uvec3();
            ((l.z * dims.y + l.y) * dims.x + l.x) as usize
        };
        let mut counts = vec![0u32; (dims.x * dims.y * dims.z) as usize];
        for &b in boxes {
            for c in cells_of(b) {
                counts[index(c)] += 1;
            }
        }
        let mut bins = Self {
            keys: Vec::new(),
            starts: Vec::new(),
            particles: Vec::new(),
        };
        // Counts become each cell's next free slot.
        let mut total = 0;
        for (i, c) in counts.iter_mut().enumerate() {
            if *c > 0 {
                let l = UVec3::new(
                    i as u32 % dims.x,
                    i as u32 / dims.x % dims.y,
                    i as u32 / (dims.x * dims.y),
                );
                bins.keys.push(cell_key(lo + l.as_ivec3()));
                bins.starts.push(total);
                let n = *c as usize;
                *c = total as u32;
                total += n;
            }
        }
        bins.starts.push(total);
        bins.particles = vec![0; total];
        for (i, &b) in boxes.iter().enumerate() {
            for c in cells_of(b) {
                let slot = &mut counts[index(c)];
                bins.particles[*slot as usize] = i as u32;
                *slot += 1;
            }
        }
        bins
    }

    /// [`CellBins::new`] by sorting (cell key, particle) pairs: for sparse boxes, and the
    /// reference [`CellBins::by_counting`] is tested against.
    fn by_sorting(boxes: &[(IVec3, IVec3)]) -> Self {
        let mut pairs: Vec<(u64, u32)> = boxes
            .par_iter()
            .enumerate()
            .flat_map_iter(|(i, &b)| cells_of(b).map(move |c| (cell_key(c), i as u32)))
            .collect();
        // Pairs are unique, so the unstable sort is deterministic.
        pairs.par_sort_unstable();
        let mut bins = Self {
            keys: Vec::new(),
            starts: Vec::new(),
            particles: Vec::with_capacity(pairs.len()),
        };
        for (key, particle) in pairs {
            if bins.keys.last() != Some(&key) {
                bins.keys.push(key);
                bins.starts.push(bins.particles.len());
            }
            bins.particles.push(particle);
        }
        bins.starts.push(bins.particles.len());
        bins
    }
}

/// The cells of a box `(first, last)`, inclusive, in z, y, x order.
fn cells_of((c0, c1): (IVec3, IVec3)) -> impl Iterator<Item = IVec3> {
    (c0.z..=c1.z).flat_map(move |z| {
        (c0.y..=c1.y).flat_map(move |y| (c0.x..=c1.x).map(move |x| IVec3::new(x, y, z)))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_keys_round_trip_and_sort_z_major() {
        let cells = [IVec3::new(-3, 7, 2), IVec3::new(5, -1, -9), IVec3::ZERO];
        for c in cells {
            assert_eq!(key_cell(cell_key(c)), c);
        }
        assert!(cell_key(IVec3::new(9, 9, 0)) < cell_key(IVec3::new(0, 0, 1)));
        assert!(cell_key(IVec3::new(9, 0, 0)) < cell_key(IVec3::new(0, 1, 0)));
    }

    /// Boxes of one to three cells a side around points of a cloud.
    fn cloud_boxes() -> Vec<(IVec3, IVec3)> {
        (0..500)
            .map(|i| {
                let t = i as f32;
                let p = glam::Vec3::new((t * 0.37).sin(), (t * 0.73).cos(), (t * 0.11).sin());
                let c = (p * 9.0).floor().as_ivec3();
                let span = IVec3::new(i % 3, (i / 3) % 2, (i / 7) % 3);
                (c - 1, c + span - 1)
            })
            .collect()
    }

    /// Counting and sorting bin the same particles into the same cells, in the same order.
    #[test]
    fn binning_by_counting_matches_sorting() {
        let boxes = cloud_boxes();
        let lo = boxes.iter().fold(IVec3::MAX, |lo, r| lo.min(r.0));
        let hi = boxes.iter().fold(IVec3::MIN, |hi, r| hi.max(r.1));
        let counted = CellBins::by_counting(&boxes, lo, (hi - lo + 1).as_uvec3());
        let sorted = CellBins::by_sorting(&boxes);
        assert!(counted.keys.len() > 8, "the cloud spans several cells");
        assert_eq!(counted.keys, sorted.keys);
        assert_eq!(counted.starts, sorted.starts);
        assert_eq!(counted.particles, sorted.particles);
    }

    /// A row's run holds exactly the particles of its cells, cell by cell in x order.
    #[test]
    fn a_row_is_the_run_of_its_cells() {
        let boxes = cloud_boxes();
        let bins = CellBins::new(&boxes);
        let mid = key_cell(bins.keys[bins.keys.len() / 2]);
        let (y, z) = (mid.y, mid.z);
        let (first, last) = (mid - IVec3::X * 3, mid + IVec3::X * 3);
        let mut expected = Vec::new();
        for x in first.x..=last.x {
            let c = IVec3::new(x, y, z);
            expected.extend((0..boxes.len() as u32).filter(|&i| {
                let (a, b) = boxes[i as usize];
                c.cmpge(a).all() && c.cmple(b).all()
            }));
        }
        assert!(!expected.is_empty());
        assert_eq!(&bins.particles[bins.row(first, last)], &expected[..]);
    }
}
