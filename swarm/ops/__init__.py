"""Operating live swarms: launcher, registry of running swarms, status/kill/restart/netem."""
