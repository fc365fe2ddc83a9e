//! The seeded random generator of the MADDPG module and its exact, serializable position.
//!
//! Every random choice (weight init, minibatch indices) comes from a [`ChaCha8Rng`] built from
//! a `u64` seed — never from `thread_rng`. [`RngState`] captures seed, stream and word position,
//! so a restored generator continues with exactly the numbers the saved one would have drawn.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::error::{MaddpgError, Result};

/// Generator used for everything random in `maddpg`.
pub type MaddpgRng = ChaCha8Rng;

/// A generator seeded from `seed` on stream `stream` (different streams never overlap).
pub fn seeded_rng(seed: u64, stream: u64) -> MaddpgRng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Exact position of a [`MaddpgRng`]. Numbers are strings because JSON has no 128-bit integers.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RngState {
    /// The 32-byte ChaCha key, hex.
    pub seed_hex: String,
    /// Stream number.
    pub stream: u64,
    /// Position in 32-bit words, decimal.
    pub word_pos: String,
}

impl RngState {
    /// Captures `rng`'s position.
    pub fn capture(rng: &MaddpgRng) -> Self {
        let seed_hex = rng.get_seed().iter().map(|b| format!("{b:02x}")).collect();
        Self {
            seed_hex,
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    /// Rebuilds the generator at the captured position.
    pub fn restore(&self) -> Result<MaddpgRng> {
        let bad = |reason: &str| MaddpgError::InvalidLayout(format!("rng state: {reason}"));
        let hex = self.seed_hex.as_bytes();
        if hex.len() != 64 {
            return Err(bad("seed is not 64 hex digits"));
        }
        let mut seed = [0u8; 32];
        for (k, byte) in seed.iter_mut().enumerate() {
            let pair = std::str::from_utf8(&hex[2 * k..2 * k + 2]).map_err(|_| bad("seed"))?;
            *byte = u8::from_str_radix(pair, 16).map_err(|_| bad("seed is not hex"))?;
        }
        let word_pos: u128 = self
            .word_pos
            .parse()
            .map_err(|_| bad("word_pos is not a number"))?;
        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(word_pos);
        Ok(rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn restore_continues_the_sequence() {
        let mut a = seeded_rng(7, 3);
        for _ in 0..13 {
            let _: u32 = a.random();
        }
        let state = RngState::capture(&a);
        let json = serde_json::to_string(&state).unwrap();
        let mut b = serde_json::from_str::<RngState>(&json)
            .unwrap()
            .restore()
            .unwrap();
        for _ in 0..100 {
            assert_eq!(a.random::<u64>(), b.random::<u64>());
        }
        assert_ne!(
            seeded_rng(7, 0).random::<u64>(),
            seeded_rng(7, 1).random::<u64>()
        );
    }
}
