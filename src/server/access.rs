//! Who may reach the server and from where: the token file, the browser origins allowed by
//! CORS and the `Host` names answered; and the check that refuses to serve off loopback
//! without tokens. See docs/service.md, "Security".

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

use super::auth::{TokenStore, Tokens};
use super::cpu_rate::CpuLimiter;
use super::host::HostPolicy;
use super::quota::{Quotas, RateLimiter};

/// The access flags of `toonwater serve`.
#[derive(Clone, Debug, Default, clap::Args)]
pub struct AccessConfig {
    /// Token file: one `OWNER ROLE sha256:HEX` line per token (see docs/service.md,
    /// "Security"). Required off loopback; on loopback without it every request is the
    /// local operator.
    #[arg(long, env = "TOONWATER_TOKENS")]
    pub tokens: Option<PathBuf>,
    /// Take the tokens from the database of the distributed mode (`--database-url`)
    /// instead of a file: `toonwater token NAME --database-url URL` adds one, `--list`
    /// and `--revoke` manage them; the server reads them again every few seconds.
    #[arg(long, env = "TOONWATER_DATABASE_TOKENS", conflicts_with = "tokens")]
    pub database_tokens: bool,
    /// Browser origin (`https://app.example.org`) allowed to call the API; repeat for more.
    /// Without one CORS is off and browsers allow only pages this server serves.
    #[arg(
        long = "cors-origin",
        env = "TOONWATER_CORS_ORIGINS",
        value_delimiter = ','
    )]
    pub cors_origins: Vec<String>,
    /// Host name clients reach the server by; repeat for more. Required off loopback; on
    /// loopback, loopback names are always answered and these as well.
    #[arg(
        long = "allowed-host",
        env = "TOONWATER_ALLOWED_HOSTS",
        value_delimiter = ','
    )]
    pub allowed_hosts: Vec<String>,
}

/// The access rules a running server applies.
pub struct Access {
    /// The accepted tokens; `None` on a tokenless loopback server. With
    /// `--database-tokens` none until the server has read the database.
    pub tokens: Option<Tokens>,
    /// The `Host` allow-list.
    pub hosts: HostPolicy,
    /// Per-owner compute rate limit.
    pub rate: RateLimiter,
    /// Per-owner CPU rate limit, in compute seconds.
    pub cpu: Arc<CpuLimiter>,
}

impl Access {
    /// The rules for a server listening on `addr`: reads the token file and refuses
    /// (with what to do) a server off loopback without tokens or allowed hosts.
    pub fn new(config: &AccessConfig, quotas: &Quotas, addr: SocketAddr) -> Result<Self, String> {
        if config.database_tokens && config.tokens.is_some() {
            return Err("--tokens and --database-tokens: give one of them".into());
        }
        let tokens = match &config.tokens {
            Some(path) => Some(Tokens::new(TokenStore::load(path)?)),
            None if config.database_tokens => Some(Tokens::new(TokenStore::from_rows(Vec::new())?)),
            None => None,
        };
        let loopback = addr.ip().is_loopback();
        if !loopback && tokens.is_none() {
            return Err(format!(
                "refusing to serve on {addr} without tokens: off loopback every request \
                 needs a bearer token. Give --tokens FILE (or TOONWATER_TOKENS), or \
                 --database-tokens in the distributed mode; \
                 `toonwater token NAME` makes a token and its line. See docs/service.md, \
                 \"Security\". To serve this machine only, use --addr 127.0.0.1:PORT."
            ));
        }
        if !loopback && config.allowed_hosts.is_empty() {
            return Err(format!(
                "refusing to serve on {addr} without --allowed-host: give each host name \
                 (or address) clients use to reach the server, e.g. --allowed-host \
                 water.example.org"
            ));
        }
        super::cors::layer(&config.cors_origins)?;
        Ok(Access {
            tokens,
            hosts: HostPolicy::new(loopback, &config.allowed_hosts),
            rate: RateLimiter::new(quotas),
            cpu: Arc::new(CpuLimiter::new(quotas)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr(s: &str) -> SocketAddr {
        s.parse().unwrap()
    }

    #[test]
    fn loopback_needs_nothing() {
        let a = Access::new(
            &AccessConfig::default(),
            &Quotas::default(),
            addr("127.0.0.1:8080"),
        );
        assert!(a.unwrap().tokens.is_none());
        assert!(
            Access::new(
                &AccessConfig::default(),
                &Quotas::default(),
                addr("[::1]:0")
            )
            .is_ok()
        );
    }

    #[test]
    fn binding_all_interfaces_without_tokens_is_refused() {
        // Only the check: nothing is bound.
        for a in ["0.0.0.0:8080", "[::]:8080", "192.168.1.10:80"] {
            let e = Access::new(&AccessConfig::default(), &Quotas::default(), addr(a))
                .err()
                .unwrap();
            assert!(
                e.contains("without tokens") && e.contains("--tokens FILE"),
                "{e}"
            );
        }
    }

    #[test]
    fn off_loopback_needs_allowed_hosts_too() {
        let dir = std::env::temp_dir().join(format!("toonwater-access-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("tokens");
        std::fs::write(&file, "alice user plain:0123456789abcdef\n").unwrap();
        let mut config = AccessConfig {
            tokens: Some(file),
            ..AccessConfig::default()
        };
        let e = Access::new(&config, &Quotas::default(), addr("0.0.0.0:8080"))
            .err()
            .unwrap();
        assert!(e.contains("--allowed-host"), "{e}");
        config.allowed_hosts = vec!["water.example.org".into()];
        assert!(Access::new(&config, &Quotas::default(), addr("0.0.0.0:8080")).is_ok());
        std::fs::remove_dir_all(dir).unwrap();
    }
}
