"""One mission, whatever runs it: scenario and config, paths, wiring, hosts, results."""
