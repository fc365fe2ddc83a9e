//! Conversions between the library's types and the shared-memory layouts. Floats are copied
//! as they are (f32 to f32), so both sides compute with identical bits.

use glam::Vec2;
use hfc_core::tick_gate::TickView;
use hfc_core::world::map::{Map, Obstacle, ObstacleShape};
use hfc_core::world::{Slot, World, WorldTick};
use hfc_record::messages::{TargetMsg, TargetPointMsg};
use shm_layout::world_to_robot::{OBSTACLE_BOX, OBSTACLE_DISC};

/// The library's world tick as its shared-memory layout: the user header's fields (its
/// `header` is filled by the caller) and the `[RobotSlot]` slice, one slot per robot.
pub fn tick_to_shm(
    t: &WorldTick,
    out: &mut shm_layout::WorldTick,
    slots: &mut Vec<shm_layout::RobotSlot>,
) {
    out.tick = t.tick;
    out.iteration = t.iteration;
    out.tick_in_iteration = t.tick_in_iteration;
    out.robot_count = t.slots.len() as u32;
    out.captured = t.captured as u8;
    out.done = t.done as u8;
    out._pad = [0; 2];
    slots.clear();
    slots.extend(t.slots.iter().map(|src| shm_layout::RobotSlot {
        pose: src.pose.to_array(),
        fitness: src.fitness,
        generation: src.generation,
        alive: src.alive as u8,
        lost: (!src.alive) as u8,
        _pad: [0; 2],
    }));
}

/// The shared-memory world tick (user header and slots) as the library's type.
pub fn tick_from_shm(t: &shm_layout::WorldTick, slots: &[shm_layout::RobotSlot]) -> WorldTick {
    let mut out = WorldTick {
        iteration: 0,
        tick: 0,
        tick_in_iteration: 0,
        slots: Vec::with_capacity(slots.len()),
        captured: false,
        done: false,
    };
    tick_from_shm_into(t, slots, &mut out);
    out
}

/// [`tick_from_shm`] into `out`, reusing its slots' allocation (a robot converts every tick).
pub fn tick_from_shm_into(
    t: &shm_layout::WorldTick,
    slots: &[shm_layout::RobotSlot],
    out: &mut WorldTick,
) {
    out.iteration = t.iteration;
    out.tick = t.tick;
    out.tick_in_iteration = t.tick_in_iteration;
    out.slots.clear();
    out.slots.extend(slots.iter().map(|s| Slot {
        pose: Vec2::from(s.pose),
        fitness: s.fitness,
        alive: s.alive != 0,
        generation: s.generation,
    }));
    out.captured = t.captured != 0;
    out.done = t.done != 0;
}

/// The world's targets at tick `tick` of iteration `iteration` as the shared-memory target
/// message (its `header` is filled by the caller): the one in focus, and every one with its
/// capture. A world has at most [`shm_layout::MAX_TARGETS`] targets (the config's bound).
pub fn targets_to_shm(world: &World, tick: u64, iteration: u32) -> shm_layout::TargetState {
    let mut out = shm_layout::TargetState {
        tick,
        iteration,
        position: world.target_position().to_array(),
        focus: world.target_focus() as u32,
        ..shm_layout::TargetState::default()
    };
    for (k, (p, capture)) in world
        .target_points()
        .take(shm_layout::MAX_TARGETS)
        .enumerate()
    {
        out.target_count += 1;
        out.positions[k] = p.to_array();
        if let Some(i) = capture {
            out.captured |= 1 << k;
            out.capture_iteration[k] = i;
        }
    }
    out
}

/// The shared-memory target message as a recording's target message (what the recorder
/// writes for the same tick). A count beyond [`shm_layout::MAX_TARGETS`] is cut to it; one
/// target (or none) leaves `targets` empty, as the recorder does.
pub fn target_msg_from_shm(t: &shm_layout::TargetState) -> TargetMsg {
    let k = (t.target_count as usize).min(shm_layout::MAX_TARGETS);
    let targets = if k > 1 {
        (0..k)
            .map(|i| TargetPointMsg {
                position: Vec2::from(t.positions[i]),
                capture_iteration: (t.capture_iteration[i] != 0).then_some(t.capture_iteration[i]),
            })
            .collect()
    } else {
        Vec::new()
    };
    TargetMsg {
        tick: t.tick,
        iteration: t.iteration,
        position: Vec2::from(t.position),
        targets,
    }
}

/// The gate's view of a world tick published by process `sender`; `world` is the world's
/// size (a slot's pose lies inside it).
pub fn tick_view(
    t: &shm_layout::WorldTick,
    slots: &[shm_layout::RobotSlot],
    sender: Option<u32>,
    world: Vec2,
) -> TickView {
    TickView {
        layout_version: t.header.layout_version,
        sender_id: t.header.robot_id,
        generation: t.header.generation,
        tick: t.tick,
        iteration: t.iteration,
        tick_in_iteration: t.tick_in_iteration,
        robot_count: t.robot_count,
        captured: t.captured,
        done: t.done,
        slots_well_formed: slots_well_formed(t, slots, world),
        sender,
    }
}

