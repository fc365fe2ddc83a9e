#ifndef HFC_SHM_LAYOUT_H
#define HFC_SHM_LAYOUT_H

/* Generated from shm-layout's Rust sources by cbindgen (tests/bindings.rs); do not edit. */

#include <stdint.h>

// Version of every layout in this crate. Bump it whenever any payload's bytes change (field
// added, removed, reordered, resized, or a constant such as [`MAX_ROBOTS`] changed), and update
// the `.v<N>` suffix of every `#[type_name]` with it (a test checks they agree).
#define LAYOUT_VERSION 5

// Largest number of robots a swarm can have: the longest `[RobotSlot]` slice of a world tick,
// the number of rows a [`ControlReply`] holds, the number every per-robot transport capacity
// is sized for, and the bound of a robot id in a service name. A swarm's tick carries only
// its own robots' slots, so a small swarm pays nothing for this bound; what stops a large
// swarm on a given host first is usually the host (open files, `/dev/shm`), checked when a
// swarm starts.
#define MAX_ROBOTS 1024

// [`ControlRequest::kind`]: reply with the process table, change nothing.
#define REQUEST_STATUS 0

// [`ControlRequest::kind`]: kill the process (SIGKILL); the restart policy then applies.
#define REQUEST_KILL 1

// [`ControlRequest::kind`]: stop and start the process again with a new generation.
#define REQUEST_RESTART 2

// [`ControlRequest::kind`]: stop the process (or the whole swarm) cleanly, no restart.
#define REQUEST_STOP 3

// [`ControlRequest::robot_id`] that addresses every process of the swarm.
#define TARGET_ALL UINT32_MAX

// [`ProcessStatus::kind`] values.
#define PROCESS_WORLD 0

// A `swarm-robot` process.
#define PROCESS_ROBOT 1

// The `swarm-trainer` process.
#define PROCESS_TRAINER 2

// A recorder process.
#define PROCESS_RECORDER 3

// The launcher itself.
#define PROCESS_LAUNCHER 4

// A `swarm-bridge` process (split launches).
#define PROCESS_BRIDGE 5

// Entries of a [`ControlReply`]: every robot plus world, trainer and bridge, and one spare.
#define MAX_PROCESSES (MAX_ROBOTS + 4)

// Sender id of the world process in [`Header::robot_id`].
#define SENDER_WORLD UINT32_MAX

// Sender id of the trainer process in [`Header::robot_id`].
#define SENDER_TRAINER (UINT32_MAX - 1)

// Sender id of the launcher (supervisor) in [`Header::robot_id`].
#define SENDER_LAUNCHER (UINT32_MAX - 2)

// Sender id of a control client (`swarm-ctl`) in [`Header::robot_id`].
#define SENDER_CONTROL (UINT32_MAX - 3)

// Sender id of a Zenoh bridge (`swarm-bridge`) in [`Header::robot_id`].
#define SENDER_BRIDGE (UINT32_MAX - 4)

// Capacity of [`Transition::obs`] and [`Transition::next_obs`], in floats.
#define OBS_MAX 64

// [`RobotState::pid`] of a state that reached this host through a bridge: the sender runs
// on another host, so its liveness cannot be probed here (no real process has pid 0).
#define PID_REMOTE 0

// The robot with the best sensed fitness of the iteration.
#define ROLE_LEADER 0

// A robot that follows the leader's formation.
#define ROLE_FOLLOWER 1

// A robot that explores against the swarm's direction.
#define ROLE_ANTAGONIST 2

// No role: not yet assigned, lost, or a strategy without roles.
#define ROLE_NONE 3

// The robot has (re)started and asks to be registered with `header.generation`; the
// state's motion fields are not an action and must not be applied.
#define FLAG_ANNOUNCE (1 << 0)

// [`RobotState::dp`](super::RobotState::dp) holds a desired position.
#define FLAG_DP_VALID (1 << 1)

// The robot is leaving cleanly (stop request); it will send nothing after this state.
#define FLAG_LEAVING (1 << 2)

// Longest accepted swarm id, in bytes.
#define MAX_SWARM_ID_LEN 64

// Number of drop-reason counters in [`WorldHealth::drops`] (room to spare; the library's
// `lockstep::DropReason` names the ones in use, by index).
#define MAX_DROP_REASONS 16

// [`Obstacle::kind`] of a disc: `size = [radius, 0]`.
#define OBSTACLE_DISC 0

// [`Obstacle::kind`] of an axis-aligned box: `size = [half_width, half_height]`.
#define OBSTACLE_BOX 1

// Largest number of targets of one hunt: the length of [`TargetState::positions`] and
// [`TargetState::capture_iteration`], and the bits of [`TargetState::captured`] in use.
#define MAX_TARGETS 16

