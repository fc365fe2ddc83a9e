//! The channels of a recording and the schema of each, so that standard MCAP tools
//! (Foxglove, `mcap cat`, the Python `mcap` reader) can decode every message.
//!
//! The per-tick channels (world tick, robot states, target, scene) are protobuf, with a
//! `FileDescriptorSet` from [`super::proto`] as the schema (schema name = the message's full
//! name, `hfc.v2.WorldTick`, `foxglove.SceneUpdate`); the channels written once or rarely (map,
//! scenario, events, summary) are JSON with a JSON Schema (draft 2020-12), their schema names
//! versioned (`hfc.Map.v1`, …). Both are described here, next to the types in
//! [`super::messages`].

use super::proto;
use serde_json::{Value, json};

/// A recording channel: topic, schema name and schema.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    Map,
    Scenario,
    WorldTick,
    RobotState,
    Target,
    Events,
    Summary,
    /// Foxglove's well-known `foxglove.SceneUpdate`, for the 3-D panel (drawn flat).
    Scene,
}

/// How a channel's messages are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// JSON, with a JSON Schema.
    Json,
    /// Protobuf, with a `FileDescriptorSet`.
    Protobuf,
}

impl Encoding {
    /// MCAP's `message_encoding` of the channel.
    pub fn message_encoding(self) -> &'static str {
        match self {
            Encoding::Json => "json",
            Encoding::Protobuf => "protobuf",
        }
    }

    /// MCAP's schema `encoding`.
    pub fn schema_encoding(self) -> &'static str {
        match self {
            Encoding::Json => "jsonschema",
            Encoding::Protobuf => "protobuf",
        }
    }

    /// The encoding of an MCAP `message_encoding`.
    pub fn from_message_encoding(e: &str) -> Option<Encoding> {
        match e {
            "json" => Some(Encoding::Json),
            "protobuf" => Some(Encoding::Protobuf),
            _ => None,
        }
    }
}

// `c as usize` is the channel's index in `Channel::ALL` (the recorder indexes its ids by it).
const _: () = {
    let mut i = 0;
    while i < Channel::ALL.len() {
        assert!(Channel::ALL[i] as usize == i);
        i += 1;
    }
};

impl Channel {
    /// Every channel, in the order they are registered.
    pub const ALL: [Channel; 8] = [
        Channel::Map,
        Channel::Scenario,
        Channel::WorldTick,
        Channel::RobotState,
        Channel::Target,
        Channel::Events,
        Channel::Summary,
        Channel::Scene,
    ];

    /// The MCAP topic.
    pub fn topic(self) -> &'static str {
        match self {
            Channel::Map => "/hfc/map",
            Channel::Scenario => "/hfc/scenario",
            Channel::WorldTick => "/hfc/world_tick",
            Channel::RobotState => "/hfc/robot_state",
            Channel::Target => "/hfc/target",
            Channel::Events => "/hfc/events",
            Channel::Summary => "/hfc/summary",
            Channel::Scene => "/scene",
        }
    }

    /// The schema name.
    pub fn schema_name(self) -> &'static str {
        match self {
            Channel::Map => "hfc.Map.v1",
            Channel::Scenario => "hfc.Scenario.v1",
            Channel::WorldTick => "hfc.v2.WorldTick",
            Channel::RobotState => "hfc.v2.RobotStates",
            Channel::Target => "hfc.v2.Target",
            Channel::Events => "hfc.Event.v1",
            Channel::Summary => "hfc.Summary.v1",
            Channel::Scene => "foxglove.SceneUpdate",
        }
    }

    /// How the channel's messages are encoded (this format version).
    pub fn encoding(self) -> Encoding {
        match self {
            Channel::WorldTick | Channel::RobotState | Channel::Target | Channel::Scene => {
                Encoding::Protobuf
            }
            Channel::Map | Channel::Scenario | Channel::Events | Channel::Summary => Encoding::Json,
        }
    }

    /// The schema's data: the JSON Schema's text, or the protobuf `FileDescriptorSet`.
    pub fn schema_data(self) -> Vec<u8> {
        match self.json_schema() {
            Some(s) => serde_json::to_vec(&s).expect("a JSON value serializes"),
            None => proto::descriptor_set(match self {
                Channel::Scene => &proto::SCENE_FILE,
                _ => &proto::HUNT_FILE,
            }),
        }
    }

    /// The channel of a topic.
    pub fn from_topic(topic: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.topic() == topic)
    }

    /// The JSON Schema (draft 2020-12) of a JSON channel's messages (None for protobuf).
    pub fn json_schema(self) -> Option<Value> {
        let mut s = match self {
            Channel::Map => object(
                "The static world: its size, body radii and obstacles",
                &[
                    ("width", number("World width, m")),
                    ("height", number("World height, m")),
                    ("robot_radius", number("Robot body radius, m")),
                    ("target_radius", number("Target body radius, m")),
                    ("capture_radius", number("Capture radius, m")),
                    ("obstacles", array(obstacle(), "Static obstacles")),
                ],
            ),
            Channel::Scenario => object(
                "Start positions, before the target's first move",
                &[
                    ("hunters", array(vec2("Start position"), "Per robot slot")),
                    ("target", vec2("Target start")),
                ],
            ),
            Channel::Events => object(
                "Something that happened",
                &[
                    ("tick", integer("Tick")),
                    ("iteration", integer("Iteration")),
                    (
                        "kind",
                        json!({"type": "string", "enum": [
                            "hunt-started", "robot-lost", "robot-restarted",
                            "world-restarted", "capture", "hunt-ended"]}),
                    ),
                    ("robot", nullable(integer("Robot slot"))),
                    ("generation", nullable(integer("Generation"))),
                    ("detail", json!({"type": "string"})),
                ],
            ),
            Channel::Summary => object(
                "The hunt's summary as of a tick",
                &[
                    ("tick", integer("Tick")),
                    ("final", boolean("The hunt is over")),
                    ("summary", summary()),
                ],
            ),
            Channel::WorldTick | Channel::RobotState | Channel::Target | Channel::Scene => {
                return None;
            }
        };
        if let Some(o) = s.as_object_mut() {
            o.insert(
                "$schema".into(),
                json!("https://json-schema.org/draft/2020-12/schema"),
            );
            o.insert("title".into(), json!(self.schema_name()));
        }
        Some(s)
    }
}

