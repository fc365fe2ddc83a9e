//! Foxglove's `foxglove.SceneUpdate` and every message it contains, declared once (struct,
//! prost encoding and the schema's descriptor from the same declaration, [`super::proto`]).
//!
//! Invariants: every message carries all the fields of Foxglove's published schema
//! (`schemas/proto/foxglove/*.proto` of foxglove/foxglove-sdk), with its field numbers, names
//! and types, whether or not the recorder writes them, so a tool that decodes by this schema
//! sees exactly Foxglove's. The messages live in one file, `foxglove/SceneUpdate.proto`, with
//! the two well-known files it imports; decoders resolve them by full name.
//!
//! The double fields of the messages the recorder writes (`Vector3`, `Quaternion`, `Color`)
//! are held as their bit patterns (`fixed64`, the same wire type and bytes as `double`): prost
//! skips a double equal to 0.0, which would drop the sign of -0.0; the bits are zero only for
//! +0.0, so prost's encoding of a scene is the recorder's, coordinate for coordinate (the
//! recorder's writer, `scene`, skips exactly the +0.0 ones). Use [`bits`] to fill them.

use super::proto::proto_file;

/// A double as [`Vector3`], [`Quaternion`] and [`Color`] hold it (see the module doc).
pub const fn bits(v: f64) -> u64 {
    v.to_bits()
}

proto_file! {
    /// `google/protobuf/timestamp.proto`.
    pub static TIMESTAMP_FILE = "google/protobuf/timestamp.proto", package "google.protobuf", imports [];

    /// A point in time: seconds and nanoseconds since the Unix epoch (for a recording, since
    /// the hunt's start).
    message Timestamp (timestamp) {
        seconds: i64 = 1 [int64];
        nanos: i32 = 2 [int32];
    }
}

proto_file! {
    /// `google/protobuf/duration.proto`.
    pub static DURATION_FILE = "google/protobuf/duration.proto", package "google.protobuf", imports [];

    /// A span of time.
    message Duration (duration) {
        seconds: i64 = 1 [int64];
        nanos: i32 = 2 [int32];
    }
}