// Common header of every message.
typedef struct Header {
  // [`LAYOUT_VERSION`] of the sender's build.
  uint32_t layout_version;
  // Sender id: a robot's id (`0..MAX_ROBOTS`), or one of the `SENDER_*` constants for the
  // other processes.
  uint32_t robot_id;
  // Process-start generation the launcher gave the sender (argv/env). A receiver accepts a
  // robot's message only from the generation it registered for that robot's slot.
  uint32_t generation;
  // Always 0; makes the padding before `sequence` explicit.
  uint32_t _pad;
  // Per-sender, per-service message counter, starting at 0 and incremented by 1 per message.
  uint64_t sequence;
  // Send time, nanoseconds of `CLOCK_MONOTONIC` (comparable between processes of one host,
  // not between hosts, not wall-clock time).
  uint64_t timestamp_ns;
} Header;

// One robot's slot of a world tick: the tick is sent as a `[RobotSlot]` slice, one element
// per robot (indexed by robot id), with a [`WorldTick`] user header.
typedef struct RobotSlot {
  // Accepted pose after the world applied the previous tick's moves, metres.
  float pose[2];
  // Fitness the world sensed at `pose` (higher is closer to the target).
  float fitness;
  // Generation the world has registered for this slot; a state of another generation is
  // ignored.
  uint32_t generation;
  // 1 if a robot occupies the slot (registered and not lost), else 0.
  uint8_t alive;
  // 1 if the robot missed `lost_after` deadlines in a row; its body stays as an obstacle.
  uint8_t lost;
  // Always 0.
  uint8_t _pad[2];
} RobotSlot;

// User header of the world's tick `tick` (a `[RobotSlot]` slice of exactly `robot_count`
// elements): with the slots, everything a robot needs to compute its action for the tick.
//
// The slice is as long as the swarm (`--hunters`, at most [`MAX_ROBOTS`](crate::MAX_ROBOTS)); a sample whose
// slice length differs from `robot_count` is malformed.
typedef struct WorldTick {
  // `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
  struct Header header;
  // Global tick counter, strictly increasing by 1.
  uint64_t tick;
  // Current iteration (the target moves once at the start of each).
  uint32_t iteration;
  // Tick within the iteration; 0 means the iteration just began (strategies re-run).
  uint32_t tick_in_iteration;
  // Number of slots in the sample's `[RobotSlot]` slice (the swarm's size), at most
  // [`MAX_ROBOTS`](crate::MAX_ROBOTS).
  uint32_t robot_count;
  // 1 once the target is captured.
  uint8_t captured;
  // 1 if the run is over; robots stop after this tick.
  uint8_t done;
  // Always 0.
  uint8_t _pad[2];
} WorldTick;

// One static obstacle; the map is sent as a `[Obstacle]` slice.
typedef struct Obstacle {
  // [`OBSTACLE_DISC`] or [`OBSTACLE_BOX`].
  uint8_t kind;
  // Always 0.
  uint8_t _pad[3];
  // Centre, metres.
  float center[2];
  // `[radius, 0]` for a disc, `[half_width, half_height]` for a box, metres.
  float size[2];
} Obstacle;

// User header of the map sample (`[Obstacle]` slice): the world's bounds and the hunt's
// identity. A robot compares the identity with its own flags before it takes part: a robot
// started with another seed, team size or config would play a different hunt, so it refuses
// to start (exit 2) naming the flag that differs.
typedef struct MapInfo {
  // `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
  struct Header header;
  // World width, metres; the world spans `x in [0, width]`.
  float width;
  // World height, metres; the world spans `y in [0, height]`.
  float height;
  // Number of obstacles in the slice (equals the slice length).
  uint32_t obstacle_count;
  // The hunt's team size (`--hunters`).
  uint32_t hunters;
  // The hunt's seed (`--seed`).
  uint64_t seed;
  // Digest of the hunt's config (`hfc_core::config::Config::digest`: everything but the
  // host-local `[swarm]` supervision section).
  uint64_t config_digest;
} MapInfo;

// A robot's state for one tick: its commanded move and what it decided.
typedef struct RobotState {
  // `robot_id` is the robot's id; `generation` its process generation.
  struct Header header;
  // World tick this state answers.
  uint64_t tick;
  // Iteration of that tick.
  uint32_t iteration;
  // One of the [`role`] constants.
  uint8_t role;
  // Always 0.
  uint8_t _pad0;
  // Bits of [`flags`].
  uint16_t flags;
  // The robot's pose as it believes it (the accepted pose of the tick it answers), metres.
  float pose[2];
  // Commanded velocity for this tick, metres per tick-second; the world clamps and applies it.
  float velocity[2];
  // Desired position Dp of the strategy, metres (valid if `flags & DP_VALID`).
  float dp[2];
  // Echo of the fitness the world sensed for this robot in the tick it answers.
  float fitness;
  // The sender's process id: lets the world tell a slow robot from a dead or stopped one.
  // [`PID_REMOTE`] when the state came from another host.
  uint32_t pid;
} RobotState;

