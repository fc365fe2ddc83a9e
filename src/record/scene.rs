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

#[derive(Serialize)]
struct Xyz {
    x: f32,
    y: f32,
    z: f32,
}

#[derive(Serialize)]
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

#[derive(Serialize)]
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

/// The robots (coloured by role, black when lost), their Dp and the target at one tick.
pub fn tick_update(
    map: &MapMsg,
    tick: &WorldTickMsg,
    decisions: &[DecisionMsg],
    target: &TargetMsg,
    ns: u64,
) -> SceneUpdate {
    let d = 2.0 * map.robot_radius;
    let mut spheres = Vec::with_capacity(2 * tick.slots.len() + 1);
    for (i, s) in tick.slots.iter().enumerate() {
        let dec = decisions.iter().find(|x| x.id == i);
        let role = dec.map_or(Role::None, |x| x.role);
        let rgb = if s.alive {
            palette::role(role)
        } else {
            palette::LOST
        };
        spheres.push(prim(s.pose.x, s.pose.y, 0.1, (d, d, d), color(rgb, 1.0)));
        if let Some(dp) = dec.and_then(|x| x.dp) {
            spheres.push(prim(dp.x, dp.y, 0.05, (0.15, 0.15, 0.05), color(rgb, 0.6)));
        }
    }
    let t = 2.0 * map.target_radius.max(0.1);
    spheres.push(prim(
        target.position.x,
        target.position.y,
        0.1,
        (t, t, t),
        color(palette::TARGET, 1.0),
    ));
    update("hunt", ns, spheres, Vec::new())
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
