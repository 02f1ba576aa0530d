//! Random codes and tokens, their hashes, and password hashing.
//!
//! Codes people type (join codes, team codes, rejoin codes) use an alphabet without the
//! look-alikes 0/O, 1/I/L and U (read as V): `23456789ABCDEFGHJKMNPQRSTVWXYZ`
//! (30 symbols, log2 30 = 4.91 bits each), drawn by rejection sampling from the OS's
//! generator (`getrandom`), so every symbol is equally likely. A join code has 9 symbols
//! (44 bits): at a rate limit of 20 tries per 10 minutes per address, a hundred
//! addresses guessing for a whole 75-minute class period find one class among a thousand
//! with probability below 1e-6. Tokens that only machines handle (sessions, setup, CSRF)
//! are 256 random bits in hex. Only SHA-256 hashes of session, setup and rejoin tokens
//! are stored: a copy of the database opens no session.

use crate::error::{Error, Result};
use sha2::{Digest, Sha256};

/// The alphabet of codes people type.
pub const CODE_ALPHABET: &[u8; 30] = b"23456789ABCDEFGHJKMNPQRSTVWXYZ";
/// Symbols in a class's join code (44 bits).
pub const JOIN_CODE_LEN: usize = 9;
/// Symbols in a team code (29 bits: only students of the class can try one).
pub const TEAM_CODE_LEN: usize = 6;
/// Symbols in a student's personal rejoin code (44 bits).
pub const REJOIN_CODE_LEN: usize = 9;

fn random_bytes<const N: usize>() -> Result<[u8; N]> {
    let mut b = [0u8; N];
    getrandom::fill(&mut b).map_err(|e| Error::Internal(format!("getrandom: {e}")))?;
    Ok(b)
}

/// A code of `len` symbols of [`CODE_ALPHABET`], uniformly random.
pub fn random_code(len: usize) -> Result<String> {
    let mut out = String::with_capacity(len);
    while out.len() < len {
        for b in random_bytes::<32>()? {
            // 240 = 8·30: bytes below it map uniformly onto the 30 symbols.
            if b < 240 && out.len() < len {
                out.push(CODE_ALPHABET[(b % 30) as usize] as char);
            }
        }
    }
    Ok(out)
}

/// A code as typed, normalised: upper case, spaces, tabs and dashes dropped (codes are
/// shown as `ABC-DEF-GHJ`), at most 64 characters kept.
pub fn normalise_code(typed: &str) -> String {
    typed
        .chars()
        .filter(|c| !matches!(c, ' ' | '-' | '\t'))
        .map(|c| c.to_ascii_uppercase())
        .take(64)
        .collect()
}

/// A machine token: 256 random bits, hex.
pub fn random_token() -> Result<String> {
    Ok(hex(&random_bytes::<32>()?))
}

/// A uniformly random u64 (shuffles).
pub fn random_u64() -> Result<u64> {
    Ok(u64::from_le_bytes(random_bytes::<8>()?))
}

/// SHA-256 of `token`, hex: what is stored for sessions, setup and rejoin codes.
pub fn hash_token(token: &str) -> String {
    hex(&Sha256::digest(token.as_bytes()))
}

fn hex(bytes: &[u8]) -> String {
    const D: &[u8; 16] = b"0123456789abcdef";
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        s.push(D[(b >> 4) as usize] as char);
        s.push(D[(b & 15) as usize] as char);
    }
    s
}

/// Compares two strings in time independent of where they differ (CSRF tokens).
pub fn constant_time_eq(a: &str, b: &str) -> bool {
    a.len() == b.len()
        && a.bytes()
            .zip(b.bytes())
            .fold(0u8, |acc, (x, y)| acc | (x ^ y))
            == 0
}

/// Hashes `password` with argon2id (the crate's defaults: 19 MiB, 2 passes, a random
/// salt), on a blocking thread: a hash takes tens of milliseconds of one core, and a
/// class logging in at once must not stall the async workers.
pub async fn hash_password(password: String) -> Result<String> {
    tokio::task::spawn_blocking(move || {
        use argon2::password_hash::PasswordHasher;
        argon2::Argon2::default()
            .hash_password(password.as_bytes())
            .map(|h| h.to_string())
            .map_err(|e| Error::Internal(format!("argon2: {e}")))
    })
    .await
    .map_err(|e| Error::Internal(format!("hashing task: {e}")))?
}

/// Checks `password` against a stored argon2 hash, on a blocking thread.
pub async fn verify_password(password: String, stored: String) -> Result<bool> {
    tokio::task::spawn_blocking(move || {
        use argon2::password_hash::PasswordVerifier;
        use argon2::password_hash::phc::PasswordHash;
        let parsed = PasswordHash::new(&stored)
            .map_err(|e| Error::Internal(format!("stored password hash: {e}")))?;
        Ok(argon2::Argon2::default()
            .verify_password(password.as_bytes(), &parsed)
            .is_ok())
    })
    .await
    .map_err(|e| Error::Internal(format!("hashing task: {e}")))?
}

/// SplitMix64's finaliser (Steele, Lea & Flood 2014): the variant seed of a team,
/// from (assignment id, team id); deterministic, stored with the team.
pub fn team_seed(assignment: i64, team: i64) -> i64 {
    let mut z = (assignment as u64)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(team as u64)
        .wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    // Below 10⁹: a number an instructor can type into `dynlab worksheet key --seed`.
    (z % 1_000_000_000) as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_use_the_alphabet_and_differ() {
        let a = random_code(JOIN_CODE_LEN).unwrap();
        let b = random_code(JOIN_CODE_LEN).unwrap();
        assert_eq!(a.len(), JOIN_CODE_LEN);
        assert!(a.bytes().all(|c| CODE_ALPHABET.contains(&c)));
        assert_ne!(a, b);
        // Entropy: 9 symbols of 30 is at least 40 bits.
        assert!(JOIN_CODE_LEN as f64 * 30f64.log2() >= 44.0);
    }

    #[test]
    fn every_symbol_appears_roughly_equally() {
        let s = random_code(30_000).unwrap();
        for &c in CODE_ALPHABET {
            let n = s.bytes().filter(|&b| b == c).count();
            // Expected 1000, σ ≈ 31: 6σ either side.
            assert!((810..1190).contains(&n), "{} appeared {n} times", c as char);
        }
    }

    #[test]
    fn normalising_and_comparing() {
        assert_eq!(normalise_code(" abc-def 2 "), "ABCDEF2");
        assert!(constant_time_eq("abc", "abc"));
        assert!(!constant_time_eq("abc", "abd"));
        assert!(!constant_time_eq("abc", "ab"));
        assert_eq!(hash_token("x").len(), 64);
        assert_ne!(hash_token("x"), hash_token("y"));
    }

    #[test]
    fn seeds_are_deterministic_and_spread() {
        assert_eq!(team_seed(3, 7), team_seed(3, 7));
        let seeds: std::collections::BTreeSet<i64> = (0..1000).map(|t| team_seed(1, t)).collect();
        assert_eq!(seeds.len(), 1000);
        assert!(seeds.iter().all(|&s| (0..1_000_000_000).contains(&s)));
    }

    #[tokio::test]
    async fn passwords_verify() {
        let h = hash_password("correct horse".into()).await.unwrap();
        assert!(h.starts_with("$argon2id$"));
        assert!(
            verify_password("correct horse".into(), h.clone())
                .await
                .unwrap()
        );
        assert!(!verify_password("wrong".into(), h).await.unwrap());
    }
}
