//! The planning task MADDPG learns: a robot drives from its pose to its desired position Dp
//! within one HFC iteration, without touching obstacles, walls or other robots.
//!
//! **Observation** (layout version [`OBS_LAYOUT_VERSION`], in this order, every value scaled
//! to about [−1, 1]):
//! 1. `3` — Dp relative to the robot: its unit direction (x, y; zero at Dp) and its distance
//!    clipped to `goal_clip` and divided by it;
//! 2. `2` — the robot's own velocity (its command of the previous tick) / `max_speed`;
//! 3. `rays` — a ring of range readings: ray k points at angle 2πk/rays from +x and reads the
//!    free distance from the body's surface to the nearest wall, obstacle or other robot
//!    (`Map::ray_distance`, parry2d ray casts), divided by `ray_range` and clipped to [0, 1];
//! 4. `5 × neighbours` — the nearest `neighbours` other robots by centre distance (ties by
//!    slot): `[present, dx, dy, vx, vy]` with `present` = 1 when the robot is within
//!    `neighbour_range`, its position relative to ours / `neighbour_range` and its velocity as
//!    observed between the last two ticks / `max_speed`; absent or farther robots give zeros.
//!
//! **Action**: the actor's 2-D tanh output a ∈ [−1, 1]² is turned into a velocity by the
//! policy's [`ActionMode`]: `absolute` (the default) commands a·max_speed, `residual` commands
//! max_speed·(unit(Dp − pose) + a), so a = 0 drives straight at Dp and the actor learns only
//! the deviation from it. Two optional bounds shape the command before the clamps: within
//! `lateral_radius` of Dp its part perpendicular to the direction to Dp shrinks with the
//! distance (short trips cannot sidestep far), and `max_turn` cuts its angle to Dp (with
//! `turn_back` to the line through Dp, so backing off stays possible). Either way the
//! velocity's length is clamped to `max_speed` and to what reaches Dp this tick (no
//! overshoot), then passed through the same contact-free slide as the baseline planners
//! (`planner::slide_move`: move as far as free, slide the rest along the surface met) —
//! [`command_velocity`].
//!
//! **Reward** per robot and tick ([`RewardConfig`]): `progress` × the decrease of the distance
//! to Dp, − `path` × the distance it moved, − `contact` when its move stopped at a contact,
//! − `time` while it has not arrived, and `arrival` added on the tick it first comes within `arrive_radius` of Dp. Episodes last one
//! iteration (`world.ticks_per_iteration` ticks) and end by time limit only, which is a
//! truncation, not a terminal state: transitions are stored with done = 0, so the TD target
//! bootstraps from the real next observation (the observation holds no clock, so its value
//! does not depend on the time left).
//!
//! Invariants: [`observe_into`] is a pure function of its inputs, sums in a fixed order and
//! allocates nothing once its scratch has grown, so the same tick gives bit-identical
//! observations in the simulator, in a robot process and in training. Every policy file stores
//! the [`ObservationSpec`] (action mode included) and the layout version it was trained with;
//! loading checks both. Every place a policy acts turns its action into a move through
//! [`action_velocity`] with the spec's mode, so an actor drives the same everywhere.

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::error::{MaddpgError, Result};
use crate::planner::{PlannerInput, SLIDE_SLACK, slide_move};
use crate::world::map::Map;

/// Version of the observation layout above. Bump it whenever the order, scaling or meaning
/// of any observation value changes: policies of another version are refused.
pub const OBS_LAYOUT_VERSION: u32 = 1;

/// Values of the Dp entry: direction x, y, distance.
const GOAL_WIDTH: usize = 3;
/// Values per neighbour entry: present, dx, dy, vx, vy.
const NEIGHBOUR_WIDTH: usize = 5;

/// The parameters of the observation (stored with every policy).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObservationSpec {
    /// Range readings in the ring around the robot. Range 1..=64. Default 16.
    pub rays: usize,
    /// Largest free distance a ray reports, metres (readings are divided by it). Range
    /// (0, 100]. Default 3.
    pub ray_range: f32,
    /// Nearest other robots observed. Range 0..=16. Default 3.
    pub neighbours: usize,
    /// Robots farther than this (centre to centre) count as absent, metres. Range (0, 100].
    /// Default 4.
    pub neighbour_range: f32,
    /// Dp relative to the robot is clipped to this length, metres. Range (0, 100]. Default 5.
    pub goal_clip: f32,
    /// Whether the action's move is also checked against the other robots extrapolated one
    /// tick along their observed velocities ([`command_velocity_filtered`]). Part of the
    /// action, not of the observation's values, but stored here so that every policy file
    /// says how its actions were turned into moves in training. Default false (the policies
    /// of before this field).
    pub safety_filter: bool,
    /// How the actor's action becomes a velocity ([`ActionMode`], [`action_velocity`]). Like
    /// `safety_filter`, part of the action, stored here so that every policy file says how
    /// its actions were turned into moves. Default `absolute` (the policies of before this
    /// field; left out of the serialized spec when absolute, so older configs and policy files
    /// serialize as they did).
    #[serde(skip_serializing_if = "ActionMode::is_absolute")]
    pub action: ActionMode,
    /// Largest angle between a commanded move and the direction to Dp, degrees
    /// ([`action_velocity`]): a command beyond it keeps its component toward Dp and has its
    /// sideways part cut to this angle; a command pointing away from Dp stops the robot.
    /// Bounds the detour an action can ask for (the slide along a surface met is not
    /// bounded). Range [0, 90]; 0 = no limit (default: the policies of before this field;
    /// left out of the serialized spec when 0); 90 removes only the backward part.
    #[serde(skip_serializing_if = "is_zero")]
    pub max_turn: f32,
    /// With `max_turn`, whether a command pointing away from Dp keeps its part away from Dp
    /// (the robot backs off) instead of stopping the robot: the sideways part is then cut to
    /// `max_turn` from the line through Dp, forward or backward. Default false (the
    /// policies of before this field; left out of the serialized spec when false).
    #[serde(skip_serializing_if = "is_false")]
    pub turn_back: bool,
    /// Within this distance of Dp, metres, the sideways part of a command (perpendicular to
    /// the direction to Dp) is scaled by distance / `lateral_radius` ([`action_velocity`]):
    /// the nearer Dp, the less a command can sidestep, while braking and backing off stay
    /// free. Bounds the detour of short trips, whose sidesteps are a large part of the trip
    /// (BENCHMARKS.md, "The residual action and a turn limit"). Range [0, 100]; 0 = no
    /// scaling (default: the policies of before this field; left out of the serialized spec
    /// when 0).
    #[serde(skip_serializing_if = "is_zero")]
    pub lateral_radius: f32,
}

