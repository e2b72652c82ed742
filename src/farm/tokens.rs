//! Bearer tokens in the database, for `serve --database-tokens`: each row keeps a token's
//! SHA-256 (never the token), its owner and role, and when it was revoked. Every API node
//! reads the live rows into memory ([`load`]) at start and every [`REFRESH`], and compares
//! tokens against them in constant time as with a token file; a revoked token is refused
//! within one refresh on every node. `toonwater token` adds, lists and revokes rows.

use std::time::Duration;

use sqlx::PgPool;
use sqlx::postgres::PgPoolOptions;

use crate::server::auth::{TokenStore, digest_hex, make_token, valid_owner};

/// How often an API node reads the tokens again: a revoked token works at most this long
/// after its revocation.
pub const REFRESH: Duration = Duration::from_secs(5);

/// Hex digits of a token's digest that name it in lists and revocations.
pub const ID_DIGITS: usize = 12;

/// A token as `toonwater token --list` shows it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TokenRow {
    /// The first [`ID_DIGITS`] hex digits of the token's SHA-256.
    pub id: String,
    /// Who the token acts for.
    pub owner: String,
    /// `user` or `admin`.
    pub role: String,
    /// When it was added (UTC, RFC 3339).
    pub created: String,
    /// When it was revoked (UTC, RFC 3339), if it was.
    pub revoked: Option<String>,
}

/// Why a token command failed.
#[derive(Debug, thiserror::Error)]
pub enum TokenError {
    /// Not a valid owner name.
    #[error("owner `{0}`: use 1 to 64 of A-Z a-z 0-9 . _ -, not `anonymous`")]
    Owner(String),
    /// The OS gave no random bytes.
    #[error("{0}")]
    Random(String),
    /// The rows cannot be read as tokens (written by hand?).
    #[error("the tokens table: {0}")]
    Rows(String),
    /// The database failed.
    #[error("database (--database-url): {0}")]
    Database(#[from] sqlx::Error),
}

/// Connects to `url` for token management and brings the schema to this version.
pub async fn connect(url: &str) -> Result<PgPool, TokenError> {
    let pool = PgPoolOptions::new()
        .max_connections(2)
        .acquire_timeout(Duration::from_secs(10))
        .connect(url)
        .await?;
    super::schema::migrate(&pool).await?;
    Ok(pool)
}

/// Adds a new random token for `owner`; returns the token (shown once, never stored) and
/// its id.
pub async fn add(pool: &PgPool, owner: &str, admin: bool) -> Result<(String, String), TokenError> {
    if !valid_owner(owner) {
        return Err(TokenError::Owner(owner.to_string()));
    }
    let token = make_token().map_err(TokenError::Random)?;
    let digest = digest_hex(&token);
    sqlx::query("INSERT INTO tokens (digest, owner, role) VALUES ($1, $2, $3)")
        .bind(&digest)
        .bind(owner)
        .bind(if admin { "admin" } else { "user" })
        .execute(pool)
        .await?;
    Ok((token, digest[..ID_DIGITS].to_string()))
}

/// Every token, revoked ones too, oldest first.
pub async fn list(pool: &PgPool) -> Result<Vec<TokenRow>, TokenError> {
    let rows: Vec<(String, String, String, String, Option<String>)> = sqlx::query_as(
        "SELECT left(digest, $1), owner, role, \
                to_char(created_at AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS\"Z\"'), \
                to_char(revoked_at AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS\"Z\"') \
         FROM tokens ORDER BY created_at, digest",
    )
    .bind(ID_DIGITS as i32)
    .fetch_all(pool)
    .await?;
    Ok(rows
        .into_iter()
        .map(|(id, owner, role, created, revoked)| TokenRow {
            id,
            owner,
            role,
            created,
            revoked,
        })
        .collect())
}

/// Revokes the live token whose id is `which` or every live token of the owner `which`;
/// returns how many were revoked (0: none matched).
pub async fn revoke(pool: &PgPool, which: &str) -> Result<u64, TokenError> {
    let by_id = which.len() == ID_DIGITS && which.bytes().all(|b| b.is_ascii_hexdigit());
    let done = sqlx::query(
        "UPDATE tokens SET revoked_at = now() WHERE revoked_at IS NULL \
         AND (owner = $1 OR ($2 AND left(digest, $3) = lower($1)))",
    )
    .bind(which)
    .bind(by_id)
    .bind(ID_DIGITS as i32)
    .execute(pool)
    .await?;
    Ok(done.rows_affected())
}

/// The live (not revoked) tokens, as the server compares them.
pub async fn load(pool: &PgPool) -> Result<TokenStore, TokenError> {
    let rows: Vec<(String, String, String)> =
        sqlx::query_as("SELECT owner, role, digest FROM tokens WHERE revoked_at IS NULL")
            .fetch_all(pool)
            .await?;
    TokenStore::from_rows(rows).map_err(TokenError::Rows)
}
