"""Test helper process: subscribe (reliable) to every topic of a scenario's simulator over DDS
and write, per topic, the count and the payload bytes (hex) of every sample received."""

import json
import sys
import time
from dataclasses import replace

from cyclonedds.core import Listener

from msg_adapters.dds import DdsNode
from msg_adapters.dds_types import dds_type
from msg_adapters.topics import SUBSCRIBER_DEPTH, Topic
from rail_dyn import load_scenario
from rail_dyn.service.sim_service import SimulatorService


def main(scenario: str, out: str, idle: float) -> int:
    svc = SimulatorService(load_scenario(scenario, {"distance_m": 0.05}))
    node = DdsNode("test_listener", "/")
    got: dict = {t.name: [] for t in svc.topics.values()}
    state = {"last": time.monotonic(), "any": False}

    def on_data(reader, name):
        for s in reader.take(N=1000):
            got[name].append(s.serialize().hex())
            state["last"], state["any"] = time.monotonic(), True

    for t in svc.topics.values():
        dds_type(t.type)
        if t.qos.reliability == "reliable":  # a subscriber's own depth, as the nodes' are
            t = Topic(t.name, t.type, replace(t.qos, depth=SUBSCRIBER_DEPTH))
        node.reader(t, Listener(on_data_available=lambda r, n=t.name: on_data(r, n)))
    print("ready", flush=True)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 300:
        time.sleep(0.1)
        if state["any"] and time.monotonic() - state["last"] > idle:
            break
    with open(out, "w") as f:
        json.dump(got, f)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2], float(sys.argv[3])))
