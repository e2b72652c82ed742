//! The bounded CPU pool: every step, mesh and frame runs here, on `spawn_blocking`, at most
//! `compute_slots` at once, so the async runtime always has threads free to answer status
//! requests while sessions compute.
//!
//! Work has a [`Priority`]. Someone is waiting on *interactive* work (a request, or a
//! session a WebSocket client is watching), nobody on *background* work (the run loops of
//! unwatched sessions, jobs): a free slot goes to the oldest interactive waiter first, and
//! background work only starts while no interactive work is computing (each task's
//! parallel loops take every core, so a background step beside a watched one would halve
//! it). With more running sessions than cores the machine cannot keep every session at real
//! time, and this is what keeps the watched one smooth. So that background work never
//! starves, a background waiter that has waited [`BACKGROUND_AGE`] is served ahead of
//! everything at the next free slot.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::oneshot;
use tokio::time::Instant;

use super::config::Limit;
use super::cpu_rate::CpuMeter;
use super::error::ApiError;

/// How long background work may be passed over before it is served first: long enough
/// that a watched session keeps its frame rate, short enough that every running session
/// moves several times a second.
pub const BACKGROUND_AGE: Duration = Duration::from_millis(250);

/// Who is waiting on a piece of work.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Priority {
    /// A client waits for the result: requests, and steps of watched sessions.
    Interactive,
    /// Nobody waits: unwatched run loops and jobs.
    Background,
}

/// Slots free and waiters queued, under one lock.
#[derive(Debug, Default)]
struct Queue {
    free: usize,
    /// Interactive tasks holding a slot now: background work does not start beside them.
    interactive_running: usize,
    interactive: VecDeque<oneshot::Sender<Permit>>,
    background: VecDeque<(Instant, oneshot::Sender<Permit>)>,
    /// Most interactive waiters; past it a request is refused with 503 at once rather
    /// than queued past its timeout. Background waiters are bounded by their sources
    /// (one per running session, one per active job).
    max_waiting: usize,
}

impl Queue {
    /// The next waiter a free slot goes to, if any may have it now.
    fn next(&mut self) -> Option<(Priority, oneshot::Sender<Permit>)> {
        let aged = self
            .background
            .front()
            .is_some_and(|(since, _)| since.elapsed() >= BACKGROUND_AGE);
        if aged {
            return self
                .background
                .pop_front()
                .map(|(_, tx)| (Priority::Background, tx));
        }
        if let Some(tx) = self.interactive.pop_front() {
            return Some((Priority::Interactive, tx));
        }
        if self.interactive_running == 0 {
            return self
                .background
                .pop_front()
                .map(|(_, tx)| (Priority::Background, tx));
        }
        None
    }
}

#[derive(Debug)]
struct Gate {
    queue: Mutex<Queue>,
}

/// One slot, handed back when dropped.
#[derive(Debug)]
struct Permit {
    gate: Arc<Gate>,
    priority: Priority,
    armed: bool,
}

impl Drop for Permit {
    fn drop(&mut self) {
        if self.armed {
            self.gate.release(self.priority);
        }
    }
}

impl Gate {
    fn lock(&self) -> std::sync::MutexGuard<'_, Queue> {
        self.queue.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Takes a slot back and hands free slots to the waiters that may have them.
    fn release(self: &Arc<Self>, priority: Priority) {
        let mut q = self.lock();
        q.free += 1;
        if priority == Priority::Interactive {
            q.interactive_running -= 1;
        }
        self.dispatch(&mut q);
    }

    fn dispatch(self: &Arc<Self>, q: &mut Queue) {
        while q.free > 0 {
            let Some((priority, tx)) = q.next() else {
                return;
            };
            q.free -= 1;
            if priority == Priority::Interactive {
                q.interactive_running += 1;
            }
            let permit = Permit {
                gate: self.clone(),
                priority,
                armed: true,
            };
            if let Err(mut p) = tx.send(permit) {
                // The waiter gave up; its permit must not release (we hold the lock).
                p.armed = false;
                q.free += 1;
                if priority == Priority::Interactive {
                    q.interactive_running -= 1;
                }
            }
        }
    }

    async fn acquire(self: &Arc<Self>, priority: Priority) -> Result<Permit, ApiError> {
        let rx = {
            let mut q = self.lock();
            if priority == Priority::Interactive && q.interactive.len() >= q.max_waiting {
                return Err(ApiError::limit(
                    Limit::MaxComputeQueue,
                    Some(q.interactive.len() as u64 + 1),
                    q.max_waiting as u64,
                    format!(
                        "{} requests are waiting for the compute pool, the limit; try again",
                        q.interactive.len()
                    ),
                ));
            }
            let (tx, rx) = oneshot::channel();
            match priority {
                Priority::Interactive => q.interactive.push_back(tx),
                Priority::Background => q.background.push_back((Instant::now(), tx)),
            }
            // Queue first, then dispatch: one rule decides, whether a slot is free or not.
            self.dispatch(&mut q);
            rx
        };
        // If this future is dropped after a permit was sent, the permit is dropped with the
        // channel and released then, so no slot is lost.
        rx.await
            .map_err(|_| ApiError::Internal("the compute pool is closed".into()))
    }
}

