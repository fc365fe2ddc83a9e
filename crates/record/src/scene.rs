//! Foxglove's well-known `foxglove.SceneUpdate` (protobuf encoding; the messages, their field
//! numbers and their descriptor declared in [`super::foxglove`]), so a recording opens in
//! Foxglove's 3-D panel as a flat 2-D scene: the floor and obstacles once (entity `map`, kept
//! until replaced), then per tick (entity `hunt`) the robots coloured by role (black when
//! lost), their desired positions and the targets (captured ones pale).
//!
//! The update is the largest message of a tick (a dozen primitives, each five nested messages
//! of doubles), so it is written in one pass straight from the tick by a small writer that
//! back-patches length prefixes, with the field numbers of the declarations
//! (`foxglove::scene_entity::spheres`, …): prost's encoder computes every nested message's
//! length again at each level above it, and on this message that cost the recorder more than
//! its budget per tick (`swarm bench-record`; BENCHMARKS.md § Recording, "declared with
//! prost"). Invariant, checked by a test on random scenes: the bytes are exactly prost's
//! encoding of the same `foxglove::SceneUpdate`.

use super::foxglove as fg;
use super::messages::{DecisionMsg, MapMsg, TargetMsg, WorldTickMsg};
use super::pb_writer::Writer;
use crate::palette;
use hfc_core::hfc::Role;
use hfc_core::world::map::ObstacleShape;

/// The frame every entity is drawn in.
pub const FRAME: &str = "world";

/// A sphere or cube: centre, size along x/y/z and colour (RGBA in 0..1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prim {
    pub center: [f32; 3],
    pub size: [f32; 3],
    pub color: [f32; 4],
}

fn color(rgb: (u8, u8, u8), a: f32) -> [f32; 4] {
    [
        rgb.0 as f32 / 255.0,
        rgb.1 as f32 / 255.0,
        rgb.2 as f32 / 255.0,
        a,
    ]
}

fn prim(x: f32, y: f32, z: f32, size: (f32, f32, f32), color: [f32; 4]) -> Prim {
    Prim {
        center: [x, y, z],
        size: [size.0, size.1, size.2],
        color,
    }
}

/// The floor and the obstacles: (spheres, cubes).
pub fn map_prims(map: &MapMsg) -> (Vec<Prim>, Vec<Prim>) {
    let mut spheres = Vec::new();
    let mut cubes = vec![prim(
        map.width / 2.0,
        map.height / 2.0,
        -0.01,
        (map.width, map.height, 0.01),
        color((240, 240, 240), 1.0),
    )];
    for o in &map.obstacles {
        match o.shape {
            ObstacleShape::Disc { radius } => spheres.push(prim(
                o.center.x,
                o.center.y,
                0.0,
                (2.0 * radius, 2.0 * radius, 0.2),
                color(palette::OBSTACLE, 1.0),
            )),
            ObstacleShape::Box { half_extents } => cubes.push(prim(
                o.center.x,
                o.center.y,
                0.0,
                (2.0 * half_extents[0], 2.0 * half_extents[1], 0.2),
                color(palette::OBSTACLE, 1.0),
            )),
        }
    }
    (spheres, cubes)
}

