//! CORS: off unless origins are listed with `--cors-origin`. Then only those origins may
//! call from a browser, with the methods and headers the API uses; preflights are
//! answered before authentication (they carry no token).

use std::time::Duration;

use axum::http::{HeaderName, HeaderValue, Method, header};
use tower_http::cors::{AllowOrigin, CorsLayer};

/// How long a browser may cache a preflight answer, seconds.
const PREFLIGHT_MAX_AGE_S: u64 = 600;

/// The layer for `origins`: `None` (CORS off) for an empty list, an error naming a bad
/// origin. An origin is `scheme://host[:port]`, without path; `*` is refused.
pub fn layer(origins: &[String]) -> Result<Option<CorsLayer>, String> {
    if origins.is_empty() {
        return Ok(None);
    }
    let mut values = Vec::new();
    for origin in origins {
        let o = origin.trim().trim_end_matches('/');
        let valid = o.split_once("://").is_some_and(|(scheme, rest)| {
            matches!(scheme, "http" | "https") && !rest.is_empty() && !rest.contains('/')
        });
        if !valid {
            return Err(format!(
                "--cors-origin `{origin}`: want `https://host[:port]` (no path, no `*`)"
            ));
        }
        values.push(
            HeaderValue::from_str(&o.to_ascii_lowercase())
                .map_err(|_| format!("--cors-origin `{origin}`: not a header value"))?,
        );
    }
    Ok(Some(
        CorsLayer::new()
            .allow_origin(AllowOrigin::list(values))
            .allow_methods([Method::GET, Method::HEAD, Method::POST, Method::DELETE])
            .allow_headers([header::AUTHORIZATION, header::CONTENT_TYPE, header::ACCEPT])
            .expose_headers([
                header::LOCATION,
                header::RETRY_AFTER,
                HeaderName::from_static("x-request-id"),
                HeaderName::from_static("x-frame"),
            ])
            .max_age(Duration::from_secs(PREFLIGHT_MAX_AGE_S)),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_origins_means_no_cors() {
        assert!(layer(&[]).unwrap().is_none());
    }

    #[test]
    fn origins_are_checked() {
        assert!(
            layer(&["https://app.example.org".into()])
                .unwrap()
                .is_some()
        );
        assert!(layer(&["http://localhost:3000/".into()]).unwrap().is_some());
        for bad in ["*", "app.example.org", "https://a.example/path", "ftp://a"] {
            assert!(layer(&[bad.into()]).is_err(), "{bad}");
        }
    }
}