/// How an action a ∈ [−1, 1]² becomes a velocity before the clamps and the slide
/// ([`action_velocity`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ActionMode {
    /// a·max_speed: the actor commands the velocity itself, so driving straight at Dp must be
    /// learned (the policies of before the residual mode).
    #[default]
    Absolute,
    /// max_speed·(unit(Dp − pose) + a): a residual on driving straight at Dp, so a = 0 is the
    /// `straight` planner and the actor learns only the deviation near obstacles and robots.
    Residual,
}

impl ActionMode {
    /// Whether this is the default mode (serde leaves it out of a serialized spec).
    pub fn is_absolute(&self) -> bool {
        *self == ActionMode::Absolute
    }
}

impl Default for ObservationSpec {
    fn default() -> Self {
        Self {
            rays: 16,
            ray_range: 3.0,
            neighbours: 3,
            neighbour_range: 4.0,
            goal_clip: 5.0,
            safety_filter: false,
            action: ActionMode::Absolute,
            max_turn: 0.0,
            turn_back: false,
            lateral_radius: 0.0,
        }
    }
}

fn bad(key: &'static str, reason: String) -> MaddpgError {
    MaddpgError::InvalidConfig { key, reason }
}

fn positive(key: &'static str, v: f32, hi: f32) -> Result<()> {
    if v.is_finite() && v > 0.0 && v <= hi {
        Ok(())
    } else {
        Err(bad(key, format!("{v} is outside (0, {hi}]")))
    }
}

impl ObservationSpec {
    /// Length of one robot's observation.
    pub fn obs_dim(&self) -> usize {
        GOAL_WIDTH + 2 + self.rays + NEIGHBOUR_WIDTH * self.neighbours
    }

    /// Checks every field's range; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if !(1..=64).contains(&self.rays) {
            return Err(bad("rays", format!("{} is outside 1..=64", self.rays)));
        }
        if self.neighbours > 16 {
            return Err(bad(
                "neighbours",
                format!("{} is outside 0..=16", self.neighbours),
            ));
        }
        positive("ray_range", self.ray_range, 100.0)?;
        positive("neighbour_range", self.neighbour_range, 100.0)?;
        positive("goal_clip", self.goal_clip, 100.0)?;
        in_range("max_turn", self.max_turn, 90.0)?;
        in_range("lateral_radius", self.lateral_radius, 100.0)
    }

    /// The unit direction of ray `k`.
    pub fn ray_direction(&self, k: usize) -> Vec2 {
        let a = std::f32::consts::TAU * k as f32 / self.rays as f32;
        Vec2::new(a.cos(), a.sin())
    }
}

/// The reward of the planning task (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Reward per metre of progress toward Dp (negative when moving away). Range [0, 100].
    /// Default 1.
    pub progress: f32,
    /// Penalty for a move that stopped at a contact. Range [0, 100]. Default 0.5.
    pub contact: f32,
    /// Penalty per metre moved. With γ < 1 a detour's progress is almost all paid back when
    /// the robot turns toward Dp again, so `progress` alone barely charges a detour; this
    /// charges every metre, the path ratio's numerator. Range [0, 100]. Default 0 (the
    /// rewards of before this field; left out of the serialized config when 0, so older
    /// configs and policy files serialize as they did).
    #[serde(skip_serializing_if = "is_zero")]
    pub path: f32,
    /// Penalty per tick before arrival. Range [0, 10]. Default 0.01.
    pub time: f32,
    /// Bonus on the tick the robot first arrives. Range [0, 100]. Default 1.
    pub arrival: f32,
    /// Distance to Dp that counts as arrived, metres. Range (0, 10]. Default 0.1.
    pub arrive_radius: f32,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            progress: 1.0,
            contact: 0.5,
            path: 0.0,
            time: 0.01,
            arrival: 1.0,
            arrive_radius: 0.1,
        }
    }
}

fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

fn is_false(v: &bool) -> bool {
    !*v
}

fn in_range(key: &'static str, v: f32, hi: f32) -> Result<()> {
    if v.is_finite() && (0.0..=hi).contains(&v) {
        Ok(())
    } else {
        Err(bad(key, format!("{v} is outside [0, {hi}]")))
    }
}

