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
use serde_json::{Value, json};

/// The frame every entity is drawn in.
pub const FRAME: &str = "world";

fn time(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn color(rgb: (u8, u8, u8), a: f64) -> Value {
    json!({"r": rgb.0 as f64 / 255.0, "g": rgb.1 as f64 / 255.0, "b": rgb.2 as f64 / 255.0, "a": a})
}

fn pose(x: f32, y: f32, z: f32) -> Value {
    json!({"position": {"x": x, "y": y, "z": z},
           "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}})
}

fn entity(id: &str, ns: u64, spheres: Vec<Value>, cubes: Vec<Value>) -> Value {
    json!({
        "timestamp": time(ns), "frame_id": FRAME, "id": id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": false, "metadata": [],
        "arrows": [], "cubes": cubes, "spheres": spheres, "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": []
    })
}

/// The obstacles and the world's floor, drawn once.
pub fn map_update(map: &MapMsg, ns: u64) -> Value {
    let mut spheres = Vec::new();
    let mut cubes = vec![json!({
        "pose": pose(map.width / 2.0, map.height / 2.0, -0.01),
        "size": {"x": map.width, "y": map.height, "z": 0.01},
        "color": color((240, 240, 240), 1.0)})];
    for o in &map.obstacles {
        match o.shape {
            ObstacleShape::Disc { radius } => spheres.push(json!({
                "pose": pose(o.center.x, o.center.y, 0.0),
                "size": {"x": 2.0 * radius, "y": 2.0 * radius, "z": 0.2},
                "color": color(palette::OBSTACLE, 1.0)})),
            ObstacleShape::Box { half_extents } => cubes.push(json!({
                "pose": pose(o.center.x, o.center.y, 0.0),
                "size": {"x": 2.0 * half_extents[0], "y": 2.0 * half_extents[1], "z": 0.2},
                "color": color(palette::OBSTACLE, 1.0)})),
        }
    }
    json!({"deletions": [], "entities": [entity("map", ns, spheres, cubes)]})
}

/// The robots, their Dp and the target at one tick.
pub fn tick_update(
    map: &MapMsg,
    tick: &WorldTickMsg,
    decisions: &[DecisionMsg],
    target: &TargetMsg,
    ns: u64,
) -> Value {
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
        spheres.push(json!({"pose": pose(s.pose.x, s.pose.y, 0.1),
                            "size": {"x": d, "y": d, "z": d}, "color": color(rgb, 1.0)}));
        if let Some(dp) = dec.and_then(|x| x.dp) {
            spheres.push(json!({"pose": pose(dp.x, dp.y, 0.05),
                                "size": {"x": 0.15, "y": 0.15, "z": 0.05},
                                "color": color(rgb, 0.6)}));
        }
    }
    let t = 2.0 * map.target_radius.max(0.1);
    spheres.push(
        json!({"pose": pose(target.position.x, target.position.y, 0.1),
                        "size": {"x": t, "y": t, "z": t}, "color": color(palette::TARGET, 1.0)}),
    );
    json!({"deletions": [], "entities": [entity("hunt", ns, spheres, Vec::new())]})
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
