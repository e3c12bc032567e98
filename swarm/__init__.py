"""Runtime: messages, buses, nodes, launcher, CLI, Rerun, experiments."""
