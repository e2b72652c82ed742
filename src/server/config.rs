//! Server configuration: the listen address, the data directory and every limit a request
//! is checked against. Each is a flag of `toonwater serve` and an environment variable.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// Settings of one server. `Config::default()` is what `toonwater serve` runs with.
#[derive(Clone, Debug, clap::Args)]
pub struct Config {
    /// Address to listen on.
    #[arg(long, env = "TOONWATER_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// Directory where jobs keep their state and outputs (created if missing).
    #[arg(long, env = "TOONWATER_DATA_DIR", default_value = "toonwater-data")]
    pub data_dir: PathBuf,
    /// Limits on what requests may ask for.
    #[command(flatten)]
    pub limits: ServerLimits,
}

/// What requests may ask for. Past a limit the server answers 413, 422 or 429 with an
/// error that names the limit (its flag name with `_` for `-`).
#[derive(Clone, Debug, clap::Args)]
pub struct ServerLimits {
    /// Most live sessions (429 past it).
    #[arg(long, env = "TOONWATER_MAX_SESSIONS", default_value_t = 32)]
    pub max_sessions: usize,
    /// Most particles one session's scene may ever hold (422 past it).
    #[arg(long, env = "TOONWATER_MAX_PARTICLES", default_value_t = 200_000)]
    pub max_particles: usize,
    /// Most particles over all live sessions together (429 past it).
    #[arg(
        long,
        env = "TOONWATER_MAX_TOTAL_PARTICLES",
        default_value_t = 1_000_000
    )]
    pub max_total_particles: usize,
    /// Most neighbour-grid cells of a scene (422 past it); each costs 4 bytes.
    #[arg(long, env = "TOONWATER_MAX_GRID_CELLS", default_value_t = 16_000_000)]
    pub max_grid_cells: usize,
    /// Most pixels (width × height) of a rendered frame (422 past it).
    #[arg(long, env = "TOONWATER_MAX_IMAGE_PIXELS", default_value_t = 4_194_304)]
    pub max_image_pixels: u64,
    /// Most frames one `step` request may advance (422 past it).
    #[arg(long, env = "TOONWATER_MAX_FRAMES_PER_STEP", default_value_t = 1_000)]
    pub max_frames_per_step: u64,
    /// Most frames one job may simulate (422 past it).
    #[arg(long, env = "TOONWATER_MAX_FRAMES_PER_JOB", default_value_t = 2_000)]
    pub max_frames_per_job: u64,
    /// Most jobs queued or running at once (429 past it).
    #[arg(long, env = "TOONWATER_MAX_ACTIVE_JOBS", default_value_t = 8)]
    pub max_active_jobs: usize,
    /// Most WebSocket streams open at once over all sessions (429 past it).
    #[arg(long, env = "TOONWATER_MAX_STREAMS", default_value_t = 64)]
    pub max_streams: usize,
    /// Largest request body, bytes (413 past it).
    #[arg(long, env = "TOONWATER_MAX_BODY_BYTES", default_value_t = 1 << 20)]
    pub max_body_bytes: usize,
    /// Longest a request may take, seconds (408 past it). WebSocket streams are not bound
    /// by it once upgraded.
    #[arg(long, env = "TOONWATER_REQUEST_TIMEOUT_S", default_value_t = 60)]
    pub request_timeout_s: u64,
    /// Most CPU tasks (steps, meshes, frames) computing at once; 0 means one per core.
    #[arg(long, env = "TOONWATER_COMPUTE_SLOTS", default_value_t = 0)]
    pub compute_slots: usize,
}

impl ServerLimits {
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
}

impl Default for ServerLimits {
    fn default() -> Self {
        Self {
            max_sessions: 32,
            max_particles: 200_000,
            max_total_particles: 1_000_000,
            max_grid_cells: 16_000_000,
            max_image_pixels: 4_194_304,
            max_frames_per_step: 1_000,
            max_frames_per_job: 2_000,
            max_active_jobs: 8,
            max_streams: 64,
            max_body_bytes: 1 << 20,
            request_timeout_s: 60,
            compute_slots: 0,
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 8080)),
            data_dir: PathBuf::from("toonwater-data"),
            limits: ServerLimits::default(),
        }
    }
}
