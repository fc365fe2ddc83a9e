//! shm-layout's layouts for other languages, generated from the Rust sources and checked.
//!
//! This test generates three checked-in files and fails when one differs from what it would
//! generate now ("stale"); with `UPDATE_BINDINGS=1` it rewrites them instead (temp file +
//! rename):
//! - `include/hfc_shm_layout.h`, the C header: cbindgen (as a library, with `cbindgen.toml`)
//!   reads `src/`, and the trailer adds each payload's iceoryx2 type name and the topics, taken
//!   from the Rust values;
//! - `python/hfc_shm_layout.py`, one `ctypes.Structure` per payload, the constants and
//!   `service_name`;
//! - `python/layout.json`, every payload's size, alignment, type name and field offsets, which
//!   `python/check_layout.py` compares the module with.
//!
//! The payloads and their fields are the [`payloads!`] table below, checked against the Rust
//! types: each field's type at compile time, its offset with `offset_of!`, and the fields must
//! cover the struct without a gap (every padding byte is an explicit field), so a field added,
//! removed or moved in `src/` fails here. A payload added in `src/` (a `#[type_name]`) that the
//! table lacks fails too, and so does a constant of the header the constants table lacks. The
//! header is compiled with `cc` against `_Static_assert`s of the Rust sizes, offsets and
//! constants, and the Python module is run through `check_layout.py` with `python3`; each is
//! skipped with a note where the tool is missing.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use iceoryx2::prelude::ZeroCopySend;
use shm_layout::control::{
    PROCESS_BRIDGE, PROCESS_LAUNCHER, PROCESS_RECORDER, PROCESS_ROBOT, PROCESS_TRAINER,
    PROCESS_WORLD, REQUEST_KILL, REQUEST_RESTART, REQUEST_STATUS, REQUEST_STOP, TARGET_ALL,
};
use shm_layout::header::{
    SENDER_BRIDGE, SENDER_CONTROL, SENDER_LAUNCHER, SENDER_TRAINER, SENDER_WORLD,
};
use shm_layout::robot_to_world::{PID_REMOTE, flags, role};
use shm_layout::services::MAX_SWARM_ID_LEN;
use shm_layout::world_to_robot::{OBSTACLE_BOX, OBSTACLE_DISC};
use shm_layout::*;

/// What to run to regenerate the checked-in files.
const UPDATE_HINT: &str = "UPDATE_BINDINGS=1 cargo test --release -p shm-layout --test bindings";

/// The swarm id of the example service names in `layout.json`.
const EXAMPLE_SWARM_ID: &str = "example";

/// Robot ids whose weights service names `layout.json` lists.
const EXAMPLE_ROBOT_IDS: [u32; 3] = [0, 7, MAX_ROBOTS as u32 - 1];

/// A field's type, as far as other languages need it.
#[derive(Debug, Clone, PartialEq)]
enum Ty {
    U8,
    U16,
    U32,
    U64,
    F32,
    Array(Box<Ty>, usize),
    Struct(&'static str),
}

impl Ty {
    fn python(&self) -> String {
        match self {
            Ty::U8 => "ctypes.c_uint8".into(),
            Ty::U16 => "ctypes.c_uint16".into(),
            Ty::U32 => "ctypes.c_uint32".into(),
            Ty::U64 => "ctypes.c_uint64".into(),
            Ty::F32 => "ctypes.c_float".into(),
            Ty::Array(elem, len) => format!("{} * {len}", elem.python()),
            Ty::Struct(name) => (*name).into(),
        }
    }