/// The spheres of one tick: the robots (coloured by role, black when lost), their Dp and the
/// targets (every one of a hunt of several, the captured ones pale), in this order.
pub fn tick_spheres<'a>(
    map: &'a MapMsg,
    tick: &'a WorldTickMsg,
    decisions: &'a [DecisionMsg],
    target: &'a TargetMsg,
) -> impl Iterator<Item = Prim> + 'a {
    let d = 2.0 * map.robot_radius;
    let robots = tick.slots.iter().enumerate().flat_map(move |(i, s)| {
        let dec = decisions.iter().find(|x| x.id == i);
        let role = dec.map_or(Role::None, |x| x.role);
        let rgb = if s.alive {
            palette::role(role)
        } else {
            palette::LOST
        };
        let body = prim(s.pose.x, s.pose.y, 0.1, (d, d, d), color(rgb, 1.0));
        let dp = dec
            .and_then(|x| x.dp)
            .map(|dp| prim(dp.x, dp.y, 0.05, (0.15, 0.15, 0.05), color(rgb, 0.6)));
        std::iter::once(body).chain(dp)
    });
    let t = 2.0 * map.target_radius.max(0.1);
    // One target: at `position`; several: each, a captured one in its own colour.
    let one = target
        .targets
        .is_empty()
        .then_some((target.position, false));
    let several = target
        .targets
        .iter()
        .map(|p| (p.position, p.capture_iteration.is_some()));
    robots.chain(one.into_iter().chain(several).map(move |(p, captured)| {
        let rgb = if captured {
            palette::TARGET_CAPTURED
        } else {
            palette::TARGET
        };
        prim(p.x, p.y, 0.1, (t, t, t), color(rgb, 1.0))
    }))
}

// Cubes and spheres are written by one function: their fields must have the same numbers.
const _: () = assert!(
    fg::cube_primitive::pose == fg::sphere_primitive::pose
        && fg::cube_primitive::size == fg::sphere_primitive::size
        && fg::cube_primitive::color == fg::sphere_primitive::color
);

fn write_xyz(w: &mut Writer<'_>, field: u32, v: [f32; 3]) {
    w.message(field, |w| {
        w.double(fg::vector3::x, v[0] as f64);
        w.double(fg::vector3::y, v[1] as f64);
        w.double(fg::vector3::z, v[2] as f64);
    });
}

/// `foxglove.SpherePrimitive` / `foxglove.CubePrimitive` (same fields).
fn write_prim(w: &mut Writer<'_>, field: u32, p: &Prim) {
    w.message(field, |w| {
        w.message(fg::sphere_primitive::pose, |w| {
            write_xyz(w, fg::pose::position, p.center);
            // The identity orientation: x = y = z = 0 (defaults), w = 1.
            w.message(fg::pose::orientation, |w| w.double(fg::quaternion::w, 1.0));
        });
        write_xyz(w, fg::sphere_primitive::size, p.size);
        w.message(fg::sphere_primitive::color, |w| {
            w.double(fg::color::r, p.color[0] as f64);
            w.double(fg::color::g, p.color[1] as f64);
            w.double(fg::color::b, p.color[2] as f64);
            w.double(fg::color::a, p.color[3] as f64);
        });
    });
}

/// Append a `foxglove.SceneUpdate` that adds or replaces the entity `id` (stamped `ns`,
/// kept until replaced) made of these cubes and spheres.
pub fn write_update(
    buf: &mut Vec<u8>,
    id: &str,
    ns: u64,
    cubes: impl IntoIterator<Item = Prim>,
    spheres: impl IntoIterator<Item = Prim>,
) {
    Writer(buf).message(fg::scene_update::entities, |w| {
        w.message(fg::scene_entity::timestamp, |w| {
            w.uint(fg::timestamp::seconds, ns / 1_000_000_000);
            w.uint(fg::timestamp::nanos, ns % 1_000_000_000);
        });
        w.bytes(fg::scene_entity::frame_id, FRAME.as_bytes());
        w.bytes(fg::scene_entity::id, id.as_bytes());
        // Lifetime zero: kept until replaced.
        w.message(fg::scene_entity::lifetime, |_| {});
        for c in cubes {
            write_prim(w, fg::scene_entity::cubes, &c);
        }
        for s in spheres {
            write_prim(w, fg::scene_entity::spheres, &s);
        }
    });
}

/// Append the scene's `map` entity: the floor and the obstacles.
pub fn write_map(buf: &mut Vec<u8>, map: &MapMsg, ns: u64) {
    let (spheres, cubes) = map_prims(map);
    write_update(buf, "map", ns, cubes, spheres);
}