impl RewardConfig {
    /// Checks every field's range; the error names the field.
    pub fn validate(&self) -> Result<()> {
        in_range("progress", self.progress, 100.0)?;
        in_range("contact", self.contact, 100.0)?;
        in_range("path", self.path, 100.0)?;
        in_range("time", self.time, 10.0)?;
        in_range("arrival", self.arrival, 100.0)?;
        positive("arrive_radius", self.arrive_radius, 10.0)
    }
}

/// What one robot sees at a tick: everything [`observe_into`] reads.
#[derive(Debug, Clone, Copy)]
pub struct ObsView<'a> {
    /// The robot's accepted pose.
    pub pose: Vec2,
    /// Its velocity command of the previous tick.
    pub velocity: Vec2,
    /// Its desired position.
    pub dp: Vec2,
    /// Every robot's body centre at this tick, its own included.
    pub bodies: &'a [Vec2],
    /// Each body's velocity as observed between the previous tick and this one (zero when
    /// unknown).
    pub body_velocities: BodyVelocities<'a>,
    /// The static map.
    pub map: &'a Map,
    /// Robot body radius, metres.
    pub radius: f32,
    /// Speed limit, m/s.
    pub max_speed: f32,
}

/// The other robots' velocities as an observation reads them.
#[derive(Debug, Clone, Copy)]
pub enum BodyVelocities<'a> {
    /// One per body, in the order of the bodies; may be shorter (missing = zero).
    Given(&'a [Vec2]),
    /// Observed between the snapshot `prev` and the bodies now, `dt` apart: body j's
    /// velocity is the one [`observed_velocities`] gives it (the same float), computed only
    /// for the bodies the observation reads — the nearest few, not all N of every robot's
    /// tick (BENCHMARKS.md, "In-process cost per robot-tick").
    Between {
        /// The bodies of the previous snapshot.
        prev: &'a [Vec2],
        /// The time between the two snapshots, seconds.
        dt: f32,
    },
}

impl BodyVelocities<'_> {
    /// Body `j`'s velocity, `now` being the bodies of this snapshot.
    pub fn get(&self, now: &[Vec2], j: usize) -> Vec2 {
        match *self {
            BodyVelocities::Given(v) => v.get(j).copied().unwrap_or(Vec2::ZERO),
            BodyVelocities::Between { prev, dt } => {
                if prev.len() != now.len() || dt <= 0.0 {
                    return Vec2::ZERO;
                }
                match (now.get(j), prev.get(j)) {
                    (Some(&n), Some(&p)) => (n - p) / dt,
                    _ => Vec2::ZERO,
                }
            }
        }
    }
}

/// Reusable buffers of [`observe_into`].
#[derive(Debug, Clone, Default)]
pub struct ObsScratch {
    order: Vec<(f32, usize)>,
    /// The robots within `neighbour_range` (squared distance, slot), in slot order.
    candidates: Vec<(f32, usize)>,
    near: crate::world::map::Surroundings,
    /// `spec.ray_direction(k)` for every ray, computed once (the same values).
    directions: Vec<Vec2>,
}

impl ObsScratch {
    /// The slots of the robots the last [`observe_into`] with `spec` wrote as neighbours, in
    /// the order of the observation's neighbour entries: `spec.neighbours` entries, `None`
    /// where the entry is absent (its "present" flag 0). Reads what `observe_into` chose; it
    /// computes nothing of the observation.
    pub fn neighbour_slots(&self, spec: &ObservationSpec) -> impl Iterator<Item = Option<usize>> {
        let range2 = spec.neighbour_range * spec.neighbour_range;
        (0..spec.neighbours).map(move |n| match self.order.get(n) {
            Some(&(d2, j)) if d2 <= range2 => Some(j),
            _ => None,
        })
    }
}

