//! `toonwater serve` (the default): the HTTP/WebSocket service until SIGINT or SIGTERM.

use anyhow::Context as _;
use toonwater::server::{self, Config};

/// Arguments of `serve`: the server's configuration.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    config: Config,
}

/// Logs to stderr: `RUST_LOG` or the default filter, colour only on a terminal.
pub fn init_logging() {
    use std::io::IsTerminal;
    tracing_subscriber::fmt()
        // Colour codes only for a terminal: logs piped to files and CI stay plain text.
        .with_ansi(std::io::stderr().is_terminal())
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "toonwater=info,tower_http=info".into()),
        )
        .init();
}

pub fn run(args: Args) -> anyhow::Result<()> {
    init_logging();
    let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
    let addr = args.config.addr;
    // Before binding: a server that may not serve this address never listens on it.
    server::access::Access::new(&args.config.access, &args.config.quotas, addr)
        .map_err(anyhow::Error::msg)?;
    let result = runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .with_context(|| format!("cannot listen on --addr {addr}"))?;
        let local = listener
            .local_addr()
            .context("the listener has no address")?;
        println!("toonwater serving on http://{local}");
        server::run(listener, server::shutdown::signal(), args.config)
            .await
            .context("the server stopped")
    });
    // The grace period is over: a step, mesh or job frame still computing on a blocking
    // thread is abandoned (the process exits under it) instead of being waited for.
    runtime.shutdown_timeout(std::time::Duration::from_millis(100));
    result
}
