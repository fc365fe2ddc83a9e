//! Protobuf, the binary encoding of the per-tick channels: the wire format (written and read
//! here, without code generation) and the descriptors that MCAP carries as the channels'
//! schemas, so Foxglove, `mcap cat` and the Python `mcap-protobuf-support` decode every
//! message without this program.
//!
//! A tick is written four times over (world tick, robot states, target, scene), so its
//! encoding is most of what recording costs the hunt; protobuf is a few byte copies per
//! number where JSON formats every float as text, and gives zstd a third of the bytes.
//!
//! Invariants: every schema's data is a `google.protobuf.FileDescriptorSet` holding the file
//! that defines the schema's message and every file it depends on; schema names are the
//! messages' full names (`hfc.v2.WorldTick`, `foxglove.SceneUpdate`). Floats are `float`
//! (the exact `f32`) in the hfc messages and `double` where Foxglove's schema says so; a
//! scalar equal to its default is not written (proto3), so a decoder that does not know a
//! field gets its default. The Foxglove file declares only the message types this program
//! writes with their full fields; the primitive types it never writes (arrows, lines, …)
//! are declared without fields, which decodes the same for the empty lists written here.

use super::messages::{DecisionMsg, RobotStatesMsg, SlotMsg, TargetMsg, WorldTickMsg};
use glam::Vec2;
use hfc_core::hfc::Role;

// ---------------------------------------------------------------------------------------
// Writing

const VARINT: u8 = 0;
const FIXED64: u8 = 1;
const LEN: u8 = 2;
const FIXED32: u8 = 5;

/// `v` as a base-128 varint into `out`; returns its length.
fn varint(mut v: u64, out: &mut [u8; 10]) -> usize {
    let mut n = 0;
    while v >= 0x80 {
        out[n] = v as u8 | 0x80;
        v >>= 7;
        n += 1;
    }
    out[n] = v as u8;
    n + 1
}

/// Appends protobuf fields to a buffer.
pub struct Writer<'a>(pub &'a mut Vec<u8>);