// The targets at a tick (world → trainer / observers only).
//
// Slots `0..target_count` of the arrays hold the targets, target 0 first; the slots beyond
// are zero. Bit `k` of `captured` is set exactly when `capture_iteration[k]` is not 0. One
// target (the paper's hunt) is `target_count = 1`, `focus = 0`, `positions[0] = position`.
typedef struct TargetState {
  // `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
  struct Header header;
  // World tick of the positions.
  uint64_t tick;
  // Iteration of that tick.
  uint32_t iteration;
  // Always 0.
  uint32_t _pad;
  // Position of the target in focus (`positions[focus]`), metres: the one the oracle is
  // told, the free target nearest to the live hunters' centroid.
  float position[2];
  // Number of targets of the hunt, 1..=[`MAX_TARGETS`].
  uint32_t target_count;
  // Index of the target in focus, below `target_count`.
  uint32_t focus;
  // Bit `k` set: target `k` is captured (it stopped where it was caught).
  uint32_t captured;
  // Always 0.
  uint32_t _pad1;
  // Every target's position, metres, target 0 first.
  float positions[MAX_TARGETS][2];
  // The iteration each target was captured in; 0 while it is free (iterations count
  // from 1).
  uint32_t capture_iteration[MAX_TARGETS];
} TargetState;

// The target in focus for the reference strategy `greedy-oracle`, the only robot strategy
// allowed to know where a target is (a baseline, not a hunter). Published by the world only
// when a run uses that strategy. Its fields are the first fields of [`TargetState`].
typedef struct OracleTarget {
  // `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
  struct Header header;
  // World tick of the position.
  uint64_t tick;
  // Iteration of that tick.
  uint32_t iteration;
  // Always 0.
  uint32_t _pad;
  // Position of the target in focus, metres.
  float position[2];
} OracleTarget;

// One transition `(obs, action, reward, next_obs, done)` of one robot.
typedef struct Transition {
  // `robot_id` is the robot's id; `generation` its process generation.
  struct Header header;
  // World tick at which `obs` was observed.
  uint64_t tick;
  // Iteration of that tick.
  uint32_t iteration;
  // Number of meaningful floats in `obs` and `next_obs` (at most [`OBS_MAX`]).
  uint16_t obs_len;
  // 1 if `next_obs` is terminal (the TD target must not bootstrap from it).
  uint8_t done;
  // Always 0.
  uint8_t _pad0;
  // Observation before the action.
  float obs[OBS_MAX];
  // Observation after the action.
  float next_obs[OBS_MAX];
  // Action taken (planner output).
  float action[2];
  // Reward received for the action.
  float reward;
  // Version of the actor weights the robot acted with ([`PolicyWeights::version`](crate::PolicyWeights::version),
  // saturated to `u32::MAX`); 0 = the policy it started
  // with. The trainer reports it, so a test can see which weights reached which robot.
  uint32_t policy_version;
} Transition;

// User header of a weights sample (`[f32]` slice).
typedef struct PolicyWeights {
  // `robot_id` is the robot the weights are for; sender is the trainer.
  struct Header header;
  // Weights version, strictly increasing per robot; a robot ignores a version not newer than
  // the one it runs.
  uint64_t version;
  // Length of the weight slice in bytes (`4 * number of floats`).
  uint64_t byte_len;
  // Version of the actor network's parameter layout (layer sizes and order). A robot refuses
  // weights of a network layout it was not built for. Distinct from
  // `header.layout_version`, which is the message layout.
  uint32_t network_layout;
  // Always 0.
  uint32_t _pad;
} PolicyWeights;

// A control request.
typedef struct ControlRequest {
  // `robot_id` is [`SENDER_CONTROL`](crate::header::SENDER_CONTROL); `sequence` identifies
  // the request.
  struct Header header;
  // One of the `REQUEST_*` constants.
  uint8_t kind;
  // Always 0.
  uint8_t _pad[3];
  // Robot the request is for, or [`TARGET_ALL`].
  uint32_t robot_id;
  // The launcher's control token (from its token file, readable only by its user); a
  // request that changes the swarm (kill, restart, stop) without it is refused. A status
  // request needs none.
  uint64_t token[2];
} ControlRequest;

