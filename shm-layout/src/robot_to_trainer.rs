//! What a robot sends the trainer: one experience transition per tick.
//!
//! Observations are fixed-size arrays of [`OBS_MAX`] floats of which the first `obs_len` are
//! meaningful; the rest are 0. The observation's meaning is the planner's business, not this
//! crate's.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::header::Header;

/// Capacity of [`Transition::obs`] and [`Transition::next_obs`], in floats.
pub const OBS_MAX: usize = 64;

/// One transition `(obs, action, reward, next_obs, done)` of one robot.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Pod, Zeroable)]
#[type_name("hfc.Transition.v5")]
pub struct Transition {
    /// `robot_id` is the robot's id; `generation` its process generation.
    pub header: Header,
    /// World tick at which `obs` was observed.
    pub tick: u64,
    /// Iteration of that tick.
    pub iteration: u32,
    /// Number of meaningful floats in `obs` and `next_obs` (at most [`OBS_MAX`]).
    pub obs_len: u16,
    /// 1 if `next_obs` is terminal (the TD target must not bootstrap from it).
    pub done: u8,
    /// Always 0.
    pub _pad0: u8,
    /// Observation before the action.
    pub obs: [f32; OBS_MAX],
    /// Observation after the action.
    pub next_obs: [f32; OBS_MAX],
    /// Action taken (planner output).
    pub action: [f32; 2],
    /// Reward received for the action.
    pub reward: f32,
    /// Version of the actor weights the robot acted with ([`PolicyWeights::version`](crate::PolicyWeights::version),
    /// saturated to `u32::MAX`); 0 = the policy it started
    /// with. The trainer reports it, so a test can see which weights reached which robot.
    pub policy_version: u32,
}

impl Default for Transition {
    fn default() -> Self {
        Self {
            header: Header::default(),
            tick: 0,
            iteration: 0,
            obs_len: 0,
            done: 0,
            _pad0: 0,
            obs: [0.0; OBS_MAX],
            next_obs: [0.0; OBS_MAX],
            action: [0.0; 2],
            reward: 0.0,
            policy_version: 0,
        }
    }
}

const _: () = assert!(OBS_MAX <= u16::MAX as usize);
const _: () = assert!(size_of::<Transition>() == 576);
const _: () = assert!(align_of::<Transition>() == 8);

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::offset_of;

    #[test]
    fn transition_field_offsets_are_pinned() {
        assert_eq!(offset_of!(Transition, header), 0);
        assert_eq!(offset_of!(Transition, tick), 32);
        assert_eq!(offset_of!(Transition, iteration), 40);
        assert_eq!(offset_of!(Transition, obs_len), 44);
        assert_eq!(offset_of!(Transition, done), 46);
        assert_eq!(offset_of!(Transition, _pad0), 47);
        assert_eq!(offset_of!(Transition, obs), 48);
        assert_eq!(offset_of!(Transition, next_obs), 48 + 4 * OBS_MAX);
        assert_eq!(offset_of!(Transition, action), 48 + 8 * OBS_MAX);
        assert_eq!(offset_of!(Transition, reward), 56 + 8 * OBS_MAX);
        assert_eq!(offset_of!(Transition, policy_version), 60 + 8 * OBS_MAX);
    }
}
