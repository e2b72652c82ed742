//! Session and job ids: 120 random bits from the operating system, written as 24
//! lowercase base32 letters after a one-letter kind (`s…` sessions, `j…` jobs). Random so
//! that an id says nothing about other ids or the creation time, and cannot be guessed: on
//! a loopback server without tokens, knowing an id is what lets a client touch a session.

use super::error::ApiError;

/// Random bytes in an id: 15 bytes, 120 bits, exactly 24 base32 letters.
pub const ID_BYTES: usize = 15;

/// RFC 4648 base32 alphabet, lowercase (ids go in paths and file names).
const ALPHABET: &[u8; 32] = b"abcdefghijklmnopqrstuvwxyz234567";

/// A fresh id: `kind` followed by 24 base32 letters.
pub fn random_id(kind: char) -> Result<String, ApiError> {
    let mut bytes = [0u8; ID_BYTES];
    getrandom::fill(&mut bytes)
        .map_err(|e| ApiError::Internal(format!("the OS gave no random bytes: {e}")))?;
    Ok(encode(kind, &bytes))
}

/// `kind` and the base32 of `bytes` (a multiple of 5 bytes long).
fn encode(kind: char, bytes: &[u8; ID_BYTES]) -> String {
    let mut out = String::with_capacity(1 + ID_BYTES * 8 / 5);
    out.push(kind);
    for group in bytes.chunks(5) {
        let n = group.iter().fold(0u64, |n, &b| (n << 8) | u64::from(b));
        for i in (0..8).rev() {
            out.push(ALPHABET[((n >> (i * 5)) & 31) as usize] as char);
        }
    }
    out
}

/// Whether `name` can be an id this server made (or an older one: a letter and lowercase
/// letters and digits), so a directory name is safe to use as one.
pub fn plausible(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_ascii_lowercase())
        && name.len() <= 64
        && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_a_kind_and_24_base32_letters_and_differ() {
        let a = random_id('s').unwrap();
        let b = random_id('s').unwrap();
        assert_ne!(a, b);
        assert_eq!(a.len(), 25);
        assert!(a.starts_with('s') && plausible(&a), "{a}");
        assert!(a[1..].bytes().all(|c| ALPHABET.contains(&c)), "{a}");
    }

    #[test]
    fn base32_matches_rfc_4648() {
        // RFC 4648 §10: BASE32("fooba") = "MZXW6YTB"; twice more to fill 15 bytes.
        let bytes = *b"foobafoobafooba";
        assert_eq!(encode('j', &bytes), "jmzxw6ytbmzxw6ytbmzxw6ytb");
    }

    #[test]
    fn only_lowercase_alphanumeric_names_are_plausible() {
        assert!(plausible("j18c2f3a1b2c00"));
        for bad in ["", "..", "J1", "j1/..", "j-1", "1abc", ".trash"] {
            assert!(!plausible(bad), "{bad}");
        }
    }
}
