"""Checks hfc_shm_layout.py against layout.json, the Rust layout (stdlib only).

Both files sit beside this script and are generated from shm-layout's Rust sources by
shm-layout/tests/bindings.rs, which also runs this script. Every payload class must have the
Rust struct's size, alignment, type name and field names, offsets and sizes; every constant
its Rust value; and service_name() must give the Rust service names. Exits 1 on the first
difference, naming it; run it on the machine whose Python will talk to the swarm (ctypes'
alignment is the platform's).

    python3 shm-layout/python/check_layout.py
"""

import ctypes
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import hfc_shm_layout as layout  # noqa: E402


def fail(message: str) -> None:
    print(f"check_layout: {message}", file=sys.stderr)
    sys.exit(1)


def expect(what: str, got, want) -> None:
    if got != want:
        fail(f"{what} is {got!r} in hfc_shm_layout.py but {want!r} in Rust (layout.json)")


def main() -> None:
    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, "layout.json"), encoding="utf-8") as f:
        rust = json.load(f)

    expect("LAYOUT_VERSION", layout.LAYOUT_VERSION, rust["layout_version"])
    for name, value in rust["constants"].items():
        expect(name, getattr(layout, name, None), value)

    names = [s["name"] for s in rust["structs"]]
    expect("the payload classes", [c.__name__ for c in layout.PAYLOADS], names)
    for s in rust["structs"]:
        cls = getattr(layout, s["name"])
        name = s["name"]
        expect(f"sizeof({name})", ctypes.sizeof(cls), s["size"])
        expect(f"alignment({name})", ctypes.alignment(cls), s["align"])
        expect(f"{name}.type_name()", cls.type_name(), s["type_name"])
        expect(f"{name}'s fields", [f[0] for f in cls._fields_], [f["name"] for f in s["fields"]])
        for field in s["fields"]:
            descriptor = getattr(cls, field["name"])
            expect(f"{name}.{field['name']} offset", descriptor.offset, field["offset"])
            expect(f"{name}.{field['name']} size", descriptor.size, field["size"])

    swarm_id = rust["services"]["swarm_id"]
    for topic, service in rust["services"]["names"].items():
        expect(f"service_name({swarm_id!r}, {topic!r})", layout.service_name(swarm_id, topic), service)
    for topic in layout.TOPICS:
        if topic not in rust["services"]["names"]:
            fail(f"topic {topic!r} of hfc_shm_layout.py is not a Rust topic")
    for robot_id in range(layout.MAX_ROBOTS):
        topic = layout.policy_weights_topic(robot_id)
        expect(
            f"service_name(..., policy_weights_topic({robot_id}))",
            layout.service_name(swarm_id, topic),
            f"hfc/{swarm_id}/v{layout.LAYOUT_VERSION}/{topic}",
        )
    for bad_id, topic in [
        ("", layout.TOPIC_WORLD_TICK),
        ("a.b", layout.TOPIC_WORLD_TICK),
        ("a/b", layout.TOPIC_WORLD_TICK),
        ("x" * (layout.MAX_SWARM_ID_LEN + 1), layout.TOPIC_WORLD_TICK),
        (swarm_id, "no/such/topic"),
        (swarm_id, f"{layout.TOPIC_POLICY_WEIGHTS_PREFIX}{layout.MAX_ROBOTS}"),
        (swarm_id, f"{layout.TOPIC_POLICY_WEIGHTS_PREFIX}07"),
    ]:
        try:
            layout.service_name(bad_id, topic)
        except ValueError:
            continue
        fail(f"service_name({bad_id!r}, {topic!r}) was accepted")

    print(f"check_layout: {len(names)} payloads, {len(rust['constants'])} constants and the "
          f"service names match layout v{rust['layout_version']}")


if __name__ == "__main__":
    main()