impl Writer<'_> {
    fn varint(&mut self, v: u64) {
        let mut b = [0u8; 10];
        let n = varint(v, &mut b);
        self.0.extend_from_slice(&b[..n]);
    }

    fn key(&mut self, field: u32, wire: u8) {
        self.varint(((field as u64) << 3) | wire as u64);
    }

    /// A `uint64`/`uint32`/`int32 ≥ 0`/enum field, always written.
    pub fn uint_always(&mut self, field: u32, v: u64) {
        self.key(field, VARINT);
        self.varint(v);
    }

    /// A `uint64`/`uint32`/`int64 ≥ 0`/enum field (not written when 0).
    pub fn uint(&mut self, field: u32, v: u64) {
        if v != 0 {
            self.uint_always(field, v);
        }
    }

    /// A `bool` field (not written when false).
    pub fn boolean(&mut self, field: u32, v: bool) {
        self.uint(field, v as u64);
    }

    /// A `float` field (not written when +0.0).
    pub fn float(&mut self, field: u32, v: f32) {
        if v.to_bits() != 0 {
            self.key(field, FIXED32);
            self.0.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// A `double` field (not written when +0.0).
    pub fn double(&mut self, field: u32, v: f64) {
        if v.to_bits() != 0 {
            self.key(field, FIXED64);
            self.0.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// A `string` or `bytes` field (not written when empty).
    pub fn bytes(&mut self, field: u32, v: &[u8]) {
        if !v.is_empty() {
            self.key(field, LEN);
            self.varint(v.len() as u64);
            self.0.extend_from_slice(v);
        }
    }

    /// An embedded message field (always written, so an empty message is present).
    pub fn message(&mut self, field: u32, body: impl FnOnce(&mut Writer<'_>)) {
        self.key(field, LEN);
        let at = self.0.len();
        self.0.push(0);
        body(&mut Writer(self.0));
        let len = self.0.len() - at - 1;
        if len < 0x80 {
            self.0[at] = len as u8;
        } else {
            // A longer length prefix (a scene entity, descriptors): make room for it.
            let mut prefix = [0u8; 10];
            let n = varint(len as u64, &mut prefix);
            self.0.splice(at..at + 1, prefix[..n].iter().copied());
        }
    }

    /// A `Vec2 {float x = 1; float y = 2;}` message field.
    pub fn vec2(&mut self, field: u32, v: Vec2) {
        self.message(field, |w| {
            w.float(1, v.x);
            w.float(2, v.y);
        });
    }
}

// ---------------------------------------------------------------------------------------
// Reading

/// Why a protobuf message could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("protobuf message ends inside a field")]
    Truncated,
    #[error("protobuf varint longer than 10 bytes")]
    VarintTooLong,
    #[error("protobuf wire type {0} is not supported")]
    WireType(u8),
    #[error("protobuf field {field}: expected wire type {want}, found {got}")]
    WrongType { field: u32, want: u8, got: u8 },
    #[error("protobuf field {field}: value {value} out of range")]
    Range { field: u32, value: u64 },
}

/// A field's value as it is on the wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value<'a> {
    Varint(u64),
    Fixed64(u64),
    Fixed32(u32),
    Len(&'a [u8]),
}

impl<'a> Value<'a> {
    fn wire(&self) -> u8 {
        match self {
            Value::Varint(_) => VARINT,
            Value::Fixed64(_) => FIXED64,
            Value::Len(_) => LEN,
            Value::Fixed32(_) => FIXED32,
        }
    }

    fn wrong(&self, field: u32, want: u8) -> DecodeError {
        DecodeError::WrongType {
            field,
            want,
            got: self.wire(),
        }
    }

    pub fn as_u64(&self, field: u32) -> Result<u64, DecodeError> {
        match *self {
            Value::Varint(v) => Ok(v),
            _ => Err(self.wrong(field, VARINT)),
        }
    }

    pub fn as_u32(&self, field: u32) -> Result<u32, DecodeError> {
        let v = self.as_u64(field)?;
        u32::try_from(v).map_err(|_| DecodeError::Range { field, value: v })
    }

    pub fn as_bool(&self, field: u32) -> Result<bool, DecodeError> {
        Ok(self.as_u64(field)? != 0)
    }

    pub fn as_f32(&self, field: u32) -> Result<f32, DecodeError> {
        match *self {
            Value::Fixed32(v) => Ok(f32::from_bits(v)),
            _ => Err(self.wrong(field, FIXED32)),
        }
    }

    pub fn as_f64(&self, field: u32) -> Result<f64, DecodeError> {
        match *self {
            Value::Fixed64(v) => Ok(f64::from_bits(v)),
            _ => Err(self.wrong(field, FIXED64)),
        }
    }

    pub fn as_bytes(&self, field: u32) -> Result<&'a [u8], DecodeError> {
        match *self {
            Value::Len(v) => Ok(v),
            _ => Err(self.wrong(field, LEN)),
        }
    }
}

/// The fields of a message, in wire order.
pub struct Fields<'a> {
    data: &'a [u8],
}

impl<'a> Fields<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Fields { data }
    }

    fn varint(&mut self) -> Result<u64, DecodeError> {
        let mut v = 0u64;
        for i in 0..10 {
            let (&b, rest) = self.data.split_first().ok_or(DecodeError::Truncated)?;
            self.data = rest;
            v |= ((b & 0x7f) as u64) << (7 * i);
            if b < 0x80 {
                return Ok(v);
            }
        }
        Err(DecodeError::VarintTooLong)
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        if self.data.len() < n {
            return Err(DecodeError::Truncated);
        }
        let (head, rest) = self.data.split_at(n);
        self.data = rest;
        Ok(head)
    }

    fn field(&mut self) -> Result<(u32, Value<'a>), DecodeError> {
        let key = self.varint()?;
        let field = (key >> 3) as u32;
        let value = match (key & 7) as u8 {
            VARINT => Value::Varint(self.varint()?),
            FIXED64 => Value::Fixed64(u64::from_le_bytes(
                self.take(8)?.try_into().expect("8 bytes"),
            )),
            LEN => {
                let n = self.varint()?;
                let n = usize::try_from(n).map_err(|_| DecodeError::Truncated)?;
                Value::Len(self.take(n)?)
            }
            FIXED32 => Value::Fixed32(u32::from_le_bytes(
                self.take(4)?.try_into().expect("4 bytes"),
            )),
            w => return Err(DecodeError::WireType(w)),
        };
        Ok((field, value))
    }
}

impl<'a> Iterator for Fields<'a> {
    type Item = Result<(u32, Value<'a>), DecodeError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.data.is_empty() {
            return None;
        }
        let r = self.field();
        if r.is_err() {
            // Nothing after a damaged field can be trusted.
            self.data = &[];
        }
        Some(r)
    }
}