// One row of the launcher's process table.
typedef struct ProcessStatus {
  // One of the `PROCESS_*` constants.
  uint8_t kind;
  // 1 if the process is running (started and not yet reaped), else 0.
  uint8_t alive;
  // Always 0.
  uint8_t _pad0[2];
  // Robot id for a robot, 0 for the other kinds.
  uint32_t id;
  // OS process id of the current incarnation (0 if none).
  uint32_t pid;
  // Generation of the current incarnation.
  uint32_t generation;
  // Number of restarts so far.
  uint32_t restarts;
  // Always 0.
  uint32_t _pad1;
  // Last world tick the process was seen answering.
  uint64_t last_tick;
} ProcessStatus;

// The launcher's reply to a [`ControlRequest`].
typedef struct ControlReply {
  // `robot_id` is [`SENDER_LAUNCHER`](crate::header::SENDER_LAUNCHER).
  struct Header header;
  // `header.sequence` of the request this answers.
  uint64_t request_sequence;
  // Echo of the request's kind.
  uint8_t kind;
  // 1 if the request was carried out (or is being carried out), 0 if refused.
  uint8_t accepted;
  // Always 0.
  uint8_t _pad[2];
  // Number of rows in use (`entries[..entry_count]`).
  uint32_t entry_count;
  // The process table.
  struct ProcessStatus entries[MAX_PROCESSES];
} ControlReply;

// The world's counters since it (re)started.
typedef struct WorldHealth {
  // `robot_id` is [`SENDER_WORLD`](crate::header::SENDER_WORLD).
  struct Header header;
  // The world tick the counts are as of.
  uint64_t tick;
  // Deadlines missed by robots, all slots together.
  uint64_t deadline_misses;
  // Robot messages refused, per reason index.
  uint64_t drops[MAX_DROP_REASONS];
} WorldHealth;

// One process's refused messages since it started.
typedef struct Refusals {
  // `robot_id` names the process: a robot's id or a `SENDER_*` constant.
  struct Header header;
  // The publishing process's pid (an observer also checks it against iceoryx2's).
  uint32_t pid;
  // Always 0.
  uint32_t _pad;
  // Messages refused, per reason index (the library's `lockstep::DropReason`).
  uint64_t drops[MAX_DROP_REASONS];
} Refusals;



#endif  /* HFC_SHM_LAYOUT_H */


/* The iceoryx2 type name of each payload (its Rust #[type_name]): a C or C++ port
 * must give iceoryx2 this name with the struct's size and alignment to open the
 * swarm's services. */
#define HEADER_TYPE_NAME "hfc.Header.v5"
#define ROBOT_SLOT_TYPE_NAME "hfc.RobotSlot.v5"
#define WORLD_TICK_TYPE_NAME "hfc.WorldTick.v5"
#define OBSTACLE_TYPE_NAME "hfc.Obstacle.v5"
#define MAP_INFO_TYPE_NAME "hfc.MapInfo.v5"
#define ROBOT_STATE_TYPE_NAME "hfc.RobotState.v5"
#define TARGET_STATE_TYPE_NAME "hfc.TargetState.v5"
#define ORACLE_TARGET_TYPE_NAME "hfc.OracleTarget.v5"
#define TRANSITION_TYPE_NAME "hfc.Transition.v5"
#define POLICY_WEIGHTS_TYPE_NAME "hfc.PolicyWeights.v5"
#define CONTROL_REQUEST_TYPE_NAME "hfc.ControlRequest.v5"
#define PROCESS_STATUS_TYPE_NAME "hfc.ProcessStatus.v5"
#define CONTROL_REPLY_TYPE_NAME "hfc.ControlReply.v5"
#define WORLD_HEALTH_TYPE_NAME "hfc.WorldHealth.v5"
#define REFUSALS_TYPE_NAME "hfc.Refusals.v5"

/* Service names: SERVICE_NAME_FORMAT with the swarm id (1 to MAX_SWARM_ID_LEN of
 * A-Z, a-z, 0-9, '_', '-') and a topic; a robot's weights topic is
 * TOPIC_POLICY_WEIGHTS_PREFIX followed by the robot id in decimal. */
#define SERVICE_NAME_FORMAT "hfc/%s/v5/%s"
#define TOPIC_WORLD_TICK "world/tick"
#define TOPIC_ROBOT_STATE "robot/state"
#define TOPIC_MAP "world/map"
#define TOPIC_TARGET_STATE "world/target"
#define TOPIC_ORACLE_TARGET "world/oracle-target"
#define TOPIC_TRANSITION "robot/transition"
#define TOPIC_CONTROL_REQUEST "control/request"
#define TOPIC_CONTROL_REPLY "control/reply"
#define TOPIC_WORLD_HEALTH "world/health"
#define TOPIC_REFUSALS "refusals"
#define TOPIC_POLICY_WEIGHTS_PREFIX "trainer/weights/robot-"
