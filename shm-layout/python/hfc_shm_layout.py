"""shm-layout's payloads as ctypes structures, for iceoryx2's Python binding.

Generated from shm-layout's Rust sources by shm-layout/tests/bindings.rs; do not edit.
Regenerate with: UPDATE_BINDINGS=1 cargo test --release -p shm-layout --test bindings

Each class has the Rust payload's fields in order and its size and alignment (every padding
byte is an explicit ``_pad`` field, so ctypes' natural alignment gives the Rust layout and no
``_pack_`` is set), and ``type_name()`` returns the Rust ``#[type_name]``: iceoryx2 opens a
Rust service for a ctypes payload of the same type name, size and alignment. Byte order is the
host's, as in shared memory. ``check_layout.py`` compares this module with ``layout.json``.
"""

import ctypes
import re

LAYOUT_VERSION = 5
MAX_ROBOTS = 1024
MAX_TARGETS = 16
MAX_PROCESSES = 1028
OBS_MAX = 64
MAX_DROP_REASONS = 16
MAX_SWARM_ID_LEN = 64
SENDER_WORLD = 4294967295
SENDER_TRAINER = 4294967294
SENDER_LAUNCHER = 4294967293
SENDER_CONTROL = 4294967292
SENDER_BRIDGE = 4294967291
REQUEST_STATUS = 0
REQUEST_KILL = 1
REQUEST_RESTART = 2
REQUEST_STOP = 3
TARGET_ALL = 4294967295
PROCESS_WORLD = 0
PROCESS_ROBOT = 1
PROCESS_TRAINER = 2
PROCESS_RECORDER = 3
PROCESS_LAUNCHER = 4
PROCESS_BRIDGE = 5
OBSTACLE_DISC = 0
OBSTACLE_BOX = 1
PID_REMOTE = 0
ROLE_LEADER = 0
ROLE_FOLLOWER = 1
ROLE_ANTAGONIST = 2
ROLE_NONE = 3
FLAG_ANNOUNCE = 1
FLAG_DP_VALID = 2
FLAG_LEAVING = 4


