//! Per-frame cache of derived outputs: the particle [`Snapshot`] and encoded meshes (and
//! frames) keyed by their parameters. Everything is dropped when the frame moves on, and
//! at most [`MAX_OUTPUTS`] encodings are kept per frame, so the cache cannot grow.

use std::sync::Arc;

use toonwater_engine::sim::{Particles, Simulation};

/// The particle state of one frame, copied out so that meshing and encoding never hold the
/// simulation lock.
#[derive(Debug)]
pub struct Snapshot {
    /// Frame number.
    pub frame: u64,
    /// Simulated time, seconds.
    pub time: f64,
    /// The particles, copied.
    pub particles: Particles,
}

impl Snapshot {
    /// A copy of the simulation's current particles.
    pub fn of(sim: &Simulation) -> Self {
        Self {
            frame: sim.frame(),
            time: sim.time(),
            particles: sim.particles().clone(),
        }
    }
}

/// Most encoded outputs kept for one frame (oldest dropped first).
pub const MAX_OUTPUTS: usize = 8;

/// What has been derived from one frame.
#[derive(Default)]
pub struct FrameCache {
    frame: u64,
    snapshot: Option<Arc<Snapshot>>,
    outputs: Vec<(String, Arc<Vec<u8>>)>,
}

impl FrameCache {
    /// Moves the cache to `frame`, dropping what belongs to an older one. Returns false if
    /// `frame` is older than what the cache holds (a late result: not worth keeping).
    fn advance(&mut self, frame: u64) -> bool {
        if frame < self.frame {
            return false;
        }
        if frame > self.frame {
            self.frame = frame;
            self.snapshot = None;
            self.outputs.clear();
        }
        true
    }

    /// The snapshot of `frame`, if cached.
    pub fn snapshot(&self, frame: u64) -> Option<Arc<Snapshot>> {
        self.snapshot.clone().filter(|s| s.frame == frame)
    }

    /// Keeps a snapshot.
    pub fn put_snapshot(&mut self, snap: Arc<Snapshot>) {
        if self.advance(snap.frame) {
            self.snapshot = Some(snap);
        }
    }

    /// The output of `frame` under `key`, if cached.
    pub fn output(&self, frame: u64, key: &str) -> Option<Arc<Vec<u8>>> {
        if frame != self.frame {
            return None;
        }
        self.outputs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
    }

    /// Keeps an output of `frame` under `key`.
    pub fn put_output(&mut self, frame: u64, key: String, bytes: Arc<Vec<u8>>) {
        if !self.advance(frame) || self.outputs.iter().any(|(k, _)| *k == key) {
            return;
        }
        if self.outputs.len() >= MAX_OUTPUTS {
            self.outputs.remove(0);
        }
        self.outputs.push((key, bytes));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snap(frame: u64) -> Arc<Snapshot> {
        Arc::new(Snapshot {
            frame,
            time: 0.0,
            particles: Default::default(),
        })
    }

    #[test]
    fn a_new_frame_drops_the_old_outputs() {
        let mut c = FrameCache::default();
        c.put_output(0, "a".into(), Arc::new(vec![1]));
        assert!(c.output(0, "a").is_some());
        c.put_snapshot(snap(1));
        assert!(c.output(0, "a").is_none());
        assert!(c.output(1, "a").is_none());
        assert!(c.snapshot(1).is_some());
        // A late result for an older frame is not kept.
        c.put_output(0, "b".into(), Arc::new(vec![2]));
        assert!(c.output(0, "b").is_none());
    }

    #[test]
    fn the_cache_holds_at_most_max_outputs() {
        let mut c = FrameCache::default();
        for i in 0..MAX_OUTPUTS + 3 {
            c.put_output(0, i.to_string(), Arc::new(vec![0; 10]));
        }
        assert_eq!(c.outputs.len(), MAX_OUTPUTS);
        assert!(c.output(0, "0").is_none());
        assert!(c.output(0, &(MAX_OUTPUTS + 2).to_string()).is_some());
    }
}
