//! Neighbour grids: which particles are near a point, for the simulation, the surface's
//! block binning and spray.
//!
//! Both grids bucket particles by cell, keep the cells in a fixed order and each cell's
//! particles in index order, so a sum over neighbours visits them in one order at any
//! thread count:
//! - `grid`: [`Grid`], dense over the simulation's domain box and counting-sorted every
//!   substep, with the particles themselves reordered by cell. Cells are h along y and z
//!   and h/2 along x; a query walks the 3 × 3 rows of cells around a point and takes only
//!   the x cells within reach. Positions outside the box are clamped into its border cells.
//! - `bins`: [`CellBins`], sparse, for positions with no box around them: particle indices
//!   binned by a 64-bit cell key, only occupied cells stored. The surface bins each
//!   particle into the blocks its kernel reaches; spray bins each into its cell of h and
//!   sums over the runs of the 27 cells around it.
//!
//! They stay two types because each one's order is the bytes of its stage's output: the
//! simulation's state depends on its domain-anchored, x-split cells and in-place sort (and
//! a dense grid needs the bounded box only the simulation has), while the surface takes
//! positions anywhere and needs cells anchored at the origin.

mod bins;
mod grid;

pub(crate) use bins::{CellBins, cell_key, key_cell};
pub(crate) use grid::Grid;
