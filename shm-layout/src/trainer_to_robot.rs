//! What the trainer sends a robot: its actor's weights.
//!
//! Weights travel as an `[f32]` slice whose user header is [`PolicyWeights`]. Each robot has
//! its own service (the MADDPG actors are per agent), and the service keeps the newest sample
//! in its history so a (re)started robot gets the current weights at once.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;

/// User header of a weights sample (`[f32]` slice).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.PolicyWeights.v5")]
pub struct PolicyWeights {
    /// `robot_id` is the robot the weights are for; sender is the trainer.
    pub header: Header,
    /// Weights version, strictly increasing per robot; a robot ignores a version not newer than
    /// the one it runs.
    pub version: u64,
    /// Length of the weight slice in bytes (`4 * number of floats`).
    pub byte_len: u64,
    /// Version of the actor network's parameter layout (layer sizes and order). A robot refuses
    /// weights of a network layout it was not built for. Distinct from
    /// `header.layout_version`, which is the message layout.
    pub network_layout: u32,
    /// Always 0.
    pub _pad: u32,
}

const _: () = assert!(size_of::<PolicyWeights>() == 56);
const _: () = assert!(align_of::<PolicyWeights>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::offset_of;

    #[test]
    fn policy_weights_field_offsets_are_pinned() {
        assert_eq!(offset_of!(PolicyWeights, header), 0);
        assert_eq!(offset_of!(PolicyWeights, version), 32);
        assert_eq!(offset_of!(PolicyWeights, byte_len), 40);
        assert_eq!(offset_of!(PolicyWeights, network_layout), 48);
        assert_eq!(offset_of!(PolicyWeights, _pad), 52);
    }
}
