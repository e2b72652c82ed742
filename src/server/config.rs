//! Server configuration: the listen address, the data directory and every limit a request
//! is checked against. Each is a flag of `toonwater serve` and an environment variable;
//! each default is a named constant that clap and `Default` both read.

use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4};
use std::path::PathBuf;
use std::time::Duration;

use axum::http::StatusCode;
use toonwater_engine::scene::Limits;

use super::access::AccessConfig;
use super::quota::Quotas;
use super::retention::Retention;

/// Default listen address: loopback only, port 8080.
pub const DEFAULT_ADDR: SocketAddr = SocketAddr::V4(SocketAddrV4::new(Ipv4Addr::LOCALHOST, 8080));
/// Default data directory, relative to the working directory.
pub const DEFAULT_DATA_DIR: &str = "toonwater-data";
/// Default [`ServerLimits::max_sessions`].
pub const DEFAULT_MAX_SESSIONS: usize = 32;
/// Default [`ServerLimits::max_particles`], particles.
pub const DEFAULT_MAX_PARTICLES: usize = 200_000;
/// Default [`ServerLimits::max_total_particles`], particles.
pub const DEFAULT_MAX_TOTAL_PARTICLES: usize = 1_000_000;
/// Default [`ServerLimits::max_grid_cells`]: the engine's default, cells.
pub const DEFAULT_MAX_GRID_CELLS: usize = Limits::DEFAULT.max_grid_cells;
/// Default [`ServerLimits::max_image_pixels`]: 2048 × 2048, pixels.
pub const DEFAULT_MAX_IMAGE_PIXELS: u64 = 4_194_304;
/// Default [`ServerLimits::max_frames_per_step`], frames.
pub const DEFAULT_MAX_FRAMES_PER_STEP: u64 = 1_000;
/// Default [`ServerLimits::max_frames_per_job`], frames.
pub const DEFAULT_MAX_FRAMES_PER_JOB: u64 = 2_000;
/// Default [`ServerLimits::max_active_jobs`], jobs.
pub const DEFAULT_MAX_ACTIVE_JOBS: usize = 8;
/// Default [`ServerLimits::max_streams`], streams.
pub const DEFAULT_MAX_STREAMS: usize = 64;
/// Default [`ServerLimits::max_body_bytes`]: 1 MiB, bytes.
pub const DEFAULT_MAX_BODY_BYTES: usize = 1 << 20;
/// Default [`ServerLimits::request_timeout_s`], seconds.
pub const DEFAULT_REQUEST_TIMEOUT_S: u64 = 60;
/// Default [`ServerLimits::compute_slots`]: 0, one per core.
pub const DEFAULT_COMPUTE_SLOTS: usize = 0;
/// Default [`ServerLimits::max_cache_bytes`]: 256 MiB, bytes.
pub const DEFAULT_MAX_CACHE_BYTES: usize = 256 << 20;
/// Default [`ServerLimits::max_output_bytes`]: 64 MiB, bytes.
pub const DEFAULT_MAX_OUTPUT_BYTES: u64 = 64 << 20;
/// Default [`ServerLimits::max_step_work`], particle-substeps.
pub const DEFAULT_MAX_STEP_WORK: u64 = 1_000_000_000;
/// Default [`ServerLimits::shutdown_grace_s`], seconds.
pub const DEFAULT_SHUTDOWN_GRACE_S: u64 = 10;
/// Default [`ServerLimits::header_read_timeout_s`], seconds.
pub const DEFAULT_HEADER_READ_TIMEOUT_S: u64 = 10;
/// Default [`ServerLimits::max_connections`], connections.
pub const DEFAULT_MAX_CONNECTIONS: usize = 512;
/// Default [`ServerLimits::max_compress_bytes`]: 1 MiB, bytes.
pub const DEFAULT_MAX_COMPRESS_BYTES: u64 = 1 << 20;
/// Default [`ServerLimits::session_ttl_s`]: one hour, seconds.
pub const DEFAULT_SESSION_TTL_S: u64 = 3_600;
/// Default [`ServerLimits::max_compute_queue`], requests.
pub const DEFAULT_MAX_COMPUTE_QUEUE: usize = 64;

