//! `toonwater token NAME`: makes a random bearer token. For the token file, the file's line
//! (with only the token's SHA-256) goes to stdout and the token itself to stderr, so
//! `toonwater token alice >> tokens` keeps the secret out of the file. With
//! `--database-url` (for `serve --database-tokens`) the digest goes to the database and
//! the token to stdout; `--list` and `--revoke` manage the database's tokens.

use anyhow::Context as _;
use toonwater::farm::tokens;
use toonwater::server::auth::{digest_hex, make_token};

/// Arguments of `token`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The owner the token acts for (1 to 64 of A-Z a-z 0-9 . _ -).
    #[arg(required_unless_present_any = ["list", "revoke"])]
    owner: Option<String>,
    /// Make an admin token (sees every owner's sessions and jobs, and /metrics).
    #[arg(long)]
    admin: bool,
    /// Keep the token in this PostgreSQL database (the distributed mode's) instead of
    /// printing a token-file line. Not read from the environment, so that a shell with
    /// TOONWATER_DATABASE_URL set still makes file lines.
    #[arg(long)]
    database_url: Option<String>,
    /// List the database's tokens (id, owner, role, added, revoked).
    #[arg(long, requires = "database_url", conflicts_with_all = ["owner", "admin", "revoke"])]
    list: bool,
    /// Revoke the database's token with this id (from --list), or every token of this
    /// owner.
    #[arg(long, value_name = "ID|OWNER", requires = "database_url", conflicts_with_all = ["owner", "admin"])]
    revoke: Option<String>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    match &args.database_url {
        Some(url) => in_database(url, &args),
        None => file_line(args.owner.as_deref().unwrap_or_default(), args.admin),
    }
}

/// A token and its token-file line.
fn file_line(owner: &str, admin: bool) -> anyhow::Result<()> {
    let token = make_token().map_err(anyhow::Error::msg)?;
    let role = if admin { "admin" } else { "user" };
    let line = format!("{owner} {role} sha256:{}", digest_hex(&token));
    // Check the line as the server will read it.
    toonwater::server::auth::TokenStore::parse(&line)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .context("this owner name cannot be used")?;
    eprintln!("token for {owner} ({role}); give it to the client as TOONWATER_TOKEN:");
    eprintln!("{token}");
    println!("{line}");
    Ok(())
}

/// Adds, lists or revokes the database's tokens.
fn in_database(url: &str, args: &Args) -> anyhow::Result<()> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    runtime.block_on(async {
        let pool = tokens::connect(url).await?;
        if args.list {
            println!("id           owner  role   added                revoked");
            for t in tokens::list(&pool).await? {
                println!(
                    "{} {} {} {} {}",
                    t.id,
                    t.owner,
                    t.role,
                    t.created,
                    t.revoked.as_deref().unwrap_or("-")
                );
            }
        } else if let Some(which) = &args.revoke {
            match tokens::revoke(&pool, which).await? {
                0 => anyhow::bail!("--revoke {which}: no live token has this id or owner"),
                n => eprintln!(
                    "revoked {n} token(s); servers refuse them within {} s",
                    tokens::REFRESH.as_secs()
                ),
            }
        } else {
            let owner = args.owner.as_deref().unwrap_or_default();
            let (token, id) = tokens::add(&pool, owner, args.admin).await?;
            let role = if args.admin { "admin" } else { "user" };
            eprintln!(
                "token {id} for {owner} ({role}) is in the database; give it to the client \
                 as TOONWATER_TOKEN:"
            );
            println!("{token}");
        }
        pool.close().await;
        Ok(())
    })
}
