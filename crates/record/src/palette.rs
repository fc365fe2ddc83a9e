//! The colours every view of a hunt uses (figures, the Foxglove scene, the terminal view), so
//! a role has the same colour everywhere.

use hfc_core::hfc::Role;

/// Leader: red.
pub const LEADER: (u8, u8, u8) = (214, 39, 40);
/// Follower: blue.
pub const FOLLOWER: (u8, u8, u8) = (31, 119, 180);
/// Antagonist: green.
pub const ANTAGONIST: (u8, u8, u8) = (44, 160, 44);
/// No role (a strategy without roles, or not yet decided): grey.
pub const NO_ROLE: (u8, u8, u8) = (127, 127, 127);
/// A lost robot: black.
pub const LOST: (u8, u8, u8) = (20, 20, 20);
/// The target: purple.
pub const TARGET: (u8, u8, u8) = (148, 103, 189);
/// A captured target of a hunt of several: pale purple.
pub const TARGET_CAPTURED: (u8, u8, u8) = (205, 185, 225);
/// Obstacles: dark grey.
pub const OBSTACLE: (u8, u8, u8) = (90, 90, 90);

/// One colour per robot (paths of Figs. 10 and 13–16 when drawn per robot), cycling.
pub const ROBOTS: [(u8, u8, u8); 8] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (23, 190, 207),
];

/// One colour per target of a hunt of several (their paths in the figures), cycling;
/// target 0's is [`TARGET`].
pub const TARGETS: [(u8, u8, u8); 6] = [
    TARGET,
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
    (255, 127, 14),
];

/// The colour of target `k`.
pub fn target(k: usize) -> (u8, u8, u8) {
    TARGETS[k % TARGETS.len()]
}

/// The colour of a role.
pub fn role(r: Role) -> (u8, u8, u8) {
    match r {
        Role::Leader => LEADER,
        Role::Follower => FOLLOWER,
        Role::Antagonist => ANTAGONIST,
        Role::None => NO_ROLE,
    }
}

/// The colour of robot `i`.
pub fn robot(i: usize) -> (u8, u8, u8) {
    ROBOTS[i % ROBOTS.len()]
}
