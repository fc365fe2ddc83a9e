//! `trajectory_hash`: FNV-1a (64 bit) over the bit patterns of the target's and every robot's
//! position at every tick, in slot order. Both the in-process loop and the world process feed
//! it identically, so equal hashes mean bit-identical trajectories. The hash function is the
//! project's one FNV-1a ([`crate::persist::fnv1a64_update`]), fed each float's little-endian
//! bit pattern.

use crate::persist::{FNV1A64_OFFSET_BASIS, fnv1a64_update};
use glam::Vec2;

/// A running FNV-1a hash of positions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TrajectoryHash(pub u64);

impl Default for TrajectoryHash {
    fn default() -> Self {
        TrajectoryHash(FNV1A64_OFFSET_BASIS)
    }
}

impl TrajectoryHash {
    /// Mix in one position.
    pub fn push(&mut self, p: Vec2) {
        for v in [p.x, p.y] {
            self.0 = fnv1a64_update(self.0, &v.to_bits().to_le_bytes());
        }
    }

    /// The hash as 16 hex digits.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}
