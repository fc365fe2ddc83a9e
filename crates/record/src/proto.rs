//! Protobuf, the binary encoding of the per-tick channels: every message declared once, as a
//! Rust struct with prost's derive (the wire format, no code generator) whose declaration also
//! yields the descriptor MCAP carries as the channel's schema, so Foxglove, `mcap cat` and the
//! Python `mcap-protobuf-support` decode every message without this program.
//!
//! A tick is written four times over (world tick, robot states, target, scene), so its
//! encoding is most of what recording costs the hunt; protobuf is a few byte copies per
//! number where JSON formats every float as text, and gives zstd a third of the bytes.
//!
//! The crate-internal macro `proto_file!` declares one `.proto` file: its messages (fields
//! with their numbers, prost kinds and Rust types) and enums become prost structs and enums,
//! and the same tokens build the file's [`FileDef`], which [`descriptor_set`] encodes as a
//! `google.protobuf.FileDescriptorSet` (through `prost-types`), and a module of the field
//! numbers as constants. A field number is therefore written once. Every per-tick message is
//! decoded by prost; the recorder writes them in one pass on the declared numbers
//! ([`TickEncoder`] for the hfc messages, [`super::scene`] for Foxglove's;
//! [`super::pb_writer`] says why), and tests check the bytes are prost's encoding.
//! [`Fields`] is an independent reader of the raw wire format, for tests and for the framing
//! check in front of every decode.
//!
//! Invariants: every schema's data is a `FileDescriptorSet` holding the file that defines the
//! schema's message and every file it depends on; schema names are the messages' full names
//! (`hfc.v2.WorldTick`, `foxglove.SceneUpdate`). Floats are `float` (the exact `f32`) in the
//! hfc messages and `double` where Foxglove's schema says so; a scalar equal to its default is
//! not written (proto3), so a decoder that does not know a field gets its default — except
//! that floats are held as their bits (`fixed32`/`fixed64`, the same wire type and bytes, the
//! descriptor says `float`/`double`), because prost compares floats by value and would drop
//! -0.0: the bits are zero only for +0.0, so every float reads back bit for bit.

use super::messages::{
    DecisionMsg, RobotStatesMsg, SlotMsg, TargetMsg, TargetPointMsg, WorldTickMsg,
};
use super::pb_writer::Writer;
use prost::Message;

/// Foxglove's file (declared in [`super::foxglove`]), beside [`HUNT_FILE`].
pub use super::foxglove::SCENE_FILE;

// ---------------------------------------------------------------------------------------
// Declaring messages and their descriptors once

/// A message or enum of a `proto_file!`, by its full protobuf name.
pub trait Described {
    /// The full name with a leading dot (`.hfc.v2.Vec2`), as a field's `type_name` says it.
    const PROTO_NAME: &'static str;
}

impl<T: Described> Described for Option<T> {
    const PROTO_NAME: &'static str = T::PROTO_NAME;
}

impl<T: Described> Described for Vec<T> {
    const PROTO_NAME: &'static str = T::PROTO_NAME;
}