/// Append the scene's `hunt` entity at one tick: robots, their Dp and the target.
pub fn write_tick(
    buf: &mut Vec<u8>,
    map: &MapMsg,
    tick: &WorldTickMsg,
    decisions: &[DecisionMsg],
    target: &TargetMsg,
    ns: u64,
) {
    let spheres = tick_spheres(map, tick, decisions, target);
    write_update(buf, "hunt", ns, std::iter::empty(), spheres);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::SlotMsg;
    use crate::proto::Fields;
    use glam::Vec2;

    fn doubles(data: &[u8]) -> [f64; 4] {
        let mut out = [0.0; 4];
        for f in Fields::new(data) {
            let (n, v) = f.unwrap();
            out[n as usize - 1] = v.as_f64(n).unwrap();
        }
        out
    }

    /// Decodes the update with the field numbers of Foxglove's schema: (entity id, seconds,
    /// nanos, spheres as (centre, size, colour)).
    fn decode(data: &[u8]) -> (String, u64, u64, Vec<Prim>) {
        let mut fields = Fields::new(data);
        let (n, entity) = fields.next().unwrap().unwrap();
        assert_eq!(n, 2, "SceneUpdate.entities");
        assert!(fields.next().is_none(), "one entity");
        let (mut id, mut sec, mut nsec, mut spheres) = (String::new(), 0, 0, Vec::new());
        for f in Fields::new(entity.as_bytes(2).unwrap()) {
            match f.unwrap() {
                (1, v) => {
                    for f in Fields::new(v.as_bytes(1).unwrap()) {
                        match f.unwrap() {
                            (1, v) => sec = v.as_u64(1).unwrap(),
                            (2, v) => nsec = v.as_u64(2).unwrap(),
                            _ => panic!("Timestamp has two fields"),
                        }
                    }
                }
                (2, v) => assert_eq!(v.as_bytes(2).unwrap(), FRAME.as_bytes()),
                (3, v) => id = String::from_utf8(v.as_bytes(3).unwrap().to_vec()).unwrap(),
                (4, v) => assert!(v.as_bytes(4).unwrap().is_empty(), "zero lifetime"),
                (9, v) => {
                    let mut p = prim(0.0, 0.0, 0.0, (0.0, 0.0, 0.0), [0.0; 4]);
                    for f in Fields::new(v.as_bytes(9).unwrap()) {
                        match f.unwrap() {
                            (1, pose) => {
                                for f in Fields::new(pose.as_bytes(1).unwrap()) {
                                    match f.unwrap() {
                                        (1, v) => {
                                            let d = doubles(v.as_bytes(1).unwrap());
                                            p.center = [d[0] as f32, d[1] as f32, d[2] as f32];
                                        }
                                        (2, v) => {
                                            assert_eq!(
                                                doubles(v.as_bytes(2).unwrap()),
                                                [0.0, 0.0, 0.0, 1.0]
                                            )
                                        }
                                        _ => panic!("Pose has two fields"),
                                    }
                                }
                            }
                            (2, v) => {
                                let d = doubles(v.as_bytes(2).unwrap());
                                p.size = [d[0] as f32, d[1] as f32, d[2] as f32];
                            }
                            (3, v) => p.color = doubles(v.as_bytes(3).unwrap()).map(|c| c as f32),
                            _ => panic!("a primitive has three fields"),
                        }
                    }
                    spheres.push(p);
                }
                (n, _) => panic!("unexpected SceneEntity field {n}"),
            }
        }
        (id, sec, nsec, spheres)
    }

    /// The bytes format 2's writer produced for this update (before the messages were
    /// declared with prost): recordings stay byte-compatible.
    #[test]
    fn an_update_is_the_format_2_writers_bytes() {
        let p = |center, size, color| Prim {
            center,
            size,
            color,
        };
        let cubes = [p(
            [10.0, 10.0, -0.01],
            [20.0, 20.0, 0.01],
            [0.9, 0.9, 0.9, 1.0],
        )];
        let spheres = [
            p([1.5, -0.0, 0.1], [0.5, 0.5, 0.5], [1.0, 0.0, 0.0, 1.0]),
            p([0.0, 8.5, 0.05], [0.15, 0.15, 0.05], [0.0, 0.5, 1.0, 0.6]),
        ];
        let want = "12c1020a08080c10b5c8eaa4011205776f726c641a036d61702200426d0a280a1b0900000000\
            000024401100000000000024401900000040e17a84bf120921000000000000f03f121b090000000000\
            0034401100000000000034401900000040e17a843f1a2409000000c0ccccec3f11000000c0ccccec3f\
            19000000c0ccccec3f21000000000000f03f4a5b0a280a1b09000000000000f83f1100000000000000\
            8019000000a09999b93f120921000000000000f03f121b09000000000000e03f11000000000000e03f\
            19000000000000e03f1a1209000000000000f03f21000000000000f03f4a5b0a1f0a12110000000000\
            00214019000000a09999a93f120921000000000000f03f121b09000000403333c33f11000000403333\
            c33f19000000a09999a93f1a1b11000000000000e03f19000000000000f03f21000000403333e33f";
        let mut buf = Vec::new();
        write_update(&mut buf, "map", 12_345_678_901, cubes, spheres);
        let hex: String = buf.iter().map(|x| format!("{x:02x}")).collect();
        assert_eq!(hex, want);
    }

    /// The update as prost builds it from the declarations in `foxglove`.
    fn prost_update(id: &str, ns: u64, cubes: &[Prim], spheres: &[Prim]) -> fg::SceneUpdate {
        let v3 = |v: [f32; 3]| fg::Vector3 {
            x: fg::bits(v[0] as f64),
            y: fg::bits(v[1] as f64),
            z: fg::bits(v[2] as f64),
        };
        let pose = |c| fg::Pose {
            position: Some(v3(c)),
            orientation: Some(fg::Quaternion {
                w: fg::bits(1.0),
                ..Default::default()
            }),
        };
        let rgba = |c: [f32; 4]| fg::Color {
            r: fg::bits(c[0] as f64),
            g: fg::bits(c[1] as f64),
            b: fg::bits(c[2] as f64),
            a: fg::bits(c[3] as f64),
        };
        fg::SceneUpdate {
            deletions: Vec::new(),
            entities: vec![fg::SceneEntity {
                timestamp: Some(fg::Timestamp {
                    seconds: (ns / 1_000_000_000) as i64,
                    nanos: (ns % 1_000_000_000) as i32,
                }),
                frame_id: FRAME.into(),
                id: id.into(),
                lifetime: Some(fg::Duration::default()),
                cubes: cubes
                    .iter()
                    .map(|p| fg::CubePrimitive {
                        pose: Some(pose(p.center)),
                        size: Some(v3(p.size)),
                        color: Some(rgba(p.color)),
                    })
                    .collect(),
                spheres: spheres
                    .iter()
                    .map(|p| fg::SpherePrimitive {
                        pose: Some(pose(p.center)),
                        size: Some(v3(p.size)),
                        color: Some(rgba(p.color)),
                    })
                    .collect(),
                ..Default::default()
            }],
        }
    }

    #[test]
    fn the_writer_writes_prosts_encoding_of_the_same_update() {
        use prost::Message;
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let any = |rng: &mut rand_chacha::ChaCha8Rng| match rng.random_range(0..10) {
            0 => f32::NAN,
            1 => -0.0,
            2 => 0.0,
            3 => f32::INFINITY,
            _ => rng.random_range(-30.0f32..30.0),
        };
        for round in 0..500 {
            let mut prims = |n| -> Vec<Prim> {
                (0..n)
                    .map(|_| Prim {
                        center: [any(&mut rng), any(&mut rng), any(&mut rng)],
                        size: [any(&mut rng), any(&mut rng), any(&mut rng)],
                        color: [any(&mut rng), any(&mut rng), any(&mut rng), any(&mut rng)],
                    })
                    .collect()
            };
            let (cubes, spheres) = (prims(round % 4), prims(round % 13));
            let ns = if round % 5 == 0 {
                0
            } else {
                round as u64 * 987_654_321_123
            };
            let id = ["hunt", "map", ""][round % 3];
            let mut buf = Vec::new();
            write_update(
                &mut buf,
                id,
                ns,
                cubes.iter().copied(),
                spheres.iter().copied(),
            );
            let want = prost_update(id, ns, &cubes, &spheres);
            assert_eq!(buf, want.encode_to_vec(), "round {round}");
            assert_eq!(fg::SceneUpdate::decode(&buf[..]).expect("decodes"), want);
        }
    }

    #[test]
    fn a_tick_decodes_to_its_robots_dp_and_target() {
        let map = MapMsg {
            width: 20.0,
            height: 20.0,
            robot_radius: 0.25,
            target_radius: 0.05,
            capture_radius: 1.5,
            obstacles: Vec::new(),
        };
        let slot = |x: f32, alive| SlotMsg {
            pose: Vec2::new(x, -x),
            fitness: 0.0,
            alive,
            generation: 0,
        };
        let tick = WorldTickMsg {
            tick: 3,
            iteration: 1,
            tick_in_iteration: 3,
            captured: false,
            done: false,
            leader: Some(0),
            slots: vec![slot(1.5, true), slot(2.5, true), slot(-0.0, false)],
        };
        let decisions = [
            DecisionMsg {
                id: 0,
                generation: 0,
                role: Role::Leader,
                dp: Some(Vec2::new(4.0, 5.0)),
                velocity: Vec2::ZERO,
            },
            DecisionMsg {
                id: 1,
                generation: 0,
                role: Role::Follower,
                dp: None,
                velocity: Vec2::ZERO,
            },
        ];
        let target = TargetMsg {
            tick: 3,
            iteration: 1,
            position: Vec2::new(7.25, 8.5),
            targets: Vec::new(),
        };
        let ns = 12_345_678_901;
        let mut buf = Vec::new();
        write_tick(&mut buf, &map, &tick, &decisions, &target, ns);
        let (id, sec, nsec, spheres) = decode(&buf);
        assert_eq!((id.as_str(), sec, nsec), ("hunt", 12, 345_678_901));
        let want: Vec<Prim> = tick_spheres(&map, &tick, &decisions, &target).collect();
        assert_eq!(spheres.len(), 5, "3 robots, the leader's Dp, the target");
        for (got, want) in spheres.iter().zip(&want) {
            assert_eq!(got.center.map(f32::to_bits), want.center.map(f32::to_bits));
            assert_eq!(got.size, want.size);
            assert_eq!(got.color, want.color);
        }
        assert_eq!(spheres[0].color, color(palette::LEADER, 1.0));
        assert_eq!(spheres[1].center, [4.0, 5.0, 0.05]);
        assert_eq!(spheres[3].color, color(palette::LOST, 1.0));
        assert_eq!(spheres[4].center, [7.25, 8.5, 0.1]);

        // Two targets, the first captured: both drawn, the captured one pale.
        let two = TargetMsg {
            targets: vec![
                crate::messages::TargetPointMsg {
                    position: Vec2::new(1.0, 2.0),
                    capture_iteration: Some(4),
                },
                crate::messages::TargetPointMsg {
                    position: Vec2::new(7.25, 8.5),
                    capture_iteration: None,
                },
            ],
            ..target
        };
        buf.clear();
        write_tick(&mut buf, &map, &tick, &decisions, &two, ns);
        let (_, _, _, spheres) = decode(&buf);
        assert_eq!(spheres.len(), 6, "3 robots, the leader's Dp, two targets");
        assert_eq!(spheres[4].center, [1.0, 2.0, 0.1]);
        assert_eq!(spheres[4].color, color(palette::TARGET_CAPTURED, 1.0));
        assert_eq!(spheres[5].center, [7.25, 8.5, 0.1]);
        assert_eq!(spheres[5].color, color(palette::TARGET, 1.0));
    }
}
