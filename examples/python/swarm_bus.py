"""The swarm's topics from Python: iceoryx2's official binding plus the generated layouts.

Every topic of a swarm is a publish-subscribe service `hfc/<swarm-id>/v<layout>/<topic>` and
an event service of the same name; a sender notifies after sending, and a receiver waits on
the event with a timeout, as the Rust processes do. The ctypes structures come from
`shm-layout/python/hfc_shm_layout.py` (generated from the Rust layouts; a test keeps it
current), so a type mismatch is refused by iceoryx2 when a service is opened.

Node names follow the swarm's: `hfc/<swarm-id>/<role>`, so `iox2 node list` and
`swarm-ctl list` show what a Python process is.
"""

import ctypes
import os
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(_HERE, "..", "..", "shm-layout", "python"))

import iceoryx2 as iox2  # noqa: E402
import hfc_shm_layout as hfc  # noqa: E402

__all__ = ["iox2", "hfc", "Bus", "WorldTick", "subscribe_world_tick", "read_world_tick"]


class Bus:
    """One iceoryx2 node of a swarm and the topics it opens through it."""

    def __init__(self, swarm_id, role, join_wait=10.0):
        """`join_wait`: seconds to wait for the swarm's services to appear (a process
        started together with `swarm-launch` may come before the world has made them)."""
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.swarm_id = swarm_id
        self.join_deadline = time.monotonic() + max(0.0, join_wait)
        name = iox2.NodeName.new(f"hfc/{swarm_id}/{role}")
        self.node = iox2.NodeBuilder.new().name(name).create(iox2.ServiceType.Ipc)

    def _name(self, topic):
        return iox2.ServiceName.new(hfc.service_name(self.swarm_id, topic))

    def _pubsub(self, topic, payload, user_header=None):
        builder = self.node.service_builder(self._name(topic)).publish_subscribe(payload)
        if user_header is not None:
            builder = builder.user_header(user_header)
        # The Rust processes create the services; a process of another language only
        # opens them, so that a typo'd swarm id fails (after `join_wait`) instead of
        # waiting forever.
        return self._open(builder.open)

    def _event(self, topic):
        return self._open(self.node.service_builder(self._name(topic)).event().open)

    def _open(self, open_service):
        """`open_service()`, retried while the service does not exist yet and the join
        allowance lasts; any other error (a type mismatch, say) is raised at once."""
        while True:
            try:
                return open_service()
            except (iox2.PublishSubscribeOpenError, iox2.EventOpenError) as e:
                if "DoesNotExist" not in str(e) or time.monotonic() >= self.join_deadline:
                    raise
            time.sleep(0.05)

    def subscriber(self, topic, payload, user_header=None):
        """A subscriber of `topic` and the listener of its event service."""
        service = self._pubsub(topic, payload, user_header)
        listener = self._event(topic).listener_builder().create()
        return service.subscriber_builder().create(), listener

    def publisher(self, topic, payload):
        """A publisher of `topic` and the notifier of its event service."""
        service = self._pubsub(topic, payload)
        notifier = self._event(topic).notifier_builder().create()
        return service.publisher_builder().create(), notifier


class WorldTick:
    """A world tick copied out of shared memory: `info` is its `hfc.WorldTick` user header
    (tick, iteration, robot_count, captured, done), `slots` its `hfc.RobotSlot` array, one
    per robot of the swarm, indexed by robot id."""

    def __init__(self, info, slots):
        self.info = info
        self.slots = slots

    def __getattr__(self, name):
        # tick.tick, tick.header, tick.done ... read the user header.
        return getattr(self.info, name)


def subscribe_world_tick(bus):
    """The subscriber (and listener) of `world/tick`: a `RobotSlot` slice, one per robot,
    with a `WorldTick` user header."""
    return bus.subscriber(hfc.TOPIC_WORLD_TICK, iox2.Slice[hfc.RobotSlot], hfc.WorldTick)


def read_world_tick(sample):
    """A copy of a `world/tick` sample as a `WorldTick`, or None when it is not what a world
    sends: another layout version, another sender, or a slice of another length than its
    `robot_count`."""
    h = sample.user_header().contents
    # The number of slots as iceoryx2's sample header has it: the binding's `Slice.len()` of
    # a received sample is its length in bytes (iceoryx2 0.10), not in elements.
    n = sample.header.number_of_elements
    if (
        h.header.layout_version != hfc.LAYOUT_VERSION
        or h.header.robot_id != hfc.SENDER_WORLD
        or n != h.robot_count
    ):
        return None
    copy = (hfc.RobotSlot * n)()
    if n > 0:
        ctypes.memmove(copy, sample.payload().as_ptr(), ctypes.sizeof(copy))
    return WorldTick(hfc.WorldTick.from_buffer_copy(h), copy)


def subscribe_targets(bus):
    """The subscriber (and listener) of `world/target`: every target of the hunt, one
    `TargetState` per tick (what only the world and observers know, never a robot)."""
    return bus.subscriber(hfc.TOPIC_TARGET_STATE, hfc.TargetState)


def read_targets(sample):
    """A `world/target` sample as a dict, or None when it is not what a world sends: `tick`,
    `focus` (the index of the target in focus, the one the oracle is told) and `targets`, each
    with its `position`, `captured` and `capture_iteration` (None while free)."""
    t = hfc.TargetState.from_buffer_copy(sample.payload().contents)
    if t.header.layout_version != hfc.LAYOUT_VERSION or t.header.robot_id != hfc.SENDER_WORLD:
        return None
    k = max(1, min(t.target_count, hfc.MAX_TARGETS))
    return {
        "tick": t.tick,
        "focus": t.focus,
        "targets": [
            {
                "position": [round(t.positions[i][0], 3), round(t.positions[i][1], 3)],
                "captured": bool(t.captured >> i & 1),
                "capture_iteration": t.capture_iteration[i] or None,
            }
            for i in range(k)
        ],
    }


def wait(listener, ms):
    """Wait up to `ms` milliseconds for a notification (and take all pending ones)."""
    listener.timed_wait(iox2.Duration.from_millis(ms))