fn read_vec2(data: &[u8]) -> Result<Vec2, DecodeError> {
    let mut v = Vec2::ZERO;
    for f in Fields::new(data) {
        match f? {
            (1, x) => v.x = x.as_f32(1)?,
            (2, y) => v.y = y.as_f32(2)?,
            _ => {}
        }
    }
    Ok(v)
}

fn usize_of(field: u32, v: u64) -> Result<usize, DecodeError> {
    usize::try_from(v).map_err(|_| DecodeError::Range { field, value: v })
}

// ---------------------------------------------------------------------------------------
// The hfc messages

/// The protobuf package of the hfc messages (versioned with the recording format).
pub const PACKAGE: &str = "hfc.v2";

fn role_code(r: Role) -> u64 {
    match r {
        Role::None => 0,
        Role::Leader => 1,
        Role::Follower => 2,
        Role::Antagonist => 3,
    }
}

fn role_of(field: u32, v: u64) -> Result<Role, DecodeError> {
    Ok(match v {
        0 => Role::None,
        1 => Role::Leader,
        2 => Role::Follower,
        3 => Role::Antagonist,
        _ => return Err(DecodeError::Range { field, value: v }),
    })
}

fn write_slot(w: &mut Writer<'_>, s: &SlotMsg) {
    w.vec2(1, s.pose);
    w.float(2, s.fitness);
    w.boolean(3, s.alive);
    w.uint(4, s.generation as u64);
}

/// Append `hfc.v2.WorldTick`.
pub fn write_world_tick(buf: &mut Vec<u8>, m: &WorldTickMsg) {
    let mut w = Writer(buf);
    w.uint(1, m.tick);
    w.uint(2, m.iteration as u64);
    w.uint(3, m.tick_in_iteration as u64);
    w.boolean(4, m.captured);
    w.boolean(5, m.done);
    if let Some(l) = m.leader {
        w.uint_always(6, l as u64);
    }
    for s in &m.slots {
        w.message(7, |w| write_slot(w, s));
    }
}

fn read_slot(data: &[u8]) -> Result<SlotMsg, DecodeError> {
    let mut s = SlotMsg::default();
    for f in Fields::new(data) {
        match f? {
            (1, v) => s.pose = read_vec2(v.as_bytes(1)?)?,
            (2, v) => s.fitness = v.as_f32(2)?,
            (3, v) => s.alive = v.as_bool(3)?,
            (4, v) => s.generation = v.as_u32(4)?,
            _ => {}
        }
    }
    Ok(s)
}

/// Decode `hfc.v2.WorldTick`.
pub fn read_world_tick(data: &[u8]) -> Result<WorldTickMsg, DecodeError> {
    let mut m = WorldTickMsg::default();
    for f in Fields::new(data) {
        match f? {
            (1, v) => m.tick = v.as_u64(1)?,
            (2, v) => m.iteration = v.as_u32(2)?,
            (3, v) => m.tick_in_iteration = v.as_u32(3)?,
            (4, v) => m.captured = v.as_bool(4)?,
            (5, v) => m.done = v.as_bool(5)?,
            (6, v) => m.leader = Some(usize_of(6, v.as_u64(6)?)?),
            (7, v) => m.slots.push(read_slot(v.as_bytes(7)?)?),
            _ => {}
        }
    }
    Ok(m)
}

fn write_decision(w: &mut Writer<'_>, d: &DecisionMsg) {
    w.uint(1, d.id as u64);
    w.uint(2, d.generation as u64);
    w.uint(3, role_code(d.role));
    if let Some(dp) = d.dp {
        w.vec2(4, dp);
    }
    w.vec2(5, d.velocity);
}

/// Append `hfc.v2.RobotStates`.
pub fn write_robot_states(buf: &mut Vec<u8>, m: &RobotStatesMsg) {
    let mut w = Writer(buf);
    w.uint(1, m.tick);
    w.uint(2, m.iteration as u64);
    for d in &m.robots {
        w.message(3, |w| write_decision(w, d));
    }
}

fn read_decision(data: &[u8]) -> Result<DecisionMsg, DecodeError> {
    let mut d = DecisionMsg {
        id: 0,
        generation: 0,
        role: Role::None,
        dp: None,
        velocity: Vec2::ZERO,
    };
    for f in Fields::new(data) {
        match f? {
            (1, v) => d.id = usize_of(1, v.as_u64(1)?)?,
            (2, v) => d.generation = v.as_u32(2)?,
            (3, v) => d.role = role_of(3, v.as_u64(3)?)?,
            (4, v) => d.dp = Some(read_vec2(v.as_bytes(4)?)?),
            (5, v) => d.velocity = read_vec2(v.as_bytes(5)?)?,
            _ => {}
        }
    }
    Ok(d)
}

