"""How many AUVs one machine runs live, and why that many.

`swarm launch` starts one Python process per AUV plus the world, wired as a
full mesh of Zenoh peers. Measured on the project's 2-core machine, a node
costs about 0.9 CPU-seconds to import (numpy, scipy, zenoh) plus loading the
scenario's map, and about 90 MB resident. At 20 AUVs the 22 processes need
~25 CPU-seconds to start, about 13 s on two cores, under half the world's
30 s join timeout even on a shared machine; ~2 GB of memory; and a mesh of
231 TCP links on 22 loopback ports, every heartbeat and state message fanned
out to 21 peers in Python. Past that the start races the join timeout and the
nodes' event loops lag their own consensus timers. Bigger swarms run in one
process on a virtual clock: `swarm sim` (its planning costs ~1.5 ms of CPU per
AUV per simulated second, so 50 AUVs still run many times faster than real time).
"""

from __future__ import annotations

MAX_LIVE_AUVS = 20
WHY = "one process each on this machine, 2 cores: start-up within the join timeout"


def check_live_auvs(n: int) -> None:
    """ValueError if a live launch of n AUVs is more than one machine runs."""
    if n > MAX_LIVE_AUVS:
        raise ValueError(
            f"{n} AUVs: a live launch runs at most {MAX_LIVE_AUVS} ({WHY}); "
            "use swarm sim for bigger swarms"
        )