    /// The type in `layout.json`: `uint32`, `float32`, `uint8[3]`, `ProcessStatus[1028]`.
    fn json(&self) -> String {
        match self {
            Ty::U8 => "uint8".into(),
            Ty::U16 => "uint16".into(),
            Ty::U32 => "uint32".into(),
            Ty::U64 => "uint64".into(),
            Ty::F32 => "float32".into(),
            Ty::Array(elem, len) => format!("{}[{len}]", elem.json()),
            Ty::Struct(name) => (*name).into(),
        }
    }
}

/// The [`Ty`] of a Rust field type.
trait FieldType {
    fn ty() -> Ty;
}

macro_rules! primitive {
    ($($t:ty => $v:ident),*) => {
        $(impl FieldType for $t {
            fn ty() -> Ty {
                Ty::$v
            }
        })*
    };
}

primitive!(u8 => U8, u16 => U16, u32 => U32, u64 => U64, f32 => F32);

impl<T: FieldType, const N: usize> FieldType for [T; N] {
    fn ty() -> Ty {
        Ty::Array(Box::new(T::ty()), N)
    }
}

/// One field of a payload, with its Rust offset and size.
#[derive(Debug)]
struct Field {
    name: &'static str,
    ty: Ty,
    offset: usize,
    size: usize,
}

/// One payload, with its Rust size, alignment and iceoryx2 type name.
#[derive(Debug)]
struct Payload {
    name: &'static str,
    type_name: &'static str,
    size: usize,
    align: usize,
    fields: Vec<Field>,
}

fn type_name_of<T: ZeroCopySend>() -> &'static str {
    // SAFETY: reading the pinned name has no precondition; `unsafe` guards implementing the
    // trait, not calling this.
    unsafe { <T as ZeroCopySend>::type_name() }
}

/// The table of payloads: each struct with its fields in order and their Rust types. A field
/// named or typed differently in `src/` does not compile; one missing here fails
/// `table_covers_every_payload_and_byte`. Structs come before the structs that contain them.
macro_rules! payloads {
    ($($s:ident { $($f:ident: $t:ty),* $(,)? })*) => {
        $(impl FieldType for $s {
            fn ty() -> Ty {
                Ty::Struct(stringify!($s))
            }
        })*

        fn payloads() -> Vec<Payload> {
            vec![$({
                // Compile-time check that each field has exactly the table's type.
                let _check = |p: &$s| {
                    $(let _: $t = p.$f;)*
                };
                Payload {
                    name: stringify!($s),
                    type_name: type_name_of::<$s>(),
                    size: size_of::<$s>(),
                    align: align_of::<$s>(),
                    fields: vec![$(Field {
                        name: stringify!($f),
                        ty: <$t as FieldType>::ty(),
                        offset: core::mem::offset_of!($s, $f),
                        size: size_of::<$t>(),
                    }),*],
                }
            }),*]
        }
    };
}

payloads! {
    Header {
        layout_version: u32,
        robot_id: u32,
        generation: u32,
        _pad: u32,
        sequence: u64,
        timestamp_ns: u64,
    }
    RobotSlot {
        pose: [f32; 2],
        fitness: f32,
        generation: u32,
        alive: u8,
        lost: u8,
        _pad: [u8; 2],
    }
    WorldTick {
        header: Header,
        tick: u64,
        iteration: u32,
        tick_in_iteration: u32,
        robot_count: u32,
        captured: u8,
        done: u8,
        _pad: [u8; 2],
    }
    Obstacle {
        kind: u8,
        _pad: [u8; 3],
        center: [f32; 2],
        size: [f32; 2],
    }
    MapInfo {
        header: Header,
        width: f32,
        height: f32,
        obstacle_count: u32,
        hunters: u32,
        seed: u64,
        config_digest: u64,
    }
    RobotState {
        header: Header,
        tick: u64,
        iteration: u32,
        role: u8,
        _pad0: u8,
        flags: u16,
        pose: [f32; 2],
        velocity: [f32; 2],
        dp: [f32; 2],
        fitness: f32,
        pid: u32,
    }
    TargetState {
        header: Header,
        tick: u64,
        iteration: u32,
        _pad: u32,
        position: [f32; 2],
        target_count: u32,
        focus: u32,
        captured: u32,
        _pad1: u32,
        positions: [[f32; 2]; MAX_TARGETS],
        capture_iteration: [u32; MAX_TARGETS],
    }
    OracleTarget {
        header: Header,
        tick: u64,
        iteration: u32,
        _pad: u32,
        position: [f32; 2],
    }
    Transition {
        header: Header,
        tick: u64,
        iteration: u32,
        obs_len: u16,
        done: u8,
        _pad0: u8,
        obs: [f32; OBS_MAX],
        next_obs: [f32; OBS_MAX],
        action: [f32; 2],
        reward: f32,
        policy_version: u32,
    }
    PolicyWeights {
        header: Header,
        version: u64,
        byte_len: u64,
        network_layout: u32,
        _pad: u32,
    }
    ControlRequest {
        header: Header,
        kind: u8,
        _pad: [u8; 3],
        robot_id: u32,
        token: [u64; 2],
    }
    ProcessStatus {
        kind: u8,
        alive: u8,
        _pad0: [u8; 2],
        id: u32,
        pid: u32,
        generation: u32,
        restarts: u32,
        _pad1: u32,
        last_tick: u64,
    }
    ControlReply {
        header: Header,
        request_sequence: u64,
        kind: u8,
        accepted: u8,
        _pad: [u8; 2],
        entry_count: u32,
        entries: [ProcessStatus; MAX_PROCESSES],
    }
    WorldHealth {
        header: Header,
        tick: u64,
        deadline_misses: u64,
        drops: [u64; MAX_DROP_REASONS],
    }
    Refusals {
        header: Header,
        pid: u32,
        _pad: u32,
        drops: [u64; MAX_DROP_REASONS],
    }
}