/// The tick's slots hold what a world sends: exactly `robot_count` of them, finite poses
/// inside the world, a fitness that is a number, and 0/1 flags that agree (alive is not lost).
pub fn slots_well_formed(
    t: &shm_layout::WorldTick,
    slots: &[shm_layout::RobotSlot],
    world: Vec2,
) -> bool {
    slots.len() == t.robot_count as usize
        && slots.iter().all(|s| {
            let p = Vec2::from(s.pose);
            p.is_finite()
                && p.x >= 0.0
                && p.y >= 0.0
                && p.x <= world.x
                && p.y <= world.y
                && !s.fitness.is_nan()
                && s.alive <= 1
                && s.lost == 1 - s.alive
        })
}

/// The map's obstacles as the shared-memory slice.
pub fn obstacles_to_shm(map: &Map) -> Vec<shm_layout::Obstacle> {
    map.obstacles
        .iter()
        .map(|o| match o.shape {
            ObstacleShape::Disc { radius } => shm_layout::Obstacle {
                kind: OBSTACLE_DISC,
                _pad: [0; 3],
                center: o.center.to_array(),
                size: [radius, 0.0],
            },
            ObstacleShape::Box { half_extents } => shm_layout::Obstacle {
                kind: OBSTACLE_BOX,
                _pad: [0; 3],
                center: o.center.to_array(),
                size: half_extents,
            },
        })
        .collect()
}

/// The shared-memory map as the library's type; None for an unknown obstacle kind or
/// non-finite numbers.
pub fn map_from_shm(info: &shm_layout::MapInfo, obstacles: &[shm_layout::Obstacle]) -> Option<Map> {
    let mut out = Vec::with_capacity(obstacles.len());
    for o in obstacles {
        let center = Vec2::from(o.center);
        if !center.is_finite() || !o.size.iter().all(|v| v.is_finite()) {
            return None;
        }
        let shape = match o.kind {
            OBSTACLE_DISC => ObstacleShape::Disc { radius: o.size[0] },
            OBSTACLE_BOX => ObstacleShape::Box {
                half_extents: o.size,
            },
            _ => return None,
        };
        out.push(Obstacle { center, shape });
    }
    (info.width.is_finite() && info.height.is_finite()).then_some(Map::new(
        info.width,
        info.height,
        out,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hfc_core::config::Config;

    #[test]
    fn targets_through_shared_memory_are_the_recorders_message() {
        for k in [1u32, 2, 3] {
            let mut cfg = Config {
                hunters: 8,
                ..Config::default()
            };
            cfg.target.count = k;
            let mut w = World::new(&cfg, 5).expect("world");
            for _ in 0..40 {
                let n = w.poses().len();
                w.step(&vec![None; n]);
            }
            let t = w.observe();
            let shm = targets_to_shm(&w, t.tick, t.iteration);
            assert_eq!(shm.target_count, k);
            assert_eq!(shm.positions[shm.focus as usize], shm.position);
            assert_eq!(
                target_msg_from_shm(&shm),
                TargetMsg::of_world(&w, t.tick, t.iteration),
                "{k} targets"
            );
            assert_eq!(
                target_msg_from_shm(&shm).targets.len(),
                if k > 1 { k as usize } else { 0 }
            );
        }
        // A rogue count is cut to the bound, never read past the arrays.
        let rogue = shm_layout::TargetState {
            target_count: u32::MAX,
            ..Default::default()
        };
        assert_eq!(
            target_msg_from_shm(&rogue).targets.len(),
            shm_layout::MAX_TARGETS
        );
    }

    #[test]
    fn tick_and_map_round_trip_bit_for_bit() {
        let cfg = Config::default();
        let w = World::new(&cfg, 11).expect("world");
        let t = w.observe();
        let (mut shm, mut slots) = (shm_layout::WorldTick::default(), Vec::new());
        tick_to_shm(&t, &mut shm, &mut slots);
        assert_eq!(slots.len(), cfg.hunters);
        assert_eq!(tick_from_shm(&shm, &slots), t);
        let info = shm_layout::MapInfo {
            width: w.map().width,
            height: w.map().height,
            obstacle_count: w.map().obstacles.len() as u32,
            ..Default::default()
        };
        let back = map_from_shm(&info, &obstacles_to_shm(w.map())).expect("map");
        assert_eq!(&back, w.map());
    }

    #[test]
    fn a_worlds_own_tick_is_well_formed_and_a_random_one_is_not() {
        let cfg = Config::default();
        let w = World::new(&cfg, 11).expect("world");
        let size = Vec2::new(cfg.world.width, cfg.world.height);
        let (mut shm, mut slots) = (shm_layout::WorldTick::default(), Vec::new());
        tick_to_shm(&w.observe(), &mut shm, &mut slots);
        assert!(slots_well_formed(&shm, &slots, size));
        assert!(!slots_well_formed(&shm, &slots[1..], size), "a slot short");
        slots[1].pose[0] = f32::NAN;
        assert!(!slots_well_formed(&shm, &slots, size));
        slots[1].pose[0] = 1.0;
        slots[2].alive = 1;
        slots[2].lost = 1;
        assert!(!slots_well_formed(&shm, &slots, size));
    }
}
