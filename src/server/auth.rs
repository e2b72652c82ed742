//! Bearer tokens. The token file (`--tokens FILE`) lists who may call the server, one token
//! a line:
//!
//! ```text
//! # owner  role   secret
//! alice    user   sha256:2bb80d537b1da3e38bd30361aa855686bde0eacd7162fef6a25fe97bf527a25b
//! ops      admin  sha256:…
//! ```
//!
//! The secret is `sha256:` and the hex SHA-256 of the token (so the file holds no secret;
//! `toonwater token NAME` makes a token and its line), or `plain:` and the token itself.
//! `#` starts a comment. A request sends `Authorization: Bearer TOKEN`; the server hashes it
//! and compares the digest with every line's in constant time.

use std::path::Path;
use std::sync::Arc;

use axum::extract::{Request, State};
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;

use super::AppState;
use super::cpu_rate::CpuMeter;
use super::error::ApiError;
use super::owner::{ANONYMOUS, Owner, Role};

/// One line of the token file.
#[derive(Clone, Debug)]
struct Entry {
    owner: Arc<str>,
    role: Role,
    digest: [u8; 32],
}

/// The tokens the server accepts.
#[derive(Clone, Debug)]
pub struct TokenStore {
    entries: Vec<Entry>,
}

/// The tokens a running server accepts: those of the token file, or those of the
/// database (`--database-tokens`), replaced whenever they are read again.
#[derive(Debug)]
pub struct Tokens(std::sync::RwLock<TokenStore>);

impl Tokens {
    /// Accepts the tokens of `store`.
    pub fn new(store: TokenStore) -> Self {
        Tokens(std::sync::RwLock::new(store))
    }

    /// The owner of `token`, if it is accepted (see [`TokenStore::verify`]).
    pub fn verify(&self, token: &str) -> Option<Owner> {
        self.0
            .read()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .verify(token)
    }

    /// Accepts the tokens of `store` from now on, and no others.
    pub fn replace(&self, store: TokenStore) {
        *self
            .0
            .write()
            .unwrap_or_else(|poisoned| poisoned.into_inner()) = store;
    }
}

/// Random bytes in a token: 32, 256 bits.
const TOKEN_BYTES: usize = 32;

/// A new random token: 64 hex digits (256 bits from the OS).
pub fn make_token() -> Result<String, String> {
    let mut bytes = [0u8; TOKEN_BYTES];
    getrandom::fill(&mut bytes).map_err(|e| format!("no random bytes from the OS: {e}"))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// The SHA-256 of a token, as the token file writes it (64 hex digits).
pub fn digest_hex(token: &str) -> String {
    Sha256::digest(token.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn parse_hex(hex: &str) -> Option<[u8; 32]> {
    if hex.len() != 64 || !hex.is_ascii() {
        return None;
    }
    let mut out = [0u8; 32];
    for (i, byte) in out.iter_mut().enumerate() {
        *byte = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).ok()?;
    }
    Some(out)
}

/// Whether `name` can be an owner: 1 to 64 of `A-Z a-z 0-9 . _ -`, not `anonymous`.
pub fn valid_owner(name: &str) -> bool {
    name != ANONYMOUS
        && (1..=64).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
}

impl TokenStore {
    /// Reads and checks a token file; the error names the file and line.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read --tokens {}: {e}", path.display()))?;
        Self::parse(&text).map_err(|e| format!("--tokens {}: {e}", path.display()))
    }

    /// Parses token-file text (see the module doc); the error names the line.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut entries: Vec<Entry> = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let at = |msg: String| format!("line {}: {msg}", n + 1);
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split_whitespace().collect();
            let [owner, role, secret] = fields[..] else {
                return Err(at(format!(
                    "want `OWNER ROLE SECRET`, got {} fields",
                    fields.len()
                )));
            };
            if !valid_owner(owner) {
                return Err(at(format!(
                    "owner `{owner}`: use 1 to 64 of A-Z a-z 0-9 . _ -, not `{ANONYMOUS}`"
                )));
            }
            let role = match role {
                "user" => Role::User,
                "admin" => Role::Admin,
                other => return Err(at(format!("role `{other}`: want `user` or `admin`"))),
            };
            let digest = if let Some(hex) = secret.strip_prefix("sha256:") {
                parse_hex(&hex.to_ascii_lowercase())
                    .ok_or_else(|| at("sha256: want 64 hex digits".into()))?
            } else if let Some(token) = secret.strip_prefix("plain:") {
                if token.len() < 16 {
                    return Err(at("plain: a token needs at least 16 characters".into()));
                }
                Sha256::digest(token.as_bytes()).into()
            } else {
                return Err(at("the secret starts with `sha256:` or `plain:`".into()));
            };
            if entries.iter().any(|e| e.digest == digest) {
                return Err(at("this token is already listed".into()));
            }
            entries.push(Entry {
                owner: owner.into(),
                role,
                digest,
            });
        }
        if entries.is_empty() {
            return Err("no tokens: the file lists none".into());
        }
        Ok(TokenStore { entries })
    }

    /// The tokens of `rows` (owner, role `user` or `admin`, hex SHA-256 digest), e.g. the
    /// database's; none at all is allowed (then every token is refused). A row that is
    /// not valid is refused naming its owner.
    pub fn from_rows(
        rows: impl IntoIterator<Item = (String, String, String)>,
    ) -> Result<Self, String> {
        let mut entries = Vec::new();
        for (owner, role, digest) in rows {
            let role = match role.as_str() {
                "user" => Role::User,
                "admin" => Role::Admin,
                other => return Err(format!("token of `{owner}`: role `{other}`")),
            };
            let digest = parse_hex(&digest.to_ascii_lowercase())
                .ok_or_else(|| format!("token of `{owner}`: digest is not 64 hex digits"))?;
            if !valid_owner(&owner) {
                return Err(format!("token of `{owner}`: not a valid owner name"));
            }
            entries.push(Entry {
                owner: owner.into(),
                role,
                digest,
            });
        }
        Ok(TokenStore { entries })
    }

    /// The owner of `token`, if it is listed. Every line is compared, in constant time.
    pub fn verify(&self, token: &str) -> Option<Owner> {
        let digest: [u8; 32] = Sha256::digest(token.as_bytes()).into();
        let mut found = None;
        for entry in &self.entries {
            if bool::from(entry.digest.ct_eq(&digest)) {
                found = Some(Owner::new(entry.owner.clone(), entry.role));
            }
        }
        found
    }
}

