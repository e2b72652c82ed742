//! What is derived from frames, kept so that repeated requests do not recompute it:
//! - per session, the particle [`Snapshot`] of its current frame ([`FrameCache`]);
//! - server-wide, encoded meshes and frames in one [`OutputCache`]: an LRU counted in
//!   bytes under `max_cache_bytes`, whose entries of a session's older frames go as soon
//!   as that session steps. Whatever the number of sessions, cached outputs never hold
//!   more than the budget.

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};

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

/// The snapshot of a session's current frame.
#[derive(Default)]
pub struct FrameCache {
    snapshot: Option<Arc<Snapshot>>,
}

impl FrameCache {
    /// The snapshot of `frame`, if cached.
    pub fn snapshot(&self, frame: u64) -> Option<Arc<Snapshot>> {
        self.snapshot.clone().filter(|s| s.frame == frame)
    }

    /// Keeps a snapshot, unless it is older than the one held (a late result).
    pub fn put_snapshot(&mut self, snap: Arc<Snapshot>) {
        if self.snapshot.as_ref().is_none_or(|s| s.frame <= snap.frame) {
            self.snapshot = Some(snap);
        }
    }
}

/// (session id, output key): an output's identity across frames.
type Key = (String, String);

struct Entry {
    frame: u64,
    bytes: Arc<Vec<u8>>,
    /// Position in [`Lru::order`].
    tick: u64,
}

#[derive(Default)]
struct Lru {
    entries: HashMap<Key, Entry>,
    /// Least recently used first.
    order: BTreeMap<u64, Key>,
    next_tick: u64,
    /// Bytes of every entry's output.
    total: usize,
}

impl Lru {
    fn remove(&mut self, key: &Key) {
        if let Some(e) = self.entries.remove(key) {
            self.order.remove(&e.tick);
            self.total -= e.bytes.len();
        }
    }

    fn touch(&mut self, key: &Key) {
        let tick = self.next_tick;
        self.next_tick += 1;
        if let Some(e) = self.entries.get_mut(key) {
            self.order.remove(&e.tick);
            e.tick = tick;
            self.order.insert(tick, key.clone());
        }
    }
}

/// The server-wide cache of encoded outputs, at most `budget` bytes of them.
pub struct OutputCache {
    budget: usize,
    lru: Mutex<Lru>,
}

impl OutputCache {
    /// An empty cache that holds at most `budget` bytes of outputs.
    pub fn new(budget: usize) -> Self {
        Self {
            budget,
            lru: Mutex::new(Lru::default()),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Lru> {
        self.lru.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The output of `session`'s `frame` under `key`, if cached.
    pub fn get(&self, session: &str, frame: u64, key: &str) -> Option<Arc<Vec<u8>>> {
        let mut lru = self.lock();
        let k = (session.to_string(), key.to_string());
        let hit = lru
            .entries
            .get(&k)
            .filter(|e| e.frame == frame)
            .map(|e| e.bytes.clone())?;
        lru.touch(&k);
        Some(hit)
    }

    /// Keeps an output of `session`'s `frame` under `key`, evicting the least recently used
    /// ones past the budget. An output larger than the whole budget is not kept; one of a
    /// frame older than what is cached under its key is a late result and is not kept.
    pub fn put(&self, session: &str, frame: u64, key: &str, bytes: Arc<Vec<u8>>) {
        if bytes.len() > self.budget {
            return;
        }
        let mut lru = self.lock();
        let k = (session.to_string(), key.to_string());
        if lru.entries.get(&k).is_some_and(|e| e.frame >= frame) {
            return;
        }
        lru.remove(&k);
        while lru.total + bytes.len() > self.budget {
            let Some((_, oldest)) = lru.order.pop_first() else {
                break;
            };
            if let Some(e) = lru.entries.remove(&oldest) {
                lru.total -= e.bytes.len();
            }
        }
        lru.total += bytes.len();
        let tick = lru.next_tick;
        lru.next_tick += 1;
        lru.order.insert(tick, k.clone());
        lru.entries.insert(k, Entry { frame, bytes, tick });
    }

    /// Drops `session`'s outputs of frames before `frame`: it has stepped on, and nobody
    /// can ask for them any more.
    pub fn advance(&self, session: &str, frame: u64) {
        let mut lru = self.lock();
        let stale: Vec<Key> = lru
            .entries
            .iter()
            .filter(|((s, _), e)| s == session && e.frame < frame)
            .map(|(k, _)| k.clone())
            .collect();
        for k in &stale {
            lru.remove(k);
        }
    }

    /// Drops every output of `session` (it was deleted).
    pub fn forget(&self, session: &str) {
        self.advance(session, u64::MAX);
    }

    /// Bytes of outputs held now.
    pub fn bytes(&self) -> usize {
        self.lock().total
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
    fn a_late_snapshot_does_not_replace_a_newer_one() {
        let mut c = FrameCache::default();
        c.put_snapshot(snap(2));
        c.put_snapshot(snap(1));
        assert!(c.snapshot(2).is_some());
        assert!(c.snapshot(1).is_none());
    }

    #[test]
    fn the_output_cache_never_holds_more_than_its_budget() {
        let c = OutputCache::new(100);
        for i in 0..20 {
            c.put(&format!("s{i}"), 0, "glb", Arc::new(vec![0; 30]));
            assert!(c.bytes() <= 100, "{} bytes", c.bytes());
        }
        // The three most recent fit; the oldest went first.
        assert!(c.get("s19", 0, "glb").is_some());
        assert!(c.get("s17", 0, "glb").is_some());
        assert!(c.get("s0", 0, "glb").is_none());
        // Larger than the whole budget: not kept, and nothing evicted for it.
        c.put("big", 0, "glb", Arc::new(vec![0; 101]));
        assert!(c.get("big", 0, "glb").is_none());
        assert_eq!(c.bytes(), 90);
    }

    #[test]
    fn a_hit_is_used_recently_and_survives_eviction() {
        let c = OutputCache::new(60);
        c.put("a", 0, "k", Arc::new(vec![0; 30]));
        c.put("b", 0, "k", Arc::new(vec![0; 30]));
        assert!(c.get("a", 0, "k").is_some());
        c.put("c", 0, "k", Arc::new(vec![0; 30]));
        assert!(c.get("a", 0, "k").is_some());
        assert!(c.get("b", 0, "k").is_none());
    }

    #[test]
    fn stepping_drops_a_sessions_older_outputs_and_late_results_are_not_kept() {
        let c = OutputCache::new(1000);
        c.put("s1", 3, "glb", Arc::new(vec![0; 10]));
        c.put("s1", 3, "png", Arc::new(vec![0; 10]));
        c.put("s2", 3, "glb", Arc::new(vec![0; 10]));
        c.advance("s1", 4);
        assert_eq!(c.bytes(), 10);
        assert!(c.get("s2", 3, "glb").is_some());
        c.put("s2", 5, "glb", Arc::new(vec![0; 10]));
        c.put("s2", 4, "glb", Arc::new(vec![0; 10]));
        assert!(c.get("s2", 5, "glb").is_some());
        assert!(c.get("s2", 4, "glb").is_none());
        c.forget("s2");
        assert_eq!(c.bytes(), 0);
    }
}
