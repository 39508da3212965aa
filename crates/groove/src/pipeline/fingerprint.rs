//! The content hash of an evaluation batch: 64-bit FNV-1a over an explicit encoding of the
//! batch (every number by its bits, every string and list with its length, every variant by
//! a tag). It is computed by this code alone, not by `std::hash` (whose output may change
//! between Rust releases) nor from a JSON rendering (whose number formatting is a serializer's
//! choice), so a batch keeps its hash across builds and across machines. It detects a stored
//! batch or result that does not belong to the run replaying it; it is not a defence against
//! someone forging one.

/// FNV-1a, 64 bits.
pub(super) struct Fingerprint(u64);

impl Fingerprint {
    pub fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }

    pub fn bytes(&mut self, bytes: &[u8]) -> &mut Self {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        self
    }

    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.bytes(&v.to_le_bytes())
    }

    pub fn usize(&mut self, v: usize) -> &mut Self {
        self.u64(v as u64)
    }

    /// The bits of `v`: −0 and +0 differ, as they may in a result.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.u64(v.to_bits())
    }

    pub fn option_f64(&mut self, v: Option<f64>) -> &mut Self {
        match v {
            None => self.u64(0),
            Some(v) => self.u64(1).f64(v),
        }
    }

    pub fn str(&mut self, s: &str) -> &mut Self {
        self.usize(s.len()).bytes(s.as_bytes())
    }

    pub fn finish(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published FNV-1a 64 test vectors (Fowler, Noll, Vo: "FNV hash" test suite).
    #[test]
    fn it_is_fnv_1a_64() {
        assert_eq!(Fingerprint::new().finish(), 0xcbf2_9ce4_8422_2325);
        assert_eq!(
            Fingerprint::new().bytes(b"a").finish(),
            0xaf63_dc4c_8601_ec8c
        );
        assert_eq!(
            Fingerprint::new().bytes(b"foobar").finish(),
            0x8594_4171_f739_67e8
        );
    }

    #[test]
    fn the_encoding_separates_what_concatenation_would_merge() {
        let a = Fingerprint::new().str("ab").str("c").finish();
        let b = Fingerprint::new().str("a").str("bc").finish();
        assert_ne!(a, b);
        assert_ne!(
            Fingerprint::new().f64(0.0).finish(),
            Fingerprint::new().f64(-0.0).finish()
        );
        assert_ne!(
            Fingerprint::new().option_f64(None).finish(),
            Fingerprint::new().option_f64(Some(0.0)).finish()
        );
    }
}
