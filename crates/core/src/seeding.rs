//! One random stream per owner, all derived from the run's single `--seed`.
//!
//! The world (map, scenario, target, sensing, sensor faults) and every robot each own their own ChaCha
//! stream, seeded by a hash of `(seed, owner)`. No stream is shared between owners, so the
//! order in which owners run (one process, or many) never changes what any of them draws.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The random generator type used everywhere in the simulation.
pub type SimRng = ChaCha8Rng;

/// Who draws from a stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Owner {
    /// The random obstacle map.
    Map,
    /// The start positions of hunters and target.
    Scenario,
    /// The target's random walk.
    Target,
    /// Target `index`'s walk or flight in a hunt of several (index 0 is [`Owner::Target`]'s
    /// stream, so a single-target hunt draws exactly what it always drew).
    NthTarget { index: u32 },
    /// The start positions of targets 1.. of a hunt of several.
    OtherTargetStarts,
    /// The world's sensor noise and dropouts.
    Sensing,
    /// Which sensors fail for good, and when (drawn once when the world is built).
    Faults,
    /// Robot `id` in its `generation`-th incarnation (0 for the first start).
    Robot { id: u32, generation: u32 },
    /// The exploration noise of robot slot `id` at world tick `tick` while it trains online
    /// (`maddpg::exploration`): one short stream per tick, so a restarted robot draws what
    /// its predecessor would have.
    Exploration { id: u32, tick: u64 },
}

/// SplitMix64 finaliser: a well-mixed 64-bit hash step.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The stream of `owner` for run `seed`.
pub fn owner_rng(seed: u64, owner: Owner) -> SimRng {
    let (tag, a, b) = match owner {
        Owner::Map => (1u64, 0u64, 0u64),
        Owner::Scenario => (2, 0, 0),
        Owner::Target => (3, 0, 0),
        Owner::NthTarget { index } => (3, index as u64, 0),
        Owner::OtherTargetStarts => (7, 0, 0),
        Owner::Sensing => (4, 0, 0),
        Owner::Faults => (6, 0, 0),
        Owner::Robot { id, generation } => (5, id as u64, generation as u64),
        Owner::Exploration { id, tick } => (8, id as u64, tick),
    };
    let mut key = [0u8; 32];
    let mut h = mix(seed ^ mix(tag));
    for (i, chunk) in key.chunks_mut(8).enumerate() {
        h = mix(h ^ mix(a.wrapping_add(i as u64)) ^ mix(b.wrapping_mul(0x100_0000_01B3)));
        chunk.copy_from_slice(&h.to_le_bytes());
    }
    ChaCha8Rng::from_seed(key)
}

/// The exact position of a stream, for snapshots: restoring it continues the same draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RngState {
    pub seed: [u8; 32],
    pub stream: u64,
    pub word_pos: u128,
}

impl RngState {
    /// Capture where `rng` stands.
    pub fn capture(rng: &SimRng) -> RngState {
        RngState {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos(),
        }
    }
    /// A generator that continues exactly where the captured one stood.
    pub fn restore(&self) -> SimRng {
        let mut rng = ChaCha8Rng::from_seed(self.seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(self.word_pos);
        rng
    }
}

/// A standard normal draw (Box–Muller), so no extra distribution crate is needed.
pub fn standard_normal(rng: &mut SimRng) -> f32 {
    use rand::Rng;
    let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.random::<f64>();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn owners_get_distinct_streams_and_restore_exactly() {
        let mut a = owner_rng(
            7,
            Owner::Robot {
                id: 0,
                generation: 0,
            },
        );
        let mut b = owner_rng(
            7,
            Owner::Robot {
                id: 1,
                generation: 0,
            },
        );
        let mut c = owner_rng(
            7,
            Owner::Robot {
                id: 0,
                generation: 1,
            },
        );
        let (x, y, z): (u64, u64, u64) = (a.random(), b.random(), c.random());
        assert!(x != y && x != z && y != z);
        let state = RngState::capture(&a);
        let mut r = state.restore();
        assert_eq!(a.random::<u64>(), r.random::<u64>());
        assert_ne!(
            owner_rng(1, Owner::Target).random::<u64>(),
            owner_rng(2, Owner::Target).random::<u64>()
        );
    }
}
