//! Foxglove's well-known `foxglove.SceneUpdate` (JSON encoding), so a recording opens in
//! Foxglove's 3-D panel as a flat 2-D scene: obstacles once (kept until replaced), then per
//! tick the robots coloured by role, their desired positions and the target.
//!
//! Only the subset of the schema this module writes is described in [`schema`]; the field
//! names and meanings follow Foxglove's published message definitions.

use super::messages::{DecisionMsg, MapMsg, TargetMsg, WorldTickMsg};
use crate::hfc::Role;
use crate::plot::palette;
use crate::world::map::ObstacleShape;
use serde::Serialize;
use serde_json::{Value, json};

/// The frame every entity is drawn in.
pub const FRAME: &str = "world";

#[derive(Serialize)]
struct Time {
    sec: u64,
    nsec: u64,
}

fn time(ns: u64) -> Time {
    Time {
        sec: ns / 1_000_000_000,
        nsec: ns % 1_000_000_000,
    }
}

#[derive(Serialize, Clone, Copy)]
struct Xyz {
    x: f32,
    y: f32,
    z: f32,
}

#[derive(Serialize, Clone, Copy)]
struct Quat {
    x: f32,
    y: f32,
    z: f32,
    w: f32,
}

#[derive(Serialize)]
struct Pose {
    position: Xyz,
    orientation: Quat,
}

#[derive(Serialize, Clone, Copy)]
struct Rgba {
    r: f32,
    g: f32,
    b: f32,
    a: f32,
}

/// A sphere or cube primitive (same fields).
#[derive(Serialize)]
struct Prim {
    pose: Pose,
    size: Xyz,
    color: Rgba,
}

#[derive(Serialize)]
struct Entity {
    timestamp: Time,
    frame_id: &'static str,
    id: &'static str,
    lifetime: Time,
    frame_locked: bool,
    metadata: [u8; 0],
    arrows: [u8; 0],
    cubes: Vec<Prim>,
    spheres: Vec<Prim>,
    cylinders: [u8; 0],
    lines: [u8; 0],
    triangles: [u8; 0],
    texts: [u8; 0],
    models: [u8; 0],
}

/// A `foxglove.SceneUpdate` message.
#[derive(Serialize)]
pub struct SceneUpdate {
    deletions: [u8; 0],
    entities: Vec<Entity>,
}

fn color(rgb: (u8, u8, u8), a: f32) -> Rgba {
    Rgba {
        r: rgb.0 as f32 / 255.0,
        g: rgb.1 as f32 / 255.0,
        b: rgb.2 as f32 / 255.0,
        a,
    }
}