class Header(ctypes.Structure):
    """Common header of every message.

    ``hfc.Header.v5``, from ``shm-layout/src/header.rs``.
    """

    _fields_ = [
        ("layout_version", ctypes.c_uint32),
        ("robot_id", ctypes.c_uint32),
        ("generation", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("timestamp_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.Header.v5"


class RobotSlot(ctypes.Structure):
    """One robot's slot of a world tick: the tick is sent as a `[RobotSlot]` slice, one element per robot (indexed by robot id), with a [`WorldTick`] user header.

    ``hfc.RobotSlot.v5``, from ``shm-layout/src/world_to_robot.rs``.
    """

    _fields_ = [
        ("pose", ctypes.c_float * 2),
        ("fitness", ctypes.c_float),
        ("generation", ctypes.c_uint32),
        ("alive", ctypes.c_uint8),
        ("lost", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 2),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.RobotSlot.v5"


class WorldTick(ctypes.Structure):
    """User header of the world's tick `tick` (a `[RobotSlot]` slice of exactly `robot_count` elements): with the slots, everything a robot needs to compute its action for the tick.

    ``hfc.WorldTick.v5``, from ``shm-layout/src/world_to_robot.rs``.
    """

    _fields_ = [
        ("header", Header),
        ("tick", ctypes.c_uint64),
        ("iteration", ctypes.c_uint32),
        ("tick_in_iteration", ctypes.c_uint32),
        ("robot_count", ctypes.c_uint32),
        ("captured", ctypes.c_uint8),
        ("done", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 2),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.WorldTick.v5"


class Obstacle(ctypes.Structure):
    """One static obstacle; the map is sent as a `[Obstacle]` slice.

    ``hfc.Obstacle.v5``, from ``shm-layout/src/world_to_robot.rs``.
    """

    _fields_ = [
        ("kind", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 3),
        ("center", ctypes.c_float * 2),
        ("size", ctypes.c_float * 2),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.Obstacle.v5"


class MapInfo(ctypes.Structure):
    """User header of the map sample (`[Obstacle]` slice): the world's bounds and the hunt's identity. A robot compares the identity with its own flags before it takes part: a robot started with another seed, team size or config would play a different hunt, so it refuses to start (exit 2) naming the flag that differs.

    ``hfc.MapInfo.v5``, from ``shm-layout/src/world_to_robot.rs``.
    """

    _fields_ = [
        ("header", Header),
        ("width", ctypes.c_float),
        ("height", ctypes.c_float),
        ("obstacle_count", ctypes.c_uint32),
        ("hunters", ctypes.c_uint32),
        ("seed", ctypes.c_uint64),
        ("config_digest", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.MapInfo.v5"


class RobotState(ctypes.Structure):
    """A robot's state for one tick: its commanded move and what it decided.

    ``hfc.RobotState.v5``, from ``shm-layout/src/robot_to_world.rs``.
    """

    _fields_ = [
        ("header", Header),
        ("tick", ctypes.c_uint64),
        ("iteration", ctypes.c_uint32),
        ("role", ctypes.c_uint8),
        ("_pad0", ctypes.c_uint8),
        ("flags", ctypes.c_uint16),
        ("pose", ctypes.c_float * 2),
        ("velocity", ctypes.c_float * 2),
        ("dp", ctypes.c_float * 2),
        ("fitness", ctypes.c_float),
        ("pid", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.RobotState.v5"


class TargetState(ctypes.Structure):
    """The targets at a tick (world → trainer / observers only).

    ``hfc.TargetState.v5``, from ``shm-layout/src/world_to_trainer.rs``.
    """

    _fields_ = [
        ("header", Header),
        ("tick", ctypes.c_uint64),
        ("iteration", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("position", ctypes.c_float * 2),
        ("target_count", ctypes.c_uint32),
        ("focus", ctypes.c_uint32),
        ("captured", ctypes.c_uint32),
        ("_pad1", ctypes.c_uint32),
        ("positions", ctypes.c_float * 2 * 16),
        ("capture_iteration", ctypes.c_uint32 * 16),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.TargetState.v5"


class OracleTarget(ctypes.Structure):
    """The target in focus for the reference strategy `greedy-oracle`, the only robot strategy allowed to know where a target is (a baseline, not a hunter). Published by the world only when a run uses that strategy. Its fields are the first fields of [`TargetState`].

    ``hfc.OracleTarget.v5``, from ``shm-layout/src/world_to_trainer.rs``.
    """

    _fields_ = [
        ("header", Header),
        ("tick", ctypes.c_uint64),
        ("iteration", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("position", ctypes.c_float * 2),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.OracleTarget.v5"


class Transition(ctypes.Structure):
    """One transition `(obs, action, reward, next_obs, done)` of one robot.

    ``hfc.Transition.v5``, from ``shm-layout/src/robot_to_trainer.rs``.
    """

    _fields_ = [
        ("header", Header),
        ("tick", ctypes.c_uint64),
        ("iteration", ctypes.c_uint32),
        ("obs_len", ctypes.c_uint16),
        ("done", ctypes.c_uint8),
        ("_pad0", ctypes.c_uint8),
        ("obs", ctypes.c_float * 64),
        ("next_obs", ctypes.c_float * 64),
        ("action", ctypes.c_float * 2),
        ("reward", ctypes.c_float),
        ("policy_version", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.Transition.v5"


class PolicyWeights(ctypes.Structure):
    """User header of a weights sample (`[f32]` slice).

    ``hfc.PolicyWeights.v5``, from ``shm-layout/src/trainer_to_robot.rs``.
    """

    _fields_ = [
        ("header", Header),
        ("version", ctypes.c_uint64),
        ("byte_len", ctypes.c_uint64),
        ("network_layout", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.PolicyWeights.v5"


class ControlRequest(ctypes.Structure):
    """A control request.

    ``hfc.ControlRequest.v5``, from ``shm-layout/src/control.rs``.
    """

    _fields_ = [
        ("header", Header),
        ("kind", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 3),
        ("robot_id", ctypes.c_uint32),
        ("token", ctypes.c_uint64 * 2),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.ControlRequest.v5"


class ProcessStatus(ctypes.Structure):
    """One row of the launcher's process table.

    ``hfc.ProcessStatus.v5``, from ``shm-layout/src/control.rs``.
    """

    _fields_ = [
        ("kind", ctypes.c_uint8),
        ("alive", ctypes.c_uint8),
        ("_pad0", ctypes.c_uint8 * 2),
        ("id", ctypes.c_uint32),
        ("pid", ctypes.c_uint32),
        ("generation", ctypes.c_uint32),
        ("restarts", ctypes.c_uint32),
        ("_pad1", ctypes.c_uint32),
        ("last_tick", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.ProcessStatus.v5"


class ControlReply(ctypes.Structure):
    """The launcher's reply to a [`ControlRequest`].

    ``hfc.ControlReply.v5``, from ``shm-layout/src/control.rs``.
    """

    _fields_ = [
        ("header", Header),
        ("request_sequence", ctypes.c_uint64),
        ("kind", ctypes.c_uint8),
        ("accepted", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8 * 2),
        ("entry_count", ctypes.c_uint32),
        ("entries", ProcessStatus * 1028),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.ControlReply.v5"


class WorldHealth(ctypes.Structure):
    """The world's counters since it (re)started.

    ``hfc.WorldHealth.v5``, from ``shm-layout/src/world_to_observers.rs``.
    """

    _fields_ = [
        ("header", Header),
        ("tick", ctypes.c_uint64),
        ("deadline_misses", ctypes.c_uint64),
        ("drops", ctypes.c_uint64 * 16),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.WorldHealth.v5"


class Refusals(ctypes.Structure):
    """One process's refused messages since it started.

    ``hfc.Refusals.v5``, from ``shm-layout/src/process_to_observers.rs``.
    """

    _fields_ = [
        ("header", Header),
        ("pid", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("drops", ctypes.c_uint64 * 16),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust payload's iceoryx2 type name."""
        return "hfc.Refusals.v5"


PAYLOADS = (
    Header,
    RobotSlot,
    WorldTick,
    Obstacle,
    MapInfo,
    RobotState,
    TargetState,
    OracleTarget,
    Transition,
    PolicyWeights,
    ControlRequest,
    ProcessStatus,
    ControlReply,
    WorldHealth,
    Refusals,
)
"""Every payload class, in dependency order."""

TOPIC_WORLD_TICK = "world/tick"
TOPIC_ROBOT_STATE = "robot/state"
TOPIC_MAP = "world/map"
TOPIC_TARGET_STATE = "world/target"
TOPIC_ORACLE_TARGET = "world/oracle-target"
TOPIC_TRANSITION = "robot/transition"
TOPIC_CONTROL_REQUEST = "control/request"
TOPIC_CONTROL_REPLY = "control/reply"
TOPIC_WORLD_HEALTH = "world/health"
TOPIC_REFUSALS = "refusals"
TOPIC_POLICY_WEIGHTS_PREFIX = "trainer/weights/robot-"

TOPICS = (
    TOPIC_WORLD_TICK,
    TOPIC_ROBOT_STATE,
    TOPIC_MAP,
    TOPIC_TARGET_STATE,
    TOPIC_ORACLE_TARGET,
    TOPIC_TRANSITION,
    TOPIC_CONTROL_REQUEST,
    TOPIC_CONTROL_REPLY,
    TOPIC_WORLD_HEALTH,
    TOPIC_REFUSALS,
)
"""Every swarm-wide topic (the per-robot weights topics are not listed)."""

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