/// Settings of one server. `Config::default()` is what `toonwater serve` runs with.
#[derive(Clone, Debug, clap::Args)]
pub struct Config {
    /// Address to listen on.
    #[arg(long, env = "TOONWATER_ADDR", default_value_t = DEFAULT_ADDR)]
    pub addr: SocketAddr,
    /// Directory where jobs keep their state and outputs (created if missing).
    #[arg(long, env = "TOONWATER_DATA_DIR", default_value = DEFAULT_DATA_DIR)]
    pub data_dir: PathBuf,
    /// Limits on what requests may ask for.
    #[command(flatten)]
    pub limits: ServerLimits,
    /// Tokens, CORS origins and host names.
    #[command(flatten)]
    pub access: AccessConfig,
    /// What each token holder may hold and ask for.
    #[command(flatten)]
    pub quotas: Quotas,
    /// How long and how much finished jobs are kept.
    #[command(flatten)]
    pub retention: Retention,
    /// The distributed mode's database and store (neither: the embedded mode).
    #[command(flatten)]
    pub farm: crate::farm::FarmConfig,
    /// Frames per simulation segment of a distributed job (each ends with a checkpoint
    /// in the store).
    #[arg(long, env = "TOONWATER_SEGMENT_FRAMES", default_value_t = DEFAULT_SEGMENT_FRAMES,
        value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub segment_frames: u64,
    /// This API node's name in the distributed mode: the sessions it checkpoints are its
    /// own, and it restores them when it starts again (default: the host name).
    #[arg(long, env = "TOONWATER_NODE_NAME")]
    pub node_name: Option<String>,
    /// Attempts per task of a distributed job before the job fails.
    #[arg(long, env = "TOONWATER_MAX_ATTEMPTS", default_value_t = DEFAULT_MAX_ATTEMPTS,
        value_parser = clap::value_parser!(u32).range(1..=100))]
    pub max_attempts: u32,
}

/// Default of `--segment-frames`.
pub const DEFAULT_SEGMENT_FRAMES: u64 = 10;
/// Default of `--max-attempts`.
pub const DEFAULT_MAX_ATTEMPTS: u32 = 3;

