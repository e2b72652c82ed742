//! `toonwater worker`: takes tasks of distributed jobs from the database and runs them,
//! until SIGINT or SIGTERM (the task in hand is finished first).

use anyhow::Context as _;
use toonwater::farm::worker::{self, WorkerOptions};
use toonwater::farm::{Farm, FarmConfig};

/// Arguments of `worker`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    farm: FarmConfig,
    /// This worker's name in `GET /v1/workers` (default: host name and process id).
    #[arg(long, env = "TOONWATER_WORKER_NAME")]
    name: Option<String>,
    /// Lease per task, seconds: a worker silent this long loses its task to another.
    #[arg(long, env = "TOONWATER_LEASE_S", default_value_t = 30.0,
        value_parser = parse_lease)]
    lease_s: f64,
    /// Threads for the engine (default: one per core).
    #[arg(long, env = "TOONWATER_THREADS")]
    threads: Option<usize>,
}

fn parse_lease(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
    if (0.3..=3600.0).contains(&v) {
        Ok(v)
    } else {
        Err("must be between 0.3 and 3600 seconds".into())
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    super::serve::init_logging();
    if args.farm.database_url.is_none() || args.farm.store_url.is_none() {
        anyhow::bail!(
            "a worker needs --database-url and --store-url (or TOONWATER_DATABASE_URL and TOONWATER_STORE_URL)"
        );
    }
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("--threads")?;
    }
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    runtime.block_on(async move {
        let farm = Farm::connect(&args.farm)
            .await?
            .context("no database and store given")?;
        let mut opts = WorkerOptions::named_after_host(args.lease_s);
        if let Some(name) = args.name {
            opts.name = name;
        }
        println!("toonwater worker {} on {}", opts.name, farm.store.url());
        worker::run(farm, opts, toonwater::server::shutdown::signal())
            .await
            .context("the worker stopped")
    })
}
