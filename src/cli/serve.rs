//! `toonwater serve` (the default): the HTTP/WebSocket service until SIGINT or SIGTERM.

use toonwater::server::{self, Config};

/// Arguments of `serve`: the server's configuration.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    config: Config,
}

pub fn run(args: Args) -> Result<(), String> {
    use std::io::IsTerminal;
    tracing_subscriber::fmt()
        // Colour codes only for a terminal: logs piped to files and CI stay plain text.
        .with_ansi(std::io::stderr().is_terminal())
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "toonwater=info,tower_http=info".into()),
        )
        .init();
    let runtime = tokio::runtime::Runtime::new().map_err(|e| e.to_string())?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(args.config.addr)
            .await
            .map_err(|e| format!("cannot listen on {}: {e}", args.config.addr))?;
        println!(
            "toonwater serving on http://{}",
            listener.local_addr().map_err(|e| e.to_string())?
        );
        server::run(listener, server::shutdown::signal(), args.config)
            .await
            .map_err(|e| e.to_string())
    })
}