/// A 401: no token (`invalid` false) or one that is not listed.
pub fn unauthorized(invalid: bool) -> Response {
    let message = if invalid {
        "the bearer token is not valid on this server"
    } else {
        "this server needs `Authorization: Bearer TOKEN`"
    };
    let mut res = ApiError::Status {
        status: StatusCode::UNAUTHORIZED,
        code: "unauthorized",
        message: message.into(),
    }
    .into_response();
    let challenge = if invalid {
        r#"Bearer realm="toonwater", error="invalid_token""#
    } else {
        r#"Bearer realm="toonwater""#
    };
    res.headers_mut().insert(
        header::WWW_AUTHENTICATE,
        HeaderValue::from_static(challenge),
    );
    res
}

fn forbidden(message: &str) -> Response {
    ApiError::Status {
        status: StatusCode::FORBIDDEN,
        code: "forbidden",
        message: message.into(),
    }
    .into_response()
}

/// Paths anyone may call: liveness and the viewer page (static; its calls need a token).
fn public(path: &str) -> bool {
    matches!(path, "/healthz" | "/")
}

/// Requests that make the server compute, which the per-owner rate limit counts.
fn computes(method: &Method, path: &str) -> bool {
    path.starts_with("/v1/")
        && (method == Method::POST
            || ["/particles", "/mesh.glb", "/frame.png", "/stream"]
                .iter()
                .any(|end| path.ends_with(end)))
}

/// The WebSocket subprotocol a browser offers with [`WS_TOKEN_PREFIX`]`TOKEN` (browsers
/// cannot set `Authorization` on a WebSocket); the server answers it.
pub const WS_PROTOCOL: &str = "toonwater";
/// Prefix of the subprotocol entry that carries a token.
pub const WS_TOKEN_PREFIX: &str = "toonwater.bearer.";

/// The token in `Authorization: Bearer TOKEN` (scheme case-insensitive), or for a
/// WebSocket upgrade without it, in a `Sec-WebSocket-Protocol` entry
/// `toonwater.bearer.TOKEN`.
fn bearer(req: &Request) -> Option<&str> {
    if let Some(value) = req.headers().get(header::AUTHORIZATION) {
        let (scheme, token) = value.to_str().ok()?.split_once(' ')?;
        return scheme
            .eq_ignore_ascii_case("bearer")
            .then(|| token.trim())
            .filter(|t| !t.is_empty());
    }
    ws_protocols(req).find_map(|p| p.strip_prefix(WS_TOKEN_PREFIX))
}

/// The subprotocols a WebSocket upgrade offers.
fn ws_protocols(req: &Request) -> impl Iterator<Item = &str> {
    req.headers()
        .get_all(header::SEC_WEBSOCKET_PROTOCOL)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .map(str::trim)
}

