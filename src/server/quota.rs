//! Per-owner quotas: what one token holder may hold at once (sessions, particles, active
//! jobs, stored job bytes) and how fast it may ask the server to compute (a token bucket
//! per owner). They bind every token holder, admins included; the tokenless loopback
//! operator is bound only by the server-wide limits. Past a quota the answer is 429
//! `limit_exceeded` naming the quota's flag; past the rate, 429 with `Retry-After`. The
//! rate in compute seconds is [`super::cpu_rate`]'s.

use std::collections::HashMap;
use std::sync::Mutex;
use std::time::Instant;

use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};

use super::config::Limit;
use super::error::ApiError;
use super::sessions::lock;

/// Default [`Quotas::owner_max_sessions`], sessions.
pub const DEFAULT_OWNER_MAX_SESSIONS: usize = 8;
/// Default [`Quotas::owner_max_particles`], particles.
pub const DEFAULT_OWNER_MAX_PARTICLES: usize = 400_000;
/// Default [`Quotas::owner_max_active_jobs`], jobs.
pub const DEFAULT_OWNER_MAX_ACTIVE_JOBS: usize = 2;
/// Default [`Quotas::owner_max_stored_bytes`]: 2 GiB, bytes.
pub const DEFAULT_OWNER_MAX_STORED_BYTES: u64 = 2 << 30;
/// Default [`Quotas::owner_rate`], compute requests per second.
pub const DEFAULT_OWNER_RATE: f64 = 20.0;
/// Default [`Quotas::owner_burst`], compute requests.
pub const DEFAULT_OWNER_BURST: f64 = 60.0;
/// Default [`Quotas::owner_cpu_rate`], compute seconds per second (one slot on average).
pub const DEFAULT_OWNER_CPU_RATE: f64 = 1.0;
/// Default [`Quotas::owner_cpu_burst`], compute seconds.
pub const DEFAULT_OWNER_CPU_BURST: f64 = 120.0;

/// What each token holder may hold and ask for.
#[derive(Clone, Debug, clap::Args)]
pub struct Quotas {
    /// Most live sessions of one owner (429 past it).
    #[arg(long, env = "TOONWATER_OWNER_MAX_SESSIONS", default_value_t = DEFAULT_OWNER_MAX_SESSIONS)]
    pub owner_max_sessions: usize,
    /// Most particles over one owner's live sessions (429 past it).
    #[arg(long, env = "TOONWATER_OWNER_MAX_PARTICLES", default_value_t = DEFAULT_OWNER_MAX_PARTICLES)]
    pub owner_max_particles: usize,
    /// Most queued or running jobs of one owner (429 past it).
    #[arg(
        long,
        env = "TOONWATER_OWNER_MAX_ACTIVE_JOBS",
        default_value_t = DEFAULT_OWNER_MAX_ACTIVE_JOBS
    )]
    pub owner_max_active_jobs: usize,
    /// Most bytes of job files one owner may keep, bytes (429 past it; delete jobs).
    #[arg(
        long,
        env = "TOONWATER_OWNER_MAX_STORED_BYTES",
        default_value_t = DEFAULT_OWNER_MAX_STORED_BYTES
    )]
    pub owner_max_stored_bytes: u64,
    /// Compute requests (POSTs, particles, meshes, frames, streams) one owner may make per
    /// second on average; 0 turns the rate limit off.
    #[arg(long, env = "TOONWATER_OWNER_RATE", default_value_t = DEFAULT_OWNER_RATE)]
    pub owner_rate: f64,
    /// Compute requests one owner may make at once after being idle (the bucket's size).
    #[arg(long, env = "TOONWATER_OWNER_BURST", default_value_t = DEFAULT_OWNER_BURST)]
    pub owner_burst: f64,
    /// Compute seconds (time on the compute pool, per slot) one owner's requests may use
    /// per second on average; past it 429 with `Retry-After`. 0 turns it off.
    #[arg(long, env = "TOONWATER_OWNER_CPU_RATE", default_value_t = DEFAULT_OWNER_CPU_RATE)]
    pub owner_cpu_rate: f64,
    /// Compute seconds one owner may use at once after being idle (the bucket's size).
    #[arg(long, env = "TOONWATER_OWNER_CPU_BURST", default_value_t = DEFAULT_OWNER_CPU_BURST)]
    pub owner_cpu_burst: f64,
}

