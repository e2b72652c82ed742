//! Per-particle neighbour lists, built once per substep by the density pass and reused by
//! the force pass, plus the naive O(n²) search they are tested against.
//!
//! Lists live in fixed chunks of [`CHUNK`] particles so each rayon task owns one buffer and
//! the result does not depend on the thread count. Buffers keep their capacity between
//! steps, trimmed when they are far larger than needed, so memory stays near
//! 4 bytes × neighbours per particle.

use super::density_simd::SoaPositions;

/// Particles per work chunk. Fixed: chunking must not depend on the thread count.
pub(crate) const CHUNK: usize = 512;

/// Neighbour indices of one chunk of particles (self excluded).
#[derive(Clone, Debug, Default)]
pub(crate) struct ChunkNeighbours {
    /// `offsets[k]..offsets[k + 1]` indexes `indices` for the chunk's k-th particle.
    pub(crate) offsets: Vec<u32>,
    /// Neighbour particle indices (global, sorted order).
    pub(crate) indices: Vec<u32>,
}

impl ChunkNeighbours {
    /// Neighbours of the chunk's k-th particle.
    #[inline]
    pub(crate) fn of(&self, k: usize) -> &[u32] {
        &self.indices[self.offsets[k] as usize..self.offsets[k + 1] as usize]
    }

    /// Starts a rebuild for `len` particles. Capacity aims at 1/32 over what the last
    /// build needed and is trimmed when over 1/20: neighbour counts change slowly, so this
    /// rarely reallocates yet keeps the lists near 4 bytes per neighbour.
    pub(crate) fn begin(&mut self, len: usize) {
        let needed = self.indices.len();
        let target = needed + needed / 32 + 64;
        self.indices.clear();
        if self.indices.capacity() > needed + needed / 20 + 128 {
            self.indices.shrink_to(target);
        } else if self.indices.capacity() < target {
            self.indices.reserve_exact(target);
        }
        self.offsets.clear();
        self.offsets.reserve_exact(len + 1);
        self.offsets.push(0);
    }

    /// Makes room for one more particle's `count` neighbours without the doubling growth
    /// of `push`: grows by a 32nd (at least 256 entries) when short.
    #[inline]
    pub(crate) fn reserve_particle(&mut self, count: usize) {
        let free = self.indices.capacity() - self.indices.len();
        if free < count {
            let grow = (self.indices.len() / 32).max(256).max(count);
            self.indices.reserve_exact(grow);
        }
    }

    /// Closes the current particle's list.
    #[inline]
    pub(crate) fn end_particle(&mut self) {
        self.offsets.push(self.indices.len() as u32);
    }
}

/// Neighbour lists of all particles, chunk by chunk.
#[derive(Clone, Debug, Default)]
pub(crate) struct NeighbourLists {
    /// One entry per chunk of [`CHUNK`] particles.
    pub(crate) chunks: Vec<ChunkNeighbours>,
    /// The positions the last density pass scanned, one array per axis (empty when it
    /// scanned without SIMD).
    pub(crate) soa: SoaPositions,
}

impl NeighbourLists {
    /// Makes room for `n` particles' chunks.
    pub(crate) fn resize_for(&mut self, n: usize) {
        self.chunks.resize_with(n.div_ceil(CHUNK), Default::default);
    }

    /// Neighbours of particle `i`.
    pub(crate) fn of(&self, i: usize) -> &[u32] {
        self.chunks[i / CHUNK].of(i % CHUNK)
    }

    /// Total neighbour entries.
    pub(crate) fn total(&self) -> usize {
        self.chunks.iter().map(|c| c.indices.len()).sum()
    }

    /// Bytes held by all lists.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.chunks
            .iter()
            .map(|c| (c.indices.capacity() + c.offsets.capacity()) * 4)
            .sum::<usize>()
            + self.chunks.capacity() * std::mem::size_of::<ChunkNeighbours>()
            + self.soa.heap_bytes()
    }
}

/// The obviously right reference: every pair tested, O(n²). Neighbour lists (self
/// excluded, ascending) for support radius `h` in metres.
#[cfg(any(test, feature = "test-support"))]
pub fn naive_neighbours(positions: &[glam::Vec3], h: f32) -> Vec<Vec<u32>> {
    let h2 = h * h;
    positions
        .iter()
        .enumerate()
        .map(|(i, &xi)| {
            positions
                .iter()
                .enumerate()
                .filter(|&(j, &xj)| j != i && (xi - xj).length_squared() < h2)
                .map(|(j, _)| j as u32)
                .collect()
        })
        .collect()
}