/// Decode `hfc.v2.RobotStates`.
pub fn read_robot_states(data: &[u8]) -> Result<RobotStatesMsg, DecodeError> {
    let mut m = RobotStatesMsg::default();
    for f in Fields::new(data) {
        match f? {
            (1, v) => m.tick = v.as_u64(1)?,
            (2, v) => m.iteration = v.as_u32(2)?,
            (3, v) => m.robots.push(read_decision(v.as_bytes(3)?)?),
            _ => {}
        }
    }
    Ok(m)
}

/// Append `hfc.v2.Target`.
pub fn write_target(buf: &mut Vec<u8>, m: &TargetMsg) {
    let mut w = Writer(buf);
    w.uint(1, m.tick);
    w.uint(2, m.iteration as u64);
    w.vec2(3, m.position);
}

/// Decode `hfc.v2.Target`.
pub fn read_target(data: &[u8]) -> Result<TargetMsg, DecodeError> {
    let mut m = TargetMsg::default();
    for f in Fields::new(data) {
        match f? {
            (1, v) => m.tick = v.as_u64(1)?,
            (2, v) => m.iteration = v.as_u32(2)?,
            (3, v) => m.position = read_vec2(v.as_bytes(3)?)?,
            _ => {}
        }
    }
    Ok(m)
}

// ---------------------------------------------------------------------------------------
// Descriptors

/// A field's type in a descriptor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ty {
    Double,
    Float,
    Int64,
    Uint64,
    Int32,
    Bool,
    String,
    Uint32,
    /// A message, by full name with a leading dot (`.hfc.v2.Vec2`).
    Message(&'static str),
    /// An enum, by full name with a leading dot.
    Enum(&'static str),
}

impl Ty {
    /// `google.protobuf.FieldDescriptorProto.Type`.
    fn code(self) -> u64 {
        match self {
            Ty::Double => 1,
            Ty::Float => 2,
            Ty::Int64 => 3,
            Ty::Uint64 => 4,
            Ty::Int32 => 5,
            Ty::Bool => 8,
            Ty::String => 9,
            Ty::Message(_) => 11,
            Ty::Uint32 => 13,
            Ty::Enum(_) => 14,
        }
    }
}

/// How often a field occurs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Card {
    /// Once (proto3 implicit presence: absent means the default).
    One,
    /// proto3 `optional`: absent and the default differ.
    Optional,
    Repeated,
}

/// A field of a message descriptor.
#[derive(Debug, Clone, Copy)]
pub struct FieldDef {
    pub name: &'static str,
    pub number: u32,
    pub ty: Ty,
    pub card: Card,
}

const fn field(name: &'static str, number: u32, ty: Ty) -> FieldDef {
    FieldDef {
        name,
        number,
        ty,
        card: Card::One,
    }
}

const fn optional(name: &'static str, number: u32, ty: Ty) -> FieldDef {
    FieldDef {
        name,
        number,
        ty,
        card: Card::Optional,
    }
}

const fn repeated(name: &'static str, number: u32, ty: Ty) -> FieldDef {
    FieldDef {
        name,
        number,
        ty,
        card: Card::Repeated,
    }
}

/// A message descriptor (short name; the file gives the package).
#[derive(Debug, Clone, Copy)]
pub struct MessageDef {
    pub name: &'static str,
    pub fields: &'static [FieldDef],
}

/// An enum descriptor.
#[derive(Debug, Clone, Copy)]
pub struct EnumDef {
    pub name: &'static str,
    pub values: &'static [(&'static str, i32)],
}

/// A `.proto` file's descriptor.
#[derive(Debug, Clone, Copy)]
pub struct FileDef {
    pub name: &'static str,
    pub package: &'static str,
    pub dependencies: &'static [&'static FileDef],
    pub messages: &'static [MessageDef],
    pub enums: &'static [EnumDef],
}

