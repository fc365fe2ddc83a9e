//! The messages of a recording, one type per channel, as they are written and read.
//!
//! These are wire types: their field names are the recording format (version
//! [`super::FORMAT_VERSION`]) that other tools decode through the schemas in
//! [`super::schema`], so they change only together with that version. The per-tick ones
//! (world tick, robot states, target) are protobuf since format 2 ([`super::proto`], floats
//! bit for bit) and JSON in format 1, which is still read; the others are JSON, positions
//! `[x, y]` in metres, floats in the shortest text that reads back to the same `f32`. The
//! `Default` of a message is every field at its protobuf default (what a decoder starts from).

use glam::Vec2;
use hfc_core::hfc::Role;
use hfc_core::world::map::Obstacle;
use hfc_core::world::{Collisions, HuntSummary, World};
use serde::{Deserialize, Serialize};

/// `/hfc/map`: the static world, once at the start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapMsg {
    pub width: f32,
    pub height: f32,
    pub robot_radius: f32,
    pub target_radius: f32,
    pub capture_radius: f32,
    pub obstacles: Vec<Obstacle>,
}

/// `/hfc/scenario`: where the hunt started, before the target's first move (the paper's
/// Table 1 and Fig. 8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioMsg {
    pub hunters: Vec<Vec2>,
    pub target: Vec2,
}

/// One robot slot of a world tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SlotMsg {
    /// Accepted pose.
    pub pose: Vec2,
    /// Sensed fitness φ at that pose.
    pub fitness: f32,
    pub alive: bool,
    /// Generation the world accepts for the slot.
    pub generation: u32,
}

impl From<&hfc_core::world::Slot> for SlotMsg {
    fn from(s: &hfc_core::world::Slot) -> SlotMsg {
        SlotMsg {
            pose: s.pose,
            fitness: s.fitness,
            alive: s.alive,
            generation: s.generation,
        }
    }
}

/// `/hfc/world_tick`: what the world published at a tick (what the robots acted on).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WorldTickMsg {
    pub tick: u64,
    pub iteration: u32,
    pub tick_in_iteration: u32,
    pub captured: bool,
    pub done: bool,
    /// The slot whose robot reported the leader role at this tick, if any.
    pub leader: Option<usize>,
    pub slots: Vec<SlotMsg>,
}

/// One robot's decision at a tick, as it published it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DecisionMsg {
    pub id: usize,
    pub generation: u32,
    pub role: Role,
    /// Desired position Dp (after correction), if the robot had one.
    pub dp: Option<Vec2>,
    /// Commanded velocity, m/s.
    pub velocity: Vec2,
}

/// `/hfc/robot_state`: every robot's decision for a tick (robots that sent none are absent).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RobotStatesMsg {
    pub tick: u64,
    pub iteration: u32,
    pub robots: Vec<DecisionMsg>,
}

/// `/hfc/target`: the targets at a tick (never seen by the robots).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TargetMsg {
    pub tick: u64,
    pub iteration: u32,
    /// The target in focus: the only one, or with several the free target nearest to the
    /// live hunters' centroid (the last captured once all are).
    pub position: Vec2,
    /// With several targets (since format 3): every target, target 0 first. Empty for one
    /// target, whose position is `position` (and in recordings of formats 1 and 2).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub targets: Vec<TargetPointMsg>,
}

/// One target of a hunt of several, at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TargetPointMsg {
    /// Where it is (a captured target stays where it was caught).
    pub position: Vec2,
    /// The iteration it was captured in; None while it is free.
    pub capture_iteration: Option<u32>,
}

/// The world's targets as [`TargetMsg::targets`] holds them: every one when it has several,
/// none for a single target. Allocates nothing.
pub fn target_points_of(world: &World) -> impl Iterator<Item = TargetPointMsg> + '_ {
    let points = world.target_points();
    let several = points.len() > 1;
    points
        .filter(move |_| several)
        .map(|(position, capture_iteration)| TargetPointMsg {
            position,
            capture_iteration,
        })
}

impl TargetMsg {
    /// The world's targets at its current tick (`tick`, `iteration`): the message the
    /// recorder writes, and the one an observer rebuilds from the world's shared-memory
    /// target message.
    pub fn of_world(world: &World, tick: u64, iteration: u32) -> TargetMsg {
        let mut msg = TargetMsg {
            tick,
            iteration,
            position: world.target_position(),
            targets: Vec::new(),
        };
        msg.targets.extend(target_points_of(world));
        msg
    }

    /// Every target as (position, capture iteration): `targets`, or the one at `position`
    /// (whose capture the world tick and the summary say) for a single target.
    pub fn all(&self) -> Vec<TargetPointMsg> {
        if self.targets.is_empty() {
            vec![TargetPointMsg {
                position: self.position,
                capture_iteration: None,
            }]
        } else {
            self.targets.clone()
        }
    }
}

/// What happened, on `/hfc/events`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EventKind {
    /// The world started the hunt (tick 0) — the first event of every recording.
    HuntStarted,
    /// A robot missed `lost_after` deadlines and was marked lost.
    RobotLost,
    /// A robot process started again and registered a new generation.
    RobotRestarted,
    /// The world process restarted and resumed from its snapshot.
    WorldRestarted,
    /// The target was captured.
    Capture,
    /// The hunt ended (capture or iteration limit).
    HuntEnded,
}

/// `/hfc/events`: one event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventMsg {
    pub tick: u64,
    pub iteration: u32,
    pub kind: EventKind,
    /// The robot slot concerned, for robot events.
    pub robot: Option<usize>,
    /// The generation concerned (a restarted robot's new one, a restarted world's).
    pub generation: Option<u32>,
    /// Free text for people (e.g. where the target was caught).
    pub detail: String,
}

/// `/hfc/summary`: the hunt's summary as of `tick` — written at every iteration start (so a
/// recording cut short still says how far it got) and, with `final = true`, at the end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryMsg {
    pub tick: u64,
    #[serde(rename = "final")]
    pub is_final: bool,
    pub summary: HuntSummary,
}

impl SummaryMsg {
    /// The collision counts of the summary.
    pub fn collisions(&self) -> Collisions {
        self.summary.collisions
    }
}