proto_file! {
    /// `foxglove/SceneUpdate.proto`: Foxglove's `foxglove.SceneUpdate` and the types it uses.
    pub static SCENE_FILE = "foxglove/SceneUpdate.proto", package "foxglove",
        imports [TIMESTAMP_FILE, DURATION_FILE];

    /// A vector in 3-D space (here a position or a size, metres); doubles as bits.
    message Vector3 (vector3) {
        x: u64 = 1 [fixed64] as double;
        y: u64 = 2 [fixed64] as double;
        z: u64 = 3 [fixed64] as double;
    }

    /// A point in 3-D space.
    message Point3 (point3) {
        x: f64 = 1 [double];
        y: f64 = 2 [double];
        z: f64 = 3 [double];
    }

    /// An orientation; doubles as bits.
    message Quaternion (quaternion) {
        x: u64 = 1 [fixed64] as double;
        y: u64 = 2 [fixed64] as double;
        z: u64 = 3 [fixed64] as double;
        w: u64 = 4 [fixed64] as double;
    }

    /// A position and orientation.
    message Pose (pose) {
        position: Option<Vector3> = 1 [message, optional];
        orientation: Option<Quaternion> = 2 [message, optional];
    }

    /// An RGBA colour, each channel in 0..1; doubles as bits.
    message Color (color) {
        r: u64 = 1 [fixed64] as double;
        g: u64 = 2 [fixed64] as double;
        b: u64 = 3 [fixed64] as double;
        a: u64 = 4 [fixed64] as double;
    }

    /// A key with its value.
    message KeyValuePair (key_value_pair) {
        key: String = 1 [string];
        value: String = 2 [string];
    }

    /// An arrow.
    message ArrowPrimitive (arrow_primitive) {
        pose: Option<Pose> = 1 [message, optional];
        shaft_length: f64 = 2 [double];
        shaft_diameter: f64 = 3 [double];
        head_length: f64 = 4 [double];
        head_diameter: f64 = 5 [double];
        color: Option<Color> = 6 [message, optional];
    }

    /// A box.
    message CubePrimitive (cube_primitive) {
        pose: Option<Pose> = 1 [message, optional];
        size: Option<Vector3> = 2 [message, optional];
        color: Option<Color> = 3 [message, optional];
    }

    /// An ellipsoid.
    message SpherePrimitive (sphere_primitive) {
        pose: Option<Pose> = 1 [message, optional];
        size: Option<Vector3> = 2 [message, optional];
        color: Option<Color> = 3 [message, optional];
    }

    /// A cylinder or cone.
    message CylinderPrimitive (cylinder_primitive) {
        pose: Option<Pose> = 1 [message, optional];
        size: Option<Vector3> = 2 [message, optional];
        bottom_scale: f64 = 3 [double];
        top_scale: f64 = 4 [double];
        color: Option<Color> = 5 [message, optional];
    }

    /// A line strip, loop or list.
    message LinePrimitive (line_primitive) {
        r#type: i32 = 1 [enumeration = "LinePrimitiveType"] as LinePrimitiveType;
        pose: Option<Pose> = 2 [message, optional];
        thickness: f64 = 3 [double];
        scale_invariant: bool = 4 [bool];
        points: Vec<Point3> = 5 [message, repeated];
        color: Option<Color> = 6 [message, optional];
        colors: Vec<Color> = 7 [message, repeated];
        indices: Vec<u32> = 8 [fixed32, repeated];
    }

    /// A set of triangles.
    message TriangleListPrimitive (triangle_list_primitive) {
        pose: Option<Pose> = 1 [message, optional];
        points: Vec<Point3> = 2 [message, repeated];
        color: Option<Color> = 3 [message, optional];
        colors: Vec<Color> = 4 [message, repeated];
        indices: Vec<u32> = 5 [fixed32, repeated];
    }

    /// A text label.
    message TextPrimitive (text_primitive) {
        pose: Option<Pose> = 1 [message, optional];
        billboard: bool = 2 [bool];
        font_size: f64 = 3 [double];
        scale_invariant: bool = 4 [bool];
        color: Option<Color> = 5 [message, optional];
        text: String = 6 [string];
    }

    /// A 3-D model, by URL or embedded.
    message ModelPrimitive (model_primitive) {
        pose: Option<Pose> = 1 [message, optional];
        scale: Option<Vector3> = 2 [message, optional];
        color: Option<Color> = 3 [message, optional];
        override_color: bool = 4 [bool];
        url: String = 5 [string];
        media_type: String = 6 [string];
        data: Vec<u8> = 7 [bytes = "vec"];
    }

    /// The removal of entities from the scene.
    message SceneEntityDeletion (scene_entity_deletion) {
        timestamp: Option<Timestamp> = 1 [message, optional];
        r#type: i32 = 2 [enumeration = "SceneEntityDeletionType"] as SceneEntityDeletionType;
        id: String = 3 [string];
    }

    /// An element of the scene: primitives sharing one frame of reference.
    message SceneEntity (scene_entity) {
        timestamp: Option<Timestamp> = 1 [message, optional];
        frame_id: String = 2 [string];
        id: String = 3 [string];
        /// Zero: kept until replaced or deleted.
        lifetime: Option<Duration> = 4 [message, optional];
        frame_locked: bool = 5 [bool];
        metadata: Vec<KeyValuePair> = 6 [message, repeated];
        arrows: Vec<ArrowPrimitive> = 7 [message, repeated];
        cubes: Vec<CubePrimitive> = 8 [message, repeated];
        spheres: Vec<SpherePrimitive> = 9 [message, repeated];
        cylinders: Vec<CylinderPrimitive> = 10 [message, repeated];
        lines: Vec<LinePrimitive> = 11 [message, repeated];
        triangles: Vec<TriangleListPrimitive> = 12 [message, repeated];
        texts: Vec<TextPrimitive> = 13 [message, repeated];
        models: Vec<ModelPrimitive> = 14 [message, repeated];
    }

    /// Entities to delete, then entities to add or replace.
    message SceneUpdate (scene_update) {
        deletions: Vec<SceneEntityDeletion> = 1 [message, repeated];
        entities: Vec<SceneEntity> = 2 [message, repeated];
    }

    enums {
        /// `foxglove.LinePrimitive.Type`.
        enum LinePrimitiveType = "LinePrimitive.Type" {
            LineStrip = 0 as "LINE_STRIP",
            LineLoop = 1 as "LINE_LOOP",
            LineList = 2 as "LINE_LIST",
        }

        /// `foxglove.SceneEntityDeletion.Type`.
        enum SceneEntityDeletionType = "SceneEntityDeletion.Type" {
            MatchingId = 0 as "MATCHING_ID",
            All = 1 as "ALL",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proto::{Card, Ty};

    /// Foxglove's schemas as published (foxglove-sdk `schemas/proto/foxglove/*.proto`), one
    /// message a line, `Name: field number type, …` (`*` marks `repeated`), then the enums.
    const FOXGLOVE: &str = "
        SceneUpdate: deletions 1 *SceneEntityDeletion, entities 2 *SceneEntity
        SceneEntityDeletion: timestamp 1 google.protobuf.Timestamp, \
            type 2 SceneEntityDeletion.Type, id 3 string
        SceneEntity: timestamp 1 google.protobuf.Timestamp, frame_id 2 string, id 3 string, \
            lifetime 4 google.protobuf.Duration, frame_locked 5 bool, \
            metadata 6 *KeyValuePair, arrows 7 *ArrowPrimitive, cubes 8 *CubePrimitive, \
            spheres 9 *SpherePrimitive, cylinders 10 *CylinderPrimitive, \
            lines 11 *LinePrimitive, triangles 12 *TriangleListPrimitive, \
            texts 13 *TextPrimitive, models 14 *ModelPrimitive
        KeyValuePair: key 1 string, value 2 string
        ArrowPrimitive: pose 1 Pose, shaft_length 2 double, shaft_diameter 3 double, \
            head_length 4 double, head_diameter 5 double, color 6 Color
        CubePrimitive: pose 1 Pose, size 2 Vector3, color 3 Color
        SpherePrimitive: pose 1 Pose, size 2 Vector3, color 3 Color
        CylinderPrimitive: pose 1 Pose, size 2 Vector3, bottom_scale 3 double, \
            top_scale 4 double, color 5 Color
        LinePrimitive: type 1 LinePrimitive.Type, pose 2 Pose, thickness 3 double, \
            scale_invariant 4 bool, points 5 *Point3, color 6 Color, colors 7 *Color, \
            indices 8 *fixed32
        TriangleListPrimitive: pose 1 Pose, points 2 *Point3, color 3 Color, \
            colors 4 *Color, indices 5 *fixed32
        TextPrimitive: pose 1 Pose, billboard 2 bool, font_size 3 double, \
            scale_invariant 4 bool, color 5 Color, text 6 string
        ModelPrimitive: pose 1 Pose, scale 2 Vector3, color 3 Color, override_color 4 bool, \
            url 5 string, media_type 6 string, data 7 bytes
        Pose: position 1 Vector3, orientation 2 Quaternion
        Vector3: x 1 double, y 2 double, z 3 double
        Point3: x 1 double, y 2 double, z 3 double
        Quaternion: x 1 double, y 2 double, z 3 double, w 4 double
        Color: r 1 double, g 2 double, b 3 double, a 4 double
        enum SceneEntityDeletion.Type: MATCHING_ID 0, ALL 1
        enum LinePrimitive.Type: LINE_STRIP 0, LINE_LOOP 1, LINE_LIST 2
    ";

    fn type_text(ty: Ty) -> String {
        match ty {
            Ty::Message(t) | Ty::Enum(t) => {
                let t = t.strip_prefix('.').unwrap_or(t);
                t.strip_prefix("foxglove.").unwrap_or(t).to_string()
            }
            other => format!("{other:?}").to_lowercase(),
        }
    }

    #[test]
    fn the_scene_schema_is_foxgloves_with_every_field() {
        let mut messages = 0;
        let mut enums = 0;
        for line in FOXGLOVE.lines().map(str::trim).filter(|l| !l.is_empty()) {
            let (head, body) = line.split_once(": ").expect("Name: body");
            let items: Vec<Vec<&str>> = body
                .split(", ")
                .map(|i| i.split_whitespace().collect())
                .collect();
            if let Some(name) = head.strip_prefix("enum ") {
                enums += 1;
                let e = SCENE_FILE
                    .enums
                    .iter()
                    .find(|e| e.name == name)
                    .unwrap_or_else(|| panic!("no enum {name}"));
                let want: Vec<(&str, i32)> = items
                    .iter()
                    .map(|i| (i[0], i[1].parse().unwrap()))
                    .collect();
                assert_eq!(e.values, &want[..], "{name}");
                continue;
            }
            messages += 1;
            let m = SCENE_FILE
                .messages
                .iter()
                .find(|m| m.name == head)
                .unwrap_or_else(|| panic!("no message {head}"));
            assert_eq!(m.fields.len(), items.len(), "{head} has all the fields");
            for (f, i) in m.fields.iter().zip(&items) {
                let (ty, repeated) = match i[2].strip_prefix('*') {
                    Some(t) => (t, true),
                    None => (i[2], false),
                };
                assert_eq!(
                    (
                        f.name,
                        f.number,
                        type_text(f.ty).as_str(),
                        f.card == Card::Repeated
                    ),
                    (i[0], i[1].parse().unwrap(), ty, repeated),
                    "{head}.{}",
                    i[0]
                );
                assert_ne!(f.card, Card::Optional, "Foxglove's fields are plain proto3");
            }
        }
        assert_eq!(
            messages,
            SCENE_FILE.messages.len(),
            "no message beyond Foxglove's"
        );
        assert_eq!(enums, SCENE_FILE.enums.len());
        for (file, message) in [(&TIMESTAMP_FILE, "Timestamp"), (&DURATION_FILE, "Duration")] {
            let m = &file.messages[0];
            assert_eq!(file.package, "google.protobuf");
            assert_eq!(m.name, message);
            let fields: Vec<_> = m.fields.iter().map(|f| (f.name, f.number, f.ty)).collect();
            assert_eq!(fields, [("seconds", 1, Ty::Int64), ("nanos", 2, Ty::Int32)]);
        }
    }
}