/// `hfc/v2/hunt.proto`: the per-tick hfc channels.
pub static HUNT_FILE: FileDef = FileDef {
    name: "hfc/v2/hunt.proto",
    package: PACKAGE,
    dependencies: &[],
    messages: &[
        MessageDef {
            name: "Vec2",
            fields: &[field("x", 1, Ty::Float), field("y", 2, Ty::Float)],
        },
        MessageDef {
            name: "Slot",
            fields: &[
                field("pose", 1, Ty::Message(".hfc.v2.Vec2")),
                field("fitness", 2, Ty::Float),
                field("alive", 3, Ty::Bool),
                field("generation", 4, Ty::Uint32),
            ],
        },
        MessageDef {
            name: "WorldTick",
            fields: &[
                field("tick", 1, Ty::Uint64),
                field("iteration", 2, Ty::Uint32),
                field("tick_in_iteration", 3, Ty::Uint32),
                field("captured", 4, Ty::Bool),
                field("done", 5, Ty::Bool),
                optional("leader", 6, Ty::Uint32),
                repeated("slots", 7, Ty::Message(".hfc.v2.Slot")),
            ],
        },
        MessageDef {
            name: "Decision",
            fields: &[
                field("id", 1, Ty::Uint32),
                field("generation", 2, Ty::Uint32),
                field("role", 3, Ty::Enum(".hfc.v2.Role")),
                field("dp", 4, Ty::Message(".hfc.v2.Vec2")),
                field("velocity", 5, Ty::Message(".hfc.v2.Vec2")),
            ],
        },
        MessageDef {
            name: "RobotStates",
            fields: &[
                field("tick", 1, Ty::Uint64),
                field("iteration", 2, Ty::Uint32),
                repeated("robots", 3, Ty::Message(".hfc.v2.Decision")),
            ],
        },
        MessageDef {
            name: "Target",
            fields: &[
                field("tick", 1, Ty::Uint64),
                field("iteration", 2, Ty::Uint32),
                field("position", 3, Ty::Message(".hfc.v2.Vec2")),
            ],
        },
    ],
    enums: &[EnumDef {
        name: "Role",
        values: &[
            ("ROLE_NONE", 0),
            ("ROLE_LEADER", 1),
            ("ROLE_FOLLOWER", 2),
            ("ROLE_ANTAGONIST", 3),
        ],
    }],
};

static TIMESTAMP_FILE: FileDef = FileDef {
    name: "google/protobuf/timestamp.proto",
    package: "google.protobuf",
    dependencies: &[],
    messages: &[MessageDef {
        name: "Timestamp",
        fields: &[field("seconds", 1, Ty::Int64), field("nanos", 2, Ty::Int32)],
    }],
    enums: &[],
};

static DURATION_FILE: FileDef = FileDef {
    name: "google/protobuf/duration.proto",
    package: "google.protobuf",
    dependencies: &[],
    messages: &[MessageDef {
        name: "Duration",
        fields: &[field("seconds", 1, Ty::Int64), field("nanos", 2, Ty::Int32)],
    }],
    enums: &[],
};

const fn placeholder(name: &'static str) -> MessageDef {
    MessageDef { name, fields: &[] }
}