/// Every constant of the header, by its C name (cbindgen's, after `cbindgen.toml`'s renames),
/// with its Rust value. `constants_table_matches_the_header` fails when the header has one
/// that is not here, and the C check compares each value with the header's.
fn constants() -> Vec<(&'static str, u64)> {
    vec![
        ("LAYOUT_VERSION", LAYOUT_VERSION.into()),
        ("MAX_ROBOTS", MAX_ROBOTS as u64),
        ("MAX_TARGETS", MAX_TARGETS as u64),
        ("MAX_PROCESSES", MAX_PROCESSES as u64),
        ("OBS_MAX", OBS_MAX as u64),
        ("MAX_DROP_REASONS", MAX_DROP_REASONS as u64),
        ("MAX_SWARM_ID_LEN", MAX_SWARM_ID_LEN as u64),
        ("SENDER_WORLD", SENDER_WORLD.into()),
        ("SENDER_TRAINER", SENDER_TRAINER.into()),
        ("SENDER_LAUNCHER", SENDER_LAUNCHER.into()),
        ("SENDER_CONTROL", SENDER_CONTROL.into()),
        ("SENDER_BRIDGE", SENDER_BRIDGE.into()),
        ("REQUEST_STATUS", REQUEST_STATUS.into()),
        ("REQUEST_KILL", REQUEST_KILL.into()),
        ("REQUEST_RESTART", REQUEST_RESTART.into()),
        ("REQUEST_STOP", REQUEST_STOP.into()),
        ("TARGET_ALL", TARGET_ALL.into()),
        ("PROCESS_WORLD", PROCESS_WORLD.into()),
        ("PROCESS_ROBOT", PROCESS_ROBOT.into()),
        ("PROCESS_TRAINER", PROCESS_TRAINER.into()),
        ("PROCESS_RECORDER", PROCESS_RECORDER.into()),
        ("PROCESS_LAUNCHER", PROCESS_LAUNCHER.into()),
        ("PROCESS_BRIDGE", PROCESS_BRIDGE.into()),
        ("OBSTACLE_DISC", OBSTACLE_DISC.into()),
        ("OBSTACLE_BOX", OBSTACLE_BOX.into()),
        ("PID_REMOTE", PID_REMOTE.into()),
        ("ROLE_LEADER", role::LEADER.into()),
        ("ROLE_FOLLOWER", role::FOLLOWER.into()),
        ("ROLE_ANTAGONIST", role::ANTAGONIST.into()),
        ("ROLE_NONE", role::NONE.into()),
        ("FLAG_ANNOUNCE", flags::ANNOUNCE.into()),
        ("FLAG_DP_VALID", flags::DP_VALID.into()),
        ("FLAG_LEAVING", flags::LEAVING.into()),
    ]
}

/// `WorldTick` → `WORLD_TICK`.
fn upper_snake(camel: &str) -> String {
    let mut out = String::new();
    for (i, c) in camel.chars().enumerate() {
        if c.is_ascii_uppercase() && i > 0 {
            out.push('_');
        }
        out.push(c.to_ascii_uppercase());
    }
    out
}