fn object(description: &str, props: &[(&str, Value)]) -> Value {
    let required: Vec<&str> = props.iter().map(|(k, _)| *k).collect();
    let properties: serde_json::Map<String, Value> = props
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    json!({"type": "object", "description": description, "properties": properties,
           "required": required})
}

fn number(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

fn integer(description: &str) -> Value {
    json!({"type": "integer", "minimum": 0, "description": description})
}

fn boolean(description: &str) -> Value {
    json!({"type": "boolean", "description": description})
}

fn nullable(v: Value) -> Value {
    json!({"anyOf": [v, {"type": "null"}]})
}

fn array(items: Value, description: &str) -> Value {
    json!({"type": "array", "items": items, "description": description})
}

fn vec2(description: &str) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2,
           "description": format!("{description}: [x, y], m")})
}

fn obstacle() -> Value {
    object(
        "A static obstacle",
        &[
            ("center", vec2("Centre")),
            (
                "shape",
                json!({"oneOf": [
                    {"type": "object", "properties": {
                        "kind": {"const": "disc"}, "radius": {"type": "number"}},
                     "required": ["kind", "radius"]},
                    {"type": "object", "properties": {
                        "kind": {"const": "box"},
                        "half_extents": {"type": "array", "items": {"type": "number"},
                                         "minItems": 2, "maxItems": 2}},
                     "required": ["kind", "half_extents"]}
                ]}),
            ),
        ],
    )
}

fn summary() -> Value {
    object(
        "The keys of `swarm sim --json`",
        &[
            ("seed", integer("Run seed")),
            ("hunters", integer("Robots")),
            ("scenario", json!({"type": "string"})),
            ("strategy", json!({"type": "string"})),
            ("planner", json!({"type": "string"})),
            ("captured", boolean("Captured")),
            ("capture_iteration", nullable(integer("Capture iteration"))),
            ("iterations", integer("Iterations run")),
            ("ticks", integer("Ticks run")),
            (
                "collisions",
                object(
                    "Moves stopped at contact",
                    &[
                        ("obstacle", integer("With obstacles and walls")),
                        ("robot", integer("With robots")),
                    ],
                ),
            ),
            ("path_length", array(number("m"), "Per robot")),
            ("capture_position", nullable(vec2("Where"))),
            ("trajectory_hash", json!({"type": "string"})),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_channel_has_a_distinct_topic_and_a_schema_of_its_encoding() {
        let mut topics: Vec<_> = Channel::ALL.iter().map(|c| c.topic()).collect();
        topics.sort();
        topics.dedup();
        assert_eq!(topics.len(), Channel::ALL.len());
        for c in Channel::ALL {
            assert_eq!(Channel::from_topic(c.topic()), Some(c));
            match c.encoding() {
                Encoding::Json => {
                    let s = c.json_schema().expect("JSON schema");
                    assert_eq!(s["type"], "object", "{c:?}");
                    assert_eq!(s["title"], c.schema_name());
                }
                Encoding::Protobuf => {
                    assert!(c.json_schema().is_none());
                    // The schema names a message its descriptor set defines.
                    let (package, name) = c.schema_name().rsplit_once('.').unwrap();
                    let set = c.schema_data();
                    let find = |s: &str| set.windows(s.len()).any(|w| w == s.as_bytes());
                    assert!(find(package) && find(name), "{c:?}");
                }
            }
        }
    }
}