/// `foxglove/SceneUpdate.proto`: Foxglove's `foxglove.SceneUpdate` and the types it uses,
/// with the field numbers of Foxglove's published schemas.
pub static SCENE_FILE: FileDef = FileDef {
    name: "foxglove/SceneUpdate.proto",
    package: "foxglove",
    dependencies: &[&TIMESTAMP_FILE, &DURATION_FILE],
    messages: &[
        MessageDef {
            name: "Vector3",
            fields: &[
                field("x", 1, Ty::Double),
                field("y", 2, Ty::Double),
                field("z", 3, Ty::Double),
            ],
        },
        MessageDef {
            name: "Quaternion",
            fields: &[
                field("x", 1, Ty::Double),
                field("y", 2, Ty::Double),
                field("z", 3, Ty::Double),
                field("w", 4, Ty::Double),
            ],
        },
        MessageDef {
            name: "Pose",
            fields: &[
                field("position", 1, Ty::Message(".foxglove.Vector3")),
                field("orientation", 2, Ty::Message(".foxglove.Quaternion")),
            ],
        },
        MessageDef {
            name: "Color",
            fields: &[
                field("r", 1, Ty::Double),
                field("g", 2, Ty::Double),
                field("b", 3, Ty::Double),
                field("a", 4, Ty::Double),
            ],
        },
        MessageDef {
            name: "SpherePrimitive",
            fields: PRIMITIVE_FIELDS,
        },
        MessageDef {
            name: "CubePrimitive",
            fields: PRIMITIVE_FIELDS,
        },
        placeholder("KeyValuePair"),
        placeholder("ArrowPrimitive"),
        placeholder("CylinderPrimitive"),
        placeholder("LinePrimitive"),
        placeholder("TriangleListPrimitive"),
        placeholder("TextPrimitive"),
        placeholder("ModelPrimitive"),
        placeholder("SceneEntityDeletion"),
        MessageDef {
            name: "SceneEntity",
            fields: &[
                field("timestamp", 1, Ty::Message(".google.protobuf.Timestamp")),
                field("frame_id", 2, Ty::String),
                field("id", 3, Ty::String),
                field("lifetime", 4, Ty::Message(".google.protobuf.Duration")),
                field("frame_locked", 5, Ty::Bool),
                repeated("metadata", 6, Ty::Message(".foxglove.KeyValuePair")),
                repeated("arrows", 7, Ty::Message(".foxglove.ArrowPrimitive")),
                repeated("cubes", 8, Ty::Message(".foxglove.CubePrimitive")),
                repeated("spheres", 9, Ty::Message(".foxglove.SpherePrimitive")),
                repeated("cylinders", 10, Ty::Message(".foxglove.CylinderPrimitive")),
                repeated("lines", 11, Ty::Message(".foxglove.LinePrimitive")),
                repeated(
                    "triangles",
                    12,
                    Ty::Message(".foxglove.TriangleListPrimitive"),
                ),
                repeated("texts", 13, Ty::Message(".foxglove.TextPrimitive")),
                repeated("models", 14, Ty::Message(".foxglove.ModelPrimitive")),
            ],
        },
        MessageDef {
            name: "SceneUpdate",
            fields: &[
                repeated("deletions", 1, Ty::Message(".foxglove.SceneEntityDeletion")),
                repeated("entities", 2, Ty::Message(".foxglove.SceneEntity")),
            ],
        },
    ],
    enums: &[],
};

const PRIMITIVE_FIELDS: &[FieldDef] = &[
    field("pose", 1, Ty::Message(".foxglove.Pose")),
    field("size", 2, Ty::Message(".foxglove.Vector3")),
    field("color", 3, Ty::Message(".foxglove.Color")),
];

fn write_field_def(w: &mut Writer<'_>, f: &FieldDef, oneof: Option<u64>) {
    w.bytes(1, f.name.as_bytes());
    w.uint(3, f.number as u64);
    // Label: 1 optional, 3 repeated (proto3 singular fields are "optional" in descriptors).
    w.uint(4, if f.card == Card::Repeated { 3 } else { 1 });
    w.uint(5, f.ty.code());
    if let Ty::Message(t) | Ty::Enum(t) = f.ty {
        w.bytes(6, t.as_bytes());
    }
    if let Some(i) = oneof {
        w.uint_always(9, i);
    }
    w.bytes(10, json_name(f.name).as_bytes());
    if f.card == Card::Optional {
        w.boolean(17, true);
    }
}

/// protoc's `json_name`: lowerCamelCase of the field name.
fn json_name(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    let mut upper = false;
    for c in name.chars() {
        if c == '_' {
            upper = true;
        } else if upper {
            out.extend(c.to_uppercase());
            upper = false;
        } else {
            out.push(c);
        }
    }
    out
}

fn write_message_def(w: &mut Writer<'_>, m: &MessageDef) {
    w.bytes(1, m.name.as_bytes());
    // proto3 `optional` fields each get a synthetic oneof named `_field`, declared in order.
    let mut oneofs = Vec::new();
    for f in m.fields {
        let oneof = (f.card == Card::Optional).then(|| {
            oneofs.push(format!("_{}", f.name));
            (oneofs.len() - 1) as u64
        });
        w.message(2, |w| write_field_def(w, f, oneof));
    }
    for o in &oneofs {
        w.message(8, |w| w.bytes(1, o.as_bytes()));
    }
}

fn write_file_def(w: &mut Writer<'_>, f: &FileDef) {
    w.bytes(1, f.name.as_bytes());
    w.bytes(2, f.package.as_bytes());
    for d in f.dependencies {
        w.bytes(3, d.name.as_bytes());
    }
    for m in f.messages {
        w.message(4, |w| write_message_def(w, m));
    }
    for e in f.enums {
        w.message(5, |w| {
            w.bytes(1, e.name.as_bytes());
            for (name, number) in e.values {
                w.message(2, |w| {
                    w.bytes(1, name.as_bytes());
                    w.uint(2, *number as u64);
                });
            }
        });
    }
    w.bytes(12, b"proto3");
}