/// What requests may ask for. Past a limit the server answers 413, 422 or 429 with an
/// error that names the limit (its flag name with `_` for `-`).
#[derive(Clone, Debug, clap::Args)]
pub struct ServerLimits {
    /// Most live sessions (429 past it).
    #[arg(long, env = "TOONWATER_MAX_SESSIONS", default_value_t = DEFAULT_MAX_SESSIONS)]
    pub max_sessions: usize,
    /// Most particles one session's scene may ever hold (422 past it).
    #[arg(long, env = "TOONWATER_MAX_PARTICLES", default_value_t = DEFAULT_MAX_PARTICLES)]
    pub max_particles: usize,
    /// Most particles over all live sessions together (429 past it).
    #[arg(
        long,
        env = "TOONWATER_MAX_TOTAL_PARTICLES",
        default_value_t = DEFAULT_MAX_TOTAL_PARTICLES
    )]
    pub max_total_particles: usize,
    /// Most neighbour-grid cells of a scene (422 past it); each costs 4 bytes.
    #[arg(long, env = "TOONWATER_MAX_GRID_CELLS", default_value_t = DEFAULT_MAX_GRID_CELLS)]
    pub max_grid_cells: usize,
    /// Most pixels (width × height) of a rendered frame (422 past it).
    #[arg(
        long,
        env = "TOONWATER_MAX_IMAGE_PIXELS",
        default_value_t = DEFAULT_MAX_IMAGE_PIXELS
    )]
    pub max_image_pixels: u64,
    /// Most frames one `step` request may advance (422 past it).
    #[arg(
        long,
        env = "TOONWATER_MAX_FRAMES_PER_STEP",
        default_value_t = DEFAULT_MAX_FRAMES_PER_STEP
    )]
    pub max_frames_per_step: u64,
    /// Most frames one job may simulate (422 past it).
    #[arg(
        long,
        env = "TOONWATER_MAX_FRAMES_PER_JOB",
        default_value_t = DEFAULT_MAX_FRAMES_PER_JOB
    )]
    pub max_frames_per_job: u64,
    /// Most jobs queued or running at once (429 past it).
    #[arg(long, env = "TOONWATER_MAX_ACTIVE_JOBS", default_value_t = DEFAULT_MAX_ACTIVE_JOBS)]
    pub max_active_jobs: usize,
    /// Most WebSocket streams open at once over all sessions (429 past it).
    #[arg(long, env = "TOONWATER_MAX_STREAMS", default_value_t = DEFAULT_MAX_STREAMS)]
    pub max_streams: usize,
    /// Largest request body, bytes (413 past it).
    #[arg(long, env = "TOONWATER_MAX_BODY_BYTES", default_value_t = DEFAULT_MAX_BODY_BYTES)]
    pub max_body_bytes: usize,
    /// Longest a request may take, seconds (408 past it). WebSocket streams are not bound
    /// by it once upgraded.
    #[arg(
        long,
        env = "TOONWATER_REQUEST_TIMEOUT_S",
        default_value_t = DEFAULT_REQUEST_TIMEOUT_S
    )]
    pub request_timeout_s: u64,
    /// Most CPU tasks (steps, meshes, frames) computing at once; 0 means one per core.
    #[arg(long, env = "TOONWATER_COMPUTE_SLOTS", default_value_t = DEFAULT_COMPUTE_SLOTS)]
    pub compute_slots: usize,
    /// Most bytes of encoded meshes and frames cached over all sessions together; the
    /// least recently used go first, a session's older frames as soon as it steps.
    #[arg(long, env = "TOONWATER_MAX_CACHE_BYTES", default_value_t = DEFAULT_MAX_CACHE_BYTES)]
    pub max_cache_bytes: usize,
    /// Largest mesh or frame one request may produce, bytes (422 past it): estimated from
    /// the parameters before computing, checked again on the result.
    #[arg(
        long,
        env = "TOONWATER_MAX_OUTPUT_BYTES",
        default_value_t = DEFAULT_MAX_OUTPUT_BYTES
    )]
    pub max_output_bytes: u64,
    /// Most work one step may need at worst, particle-substeps: the scene's particle
    /// capacity × `solver.max_substeps` × frames (422 past it, naming
    /// `solver.max_substeps` when creating a session, `frames` when stepping).
    #[arg(long, env = "TOONWATER_MAX_STEP_WORK", default_value_t = DEFAULT_MAX_STEP_WORK)]
    pub max_step_work: u64,
    /// On SIGTERM or SIGINT, how long requests in flight and running jobs may take to
    /// finish, seconds; then the process exits whatever is still computing.
    #[arg(
        long,
        env = "TOONWATER_SHUTDOWN_GRACE_S",
        default_value_t = DEFAULT_SHUTDOWN_GRACE_S
    )]
    pub shutdown_grace_s: u64,
    /// Longest a connection may take to send a request's headers, seconds; also how long
    /// an idle keep-alive connection stays open.
    #[arg(
        long,
        env = "TOONWATER_HEADER_READ_TIMEOUT_S",
        default_value_t = DEFAULT_HEADER_READ_TIMEOUT_S
    )]
    pub header_read_timeout_s: u64,
    /// Most TCP connections open at once (WebSocket streams count until upgraded); past
    /// it a connection gets 503 with `Retry-After` and is closed.
    #[arg(long, env = "TOONWATER_MAX_CONNECTIONS", default_value_t = DEFAULT_MAX_CONNECTIONS)]
    pub max_connections: usize,
    /// Largest response gzip-compressed, bytes; larger ones go uncompressed, so
    /// compression never holds an async thread for long.
    #[arg(
        long,
        env = "TOONWATER_MAX_COMPRESS_BYTES",
        default_value_t = DEFAULT_MAX_COMPRESS_BYTES
    )]
    pub max_compress_bytes: u64,
    /// Most requests waiting for a compute slot at once (503 with `Retry-After` past it).
    #[arg(
        long,
        env = "TOONWATER_MAX_COMPUTE_QUEUE",
        default_value_t = DEFAULT_MAX_COMPUTE_QUEUE
    )]
    pub max_compute_queue: usize,
    /// A session no request has named and no stream has watched for this long is
    /// deleted, seconds; 0 keeps sessions until they are deleted.
    #[arg(long, env = "TOONWATER_SESSION_TTL_S", default_value_t = DEFAULT_SESSION_TTL_S)]
    pub session_ttl_s: u64,
}

