//! Content hashes shared by every layer: sha256 in hex, and the 16-hex-digit keys of cache units
//! and configurations.

use sha2::{Digest, Sha256};

/// Hex sha256 of bytes.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let mut h = Sha256::new();
    h.update(bytes);
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// A key: the first 16 hex digits of the sha256 of a JSON value's canonical text (object keys
/// sorted, as serde_json's map keeps them).
pub fn key_of(value: &serde_json::Value) -> String {
    sha256_hex(value.to_string().as_bytes())[..16].to_string()
}

/// Derives a sub-seed from a run seed and a name (objects, tasks, episodes), so that every part
/// of a run has its own reproducible random stream.
pub fn sub_seed(seed: u64, name: &str) -> u64 {
    name.bytes().fold(seed ^ 0xB0771E, |h, b| h.wrapping_mul(0x100000001B3).wrapping_add(b as u64))
}

#[cfg(test)]
mod tests {
    #[test]
    fn sha256_of_abc_is_the_reference_value() {
        assert_eq!(super::sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }
}