/// A counting, prioritised gate in front of `spawn_blocking`.
#[derive(Clone, Debug)]
pub struct Compute {
    gate: Arc<Gate>,
}

impl Compute {
    /// A pool that runs at most `slots` tasks at once, with no bound on waiters.
    pub fn new(slots: usize) -> Self {
        Self::bounded(slots, usize::MAX)
    }

    /// A pool that runs at most `slots` tasks at once and refuses interactive work (503,
    /// `max_compute_queue`) while `max_waiting` interactive tasks already wait.
    pub fn bounded(slots: usize, max_waiting: usize) -> Self {
        Self {
            gate: Arc::new(Gate {
                queue: Mutex::new(Queue {
                    free: slots.max(1),
                    max_waiting,
                    ..Queue::default()
                }),
            }),
        }
    }

    /// Runs interactive work `f` on a blocking thread once a slot is free.
    pub async fn run<T, F>(&self, f: F) -> Result<T, ApiError>
    where
        F: FnOnce() -> Result<T, ApiError> + Send + 'static,
        T: Send + 'static,
    {
        self.run_as(Priority::Interactive, f).await
    }

    /// Runs `f` on a blocking thread once a slot is free for `priority`, charging its time
    /// to the owner of the request being served ([`CpuMeter`]), if any. Waiters of one
    /// priority are served in arrival order, so no session starves another.
    pub async fn run_as<T, F>(&self, priority: Priority, f: F) -> Result<T, ApiError>
    where
        F: FnOnce() -> Result<T, ApiError> + Send + 'static,
        T: Send + 'static,
    {
        let permit = self.gate.acquire(priority).await?;
        // Read here, on the request's task: the blocking thread has no task-local.
        let meter = CpuMeter::current();
        tokio::task::spawn_blocking(move || {
            let _permit = permit;
            let began = std::time::Instant::now();
            let out = f();
            if let Some(meter) = meter {
                meter.charge(began.elapsed());
            }
            out
        })
        .await
        .map_err(|e| ApiError::Internal(format!("a compute task failed: {e}")))?
    }