/// The swarm-wide topics: (constant name, topic), the topic being what
/// [`service_name`] puts after `hfc/<swarm-id>/v<layout>/`.
fn topics() -> Vec<(String, String)> {
    let prefix = format!("hfc/{EXAMPLE_SWARM_ID}/v{LAYOUT_VERSION}/");
    Service::SWARM_WIDE
        .iter()
        .map(|&service| {
            let name = service_name(EXAMPLE_SWARM_ID, service).expect("valid swarm id");
            let topic = name
                .strip_prefix(&prefix)
                .unwrap_or_else(|| panic!("{name} does not start with {prefix}"));
            (
                format!("TOPIC_{}", upper_snake(&format!("{service:?}"))),
                topic.to_string(),
            )
        })
        .collect()
}

/// `hfc/%s/v<LAYOUT_VERSION>/%s`: a printf format of the service names, checked against
/// [`service_name`].
fn service_name_format() -> String {
    let format = format!("hfc/%s/v{LAYOUT_VERSION}/%s");
    for (_, topic) in topics() {
        let name = format
            .replacen("%s", EXAMPLE_SWARM_ID, 1)
            .replacen("%s", &topic, 1);
        let service = Service::SWARM_WIDE
            .into_iter()
            .find(|&s| service_name(EXAMPLE_SWARM_ID, s).as_deref() == Ok(name.as_str()));
        assert!(service.is_some(), "{name} is not a Rust service name");
    }
    format
}

/// The topic of the per-robot weights services without the robot id:
/// `trainer/weights/robot-`, checked to give [`service_name`]'s name for every robot id.
fn policy_weights_topic_prefix() -> String {
    let prefix = format!("hfc/{EXAMPLE_SWARM_ID}/v{LAYOUT_VERSION}/");
    let name = service_name(EXAMPLE_SWARM_ID, Service::PolicyWeights { robot_id: 0 })
        .expect("valid swarm id");
    let topic = name
        .strip_prefix(&prefix)
        .and_then(|t| t.strip_suffix('0'))
        .unwrap_or_else(|| panic!("{name} is not {prefix}<topic>0"))
        .to_string();
    for robot_id in 0..MAX_ROBOTS as u32 {
        assert_eq!(
            service_name(EXAMPLE_SWARM_ID, Service::PolicyWeights { robot_id }).as_deref(),
            Ok(format!("{prefix}{topic}{robot_id}").as_str())
        );
    }
    topic
}

/// What `src/` says of one payload: its file, its iceoryx2 type name and its doc comment.
#[derive(Debug)]
struct SrcPayload {
    file: String,
    type_name: String,
    doc: Vec<String>,
}

/// Every struct of `src/` with a `#[type_name("...")]`, by name, read from the text (doc
/// comment, attributes, `pub struct Name`).
fn src_payloads() -> BTreeMap<String, SrcPayload> {
    let mut found = BTreeMap::new();
    let mut files: Vec<PathBuf> = fs::read_dir(crate_dir().join("src"))
        .expect("read src/")
        .map(|entry| entry.expect("a directory entry").path())
        .collect();
    files.sort();
    for path in files {
        let text = fs::read_to_string(&path).expect("read a source file");
        let (mut doc, mut type_name) = (Vec::new(), None);
        for line in text.lines().map(str::trim) {
            if let Some(d) = line.strip_prefix("///") {
                doc.push(d.trim().to_string());
            } else if let Some(rest) = line.strip_prefix("#[type_name(\"") {
                type_name = rest.split('"').next().map(str::to_string);
            } else if line.starts_with("#[") {
            } else if let Some(rest) = line.strip_prefix("pub struct ") {
                if let Some(type_name) = type_name.take() {
                    let name: String = rest
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    let file = path.file_name().expect("a file name").to_string_lossy();
                    let src = SrcPayload {
                        file: format!("shm-layout/src/{file}"),
                        type_name,
                        doc: std::mem::take(&mut doc),
                    };
                    found.insert(name, src);
                }
                doc.clear();
            } else {
                doc.clear();
                type_name = None;
            }
        }
    }
    found
}

/// The first paragraph of a doc comment, as one line.
fn summary(doc: &[String]) -> String {
    let lines: Vec<&str> = doc
        .iter()
        .map(String::as_str)
        .take_while(|l| !l.is_empty())
        .collect();
    lines.join(" ")
}