/// The `google.protobuf.FileDescriptorSet` of `file` and its dependencies (dependencies
/// first, each once), as MCAP's protobuf schema data.
pub fn descriptor_set(file: &FileDef) -> Vec<u8> {
    fn add<'f>(f: &'f FileDef, order: &mut Vec<&'f FileDef>) {
        for d in f.dependencies {
            add(d, order);
        }
        if !order.iter().any(|o| o.name == f.name) {
            order.push(f);
        }
    }
    let mut order = Vec::new();
    add(file, &mut order);
    let mut out = Vec::new();
    let mut w = Writer(&mut out);
    for f in order {
        w.message(1, |w| write_file_def(w, f));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn f32_any(rng: &mut rand_chacha::ChaCha8Rng) -> f32 {
        match rng.random_range(0..12) {
            0 => f32::NAN,
            1 => f32::NEG_INFINITY,
            2 => -0.0,
            3 => 0.0,
            _ => rng.random_range(-50.0f32..50.0),
        }
    }

    fn same_bits(a: Vec2, b: Vec2) -> bool {
        a.x.to_bits() == b.x.to_bits() && a.y.to_bits() == b.y.to_bits()
    }

    #[test]
    fn every_message_reads_back_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let roles = [Role::Leader, Role::Follower, Role::Antagonist, Role::None];
        for round in 0..500u64 {
            let n = rng.random_range(0..9);
            let world = WorldTickMsg {
                tick: if round % 7 == 0 { u64::MAX } else { round },
                iteration: rng.random(),
                tick_in_iteration: rng.random_range(0..3),
                captured: rng.random(),
                done: rng.random(),
                leader: rng.random_bool(0.7).then(|| rng.random_range(0..n.max(1))),
                slots: (0..n)
                    .map(|_| SlotMsg {
                        pose: Vec2::new(f32_any(&mut rng), f32_any(&mut rng)),
                        fitness: f32_any(&mut rng),
                        alive: rng.random(),
                        generation: rng.random_range(0..4),
                    })
                    .collect(),
            };
            let mut buf = Vec::new();
            write_world_tick(&mut buf, &world);
            let back = read_world_tick(&buf).expect("world tick");
            assert_eq!(back.tick, world.tick);
            assert_eq!(back.iteration, world.iteration);
            assert_eq!(back.tick_in_iteration, world.tick_in_iteration);
            assert_eq!((back.captured, back.done), (world.captured, world.done));
            assert_eq!(back.leader, world.leader);
            assert_eq!(back.slots.len(), world.slots.len());
            for (a, b) in back.slots.iter().zip(&world.slots) {
                assert!(same_bits(a.pose, b.pose));
                assert_eq!(a.fitness.to_bits(), b.fitness.to_bits());
                assert_eq!((a.alive, a.generation), (b.alive, b.generation));
            }

            let robots = RobotStatesMsg {
                tick: round,
                iteration: world.iteration,
                robots: (0..n)
                    .map(|id| DecisionMsg {
                        id,
                        generation: rng.random_range(0..4),
                        role: roles[rng.random_range(0..4)],
                        dp: rng
                            .random_bool(0.8)
                            .then(|| Vec2::new(f32_any(&mut rng), f32_any(&mut rng))),
                        velocity: Vec2::new(f32_any(&mut rng), f32_any(&mut rng)),
                    })
                    .collect(),
            };
            buf.clear();
            write_robot_states(&mut buf, &robots);
            let back = read_robot_states(&buf).expect("robot states");
            assert_eq!((back.tick, back.iteration), (robots.tick, robots.iteration));
            assert_eq!(back.robots.len(), robots.robots.len());
            for (a, b) in back.robots.iter().zip(&robots.robots) {
                assert_eq!((a.id, a.generation, a.role), (b.id, b.generation, b.role));
                assert_eq!(a.dp.is_some(), b.dp.is_some());
                if let (Some(x), Some(y)) = (a.dp, b.dp) {
                    assert!(same_bits(x, y));
                }
                assert!(same_bits(a.velocity, b.velocity));
            }

            let target = TargetMsg {
                tick: round,
                iteration: world.iteration,
                position: Vec2::new(f32_any(&mut rng), f32_any(&mut rng)),
            };
            buf.clear();
            write_target(&mut buf, &target);
            let back = read_target(&buf).expect("target");
            assert_eq!((back.tick, back.iteration), (target.tick, target.iteration));
            assert!(same_bits(back.position, target.position));
        }
    }

    #[test]
    fn damaged_messages_are_errors_not_panics() {
        let world = WorldTickMsg {
            tick: 1234,
            iteration: 7,
            tick_in_iteration: 3,
            captured: true,
            done: false,
            leader: Some(2),
            slots: vec![
                SlotMsg {
                    pose: Vec2::new(1.0, 2.0),
                    fitness: 0.5,
                    alive: true,
                    generation: 1,
                };
                4
            ],
        };
        let mut buf = Vec::new();
        write_world_tick(&mut buf, &world);
        let mut errors = 0;
        for cut in 0..buf.len() {
            // Every prefix decodes to something or to an error.
            if read_world_tick(&buf[..cut]).is_err() {
                errors += 1;
            }
        }
        assert!(errors > 0, "some cut must land inside a field");
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..2000 {
            let mut bad = buf.clone();
            let i = rng.random_range(0..bad.len());
            bad[i] ^= 1 << rng.random_range(0..8);
            let _ = read_world_tick(&bad);
            let _ = read_robot_states(&bad);
            let _ = read_target(&bad);
        }
        assert_eq!(read_world_tick(&[0x3f]), Err(DecodeError::WireType(7)));
        assert_eq!(read_world_tick(&[0x08, 0x80]), Err(DecodeError::Truncated));
    }

    /// The descriptor set, read back with this module's own reader: every file, message and
    /// field is where `google/protobuf/descriptor.proto` says, and every referenced type is
    /// defined in the set.
    #[test]
    fn descriptor_sets_are_well_formed_and_closed() {
        for (file, want_files) in [(&HUNT_FILE, 1), (&SCENE_FILE, 3)] {
            let set = descriptor_set(file);
            let mut defined = Vec::new();
            let mut referenced = Vec::new();
            let mut files = 0;
            for f in Fields::new(&set) {
                let (n, v) = f.expect("set field");
                assert_eq!(n, 1, "FileDescriptorSet.file");
                files += 1;
                let mut package = "";
                let mut messages = Vec::new();
                let mut enums = Vec::new();
                for f in Fields::new(v.as_bytes(1).unwrap()) {
                    match f.expect("file field") {
                        (2, v) => package = std::str::from_utf8(v.as_bytes(2).unwrap()).unwrap(),
                        (4, v) => messages.push(v.as_bytes(4).unwrap()),
                        (5, v) => enums.push(v.as_bytes(5).unwrap()),
                        (12, v) => assert_eq!(v.as_bytes(12).unwrap(), b"proto3"),
                        _ => {}
                    }
                }
                for e in enums {
                    let (n, name) = Fields::new(e).next().unwrap().unwrap();
                    assert_eq!(n, 1, "EnumDescriptorProto.name");
                    defined.push(format!(
                        ".{package}.{}",
                        std::str::from_utf8(name.as_bytes(1).unwrap()).unwrap()
                    ));
                }
                for m in messages {
                    for f in Fields::new(m) {
                        match f.expect("message field") {
                            (1, v) => defined.push(format!(
                                ".{package}.{}",
                                std::str::from_utf8(v.as_bytes(1).unwrap()).unwrap()
                            )),
                            (2, v) => {
                                let mut number = 0;
                                for f in Fields::new(v.as_bytes(2).unwrap()) {
                                    match f.expect("field field") {
                                        (3, v) => number = v.as_u64(3).unwrap(),
                                        (6, v) => referenced.push(
                                            String::from_utf8(v.as_bytes(6).unwrap().to_vec())
                                                .unwrap(),
                                        ),
                                        _ => {}
                                    }
                                }
                                assert!(number > 0);
                            }
                            _ => {}
                        }
                    }
                }
            }
            assert_eq!(files, want_files, "{}", file.name);
            for r in &referenced {
                assert!(defined.contains(r), "{r} is not defined in {}", file.name);
            }
        }
    }

    #[test]
    fn long_nested_messages_get_a_multi_byte_length() {
        let mut buf = Vec::new();
        let mut w = Writer(&mut buf);
        w.message(1, |w| w.bytes(2, &[7u8; 300]));
        let mut fields = Fields::new(&buf);
        let (n, v) = fields.next().unwrap().unwrap();
        assert_eq!(n, 1);
        let inner = v.as_bytes(1).unwrap();
        let (m, v) = Fields::new(inner).next().unwrap().unwrap();
        assert_eq!(m, 2);
        assert_eq!(v.as_bytes(2).unwrap(), &[7u8; 300][..]);
        assert!(fields.next().is_none());
    }
}