fn prim(x: f32, y: f32, z: f32, size: (f32, f32, f32), color: Rgba) -> Prim {
    Prim {
        pose: Pose {
            position: Xyz { x, y, z },
            orientation: Quat {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
        size: Xyz {
            x: size.0,
            y: size.1,
            z: size.2,
        },
        color,
    }
}

fn update(id: &'static str, ns: u64, spheres: Vec<Prim>, cubes: Vec<Prim>) -> SceneUpdate {
    SceneUpdate {
        deletions: [],
        entities: vec![Entity {
            timestamp: time(ns),
            frame_id: FRAME,
            id,
            lifetime: time(0),
            frame_locked: false,
            metadata: [],
            arrows: [],
            cubes,
            spheres,
            cylinders: [],
            lines: [],
            triangles: [],
            texts: [],
            models: [],
        }],
    }
}

/// The obstacles and the world's floor, drawn once (kept until replaced).
pub fn map_update(map: &MapMsg, ns: u64) -> SceneUpdate {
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
    update("map", ns, spheres, cubes)
}

/// The spheres of one tick: the robots (coloured by role, black when lost), their Dp and the
/// target, in this order.
fn tick_spheres<'a>(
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
    robots.chain(std::iter::once(prim(
        target.position.x,
        target.position.y,
        0.1,
        (t, t, t),
        color(palette::TARGET, 1.0),
    )))
}

/// The robots (coloured by role, black when lost), their Dp and the target at one tick.
pub fn tick_update(
    map: &MapMsg,
    tick: &WorldTickMsg,
    decisions: &[DecisionMsg],
    target: &TargetMsg,
    ns: u64,
) -> SceneUpdate {
    let spheres = tick_spheres(map, tick, decisions, target).collect();
    update("hunt", ns, spheres, Vec::new())
}

/// Writes the JSON of [`tick_update`] without building it: the same bytes as
/// `serde_json::to_writer(out, &tick_update(..))`, but only the timestamp and the positions are
/// formatted per tick; everything else (keys, sizes, colours, empty arrays) is text cut once
/// from serde's own output of a template and copied. The recorder writes `/scene` this way
/// because it is the largest message of a tick.
pub struct TickSceneWriter {
    /// Up to and including `"timestamp":`.
    head: Vec<u8>,
    /// From after the timestamp up to and including `"spheres":[`.
    middle: Vec<u8>,
    /// From the spheres' closing `]` to the end.
    tail: Vec<u8>,
    /// A sphere's text after its position (orientation, size, colour), by size and colour.
    prim_tails: Vec<([u32; 7], Vec<u8>)>,
}

const POSITION_KEY: &[u8] = br#"{"pose":{"position":"#;

fn json_into<T: Serialize>(out: &mut Vec<u8>, v: &T) {
    // Writing plain structs of numbers into a Vec cannot fail.
    serde_json::to_writer(out, v).expect("JSON of a scene part");
}

fn json_of<T: Serialize>(v: &T) -> Vec<u8> {
    let mut out = Vec::new();
    json_into(&mut out, v);
    out
}

impl Default for TickSceneWriter {
    fn default() -> Self {
        let whole = json_of(&update("hunt", 0, Vec::new(), Vec::new()));
        let cut = |marker: &[u8]| {
            whole
                .windows(marker.len())
                .position(|w| w == marker)
                .expect("marker in the template")
                + marker.len()
        };
        let ts = cut(br#""timestamp":"#);
        let spheres = cut(br#""spheres":["#);
        let zero = json_of(&time(0));
        TickSceneWriter {
            head: whole[..ts].to_vec(),
            middle: whole[ts + zero.len()..spheres].to_vec(),
            tail: whole[spheres..].to_vec(),
            prim_tails: Vec::new(),
        }
    }
}

impl TickSceneWriter {
    /// Append the JSON of `tick_update(map, tick, decisions, target, ns)` to `out`.
    pub fn write(
        &mut self,
        out: &mut Vec<u8>,
        map: &MapMsg,
        tick: &WorldTickMsg,
        decisions: &[DecisionMsg],
        target: &TargetMsg,
        ns: u64,
    ) {
        out.extend_from_slice(&self.head);
        json_into(out, &time(ns));
        out.extend_from_slice(&self.middle);
        for (i, p) in tick_spheres(map, tick, decisions, target).enumerate() {
            if i > 0 {
                out.push(b',');
            }
            out.extend_from_slice(POSITION_KEY);
            json_into(out, &p.pose.position);
            out.extend_from_slice(self.prim_tail(&p));
        }
        out.extend_from_slice(&self.tail);
    }

    fn prim_tail(&mut self, p: &Prim) -> &[u8] {
        let key = [
            p.size.x.to_bits(),
            p.size.y.to_bits(),
            p.size.z.to_bits(),
            p.color.r.to_bits(),
            p.color.g.to_bits(),
            p.color.b.to_bits(),
            p.color.a.to_bits(),
        ];
        let at = match self.prim_tails.iter().position(|(k, _)| *k == key) {
            Some(at) => at,
            None => {
                let template = Prim {
                    pose: Pose {
                        position: Xyz {
                            x: 0.0,
                            y: 0.0,
                            z: 0.0,
                        },
                        orientation: p.pose.orientation,
                    },
                    size: p.size,
                    color: p.color,
                };
                let whole = json_of(&template);
                let skip = POSITION_KEY.len() + json_of(&template.pose.position).len();
                self.prim_tails.push((key, whole[skip..].to_vec()));
                self.prim_tails.len() - 1
            }
        };
        &self.prim_tails[at].1
    }
}

/// The JSON Schema of the subset of `foxglove.SceneUpdate` written here.
pub fn schema() -> Value {
    let num = json!({"type": "number"});
    let vec3 = json!({"type": "object", "properties": {"x": num, "y": num, "z": num},
                      "required": ["x", "y", "z"]});
    let quat = json!({"type": "object", "properties": {"x": num, "y": num, "z": num, "w": num},
                      "required": ["x", "y", "z", "w"]});
    let pose = json!({"type": "object", "properties": {"position": vec3, "orientation": quat},
                      "required": ["position", "orientation"]});
    let rgba = json!({"type": "object", "properties": {"r": num, "g": num, "b": num, "a": num},
                      "required": ["r", "g", "b", "a"]});
    let time = json!({"type": "object", "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}},
        "required": ["sec", "nsec"]});
    let prim = json!({"type": "object", "properties": {"pose": pose, "size": vec3, "color": rgba},
                      "required": ["pose", "size", "color"]});
    let any_array = json!({"type": "array"});
    let entity = json!({"type": "object", "properties": {
        "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
        "lifetime": time, "frame_locked": {"type": "boolean"}, "metadata": any_array,
        "arrows": any_array, "cubes": {"type": "array", "items": prim},
        "spheres": {"type": "array", "items": prim}, "cylinders": any_array,
        "lines": any_array, "triangles": any_array, "texts": any_array, "models": any_array},
        "required": ["timestamp", "frame_id", "id", "lifetime", "frame_locked"]});
    json!({"type": "object",
           "description": "An update to the entities displayed in a 3D scene",
           "properties": {"deletions": any_array,
                          "entities": {"type": "array", "items": entity}},
           "required": ["deletions", "entities"]})
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::messages::SlotMsg;
    use glam::Vec2;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_fast_tick_writer_writes_exactly_what_serde_writes() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let map = MapMsg {
            width: 20.0,
            height: 20.0,
            robot_radius: 0.25,
            target_radius: 0.05,
            capture_radius: 1.5,
            obstacles: Vec::new(),
        };
        let roles = [Role::Leader, Role::Follower, Role::Antagonist, Role::None];
        let mut w = TickSceneWriter::default();
        let f = |rng: &mut rand_chacha::ChaCha8Rng| match rng.random_range(0..20) {
            0 => f32::NAN,
            1 => f32::INFINITY,
            2 => -0.0,
            _ => rng.random_range(-30.0f32..30.0),
        };
        for round in 0..300u64 {
            let n = rng.random_range(0..7);
            let slots: Vec<SlotMsg> = (0..n)
                .map(|_| SlotMsg {
                    pose: Vec2::new(f(&mut rng), f(&mut rng)),
                    fitness: f(&mut rng),
                    alive: rng.random_bool(0.8),
                    generation: rng.random_range(0..3),
                })
                .collect();
            let mut decisions: Vec<DecisionMsg> = Vec::new();
            for id in 0..n {
                if rng.random_bool(0.1) {
                    continue;
                }
                let dp = if rng.random_bool(0.8) {
                    Some(Vec2::new(f(&mut rng), f(&mut rng)))
                } else {
                    None
                };
                decisions.push(DecisionMsg {
                    id,
                    generation: 0,
                    role: roles[rng.random_range(0..4)],
                    dp,
                    velocity: Vec2::ZERO,
                });
            }
            let tick = WorldTickMsg {
                tick: round,
                iteration: (round / 10) as u32,
                tick_in_iteration: (round % 10) as u32,
                captured: false,
                done: false,
                leader: None,
                slots,
            };
            let target = TargetMsg {
                tick: round,
                iteration: tick.iteration,
                position: Vec2::new(f(&mut rng), f(&mut rng)),
            };
            let ns = rng.random_range(0..u64::MAX / 2);
            let want = json_of(&tick_update(&map, &tick, &decisions, &target, ns));
            let mut got = Vec::new();
            w.write(&mut got, &map, &tick, &decisions, &target, ns);
            assert_eq!(
                String::from_utf8_lossy(&got),
                String::from_utf8_lossy(&want),
                "round {round}"
            );
        }
    }
}
