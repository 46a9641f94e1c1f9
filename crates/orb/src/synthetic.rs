//! Reproducible pseudo-random descriptors for tests and benchmarks (behind the `synthetic`
//! feature): xorshift64*, fast and the same numbers on every platform.

use crate::Descriptor;

/// A xorshift64* generator of descriptors.
#[derive(Debug, Clone)]
pub struct DescriptorRng(u64);

impl DescriptorRng {
    /// A generator from `seed`; a zero seed gives only zeros.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// A random descriptor (four draws, little-endian).
    pub fn descriptor(&mut self) -> Descriptor {
        let mut d = [0u8; 32];
        for c in d.chunks_exact_mut(8) {
            c.copy_from_slice(&self.next_u64().to_le_bytes());
        }
        d
    }

    /// `centre` with `bits` random bits flipped (possibly the same bit twice).
    pub fn near(&mut self, centre: &Descriptor, bits: usize) -> Descriptor {
        let mut d = *centre;
        for _ in 0..bits {
            let b = (self.next_u64() % 256) as usize;
            d[b / 8] ^= 1 << (b % 8);
        }
        d
    }
}