fn crate_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The `#define`s of the header's trailer: type names and topics, from the Rust values.
fn header_trailer() -> String {
    let mut t = String::new();
    t.push_str(
        "\n/* The iceoryx2 type name of each payload (its Rust #[type_name]): a C or C++ port\n \
         * must give iceoryx2 this name with the struct's size and alignment to open the\n \
         * swarm's services. */\n",
    );
    for p in payloads() {
        writeln!(
            t,
            "#define {}_TYPE_NAME \"{}\"",
            upper_snake(p.name),
            p.type_name
        )
        .unwrap();
    }
    t.push_str(
        "\n/* Service names: SERVICE_NAME_FORMAT with the swarm id (1 to MAX_SWARM_ID_LEN of\n \
         * A-Z, a-z, 0-9, '_', '-') and a topic; a robot's weights topic is\n \
         * TOPIC_POLICY_WEIGHTS_PREFIX followed by the robot id in decimal. */\n",
    );
    writeln!(
        t,
        "#define SERVICE_NAME_FORMAT \"{}\"",
        service_name_format()
    )
    .unwrap();
    for (name, topic) in topics() {
        writeln!(t, "#define {name} \"{topic}\"").unwrap();
    }
    writeln!(
        t,
        "#define TOPIC_POLICY_WEIGHTS_PREFIX \"{}\"",
        policy_weights_topic_prefix()
    )
    .unwrap();
    t
}

/// The C header as cbindgen generates it now.
fn generate_header() -> String {
    let mut config = cbindgen::Config::from_file(crate_dir().join("cbindgen.toml"))
        .expect("shm-layout/cbindgen.toml is readable and valid");
    // cbindgen emits only structs reachable from an exported function, unless included.
    config.export.include = payloads().iter().map(|p| p.name.to_string()).collect();
    config.trailer = Some(header_trailer());
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(crate_dir().join("src/lib.rs"))
        .generate()
        .expect("cbindgen parses shm-layout's sources");
    let mut out = Vec::new();
    bindings.write(&mut out);
    String::from_utf8(out).expect("cbindgen writes UTF-8")
}

