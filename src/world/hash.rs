//! `trajectory_hash`: FNV-1a (64 bit) over the bit patterns of the target's and every robot's
//! position at every tick, in slot order. Both the in-process loop and the world process feed
//! it identically, so equal hashes mean bit-identical trajectories.

use glam::Vec2;

/// A running FNV-1a hash of positions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TrajectoryHash(pub u64);

impl Default for TrajectoryHash {
    fn default() -> Self {
        TrajectoryHash(0xcbf2_9ce4_8422_2325)
    }
}

impl TrajectoryHash {
    /// Mix in one position.
    pub fn push(&mut self, p: Vec2) {
        for v in [p.x, p.y] {
            for b in v.to_bits().to_le_bytes() {
                self.0 ^= b as u64;
                self.0 = self.0.wrapping_mul(0x0000_0100_0000_01B3);
            }
        }
    }

    /// The hash as 16 hex digits.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}
