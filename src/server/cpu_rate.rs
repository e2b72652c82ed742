//! The per-owner CPU rate limit: a token bucket per owner, counted in compute seconds (the
//! measured time of each task the owner's requests run on the compute pool, each task on
//! one slot). A request is let in while its owner's bucket holds anything; what it then
//! computes is taken out afterwards, so one long step can leave the bucket in debt and the
//! owner waits until the refill (`--owner-cpu-rate` per second) has paid it back: 429
//! `owner_cpu_rate` with `Retry-After`. Beside the request-count bucket ([`super::quota`]),
//! which stops floods of cheap requests; this one stops a few expensive ones from taking
//! every slot. Tasks a request starts are charged even when they end after its answer (a
//! timed-out step), and a session's `run` loop is charged to whoever started it (it waits
//! while that owner is in debt). Not charged: stream frames and jobs (bounded by
//! `max_streams` and `owner_max_active_jobs`).

use std::collections::HashMap;
use std::future::Future;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};

use super::config::Limit;
use super::error::ApiError;
use super::quota::Quotas;
use super::sessions::lock;

/// Compute seconds per owner: what each bucket holds (negative: in debt) and when it was
/// last refilled.
#[derive(Debug)]
pub struct CpuLimiter {
    rate: f64,
    burst: f64,
    buckets: Mutex<HashMap<Arc<str>, (f64, Instant)>>,
}

/// Who pays for the compute tasks of the request being served: the owner and its bucket.
#[derive(Clone, Debug)]
pub struct CpuMeter {
    limiter: Arc<CpuLimiter>,
    owner: Arc<str>,
}

tokio::task_local! {
    /// The meter of the request this task serves, if its owner is rate limited.
    static METER: CpuMeter;
}

impl CpuLimiter {
    /// A limiter with the quotas' CPU rate (compute seconds per second) and burst
    /// (compute seconds).
    pub fn new(quotas: &Quotas) -> Self {
        CpuLimiter {
            rate: quotas.owner_cpu_rate,
            burst: quotas.owner_cpu_burst.max(0.0),
            buckets: Mutex::new(HashMap::new()),
        }
    }

    fn off(&self) -> bool {
        self.rate.is_nan() || self.rate <= 0.0
    }

    /// The bucket of `owner` refilled to `now`; `f` sees and may change its level.
    fn with_bucket<T>(&self, owner: &str, now: Instant, f: impl FnOnce(&mut f64) -> T) -> T {
        let mut buckets = lock(&self.buckets);
        let (level, last) = buckets.entry(Arc::from(owner)).or_insert((self.burst, now));
        *level = (*level + now.saturating_duration_since(*last).as_secs_f64() * self.rate)
            .min(self.burst);
        *last = now;
        f(level)
    }

    /// Lets a request of `owner` in while its bucket holds compute time at `now`; Err
    /// holds the whole seconds until it does again.
    fn admit_at(&self, owner: &str, now: Instant) -> Result<(), u64> {
        if self.off() {
            return Ok(());
        }
        let rate = self.rate;
        self.with_bucket(owner, now, |level| {
            if *level > 0.0 {
                Ok(())
            } else {
                // Until the debt is paid and a millisecond more is in the bucket.
                Err(((0.001 - *level) / rate).ceil().max(1.0) as u64)
            }
        })
    }

    /// Takes `used` compute time out of `owner`'s bucket at `now`.
    fn charge_at(&self, owner: &str, used: Duration, now: Instant) {
        if !self.off() {
            self.with_bucket(owner, now, |level| *level -= used.as_secs_f64());
        }
    }

    /// Lets `owner`'s request in, or answers the 429 to send, with `Retry-After`.
    pub fn admit(&self, owner: &str) -> Result<(), Response> {
        self.admit_at(owner, Instant::now()).map_err(|wait_s| {
            let mut res = ApiError::limit(
                Limit::OwnerCpuRate,
                None,
                self.rate.ceil() as u64,
                format!(
                    "your requests used more than {} compute seconds per second \
                     (owner_cpu_rate) beyond a burst of {} s; retry in {wait_s} s",
                    self.rate, self.burst
                ),
            )
            .into_response();
            res.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(wait_s));
            res
        })
    }
}

impl CpuMeter {
    /// A meter charging `owner`'s bucket in `limiter`.
    pub fn new(limiter: Arc<CpuLimiter>, owner: &str) -> Self {
        CpuMeter {
            limiter,
            owner: Arc::from(owner),
        }
    }

    /// Runs `fut` (a request's handling) with this meter for the compute tasks it starts.
    pub async fn scope<F: Future>(self, fut: F) -> F::Output {
        METER.scope(self, fut).await
    }

    /// The meter of the request the current task serves, if any.
    pub fn current() -> Option<CpuMeter> {
        METER.try_with(CpuMeter::clone).ok()
    }

    /// How long the owner must wait before its bucket holds compute time again, if it
    /// is in debt now.
    pub fn must_wait(&self) -> Option<Duration> {
        self.limiter
            .admit_at(&self.owner, Instant::now())
            .err()
            .map(Duration::from_secs)
    }

    /// Charges `used` compute time to the owner.
    pub fn charge(&self, used: Duration) {
        self.limiter.charge_at(&self.owner, used, Instant::now());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limiter(rate: f64, burst: f64) -> CpuLimiter {
        CpuLimiter::new(&Quotas {
            owner_cpu_rate: rate,
            owner_cpu_burst: burst,
            ..Quotas::default()
        })
    }

    #[test]
    fn a_request_past_the_burst_leaves_a_debt_paid_back_at_the_rate() {
        let l = limiter(0.5, 2.0);
        let t0 = Instant::now();
        assert_eq!(l.admit_at("alice", t0), Ok(()));
        // A 5 s step: 3 s of debt at 0.5 s/s is 6 s (and a bit) to wait.
        l.charge_at("alice", Duration::from_secs(5), t0);
        assert_eq!(l.admit_at("alice", t0), Err(7));
        assert_eq!(
            l.admit_at("bob", t0),
            Ok(()),
            "owners have their own buckets"
        );
        assert!(l.admit_at("alice", t0 + Duration::from_secs(5)).is_err());
        assert_eq!(l.admit_at("alice", t0 + Duration::from_secs(7)), Ok(()));
    }

    #[test]
    fn the_bucket_holds_at_most_the_burst() {
        let l = limiter(1.0, 2.0);
        let t0 = Instant::now();
        assert_eq!(l.admit_at("alice", t0), Ok(()));
        let later = t0 + Duration::from_secs(100);
        l.charge_at("alice", Duration::from_secs(3), later);
        assert_eq!(
            l.admit_at("alice", later),
            Err(2),
            "100 idle seconds saved only 2"
        );
    }

    #[test]
    fn a_zero_rate_turns_the_limit_off() {
        let l = limiter(0.0, 0.0);
        let t0 = Instant::now();
        l.charge_at("alice", Duration::from_secs(1000), t0);
        assert_eq!(l.admit_at("alice", t0), Ok(()));
    }
}