impl ServerLimits {
    /// The shutdown grace period as a duration.
    pub fn shutdown_grace(&self) -> Duration {
        Duration::from_secs(self.shutdown_grace_s)
    }

    /// The header-read (and keep-alive idle) timeout as a duration.
    pub fn header_read_timeout(&self) -> Duration {
        Duration::from_secs(self.header_read_timeout_s.max(1))
    }

    /// The request timeout as a duration.
    pub fn request_timeout(&self) -> Duration {
        Duration::from_secs(self.request_timeout_s)
    }

    /// The compute slots, with 0 resolved to the number of cores.
    pub fn compute_slots(&self) -> usize {
        if self.compute_slots > 0 {
            self.compute_slots
        } else {
            std::thread::available_parallelism().map_or(2, |n| n.get())
        }
    }

    /// The engine's limits a scene is validated against.
    pub fn scene_limits(&self) -> Limits {
        Limits {
            max_particles: self.max_particles,
            max_grid_cells: self.max_grid_cells,
        }
    }
}

impl Default for ServerLimits {
    fn default() -> Self {
        Self {
            max_sessions: DEFAULT_MAX_SESSIONS,
            max_particles: DEFAULT_MAX_PARTICLES,
            max_total_particles: DEFAULT_MAX_TOTAL_PARTICLES,
            max_grid_cells: DEFAULT_MAX_GRID_CELLS,
            max_image_pixels: DEFAULT_MAX_IMAGE_PIXELS,
            max_frames_per_step: DEFAULT_MAX_FRAMES_PER_STEP,
            max_frames_per_job: DEFAULT_MAX_FRAMES_PER_JOB,
            max_active_jobs: DEFAULT_MAX_ACTIVE_JOBS,
            max_streams: DEFAULT_MAX_STREAMS,
            max_body_bytes: DEFAULT_MAX_BODY_BYTES,
            request_timeout_s: DEFAULT_REQUEST_TIMEOUT_S,
            compute_slots: DEFAULT_COMPUTE_SLOTS,
            max_cache_bytes: DEFAULT_MAX_CACHE_BYTES,
            max_output_bytes: DEFAULT_MAX_OUTPUT_BYTES,
            max_step_work: DEFAULT_MAX_STEP_WORK,
            shutdown_grace_s: DEFAULT_SHUTDOWN_GRACE_S,
            header_read_timeout_s: DEFAULT_HEADER_READ_TIMEOUT_S,
            max_connections: DEFAULT_MAX_CONNECTIONS,
            max_compress_bytes: DEFAULT_MAX_COMPRESS_BYTES,
            max_compute_queue: DEFAULT_MAX_COMPUTE_QUEUE,
            session_ttl_s: DEFAULT_SESSION_TTL_S,
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Self {
            addr: DEFAULT_ADDR,
            data_dir: PathBuf::from(DEFAULT_DATA_DIR),
            limits: ServerLimits::default(),
            access: AccessConfig::default(),
            quotas: Quotas::default(),
            retention: Retention::default(),
            farm: crate::farm::FarmConfig::default(),
            segment_frames: DEFAULT_SEGMENT_FRAMES,
            node_name: None,
            max_attempts: DEFAULT_MAX_ATTEMPTS,
        }
    }
}

/// A limit a request can pass: the configured ones, and the surface stage's own cell
/// budget. Each maps to the status its errors answer with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limit {
    /// [`ServerLimits::max_sessions`].
    MaxSessions,
    /// [`ServerLimits::max_particles`].
    MaxParticles,
    /// [`ServerLimits::max_total_particles`].
    MaxTotalParticles,
    /// [`ServerLimits::max_grid_cells`].
    MaxGridCells,
    /// [`ServerLimits::max_image_pixels`].
    MaxImagePixels,
    /// [`ServerLimits::max_frames_per_step`].
    MaxFramesPerStep,
    /// [`ServerLimits::max_frames_per_job`].
    MaxFramesPerJob,
    /// [`ServerLimits::max_active_jobs`].
    MaxActiveJobs,
    /// [`ServerLimits::max_streams`].
    MaxStreams,
    /// [`ServerLimits::max_body_bytes`].
    MaxBodyBytes,
    /// [`ServerLimits::request_timeout_s`].
    RequestTimeout,
    /// The surface stage's `SurfaceParams::max_cells` (not a flag).
    SurfaceMaxCells,
    /// [`ServerLimits::max_output_bytes`].
    MaxOutputBytes,
    /// [`ServerLimits::max_step_work`].
    MaxStepWork,
    /// [`ServerLimits::max_connections`].
    MaxConnections,
    /// [`ServerLimits::max_compute_queue`].
    MaxComputeQueue,
    /// [`Quotas::owner_max_sessions`].
    OwnerMaxSessions,
    /// [`Quotas::owner_max_particles`].
    OwnerMaxParticles,
    /// [`Quotas::owner_max_active_jobs`].
    OwnerMaxActiveJobs,
    /// [`Quotas::owner_max_stored_bytes`].
    OwnerMaxStoredBytes,
    /// [`Quotas::owner_rate`].
    OwnerRate,
    /// [`Quotas::owner_cpu_rate`].
    OwnerCpuRate,
}