/// A field's type in a descriptor (`google.protobuf.FieldDescriptorProto.Type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ty {
    Double,
    Float,
    Int64,
    Uint64,
    Int32,
    Fixed64,
    Fixed32,
    Bool,
    String,
    Bytes,
    Uint32,
    /// A message, by full name with a leading dot (`.hfc.v2.Vec2`).
    Message(&'static str),
    /// An enum, by full name with a leading dot.
    Enum(&'static str),
}

impl Ty {
    /// `google.protobuf.FieldDescriptorProto.Type`.
    fn code(self) -> i32 {
        match self {
            Ty::Double => 1,
            Ty::Float => 2,
            Ty::Int64 => 3,
            Ty::Uint64 => 4,
            Ty::Int32 => 5,
            Ty::Fixed64 => 6,
            Ty::Fixed32 => 7,
            Ty::Bool => 8,
            Ty::String => 9,
            Ty::Message(_) => 11,
            Ty::Bytes => 12,
            Ty::Uint32 => 13,
            Ty::Enum(_) => 14,
        }
    }
}

/// How often a field occurs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Card {
    /// Once (proto3 implicit presence: absent means the default; a message may be absent).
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

impl FieldDef {
    #[doc(hidden)]
    pub const fn new(name: &'static str, number: u32, ty: Ty, card: Card) -> FieldDef {
        // A field named after a keyword is declared `r#type`; its protobuf name is `type`.
        let name = match name.as_bytes() {
            [b'r', b'#', ..] => name.split_at(2).1,
            _ => name,
        };
        FieldDef {
            name,
            number,
            ty,
            card,
        }
    }
}

/// A message descriptor (short name; the file gives the package).
#[derive(Debug, Clone, Copy)]
pub struct MessageDef {
    pub name: &'static str,
    pub fields: &'static [FieldDef],
}

/// An enum descriptor. `name` is relative to the package: `Role` at file level,
/// `SceneEntityDeletion.Type` nested in a message (one level of nesting).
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

/// Declares one `.proto` file: a `static` [`FileDef`] and, for each message, a struct with
/// `#[derive(prost::Message)]`; for each enum, a `#[derive(prost::Enumeration)]` enum.
///
/// A message is `message Name (numbers) { fields }`: `numbers` names a module of the field
/// numbers as constants (`numbers::field`), for writers that do not go through prost.
/// A field is `name: RustType = NUMBER [prost kind] (as DESCRIPTOR_TYPE)?;`, where the kind is
/// what prost's attribute takes before the tag (`uint32`, `uint32, optional`,
/// `message, optional`, `message, repeated`, `enumeration = "E"`, `bytes = "vec"`, …). The
/// descriptor's type follows from the kind; `as float` / `as double` describes a
/// `fixed32`/`fixed64` bit field as the float it holds, and an enumeration field names its
/// enum's Rust type (`as E`). The enums follow in one `enums { … }` block, each
/// `enum E = "Name" { Variant = N as "PROTO_NAME", … }`, `Name` relative to the package
/// (`Parent.Type` when Foxglove nests it in a message).
macro_rules! proto_file {
    (
        $(#[$file_attr:meta])*
        $vis:vis static $FILE:ident = $fname:literal, package $pkg:literal,
            imports [$($dep:ident),* $(,)?];
        $(
            $(#[$msg_attr:meta])*
            message $Msg:ident ($numbers:ident) {
                $(
                    $(#[$field_attr:meta])*
                    $field:ident: $rty:ty = $tag:tt [$($prost:tt)*] $(as $over:ident)?;
                )*
            }
        )*
        $(enums {
            $(
                $(#[$enum_attr:meta])*
                enum $Enum:ident = $ename:literal {
                    $( $Var:ident = $num:tt as $vname:literal, )*
                }
            )*
        })?
    ) => {
        $(
            $(#[$msg_attr])*
            #[derive(Clone, PartialEq, ::prost::Message)]
            pub struct $Msg {
                $(
                    $(#[$field_attr])*
                    #[prost($($prost)*, tag = $tag)]
                    pub $field: $rty,
                )*
            }

            impl $crate::proto::Described for $Msg {
                const PROTO_NAME: &'static str = concat!(".", $pkg, ".", stringify!($Msg));
            }

            #[doc = concat!("The field numbers of [`", stringify!($Msg), "`], by field name.")]
            #[allow(non_upper_case_globals)]
            pub mod $numbers {
                $(
                    #[doc = concat!("`", stringify!($field), "`")]
                    pub const $field: u32 = $tag;
                )*
            }
        )*
        $($(
            $(#[$enum_attr])*
            #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ::prost::Enumeration)]
            #[repr(i32)]
            pub enum $Enum {
                $( $Var = $num, )*
            }

            impl $crate::proto::Described for $Enum {
                const PROTO_NAME: &'static str = concat!(".", $pkg, ".", $ename);
            }
        )*)?

        $(#[$file_attr])*
        $vis static $FILE: $crate::proto::FileDef = $crate::proto::FileDef {
            name: $fname,
            package: $pkg,
            dependencies: &[$(&$dep),*],
            messages: &[$(
                $crate::proto::MessageDef {
                    name: stringify!($Msg),
                    fields: &[$(
                        $crate::proto::field_def!(
                            $field, $tag, $rty, [$($prost)*] $(, $over)?
                        ),
                    )*],
                },
            )*],
            enums: &[$($(
                $crate::proto::EnumDef {
                    name: $ename,
                    values: &[$(($vname, $num)),*],
                },
            )*)?],
        };
    };
}
pub(crate) use proto_file;

/// The [`FieldDef`] of one [`proto_file!`] field, from its prost kind.
#[doc(hidden)]
macro_rules! field_def {
    (@def $f:ident, $tag:tt, $ty:expr, $card:ident) => {
        $crate::proto::FieldDef::new(
            stringify!($f),
            $tag,
            $ty,
            $crate::proto::Card::$card,
        )
    };
    ($f:ident, $tag:tt, $rty:ty, [message, optional]) => {
        $crate::proto::field_def!(@def $f, $tag,
            $crate::proto::Ty::Message(
                <$rty as $crate::proto::Described>::PROTO_NAME
            ), One)
    };
    ($f:ident, $tag:tt, $rty:ty, [message, repeated]) => {
        $crate::proto::field_def!(@def $f, $tag,
            $crate::proto::Ty::Message(
                <$rty as $crate::proto::Described>::PROTO_NAME
            ), Repeated)
    };
    ($f:ident, $tag:tt, $rty:ty, [enumeration = $e:literal], $E:ident) => {
        $crate::proto::field_def!(@def $f, $tag,
            $crate::proto::Ty::Enum(
                <$E as $crate::proto::Described>::PROTO_NAME
            ), One)
    };
    ($f:ident, $tag:tt, $rty:ty, [bytes = $b:literal]) => {
        $crate::proto::field_def!(@def $f, $tag, $crate::proto::Ty::Bytes, One)
    };
    ($f:ident, $tag:tt, $rty:ty, [$k:ident], $as:ident) => {
        $crate::proto::field_def!(@def $f, $tag,
            $crate::proto::scalar_ty!($as), One)
    };
    ($f:ident, $tag:tt, $rty:ty, [$k:ident, optional]) => {
        $crate::proto::field_def!(@def $f, $tag,
            $crate::proto::scalar_ty!($k), Optional)
    };
    ($f:ident, $tag:tt, $rty:ty, [$k:ident, repeated]) => {
        $crate::proto::field_def!(@def $f, $tag,
            $crate::proto::scalar_ty!($k), Repeated)
    };
    ($f:ident, $tag:tt, $rty:ty, [$k:ident]) => {
        $crate::proto::field_def!(@def $f, $tag,
            $crate::proto::scalar_ty!($k), One)
    };
}
pub(crate) use field_def;

/// The descriptor [`Ty`] of a prost scalar kind.
#[doc(hidden)]
macro_rules! scalar_ty {
    (double) => {
        $crate::proto::Ty::Double
    };
    (float) => {
        $crate::proto::Ty::Float
    };
    (int64) => {
        $crate::proto::Ty::Int64
    };
    (uint64) => {
        $crate::proto::Ty::Uint64
    };
    (int32) => {
        $crate::proto::Ty::Int32
    };
    (fixed64) => {
        $crate::proto::Ty::Fixed64
    };
    (fixed32) => {
        $crate::proto::Ty::Fixed32
    };
    (bool) => {
        $crate::proto::Ty::Bool
    };
    (string) => {
        $crate::proto::Ty::String
    };
    (uint32) => {
        $crate::proto::Ty::Uint32
    };
}
pub(crate) use scalar_ty;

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

fn enum_proto(local_name: &str, e: &EnumDef) -> prost_types::EnumDescriptorProto {
    prost_types::EnumDescriptorProto {
        name: Some(local_name.into()),
        value: e
            .values
            .iter()
            .map(|&(name, number)| prost_types::EnumValueDescriptorProto {
                name: Some(name.into()),
                number: Some(number),
                options: None,
            })
            .collect(),
        ..Default::default()
    }
}

fn message_proto(m: &MessageDef, enums: &[EnumDef]) -> prost_types::DescriptorProto {
    use prost_types::field_descriptor_proto::Label;
    let mut out = prost_types::DescriptorProto {
        name: Some(m.name.into()),
        ..Default::default()
    };
    for f in m.fields {
        // proto3 `optional` fields each get a synthetic oneof named `_field`, declared in order.
        let oneof_index = (f.card == Card::Optional).then(|| {
            out.oneof_decl.push(prost_types::OneofDescriptorProto {
                name: Some(format!("_{}", f.name)),
                options: None,
            });
            out.oneof_decl.len() as i32 - 1
        });
        let type_name = match f.ty {
            Ty::Message(t) | Ty::Enum(t) => Some(t.into()),
            _ => None,
        };
        out.field.push(prost_types::FieldDescriptorProto {
            name: Some(f.name.into()),
            number: Some(f.number as i32),
            // proto3 singular fields are "optional" in descriptors.
            label: Some(if f.card == Card::Repeated {
                Label::Repeated
            } else {
                Label::Optional
            } as i32),
            r#type: Some(f.ty.code()),
            type_name,
            oneof_index,
            json_name: Some(json_name(f.name)),
            proto3_optional: (f.card == Card::Optional).then_some(true),
            ..Default::default()
        });
    }
    for e in enums {
        if let Some(local) = e
            .name
            .strip_prefix(m.name)
            .and_then(|r| r.strip_prefix('.'))
        {
            out.enum_type.push(enum_proto(local, e));
        }
    }
    out
}

fn file_proto(f: &FileDef) -> prost_types::FileDescriptorProto {
    prost_types::FileDescriptorProto {
        name: Some(f.name.into()),
        package: Some(f.package.into()),
        dependency: f.dependencies.iter().map(|d| d.name.into()).collect(),
        message_type: f
            .messages
            .iter()
            .map(|m| message_proto(m, f.enums))
            .collect(),
        enum_type: f
            .enums
            .iter()
            .filter(|e| !e.name.contains('.'))
            .map(|e| enum_proto(e.name, e))
            .collect(),
        syntax: Some("proto3".into()),
        ..Default::default()
    }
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
    prost_types::FileDescriptorSet {
        file: order.into_iter().map(file_proto).collect(),
    }
    .encode_to_vec()
}

// ---------------------------------------------------------------------------------------
// Reading the raw wire format

const VARINT: u8 = 0;
const FIXED64: u8 = 1;
const LEN: u8 = 2;
const FIXED32: u8 = 5;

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
    /// prost found the message inside well-formed framing invalid (a nested message torn,
    /// a field of the wrong wire type).
    #[error("protobuf: {0}")]
    Invalid(prost::DecodeError),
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

/// Decode a message, checking its framing first: a damaged top level is reported as the
/// wire walker's typed error ([`DecodeError::Truncated`], [`DecodeError::WireType`], …);
/// what prost finds wrong inside is [`DecodeError::Invalid`].
fn decode<M: Message + Default>(data: &[u8]) -> Result<M, DecodeError> {
    for f in Fields::new(data) {
        f?;
    }
    M::decode(data).map_err(DecodeError::Invalid)
}

// ---------------------------------------------------------------------------------------
// The hfc messages

/// The protobuf package of the hfc messages, named after the format that made them protobuf
/// (2). It changes only when a message changes incompatibly: fields added since (format 3's
/// `Target.targets`) keep it, as protobuf decoders skip fields they do not know.
pub const PACKAGE: &str = "hfc.v2";

/// The hfc messages as prost structs (`hfc/v2/hunt.proto`). Floats are held as their bits
/// (see the module doc).
pub mod hunt {
    proto_file! {
        /// `hfc/v2/hunt.proto`: the per-tick hfc channels.
        pub static HUNT_FILE = "hfc/v2/hunt.proto", package "hfc.v2", imports [];

        /// A point or velocity in the plane (metres, m/s); floats as bits.
        message Vec2 (vec2) {
            x: u32 = 1 [fixed32] as float;
            y: u32 = 2 [fixed32] as float;
        }

        /// One robot slot of a world tick.
        message Slot (slot) {
            /// Accepted pose.
            pose: Option<Vec2> = 1 [message, optional];
            /// Sensed fitness φ at that pose, as bits.
            fitness: u32 = 2 [fixed32] as float;
            alive: bool = 3 [bool];
            generation: u32 = 4 [uint32];
        }

        /// `/hfc/world_tick`: what the world published at a tick.
        message WorldTick (world_tick) {
            tick: u64 = 1 [uint64];
            iteration: u32 = 2 [uint32];
            tick_in_iteration: u32 = 3 [uint32];
            captured: bool = 4 [bool];
            done: bool = 5 [bool];
            /// The slot whose robot reported the leader role, if any.
            leader: Option<u32> = 6 [uint32, optional];
            slots: Vec<Slot> = 7 [message, repeated];
        }

        /// One robot's decision at a tick.
        message Decision (decision) {
            id: u32 = 1 [uint32];
            generation: u32 = 2 [uint32];
            role: i32 = 3 [enumeration = "Role"] as Role;
            /// Desired position Dp (after correction), if the robot had one.
            dp: Option<Vec2> = 4 [message, optional];
            velocity: Option<Vec2> = 5 [message, optional];
        }

        /// `/hfc/robot_state`: every robot's decision for a tick.
        message RobotStates (robot_states) {
            tick: u64 = 1 [uint64];
            iteration: u32 = 2 [uint32];
            robots: Vec<Decision> = 3 [message, repeated];
        }

        /// One target of a hunt of several (format 3).
        message TargetPoint (target_point) {
            position: Option<Vec2> = 1 [message, optional];
            /// The iteration it was captured in; absent while it is free.
            capture_iteration: Option<u32> = 2 [uint32, optional];
        }

        /// `/hfc/target`: the targets at a tick.
        message Target (target) {
            tick: u64 = 1 [uint64];
            iteration: u32 = 2 [uint32];
            /// The target in focus.
            position: Option<Vec2> = 3 [message, optional];
            /// With several targets (format 3): every one, target 0 first; empty for one.
            targets: Vec<TargetPoint> = 4 [message, repeated];
        }

        enums {
            /// A robot's role (paper §2.2).
            enum Role = "Role" {
                None = 0 as "ROLE_NONE",
                Leader = 1 as "ROLE_LEADER",
                Follower = 2 as "ROLE_FOLLOWER",
                Antagonist = 3 as "ROLE_ANTAGONIST",
            }
        }
    }
}

pub use hunt::HUNT_FILE;

impl hunt::Vec2 {
    #[cfg(test)]
    fn of(v: glam::Vec2) -> Self {
        hunt::Vec2 {
            x: v.x.to_bits(),
            y: v.y.to_bits(),
        }
    }

    fn get(&self) -> glam::Vec2 {
        glam::Vec2::new(f32::from_bits(self.x), f32::from_bits(self.y))
    }
}

fn vec2_of(v: &Option<hunt::Vec2>) -> glam::Vec2 {
    v.as_ref().map_or(glam::Vec2::ZERO, hunt::Vec2::get)
}

fn role_code(r: hfc_core::hfc::Role) -> hunt::Role {
    use hfc_core::hfc::Role;
    match r {
        Role::None => hunt::Role::None,
        Role::Leader => hunt::Role::Leader,
        Role::Follower => hunt::Role::Follower,
        Role::Antagonist => hunt::Role::Antagonist,
    }
}

fn role_of(field: u32, v: i32) -> Result<hfc_core::hfc::Role, DecodeError> {
    use hfc_core::hfc::Role;
    Ok(match hunt::Role::try_from(v) {
        Ok(hunt::Role::None) => Role::None,
        Ok(hunt::Role::Leader) => Role::Leader,
        Ok(hunt::Role::Follower) => Role::Follower,
        Ok(hunt::Role::Antagonist) => Role::Antagonist,
        Err(_) => {
            return Err(DecodeError::Range {
                field,
                value: v as u64,
            });
        }
    })
}

#[cfg(test)]
fn slot_of(s: &SlotMsg) -> hunt::Slot {
    hunt::Slot {
        pose: Some(hunt::Vec2::of(s.pose)),
        fitness: s.fitness.to_bits(),
        alive: s.alive,
        generation: s.generation,
    }
}

#[cfg(test)]
fn decision_of(d: &DecisionMsg) -> hunt::Decision {
    hunt::Decision {
        // A slot index: below the swarm's 64 robots.
        id: d.id as u32,
        generation: d.generation,
        role: role_code(d.role) as i32,
        dp: d.dp.map(hunt::Vec2::of),
        velocity: Some(hunt::Vec2::of(d.velocity)),
    }
}

/// The encoder of a tick's hfc messages: one pass each, on the declared field numbers
/// ([`super::pb_writer`] says why not prost's encoder); the bytes are prost's encoding of the
/// same message (checked on random messages by `the_tick_encoder_writes_prosts_encoding`).
#[derive(Debug, Default)]
pub struct TickEncoder;

fn write_vec2(w: &mut Writer<'_>, field: u32, v: glam::Vec2) {
    use hunt::vec2 as n;
    w.message(field, |w| {
        w.fixed32(n::x, v.x.to_bits());
        w.fixed32(n::y, v.y.to_bits());
    });
}

impl TickEncoder {
    /// Append `hfc.v2.WorldTick`.
    pub fn world_tick(&mut self, buf: &mut Vec<u8>, m: &WorldTickMsg) {
        use hunt::{slot as s, world_tick as n};
        let mut w = Writer(buf);
        w.uint(n::tick, m.tick);
        w.uint(n::iteration, u64::from(m.iteration));
        w.uint(n::tick_in_iteration, u64::from(m.tick_in_iteration));
        w.boolean(n::captured, m.captured);
        w.boolean(n::done, m.done);
        if let Some(l) = m.leader {
            // A slot index: below the swarm's 64 robots.
            w.uint_always(n::leader, u64::from(l as u32));
        }
        for slot in &m.slots {
            w.message(n::slots, |w| {
                write_vec2(w, s::pose, slot.pose);
                w.fixed32(s::fitness, slot.fitness.to_bits());
                w.boolean(s::alive, slot.alive);
                w.uint(s::generation, u64::from(slot.generation));
            });
        }
    }

    /// Append `hfc.v2.RobotStates`.
    pub fn robot_states(&mut self, buf: &mut Vec<u8>, m: &RobotStatesMsg) {
        use hunt::{decision as d, robot_states as n};
        let mut w = Writer(buf);
        w.uint(n::tick, m.tick);
        w.uint(n::iteration, u64::from(m.iteration));
        for r in &m.robots {
            w.message(n::robots, |w| {
                w.uint(d::id, u64::from(r.id as u32));
                w.uint(d::generation, u64::from(r.generation));
                // An enum is an int32 varint (sign-extended, as prost writes it).
                w.uint(d::role, i64::from(role_code(r.role) as i32) as u64);
                if let Some(dp) = r.dp {
                    write_vec2(w, d::dp, dp);
                }
                write_vec2(w, d::velocity, r.velocity);
            });
        }
    }

    /// Append `hfc.v2.Target`.
    pub fn target(&mut self, buf: &mut Vec<u8>, m: &TargetMsg) {
        use hunt::{target as n, target_point as p};
        let mut w = Writer(buf);
        w.uint(n::tick, m.tick);
        w.uint(n::iteration, u64::from(m.iteration));
        write_vec2(&mut w, n::position, m.position);
        for t in &m.targets {
            w.message(n::targets, |w| {
                write_vec2(w, p::position, t.position);
                if let Some(i) = t.capture_iteration {
                    w.uint_always(p::capture_iteration, u64::from(i));
                }
            });
        }
    }
}

/// Append `hfc.v2.WorldTick`.
pub fn write_world_tick(buf: &mut Vec<u8>, m: &WorldTickMsg) {
    TickEncoder.world_tick(buf, m);
}

/// Decode `hfc.v2.WorldTick`.
pub fn read_world_tick(data: &[u8]) -> Result<WorldTickMsg, DecodeError> {
    let w: hunt::WorldTick = decode(data)?;
    Ok(WorldTickMsg {
        tick: w.tick,
        iteration: w.iteration,
        tick_in_iteration: w.tick_in_iteration,
        captured: w.captured,
        done: w.done,
        leader: w.leader.map(|l| l as usize),
        slots: w
            .slots
            .iter()
            .map(|s| SlotMsg {
                pose: vec2_of(&s.pose),
                fitness: f32::from_bits(s.fitness),
                alive: s.alive,
                generation: s.generation,
            })
            .collect(),
    })
}

/// Append `hfc.v2.RobotStates`.
pub fn write_robot_states(buf: &mut Vec<u8>, m: &RobotStatesMsg) {
    TickEncoder.robot_states(buf, m);
}

/// Decode `hfc.v2.RobotStates`.
pub fn read_robot_states(data: &[u8]) -> Result<RobotStatesMsg, DecodeError> {
    let r: hunt::RobotStates = decode(data)?;
    let mut robots = Vec::with_capacity(r.robots.len());
    for d in &r.robots {
        robots.push(DecisionMsg {
            id: d.id as usize,
            generation: d.generation,
            role: role_of(3, d.role)?,
            dp: d.dp.as_ref().map(hunt::Vec2::get),
            velocity: vec2_of(&d.velocity),
        });
    }
    Ok(RobotStatesMsg {
        tick: r.tick,
        iteration: r.iteration,
        robots,
    })
}

/// Append `hfc.v2.Target`.
pub fn write_target(buf: &mut Vec<u8>, m: &TargetMsg) {
    TickEncoder.target(buf, m);
}

/// Decode `hfc.v2.Target`.
pub fn read_target(data: &[u8]) -> Result<TargetMsg, DecodeError> {
    let t: hunt::Target = decode(data)?;
    Ok(TargetMsg {
        tick: t.tick,
        iteration: t.iteration,
        position: vec2_of(&t.position),
        targets: t
            .targets
            .iter()
            .map(|p| TargetPointMsg {
                position: vec2_of(&p.position),
                capture_iteration: p.capture_iteration,
            })
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;
    use hfc_core::hfc::Role;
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
    fn the_tick_encoder_writes_prosts_encoding() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let roles = [Role::Leader, Role::Follower, Role::Antagonist, Role::None];
        let mut enc = TickEncoder;
        for round in 0..500u64 {
            let n = rng.random_range(0..9);
            let world = WorldTickMsg {
                tick: if round % 7 == 0 { u64::MAX } else { round % 3 },
                iteration: rng.random_range(0..3),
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
            let reference = hunt::WorldTick {
                tick: world.tick,
                iteration: world.iteration,
                tick_in_iteration: world.tick_in_iteration,
                captured: world.captured,
                done: world.done,
                leader: world.leader.map(|l| l as u32),
                slots: world.slots.iter().map(slot_of).collect(),
            };
            let mut ours = Vec::new();
            enc.world_tick(&mut ours, &world);
            assert_eq!(ours, reference.encode_to_vec(), "world tick {round}");

            let robots = RobotStatesMsg {
                tick: round % 2,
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
            let reference = hunt::RobotStates {
                tick: robots.tick,
                iteration: robots.iteration,
                robots: robots.robots.iter().map(decision_of).collect(),
            };
            ours.clear();
            enc.robot_states(&mut ours, &robots);
            assert_eq!(ours, reference.encode_to_vec(), "robot states {round}");

            let k = if rng.random_bool(0.5) {
                0
            } else {
                rng.random_range(2..17)
            };
            let target = TargetMsg {
                tick: round % 2,
                iteration: world.iteration,
                position: Vec2::new(f32_any(&mut rng), f32_any(&mut rng)),
                targets: (0..k)
                    .map(|_| TargetPointMsg {
                        position: Vec2::new(f32_any(&mut rng), f32_any(&mut rng)),
                        capture_iteration: rng.random_bool(0.5).then(|| rng.random_range(0..3)),
                    })
                    .collect(),
            };
            let reference = hunt::Target {
                tick: target.tick,
                iteration: target.iteration,
                position: Some(hunt::Vec2::of(target.position)),
                targets: target
                    .targets
                    .iter()
                    .map(|t| hunt::TargetPoint {
                        position: Some(hunt::Vec2::of(t.position)),
                        capture_iteration: t.capture_iteration,
                    })
                    .collect(),
            };
            ours.clear();
            enc.target(&mut ours, &target);
            assert_eq!(ours, reference.encode_to_vec(), "target {round}");
        }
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
                targets: (0..rng.random_range(0..4))
                    .map(|_| TargetPointMsg {
                        position: Vec2::new(f32_any(&mut rng), f32_any(&mut rng)),
                        capture_iteration: rng.random_bool(0.5).then(|| rng.random()),
                    })
                    .collect(),
            };
            buf.clear();
            write_target(&mut buf, &target);
            let back = read_target(&buf).expect("target");
            assert_eq!((back.tick, back.iteration), (target.tick, target.iteration));
            assert!(same_bits(back.position, target.position));
            assert_eq!(back.targets.len(), target.targets.len());
            for (a, b) in back.targets.iter().zip(&target.targets) {
                assert!(same_bits(a.position, b.position));
                assert_eq!(a.capture_iteration, b.capture_iteration);
            }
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
                    let mut message = String::new();
                    for f in Fields::new(m) {
                        match f.expect("message field") {
                            (1, v) => {
                                message = format!(
                                    ".{package}.{}",
                                    std::str::from_utf8(v.as_bytes(1).unwrap()).unwrap()
                                );
                                defined.push(message.clone());
                            }
                            // A nested enum (DescriptorProto.enum_type; name first).
                            (4, v) => {
                                let (n, name) =
                                    Fields::new(v.as_bytes(4).unwrap()).next().unwrap().unwrap();
                                assert_eq!(n, 1, "EnumDescriptorProto.name");
                                defined.push(format!(
                                    "{message}.{}",
                                    std::str::from_utf8(name.as_bytes(1).unwrap()).unwrap()
                                ));
                            }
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

    fn hex(b: &[u8]) -> String {
        b.iter().map(|x| format!("{x:02x}")).collect()
    }

    /// The bytes format 2's hand-written writer produced for these messages (before the
    /// messages were prost derives): recordings stay byte-compatible, -0.0 and NaN included.
    #[test]
    fn the_encoding_is_the_format_2_writers_bytes() {
        let slot = |x, y, fitness, alive, generation| SlotMsg {
            pose: Vec2::new(x, y),
            fitness,
            alive,
            generation,
        };
        let world = WorldTickMsg {
            tick: 1234,
            iteration: 7,
            tick_in_iteration: 3,
            captured: false,
            done: true,
            leader: Some(0),
            slots: vec![
                slot(1.5, -0.0, 0.25, true, 2),
                slot(0.0, f32::NAN, 0.0, false, 0),
            ],
        };
        let robots = RobotStatesMsg {
            tick: 1234,
            iteration: 7,
            robots: vec![
                DecisionMsg {
                    id: 0,
                    generation: 2,
                    role: Role::Leader,
                    dp: Some(Vec2::new(4.0, -0.0)),
                    velocity: Vec2::new(0.5, 0.0),
                },
                DecisionMsg {
                    id: 1,
                    generation: 0,
                    role: Role::None,
                    dp: None,
                    velocity: Vec2::ZERO,
                },
            ],
        };
        let target = TargetMsg {
            tick: 1234,
            iteration: 7,
            position: Vec2::new(-0.0, 8.5),
            targets: Vec::new(),
        };
        let mut buf = Vec::new();
        write_world_tick(&mut buf, &world);
        assert_eq!(
            hex(&buf),
            "08d20910071803280130003a150a0a0d0000c03f1500000080150000803e180120023a070a05150000c07f"
        );
        buf.clear();
        write_robot_states(&mut buf, &robots);
        assert_eq!(
            hex(&buf),
            "08d20910071a1710021801220a0d0000804015000000802a050d0000003f1a0408012a00"
        );
        buf.clear();
        write_target(&mut buf, &target);
        assert_eq!(hex(&buf), "08d20910071a0a0d000000801500000841");
        // The reused encoder writes the same bytes as a fresh one, tick after tick.
        let mut enc = TickEncoder;
        for m in [&world, &WorldTickMsg::default(), &world] {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            write_world_tick(&mut a, m);
            enc.world_tick(&mut b, m);
            assert_eq!(a, b);
        }
    }

    #[test]
    fn long_nested_messages_get_a_multi_byte_length() {
        use crate::foxglove::{SceneEntity, SceneUpdate};
        let update = SceneUpdate {
            entities: vec![SceneEntity {
                id: "7".repeat(300),
                ..Default::default()
            }],
            ..Default::default()
        };
        let mut buf = Vec::new();
        update.encode(&mut buf).expect("a Vec grows");
        let mut fields = Fields::new(&buf);
        let (n, v) = fields.next().unwrap().unwrap();
        assert_eq!(n, 2);
        let inner = v.as_bytes(2).unwrap();
        let (m, v) = Fields::new(inner).next().unwrap().unwrap();
        assert_eq!(m, 3);
        assert_eq!(v.as_bytes(3).unwrap(), &[b'7'; 300][..]);
        assert!(fields.next().is_none());
    }
}
