//! Canonical bytes and digests. Everything that is hashed goes through [`encode`], so the
//! encoding (postcard 1.x, whose wire format is specified and stable) can be swapped in one place.

use serde::Serialize;

/// Bumped whenever the meaning or layout of a hashed record changes; part of every digest.
pub const FORMAT_VERSION: u32 = 1;

/// Canonical bytes of `value`: postcard of `(FORMAT_VERSION, value)`.
pub fn encode<T: Serialize + ?Sized>(value: &T) -> Vec<u8> {
    postcard::to_stdvec(&(FORMAT_VERSION, value)).expect("postcard cannot fail on plain data")
}

/// blake3 of the canonical bytes, as lowercase hex.
pub fn digest<T: Serialize + ?Sized>(value: &T) -> String {
    blake3::hash(&encode(value)).to_hex().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pins the wire format: a postcard or serde change that moves these bytes must fail here.
    #[test]
    fn encoding_is_pinned() {
        assert_eq!(encode(&(3u32, -0.5f64, "ab")), vec![1, 3, 0, 0, 0, 0, 0, 0, 224, 191, 2, 97, 98]);
        assert_eq!(digest(&7u64), blake3::hash(&[1, 7]).to_hex().to_string(), "digest is blake3 over (version, value)");
    }
}
