//! The `Host` allow-list. On loopback the server answers only to loopback names
//! (`localhost`, `*.localhost`, `127.0.0.1`, `[::1]`): a web page that points its own DNS
//! name at 127.0.0.1 (DNS rebinding) reaches the port but is refused. Off loopback it
//! answers only to the names given with `--allowed-host`. Ports are not compared.

use axum::extract::Request;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::error::ApiError;

/// Which `Host` values the server answers.
#[derive(Clone, Debug)]
pub struct HostPolicy {
    /// Loopback names are allowed (the server is bound to loopback).
    loopback: bool,
    /// Further names, lowercase, without ports.
    names: Vec<String>,
}

impl HostPolicy {
    /// The policy of a server bound to loopback (`loopback`) or not, with `names` allowed
    /// as well.
    pub fn new(loopback: bool, names: &[String]) -> Self {
        HostPolicy {
            loopback,
            names: names
                .iter()
                .map(|n| n.trim().to_ascii_lowercase())
                .collect(),
        }
    }

    /// Whether the host name `host` (no port) is allowed.
    pub fn allows(&self, host: &str) -> bool {
        let host = host.to_ascii_lowercase();
        let is_loopback_name = host == "localhost"
            || host.ends_with(".localhost")
            || host == "::1"
            || host
                .parse::<std::net::Ipv4Addr>()
                .is_ok_and(|ip| ip.is_loopback());
        (self.loopback && is_loopback_name) || self.names.contains(&host)
    }

    /// 400 `host_not_allowed` naming the host, unless the request's `Host` (or HTTP/2
    /// authority) is allowed.
    pub fn check(&self, req: &Request) -> Result<(), Response> {
        let given = req
            .headers()
            .get(header::HOST)
            .and_then(|v| v.to_str().ok())
            .or_else(|| req.uri().authority().map(|a| a.as_str()));
        let Some(given) = given else {
            return Err(refuse("the request has no `Host` header".into()));
        };
        if self.allows(host_name(given)) {
            return Ok(());
        }
        Err(refuse(format!(
            "this server does not answer to the host `{}`",
            given.chars().take(100).collect::<String>()
        )))
    }
}

fn refuse(message: String) -> Response {
    ApiError::Status {
        status: StatusCode::BAD_REQUEST,
        code: "host_not_allowed",
        message,
    }
    .into_response()
}

/// `host[:port]` or `[v6][:port]` without the port and brackets.
fn host_name(authority: &str) -> &str {
    if let Some(rest) = authority.strip_prefix('[') {
        return rest.split(']').next().unwrap_or("");
    }
    match authority.rsplit_once(':') {
        Some((host, port)) if port.bytes().all(|b| b.is_ascii_digit()) => host,
        _ => authority,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_answers_loopback_names_only() {
        let p = HostPolicy::new(true, &[]);
        for ok in [
            "localhost:8080",
            "127.0.0.1:1",
            "127.0.0.1",
            "[::1]:8080",
            "app.localhost",
        ] {
            assert!(p.allows(host_name(ok)), "{ok}");
        }
        for bad in [
            "evil.example:8080",
            "10.0.0.1",
            "localhost.evil.example",
            "[::2]:1",
        ] {
            assert!(!p.allows(host_name(bad)), "{bad}");
        }
    }

    #[test]
    fn off_loopback_answers_the_listed_names_only() {
        let p = HostPolicy::new(false, &["Water.Example.org".into()]);
        assert!(p.allows(host_name("water.example.org:443")));
        assert!(!p.allows(host_name("localhost:8080")));
        assert!(!p.allows(host_name("other.example.org")));
    }
}