    /// Slots free now (for tests and metrics).
    pub fn free_slots(&self) -> usize {
        self.gate.lock().free
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Interactive work holding one slot until the returned sender fires (or is dropped).
    async fn hold_a_slot(
        compute: &Compute,
    ) -> (
        std::sync::mpsc::Sender<()>,
        tokio::task::JoinHandle<Result<Option<()>, ApiError>>,
    ) {
        let free = compute.free_slots();
        let (release, hold) = std::sync::mpsc::channel::<()>();
        let c = compute.clone();
        let blocker = tokio::spawn(async move { c.run(move || Ok(hold.recv().ok())).await });
        while compute.free_slots() >= free {
            tokio::task::yield_now().await;
        }
        (release, blocker)
    }

    /// Holds the only slot until `release` fires; returns the order tasks started in.
    async fn order_of(first: Priority, second: Priority, wait: Duration) -> Vec<&'static str> {
        let compute = Compute::new(1);
        let order = Arc::new(Mutex::new(Vec::new()));
        let (release, blocker) = hold_a_slot(&compute).await;
        let spawn = |p: Priority, name: &'static str| {
            let (c, o) = (compute.clone(), order.clone());
            tokio::spawn(async move {
                c.run_as(p, move || {
                    o.lock().unwrap().push(name);
                    Ok(())
                })
                .await
            })
        };
        let a = spawn(first, "first");
        tokio::time::sleep(Duration::from_millis(5)).await;
        let b = spawn(second, "second");
        tokio::time::sleep(wait).await;
        release.send(()).unwrap();
        blocker.await.unwrap().unwrap();
        a.await.unwrap().unwrap();
        b.await.unwrap().unwrap();
        assert_eq!(compute.free_slots(), 1, "every slot came back");
        order.lock().unwrap().clone()
    }

    #[tokio::test]
    async fn interactive_work_is_served_before_background_work_queued_earlier() {
        let o = order_of(Priority::Background, Priority::Interactive, Duration::ZERO).await;
        assert_eq!(o, ["second", "first"]);
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn background_work_waits_while_interactive_work_computes() {
        let compute = Compute::new(2);
        let (release, blocker) = hold_a_slot(&compute).await;
        let started = Arc::new(AtomicUsize::new(0));
        let background = {
            let (c, s) = (compute.clone(), started.clone());
            tokio::spawn(async move {
                c.run_as(Priority::Background, move || {
                    s.fetch_add(1, Ordering::SeqCst);
                    Ok(())
                })
                .await
            })
        };
        // A slot is free, but interactive work is computing: the background task waits...
        tokio::time::sleep(BACKGROUND_AGE / 4).await;
        assert_eq!(started.load(Ordering::SeqCst), 0);
        assert_eq!(compute.free_slots(), 1);
        // ...and starts as soon as it is done.
        release.send(()).unwrap();
        blocker.await.unwrap().unwrap();
        background.await.unwrap().unwrap();
        assert_eq!(started.load(Ordering::SeqCst), 1);
        assert_eq!(compute.free_slots(), 2);
    }

    #[tokio::test]
    async fn one_priority_is_served_in_arrival_order() {
        for p in [Priority::Interactive, Priority::Background] {
            assert_eq!(order_of(p, p, Duration::ZERO).await, ["first", "second"]);
        }
    }

    #[tokio::test]
    async fn background_work_that_waited_long_enough_goes_first() {
        let o = order_of(
            Priority::Background,
            Priority::Interactive,
            BACKGROUND_AGE + Duration::from_millis(20),
        )
        .await;
        assert_eq!(o, ["first", "second"]);
    }

    #[tokio::test]
    async fn no_backpressure_a_full_queue_refuses_interactive_work_with_503() {
        let compute = Compute::bounded(1, 2);
        let (release, blocker) = hold_a_slot(&compute).await;
        let waiters: Vec<_> = (0..2)
            .map(|_| {
                let c = compute.clone();
                tokio::spawn(async move { c.run(|| Ok(())).await })
            })
            .collect();
        while compute.gate.lock().interactive.len() < 2 {
            tokio::task::yield_now().await;
        }
        let refused = compute.run(|| Ok(())).await.unwrap_err();
        assert_eq!(
            refused.status_code().0,
            axum::http::StatusCode::SERVICE_UNAVAILABLE
        );
        // Background work still queues: its sources are bounded elsewhere.
        let background = {
            let c = compute.clone();
            tokio::spawn(async move { c.run_as(Priority::Background, || Ok(())).await })
        };
        release.send(()).unwrap();
        blocker.await.unwrap().unwrap();
        for w in waiters {
            w.await.unwrap().unwrap();
        }
        background.await.unwrap().unwrap();
        assert_eq!(compute.free_slots(), 1);
    }

    #[tokio::test]
    async fn waiters_that_give_up_lose_no_slot_and_block_no_one() {
        let compute = Compute::new(1);
        let (release, blocker) = hold_a_slot(&compute).await;
        // One interactive and one background waiter queue up, then give up.
        let ran = Arc::new(AtomicUsize::new(0));
        let mut quitters = Vec::new();
        for p in [Priority::Interactive, Priority::Background] {
            let (c, r) = (compute.clone(), ran.clone());
            quitters.push(tokio::spawn(async move {
                c.run_as(p, move || {
                    r.fetch_add(1, Ordering::Relaxed);
                    Ok(())
                })
                .await
            }));
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
        for q in &quitters {
            q.abort();
        }
        for q in quitters {
            assert!(q.await.unwrap_err().is_cancelled());
        }
        release.send(()).unwrap();
        blocker.await.unwrap().unwrap();
        assert_eq!(compute.free_slots(), 1, "the slot came back");
        assert_eq!(ran.load(Ordering::Relaxed), 0);
        // The dead interactive waiter must not hold background work back.
        compute
            .run_as(Priority::Background, || Ok(()))
            .await
            .unwrap();
        assert_eq!(compute.free_slots(), 1);
    }

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn many_tasks_some_aborted_all_slots_come_back() {
        let compute = Compute::new(2);
        let mut tasks = Vec::new();
        for i in 0..60 {
            let c = compute.clone();
            let p = if i % 2 == 0 {
                Priority::Interactive
            } else {
                Priority::Background
            };
            let task = tokio::spawn(async move {
                c.run_as(p, move || {
                    std::thread::sleep(Duration::from_micros(300));
                    Ok(())
                })
                .await
            });
            if i % 3 == 0 {
                tokio::task::yield_now().await;
                task.abort();
            }
            tasks.push(task);
        }
        for t in tasks {
            let _ = t.await;
        }
        // Aborted tasks that were already computing finish on their blocking thread.
        let deadline = Instant::now() + Duration::from_secs(10);
        while compute.free_slots() < 2 && Instant::now() < deadline {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        assert_eq!(compute.free_slots(), 2);
    }
}
