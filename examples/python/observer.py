"""Watch a running hunt from Python: print every world tick until the hunt is over.

    python examples/python/observer.py --swarm-id demo            # one line per tick
    python examples/python/observer.py --swarm-id demo --json     # JSON lines
    python examples/python/observer.py --swarm-id demo --json --targets  # and every target

Only reads: it opens the swarm's `world/tick` topic with iceoryx2's official Python binding
and the generated ctypes layouts (a `RobotSlot` slice, one per robot, with a `WorldTick` user
header), and drops a message whose layout version or sender is not the world's or whose slice
is not `robot_count` long. With `--targets` it also reads `world/target` (a `TargetState`:
every target of the hunt with its capture) and adds the newest to each tick's record. Exit 0 when the world's final tick (`done`) was seen, 1 when no tick came
for `--timeout` seconds, 2 for bad input (no such swarm).
"""

import argparse
import json
import os
import sys
import time

from swarm_bus import (
    Bus, hfc, iox2, read_targets, read_world_tick, subscribe_targets, subscribe_world_tick, wait,
)

ROLE_NAMES = {
    hfc.ROLE_LEADER: "leader",
    hfc.ROLE_FOLLOWER: "follower",
    hfc.ROLE_ANTAGONIST: "antagonist",
    hfc.ROLE_NONE: "-",
}


def tick_record(t):
    """A world tick as a plain dict."""
    return {
        "tick": t.tick,
        "iteration": t.iteration,
        "captured": bool(t.captured),
        "done": bool(t.done),
        "robots": [
            {
                "pose": [round(t.slots[i].pose[0], 3), round(t.slots[i].pose[1], 3)],
                "fitness": round(t.slots[i].fitness, 3),
                "alive": bool(t.slots[i].alive),
            }
            for i in range(len(t.slots))
        ],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--swarm-id", required=True)
    ap.add_argument("--json", action="store_true", help="one JSON object per tick")
    ap.add_argument("--targets", action="store_true",
                    help="also read the targets (world/target) into each record")
    ap.add_argument("--count", type=int, default=0, help="stop after this many ticks")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds without a tick")
    ap.add_argument("--join-wait", type=float, default=10.0,
                    help="seconds to wait for the swarm to appear")
    args = ap.parse_args()

    try:
        bus = Bus(args.swarm_id, f"py-observer-{os.getpid()}", args.join_wait)
        ticks, listener = subscribe_world_tick(bus)
        targets = subscribe_targets(bus)[0] if args.targets else None
    except (ValueError, iox2.PublishSubscribeOpenError, iox2.EventOpenError) as e:
        print(f"observer.py: cannot open the swarm {args.swarm_id!r}: {e}", file=sys.stderr)
        return 2
    seen = 0
    last = time.monotonic()
    newest_targets = None
    while True:
        wait(listener, 100)
        while True:
            sample = ticks.receive()
            if sample is None:
                break
            t = read_world_tick(sample)
            if t is None:
                continue
            last = time.monotonic()
            seen += 1
            r = tick_record(t)
            # The world publishes a tick's targets just before the tick itself.
            while targets is not None:
                ts = targets.receive()
                if ts is None:
                    break
                got = read_targets(ts)
                if got is not None:
                    newest_targets = got
            if newest_targets is not None:
                r["focus"] = newest_targets["focus"]
                r["targets"] = newest_targets["targets"]
            if args.json:
                print(json.dumps(r), flush=True)
            else:
                poses = " ".join(f"({p['pose'][0]:6.2f},{p['pose'][1]:6.2f})" for p in r["robots"])
                print(f"tick {r['tick']:5} it {r['iteration']:4} {poses}"
                      f"{'  CAPTURED' if r['captured'] else ''}", flush=True)
            if r["done"] or (args.count and seen >= args.count):
                return 0
        if time.monotonic() - last > args.timeout:
            print(f"observer.py: no tick for {args.timeout} s", file=sys.stderr)
            return 1


if __name__ == "__main__":
    sys.exit(main())
