"""Endless uniform [0, 1) draws from a numpy Generator, fetched in blocks.

Consensus timers (`agents.consensus.node`) and network faults (`swarm.net.faults`)
each take one uniform number at a time, on every heartbeat and every message. A
scalar `Generator.random()` call costs about a microsecond, so the draws are
fetched 256 at a time and handed out one by one. The block size does not change
the numbers: a Generator's float64 draws are one per 64-bit output, so two blocks
of 256 are the same 512 numbers as one call for 512. Same seed, same sequence.

It lives in `world/` (pure, no `swarm` imports) so that both the agents and the
network layer can use the one copy.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

BLOCK = 256


def uniforms(rng: np.random.Generator) -> Iterator[float]:
    """Endless uniform [0, 1) draws from `rng`, as plain floats, in its order."""
    while True:
        yield from rng.random(BLOCK).tolist()
