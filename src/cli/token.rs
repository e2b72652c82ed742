//! `toonwater token NAME`: makes a random bearer token for the token file. The line for the
//! file (with only the token's SHA-256) goes to stdout, the token itself to stderr, so
//! `toonwater token alice >> tokens` keeps the secret out of the file.

use anyhow::Context as _;
use toonwater::server::auth::digest_hex;

/// Arguments of `token`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The owner the token acts for (1 to 64 of A-Z a-z 0-9 . _ -).
    owner: String,
    /// Make an admin token (sees every owner's sessions and jobs, and /metrics).
    #[arg(long)]
    admin: bool,
}

/// Random bytes in a token: 32, 256 bits.
const TOKEN_BYTES: usize = 32;

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut bytes = [0u8; TOKEN_BYTES];
    getrandom::fill(&mut bytes).map_err(|e| anyhow::anyhow!("no random bytes from the OS: {e}"))?;
    let token: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    let role = if args.admin { "admin" } else { "user" };
    let line = format!("{} {role} sha256:{}", args.owner, digest_hex(&token));
    // Check the line as the server will read it.
    toonwater::server::auth::TokenStore::parse(&line)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .context("this owner name cannot be used")?;
    eprintln!(
        "token for {} ({role}); give it to the client as TOONWATER_TOKEN:",
        args.owner
    );
    eprintln!("{token}");
    println!("{line}");
    Ok(())
}
