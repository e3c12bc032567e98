"""The physics and the truth: map, vehicles, sonar, target, metrics. Pure, no I/O."""