/// The Python module as generated now.
fn generate_python() -> String {
    let mut py = String::new();
    py.push_str(&format!(
        r#""""shm-layout's payloads as ctypes structures, for iceoryx2's Python binding.

Generated from shm-layout's Rust sources by shm-layout/tests/bindings.rs; do not edit.
Regenerate with: {UPDATE_HINT}

Each class has the Rust payload's fields in order and its size and alignment (every padding
byte is an explicit ``_pad`` field, so ctypes' natural alignment gives the Rust layout and no
``_pack_`` is set), and ``type_name()`` returns the Rust ``#[type_name]``: iceoryx2 opens a
Rust service for a ctypes payload of the same type name, size and alignment. Byte order is the
host's, as in shared memory. ``check_layout.py`` compares this module with ``layout.json``.
"""

import ctypes
import re

"#
    ));
    for (name, value) in constants() {
        writeln!(py, "{name} = {value}").unwrap();
    }
    py.push('\n');
    let sources = src_payloads();
    for p in payloads() {
        writeln!(py, "\nclass {}(ctypes.Structure):", p.name).unwrap();
        let src = &sources[p.name];
        let doc = summary(&src.doc);
        assert!(
            !doc.contains("\"\"\"") && !doc.contains('\\'),
            "{}'s doc",
            p.name
        );
        writeln!(py, "    \"\"\"{doc}\n",).unwrap();
        writeln!(
            py,
            "    ``{}``, from ``{}``.\n    \"\"\"\n",
            p.type_name, src.file
        )
        .unwrap();
        py.push_str("    _fields_ = [\n");
        for f in &p.fields {
            writeln!(py, "        (\"{}\", {}),", f.name, f.ty.python()).unwrap();
        }
        py.push_str("    ]\n\n    @staticmethod\n    def type_name() -> str:\n");
        py.push_str("        \"\"\"The Rust payload's iceoryx2 type name.\"\"\"\n");
        writeln!(py, "        return \"{}\"\n", p.type_name).unwrap();
    }
    py.push_str("\nPAYLOADS = (\n");
    for p in payloads() {
        writeln!(py, "    {},", p.name).unwrap();
    }
    py.push_str(")\n\"\"\"Every payload class, in dependency order.\"\"\"\n\n");
    for (name, topic) in topics() {
        writeln!(py, "{name} = \"{topic}\"").unwrap();
    }
    writeln!(
        py,
        "TOPIC_POLICY_WEIGHTS_PREFIX = \"{}\"",
        policy_weights_topic_prefix()
    )
    .unwrap();
    py.push_str("\nTOPICS = (\n");
    for (name, _) in topics() {
        writeln!(py, "    {name},").unwrap();
    }
    py.push_str(
        ")\n\"\"\"Every swarm-wide topic (the per-robot weights topics are not listed).\"\"\"\n",
    );
    py.push_str(
        r#"
_SWARM_ID = re.compile(r"[A-Za-z0-9_-]{1,%d}\Z" % MAX_SWARM_ID_LEN)


def policy_weights_topic(robot_id: int) -> str:
    """The topic of robot ``robot_id``'s weights service."""
    if not 0 <= robot_id < MAX_ROBOTS:
        raise ValueError(f"robot id {robot_id} is out of range; robot ids are 0..{MAX_ROBOTS}")
    return f"{TOPIC_POLICY_WEIGHTS_PREFIX}{robot_id}"


def service_name(swarm_id: str, topic: str) -> str:
    """The iceoryx2 service name of ``topic`` in swarm ``swarm_id``, as the Rust
    ``shm_layout::services::service_name`` builds it: ``hfc/<swarm-id>/v<LAYOUT_VERSION>/<topic>``.

    ``topic`` is one of ``TOPICS`` or ``policy_weights_topic(robot_id)``; the swarm id matches
    ``[A-Za-z0-9_-]{1,64}``. Raises ``ValueError`` otherwise.
    """
    if not _SWARM_ID.match(swarm_id):
        raise ValueError(
            f"bad swarm id {swarm_id!r}: 1 to {MAX_SWARM_ID_LEN} of A-Z, a-z, 0-9, '_' and '-'"
        )
    if topic not in TOPICS:
        tail = topic[len(TOPIC_POLICY_WEIGHTS_PREFIX):]
        if not (
            topic.startswith(TOPIC_POLICY_WEIGHTS_PREFIX)
            and tail.isdigit()
            and str(int(tail)) == tail
            and int(tail) < MAX_ROBOTS
        ):
            raise ValueError(f"unknown topic {topic!r}; the topics are {TOPICS} and robot weights")
    return f"hfc/{swarm_id}/v{LAYOUT_VERSION}/{topic}"
"#,
    );
    py
}

/// A JSON string literal (the values here are plain ASCII names).
fn json_str(s: &str) -> String {
    assert!(
        s.chars().all(|c| c.is_ascii_graphic() || c == ' ') && !s.contains(['"', '\\']),
        "{s:?} needs escaping"
    );
    format!("\"{s}\"")
}

