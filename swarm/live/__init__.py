"""The live runtime: world and AUV nodes as asyncio processes over Zenoh; clock, lifetime, state."""
