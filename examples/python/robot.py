"""A robot of a running swarm, written in Python: takes one robot slot and hunts.

    swarm-launch --hunters 4 --external 3 --swarm-id demo &     # robots 0-2, waits for 3
    python examples/python/robot.py --swarm-id demo --id 3

It speaks the swarm's protocol over iceoryx2's official Python binding with the generated
ctypes layouts, as a Rust robot process does: it reads each world tick (a `RobotSlot` slice,
one per robot, with a `WorldTick` user header) and answers it with one
`RobotState` on `robot/state` (and notifies its event), first announcing itself until the
world has registered its generation, then commanding a velocity. It plays a strategy of its
own, not HFC: when it senses the best fitness of the team it climbs the scent (keeps its
heading while its fitness rises, turns by a random angle when it falls); otherwise it heads for
the teammate that senses best. The world clamps nothing it admits: a velocity above the
world's `max_speed` would be dropped, so `--speed` stays below it.

`--garbage` makes it publish NaN velocities once registered: the world drops and counts them
(`NonFinite`) and marks the robot lost, as it does a Rust robot's.

Exit 0 when the world's final tick was seen (with `--json`, a summary line on stdout), 1 when
no tick came for `--timeout` seconds, 2 for bad input (no such swarm, an id outside the team,
another layout version), 130 on Ctrl-C.
"""

import argparse
import ctypes
import json
import math
import os
import random
import signal
import sys
import time

from swarm_bus import Bus, hfc, iox2, read_world_tick, subscribe_world_tick, wait


class Strategy:
    """Scent climbing for the best-sensing robot, following it for the others."""

    def __init__(self, robot_id, speed, rng):
        self.id = robot_id
        self.speed = speed
        self.rng = rng
        self.heading = rng.uniform(-math.pi, math.pi)
        self.last_fitness = None

    def velocity(self, tick):
        n = len(tick.slots)
        me = tick.slots[self.id]
        alive = [i for i in range(n) if tick.slots[i].alive]
        best = max(alive, key=lambda i: tick.slots[i].fitness, default=self.id)
        if best == self.id:
            if self.last_fitness is not None and me.fitness < self.last_fitness:
                self.heading += self.rng.uniform(math.pi / 2, 3 * math.pi / 2)
            self.last_fitness = me.fitness
            return (self.speed * math.cos(self.heading), self.speed * math.sin(self.heading))
        self.last_fitness = None
        lead = tick.slots[best].pose
        dx, dy = lead[0] - me.pose[0], lead[1] - me.pose[1]
        d = math.hypot(dx, dy)
        if d < 1.0:
            return (0.0, 0.0)
        s = min(self.speed, d)
        return (s * dx / d, s * dy / d)


def world_tick_fits(t, hunters):
    """Whether a tick (already checked by `read_world_tick`) is of this team's size."""
    return hunters is None or t.robot_count == hunters


def wait_for_map(maps, listener, timeout_s):
    """The world's map header (bounds and the hunt's identity), or None."""
    give_up = time.monotonic() + timeout_s
    latest = None
    while time.monotonic() < give_up:
        wait(listener, 100)
        while True:
            sample = maps.receive()
            if sample is None:
                break
            h = sample.user_header().contents
            if h.header.layout_version == hfc.LAYOUT_VERSION and h.header.robot_id == hfc.SENDER_WORLD:
                latest = hfc.MapInfo.from_buffer_copy(h)
        if latest is not None:
            return latest
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--swarm-id", required=True)
    ap.add_argument("--id", type=int, required=True, help="the robot slot to take")
    ap.add_argument("--seed", type=int, default=0, help="seed of the strategy's turns")
    ap.add_argument("--speed", type=float, default=3.5, help="m/s, below the world's max_speed")
    ap.add_argument("--generation", type=int, default=None,
                    help="generation to announce (default: the slot's, +1 after tick 0)")
    ap.add_argument("--garbage", action="store_true", help="publish NaN velocities")
    ap.add_argument("--json", action="store_true", help="print a summary line at the end")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds without a tick")
    ap.add_argument("--join-wait", type=float, default=10.0,
                    help="seconds to wait for the swarm to appear")
    args = ap.parse_args()

    stop = {"now": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))

    try:
        bus = Bus(args.swarm_id, f"py-robot-{args.id}", args.join_wait)
        ticks, tick_events = subscribe_world_tick(bus)
        maps, map_events = bus.subscriber(hfc.TOPIC_MAP, iox2.Slice[hfc.Obstacle], hfc.MapInfo)
        states, state_events = bus.publisher(hfc.TOPIC_ROBOT_STATE, hfc.RobotState)
    except (ValueError, iox2.PublishSubscribeOpenError, iox2.EventOpenError) as e:
        print(f"robot.py: cannot join swarm {args.swarm_id!r}: {e}", file=sys.stderr)
        return 2

    info = wait_for_map(maps, map_events, args.timeout)
    if info is None:
        print(f"robot.py: no map from the world of swarm {args.swarm_id!r}", file=sys.stderr)
        return 1
    if not 0 <= args.id < info.hunters:
        print(f"robot.py: robot {args.id} is outside the team of {info.hunters}", file=sys.stderr)
        return 2

    strategy = Strategy(args.id, args.speed, random.Random(args.seed))
    generation = args.generation
    sequence = 0
    answered = set()
    counts = {"ticks": 0, "announced": 0, "acted": 0, "registered_ticks": 0}
    last_tick = time.monotonic()
    while not stop["now"]:
        wait(tick_events, 100)
        latest = None
        while True:
            sample = ticks.receive()
            if sample is None:
                break
            t = read_world_tick(sample)
            if t is not None and world_tick_fits(t, info.hunters):
                latest = t
        if latest is None:
            if time.monotonic() - last_tick > args.timeout:
                print(f"robot.py: no world tick for {args.timeout} s", file=sys.stderr)
                return 1
            continue
        t = latest
        last_tick = time.monotonic()
        if t.done:
            break
        key = (t.header.generation, t.tick)
        if key in answered:
            continue
        answered.add(key)
        counts["ticks"] += 1
        slot = t.slots[args.id]
        if generation is None:
            generation = slot.generation + (1 if t.tick > 0 else 0)
        sequence += 1
        state = hfc.RobotState()
        state.header.layout_version = hfc.LAYOUT_VERSION
        state.header.robot_id = args.id
        state.header.generation = generation
        state.header.sequence = sequence
        state.header.timestamp_ns = time.monotonic_ns()
        state.tick = t.tick
        state.iteration = t.iteration
        state.role = hfc.ROLE_NONE
        state.pose[0], state.pose[1] = slot.pose[0], slot.pose[1]
        state.fitness = slot.fitness
        state.pid = os.getpid()
        if slot.generation != generation or not slot.alive:
            state.flags = hfc.FLAG_ANNOUNCE
            counts["announced"] += 1
        else:
            counts["registered_ticks"] += 1
            vx, vy = (math.nan, 0.0) if args.garbage else strategy.velocity(t)
            state.velocity[0], state.velocity[1] = vx, vy
            counts["acted"] += 1
        states.send_copy(state)
        state_events.notify()
    if args.json:
        print(json.dumps({"robot": args.id, "generation": generation, **counts}), flush=True)
    return 130 if stop["now"] else 0


if __name__ == "__main__":
    sys.exit(main())