/// `layout.json` as generated now.
fn generate_json() -> String {
    let mut j = String::from("{\n");
    writeln!(j, "  \"layout_version\": {LAYOUT_VERSION},").unwrap();
    j.push_str("  \"constants\": {\n");
    let constants = constants();
    for (i, (name, value)) in constants.iter().enumerate() {
        let comma = if i + 1 < constants.len() { "," } else { "" };
        writeln!(j, "    {}: {value}{comma}", json_str(name)).unwrap();
    }
    j.push_str("  },\n  \"structs\": [\n");
    let payloads = payloads();
    for (i, p) in payloads.iter().enumerate() {
        j.push_str("    {\n");
        writeln!(j, "      \"name\": {},", json_str(p.name)).unwrap();
        writeln!(j, "      \"type_name\": {},", json_str(p.type_name)).unwrap();
        writeln!(j, "      \"size\": {},", p.size).unwrap();
        writeln!(j, "      \"align\": {},", p.align).unwrap();
        j.push_str("      \"fields\": [\n");
        for (k, f) in p.fields.iter().enumerate() {
            let comma = if k + 1 < p.fields.len() { "," } else { "" };
            writeln!(
                j,
                "        {{\"name\": {}, \"type\": {}, \"offset\": {}, \"size\": {}}}{comma}",
                json_str(f.name),
                json_str(&f.ty.json()),
                f.offset,
                f.size
            )
            .unwrap();
        }
        j.push_str("      ]\n");
        let comma = if i + 1 < payloads.len() { "," } else { "" };
        writeln!(j, "    }}{comma}").unwrap();
    }
    j.push_str("  ],\n  \"services\": {\n");
    writeln!(j, "    \"swarm_id\": {},", json_str(EXAMPLE_SWARM_ID)).unwrap();
    j.push_str("    \"names\": {\n");
    let mut names: Vec<(String, String)> = Vec::new();
    for &service in &Service::SWARM_WIDE {
        names.push((
            topics()[names.len()].1.clone(),
            service_name(EXAMPLE_SWARM_ID, service).expect("valid swarm id"),
        ));
    }
    for robot_id in EXAMPLE_ROBOT_IDS {
        names.push((
            format!("{}{robot_id}", policy_weights_topic_prefix()),
            service_name(EXAMPLE_SWARM_ID, Service::PolicyWeights { robot_id })
                .expect("valid swarm id"),
        ));
    }
    for (i, (topic, name)) in names.iter().enumerate() {
        let comma = if i + 1 < names.len() { "," } else { "" };
        writeln!(j, "      {}: {}{comma}", json_str(topic), json_str(name)).unwrap();
    }
    j.push_str("    }\n  }\n}\n");
    j
}

/// Compares `generated` with the checked-in file at `rel` (relative to the crate), or
/// rewrites it with `UPDATE_BINDINGS=1`: a temp file beside it, then a rename.
fn check_or_update(rel: &str, generated: &str) {
    let path = crate_dir().join(rel);
    let current = fs::read_to_string(&path).ok();
    if current.as_deref() == Some(generated) {
        return;
    }
    if std::env::var_os("UPDATE_BINDINGS").is_some_and(|v| v == "1") {
        let tmp = path.with_extension(format!("tmp.{}", std::process::id()));
        fs::create_dir_all(path.parent().expect("has a parent")).expect("create the directory");
        fs::write(&tmp, generated).unwrap_or_else(|e| panic!("write {}: {e}", tmp.display()));
        fs::rename(&tmp, &path).unwrap_or_else(|e| panic!("rename to {}: {e}", path.display()));
        println!("updated shm-layout/{rel}");
        return;
    }
    let first_difference = match &current {
        None => "the file is missing".to_string(),
        Some(current) => {
            let line = current
                .lines()
                .zip(generated.lines())
                .position(|(a, b)| a != b)
                .unwrap_or_else(|| current.lines().count().min(generated.lines().count()));
            format!("first difference at line {}", line + 1)
        }
    };
    panic!("shm-layout/{rel} is stale ({first_difference}): run {UPDATE_HINT}");
}

/// A fresh directory under cargo's temp dir for integration tests.
fn scratch_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("bindings-{name}"));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).expect("create a scratch directory");
    dir
}

