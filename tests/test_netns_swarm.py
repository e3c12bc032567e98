"""A swarm across hosts: a router, the world and five AUVs, each in its own network
namespace, with mutual TLS and transport authentication, hunt table1 to encirclement."""

from __future__ import annotations

import json
import time
from pathlib import Path

from tests.netns_swarm import NETNS_SWARM_MARKS, NetnsSwarm

pytestmark = NETNS_SWARM_MARKS


def test_a_swarm_of_hosts_hunts_to_encirclement_over_tls_and_authenticated_transports(
    tmp_path: Path,
) -> None:
    started = time.monotonic()
    with NetnsSwarm(tmp_path, auvs=5, routers=1, speed=4.0, world_args=()) as swarm:
        swarm.world.wait(timeout=420)
        wall_s = time.monotonic() - started
        out = json.loads(swarm.result.read_text())
        led = swarm.terms_led()
    capture = out["capture_time_s"]
    print(f"hunt across hosts: {out['outcome']} at {capture} s in {wall_s:.0f} s")
    assert out["outcome"] == "encircled"
    assert out["leaders"], "no leader was elected across the hosts"
    assert led and all(len(ids) == 1 for ids in led.values())  # one leader per term
