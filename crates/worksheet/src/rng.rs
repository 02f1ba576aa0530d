//! The variant's random numbers: SplitMix64, seeded from (seed, worksheet id, parameter).
//!
//! Why hand-rolled rather than `rand`: a variant is a promise ("team 17 always gets
//! k = 11.5 N/m, and the instructor can print team 17's key next year"). `rand`'s
//! generators are stable, but its ways of turning bits into a range (`gen_range`,
//! `Uniform`) have changed between versions, and the next `cargo update` would silently
//! hand every team new numbers. SplitMix64 (Steele, Lea & Flood, "Fast splittable
//! pseudorandom number generators", OOPSLA 2014; the finaliser of Java's
//! `SplittableRandom`) is ten lines of integer arithmetic that no dependency can change,
//! and its output passes BigCrush, which is far more than drawing a few parameters needs.
//!
//! Each parameter gets its own stream, keyed by FNV-1a of the worksheet id and the
//! parameter's name (std's `DefaultHasher` is not guaranteed stable across Rust
//! versions), so adding a question or a drawn parameter to a worksheet does not change
//! the numbers of the parameters already drawn.

/// FNV-1a, 64 bits (Fowler, Noll, Vo): a stable hash of a name.
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// One SplitMix64 output for state `z` (the state advances by the golden gamma).
pub(crate) fn splitmix64(z: u64) -> u64 {
    let mut z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The random word of parameter `name` of worksheet `sheet` for team `seed`.
pub(crate) fn word(seed: u64, sheet: &str, name: &str) -> u64 {
    let key = fnv1a(sheet.as_bytes()) ^ fnv1a(name.as_bytes()).rotate_left(17);
    // Two rounds: the first mixes the seed into the key, the second whitens the result.
    splitmix64(splitmix64(seed ^ key))
}

/// An index in `0..n` from a random word, by Lemire's multiply-shift (integer only, so
/// the same on every machine). `n` must be at least 1.
pub(crate) fn index(word: u64, n: u64) -> u64 {
    ((u128::from(word) * u128::from(n)) >> 64) as u64
}

/// A number in [0, 1) from a random word: its top 53 bits, exactly.
pub(crate) fn unit_interval(word: u64) -> f64 {
    (word >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference() {
        // The first outputs of SplitMix64 seeded with 0 (the C reference of Vigna,
        // prng.di.unimi.it/splitmix64.c: next() adds the gamma, then mixes).
        let mut state = 0u64;
        let mut next = || {
            let out = splitmix64(state);
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            out
        };
        assert_eq!(next(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(next(), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(next(), 0x06c4_5d18_8009_454f);
    }

    #[test]
    fn fnv1a_matches_the_reference() {
        // FNV-1a 64 test vectors (isthe.com/chongo/tech/comp/fnv).
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn indices_stay_in_range() {
        for w in [0, 1, u64::MAX, u64::MAX / 2, 12345] {
            assert!(index(w, 7) < 7);
            assert!((0.0..1.0).contains(&unit_interval(w)));
        }
        assert_eq!(index(u64::MAX, 1), 0);
    }
}