/// Whether `program` runs (`program --version`).
fn have(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn c_header_is_current() {
    check_or_update("include/hfc_shm_layout.h", &generate_header());
}

#[test]
fn python_module_is_current() {
    check_or_update("python/hfc_shm_layout.py", &generate_python());
}

#[test]
fn layout_json_is_current() {
    check_or_update("python/layout.json", &generate_json());
}

#[test]
fn table_covers_every_payload_and_byte() {
    let payloads = payloads();
    for p in &payloads {
        let mut end = 0;
        for f in &p.fields {
            assert_eq!(
                f.offset, end,
                "{}.{} is at {} in Rust but the table's fields before it end at {end}: the \
                 table in tests/bindings.rs misses a field or has them out of order",
                p.name, f.name, f.offset
            );
            end += f.size;
        }
        assert_eq!(
            end, p.size,
            "{}'s fields in the table end at {end} but it is {} bytes in Rust: the table in \
             tests/bindings.rs misses a field",
            p.name, p.size
        );
        assert_eq!(p.size % p.align, 0, "{}", p.name);
    }
    // Every `#[type_name("...")]` struct of src/ is a payload of the table, by that name.
    let in_src: BTreeSet<(String, String)> = src_payloads()
        .into_iter()
        .map(|(name, src)| (name, src.type_name))
        .collect();
    let in_table: BTreeSet<(String, String)> = payloads
        .iter()
        .map(|p| (p.name.to_string(), p.type_name.to_string()))
        .collect();
    assert_eq!(
        in_src, in_table,
        "the payloads of src/ (left) differ from the table in tests/bindings.rs (right)"
    );
}

#[test]
fn constants_table_matches_the_header() {
    fn defines(text: &str) -> BTreeSet<&str> {
        text.lines()
            .filter_map(|l| l.strip_prefix("#define "))
            .filter_map(|l| l.split_whitespace().next())
            .collect()
    }
    let header = generate_header();
    let trailer = header_trailer();
    let mut defined = defines(&header);
    defined.retain(|name| *name != "HFC_SHM_LAYOUT_H" && !defines(&trailer).contains(name));
    let constants = constants();
    let table: BTreeSet<&str> = constants.iter().map(|(name, _)| *name).collect();
    assert_eq!(
        defined, table,
        "the header's constants (left) differ from constants() in tests/bindings.rs (right); \
         a new constant goes there (and a renamed one in cbindgen.toml's [export.rename])"
    );
    for p in payloads() {
        assert!(
            header.contains(&format!("typedef struct {} {{", p.name)),
            "the header lacks struct {}",
            p.name
        );
    }
}

/// A C file that includes the header and asserts the Rust sizes, alignments, offsets and
/// constants at compile time.
fn c_checks() -> String {
    let mut c = String::from(
        "/* Generated by shm-layout/tests/bindings.rs: the header against the Rust layout. */\n\
         #include <stddef.h>\n#include \"hfc_shm_layout.h\"\n\n",
    );
    for p in payloads() {
        let s = p.name;
        writeln!(
            c,
            "_Static_assert(sizeof({s}) == {}, \"size of {s}\");",
            p.size
        )
        .unwrap();
        writeln!(
            c,
            "_Static_assert(_Alignof({s}) == {}, \"align of {s}\");",
            p.align
        )
        .unwrap();
        for f in &p.fields {
            let n = f.name;
            writeln!(
                c,
                "_Static_assert(offsetof({s}, {n}) == {}, \"offset of {s}.{n}\");",
                f.offset
            )
            .unwrap();
            writeln!(
                c,
                "_Static_assert(sizeof((({s} *)0)->{n}) == {}, \"size of {s}.{n}\");",
                f.size
            )
            .unwrap();
        }
    }
    for (name, value) in constants() {
        writeln!(
            c,
            "_Static_assert({name} == {value}ull, \"value of {name}\");"
        )
        .unwrap();
    }
    c
}

#[test]
fn c_header_compiles_and_matches_the_rust_layout() {
    if !have("cc") {
        println!("note: no `cc` on PATH; the C header was not compile-checked");
        return;
    }
    let dir = scratch_dir("c");
    fs::write(dir.join("hfc_shm_layout.h"), generate_header()).expect("write the header");
    fs::write(dir.join("check.c"), c_checks()).expect("write check.c");
    for file in ["hfc_shm_layout.h", "check.c"] {
        let args = [
            "-x",
            "c",
            "-std=c11",
            "-fsyntax-only",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            file,
        ];
        let out = Command::new("cc")
            .args(args)
            .current_dir(&dir)
            .output()
            .expect("run cc");
        assert!(
            out.status.success(),
            "cc {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn python_module_matches_the_rust_layout() {
    if !have("python3") {
        println!("note: no `python3` on PATH; the Python module was not checked");
        return;
    }
    let dir = scratch_dir("python");
    fs::write(dir.join("hfc_shm_layout.py"), generate_python()).expect("write the module");
    fs::write(dir.join("layout.json"), generate_json()).expect("write layout.json");
    fs::copy(
        crate_dir().join("python/check_layout.py"),
        dir.join("check_layout.py"),
    )
    .expect("copy check_layout.py");
    let out = Command::new("python3")
        .args(["-B", "check_layout.py"])
        .current_dir(&dir)
        .output()
        .expect("run python3");
    assert!(
        out.status.success(),
        "python3 check_layout.py: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{}", String::from_utf8_lossy(&out.stdout).trim_end());
}