impl Default for Quotas {
    fn default() -> Self {
        Quotas {
            owner_max_sessions: DEFAULT_OWNER_MAX_SESSIONS,
            owner_max_particles: DEFAULT_OWNER_MAX_PARTICLES,
            owner_max_active_jobs: DEFAULT_OWNER_MAX_ACTIVE_JOBS,
            owner_max_stored_bytes: DEFAULT_OWNER_MAX_STORED_BYTES,
            owner_rate: DEFAULT_OWNER_RATE,
            owner_burst: DEFAULT_OWNER_BURST,
            owner_cpu_rate: DEFAULT_OWNER_CPU_RATE,
            owner_cpu_burst: DEFAULT_OWNER_CPU_BURST,
        }
    }
}

/// A 429 for a per-owner quota: `held` of it are in use, `asked` more were asked.
pub fn exceeded(limit: Limit, held: u64, asked: u64, max: u64, what: &str) -> ApiError {
    ApiError::limit(
        limit,
        Some(held + asked),
        max,
        format!(
            "your {what} would be {} with this request, past your quota of {max} ({})",
            held + asked,
            limit.name()
        ),
    )
}

/// One token bucket per owner: it holds up to `burst` requests and refills at `rate` per
/// second. Owners come from the token file, so the map has at most one entry per owner
/// named there.
pub struct RateLimiter {
    rate: f64,
    burst: f64,
    buckets: Mutex<HashMap<String, (f64, Instant)>>,
}

impl RateLimiter {
    /// A limiter with the quotas' rate and burst.
    pub fn new(quotas: &Quotas) -> Self {
        RateLimiter {
            rate: quotas.owner_rate,
            burst: quotas.owner_burst.max(1.0),
            buckets: Mutex::new(HashMap::new()),
        }
    }

    /// Takes one request from `owner`'s bucket, or answers the 429 to send, with
    /// `Retry-After` in whole seconds until the bucket holds one again.
    pub fn take(&self, owner: &str) -> Result<(), Response> {
        self.take_at(owner, Instant::now()).map_err(|wait_s| {
            let mut res = ApiError::limit(
                Limit::OwnerRate,
                None,
                self.rate.ceil() as u64,
                format!(
                    "more than {} compute requests per second (owner_rate); retry in {wait_s} s",
                    self.rate
                ),
            )
            .into_response();
            res.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(wait_s));
            res
        })
    }

    /// [`Self::take`] at time `now`; Err holds the seconds to wait.
    fn take_at(&self, owner: &str, now: Instant) -> Result<(), u64> {
        // 0 (or NaN, or negative) turns the limit off.
        if self.rate.is_nan() || self.rate <= 0.0 {
            return Ok(());
        }
        let mut buckets = lock(&self.buckets);
        let (tokens, last) = buckets.entry(owner.to_owned()).or_insert((self.burst, now));
        *tokens = (*tokens + now.duration_since(*last).as_secs_f64() * self.rate).min(self.burst);
        *last = now;
        if *tokens >= 1.0 {
            *tokens -= 1.0;
            Ok(())
        } else {
            Err(((1.0 - *tokens) / self.rate).ceil().max(1.0) as u64)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_bucket_allows_its_burst_then_refills_at_the_rate() {
        let limiter = RateLimiter::new(&Quotas {
            owner_rate: 2.0,
            owner_burst: 3.0,
            ..Quotas::default()
        });
        let t0 = Instant::now();
        for _ in 0..3 {
            assert_eq!(limiter.take_at("alice", t0), Ok(()));
        }
        assert_eq!(limiter.take_at("alice", t0), Err(1));
        // Owners have their own buckets.
        assert_eq!(limiter.take_at("bob", t0), Ok(()));
        // Half a second at 2/s refills one.
        assert_eq!(
            limiter.take_at("alice", t0 + Duration::from_millis(500)),
            Ok(())
        );
        assert_eq!(
            limiter.take_at("alice", t0 + Duration::from_millis(500)),
            Err(1)
        );
    }

    #[test]
    fn the_quota_flags_default_to_what_default_gives() {
        crate::server::config::assert_flags_default_to_default::<Quotas>();
    }

    #[test]
    fn a_zero_rate_turns_the_limit_off() {
        let limiter = RateLimiter::new(&Quotas {
            owner_rate: 0.0,
            ..Quotas::default()
        });
        let t0 = Instant::now();
        assert!((0..1000).all(|_| limiter.take_at("alice", t0).is_ok()));
    }
}
