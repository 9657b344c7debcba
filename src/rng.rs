//! Named random streams. Every random draw in tenon comes from a [`Stream`] derived from
//! (master seed, stage, name, index), so work split across threads draws the same numbers
//! whichever thread runs it. Sampling is our own code: rand's distributions may change output
//! between minor releases, ChaCha's output may not.

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

/// The blake3 `derive_key` context; changing it changes every result, so it carries a version.
const KEY_CONTEXT: &str = "tenon 2026-12 rng stream v1";

/// One independent ChaCha8 stream.
#[derive(Clone, Debug)]
pub struct Stream {
    rng: ChaCha8Rng,
}

impl Stream {
    /// The stream for `index` of `name` in `stage`, under `seed`.
    pub fn derive(seed: u64, stage: &str, name: &str, index: u64) -> Stream {
        let mut material = Vec::with_capacity(32 + stage.len() + name.len());
        material.extend_from_slice(&seed.to_le_bytes());
        for part in [stage, name] {
            material.extend_from_slice(&(part.len() as u64).to_le_bytes());
            material.extend_from_slice(part.as_bytes());
        }
        material.extend_from_slice(&index.to_le_bytes());
        let key = blake3::derive_key(KEY_CONTEXT, &material);
        Stream { rng: ChaCha8Rng::from_seed(key) }
    }

    /// 64 raw bits.
    pub fn next_u64(&mut self) -> u64 {
        self.rng.next_u64()
    }

    /// Uniform on [0, 1) with 53 bits of resolution.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform on [low, high).
    pub fn uniform_in(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.uniform()
    }

    /// Uniform integer in [0, n), unbiased (Lemire's multiply-and-reject). `n` must be > 0.
    pub fn below(&mut self, n: u32) -> u32 {
        assert!(n > 0, "below(0) has no values");
        let n = u64::from(n);
        let threshold = (u64::MAX - n + 1) % n;
        loop {
            let product = u128::from(self.next_u64()) * u128::from(n);
            if (product as u64) >= threshold {
                return (product >> 64) as u32;
            }
        }
    }

    /// True with probability `p`.
    pub fn bernoulli(&mut self, p: f64) -> bool {
        self.uniform() < p
    }

    /// Index drawn with probability proportional to `weights` (non-negative, positive sum).
    pub fn weighted(&mut self, weights: &[f64]) -> usize {
        let total: f64 = weights.iter().sum();
        let mut target = self.uniform() * total;
        for (i, w) in weights.iter().enumerate() {
            if target < *w {
                return i;
            }
            target -= w;
        }
        weights.iter().rposition(|w| *w > 0.0).expect("weights need a positive entry")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference outputs: a bump of rand_chacha, rand_core or blake3 that moves them fails here.
    #[test]
    fn streams_are_pinned() {
        let mut s = Stream::derive(42, "learn", "robust", 7);
        let got: Vec<u64> = (0..3).map(|_| s.next_u64()).collect();
        assert_eq!(got, PINNED_U64);
        let mut s = Stream::derive(42, "learn", "robust", 7);
        assert_eq!(s.uniform().to_bits(), PINNED_UNIFORM_BITS);
        let mut s = Stream::derive(1, "eval", "theta", 0);
        let draws: Vec<u32> = (0..8).map(|_| s.below(6)).collect();
        assert_eq!(draws, PINNED_BELOW6);
    }

    /// ChaCha8 itself, independent of our key derivation (the crate's own reference value).
    #[test]
    fn chacha8_reference_vector() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        assert_eq!(rng.next_u64(), 0xae90bfb5395d5ba1);
    }

    #[test]
    fn streams_differ_by_every_part() {
        let first = |seed, stage, name, index| Stream::derive(seed, stage, name, index).next_u64();
        let base = first(1, "a", "b", 0);
        assert_ne!(base, first(2, "a", "b", 0));
        assert_ne!(base, first(1, "b", "b", 0));
        assert_ne!(base, first(1, "a", "c", 0));
        assert_ne!(base, first(1, "a", "b", 1));
        // Length prefixes keep ("ab", "") and ("a", "b") apart.
        assert_ne!(first(1, "ab", "", 0), first(1, "a", "b", 0));
    }

    #[test]
    fn below_is_in_range_and_roughly_uniform() {
        let mut s = Stream::derive(3, "t", "t", 0);
        let mut counts = [0u32; 5];
        for _ in 0..50_000 {
            counts[s.below(5) as usize] += 1;
        }
        for c in counts {
            assert!((9_500..10_500).contains(&c), "{counts:?}");
        }
    }

    const PINNED_U64: [u64; 3] = [7268450509331508409, 10010132666586662146, 14493644344178980111];
    const PINNED_UNIFORM_BITS: u64 = 4600769716118424970;
    const PINNED_BELOW6: [u32; 8] = [3, 2, 5, 4, 1, 4, 1, 4];
}
