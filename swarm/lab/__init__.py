"""Experiments and measurement: Monte-Carlo campaigns and report, chaos, benchmarks, maps."""