impl Limit {
    /// The limit's name in error bodies: its flag with `_` for `-`.
    pub fn name(self) -> &'static str {
        match self {
            Limit::MaxSessions => "max_sessions",
            Limit::MaxParticles => "max_particles",
            Limit::MaxTotalParticles => "max_total_particles",
            Limit::MaxGridCells => "max_grid_cells",
            Limit::MaxImagePixels => "max_image_pixels",
            Limit::MaxFramesPerStep => "max_frames_per_step",
            Limit::MaxFramesPerJob => "max_frames_per_job",
            Limit::MaxActiveJobs => "max_active_jobs",
            Limit::MaxStreams => "max_streams",
            Limit::MaxBodyBytes => "max_body_bytes",
            Limit::RequestTimeout => "request_timeout_s",
            Limit::SurfaceMaxCells => "surface_max_cells",
            Limit::MaxOutputBytes => "max_output_bytes",
            Limit::MaxStepWork => "max_step_work",
            Limit::MaxConnections => "max_connections",
            Limit::MaxComputeQueue => "max_compute_queue",
            Limit::OwnerMaxSessions => "owner_max_sessions",
            Limit::OwnerMaxParticles => "owner_max_particles",
            Limit::OwnerMaxActiveJobs => "owner_max_active_jobs",
            Limit::OwnerMaxStoredBytes => "owner_max_stored_bytes",
            Limit::OwnerRate => "owner_rate",
            Limit::OwnerCpuRate => "owner_cpu_rate",
        }
    }

    /// The status a request past it gets: 429 for what other requests hold (come back
    /// later), 503 (with `Retry-After`) when the whole server is saturated, 413 for the
    /// body, 408 for time, 422 for what the request itself asked.
    pub fn status(self) -> StatusCode {
        match self {
            Limit::MaxSessions
            | Limit::MaxTotalParticles
            | Limit::MaxActiveJobs
            | Limit::MaxStreams
            | Limit::OwnerMaxSessions
            | Limit::OwnerMaxParticles
            | Limit::OwnerMaxActiveJobs
            | Limit::OwnerMaxStoredBytes
            | Limit::OwnerRate
            | Limit::OwnerCpuRate => StatusCode::TOO_MANY_REQUESTS,
            Limit::MaxBodyBytes => StatusCode::PAYLOAD_TOO_LARGE,
            Limit::RequestTimeout => StatusCode::REQUEST_TIMEOUT,
            Limit::MaxParticles
            | Limit::MaxGridCells
            | Limit::MaxImagePixels
            | Limit::MaxFramesPerStep
            | Limit::MaxFramesPerJob
            | Limit::SurfaceMaxCells
            | Limit::MaxOutputBytes
            | Limit::MaxStepWork => StatusCode::UNPROCESSABLE_ENTITY,
            Limit::MaxConnections | Limit::MaxComputeQueue => StatusCode::SERVICE_UNAVAILABLE,
        }
    }

    /// Every limit, in the order of [`ServerLimits`]' fields, then [`Quotas`]'.
    pub const ALL: [Limit; 22] = [
        Limit::MaxSessions,
        Limit::MaxParticles,
        Limit::MaxTotalParticles,
        Limit::MaxGridCells,
        Limit::MaxImagePixels,
        Limit::MaxFramesPerStep,
        Limit::MaxFramesPerJob,
        Limit::MaxActiveJobs,
        Limit::MaxStreams,
        Limit::MaxBodyBytes,
        Limit::RequestTimeout,
        Limit::MaxOutputBytes,
        Limit::MaxStepWork,
        Limit::MaxConnections,
        Limit::MaxComputeQueue,
        Limit::SurfaceMaxCells,
        Limit::OwnerMaxSessions,
        Limit::OwnerMaxParticles,
        Limit::OwnerMaxActiveJobs,
        Limit::OwnerMaxStoredBytes,
        Limit::OwnerRate,
        Limit::OwnerCpuRate,
    ];
}

