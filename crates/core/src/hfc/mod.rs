//! Hybrid Formation Control (HFC), section 3 of the paper: roles, the antagonist's search
//! (eqs (1)–(4), Algorithm 2), the followers' summoning and preying (eqs (5)–(8),
//! Algorithm 1), the leader's probe, and the correction of an inaccessible desired position.
//!
//! Every function here is pure: inputs in, a position or a role out. Randomness comes in as a
//! `&mut SimRng` owned by the robot that decides.

pub mod antagonist;
pub mod correction;
pub mod follower;
pub mod leader;
pub mod roles;

pub use correction::correct_desired_position;
pub use roles::{Role, assign_roles, assign_roles_with_readings};
