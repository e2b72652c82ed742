//! Where a simulation's wall-clock time goes: seconds per part of the substep, summed
//! since the simulation started. Eight clock reads per substep (tens of nanoseconds against
//! milliseconds of work), so it is always on.

use serde::Serialize;
use std::time::Instant;

/// Wall-clock seconds spent in each part of the substeps so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PhaseTimes {
    /// Emitting due particles and the counting sort by cell (with every array's reorder), s.
    pub sort: f64,
    /// The density pass that builds the neighbour lists (and `muller2003`'s density), s.
    pub neighbours: f64,
    /// `dfsph`: cubic-spline density, boundary sums and the factors 1/D_i, s.
    pub factors: f64,
    /// `dfsph`: the divergence-free solve, s.
    pub divergence: f64,
    /// `dfsph`: gravity and viscosity, s.
    pub non_pressure: f64,
    /// `dfsph`: the constant-density solve; `muller2003`: the force pass, s.
    pub pressure: f64,
    /// The drift with collisions, s.
    pub drift: f64,
}

impl PhaseTimes {
    /// The phases as (name, seconds), in substep order.
    pub fn entries(&self) -> [(&'static str, f64); 7] {
        [
            ("emit + sort", self.sort),
            ("neighbour lists", self.neighbours),
            ("density + factors", self.factors),
            ("divergence solve", self.divergence),
            ("gravity + viscosity", self.non_pressure),
            ("pressure (density solve / forces)", self.pressure),
            ("drift + collisions", self.drift),
        ]
    }

    /// Seconds in all phases.
    pub fn total(&self) -> f64 {
        self.entries().iter().map(|e| e.1).sum()
    }
}

/// Seconds since `t`, and restarts `t`: consecutive phases share one clock read.
pub(crate) fn lap(t: &mut Instant) -> f64 {
    let now = Instant::now();
    let s = now.duration_since(*t).as_secs_f64();
    *t = now;
    s
}
