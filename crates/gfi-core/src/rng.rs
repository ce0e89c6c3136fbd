//! Seeded randomness: every random draw in the workspace comes from a ChaCha8 stream derived
//! from one master seed, a stream name and an index. No global or thread RNG exists.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The random generator used everywhere.
pub type GfiRng = ChaCha8Rng;

/// SplitMix64 (Steele, Lea & Flood 2014), used only to expand seeds.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a hash of a stream name.
fn fnv1a(s: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in s.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    h
}

/// The generator for (`master`, `stream`, `index`): a ChaCha8 key expanded by SplitMix64 from
/// the three inputs. Distinct names or indices give independent streams; the same inputs give
/// the same bits on every platform and at every thread count.
pub fn stream(master: u64, name: &str, index: u64) -> GfiRng {
    let mut s = master ^ fnv1a(name).rotate_left(17) ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03);
    let mut seed = [0u8; 32];
    for chunk in seed.chunks_mut(8) {
        chunk.copy_from_slice(&splitmix64(&mut s).to_le_bytes());
    }
    ChaCha8Rng::from_seed(seed)
}

/// A uniform draw in [0, 1) with 53 random bits.
#[inline]
pub fn uniform01(rng: &mut GfiRng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A uniform draw in [lo, hi).
#[inline]
pub fn uniform(rng: &mut GfiRng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * uniform01(rng)
}

/// A standard normal draw (Box–Muller, one of the pair used).
#[inline]
pub fn standard_normal(rng: &mut GfiRng) -> f64 {
    let u1 = 1.0 - uniform01(rng); // (0, 1]
    let u2 = uniform01(rng);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// An index drawn with probability proportional to `weights[i]` (non-negative, not all 0).
pub fn weighted_index(rng: &mut GfiRng, weights: &[f64]) -> Option<usize> {
    let total: f64 = weights.iter().sum();
    if !(total > 0.0 && total.is_finite()) {
        return None;
    }
    let mut x = uniform01(rng) * total;
    for (i, w) in weights.iter().enumerate() {
        if x < *w {
            return Some(i);
        }
        x -= w;
    }
    weights.iter().rposition(|w| *w > 0.0)
}

/// The full state of a generator, to save and restore it bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    /// The 32-byte key.
    pub seed: [u8; 32],
    /// ChaCha stream number.
    pub stream: u64,
    /// Position in the stream, in 32-bit words (low and high halves).
    pub word_pos: [u64; 2],
}

impl RngState {
    /// Captures a generator.
    pub fn capture(rng: &GfiRng) -> Self {
        let w = rng.get_word_pos();
        Self {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos: [w as u64, (w >> 64) as u64],
        }
    }

    /// Rebuilds the generator.
    pub fn restore(&self) -> GfiRng {
        let mut r = ChaCha8Rng::from_seed(self.seed);
        r.set_stream(self.stream);
        r.set_word_pos(u128::from(self.word_pos[0]) | (u128::from(self.word_pos[1]) << 64));
        r
    }
}