/// Writes the observation of `view` into `out` (cleared first; `spec.obs_dim()` values).
pub fn observe_into(
    spec: &ObservationSpec,
    view: &ObsView<'_>,
    scratch: &mut ObsScratch,
    out: &mut Vec<f32>,
) {
    out.clear();
    let p = view.pose;
    let speed = view.max_speed.max(f32::MIN_POSITIVE);
    let to_goal = view.dp - p;
    let dist = to_goal.length();
    let dir = to_goal.normalize_or_zero();
    out.extend_from_slice(&[dir.x, dir.y, dist.min(spec.goal_clip) / spec.goal_clip]);
    let v = view.velocity / speed;
    out.extend_from_slice(&[v.x, v.y]);
    let r = view.radius;
    // What the rays can reach, gathered once: the rays then cost what is near, not N.
    let reach = spec.ray_range + r;
    // The neighbour search's candidates come out of the same pass over the robots.
    let range2 = spec.neighbour_range * spec.neighbour_range;
    let keep = spec.neighbours;
    view.map.surroundings_and_near(
        p,
        reach,
        view.bodies,
        r,
        &mut scratch.near,
        if keep > 0 { range2 } else { -1.0 },
        &mut scratch.candidates,
    );
    if scratch.directions.len() != spec.rays {
        scratch.directions = (0..spec.rays).map(|k| spec.ray_direction(k)).collect();
    }
    for k in 0..spec.rays {
        let d = view
            .map
            .ray_distance_in(&scratch.near, p, scratch.directions[k], reach, r);
        out.push(((d - r) / spec.ray_range).clamp(0.0, 1.0));
    }
    // The nearest `neighbours` robots within range, by (squared distance, slot): kept sorted
    // in a list of at most that many while the robots in range (`candidates`, in slot order)
    // are visited, so a robot goes after every kept one it ties with. The same list a sort of
    // every robot in range by that order would begin with, without sorting them all.
    let order = &mut scratch.order;
    order.clear();
    if keep > 0 {
        let before = |a: &(f32, usize), b: &(f32, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        for &entry in &scratch.candidates {
            let full = order.len() == keep;
            if full && order.last().is_none_or(|last| before(&entry, last).is_ge()) {
                continue;
            }
            if full {
                order.pop();
            }
            let at = order.partition_point(|e| before(e, &entry).is_le());
            order.insert(at, entry);
        }
    }
    for n in 0..spec.neighbours {
        match scratch.order.get(n) {
            Some(&(d2, j)) if d2 <= range2 => {
                let rel = (view.bodies[j] - p) / spec.neighbour_range;
                let vel = view.body_velocities.get(view.bodies, j) / speed;
                out.extend_from_slice(&[1.0, rel.x, rel.y, vel.x, vel.y]);
            }
            _ => out.extend_from_slice(&[0.0; NEIGHBOUR_WIDTH]),
        }
    }
}

/// The velocity an action commands under `spec.action` (see the module doc): a·max_speed
/// (absolute) or max_speed·(unit(dp − pose) + a) (residual; unit(0) = 0); with
/// `spec.lateral_radius` > 0 and |dp − pose| below it, its part perpendicular to
/// unit(dp − pose) scaled by |dp − pose| / `lateral_radius`; with `spec.max_turn` > 0 its
/// angle to unit(dp − pose) cut to `max_turn` (the component toward Dp kept, none when
/// negative, or — with `spec.turn_back` — its angle to the line through Dp cut, the component
/// along it kept in either sign); no longer than `max_speed` nor than what reaches `dp` from
/// `pose` in one tick of `dt`. A non-finite action commands standing still in either mode.
pub fn action_velocity(
    spec: &ObservationSpec,
    action: [f32; 2],
    pose: Vec2,
    dp: Vec2,
    max_speed: f32,
    dt: f32,
) -> Vec2 {
    let a = Vec2::new(action[0], action[1]);
    if !a.is_finite() {
        return Vec2::ZERO;
    }
    let to_goal = dp - pose;
    let reach = to_goal.length() / dt.max(f32::MIN_POSITIVE);
    let u = to_goal.normalize_or_zero();
    let mut v = match spec.action {
        ActionMode::Absolute => a * max_speed,
        ActionMode::Residual => (u + a) * max_speed,
    };
    // Farther than the radius the command is left as it is, bit for bit.
    let dist = to_goal.length();
    if spec.lateral_radius > 0.0 && dist < spec.lateral_radius {
        let along = v.dot(u);
        let side = v - u * along;
        v = u * along + side * (dist / spec.lateral_radius);
    }
    if spec.max_turn > 0.0 {
        let along = if spec.turn_back {
            v.dot(u)
        } else {
            v.dot(u).max(0.0)
        };
        let side = v - u * v.dot(u);
        let limit = if spec.max_turn >= 90.0 {
            f32::INFINITY
        } else {
            along.abs() * spec.max_turn.to_radians().tan()
        };
        v = u * along + side.clamp_length_max(limit);
    }
    v.clamp_length_max(max_speed).clamp_length_max(reach)
}

/// [`action_velocity`] of `action` for the robot `input` describes, before any slide.
fn input_velocity(spec: &ObservationSpec, action: [f32; 2], input: &PlannerInput<'_>) -> Vec2 {
    action_velocity(
        spec,
        action,
        input.pose,
        input.dp,
        input.max_speed,
        input.dt,
    )
}

/// The velocity command of an action for the robot `input` describes: [`action_velocity`]
/// under `spec`, then the contact-free slide of the baseline planners, so the command never
/// drives into what the robot sees at this tick.
pub fn command_velocity(
    action: [f32; 2],
    input: &PlannerInput<'_>,
    spec: &ObservationSpec,
) -> Vec2 {
    let v = input_velocity(spec, action, input);
    slide_move(input, v * input.dt) / input.dt
}

/// Margin of [`command_velocity_observed`]'s reach test, metres: far above f32 rounding of
/// a move's length (a command's length exceeds `max_speed` by at most an ulp or two), far
/// below a body's size.
const GATHERED_SLACK: f32 = 0.01;

/// [`command_velocity_filtered`] for the robot whose observation [`observe_into`] has just
/// built into `obs` from `input`'s pose and bodies: the same velocity, bit for bit. Without
/// the safety filter the slide ([`slide_move`]) gathers the bodies within its reach, at most
/// `2·max_speed·dt + 2·radius` (+ its slack) of the pose; when that lies inside what the rays
/// gathered, it gathers them from the rays' list (the same bodies, in the same order, with
/// the same distance floats) instead of from every robot — one scan of all N fewer per robot
/// and tick (BENCHMARKS.md, "In-process cost per robot-tick").
pub fn command_velocity_observed(
    action: [f32; 2],
    input: &PlannerInput<'_>,
    spec: &ObservationSpec,
    body_velocities: &[Vec2],
    scratch: &mut FilterScratch,
    obs: &ObsScratch,
) -> Vec2 {
    let near = &obs.near;
    let slide_reach = 2.0 * input.max_speed * input.dt + 2.0 * input.radius + SLIDE_SLACK;
    let inside = slide_reach.is_finite()
        && slide_reach + GATHERED_SLACK <= near.body_limit()
        && near.origin() == input.pose;
    if spec.safety_filter || !inside {
        return command_velocity_filtered(action, input, spec, body_velocities, scratch);
    }
    let narrowed = PlannerInput {
        bodies: near.bodies(),
        ..*input
    };
    command_velocity(action, &narrowed, spec)
}

/// Reusable buffer of [`command_velocity_filtered`].
#[derive(Debug, Clone, Default)]
pub struct FilterScratch {
    bodies: Vec<Vec2>,
}

/// The velocity command of an action under `spec`: [`command_velocity`], and with
/// `spec.safety_filter` the same slide against the other robots both where they are and where
/// they will be after one more tick at the velocity observed between the last two ticks
/// (`body_velocities`, same order as `input.bodies`; missing = standing still). The world
/// moves robots one after another against the poses as they stand, so a robot that keeps its
/// velocity ends exactly at its extrapolated position: a move that stays clear of both is
/// clear of it whatever the order. A robot that turns, brakes or starts can still be met.
pub fn command_velocity_filtered(
    action: [f32; 2],
    input: &PlannerInput<'_>,
    spec: &ObservationSpec,
    body_velocities: &[Vec2],
    scratch: &mut FilterScratch,
) -> Vec2 {
    if !spec.safety_filter {
        return command_velocity(action, input, spec);
    }
    let v = input_velocity(spec, action, input);
    let b = &mut scratch.bodies;
    b.clear();
    b.extend_from_slice(input.bodies);
    for (j, &p) in input.bodies.iter().enumerate() {
        let vel = body_velocities.get(j).copied().unwrap_or(Vec2::ZERO);
        // Our own body (at our pose) and robots standing still add nothing.
        if (p - input.pose).length_squared() < 1e-12 || vel.length_squared() < 1e-12 {
            continue;
        }
        let ahead = p + vel * input.dt;
        if ahead.is_finite() {
            b.push(ahead);
        }
    }
    let ext = PlannerInput {
        bodies: b,
        ..*input
    };
    slide_move(&ext, v * input.dt) / input.dt
}

/// Each body's velocity between two snapshots `dt` apart (zero when `prev` does not match).
pub fn observed_velocities(prev: &[Vec2], now: &[Vec2], dt: f32, out: &mut Vec<Vec2>) {
    out.clear();
    if prev.len() != now.len() || dt <= 0.0 {
        out.resize(now.len(), Vec2::ZERO);
        return;
    }
    out.extend(now.iter().zip(prev).map(|(n, p)| (*n - *p) / dt));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::map::{Obstacle, ObstacleShape};

    fn map() -> Map {
        Map::new(
            10.0,
            10.0,
            vec![Obstacle {
                center: Vec2::new(5.0, 2.0),
                shape: ObstacleShape::Disc { radius: 1.0 },
            }],
        )
    }

    #[test]
    fn layout_has_documented_order_and_scaling() {
        let spec = ObservationSpec {
            rays: 4,
            ..Default::default()
        };
        assert_eq!(spec.obs_dim(), 5 + 4 + 15);
        let m = map();
        let bodies = [
            Vec2::new(2.0, 2.0),
            Vec2::new(2.0, 4.0),
            Vec2::new(9.0, 9.0),
        ];
        let vels = [Vec2::ZERO, Vec2::new(2.0, 0.0), Vec2::ZERO];
        let view = ObsView {
            pose: bodies[0],
            velocity: Vec2::new(0.0, -4.0),
            dp: Vec2::new(12.0, 2.0),
            bodies: &bodies,
            body_velocities: BodyVelocities::Given(&vels),
            map: &m,
            radius: 0.25,
            max_speed: 4.0,
        };
        let mut out = Vec::new();
        observe_into(&spec, &view, &mut ObsScratch::default(), &mut out);
        assert_eq!(out.len(), spec.obs_dim());
        // Dp 10 m east: direction (1, 0), distance clipped to 5 m → 1. Own velocity (0, −1).
        assert_eq!(&out[..5], &[1.0, 0.0, 1.0, 0.0, -1.0]);
        // Ray 0 (east): obstacle surface at x = 4, body surface at 2.25 → 1.75 m free.
        assert!((out[5] - 1.75 / 3.0).abs() < 1e-4, "{}", out[5]);
        // Ray 1 (north): the robot at (2, 4), surface at 3.75 → 1.5 m free.
        assert!((out[6] - 1.5 / 3.0).abs() < 1e-4, "{}", out[6]);
        // Ray 2 (west): wall at x = 0 → 1.75 m. Ray 3 (south): wall at y = 0 → 1.75 m.
        assert!((out[7] - 1.75 / 3.0).abs() < 1e-4);
        assert!((out[8] - 1.75 / 3.0).abs() < 1e-4);
        // Nearest neighbour: (2, 4), 2 m north, moving east at half speed.
        assert_eq!(&out[9..14], &[1.0, 0.0, 0.5, 0.5, 0.0]);
        // The robot at (9, 9) is farther than 4 m: absent; the third slot is empty.
        assert_eq!(&out[14..], &[0.0; 10]);
        // Pure: the same view gives the same bits.
        let mut again = Vec::new();
        observe_into(&spec, &view, &mut ObsScratch::default(), &mut again);
        assert_eq!(
            out.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            again.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn observed_command_is_the_filtered_command_bit_for_bit() {
        let m = map();
        let spec = ObservationSpec::default();
        // A dense pack (spacing 0.55 m: discs 0.05 m apart) around robots near the obstacle
        // and the walls, plus robots beyond the rays' reach; moves in every direction and at
        // speeds up to one whose slide reach exceeds what the rays gather (the fallback).
        let mut bodies = Vec::new();
        for j in 0..12 {
            for i in 0..12 {
                bodies.push(Vec2::new(0.3 + i as f32 * 0.55, 3.3 + j as f32 * 0.55));
            }
        }
        bodies.push(Vec2::new(9.5, 0.5));
        let (mut obs, mut out) = (ObsScratch::default(), Vec::new());
        let (mut f1, mut f2) = (FilterScratch::default(), FilterScratch::default());
        let mut moved = 0;
        for (k, &pose) in bodies.iter().enumerate().step_by(7) {
            for (speed, dt) in [(1.0, 0.1), (4.0, 0.1), (2.0, 0.5), (20.0, 0.1)] {
                let input = PlannerInput {
                    pose,
                    velocity: Vec2::ZERO,
                    dp: pose + Vec2::from_angle(k as f32) * 3.0,
                    bodies: &bodies,
                    map: &m,
                    radius: 0.25,
                    max_speed: speed,
                    dt,
                    new_goal: false,
                };
                let view = ObsView {
                    pose,
                    velocity: Vec2::ZERO,
                    dp: input.dp,
                    bodies: &bodies,
                    body_velocities: BodyVelocities::Given(&[]),
                    map: &m,
                    radius: 0.25,
                    max_speed: speed,
                };
                observe_into(&spec, &view, &mut obs, &mut out);
                for a in 0..8 {
                    let action = [(a as f32 * 0.8).cos(), (a as f32 * 0.8).sin()];
                    let want = command_velocity_filtered(action, &input, &spec, &[], &mut f1);
                    let got = command_velocity_observed(action, &input, &spec, &[], &mut f2, &obs);
                    assert_eq!(
                        [got.x.to_bits(), got.y.to_bits()],
                        [want.x.to_bits(), want.y.to_bits()],
                        "{pose} {speed} {dt} {action:?}"
                    );
                    moved += usize::from(want.length() > 0.0);
                }
            }
        }
        assert!(moved > 100, "most commands move: {moved}");
    }

    #[test]
    fn neighbours_are_the_nearest_by_distance_then_slot() {
        let m = map();
        // A ring of robots at equal distances (ties), others nearer and farther, some out of
        // range, in a shuffled slot order.
        let p = Vec2::new(5.0, 7.0);
        let mut bodies = vec![p];
        for k in 0..40u32 {
            let a = (k * 37 % 40) as f32 * 0.157;
            let d = [1.0, 2.0, 1.0, 3.5, 0.5, 2.0, 5.0, 1.0][(k % 8) as usize];
            bodies.push(p + Vec2::new(a.cos(), a.sin()) * d);
            if k % 5 == 0 {
                bodies.push(p + Vec2::new(d, 0.0)); // exact ties in distance
            }
        }
        let vels: Vec<Vec2> = (0..bodies.len())
            .map(|j| Vec2::new(j as f32, 0.0))
            .collect();
        for neighbours in [0, 1, 3, 7, 16] {
            let spec = ObservationSpec {
                neighbours,
                ..Default::default()
            };
            let view = ObsView {
                pose: p,
                velocity: Vec2::ZERO,
                dp: Vec2::new(1.0, 1.0),
                bodies: &bodies,
                body_velocities: BodyVelocities::Given(&vels),
                map: &m,
                radius: 0.25,
                max_speed: 4.0,
            };
            let mut out = Vec::new();
            observe_into(&spec, &view, &mut ObsScratch::default(), &mut out);
            // The reference: every robot in range sorted by (distance², slot).
            let range2 = spec.neighbour_range * spec.neighbour_range;
            let mut all: Vec<(f32, usize)> = bodies
                .iter()
                .enumerate()
                .map(|(j, &b)| ((b - p).length_squared(), j))
                .filter(|&(d2, _)| d2 >= 1e-12 && d2 <= range2)
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let start = spec.obs_dim() - NEIGHBOUR_WIDTH * neighbours;
            for n in 0..neighbours {
                let got = &out[start + n * NEIGHBOUR_WIDTH..start + (n + 1) * NEIGHBOUR_WIDTH];
                let (_, j) = all[n];
                assert_eq!(got[0], 1.0);
                assert_eq!(got[3] * 4.0, j as f32, "neighbour {n} of {neighbours}");
            }
        }
    }

    #[test]
    fn velocities_between_snapshots_are_the_observed_velocities() {
        let m = map();
        let spec = ObservationSpec::default();
        let now: Vec<Vec2> = (0..30)
            .map(|j| Vec2::new(1.0 + (j as f32 * 0.77) % 8.0, 4.0 + (j as f32 * 0.31) % 5.0))
            .collect();
        let prev: Vec<Vec2> = now
            .iter()
            .enumerate()
            .map(|(j, &b)| b - Vec2::new((j as f32).sin(), (j as f32 * 0.3).cos()) * 0.37)
            .collect();
        for (prev, dt) in [(&prev[..], 0.1), (&prev[..3], 0.1), (&prev[..], 0.0)] {
            let mut vels = Vec::new();
            observed_velocities(prev, &now, dt, &mut vels);
            for (k, &pose) in now.iter().enumerate() {
                let view = |body_velocities| ObsView {
                    pose,
                    velocity: Vec2::ZERO,
                    dp: Vec2::new(5.0, 5.0),
                    bodies: &now,
                    body_velocities,
                    map: &m,
                    radius: 0.25,
                    max_speed: 4.0,
                };
                let (mut a, mut b) = (Vec::new(), Vec::new());
                let given = view(BodyVelocities::Given(&vels));
                observe_into(&spec, &given, &mut ObsScratch::default(), &mut a);
                let between = view(BodyVelocities::Between { prev, dt });
                observe_into(&spec, &between, &mut ObsScratch::default(), &mut b);
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&a),
                    bits(&b),
                    "robot {k}, dt {dt}, {} prev",
                    prev.len()
                );
                assert_eq!(vels.len(), now.len());
                for (j, want) in vels.iter().enumerate() {
                    let v = between.body_velocities.get(&now, j);
                    assert_eq!(
                        [v.x.to_bits(), v.y.to_bits()],
                        [want.x.to_bits(), want.y.to_bits()]
                    );
                }
            }
        }
    }

    #[test]
    fn action_is_bounded_and_never_overshoots() {
        let p = Vec2::ZERO;
        for mode in [ActionMode::Absolute, ActionMode::Residual] {
            let mode = &ObservationSpec {
                action: mode,
                ..Default::default()
            };
            let v = action_velocity(mode, [1.0, 1.0], p, Vec2::new(10.0, 10.0), 4.0, 0.1);
            assert!((v.length() - 4.0).abs() < 1e-5, "{mode:?} {v}");
            let v = action_velocity(mode, [1.0, 0.0], p, Vec2::new(0.1, 0.0), 4.0, 0.1);
            assert!((v.length() - 1.0).abs() < 1e-5, "{mode:?} {v}");
            assert_eq!(
                action_velocity(mode, [f32::NAN, 0.0], p, Vec2::X, 4.0, 0.1),
                Vec2::ZERO
            );
            // At Dp nothing moves the robot away from it.
            let v = action_velocity(mode, [0.7, -0.3], Vec2::X, Vec2::X, 4.0, 0.1);
            assert_eq!(v, Vec2::ZERO, "{mode:?}");
        }
    }

    #[test]
    fn residual_action_is_a_deviation_from_straight() {
        let (p, dp) = (Vec2::new(1.0, 1.0), Vec2::new(1.0, 9.0));
        let res = ObservationSpec {
            action: ActionMode::Residual,
            ..Default::default()
        };
        let r = |a| action_velocity(&res, a, p, dp, 4.0, 0.1);
        // a = 0 drives straight at Dp at full speed; in absolute mode it stands still.
        assert_eq!(r([0.0, 0.0]), Vec2::new(0.0, 4.0));
        assert_eq!(
            action_velocity(&ObservationSpec::default(), [0.0, 0.0], p, dp, 4.0, 0.1),
            Vec2::ZERO
        );
        // A sideways residual turns the move and keeps it at max_speed.
        let v = r([1.0, 0.0]);
        assert!(
            (v.length() - 4.0).abs() < 1e-5 && v.x > 0.0 && v.y > 0.0,
            "{v}"
        );
        assert!(
            (v.x - v.y).abs() < 1e-5,
            "45° between Dp and the residual: {v}"
        );
        // The opposite of Dp's direction stops the robot; half of it halves the speed.
        assert_eq!(r([0.0, -1.0]), Vec2::ZERO);
        assert!((r([0.0, -0.5]) - Vec2::new(0.0, 2.0)).length() < 1e-6);
        // The straight planner's own command equals the residual mode's a = 0.
        let m = map();
        let bodies = [p];
        let input = PlannerInput {
            pose: p,
            velocity: Vec2::ZERO,
            dp,
            bodies: &bodies,
            map: &m,
            radius: 0.25,
            max_speed: 4.0,
            dt: 0.1,
            new_goal: false,
        };
        let spec = ObservationSpec {
            action: ActionMode::Residual,
            ..Default::default()
        };
        let mut f = FilterScratch::default();
        let got = command_velocity_filtered([0.0, 0.0], &input, &spec, &[], &mut f);
        let mut straight = crate::planner::straight::Straight;
        let want = crate::planner::Planner::velocity(&mut straight, &input);
        assert!(
            (got - want).length() < 1e-5,
            "{got} against straight's {want}"
        );
    }

    #[test]
    fn max_turn_bounds_the_angle_to_dp_and_never_backs_up() {
        let (p, dp) = (Vec2::ZERO, Vec2::new(10.0, 0.0));
        for action in [ActionMode::Absolute, ActionMode::Residual] {
            let spec = |max_turn| ObservationSpec {
                action,
                max_turn,
                ..Default::default()
            };
            for k in 0..16 {
                let a = Vec2::from_angle(k as f32 * 0.39) * 0.9;
                let free = action_velocity(&spec(0.0), a.into(), p, dp, 4.0, 0.1);
                let cut = action_velocity(&spec(30.0), a.into(), p, dp, 4.0, 0.1);
                assert!(cut.x >= 0.0, "{action:?} {a}: never away from Dp: {cut}");
                let angle = cut.y.abs().atan2(cut.x).to_degrees();
                assert!(cut == Vec2::ZERO || angle <= 30.0 + 1e-3, "{angle}");
                // The cut never takes from the part toward Dp (the speed clamp may add to it).
                assert!(cut.x >= free.x.max(0.0) - 1e-4, "{free} {cut}");
                // 90° changes only commands that point away from Dp.
                let only_back = action_velocity(&spec(90.0), a.into(), p, dp, 4.0, 0.1);
                if free.x >= 0.0 {
                    assert_eq!(only_back, free);
                } else {
                    assert!(
                        only_back.x == 0.0 && only_back.y * free.y >= 0.0,
                        "{only_back}"
                    );
                }
            }
        }
        let bad = ObservationSpec {
            max_turn: 91.0,
            ..Default::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(MaddpgError::InvalidConfig {
                key: "max_turn",
                ..
            })
        ));
    }

    #[test]
    fn turn_back_backs_off_within_the_angle() {
        let (p, dp) = (Vec2::ZERO, Vec2::new(10.0, 0.0));
        let spec = |turn_back| ObservationSpec {
            max_turn: 45.0,
            turn_back,
            ..Default::default()
        };
        for k in 0..16 {
            let a = Vec2::from_angle(k as f32 * 0.39 + 0.05) * 0.9;
            let free = action_velocity(&ObservationSpec::default(), a.into(), p, dp, 4.0, 0.1);
            let old = action_velocity(&spec(false), a.into(), p, dp, 4.0, 0.1);
            let back = action_velocity(&spec(true), a.into(), p, dp, 4.0, 0.1);
            // Toward Dp both cut alike; away from Dp the old limit stops, turn_back backs off.
            if free.x >= 0.0 {
                assert_eq!(back, old, "{a}");
            } else {
                assert_eq!(old, Vec2::ZERO, "{a}");
                assert_eq!(back.x, free.x, "keeps its part away from Dp: {a}");
            }
            assert!(
                back.y.abs() <= back.x.abs() + 1e-4,
                "45° to the line: {back}"
            );
        }
    }

    #[test]
    fn lateral_radius_shrinks_sidesteps_near_dp_only() {
        let p = Vec2::ZERO;
        let spec = ObservationSpec {
            lateral_radius: 1.0,
            ..Default::default()
        };
        let off = ObservationSpec::default();
        let a = [0.3, 0.8];
        // Farther than the radius nothing changes.
        let far = Vec2::new(2.0, 0.0);
        assert_eq!(
            action_velocity(&spec, a, p, far, 4.0, 0.1),
            action_velocity(&off, a, p, far, 4.0, 0.1)
        );
        // At a quarter of the radius the sideways part is a quarter, the part toward Dp kept.
        let near = Vec2::new(0.25, 0.0);
        let v = action_velocity(&spec, a, p, near, 4.0, 0.01);
        assert!((v - Vec2::new(1.2, 0.8)).length() < 1e-5, "{v}");
        // Braking and backing off stay free: a command straight away from Dp is unchanged.
        let back = [-0.5, 0.0];
        assert_eq!(
            action_velocity(&spec, back, p, near, 4.0, 0.1),
            action_velocity(&off, back, p, near, 4.0, 0.1)
        );
        let bad = ObservationSpec {
            lateral_radius: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(MaddpgError::InvalidConfig {
                key: "lateral_radius",
                ..
            })
        ));
    }

    #[test]
    fn action_mode_is_stored_only_when_residual() {
        let old = ObservationSpec::default();
        let json = serde_json::to_string(&old).unwrap();
        assert!(
            !json.contains("action")
                && !json.contains("max_turn")
                && !json.contains("turn_back")
                && !json.contains("lateral_radius"),
            "{json}"
        );
        let back: ObservationSpec = serde_json::from_str(&json).unwrap();
        assert_eq!(back.action, ActionMode::Absolute);
        let res = ObservationSpec {
            action: ActionMode::Residual,
            ..Default::default()
        };
        let json = serde_json::to_string(&res).unwrap();
        assert!(json.contains(r#""action":"residual""#), "{json}");
        assert_eq!(serde_json::from_str::<ObservationSpec>(&json).unwrap(), res);
        let bad = json.replace("residual", "sideways");
        let err = serde_json::from_str::<ObservationSpec>(&bad).unwrap_err();
        assert!(err.to_string().contains("sideways"), "{err}");
    }

    #[test]
    fn command_slides_instead_of_driving_into_a_wall() {
        let m = map();
        let bodies = [Vec2::new(9.5, 5.0)];
        let input = PlannerInput {
            pose: bodies[0],
            velocity: Vec2::ZERO,
            dp: Vec2::new(12.0, 7.0),
            bodies: &bodies,
            map: &m,
            radius: 0.25,
            max_speed: 4.0,
            dt: 0.1,
            new_goal: true,
        };
        let v = command_velocity([1.0, 1.0], &input, &ObservationSpec::default());
        let end = input.pose + v * 0.1;
        assert!(m.is_free(end, 0.25, 0.0), "{end}");
        assert!(v.y > 1.0, "slides north along the wall: {v}");
    }

    #[test]
    fn specs_are_checked() {
        ObservationSpec::default().validate().unwrap();
        RewardConfig::default().validate().unwrap();
        let s = ObservationSpec {
            rays: 0,
            ..Default::default()
        };
        assert!(matches!(
            s.validate(),
            Err(MaddpgError::InvalidConfig { key: "rays", .. })
        ));
        let r = RewardConfig {
            arrive_radius: f32::NAN,
            ..Default::default()
        };
        assert!(matches!(
            r.validate(),
            Err(MaddpgError::InvalidConfig {
                key: "arrive_radius",
                ..
            })
        ));
    }
}