/// Middleware: checks the `Host` (except for `/healthz`), finds the request's [`Owner`] (401 without a valid token
/// when the server has tokens), keeps `/metrics` to admins (403), and charges compute
/// requests to the owner's rate limits, in requests and in compute seconds (429 with
/// `Retry-After`).
pub async fn middleware(State(state): State<AppState>, mut req: Request, next: Next) -> Response {
    let path = req.uri().path().to_owned();
    // Liveness answers whatever the `Host`: probes use the machine's address.
    if path == "/healthz" {
        return next.run(req).await;
    }
    if let Err(res) = state.access.hosts.check(&req) {
        return res;
    }
    if public(&path) {
        return next.run(req).await;
    }
    let owner = match &state.access.tokens {
        None => Owner::local(),
        Some(tokens) => match bearer(&req) {
            None => return unauthorized(false),
            Some(token) => match tokens.verify(token) {
                Some(owner) => owner,
                None => return unauthorized(true),
            },
        },
    };
    if path == "/metrics" && !owner.is_admin() {
        return forbidden("`/metrics` needs an admin token");
    }
    let metered = owner.quotas_apply() && computes(req.method(), &path);
    if metered {
        if let Err(res) = state.access.rate.take(owner.name()) {
            return res;
        }
        if let Err(res) = state.access.cpu.admit(owner.name()) {
            return res;
        }
    }
    let answer_protocol = ws_protocols(&req).any(|p| p == WS_PROTOCOL);
    let meter = metered.then(|| CpuMeter::new(state.access.cpu.clone(), owner.name()));
    req.extensions_mut().insert(owner);
    let mut res = match meter {
        Some(meter) => meter.scope(next.run(req)).await,
        None => next.run(req).await,
    };
    // A browser drops an upgrade that does not pick one of the protocols it offered.
    if answer_protocol && res.status() == StatusCode::SWITCHING_PROTOCOLS {
        res.headers_mut().insert(
            header::SEC_WEBSOCKET_PROTOCOL,
            HeaderValue::from_static(WS_PROTOCOL),
        );
    }
    res
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "\
# owner role secret
alice user sha256:2bb80d537b1da3e38bd30361aa855686bde0eacd7162fef6a25fe97bf527a25b  # secret
ops   admin plain:correct-horse-battery
";

    #[test]
    fn tokens_are_found_by_digest_or_plain_text() {
        let store = TokenStore::parse(FILE).unwrap();
        assert_eq!(
            digest_hex("secret"),
            "2bb80d537b1da3e38bd30361aa855686bde0eacd7162fef6a25fe97bf527a25b"
        );
        let alice = store.verify("secret").unwrap();
        assert_eq!((alice.name(), alice.is_admin()), ("alice", false));
        assert!(store.verify("correct-horse-battery").unwrap().is_admin());
        assert_eq!(store.verify("secreT"), None);
        assert_eq!(store.verify(""), None);
    }

    #[test]
    fn bad_lines_are_refused_naming_the_line() {
        for (text, want) in [
            ("alice user", "line 1: want `OWNER ROLE SECRET`"),
            ("\nalice root plain:0123456789abcdef", "line 2: role `root`"),
            ("alice user sha256:12", "line 1: sha256: want 64 hex digits"),
            ("alice user plain:short", "line 1: plain: a token needs"),
            (
                "anonymous user plain:0123456789abcdef",
                "line 1: owner `anonymous`",
            ),
            ("a/b user plain:0123456789abcdef", "line 1: owner `a/b`"),
            (
                "alice user 0123456789abcdef",
                "line 1: the secret starts with",
            ),
            (
                "a user plain:0123456789abcdef\nb user plain:0123456789abcdef",
                "line 2: this token is already listed",
            ),
            ("# nothing\n", "no tokens"),
        ] {
            let e = TokenStore::parse(text).unwrap_err();
            assert!(e.starts_with(want), "{text:?}: {e}");
        }
    }

    #[test]
    fn database_rows_are_tokens_and_replace_the_old_ones() {
        let rows = |owner: &str, role: &str, token: &str| {
            vec![(owner.to_string(), role.to_string(), digest_hex(token))]
        };
        let tokens = Tokens::new(TokenStore::from_rows(Vec::new()).unwrap());
        assert_eq!(tokens.verify("secret"), None);
        tokens.replace(TokenStore::from_rows(rows("bob", "admin", "secret")).unwrap());
        assert!(tokens.verify("secret").unwrap().is_admin());
        tokens.replace(TokenStore::from_rows(Vec::new()).unwrap());
        assert_eq!(tokens.verify("secret"), None, "a revoked token is refused");
        let e = TokenStore::from_rows(rows("bob", "root", "x")).unwrap_err();
        assert!(e.contains("role `root`"), "{e}");
        let e = TokenStore::from_rows(rows("anonymous", "user", "x")).unwrap_err();
        assert!(e.contains("`anonymous`"), "{e}");
        assert_eq!(make_token().unwrap().len(), 64);
        assert_ne!(make_token().unwrap(), make_token().unwrap());
    }

    #[test]
    fn compute_requests_are_the_rate_limited_ones() {
        assert!(computes(&Method::POST, "/v1/sessions/s1/step"));
        assert!(computes(&Method::GET, "/v1/sessions/s1/mesh.glb"));
        assert!(!computes(&Method::GET, "/v1/sessions/s1"));
        assert!(!computes(&Method::GET, "/v1/jobs"));
        assert!(!computes(&Method::POST, "/metrics"));
    }
}