/// Asserts that a flag group parsed from no arguments equals its `Default`, so clap's
/// defaults and `impl Default` cannot drift apart. The groups have no `PartialEq`; their
/// Debug form shows every field.
#[cfg(test)]
pub(crate) fn assert_flags_default_to_default<T>()
where
    T: clap::Args + clap::FromArgMatches + Default + std::fmt::Debug,
{
    let matches = T::augment_args(clap::Command::new("serve")).get_matches_from(["serve"]);
    let parsed = T::from_arg_matches(&matches).unwrap();
    assert_eq!(format!("{parsed:?}"), format!("{:?}", T::default()));
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{Args, Command};

    #[test]
    fn the_flags_default_to_what_default_gives() {
        assert_flags_default_to_default::<ServerLimits>();
    }

    /// `1234567` as `1,234,567`, as the spec writes numbers.
    fn grouped(n: u64) -> String {
        let digits = n.to_string();
        let mut out = String::new();
        for (i, c) in digits.chars().enumerate() {
            if i > 0 && (digits.len() - i).is_multiple_of(3) {
                out.push(',');
            }
            out.push(c);
        }
        out
    }

    #[test]
    fn the_api_spec_quotes_these_defaults() {
        let spec = include_str!("../../api/openapi.yaml");
        let spec = spec.split_whitespace().collect::<Vec<_>>().join(" ");
        let g = |n: usize| grouped(n as u64);
        let quoted = format!(
            "defaults: {} sessions, {} particles per session, {} in total, {} M \
             neighbour-grid cells, {} image pixels, {} frames per step, {} frames per job, {} \
             active jobs, {} streams, {} MiB bodies, {} s per request.",
            g(DEFAULT_MAX_SESSIONS),
            g(DEFAULT_MAX_PARTICLES),
            g(DEFAULT_MAX_TOTAL_PARTICLES),
            DEFAULT_MAX_GRID_CELLS / 1_000_000,
            grouped(DEFAULT_MAX_IMAGE_PIXELS),
            grouped(DEFAULT_MAX_FRAMES_PER_STEP),
            grouped(DEFAULT_MAX_FRAMES_PER_JOB),
            g(DEFAULT_MAX_ACTIVE_JOBS),
            g(DEFAULT_MAX_STREAMS),
            DEFAULT_MAX_BODY_BYTES >> 20,
            DEFAULT_REQUEST_TIMEOUT_S,
        );
        assert!(
            spec.contains(&quoted),
            "api/openapi.yaml should say: {quoted}"
        );
    }

    #[test]
    fn every_configured_limit_is_named_after_its_flag() {
        let cmd = Quotas::augment_args(ServerLimits::augment_args(Command::new("serve")));
        let flags: Vec<&str> = cmd.get_arguments().map(|a| a.get_id().as_str()).collect();
        for limit in Limit::ALL {
            if limit != Limit::SurfaceMaxCells {
                assert!(flags.contains(&limit.name()), "{limit:?}: {flags:?}");
            }
        }
    }
}
